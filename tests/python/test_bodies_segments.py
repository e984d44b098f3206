"""The paper's single-segment body built in MuJoCo (MJCF) and in OpenSim (its API), each a
pythonfmu FMU, balanced by ReflexAnkle.fmu: both converge to ReflexStance.fmu's push
response as the communication step shrinks (held inputs: order 1), agree with each other,
run as SSP systems in fmpy and libcosim, refuse non-finite moments, and end the run when
the body falls."""
import math

import numpy as np
import pytest

from bodies_support import require_bodies

require_bodies()

from reflexstance.bodies import Push, build_fmu, couple, error, open_body, reference  # noqa: E402
from reflexstance.bodies import ssp  # noqa: E402
from reflexstance.runs import BodyFell  # noqa: E402

T_END = 2.0


@pytest.fixture(scope="module")
def bodies(tmp_path_factory):
    dest = tmp_path_factory.mktemp("bodies")
    return {name: build_fmu(name, dest) for name in ("mujoco", "opensim")}


@pytest.fixture(scope="module")
def ankle(fmu_path):
    return fmu_path.with_name("ReflexAnkle.fmu")


@pytest.fixture(scope="module")
def ref(fmu_path):
    return reference(Push(), T_END, 1e-3, stance_fmu=fmu_path)


@pytest.fixture(scope="module")
def runs(bodies, ankle):
    return {(name, h): couple(path, ankle, name, T_END, h) for name, path in bodies.items() for h in (1e-3, 5e-4)}


@pytest.mark.parametrize("body", ["mujoco", "opensim"])
def test_converges_to_reflexstance_at_order_one(body, runs, ref):
    e1, e2 = error(runs[body, 1e-3], ref), error(runs[body, 5e-4], ref)
    # The pendulum written in Python gives 5.96e-3 at 1 ms (docs/coupling.md): the held
    # inputs' error, not the body's.
    assert 3e-3 < e1 < 1e-2, e1
    order = math.log(e1 / e2) / math.log(2)
    assert 0.9 < order < 1.1, (e1, e2, order)


def test_mujoco_and_opensim_give_one_answer(runs, ref):
    # Same held moments, two multibody engines (MuJoCo's RK4 on 0.1 ms substeps, OpenSim's
    # error-controlled integrator at accuracy 1e-9): the same motion far below the coupling error.
    for h in (1e-3, 5e-4):
        a, b = runs["mujoco", h]["theta"], runs["opensim", h]["theta"]
        assert np.max(np.abs(a - b)) / np.max(np.abs(ref["theta"])) < 1e-6


@pytest.mark.parametrize("body", ["mujoco", "opensim"])
def test_the_ssp_system_runs_in_fmpy_and_libcosim(body, bodies, ankle, runs, tmp_path):
    path = ssp.write_ssp(body, tmp_path / f"{body}.ssp", bodies[body], ankle, t_end=T_END, kp=50.0, kv=10.0)
    master = runs[body, 1e-3]["theta"]
    peak = np.max(np.abs(master))
    for simulate in (ssp.simulate_fmpy, ssp.simulate_libcosim):
        time, theta = simulate(path, T_END, 1e-3)
        assert len(time) == len(master)
        # Jacobi exchange (the ankle sees the angle of the previous point): the same order,
        # a different constant.
        assert np.max(np.abs(theta - master)) / peak < 1e-2, simulate.__name__


@pytest.mark.parametrize("body", ["mujoco", "opensim"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_moment_is_refused_with_the_reason(body, bad, bodies):
    with open_body(bodies[body]) as slave:
        slave.initialize(tolerance=None, theta_0=0.01)
        slave.set(M_mus=5.0)
        slave.step(0.0, 1e-3)
        before = slave.get("theta", "omega")
        for name in ("M_mus", "M_p"):
            n = len(slave.messages)
            slave.set(**{name: bad})
            logged = slave.messages[n:]
            assert any(status == 3 and f"{name} = {bad} refused: a moment must be finite" in m for status, m in logged), logged
        assert slave.get("M_mus", "M_p") == [5.0, 0.0]  # the previous values kept
        assert "M_p = " in slave.fmu.getString([slave.vr["message"]])[0].decode()
        # No step is taken while a refused value stands: fmi2Discard naming it, state unchanged.
        with pytest.raises(BodyFell, match="not taken: M_mus = .* refused.*M_p = .* refused"):
            slave.step(1e-3, 1e-3)
        assert slave.get("theta", "omega") == before
        slave.set(M_mus=5.0, M_p=0.0)
        slave.step(1e-3, 1e-3)  # finite values again: the body goes on
        assert slave.get("theta")[0] > before[0]
        assert slave.fmu.getInteger([slave.vr["fell"]]) == [0]


@pytest.mark.parametrize("body", ["mujoco", "opensim"])
def test_parameters_it_cannot_build_are_reported(body, bodies):
    with open_body(bodies[body]) as slave:
        slave.initialize(tolerance=None, inertia=50.0)  # < m l^2 = 80 kg.m2
        assert any(status == 3 and "inertia = 50" in m and "must exceed mass * l_com^2" in m for status, m in slave.messages)
        with pytest.raises(BodyFell, match="could not be built"):
            slave.step(0.0, 1e-3)


@pytest.mark.parametrize("body", ["mujoco", "opensim"])
def test_a_fall_ends_the_run_with_its_time(body, bodies):
    with open_body(bodies[body]) as slave:
        slave.initialize(tolerance=None, theta_fall=0.1)
        slave.set(M_p=500.0)
        fell = None
        for k in range(2000):
            try:
                slave.step(k * 1e-3, 1e-3)
            except BodyFell as e:
                fell = e
                break
        assert fell is not None and "reached theta_fall = 0.1 rad" in str(fell), fell
        assert slave.fmu.getInteger([slave.vr["fell"]]) == [1]
        (fall_time,) = slave.get("fall_time")
        assert fall_time == pytest.approx(fell.time)
        # I theta'' = 500 N.m (+ gravity): theta = 0.1 rad after ~0.2 s at the most.
        assert 0.1 < fall_time < 0.25
        assert slave.fmu.getRealStatus(2) == pytest.approx(fall_time)  # fmi2LastSuccessfulTime
        with pytest.raises(BodyFell, match="the run is over"):
            slave.step(fall_time + 1e-3, 1e-3)


def test_the_mujoco_segment_is_the_pendulum_of_appendix_a(bodies):
    # Free fall from theta_0 without moments against the pendulum's own RK4 at 1e-5 s:
    # I theta'' = m g l sin(theta), I = 121.6, m = 80, l = 1, g = 9.81.
    with open_body(bodies["mujoco"]) as slave:
        slave.initialize(tolerance=None, theta_0=0.02)
        for k in range(500):
            slave.step(k * 1e-3, 1e-3)
        theta = slave.get("theta", "omega")
    th, om, dt = 0.02, 0.0, 1e-5

    def f(th, om):
        return om, 80 * 9.81 * math.sin(th) / 121.6

    for _ in range(50000):
        a1, b1 = f(th, om)
        a2, b2 = f(th + dt / 2 * a1, om + dt / 2 * b1)
        a3, b3 = f(th + dt / 2 * a2, om + dt / 2 * b2)
        a4, b4 = f(th + dt * a3, om + dt * b3)
        th, om = th + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4), om + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
    assert theta == pytest.approx([th, om], rel=1e-9)


def test_the_command_line_writes_csv_and_figure_and_says_whether_it_stood(ankle, tmp_path):
    import csv
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "reflexstance.bodies", "mujoco", "--stop", "3", "--out-dir", str(tmp_path),
                          "--ankle", str(ankle), "--fmu-dir", str(tmp_path / "fmu")],
                         capture_output=True, text=True, cwd=str(ankle.parents[2] / "python"))
    assert out.returncode == 0, out.stderr
    # The reference push on the paper's body: 0.0953 deg at 1.362 s (resources/reference).
    assert "peak sway +0.09" in out.stdout and "at t = 1.36" in out.stdout and "stood: yes" in out.stdout, out.stdout
    with open(tmp_path / "mujoco.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:4] == ["time", "theta", "omega", "M_mus"] and len(rows) == 3002
    assert (tmp_path / "mujoco.png").stat().st_size > 10000
    bad = subprocess.run([sys.executable, "-m", "reflexstance.bodies", "mujoco", "--step", "3e-3", "--stop", "3"],
                         capture_output=True, text=True, cwd=str(ankle.parents[2] / "python"))
    assert bad.returncode == 2 and "not on the communication grid" in bad.stderr


def test_the_interface_stiffness_cuts_the_coupling_error(bodies, ankle, ref):
    # ReflexAnkle's dM_mus/dtheta (fmi2GetDirectionalDerivative) handed to the MuJoCo
    # segment makes the held moment follow the body over the step: the error of the held
    # coupling falls by a third at every step (the rest is the muscles' own change of the
    # moment over the step, which only output derivatives carry: docs/coupling.md).
    peak = np.max(np.abs(ref["theta"]))
    for h in (1e-3, 5e-3):
        errors = []
        for stiffness in (False, True):
            theta = couple(bodies["mujoco"], ankle, "mujoco", T_END, h, stiffness=stiffness)["theta"]
            errors.append(np.max(np.abs(theta - ref["theta"][:: round(h / 1e-3)])) / peak)
        assert errors[1] < 0.75 * errors[0], (h, errors)
