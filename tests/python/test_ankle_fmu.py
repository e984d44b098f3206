"""ReflexAnkle.fmu: the reflex-controlled ankle muscles as an actuator, through the
packed FMU, in fmpy and libcosim.

* validated by fmpy and fmutool; its variables are the stance FMU's muscle, reflex and switch
  parameters (none of the body), theta/omega/du inputs with derivatives, outputs with
  ModelStructure dependencies on theta;
* M_mus is a direct feedthrough of theta, checked against the SE spring of docs/model.md
  evaluated here from the FMU's own CE lengths;
* coupled with an independently written pendulum (pythonfmu, fmu_sources/Pendulum.py) it
  converges to ReflexStance.fmu: order 1 with held inputs, about 3 with Taylor inputs (fmpy),
  order 1 in libcosim; unperturbed the body stays upright bit for bit;
* FMU state get/set and serialization (with the input history) continue bit for bit; bad
  input is refused with the reason logged; instances of both FMUs share a process.
"""
import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import experiments_support  # noqa: F401  (python/ on sys.path)
from fmu_helpers import assert_fmutool_finds_no_error
from reflexstance import ankle_coupling as ac
from reflexstance.fmu import FmuError, StanceFMU

BODY_PARAMETERS = {"theta_0", "omega_0", "theta_fall", "mass", "inertia", "l_com", "g"}
PUSH = ac.Push(20.0, 0.2, 0.1)
T_END = 1.5
STEPS = (1e-3, 5e-4, 2e-4, 1e-4)


@pytest.fixture(scope="module")
def ankle_fmu(fmu_path):
    return ac.ankle_fmu_path(fmu_path.with_name("ReflexAnkle.fmu"))


@pytest.fixture(scope="module")
def pendulum_fmu(tmp_path_factory):
    return ac.build_pendulum(tmp_path_factory.mktemp("pendulum"))


@pytest.fixture(scope="module")
def reference(fmu_path):
    return ac.reference(fmu_path, PUSH, T_END)


def test_fmpy_and_fmutool_validate_it(ankle_fmu):
    assert validate_fmu(str(ankle_fmu)) == []
    assert_fmutool_finds_no_error(ankle_fmu, "2.0")


def test_its_variables_are_the_muscles_not_the_body(ankle_fmu, model_description):
    md = read_model_description(str(ankle_fmu))
    assert md.coSimulation.modelIdentifier == "ReflexAnkle" and md.guid != model_description.guid
    assert md.coSimulation.canInterpolateInputs and md.coSimulation.maxOutputDerivativeOrder == 2
    stance = {v.name: v for v in model_description.modelVariables if v.causality == "parameter"}
    ankle = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert set(ankle) == set(stance) - BODY_PARAMETERS
    for name, v in ankle.items():  # same start values, units, variability
        assert (v.start, v.unit, v.variability) == (stance[name].start, stance[name].unit, stance[name].variability), name
    inputs = {v.name: v.variability for v in md.modelVariables if v.causality == "input"}
    assert inputs == {"theta": "continuous", "omega": "continuous", "du_ta": "continuous", "du_sol": "continuous"}
    outputs = {o.variable.name for o in md.outputs}
    assert outputs == {"M_mus", "F_ta", "F_sol", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol"}
    depends = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    assert depends["M_mus"] == ["theta"] and depends["F_sol"] == ["theta"] and depends["a_sol"] == []


def spring(l_ce, a, theta, sign, p):
    """The SE force of docs/model.md (one leg) from the CE length [m], the activation and the
    angle [rad]: the spring F_max (exp(se_sh (l_m0 - l_t - l_ce + sign r theta) / (se_xm l_m0)) - 1)
    / (exp(se_sh) - 1), capped by the active force F_max mv_ml a Fl and clipped at 0."""
    stretch = (p["l_m0"] - p["l_t"] - l_ce + sign * p["r"] * theta) / (p["se_xm"] * p["l_m0"])
    passive = p["F_max"] * math.expm1(p["se_sh"] * stretch) / math.expm1(p["se_sh"])
    fl = math.exp(-((l_ce / p["l_m0"] - p["l_ce0"]) / p["l_cesh"]) ** 2)
    return max(0.0, min(p["F_max"] * p["mv_ml"] * a * fl, passive))


def test_the_moment_answers_a_new_angle_at_once(ankle_fmu):
    with StanceFMU(ankle_fmu, name="feedthrough") as ankle:
        names = ["r", "l_m0", "l_t", "F_max", "se_sh", "se_xm", "n_legs", "l_ce0", "l_cesh", "mv_ml"]
        ankle.initialize(tolerance=1e-10)
        p = dict(zip(names, ankle.get(*names)))
        assert ankle.get("M_mus") == [0.0]
        for k in range(10):
            ankle.step(k * 1e-3, 1e-3)
        for theta in (0.01, -0.02):
            ankle.set(theta=theta)
            m, l_ta, l_sol, a_ta, a_sol = ankle.get("M_mus", "l_ce_ta", "l_ce_sol", "a_ta", "a_sol")
            expected = p["n_legs"] * p["r"] * (spring(l_ta, a_ta, theta, -1, p) - spring(l_sol, a_sol, theta, 1, p))
            assert m == pytest.approx(expected, rel=1e-12), theta
            assert -math.copysign(1, theta) * m > 10.0  # the tendons resist the lean
        # After the reflex delay the activations follow the angle held since.
        ankle.step(10e-3, 0.1)
        a_ta, a_sol = ankle.get("a_ta", "a_sol")
        assert a_ta > a_sol  # backward lean (theta < 0): the tibialis is stretched


@pytest.mark.parametrize("derivatives", [False, True])
def test_unperturbed_the_body_stays_upright_bit_for_bit(ankle_fmu, pendulum_fmu, derivatives):
    run = ac.master(ankle_fmu, pendulum_fmu, ac.Push(0.0), 1.0, 1e-3, derivatives)
    assert np.all(run.theta == 0.0) and np.all(run.moment == 0.0)


def table(reference, simulate):
    errors = [ac.error(simulate(h), reference) for h in STEPS]
    print("\n".join(f"h = {h * 1e3:g} ms: error {e:.3e}" for h, e in zip(STEPS, errors)))
    return errors


def test_coupled_with_held_inputs_it_converges_at_order_one(ankle_fmu, pendulum_fmu, reference):
    errors = table(reference, lambda h: ac.master(ankle_fmu, pendulum_fmu, PUSH, T_END, h, derivatives=False))
    assert all(0.9 < q < 1.1 for q in ac.orders(STEPS, errors)), errors
    assert errors[-1] < 1e-3  # 0.06 % of the sway at 0.1 ms (measured 5.9e-4)


def test_coupled_with_taylor_inputs_it_converges_at_order_three(ankle_fmu, pendulum_fmu, reference):
    errors = table(reference, lambda h: ac.master(ankle_fmu, pendulum_fmu, PUSH, T_END, h, derivatives=True))
    # Measured 3.1, 3.1, 3.0: the polynomials are exact to h^2 over a step. The last ratio
    # approaches the integrators' own error (tolerance 1e-12): bounded loosely.
    q = ac.orders(STEPS, errors)
    assert 2.7 < q[0] < 3.5 and 2.7 < q[1] < 3.5 and q[2] > 2.0, (errors, q)
    assert errors[0] < 3e-8 and errors[-1] < 5e-11, errors


def test_libcosim_couples_it_at_order_one(ankle_fmu, pendulum_fmu, reference, tmp_path):
    ssp = ac.write_ssp(tmp_path / "pendulum_ankle.ssp", ankle_fmu, pendulum_fmu, PUSH, T_END)
    errors = table(reference, lambda h: ac.simulate_libcosim(ssp, T_END, h))
    assert all(0.9 < q < 1.15 for q in ac.orders(STEPS, errors)), errors
    assert errors[-1] < 2e-3


def drive(ankle, k0, k1, h=1e-3):
    """Steps k0..k1 with a Taylor input theta(t) = 0.01 sin(5 t) set at each point; returns M_mus."""
    out = []
    for k in range(k0, k1):
        t = k * h
        ankle.set(theta=0.01 * math.sin(5 * t), omega=0.05 * math.cos(5 * t))
        ankle.set_derivatives(1, theta=0.05 * math.cos(5 * t), omega=-0.25 * math.sin(5 * t))
        ankle.set_derivatives(2, theta=-0.25 * math.sin(5 * t))
        ankle.step(t, h)
        out.append(ankle.get("M_mus", "a_sol")[0])
    return out


def test_a_serialized_state_with_its_input_history_continues_bit_for_bit(ankle_fmu):
    with StanceFMU(ankle_fmu, name="first") as ankle, StanceFMU(ankle_fmu, name="second") as other:
        ankle.initialize(tolerance=1e-8)
        drive(ankle, 0, 120)  # past the delay: the history holds received pieces
        state = ankle.get_state()
        blob = ankle.fmu.serializeFMUstate(state)
        ankle.free_state(state)
        straight = drive(ankle, 120, 200)
        other.initialize(tolerance=1e-8)
        restored = other.fmu.deSerializeFMUstate(blob)
        other.set_state(restored)
        other.free_state(restored)
        assert drive(other, 120, 200) == straight
        # A blob of the other FMU is refused with the reason.
        with StanceFMU(fmu_path_of(ankle_fmu), name="stance") as stance:
            stance.initialize()
            with pytest.raises(Exception):
                stance.fmu.deSerializeFMUstate(blob)
            assert any("different FMU" in m for _, m in stance.messages), stance.messages


def fmu_path_of(ankle_fmu):
    return ankle_fmu.with_name("ReflexStance.fmu")


def test_bad_input_is_refused_with_the_reason(ankle_fmu):
    with StanceFMU(ankle_fmu, name="bad") as ankle:
        ankle.initialize()
        for bad in (dict(theta=float("nan")), dict(omega=float("inf"))):
            with pytest.raises(FmuError, match="not a finite number"):
                ankle.set(**bad)
        with pytest.raises(FmuError, match="not tunable|fixed"):
            ankle.set(tau=0.06)
        with pytest.raises(KeyError):
            ankle.set(mass=70.0)  # a body parameter: not a variable of the actuator
        with pytest.raises(FmuError, match="order"):
            ankle.set_derivatives(3, theta=1.0)
        ankle.step(0.0, 1e-3)  # still usable
        assert ankle.get("M_mus") == [0.0]


def test_instances_of_both_fmus_share_a_process(ankle_fmu, fmu_path):
    alone = StanceFMU(ankle_fmu, name="alone")
    alone.initialize(tolerance=1e-8)
    expected = drive(alone, 0, 100)
    alone.free()
    a, b, stance = StanceFMU(ankle_fmu, name="a"), StanceFMU(ankle_fmu, name="b"), StanceFMU(fmu_path, name="s")
    try:
        a.initialize(tolerance=1e-8)
        b.initialize(tolerance=1e-8, kp=80.0)
        stance.initialize()
        got = []
        for k in range(100):
            got += drive(a, k, k + 1)
            drive(b, k, k + 1)
            stance.step(k * 1e-3, 1e-3)
        assert got == expected
        assert stance.get("theta") == [0.0]
    finally:
        for f in (a, b, stance):
            f.free()


# ---------------------------------------------------------------- beyond the paper: two segments

@pytest.fixture(scope="module")
def double_pendulum(tmp_path_factory):
    from reflexstance import two_segment
    return two_segment.build(tmp_path_factory.mktemp("double_pendulum"))


def two_segment_run(ankle_fmu, body, hip, force, tmp_path, t_end=5.0):
    from fmpy.ssp.ssd import read_ssd
    from reflexstance import two_segment

    push = dict(push_force=force, push_onset=0.5, push_duration=0.1)
    ssp = two_segment.write_ssp(tmp_path / "two_segment.ssp", ankle_fmu, body, push, {}, hip, t_end)
    read_ssd(str(ssp), validate=True)  # SSP 1.0 schema
    return two_segment.simulate(ssp, t_end)


def window(r, a, b):
    keep = (r.time >= a) & (r.time < b)
    return max(np.max(np.abs(r.theta_ankle[keep])), np.max(np.abs(r.theta_hip[keep])))


def test_two_reflex_ankles_hold_a_two_segment_body_in_fmpys_ssp_master(ankle_fmu, double_pendulum, tmp_path):
    from reflexstance import two_segment

    quiet = two_segment_run(ankle_fmu, double_pendulum, two_segment.HIP_PARAMETERS, 0.0, tmp_path, t_end=2.0)
    assert np.all(quiet.theta_ankle == 0.0) and np.all(quiet.theta_hip == 0.0) and np.all(quiet.m_hip == 0.0)
    pushed = two_segment_run(ankle_fmu, double_pendulum, two_segment.HIP_PARAMETERS, 40.0, tmp_path)
    peak = window(pushed, 0.0, 5.0)
    assert math.radians(0.2) < peak < math.radians(2.0)  # measured 0.52 deg (hip)
    assert window(pushed, 4.0, 5.0) < 0.05 * peak  # decays (measured 1.4 % of the peak)
    # The hip's own gains matter: with three times the velocity gain the hip loop oscillates
    # and grows (the ankle's gains at the hip fail sooner still).
    unstable = two_segment_run(ankle_fmu, double_pendulum, two_segment.HIP_UNSTABLE, 40.0, tmp_path)
    assert window(unstable, 2.0, 2.6) > 2 * peak
    # libcosim runs the same SSP file (both instances from the one ReflexAnkle.fmu): the
    # same response to within its different exchange order (measured 0.2 % of the peak).
    ssp = two_segment.write_ssp(tmp_path / "stable.ssp", ankle_fmu, double_pendulum,
                                dict(push_force=40.0, push_onset=0.5, push_duration=0.1), {}, two_segment.HIP_PARAMETERS, 5.0)
    cosim = two_segment.simulate_libcosim(ssp, 5.0)
    assert np.allclose(cosim.time, pushed.time)
    assert np.max(np.abs(cosim.theta_hip - pushed.theta_hip)) < 0.01 * peak
    assert np.max(np.abs(cosim.theta_ankle - pushed.theta_ankle)) < 0.01 * peak
    assert window(cosim, 4.0, 5.0) < 0.05 * peak
