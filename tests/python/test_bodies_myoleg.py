"""MyoLeg (myo-sim, MuJoCo) standing, balanced by two ReflexAnkle instances: its mass
properties computed from the MuJoCo model (two ways), and our analysis's prediction with
them (ReflexStance with mass, l_com, inertia set: the command line's roots, kp_min and Hopf
gain; ReflexStance.fmu's push response) against the coupled MyoLeg: above the fold it
stands and decays at the predicted rate, below it both fall, past the Hopf gain both
oscillate at the predicted frequency. Also: refusals, the fall, the SSP system, offline."""
import math
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from bodies_support import require_bodies

require_bodies()

from reflexstance.bodies import Push, build_fmu, couple, myoleg, open_body, reference, ssp  # noqa: E402
from reflexstance.bodies import myoleg_model  # noqa: E402
from reflexstance.runs import BodyFell  # noqa: E402


@pytest.fixture(scope="module")
def body_fmu(tmp_path_factory):
    return build_fmu("myoleg", tmp_path_factory.mktemp("myoleg"))


@pytest.fixture(scope="module")
def ankle(fmu_path):
    return fmu_path.with_name("ReflexAnkle.fmu")


@pytest.fixture(scope="module")
def props():
    return myoleg.mass_properties()


@pytest.fixture(scope="module")
def gains(props):
    kp_min = myoleg.roots(props, 50.0, 10.0)["kp_min"]
    return dict(kp_min=kp_min, kp_hopf=myoleg.hopf_gain(props, 10.0, 2 * kp_min, 40 * kp_min))


def body_params(props):
    return dict(mass=props.mass, l_com=props.l_com, inertia=props.inertia)


def test_mass_properties_two_ways(props):
    # Summed body by body (parallel axis theorem) and from MuJoCo's composite-rigid-body
    # mass matrix: the same inertia about the ankle axis.
    assert myoleg.inertia_from_mass_matrix() == pytest.approx(props.inertia, rel=1e-9)
    # The figures a separate prototype measured on the same model (mj_fullM on the model
    # hinged at the ankles): 72.57 kg above the ankles of 74.98, COM 0.877 m, 64.8 kg.m2.
    assert props.total_mass == pytest.approx(74.98, abs=0.01)
    assert props.mass == pytest.approx(72.57, abs=0.01)
    assert props.l_com == pytest.approx(0.877, abs=0.001)
    assert props.inertia == pytest.approx(64.8, abs=0.1)


def test_the_standing_model():
    m, d, info = myoleg_model.build()
    assert (m.nq, m.nv, m.nu) == (9, 8, 0)  # free joint + two ankles, no muscles
    left, right = info["ankle_joints"]
    assert d.xaxis[left] @ d.xaxis[right] == pytest.approx(1.0, abs=1e-12)  # coaxial
    line = d.xanchor[left] - d.xanchor[right]
    assert np.linalg.norm(np.cross(line / np.linalg.norm(line), d.xaxis[left])) < 1e-9
    assert abs(myoleg_model.lean(m, d, info)[0]) < myoleg_model.UPRIGHT_TOLERANCE
    assert d.ncon >= 4  # both feet on the floor
    assert m.dof_damping[list(info["ankle_dofs"])].tolist() == [0.0, 0.0]


@pytest.fixture(scope="module")
def stands(body_fmu, ankle, props, gains):
    kp = 1.5 * gains["kp_min"]
    ref = reference(Push(), 6.5, params={**body_params(props), "kp": kp, "kv": 10.0})
    runs = {angle: couple(body_fmu, ankle, "myoleg", 6.5, 1e-3, ankle_params=dict(kp=kp, kv=10.0), angle=angle,
                          record=myoleg.RECORD) for angle in ("lean", "joint")}
    return kp, ref, runs


def test_above_the_fold_it_stands_as_predicted(stands, props):
    kp, ref, runs = stands
    root = myoleg.roots(props, kp, 10.0)
    assert root["im"] == 0.0 and -0.6 < root["re"] < -0.3  # a slow real root
    window = (3.0, 6.0)
    predicted = myoleg.measure(ref.time, ref["theta"], 1.0, ref.fell_at, window)
    assert predicted.rate == pytest.approx(root["re"], rel=0.02)
    for angle, tolerance in (("lean", 0.02), ("joint", 0.06)):
        run = runs[angle]
        assert run.fell_at is None
        measured = myoleg.measure(run.time, run["theta_lean"], 1.0, run.fell_at, window)
        assert measured.peak == pytest.approx(predicted.peak, rel=tolerance), angle
        if angle == "lean":
            assert measured.rate == pytest.approx(root["re"], rel=0.05)
        else:
            # Fed the joint angle, the muscles act through the feet's rocking on the floor
            # (a stiffness in series): less net stiffness, a slower decay, but a decay.
            assert root["re"] < measured.rate < 0
        # The feet stay down and flat: no lift, the centre of pressure within the foot.
        assert np.nanmax(run["foot_lift"]) < 1e-4
        assert np.nanmax(np.abs(run["cop"])) < 0.03


def test_below_the_fold_both_fall(body_fmu, ankle, props, gains):
    kp = 0.7 * gains["kp_min"]
    root = myoleg.roots(props, kp, 10.0)
    assert root["re"] > 0 and root["im"] == 0.0
    push, fall = Push(amplitude=40.0), 0.05
    ref = reference(push, 12.0, params={**body_params(props), "kp": kp, "kv": 10.0, "theta_fall": fall})
    run = couple(body_fmu, ankle, "myoleg", 12.0, 1e-3, push, ankle_params=dict(kp=kp, kv=10.0), angle="lean",
                 body_params=dict(theta_fall=fall), record=myoleg.RECORD)
    assert ref.fell_at is not None and run.fell_at is not None
    assert run.fell_at == pytest.approx(ref.fell_at, rel=0.05)


def test_past_the_hopf_gain_both_oscillate_at_the_predicted_frequency(body_fmu, ankle, props, gains):
    kp = 1.2 * gains["kp_hopf"]
    root = myoleg.roots(props, kp, 10.0)
    assert root["re"] > 0 and root["im"] > 0
    f_root = root["im"] / (2 * math.pi)
    # Until the centre of pressure reaches the heel (below): the growing oscillation.
    window = (1.1, 2.3)
    ref = reference(Push(), 4.5, params={**body_params(props), "kp": kp, "kv": 10.0})
    run = couple(body_fmu, ankle, "myoleg", 4.5, 1e-3, ankle_params=dict(kp=kp, kv=10.0), angle="lean", record=myoleg.RECORD)
    for lean, fell in ((ref["theta"], ref.fell_at), (run["theta_lean"], run.fell_at)):
        m = myoleg.measure(run.time, lean, 1.0, fell, window)
        assert m.frequency == pytest.approx(f_root, rel=0.05)
        assert m.rate > 0
    # ReflexStance's foot is the ground; MyoLeg's can push only while the centre of pressure
    # stays on it: the growing ankle moments drive it to the heel's edge, the foot rocks up
    # and the body falls, where ReflexStance goes on oscillating (into its limit cycle).
    heel = np.nanmin(run["cop"][run.time < 2.6])
    assert -0.045 < heel < -0.03
    assert ref.fell_at is None and run.fell_at is not None and run.fell_at > 2.6
    assert np.nanmax(run["foot_lift"]) > 1e-3


def test_a_non_finite_ankle_moment_is_refused_and_a_fall_ends_the_run(body_fmu):
    with open_body(body_fmu) as slave:
        slave.initialize(tolerance=None, theta_fall=0.05)
        n = len(slave.messages)
        slave.set(M_ank_l=math.nan)
        assert any(s == 3 and "M_ank_l = nan refused" in m for s, m in slave.messages[n:])
        with pytest.raises(BodyFell, match="not taken: M_ank_l = nan refused"):
            slave.step(0.0, 1e-3)
        slave.set(M_ank_l=0.0, M_p=300.0)
        fell = None
        for k in range(3000):
            try:
                slave.step(k * 1e-3, 1e-3)
            except BodyFell as e:
                fell = e
                break
        assert fell is not None and "reached theta_fall = 0.05 rad" in str(fell)
        assert slave.fmu.getInteger([slave.vr["fell"]]) == [1]
        assert slave.get("fall_time") == [pytest.approx(fell.time)]
        assert slave.fmu.getRealStatus(2) == pytest.approx(fell.time)  # fmi2LastSuccessfulTime
        with pytest.raises(BodyFell, match="the run is over"):
            slave.step(fell.time + 1e-3, 1e-3)


def test_the_ssp_system_runs_in_fmpy_and_libcosim(body_fmu, ankle, tmp_path):
    path = ssp.write_ssp("myoleg", tmp_path / "myoleg.ssp", body_fmu, ankle, t_end=2.0, kp=50.0, kv=10.0)
    master = couple(body_fmu, ankle, "myoleg", 2.0, 1e-3, ankle_params=dict(kp=50.0, kv=10.0), angle="lean",
                    record=("theta_lean",))["theta_lean"]
    for simulate in (ssp.simulate_fmpy, ssp.simulate_libcosim):
        _, lean = simulate(path, 2.0, 1e-3, "theta_lean")
        assert np.max(np.abs(lean - master)) / np.max(np.abs(master)) < 0.03, simulate.__name__


def test_it_runs_offline(body_fmu, ankle, fmu_path, tmp_path):
    """Nothing is fetched at run time: the coupled MyoLeg and MuJoCo segment run in a
    network namespace with no interface but loopback (down)."""
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-n", "true"]).returncode != 0:
        pytest.skip("this machine does not allow `unshare -n` (an unprivileged container)")
    fmus = {"myoleg": body_fmu, **{name: build_fmu(name, tmp_path) for name in ("mujoco", "opensim")}}
    # One process a body, as `python -m reflexstance.bodies` runs them: a process that had
    # coupled all three in turn once aborted at interpreter exit ("corrupted double-linked
    # list", after its runs had completed); one or two bodies a process never did in 36 runs.
    for body, fmu in fmus.items():
        script = textwrap.dedent(f"""
            import socket, sys
            sys.path.insert(0, {str(fmu_path.parents[2] / 'python')!r})
            try:
                socket.create_connection(("1.1.1.1", 443), timeout=2)
                raise SystemExit("the network is reachable: the test would prove nothing")
            except OSError:
                pass
            from reflexstance.bodies import couple
            run = couple({str(fmu)!r}, {str(ankle)!r}, {body!r}, 1.5, 1e-3)
            assert run.fell_at is None
            print("offline ok")
        """)
        out = subprocess.run(["unshare", "-n", sys.executable, "-c", script], capture_output=True, text=True,
                             env={**os.environ, "NO_PROXY": "*"})
        assert out.returncode == 0 and "offline ok" in out.stdout, f"{body}: {out.stderr[-2000:]}"


def test_the_fmus_lean_and_its_velocity_are_the_models():
    # The FMU computes the lean per step from the rigid upper body (cheap); against the
    # model's own centre-of-mass sum, and its velocity against the lean's differences.
    here = os.path.dirname(myoleg_model.__file__)
    sys.path[:0] = [os.path.join(here, "fmu_sources"), here]  # as in the FMU's resources
    import MyoLegStanding

    slave = MyoLegStanding.MyoLegStanding(instance_name="check", resources=".")
    slave.setup_experiment(0.0, None, None)
    slave.exit_initialization_mode()
    assert slave._broken is None
    slave._set_moment("M_p", 20.0)
    worst, lean, omega = 0.0, [], []
    for k in range(300):
        slave.do_step(k * 1e-3, 1e-3)
        out = slave._out
        worst = max(worst, abs(myoleg_model.lean(slave.model, slave.data, slave.info)[0] - out["theta_lean"]))
        lean.append(out["theta_lean"])
        omega.append(out["omega_lean"])
    assert worst < 1e-14 and lean[-1] > 0.005  # pushed forward: leans forward
    lean, omega = np.array(lean), np.array(omega)
    central = (lean[2:] - lean[:-2]) / 2e-3
    assert np.max(np.abs(central - omega[1:-1])) < 0.01 * np.max(np.abs(omega))


def test_a_mujoco_warning_ends_the_run_instead_of_a_reset(body_fmu, tmp_path, monkeypatch):
    # A moment MuJoCo cannot integrate (its acceleration overflows): MuJoCo warns and would
    # reset the model and go on from the initial pose; the FMU ends the run there, with the
    # warning as the reason, and writes no MUJOCO_LOG.TXT into the working directory.
    monkeypatch.chdir(tmp_path)
    with open_body(body_fmu) as slave:
        slave.initialize(tolerance=None)
        slave.set(M_ank_l=1e14)
        with pytest.raises(BodyFell, match=r"MuJoCo warned mjWARN_BADQACC .*\(it would reset the model and go on\)"):
            slave.step(0.0, 1e-3)
        assert slave.fmu.getInteger([slave.vr["fell"]]) == [1]
        assert slave.get("fall_time") == [0.0]
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
