"""The packed FMU on parameter sets nobody chose: gains, delay, co-contraction, force
feedback, anthropometry and muscle strength drawn at random (seeded), each checked
against the independent jitcdde model of stance_jitcdde.py.

For every set: (1) the rightmost characteristic root, the fold gain and the static ankle
stiffness the FMU reports (lambda_re, lambda_im, kp_min, K_ankle) against the independent
linearisation; (2) for sets whose upright posture is
(2) a 5 N.m push simulated through fmpy at tolerance 1e-9 against the independent jitcdde
run at 1e-10: over 3 s where the upright posture is stable, over 1.5 s where it is not
(the sway then grows from the push but is still small, before a fall or clonus whose
timing would amplify any difference). Bound: 1e-6 of the motion (measured: 2e-9 to 4e-8). The draws are printed on failure so that a case can be
replayed. The ranges span what a posture study varies: body mass 50-110 kg, centre of
mass 0.8-1.1 m, one or two legs, muscle strength F_max 6-12 kN, delays 20-150 ms.
"""
import numpy as np
import pytest
from fmpy import simulate_fmu

import stance_jitcdde as independent
from fmu_helpers import pulse_signal

SEED = 20261213
COUNT = 6


def draw(rng):
    mass = rng.uniform(50.0, 110.0)
    l_com = rng.uniform(0.8, 1.1)
    return dict(
        u=rng.uniform(0.05, 0.35),
        kp=rng.uniform(15.0, 250.0),
        kv=rng.uniform(2.0, 45.0),
        kf=rng.choice([0.0, rng.uniform(0.0, 4e-5)]),
        tau=rng.uniform(0.02, 0.15),
        mass=mass,
        l_com=l_com,
        inertia=mass * l_com**2 * rng.uniform(1.3, 1.7),  # about the ankle: m l^2 plus the body's own
        n_legs=float(rng.choice([1.0, 2.0])),
        F_max=rng.uniform(6000.0, 12000.0),
    )


DRAWS = [draw(r) for r in np.random.default_rng(SEED).spawn(COUNT)]


def ids():
    return [f"set{i}" for i in range(COUNT)]


@pytest.mark.parametrize("params", DRAWS, ids=ids())
def test_reported_stability_matches_the_independent_linearisation(slave_factory, params):
    slave = slave_factory("random")
    slave.initialize(**params)
    re, im, kp_min, k_ankle = slave.get("lambda_re", "lambda_im", "kp_min", "K_ankle")
    p = independent.params(**params)
    root = independent.characteristic_roots(p)[0]
    assert re == pytest.approx(root.real, rel=1e-6, abs=1e-8), params
    assert im == pytest.approx(abs(root.imag), rel=1e-6, abs=1e-8), params
    # The fold gain may be negative (co-contraction alone can hold the body up).
    assert kp_min == pytest.approx(independent.fold_gain(p, kp_low=-5e3), rel=1e-6, abs=1e-6), params
    assert k_ankle == pytest.approx(independent.static_ankle_stiffness(p), rel=1e-6), params


@pytest.mark.parametrize("params", DRAWS, ids=ids())
def test_push_matches_the_independent_simulation(fmu_path, params):
    p = independent.params(**params)
    root = independent.characteristic_roots(p)[0]
    amplitude, t_on, t_off, dt = 5.0, 0.2, 0.3, 1e-3
    t_end = 3.0 if root.real < 0 else 1.5
    times, states = independent.simulate(p, independent.Pulse(amplitude, t_on, t_off), t_end, dt)
    res = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=t_end, output_interval=dt,
                       start_values=params, relative_tolerance=1e-9,
                       input=pulse_signal(amplitude, t_on, t_off, t_end), output=["theta", "omega"])
    idx = np.searchsorted(res["time"], times - 1e-9)
    assert np.allclose(res["time"][idx], times, atol=1e-9)
    for col, k in (("theta", 4), ("omega", 5)):
        motion = np.max(np.abs(states[:, k]))
        err = np.max(np.abs(res[col][idx] - states[:, k]))
        assert motion > 0, col
        assert err < 1e-6 * motion, f"{col}: error {err:.3e} vs motion {motion:.3e}, params {params}"


def test_push_at_a_sub_millisecond_delay_matches_the_independent_simulation(fmu_path):
    """Delays below 1 ms do not cap the FMU's steps (a step longer than the delay iterates
    on its own dense output): the same push as above at tau = 0.2 ms against jitcdde with
    its steps held below the delay (max_step 0.1 ms: with longer steps jitcdde extrapolates
    the past, and was 9e-4 of the motion off here, while with short ones it agrees with
    the FMU to 1e-10 of it)."""
    params = dict(tau=2e-4)
    p = independent.params(**params)
    amplitude, t_on, t_off, t_end = 5.0, 0.2, 0.3, 3.0
    times, states = independent.simulate(p, independent.Pulse(amplitude, t_on, t_off), t_end, 1e-4)
    res = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=t_end, output_interval=1e-3,
                       start_values=params, relative_tolerance=1e-9,
                       input=pulse_signal(amplitude, t_on, t_off, t_end), output=["theta", "omega"])
    idx = np.searchsorted(times, res["time"] - 1e-9)
    assert np.allclose(times[idx], res["time"], atol=1e-9)
    for col, k in (("theta", 4), ("omega", 5)):
        motion = np.max(np.abs(states[:, k]))
        err = np.max(np.abs(res[col] - states[idx, k]))
        assert err < 1e-6 * motion, f"{col}: error {err:.3e} vs motion {motion:.3e}"
