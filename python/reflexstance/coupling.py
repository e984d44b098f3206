"""ReflexStance coupled with the ankle-exoskeleton FMU (AnkleExo.fmu, pythonfmu).

Signals: stance.theta -> exo.theta, stance.omega -> exo.omega, exo.M -> stance.M_p, with
M = push(t) - K theta - B omega (the platform push lives in the exo FMU, so the same
system runs in every master).

Four ways to run it:
(a) `write_ssp` + `simulate_ssp_fmpy`: an SSP 1.0 file (SystemStructure.ssd +
    resources/*.fmu, parameters as inline ParameterBindings) run by fmpy.ssp.simulation.
    simulate_ssp (a fixed-step Jacobi loop; what fmpy does with the file: `reflexstance.ssp`).
(b) `master`: a Python master with FMU-state rollback. Each macro step saves both FMU
    states, steps the stance FMU with the held coupling torque, updates the exo, and
    accepts if the coupling torque changed by at most `tolerance` (feedback part only:
    the push's own edges are known events and are stepped onto exactly); else restores
    both states and retries with half the step. Steps grow again (x2) after easy steps.
    Times are integer multiples of h_min, so no drift.
(c) `simulate_libcosim`: the same SSP file through libcosim (libcosimpy), fixed step.
(d) `master_taylor`: Gauss-Seidel with the exo's moment extrapolated by its Taylor
    polynomial over each step, from the stance's output derivatives
    (fmi2GetRealOutputDerivatives) into its continuous input M_ext
    (fmi2SetRealInputDerivatives): order p + 1 with derivatives of order p.

Reference: `monolithic_reference` (`reflexstance.reference`), the independent jitcdde model
with the PD moment inside its equation of motion; `coupling_error` measures against it.
`convergence_study` (`python -m reflexstance.coupling`) runs every master at every step and
`reflexstance.report` writes its table and figure. The results are `Run`s (`Coupled` is the
same class): columns theta, omega and torque (exo.M, what stance.M_p is set to next).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from . import ssp
from .fmu import StanceFMU, fmu_path, run
from .reference import monolithic_reference  # noqa: F401  (part of this module's interface)
from .runs import Run, Trace
from .signals import Push
from .slave import Slave
from .ssp import ssp_parameter_set, write_system_ssp  # noqa: F401  (part of this module's interface)

STANCE, EXO = "stance", "exo"
STANCE_CONNECTORS = (("M_p", "input"), ("theta", "output"), ("omega", "output"))
EXO_CONNECTORS = (("theta", "input"), ("omega", "input"), ("M", "output"))
CONNECTIONS = ((STANCE, "theta", EXO, "theta"), (STANCE, "omega", EXO, "omega"), (EXO, "M", STANCE, "M_p"))
#: What a coupled run records: (component, variable) -> its column.
SIGNALS = {(STANCE, "theta"): "theta", (STANCE, "omega"): "omega", (EXO, "M"): "torque"}
#: A coupled run: the one `Run` of the package, its columns theta, omega, torque.
Coupled = Run


def write_ssp(path: str | Path, stance_fmu: str | Path, exo_fmu: str | Path, stance_params: Mapping[str, float],
              exo_params: Mapping[str, float], t_end: float = 10.0, h: float = 1e-3) -> Path:
    """Writes an SSP 1.0 archive: SystemStructure.ssd + resources/ReflexStance.fmu, AnkleExo.fmu."""
    return write_system_ssp(
        path, "StanceWithExoskeleton", "ReflexStance with an ankle exoskeleton PD controller",
        [(STANCE, "resources/ReflexStance.fmu", STANCE_CONNECTORS, stance_params),
         (EXO, "resources/AnkleExo.fmu", EXO_CONNECTORS, exo_params)],
        CONNECTIONS, {"resources/ReflexStance.fmu": stance_fmu, "resources/AnkleExo.fmu": exo_fmu}, t_end)


def _renamed(run: Run) -> Run:
    run.columns = {column: run.columns[f"{c}.{v}"] for (c, v), column in SIGNALS.items()}
    return run


def simulate_ssp_fmpy(ssp_file: str | Path, t_end: float, h: float) -> Run:
    """The SSP file through fmpy's simulate_ssp; the row at t = 0 is the upright start (all
    zero)."""
    return _renamed(ssp.simulate_fmpy(ssp_file, t_end, h, list(SIGNALS)))


def simulate_libcosim(ssp_file: str | Path, t_end: float, h: float) -> Run:
    """The SSP file through libcosim's fixed-step algorithm (its SSP parser applies the
    inline ParameterBindings), rows at 0, h, .., t_end. Raises RuntimeError with libcosim's
    message on failure."""
    return _renamed(ssp.simulate_libcosim(ssp_file, t_end, h, list(SIGNALS)))


# ------------------------------------------------------------------ Python masters


def _exo(exo_fmu, K: float, B: float, push: Push) -> Slave:
    exo = Slave(exo_fmu, EXO)
    exo.initialize(tolerance=None, K=K, B=B, **push.exo_parameters())
    return exo


def master(stance_fmu, exo_fmu, stance_params: Mapping[str, float], K: float, B: float, push: Push,
           t_end: float, h_max: float, h_min: float | None = None, tolerance: float = math.inf) -> Coupled:
    """Gauss-Seidel master with rollback. tolerance = inf: plain fixed steps of h_max.
    h_max must be h_min times a power of two; push edges must be multiples of h_min."""
    h_min = h_max if h_min is None else h_min
    ratio = round(h_max / h_min)
    if ratio < 1 or ratio & (ratio - 1) or abs(ratio * h_min - h_max) > 1e-12:
        raise ValueError(f"h_max / h_min = {h_max / h_min} is not a power of two")
    n_end = round(t_end / h_min)
    edges = {round(push.onset / h_min), round((push.onset + push.duration) / h_min)}
    for e, t in zip(sorted(edges), sorted([push.onset, push.onset + push.duration])):
        if abs(e * h_min - t) > 1e-9:
            raise ValueError(f"push edge {t} is not a multiple of h_min = {h_min}")
    stance = StanceFMU(stance_fmu, name=STANCE)
    exo = _exo(exo_fmu, K, B, push)
    try:
        stance.initialize(**stance_params)
        theta, omega = stance.get("theta", "omega")
        exo.set(theta=theta, omega=omega)
        (torque,) = exo.get("M")
        out = Trace("theta", "omega", "torque", master=f"python master, tolerance {tolerance:g}")
        out.add(0.0, theta=theta, omega=omega, torque=torque)
        n, width = 0, ratio
        while n < n_end:
            width = min(width, n_end - n)
            nxt = [e for e in edges if n < e < n + width]
            if nxt:
                width = min(nxt) - n  # land on the push edge
            t, h = n * h_min, width * h_min
            saved = (stance.get_state(), exo.get_state())
            stance.set(M_p=torque)
            stance.step(t, h)
            theta, omega = stance.get("theta", "omega")
            exo.step(t, h)
            exo.set(theta=theta, omega=omega)
            (new_torque,) = exo.get("M")
            feedback_change = abs((new_torque - torque) - (push.at(t + h) - push.at(t)))
            if feedback_change > tolerance and width > 1:
                stance.set_state(saved[0])
                exo.set_state(saved[1])
                width //= 2
                out.rejected += 1
            else:
                n += width
                torque = new_torque
                out.accept(n * h_min, h, theta=theta, omega=omega, torque=torque)
                if feedback_change < tolerance / 4 and width < ratio:
                    width *= 2
            stance.free_state(saved[0])
            exo.free_state(saved[1])
    finally:
        stance.free()
        exo.free()
    return out.run()


def master_taylor(stance_fmu, exo_fmu, stance_params: Mapping[str, float], K: float, B: float, push: Push,
                  t_end: float, h: float, order: int = 1) -> Coupled:
    """Gauss-Seidel master with input extrapolation of the given Taylor `order` (0: the
    coupling torque held over each step, as `master` does; 1: a ramp; 2: a parabola).

    The exo's moment goes to the stance's continuous moment input M_ext (M_p, the discrete
    push input, takes no derivatives). At each communication point t_k, after the exo has
    seen theta(t_k), omega(t_k):
      M_k = exo.M                      -> stance.M_ext by fmi2SetReal,
      theta', omega' at t_k            <- fmi2GetRealOutputDerivatives(order 1) of the stance,
      M'_k                             -> fmi2SetRealInputDerivatives(M_ext, order 1),
      theta'', omega'' at t_k          <- fmi2GetRealOutputDerivatives(order 2),
      M''_k                            -> fmi2SetRealInputDerivatives(M_ext, order 2),
    then both FMUs step over [t_k, t_k + h]. The order matters: omega' depends on M_ext and
    omega'' on M_ext' (the stance's output derivatives are those of its current inputs), so
    each derivative is read after the lower ones were set, and the loop through the exo's
    direct feedthrough is resolved order by order, exactly.

    The exo (pythonfmu) has no derivatives of its own, so M' and M'' are its feedthrough
    differentiated along the stance's Taylor curve c(s) = x + s x' + s^2/2 x'' (x = theta,
    omega), by central differences in s with s = +-h: exact up to rounding for an exo that
    is linear in its inputs, as the PD controller is, and O(h^2) otherwise. The push (the
    exo's own time dependence) is piecewise constant, with its edges on communication
    points, so it has no derivative to add. Extrapolating with the derivatives of order p
    makes the coupling error O(h^(p+1)) (measured: tests/python/test_coupling_derivatives.py).
    """
    if order not in (0, 1, 2):
        raise ValueError(f"order = {order}: this master extrapolates with orders 0, 1 or 2")
    n_end = round(t_end / h)
    for edge in (push.onset, push.onset + push.duration):
        if abs(round(edge / h) * h - edge) > 1e-9:
            raise ValueError(f"push edge {edge} is not a multiple of h = {h}")
    stance = StanceFMU(stance_fmu, name=STANCE)
    exo = _exo(exo_fmu, K, B, push)

    def exo_moment(theta, omega):
        exo.set(theta=theta, omega=omega)
        return exo.get("M")[0]

    try:
        stance.initialize(**stance_params)
        theta, omega = stance.get("theta", "omega")
        torque = exo_moment(theta, omega)
        out = Trace("theta", "omega", "torque", master=f"python master, Taylor order {order}")
        out.add(0.0, theta=theta, omega=omega, torque=torque)
        for k in range(n_end):
            t = k * h
            stance.set(M_ext=torque)
            curve = [(0.0, 0.0), (0.0, 0.0)]  # (theta, omega) derivatives of order 1 and 2
            for j in range(1, order + 1):
                curve[j - 1] = tuple(stance.derivatives(j, "theta", "omega"))

                def along(s):
                    return [x + s * d1 + 0.5 * s * s * d2 for x, d1, d2 in zip((theta, omega), *curve)]

                m_plus, m_minus = exo_moment(*along(h)), exo_moment(*along(-h))
                if j == 1:
                    derivative = (m_plus - m_minus) / (2 * h)
                else:
                    derivative = (m_plus - 2 * torque + m_minus) / (h * h)
                stance.set_derivatives(j, M_ext=derivative)
            exo.set(theta=theta, omega=omega)  # back from the difference quotients
            stance.step(t, h)
            theta, omega = stance.get("theta", "omega")
            exo.step(t, h)
            torque = exo_moment(theta, omega)
            out.accept((k + 1) * h, h, theta=theta, omega=omega, torque=torque)
    finally:
        stance.free()
        exo.free()
    return out.run()


def no_exoskeleton(stance_fmu, stance_params, push: Push, t_end: float, h: float):
    """The same push straight on M_p, no exoskeleton (for the comparison of peak sway)."""
    return run(t_end, h, inputs={"M_p": push.on_steps}, params=stance_params, fmu=stance_fmu)


# ------------------------------------------------------------------ error against the reference

def coupling_error(coupled: Coupled, ref_times: np.ndarray, ref_theta: np.ndarray) -> float:
    """max |theta_coupled - theta_ref| [rad] over all the coupled run's communication points,
    the reference interpolated by a cubic spline (its error, ~dt_out^4 |theta^(4)| away from
    the push edges and ~dt_out^2 times the jump of theta'' at them, is far below the coupling
    errors for dt_out <= 2.5 ms). Sampling only the points that happen to be reference output
    times would skip most of an adaptive run's points and understate its error."""
    from scipy.interpolate import CubicSpline

    inside = (coupled.time >= ref_times[0]) & (coupled.time <= ref_times[-1] + 1e-12)
    spline = CubicSpline(ref_times, ref_theta)
    return float(np.max(np.abs(coupled.theta[inside] - spline(coupled.time[inside]))))


def default_fmus(dest: str | Path = None) -> tuple[Path, Path]:
    """(ReflexStance.fmu, AnkleExo.fmu), building the exo FMU next to the stance FMU if needed."""
    from . import exoskeleton

    stance = fmu_path()
    exo = (Path(dest) if dest else stance.parent) / "AnkleExo.fmu"
    if not exo.is_file() or exo.stat().st_mtime < exoskeleton.SOURCE.stat().st_mtime:
        exo = exoskeleton.build(exo.parent)
    return stance, exo


# ------------------------------------------------------------------ study (CLI)

#: The study's exoskeleton and steps (the command line's defaults too).
STUDY = dict(steps=(0.02, 0.01, 0.005, 0.0025), K=600.0, B=100.0, t_end=6.0, tolerances=(0.1, 0.03, 0.01))
#: The study's stance gains: the model's defaults, set explicitly in the SSP file and the masters.
STUDY_STANCE = ("kp", "kv")


def convergence_study(steps=STUDY["steps"], K: float = STUDY["K"], B: float = STUDY["B"], push: Push = None,
                      t_end: float = STUDY["t_end"], stance_params: Mapping[str, float] | None = None,
                      tolerances=STUDY["tolerances"], libcosim: bool = True, out="out/coupling", quiet: bool = False,
                      plot: bool = True) -> dict:
    """Couples ReflexStance with AnkleExo through every master at every step, compares with
    the monolithic jitcdde reference; writes stance_exo.ssp (the system the SSP runners run)
    and, through `reflexstance.report.coupling_study`, coupling.csv and coupling.png into `out`.
    Returns the summary, its `rows` (one per master and step) and `runs` ((master, h) -> Run)."""
    from . import report
    from .runs import default

    push = push or Push()
    stance_params = dict(stance_params or {name: default(name) for name in STUDY_STANCE})
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stance, exo = default_fmus()
    ssp_file = write_ssp(out / "stance_exo.ssp", stance, exo, stance_params, dict(K=K, B=B, **push.exo_parameters()),
                         t_end)
    ref_t, ref_theta, _ = monolithic_reference(stance_params, K, B, push, t_end, dt_out=min(steps) / 2)
    rows, runs = [], {}
    for h in steps:
        masters = [("python-master", lambda: master(stance, exo, stance_params, K, B, push, t_end, h)),
                   ("fmpy-ssp", lambda: simulate_ssp_fmpy(ssp_file, t_end, h))]
        masters += [(f"taylor-{p}", lambda p=p: master_taylor(stance, exo, stance_params, K, B, push, t_end, h, order=p))
                    for p in (1, 2)]
        if libcosim:
            masters.append(("libcosim", lambda: simulate_libcosim(ssp_file, t_end, h)))
        for name, fn in masters:
            res = fn()
            runs[(name, h)] = res
            rows.append(dict(master=name, h=h, tolerance=math.inf, accepted=res.accepted, rejected=res.rejected,
                             max_error_rad=coupling_error(res, ref_t, ref_theta)))
    h_max = max(steps)
    for tol in tolerances:
        res = master(stance, exo, stance_params, K, B, push, t_end, h_max, h_min=h_max / 64, tolerance=tol)
        runs[("rollback", tol)] = res
        rows.append(dict(master="python-master-rollback", h=float(np.mean(res.steps)), tolerance=tol,
                         accepted=res.accepted, rejected=res.rejected, max_error_rad=coupling_error(res, ref_t, ref_theta)))
    alone = no_exoskeleton(stance, stance_params, push, t_end, min(steps))
    summary = dict(experiment="coupling", K=K, B=B, push_Nm=push.amplitude, push_s=push.duration,
                   peak_sway_no_exo_rad=float(np.max(np.abs(alone["theta"]))),
                   peak_sway_exo_reference_rad=float(np.max(np.abs(ref_theta))))
    for name in ["python-master", "fmpy-ssp", "taylor-1", "taylor-2"] + (["libcosim"] if libcosim else []):
        errs = [r["max_error_rad"] for r in rows if r["master"] == name]
        summary[f"{name}_observed_order"] = float(np.polyfit(np.log(steps), np.log(errs), 1)[0])
    summary["rows"] = rows
    report.coupling_study(summary, runs, alone, (ref_t, ref_theta), steps, push, t_end, out, plot, quiet)
    summary["runs"] = runs
    return summary


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m reflexstance.coupling",
                                     description="ReflexStance + AnkleExo: SSP (fmpy), rollback master, libcosim, "
                                                 "Taylor-extrapolating masters (input and output derivatives)")
    parser.add_argument("--K", type=float, default=STUDY["K"], help="exo stiffness [N.m/rad]")
    parser.add_argument("--B", type=float, default=STUDY["B"], help="exo damping [N.m.s/rad]")
    parser.add_argument("--push", type=float, default=Push().amplitude, help="push [N.m] for 0.1 s at 1 s")
    parser.add_argument("--steps", default=",".join(f"{h:g}" for h in STUDY["steps"]))
    parser.add_argument("--t-end", type=float, default=STUDY["t_end"])
    parser.add_argument("--no-libcosim", action="store_true")
    parser.add_argument("--out", default="out/coupling")
    a = parser.parse_args(argv)
    convergence_study(tuple(float(s) for s in a.steps.split(",")), a.K, a.B, Push(a.push), a.t_end,
                      libcosim=not a.no_libcosim, out=a.out)
    print(f"wrote {a.out}/coupling.csv, coupling.png, stance_exo.ssp")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
