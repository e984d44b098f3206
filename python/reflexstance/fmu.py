"""ReflexStance.fmu driven step by step through fmpy's FMU2Slave, and `run`: one scripted
experiment on the native module (reflexstance._native, the default where it is installed)
or on the FMU (the path that couples with other FMUs), the same numbers either way
(tests/python/test_native_experiments.py).

The FMU's inputs M_p [N.m], du_ta, du_sol are `discrete`: the FMU holds the value set
before fmi2DoStep constant over the whole communication step (zero-order hold). So an input
here is one value per communication step, and `run` records, on every row, the input
applied over the step that *starts* at that row's time.

Communication points are computed as k * h (never by accumulating h), so a step schedule
lands exactly on pulse edges and parameter changes.
"""
from __future__ import annotations

import atexit
import csv
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

OUTPUTS = ("theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus")
INPUTS = ("M_p", "du_ta", "du_sol")
CALCULATED = ("lambda_re", "lambda_im", "kp_min", "K_ankle")
REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_FMU = REPO_ROOT / "target" / "fmu" / "ReflexStance.fmu"

# One extraction per FMU file and process (workers of a Dask cluster each keep their own).
_EXTRACTED: dict[tuple[str, float], str] = {}


class FmuError(RuntimeError):
    """A call into the FMU failed; carries the time and what was asked."""


class BodyFell(FmuError):
    """fmi2DoStep returned fmi2Discard: |theta| reached theta_fall (or the integrator gave up)."""

    def __init__(self, time: float, message: str):
        super().__init__(message)
        self.time = time


def fmu_path(path: str | os.PathLike | None = None) -> Path:
    """The FMU to use: `path`, else $REFLEXSTANCE_FMU, else target/fmu/ReflexStance.fmu."""
    chosen = Path(path or os.environ.get("REFLEXSTANCE_FMU", DEFAULT_FMU))
    if not chosen.is_file():
        raise FileNotFoundError(f"FMU not found at {chosen}: build it with `cargo run --release -- pack` "
                                "or set REFLEXSTANCE_FMU")
    return chosen


def extracted(path: Path) -> str:
    from fmpy import extract

    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _EXTRACTED:
        if not _EXTRACTED:
            atexit.register(_remove_extracted)
        _EXTRACTED[key] = extract(str(path), unzipdir=tempfile.mkdtemp(prefix="reflexstance-"))
    return _EXTRACTED[key]


def _remove_extracted() -> None:
    for directory in _EXTRACTED.values():
        shutil.rmtree(directory, ignore_errors=True)


class StanceFMU:
    """One co-simulation instance of ReflexStance.fmu."""

    def __init__(self, path: str | os.PathLike | None = None, name: str = "stance"):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        self.path = fmu_path(path)
        self.model_description = read_model_description(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.model_description.modelVariables}
        self.fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=extracted(self.path),
                             modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.messages: list[tuple[int, str]] = []  # (status, message) the FMU logged
        self._logger = fmi2CallbackLoggerTYPE(self._log)  # kept alive with the instance
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self._freed = False
        self.fmu.instantiate(callbacks=callbacks, loggingOn=False)

    def _log(self, env, instance_name, status, category, message):
        self.messages.append((int(status), message.decode("utf-8", "replace") if message else ""))

    def _call(self, what: str, fn, *args, **kwargs):
        """fn(*args) with the FMU's own error message in the exception if it fails."""
        n = len(self.messages)
        try:
            return fn(*args, **kwargs)
        except Exception as e:
            logged = "; ".join(m for st, m in self.messages[n:] if st >= 2)
            raise FmuError(f"{what}: {logged or e}") from e

    # -- values
    def _refs(self, names: Sequence[str]) -> list[int]:
        unknown = [n for n in names if n not in self.vr]
        if unknown:
            raise KeyError(f"{self.path.name} has no variables {unknown}")
        return [self.vr[n] for n in names]

    def set(self, **values: float) -> None:
        if values:
            self._call(f"setting {values}", self.fmu.setReal, self._refs(list(values)),
                       [float(v) for v in values.values()])

    def get(self, *names: str) -> list[float]:
        return list(self.fmu.getReal(self._refs(names)))

    def set_derivatives(self, order: int, **values: float) -> None:
        """fmi2SetRealInputDerivatives: the `order`-th time derivative of each named input at
        the current communication point, for the step that starts there (the FMU follows
        the Taylor polynomial; a later fmi2SetReal of the input without derivatives resets
        them)."""
        if values:
            self._call(f"setting derivatives of order {order} {values}", self.fmu.setRealInputDerivatives,
                       self._refs(list(values)), [int(order)] * len(values), [float(v) for v in values.values()])

    def derivatives(self, order: int, *names: str) -> list[float]:
        """fmi2GetRealOutputDerivatives: the `order`-th time derivative of each named output at
        the current time (exact for the model, with the inputs as set now)."""
        return list(self._call(f"derivatives of order {order} of {names}", self.fmu.getRealOutputDerivatives,
                               self._refs(names), [int(order)] * len(names)))

    def calculated(self) -> dict[str, float]:
        """The FMU's stability analysis of the current parameters: rightmost root
        lambda_re + i lambda_im [1/s], fold gain kp_min [1/m], static stiffness K_ankle [N.m/rad].
        A value the analysis has none for (kp_min at u = 0, all four with the excitation on
        its clip) is NaN: the FMU answers it so, with fmi2Warning and the reason logged."""
        try:
            return dict(zip(CALCULATED, self.get(*CALCULATED)))
        except Exception:  # fmi2Error: parameters the FMU refuses, so no analysis at all
            return {name: float("nan") for name in CALCULATED}

    # -- lifecycle
    def initialize(self, tolerance: float | None = 1e-9, start_time: float = 0.0, **params: float) -> None:
        self.set(**params)
        self._call("fmi2SetupExperiment", self.fmu.setupExperiment, tolerance=tolerance, startTime=start_time)
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def step(self, t: float, h: float) -> None:
        n = len(self.messages)
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception as e:  # fmpy raises FMICallException on fmi2Discard / fmi2Error
            logged = "; ".join(m for st, m in self.messages[n:] if st >= 2)
            raise BodyFell(t, f"fmi2DoStep({t:g}, {h:g}) failed: {logged or e}") from e

    def get_state(self):
        return self.fmu.getFMUstate()

    def set_state(self, state) -> None:
        self.fmu.setFMUstate(state)

    def free_state(self, state) -> None:
        self.fmu.freeFMUstate(state)

    def free(self) -> None:
        if not self._freed:
            self._freed = True
            try:
                self.fmu.terminate()
            except Exception:  # not initialized (e.g. a parameter was refused): nothing to end
                pass
            self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()


@dataclass
class Run:
    """Time series at the communication points; `columns[name][k]` belongs to `time[k]`.
    Input columns hold the value applied over the step starting at time[k]."""

    time: np.ndarray
    columns: dict[str, np.ndarray]
    params: dict[str, float] = field(default_factory=dict)
    calculated: dict[str, float] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)  # {time, changes, calculated}
    #: Start of the communication step in which the body fell [s] (rows after it are NaN).
    fell_at: float | None = None
    #: Which simulation computed it: "native" (reflexstance._native) or "fmu" (fmpy).
    backend: str = "fmu"

    def __getitem__(self, name: str) -> np.ndarray:
        return self.time if name == "time" else self.columns[name]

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


BACKENDS = ("native", "fmu")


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


def plan(t_end: float, h: float, inputs: Mapping[str, InputSignal] | None,
         schedule: Sequence[tuple[float, Mapping[str, float]]]) -> tuple[int, dict, dict]:
    """The steps of `run`: their number n, each input's value per step, and the schedule
    as {step index: changes}; refuses what is not on the grid or not finite."""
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
        record = list(outputs) + list(values)
        data = np.full((n + 1, len(record)), np.nan)
        result = Run(time=np.arange(n + 1) * h, columns={}, params=dict(params or {}),
                     calculated=slave.calculated())
        data[0, :len(outputs)] = slave.get(*outputs)
        for k in range(n):
            if k in changes:
                slave.set(**changes[k])
                result.events.append(dict(time=k * h, changes=dict(changes[k]), calculated=slave.calculated()))
            step_inputs = {name: v[k] for name, v in values.items()}
            slave.set(**step_inputs)
            data[k, len(outputs):] = list(step_inputs.values())
            try:
                slave.step(k * h, h)
            except BodyFell as fell:
                if stop_on_fall:
                    raise
                result.fell_at = fell.time
                break
            data[k + 1, :len(outputs)] = slave.get(*outputs)
        if len(values):
            data[n, len(outputs):] = data[n - 1, len(outputs):]
    result.columns = {name: data[:, i] for i, name in enumerate(record)}
    return result
