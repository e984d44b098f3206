"""The FMU's calculated parameters (lambda_re, lambda_im, kp_min, K_ankle) against
(1) the free oscillation the FMU itself simulates and (2) the independent linearisation of
stance_jitcdde.py (symbolic Jacobians, Newton on the characteristic equation).
"""
import numpy as np
import pytest
from fmpy import simulate_fmu

import stance_jitcdde as independent
from fmu_helpers import pulse_signal
from reference_cases import PAPER_ROOT

PARAMETER_SETS = {
    "paper-default": dict(),
    "beyond-hopf-kp1000": dict(kp=1000.0, kv=10.0),
    "cocontraction-force-feedback": dict(u=0.15, kp=60.0, kv=16.0, kf=2e-5, tau=0.08),
}


def calculated(slave_factory, **params):
    slave = slave_factory("analysis")
    slave.initialize(**params)
    return dict(zip(("lambda_re", "lambda_im", "kp_min", "K_ankle"),
                    slave.get("lambda_re", "lambda_im", "kp_min", "K_ankle")))


@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_rightmost_root_matches_the_independent_linearisation(slave_factory, name):
    params = PARAMETER_SETS[name]
    got = calculated(slave_factory, **params)
    root = independent.characteristic_roots(independent.params(**params))[0]
    assert got["lambda_re"] == pytest.approx(root.real, rel=1e-6, abs=1e-8)
    assert got["lambda_im"] == pytest.approx(abs(root.imag), rel=1e-6, abs=1e-8)


def test_paper_roots(slave_factory):
    """Sect. 2.3 / Appendix C values (docs/model.md) at kp=50, kv=10."""
    got = calculated(slave_factory)
    assert got["lambda_re"] == pytest.approx(PAPER_ROOT.real, abs=1e-4)
    assert got["lambda_im"] == pytest.approx(PAPER_ROOT.imag, abs=1e-4)


def test_simulated_free_oscillation_decays_at_the_reported_root(fmu_path, slave_factory):
    """Fit A exp(sigma t) cos(omega t + phi) to the FMU's own pulse response late enough
    that the sway is small (the tanh activation switch is linear only for |e - a| << 1/SC);
    on the jitcdde reference the same fit gives the root to 6 digits."""
    got = calculated(slave_factory)
    res = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=10.0,
                       output_interval=1e-3, relative_tolerance=1e-9,
                       start_values={"kp": 50.0, "kv": 10.0},
                       input=pulse_signal(10.0, 1.0, 1.1, 10.0), output=["theta"])
    sigma, omega = independent.fit_damped_oscillation(res["time"], res["theta"], 4.5, 8.0)
    assert sigma == pytest.approx(got["lambda_re"], rel=0.02)
    assert omega == pytest.approx(got["lambda_im"], rel=0.02)


def test_roots_follow_a_tunable_gain_change(slave_factory):
    slave = slave_factory("retune")
    slave.initialize()
    before = slave.get("lambda_re", "lambda_im")
    slave.step(0.0, 0.01)
    slave.set(kp=1000.0)
    after = slave.get("lambda_re", "lambda_im")
    assert before[0] < 0 < after[0]
    root = independent.characteristic_roots(independent.params(kp=1000.0))[0]
    assert after == pytest.approx([root.real, abs(root.imag)], rel=1e-6)


@pytest.mark.parametrize("params", [dict(), dict(u=0.15, kf=2e-5)], ids=["default", "u0.15-kf2e-5"])
def test_fold_gain_and_static_stiffness(slave_factory, params):
    got = calculated(slave_factory, **params)
    p = independent.params(**params)
    assert got["kp_min"] == pytest.approx(independent.fold_gain(p), rel=1e-6)
    assert got["K_ankle"] == pytest.approx(independent.static_ankle_stiffness(p), rel=1e-6)
    if not params:
        assert got["kp_min"] == pytest.approx(11.7, abs=0.05), "paper: fold at kp = 11.7"


def test_saturated_reflexes_report_the_root_through_simulate_fmu(fmu_path, slave_factory):
    """At u = 0 the reflexes cannot act (no fold gain): kp_min is NaN with a warning, the
    others are numbers, so simulate_fmu asking for them all runs. The root is the
    passive pendulum's: the independent linearisation has A1 = 0 there (nothing is fed
    back), so the roots are the eigenvalues of A0. The simulation from a lean small enough
    that the reflex stays below the clip (kp r |theta| + kv r |omega| < a_min = 1e-5: theta
    below ~4e-6 rad) grows at that rate; from 1e-4 rad the stretched muscle's reflex acts
    and the sway decays (docs/analysis.md)."""
    res = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=1.0,
                       output_interval=1e-3, relative_tolerance=1e-9,
                       start_values={"u": 0.0, "theta_0": 1e-7},
                       output=["theta", "lambda_re", "lambda_im", "K_ankle"])
    a0, a1 = independent.linearization(independent.params(u=0.0))
    assert np.abs(a1).max() == 0.0
    eigenvalues = np.linalg.eigvals(a0)
    root = eigenvalues[np.argmax(eigenvalues.real)]
    assert res["lambda_re"][-1] == pytest.approx(root.real, rel=1e-6)
    assert res["lambda_im"][-1] == 0.0 and abs(root.imag) < 1e-9
    # Released from rest, the inverted pendulum on passive muscles: theta_0 cosh(lambda t).
    assert res["theta"][-1] == pytest.approx(1e-7 * np.cosh(root.real * res["time"][-1]), rel=1e-2)
    slave = slave_factory("saturated")
    slave.initialize(u=0.0)
    n = len(slave.messages)
    assert np.isnan(slave.get("kp_min")[0])  # fmi2Warning: fmpy raises only for errors
    assert any(status == 1 and "no fold gain" in m for status, _, m in slave.messages[n:]), slave.messages[n:]


def test_short_delays_run_through_fmpy_and_approach_the_undelayed_model(fmu_path):
    """The integrator takes steps longer than a tiny delay (steps of at most tau would need
    ~1 GB by 0.05 s at tau = 1e-8 s). A 2 s run from a lean at tau = 1e-8 s ends within
    1e-7 rad of the undelayed model's."""
    runs = {}
    for tau in (0.0, 1e-8):
        result = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=2.0, output_interval=1e-3,
                                   start_values={"tau": tau, "theta_0": 0.01}, output=["theta"])
        runs[tau] = result["theta"]
    assert len(runs[1e-8]) == len(runs[0.0])
    assert np.max(np.abs(runs[1e-8] - runs[0.0])) < 1e-7
