"""ReflexStance.fmu driven step by step through fmpy (`StanceFMU`, a `reflexstance.slave.Slave`
that finds the stance FMU by default), and `run`: one scripted experiment on the native module
(reflexstance._native, the default where it is installed) or on the FMU (the path that
couples with other FMUs), the same numbers either way (tests/python/test_native_experiments.py).

The FMU's inputs M_p [N.m], du_ta, du_sol are `discrete`: the FMU holds the value set
before fmi2DoStep constant over the whole communication step (zero-order hold). So an input
here is one value per communication step, and `run` records, on every row, the input
applied over the step that *starts* at that row's time.

Communication points are computed as k * h (never by accumulating h), so a step schedule
lands exactly on pulse edges and parameter changes.

`Run`, `plan`, the errors and the backend choice live in `reflexstance.runs` (shared with
the native path) and are importable from here too.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, Sequence

from .runs import (BACKENDS, CALCULATED, INPUTS, OUTPUTS, REPO_ROOT, BodyFell, FmuError, InputSignal,  # noqa: F401
                   Recorder, Run, choose_backend, native_available, plan)
from .slave import Slave, extracted  # noqa: F401

DEFAULT_FMU = REPO_ROOT / "target" / "fmu" / "ReflexStance.fmu"


def fmu_path(path: str | os.PathLike | None = None) -> Path:
    """The FMU to use: `path`, else $REFLEXSTANCE_FMU, else target/fmu/ReflexStance.fmu."""
    chosen = Path(path or os.environ.get("REFLEXSTANCE_FMU", DEFAULT_FMU))
    if not chosen.is_file():
        raise FileNotFoundError(f"FMU not found at {chosen}: build it with `cargo run --release -- pack` "
                                "or set REFLEXSTANCE_FMU")
    return chosen


class StanceFMU(Slave):
    """One co-simulation instance of ReflexStance.fmu (or of ReflexAnkle.fmu, named by `path`)."""

    def __init__(self, path: str | os.PathLike | None = None, name: str = "stance"):
        super().__init__(fmu_path(path), name)

    def calculated(self) -> dict[str, float]:
        """The FMU's stability analysis of the current parameters: rightmost root
        lambda_re + i lambda_im [1/s], fold gain kp_min [1/m], static stiffness K_ankle [N.m/rad].
        A value the analysis has none for (kp_min at u = 0, all four with the excitation on
        its clip) is NaN: the FMU answers it so, with fmi2OK and the reason logged as a warning."""
        try:
            return dict(zip(CALCULATED, self.get(*CALCULATED)))
        except Exception:  # fmi2Error: parameters the FMU refuses, so no analysis at all
            return {name: float("nan") for name in CALCULATED}


def run(t_end: float, h: float = 1e-3, inputs: Mapping[str, InputSignal] | None = None,
        params: Mapping[str, float] | None = None, schedule: Sequence[tuple[float, Mapping[str, float]]] = (),
        outputs: Sequence[str] = OUTPUTS, fmu: str | os.PathLike | None = None,
        tolerance: float | None = 1e-9, stop_on_fall: bool = True, backend: str | None = None) -> Run:
    """Simulates [0, t_end] in communication steps of h.

    inputs: name -> one value per step (array of length n = round(t_end / h)), a function of
    the step start times t_k = k h, or a constant. schedule: (time, {tunable: value}) changes
    applied before the step that starts at that time (e.g. kp during the run); the model
    re-computes its calculated parameters, recorded in `events` and `Run.calculated`.
    backend: "native" or "fmu" (see `choose_backend`); both give the same Run.
    """
    n, values, changes = plan(t_end, h, inputs, schedule)
    if choose_backend(backend, fmu) == "native":
        from .native import run_plan
        return run_plan(n, h, values, changes, params, outputs, tolerance, stop_on_fall)
    return _run_fmu(n, h, values, changes, params, outputs, fmu, tolerance, stop_on_fall)


def _run_fmu(n, h, values, changes, params, outputs, fmu, tolerance, stop_on_fall) -> Run:
    with StanceFMU(fmu) as slave:
        slave.initialize(tolerance=tolerance, **(params or {}))
        recorder = Recorder(n, h, outputs, list(values))
        calculated, events, fell_at = slave.calculated(), [], None
        recorder.record_outputs(0, slave.get(*outputs))
        for k in range(n):
            if k in changes:
                slave.set(**changes[k])
                events.append(dict(time=k * h, changes=dict(changes[k]), calculated=slave.calculated()))
            step_inputs = {name: v[k] for name, v in values.items()}
            slave.set(**step_inputs)
            recorder.record_inputs(k, list(step_inputs.values()))
            try:
                slave.step(k * h, h)
            except BodyFell as fell:
                if stop_on_fall:
                    raise
                fell_at = fell.time
                break
            recorder.record_outputs(k + 1, slave.get(*outputs))
    return recorder.finish(params=dict(params or {}), calculated=calculated, events=events, fell_at=fell_at)
