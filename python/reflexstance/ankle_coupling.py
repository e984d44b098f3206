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
from pathlib import Path

import numpy as np

from . import ssp
from .fmu import StanceFMU, fmu_path
from .runs import Run, Trace
from .signals import Push
from .slave import Slave

SOURCE = Path(__file__).resolve().parent / "fmu_sources" / "Pendulum.py"
BODY, ANKLE = "body", "ankle"
CONNECTIONS = ((BODY, "theta", ANKLE, "theta"), (BODY, "omega", ANKLE, "omega"), (ANKLE, "M_mus", BODY, "M_mus"))
#: What a coupled run records: (component, variable) -> its column.
SIGNALS = {(BODY, "theta"): "theta", (ANKLE, "M_mus"): "moment"}
# Tight enough that neither FMU's own integration error shows in the tables (h^2 at 0.1 ms
# with derivatives is ~1e-8 of the sway).
TOLERANCE = 1e-12
#: The push of the convergence table: 20 N.m for 0.1 s at 0.2 s (short runs, a clear sway).
PUSH = Push(20.0, 0.2, 0.1)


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


def reference(stance_fmu: str | Path, push: Push, t_end: float, h: float = 1e-3) -> Run:
    """ReflexStance.fmu (the whole model in one FMU) with the same push, at TOLERANCE."""
    n = round(t_end / h)
    on, off = round(push.onset / h), round((push.onset + push.duration) / h)
    trace = Trace("theta", "moment", master="ReflexStance.fmu")
    with StanceFMU(stance_fmu, name="reference") as stance:
        stance.initialize(tolerance=TOLERANCE)
        theta, moment = stance.get("theta", "M_mus")
        trace.add(0.0, theta=theta, moment=moment)
        for k in range(n):
            if k in (on, off):
                stance.set(M_p=push.amplitude if k == on else 0.0)
            stance.step(k * h, h)
            theta, moment = stance.get("theta", "M_mus")
            trace.accept((k + 1) * h, h, theta=theta, moment=moment)
    return trace.run()


def master(ankle_fmu: str | Path, pendulum_fmu: str | Path, push: Push, t_end: float, h: float,
           derivatives: bool, ankle_params: dict | None = None) -> Run:
    """fmpy master (module text); `h` must divide the push edges."""
    n = round(t_end / h)
    ankle = StanceFMU(ankle_fmu, name=ANKLE)
    body = Slave(pendulum_fmu, BODY)
    try:
        body.initialize(tolerance=None, **push.pendulum_parameters())
        ankle.initialize(tolerance=TOLERANCE, **(ankle_params or {}))
        trace = Trace("theta", "moment", master="fmpy, Taylor inputs (order 2)" if derivatives else "fmpy, held inputs")
        for k in range(n + 1):
            t = k * h
            th, om = body.get("theta", "omega")
            ankle.set(theta=th, omega=om)
            (m,) = ankle.get("M_mus")
            if k == 0:
                trace.add(t, theta=th, moment=m)
            else:
                trace.accept(t, h, theta=th, moment=m)
            if k == n:
                break
            body.set(M_mus=m, dM_mus=0.0, ddM_mus=0.0)
            if derivatives:
                (alpha,) = body.get("alpha")
                ankle.set_derivatives(1, theta=om, omega=alpha)
                ankle.set_derivatives(2, theta=alpha)
                (dm,) = ankle.derivatives(1, "M_mus")
                body.set(dM_mus=dm)
                (jerk,) = body.get("jerk")
                ankle.set_derivatives(2, omega=jerk)
                (ddm,) = ankle.derivatives(2, "M_mus")
                body.set(ddM_mus=ddm)
            body.step(t, h)
            ankle.step(t, h)
        return trace.run()
    finally:
        ankle.free()
        body.free()


def write_ssp(path: str | Path, ankle_fmu: str | Path, pendulum_fmu: str | Path, push: Push, t_end: float) -> Path:
    """An SSP 1.0 archive of the body and the actuator (the connections above)."""
    return ssp.write_system_ssp(
        path, "PendulumWithReflexAnkle", "An independent pendulum body actuated by ReflexAnkle.fmu",
        [(BODY, "resources/Pendulum.fmu", (("M_mus", "input"), ("theta", "output"), ("omega", "output")),
          push.pendulum_parameters()),
         (ANKLE, "resources/ReflexAnkle.fmu", (("theta", "input"), ("omega", "input"), ("M_mus", "output")), {})],
        CONNECTIONS, {"resources/Pendulum.fmu": pendulum_fmu, "resources/ReflexAnkle.fmu": ankle_fmu}, t_end)


def simulate_libcosim(ssp_file: str | Path, t_end: float, h: float) -> Run:
    """The SSP file through libcosim's fixed-step algorithm (held values), rows at 0, h, .., t_end."""
    run = ssp.simulate_libcosim(ssp_file, t_end, h, list(SIGNALS), master="libcosim fixed step (held)")
    run.columns = {column: run.columns[f"{c}.{v}"] for (c, v), column in SIGNALS.items()}
    return run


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


def convergence(stance_fmu: str | Path, ankle_fmu: str | Path, work: str | Path,
                steps=(1e-3, 5e-4, 2e-4, 1e-4), push: Push = PUSH, t_end: float = 1.5) -> dict:
    """Every master at every step against `reference`: {"reference": Run, "steps": steps,
    "errors": {master: [error per step]}, "fitted_order": {master: slope}, "first": {master:
    its Run at steps[0]}, "push": push}."""
    pendulum = build_pendulum(work)
    ref = reference(stance_fmu, push, t_end)
    ssp_file = write_ssp(Path(work) / "pendulum_ankle.ssp", ankle_fmu, pendulum, push, t_end)
    masters = {
        "fmpy, held inputs": lambda h: master(ankle_fmu, pendulum, push, t_end, h, False),
        "fmpy, Taylor inputs (order 2)": lambda h: master(ankle_fmu, pendulum, push, t_end, h, True),
        "libcosim, fixed step (held)": lambda h: simulate_libcosim(ssp_file, t_end, h),
    }
    errors, first = {}, {}
    for name, run in masters.items():
        runs = [run(h) for h in steps]
        first[name] = runs[0]
        errors[name] = [error(r, ref) for r in runs]
    return dict(reference=ref, steps=tuple(steps), errors=errors, first=first, push=push,
                fitted_order={name: fitted_order(steps, errs) for name, errs in errors.items()})


def report(stance_fmu: str | Path, ankle_fmu: str | Path, png: str | Path, work: str | Path,
           steps=(1e-3, 5e-4, 2e-4, 1e-4), push: Push = PUSH, t_end: float = 1.5) -> str:
    """The convergence table (Markdown) of docs/coupling.md, its figure written to `png`:
    `python -m reflexstance.ankle_coupling` (see `main`)."""
    from . import report as write

    study = convergence(stance_fmu, ankle_fmu, work, steps, push, t_end)
    write.ankle_convergence_figure(study, png)
    return write.ankle_convergence_table(study)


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
