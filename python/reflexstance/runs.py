"""What every simulation of this package shares: the `Run` it returns, the `plan` of an
experiment's communication steps, the `Recorder` that fills a Run of fixed steps row by row
or column by column and the `Trace` that records one point by point (a master's accepted
steps), the errors (`FmuError`, `BodyFell`), the model's variable table (`variable_starts`)
and the choice between the two simulations of the stance model (`choose_backend`).

The stance model runs on two paths that give the same numbers: the FMU driven step by step
through fmpy (`reflexstance.fmu`) and the native module (`reflexstance.native`); a coupled
system runs on a master (`reflexstance.coupling`, `reflexstance.ankle_coupling`) or an SSP
runner (`reflexstance.ssp`). All of them return a `Run`: time series at the communication
points, `run["theta"]` or `run.theta` for a column. This module imports no other module of
the package, so every one of them can import it.

Rows: `time[k]` is the k-th communication point; an input column holds the value applied
over the step that *starts* at that row's time (the FMU holds what fmi2SetReal gave it
before fmi2DoStep over the whole step).
"""
from __future__ import annotations

import csv
import functools
import os
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

#: The FMU's outputs in the order of its modelDescription.xml: what fmpy records when no
#: output is named.
OUTPUTS = ("theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus")
INPUTS = ("M_p", "du_ta", "du_sol")
#: The calculated parameters: rightmost root lambda_re [1/s] + i lambda_im [rad/s], fold gain
#: kp_min [1/m], static ankle stiffness K_ankle [N.m/rad].
CALCULATED = ("lambda_re", "lambda_im", "kp_min", "K_ankle")
REPO_ROOT = Path(__file__).resolve().parents[2]
BACKENDS = ("native", "fmu")


class FmuError(RuntimeError):
    """A call into an FMU (or the native simulation standing in for it) failed; the message
    says what was asked and the FMU's reason."""


class BodyFell(FmuError):
    """A communication step was refused (fmi2DoStep returned fmi2Discard or fmi2Error): for
    the stance model |theta| reached theta_fall (or the integrator gave up). `time` is the
    start of that step [s]."""

    def __init__(self, time: float, message: str):
        super().__init__(message)
        self.time = time


@dataclass
class Run:
    """Time series at the communication points; `columns[name][k]` belongs to `time[k]`.
    Input columns hold the value applied over the step starting at time[k]. A column is
    also an attribute (`run.theta`) and an item (`run["theta"]`, `run["time"]`)."""

    time: np.ndarray
    columns: dict[str, np.ndarray]
    params: dict[str, float] = field(default_factory=dict)
    calculated: dict[str, float] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)  # {time, changes, calculated}
    #: Start of the communication step in which the body fell [s] (rows after it are NaN).
    fell_at: float | None = None
    #: Which simulation computed it: "native" (reflexstance._native) or "fmu" (fmpy).
    backend: str = "fmu"
    #: The master or runner of a coupled run ("" for one FMU), its accepted and rejected
    #: communication steps and the accepted step sizes [s].
    master: str = ""
    accepted: int = 0
    rejected: int = 0
    steps: list = field(default_factory=list)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.time if name == "time" else self.columns[name]

    def __getattr__(self, name: str) -> np.ndarray:
        # Only called for names that are not fields; __dict__ directly, so that a Run being
        # unpickled (no columns yet) does not recurse.
        columns = self.__dict__.get("columns")
        if columns is not None and name in columns:
            return columns[name]
        raise AttributeError(f"Run has no column or attribute {name!r}")

    @property
    def h(self) -> float:
        return float(self.time[1] - self.time[0])

    def write_csv(self, path: str | os.PathLike) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = list(self.columns)
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time"] + names)
            for k, t in enumerate(self.time):
                w.writerow([repr(float(t))] + [repr(float(self.columns[n][k])) for n in names])
        return path


InputSignal = np.ndarray | Callable[[np.ndarray], np.ndarray] | float


def plan(t_end: float, h: float, inputs: Mapping[str, InputSignal] | None,
         schedule: Sequence[tuple[float, Mapping[str, float]]]) -> tuple[int, dict, dict]:
    """The steps of `reflexstance.fmu.run`: their number n, each input's value per step, and
    the schedule as {step index: changes}; refuses what is not on the grid or not finite."""
    n = int(round(t_end / h))
    if n < 1 or abs(n * h - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end = {t_end} is not a positive multiple of h = {h}")
    starts = np.arange(n) * h
    values = {}
    for name, signal in (inputs or {}).items():
        v = signal(starts) if callable(signal) else np.broadcast_to(np.asarray(signal, float), (n,))
        v = np.asarray(v, float)
        if v.shape != (n,):
            raise ValueError(f"input {name}: {v.shape[0] if v.ndim else 1} values for {n} steps")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"input {name} is not finite")
        values[name] = v
    changes = {}
    for t, change in schedule:
        k = int(round(t / h))
        if not 0 <= k < n or abs(k * h - t) > 1e-9:
            raise ValueError(f"schedule time {t} is not a communication point in [0, {t_end})")
        changes.setdefault(k, {}).update(change)
    return n, values, changes


class Recorder:
    """The table of a run of n steps of h: rows t_k = k h (k = 0 .. n), the output columns
    then the input columns, NaN where nothing was recorded (after a fall). `row` may be an
    index or a slice, so one path records step by step and the other whole columns."""

    def __init__(self, n: int, h: float, outputs: Sequence[str], inputs: Sequence[str]):
        self.n, self.h = n, h
        self.outputs, self.inputs = list(outputs), list(inputs)
        self.data = np.full((n + 1, len(self.outputs) + len(self.inputs)), np.nan)

    def record_outputs(self, row, values) -> None:
        self.data[row, :len(self.outputs)] = values

    def record_inputs(self, row, values) -> None:
        self.data[row, len(self.outputs):] = values

    def finish(self, **fields) -> Run:
        """The Run, the last row's inputs those of the step before it (no step starts at
        t_n); `fields` are the Run's other fields (params, calculated, events, ...)."""
        if self.inputs:
            self.data[self.n, len(self.outputs):] = self.data[self.n - 1, len(self.outputs):]
        names = self.outputs + self.inputs
        columns = {name: self.data[:, i] for i, name in enumerate(names)}
        return Run(time=np.arange(self.n + 1) * self.h, columns=columns, **fields)


class Trace:
    """A run recorded point by point, where the points are not known in advance (a master's
    accepted steps): `add` a row, then `run()`."""

    def __init__(self, *columns: str, master: str = ""):
        self.master = master
        self.time: list[float] = []
        self.values: dict[str, list[float]] = {name: [] for name in columns}
        self.accepted, self.rejected, self.steps = 0, 0, []

    def add(self, t: float, **values: float) -> None:
        self.time.append(t)
        for name, column in self.values.items():
            column.append(values[name])

    def accept(self, t: float, h: float, **values: float) -> None:
        """A communication step of h accepted, its row at its end t."""
        self.accepted += 1
        self.steps.append(h)
        self.add(t, **values)

    def run(self) -> Run:
        return Run(time=np.array(self.time), columns={name: np.array(v) for name, v in self.values.items()},
                   master=self.master, accepted=self.accepted, rejected=self.rejected, steps=self.steps)


def native_available() -> bool:
    """Whether the native module is installed (`pip install ./python`); the source tree
    on sys.path has only the pure-Python package."""
    try:
        from . import _native  # noqa: F401
    except ImportError:
        return False
    return True


def choose_backend(backend: str | None, fmu) -> str:
    """`backend` as given, else "fmu" when an FMU file is named, else "native" where the
    module is installed and "fmu" where it is not."""
    if backend is None:
        return "fmu" if fmu is not None or not native_available() else "native"
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r}: one of {', '.join(BACKENDS)}")
    if backend == "native" and fmu is not None:
        raise ValueError("backend = 'native' runs no FMU: leave fmu unset (or take backend = 'fmu')")
    return backend


@functools.lru_cache(maxsize=1)
def variable_starts() -> dict[str, float | None]:
    """Every variable of the stance model and its start value (None for outputs and
    calculated parameters), as modelDescription.xml declares it: from the native module
    where it is installed (`_native.variables()`, the table the FMU is generated from),
    else from the repository's modelDescription.xml (which tests/model_description.rs keeps
    equal to the generated one). Defaults are read here, never retyped."""
    try:
        from . import _native
    except ImportError:
        return _starts_of(_model_description_text())
    return {row[0]: row[4] for row in _native.variables()}


def _model_description_text() -> str:
    path = REPO_ROOT / "modelDescription.xml"
    if not path.is_file():
        raise FileNotFoundError(f"no native module and no {path}: the model's default parameters are unknown "
                                "(install the package with `pip install ./python`)")
    return path.read_text()


def _starts_of(model_description: str) -> dict[str, float | None]:
    starts = {}
    for variable in ElementTree.fromstring(model_description).iter("ScalarVariable"):
        real = variable.find("Real")
        starts[variable.get("name")] = None if real is None or real.get("start") is None else float(real.get("start"))
    return starts


def default(name: str) -> float:
    """The start value of the parameter or input `name` (e.g. kp: 50 1/m)."""
    start = variable_starts().get(name)
    if start is None:
        raise KeyError(f"the model has no parameter or input {name!r}")
    return start
