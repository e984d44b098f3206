"""ReflexAnkle.fmu (the reflex-controlled ankle muscles alone) driving an independently
written body: the pendulum FMU of fmu_sources/Pendulum.py (pythonfmu),

    I theta'' = M_p(t) + M_mus + m g l sin(theta),

coupled at a fixed communication step h. Coupled so, it is the stance model again: as h
shrinks the coupled theta(t) converges to ReflexStance.fmu's (`reference`), which is the
check that ReflexAnkle is the same muscle-and-reflex model.

Signals: pendulum.theta -> ankle.theta, pendulum.omega -> ankle.omega,
ankle.M_mus -> pendulum.M_mus.

Masters:
* `master(..., derivatives=False)`: fmpy, at each communication point t: the pendulum's
  theta, omega (states) go to the actuator (fmi2SetReal: held over the step), the actuator's
  M_mus at t (direct feedthrough: the tendons feel the new angle) goes to the pendulum (held),
  both step. Each side sees the other's signal held: error O(h).
* `master(..., derivatives=True)`: the same exchange, plus Taylor polynomials over the step:
  theta' = omega, theta'' = alpha, omega' = alpha, omega'' = jerk from the pendulum (alpha,
  jerk: its outputs at t) into the actuator (fmi2SetRealInputDerivatives), and M_mus', M_mus''
  from the actuator (fmi2GetRealOutputDerivatives) into the pendulum (its dM_mus, ddM_mus
  inputs: pythonfmu has no input derivatives). The order of the calls resolves the
  feedthrough: M_mus (needs theta) -> alpha (needs M_mus) -> M_mus' (needs theta') -> jerk
  (needs M_mus') -> M_mus'' (needs theta'', omega'). Error O(h^2) (local O(h^3)).
* `simulate_libcosim`: the same system as an SSP file through libcosim's fixed-step
  algorithm (held values, exchanged after each step).

`convergence_table` gives the error against the reference for a list of steps.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fmu import StanceFMU, fmu_path

SOURCE = Path(__file__).resolve().parent / "fmu_sources" / "Pendulum.py"
BODY, ANKLE = "body", "ankle"
CONNECTIONS = ((BODY, "theta", ANKLE, "theta"), (BODY, "omega", ANKLE, "omega"), (ANKLE, "M_mus", BODY, "M_mus"))
# Tight enough that neither FMU's own integration error shows in the tables (h^2 at 0.1 ms
# with derivatives is ~1e-8 of the sway).
TOLERANCE = 1e-12


@dataclass
class Push:
    amplitude: float = 20.0
    onset: float = 0.2
    duration: float = 0.1

    def pendulum_parameters(self) -> dict:
        return dict(push_amplitude=self.amplitude, push_onset=self.onset, push_duration=self.duration)


def ankle_fmu_path(path: str | Path | None = None) -> Path:
    """ReflexAnkle.fmu: `path`, else beside the stance FMU ($REFLEXSTANCE_FMU or target/fmu)."""
    chosen = Path(path) if path else fmu_path().with_name("ReflexAnkle.fmu")
    if not chosen.is_file():
        raise FileNotFoundError(f"ReflexAnkle.fmu not found at {chosen}: `cargo run --release -- pack` writes it")
    return chosen


def build_pendulum(dest: str | Path = "target/fmu") -> Path:
    """Builds Pendulum.fmu into `dest` and returns its path."""
    from pythonfmu.builder import FmuBuilder

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(SOURCE, dest=dest, canGetAndSetFMUstate=True))


@dataclass
class Run:
    time: np.ndarray   # communication points [s]
    theta: np.ndarray  # body angle there [rad]
    moment: np.ndarray  # M_mus there [N.m]
    h: float
    master: str


def reference(stance_fmu: str | Path, push: Push, t_end: float, h: float = 1e-3) -> Run:
    """ReflexStance.fmu (the whole model in one FMU) with the same push, at TOLERANCE."""
    n = round(t_end / h)
    on, off = round(push.onset / h), round((push.onset + push.duration) / h)
    theta, moment = [0.0], [0.0]
    with StanceFMU(stance_fmu, name="reference") as stance:
        stance.initialize(tolerance=TOLERANCE)
        theta[0], moment[0] = stance.get("theta", "M_mus")
        for k in range(n):
            if k in (on, off):
                stance.set(M_p=push.amplitude if k == on else 0.0)
            stance.step(k * h, h)
            t, m = stance.get("theta", "M_mus")
            theta.append(t)
            moment.append(m)
    return Run(np.arange(n + 1) * h, np.array(theta), np.array(moment), h, "ReflexStance.fmu")


def master(ankle_fmu: str | Path, pendulum_fmu: str | Path, push: Push, t_end: float, h: float,
           derivatives: bool, ankle_params: dict | None = None) -> Run:
    """fmpy master (module text); `h` must divide the push edges."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from .fmu import extracted

    n = round(t_end / h)
    ankle = StanceFMU(ankle_fmu, name=ANKLE)
    md = read_model_description(str(pendulum_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    body = FMU2Slave(guid=md.guid, unzipDirectory=extracted(Path(pendulum_fmu)),
                     modelIdentifier=md.coSimulation.modelIdentifier, instanceName=BODY)

    def body_set(**values):
        body.setReal([vr[k] for k in values], [float(v) for v in values.values()])

    def body_get(*names):
        return body.getReal([vr[k] for k in names])

    try:
        body.instantiate()
        body.setupExperiment(startTime=0.0)
        body_set(**push.pendulum_parameters())
        body.enterInitializationMode()
        body.exitInitializationMode()
        ankle.initialize(tolerance=TOLERANCE, **(ankle_params or {}))
        theta, moment = [], []
        for k in range(n + 1):
            t = k * h
            th, om = body_get("theta", "omega")
            ankle.set(theta=th, omega=om)
            (m,) = ankle.get("M_mus")
            theta.append(th)
            moment.append(m)
            if k == n:
                break
            body_set(M_mus=m, dM_mus=0.0, ddM_mus=0.0)
            if derivatives:
                (alpha,) = body_get("alpha")
                ankle.set_derivatives(1, theta=om, omega=alpha)
                ankle.set_derivatives(2, theta=alpha)
                (dm,) = ankle.derivatives(1, "M_mus")
                body_set(dM_mus=dm)
                (jerk,) = body_get("jerk")
                ankle.set_derivatives(2, omega=jerk)
                (ddm,) = ankle.derivatives(2, "M_mus")
                body_set(ddM_mus=ddm)
            body.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            ankle.step(t, h)
        name = "fmpy, Taylor inputs (order 2)" if derivatives else "fmpy, held inputs"
        return Run(np.arange(n + 1) * h, np.array(theta), np.array(moment), h, name)
    finally:
        ankle.free()
        body.terminate()
        body.freeInstance()


def write_ssp(path: str | Path, ankle_fmu: str | Path, pendulum_fmu: str | Path, push: Push, t_end: float) -> Path:
    """An SSP 1.0 archive of the body and the actuator (the connections above)."""
    from .coupling import write_system_ssp

    return write_system_ssp(
        path, "PendulumWithReflexAnkle", "An independent pendulum body actuated by ReflexAnkle.fmu",
        [(BODY, "resources/Pendulum.fmu", (("M_mus", "input"), ("theta", "output"), ("omega", "output")),
          push.pendulum_parameters()),
         (ANKLE, "resources/ReflexAnkle.fmu", (("theta", "input"), ("omega", "input"), ("M_mus", "output")), {})],
        CONNECTIONS, {"resources/Pendulum.fmu": pendulum_fmu, "resources/ReflexAnkle.fmu": ankle_fmu}, t_end)


def simulate_libcosim(ssp: str | Path, t_end: float, h: float) -> Run:
    """The SSP file through libcosim's fixed-step algorithm (held values)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    work = Path(tempfile.mkdtemp(prefix="reflexankle-ssp-"))
    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(work)
        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_ssp_file(str(work), step_size=round(h * 1e9))
        indices = {info.name.decode(): info.index for info in execution.slave_infos()}
        n = round(t_end / h)
        observer = CosimObserver.create_time_series(buffer_size=n + 10)
        execution.add_observer(observer)
        refs = {}
        for comp, name in ((BODY, "theta"), (ANKLE, "M_mus")):
            variables = {v.name.decode(): v.reference for v in execution.slave_variables(indices[comp])}
            refs[comp] = variables[name]
            observer.start_time_series(indices[comp], variables[name], CosimVariableType.REAL)
        # The observer samples the start of each step: n + 1 steps give the points 0 .. n h.
        if not execution.step(n + 1):
            raise RuntimeError("libcosim failed to step the system")

        def series(comp):
            # libcosimpy 0.0.6 returns one sample fewer than sample_count asks for.
            vals = observer.time_series_real_samples(indices[comp], refs[comp], from_step=0, sample_count=n + 2)
            return np.asarray(vals[1], float)[: n + 1], np.asarray(vals[2], float)[: n + 1]

        steps, theta = series(BODY)
        _, moment = series(ANKLE)
        return Run(np.asarray(steps, float) * h, theta, moment, h, "libcosim fixed step (held)")
    finally:
        shutil.rmtree(work, ignore_errors=True)


def error(run: Run, ref: Run) -> float:
    """max |theta - theta_ref| over the reference's communication points, relative to the
    reference's peak |theta|."""
    stride = round(ref.h / run.h)
    theta = run.theta[::stride][: len(ref.theta)]
    if len(theta) != len(ref.theta) or not np.allclose(run.time[::stride][: len(ref.time)], ref.time):
        raise ValueError("the run does not cover the reference's communication points")
    return float(np.max(np.abs(theta - ref.theta)) / np.max(np.abs(ref.theta)))


def orders(steps, errors) -> list[float]:
    """Observed order between consecutive steps: log(e1/e2) / log(h1/h2)."""
    return [math.log(errors[i] / errors[i + 1]) / math.log(steps[i] / steps[i + 1]) for i in range(len(steps) - 1)]


def fitted_order(steps, errors) -> float:
    """Least-squares slope of log(error) against log(h)."""
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


def report(stance_fmu: str | Path, ankle_fmu: str | Path, png: str | Path, work: str | Path,
           steps=(1e-3, 5e-4, 2e-4, 1e-4), push: Push = Push(), t_end: float = 1.5) -> str:
    """The convergence table (Markdown) of docs/coupling.md and its figure: `python -m
    reflexstance.ankle_coupling` (see `main`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pendulum = build_pendulum(work)
    ref = reference(stance_fmu, push, t_end)
    ssp = write_ssp(Path(work) / "pendulum_ankle.ssp", ankle_fmu, pendulum, push, t_end)
    masters = {
        "fmpy, held inputs": lambda h: master(ankle_fmu, pendulum, push, t_end, h, False),
        "fmpy, Taylor inputs (order 2)": lambda h: master(ankle_fmu, pendulum, push, t_end, h, True),
        "libcosim, fixed step (held)": lambda h: simulate_libcosim(ssp, t_end, h),
    }
    errors, first = {}, {}
    for name, run in masters.items():
        runs = [run(h) for h in steps]
        first[name] = runs[0]
        errors[name] = [error(r, ref) for r in runs]
    lines = ["| h [ms] | " + " | ".join(masters) + " |", "|---|" + "---|" * len(masters)]
    for i, h in enumerate(steps):
        lines.append(f"| {h * 1e3:g} | " + " | ".join(f"{errors[n][i]:.2e}" for n in masters) + " |")
    lines.append("| fitted order | " + " | ".join(f"{fitted_order(steps, errors[n]):.2f}" for n in masters) + " |")

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    ax1.plot(ref.time, np.degrees(ref.theta), "k", lw=2.5, label="ReflexStance.fmu (reference)")
    for name, style in zip(masters, ("C0--", "C1:", "C2-.")):
        r = first[name]
        ax1.plot(r.time, np.degrees(r.theta), style, lw=1.2, label=f"{name}, h = {steps[0] * 1e3:g} ms")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("theta [deg]")
    ax1.set_title(f"push {push.amplitude:g} N.m at {push.onset:g} s for {push.duration * 1e3:g} ms")
    ax1.legend(fontsize=8)
    for name, marker in zip(masters, "oso"):
        ax2.loglog(np.array(steps) * 1e3, errors[name], marker + "-", label=name)
    ax2.set_xlabel("communication step h [ms]")
    ax2.set_ylabel("max |theta - theta_ref| / max |theta_ref|")
    ax2.set_title("coupled vs ReflexStance.fmu")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    return "\n".join(lines)


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description="ReflexAnkle coupled with a pythonfmu pendulum: convergence table and figure")
    parser.add_argument("--stance", default="target/fmu/ReflexStance.fmu")
    parser.add_argument("--ankle", default="target/fmu/ReflexAnkle.fmu")
    parser.add_argument("--png", default="docs/img/ankle_coupling.png")
    parser.add_argument("--work", default="target/fmu")
    args = parser.parse_args()
    print(report(args.stance, args.ankle, args.png, args.work))


if __name__ == "__main__":
    main()
