"""The stance model at native speed: `simulate` takes the arguments of
`fmpy.simulate_fmu(fmu, fmi_type='CoSimulation', ...)` on ReflexStance.fmu and returns the
same structured array (equal to rounding: tests/python/test_native_module.py), computed by
the simulation the FMU wraps (crates/python) without a Python call per communication
step. `simulate_many` runs independent experiments on all cores; `stability` and `roots`
are the FMU's calculated parameters and the CLI's roots.
"""
from __future__ import annotations

import warnings
from typing import Mapping, Sequence

import numpy as np

from .runs import OUTPUTS, BodyFell, FmuError, Recorder, variable_starts

try:
    from . import _native
except ImportError as error:  # the source tree, not an installed wheel
    raise ImportError("reflexstance._native is not built: install the package with `pip install ./python` "
                      f"(maturin builds crates/python) ({error})") from error

#: The FMU's outputs in the order of its modelDescription.xml: what fmpy records when
#: `output` is None.
DEFAULT_OUTPUTS = OUTPUTS


_VARIABLE_ORDER = {name: index for index, name in enumerate(_native.variable_names())}


class NativeResult(np.ndarray):
    """fmpy's result type (a structured array with 'time' first), plus `fell_at`: the
    time the body fell [s], None if it stood. After a fall the last row is the state at
    the fall, where fmpy's simulate_fmu stops on fmi2Discard."""

    fell_at: float | None = None

    def __array_finalize__(self, obj):
        self.fell_at = getattr(obj, "fell_at", None)


def _start_values(start_values: Mapping[str, float] | None) -> list[tuple[str, float]]:
    if start_values is None:
        return []
    pairs = []
    for name, value in start_values.items():
        try:
            pairs.append((str(name), float(value)))
        except (TypeError, ValueError):
            raise ValueError(f"start value for `{name}`: {value!r} is not a number") from None
    return pairs


def _input_columns(input) -> tuple[list[float] | None, list[tuple[str, list[float]]]]:
    if input is None:
        return None, []
    names = input.dtype.names
    if not names:
        raise ValueError("input: a structured array with 'time' first and one column per input, as fmpy takes it")
    time = np.asarray(input[names[0]], dtype=np.float64).ravel().tolist()
    columns = [(name, np.asarray(input[name], dtype=np.float64).ravel().tolist()) for name in names[1:]]
    return time, columns


def _outputs(output: Sequence[str] | None) -> list[str]:
    if output is None:
        return list(DEFAULT_OUTPUTS)
    if isinstance(output, str):
        raise ValueError("output: a list of variable names, not one string")
    names = [str(name) for name in output]
    unknown = [name for name in names if name not in _VARIABLE_ORDER]
    if unknown:
        raise ValueError(f"output {', '.join(f'`{n}`' for n in unknown)}: the model has no variable of that name")
    # fmpy's Recorder: the variables asked for, each once, in the model's order.
    return sorted(set(names), key=_VARIABLE_ORDER.__getitem__)


def _result(raw, names: list[str]) -> NativeResult:
    data, rows, fell_at = raw
    dtype = np.dtype([("time", np.float64)] + [(name, np.float64) for name in names])
    result = np.frombuffer(data, dtype=dtype, count=rows).copy().view(NativeResult)
    result.fell_at = fell_at
    return result


def _warn(messages: list[str]) -> None:
    for message in messages:
        warnings.warn(message, RuntimeWarning, stacklevel=3)


def simulate(stop_time: float, output_interval: float, input=None, start_values: Mapping[str, float] | None = None,
             output: Sequence[str] | None = None, relative_tolerance: float | None = None,
             start_time: float = 0.0) -> NativeResult:
    """One experiment, as `fmpy.simulate_fmu(fmu, fmi_type='CoSimulation', ...)` with the same
    arguments runs it on ReflexStance.fmu. Bad input raises ValueError with the FMU's reason;
    a failed integration RuntimeError. The GIL is released while it runs."""
    names = _outputs(output)
    time, columns = _input_columns(input)
    raw, messages = _native.simulate(_start_values(start_values), float(stop_time), float(output_interval), time, columns,
                                     names, None if relative_tolerance is None else float(relative_tolerance),
                                     float(start_time))
    _warn(messages)
    return _result(raw, names)


def simulate_many(list_of_start_values: Sequence[Mapping[str, float] | None], stop_time: float, output_interval: float,
                  input=None, output: Sequence[str] | None = None, relative_tolerance: float | None = None,
                  start_time: float = 0.0, threads: int | None = None) -> list[NativeResult]:
    """Independent experiments, one per start-value mapping, on `threads` threads (all cores
    when None), with the GIL released; the results in the order given."""
    if threads is not None and int(threads) < 1:
        raise ValueError(f"threads = {threads}: at least one")
    names = _outputs(output)
    time, columns = _input_columns(input)
    raws, messages = _native.simulate_many([_start_values(s) for s in list_of_start_values], float(stop_time),
                                           float(output_interval), time, columns, names,
                                           None if relative_tolerance is None else float(relative_tolerance),
                                           float(start_time), None if threads is None else int(threads))
    _warn(messages)
    return [_result(raw, names) for raw in raws]


def stability(start_values: Mapping[str, float] | None = None) -> dict[str, float]:
    """The FMU's calculated parameters lambda_re [1/s], lambda_im [rad/s], kp_min [1/m] and
    K_ankle [N.m/rad] for these parameters; NaN with a warning where the FMU gives NaN with
    a warning (its reason)."""
    lambda_re, lambda_im, kp_min, k_ankle, message = _native.stability(_start_values(start_values))
    if message is not None:
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    return {"lambda_re": lambda_re, "lambda_im": lambda_im, "kp_min": kp_min, "K_ankle": k_ankle}


def roots(start_values: Mapping[str, float] | None = None, count: int = 5) -> np.ndarray:
    """The `count` rightmost characteristic roots of the linearised DDE [1/s], one per
    conjugate pair (imaginary part >= 0), by decreasing real part."""
    pairs = _native.roots(_start_values(start_values), int(count))
    return np.array([complex(re, im) for re, im in pairs], dtype=np.complex128)


def variables() -> list[dict]:
    """Every variable of the model in value-reference order, as modelDescription.xml
    declares it: name, causality, variability, unit (SI; "" for dimensionless), start
    (None for outputs and calculated parameters) and description."""
    keys = ("name", "causality", "variability", "unit", "start", "description")
    return [dict(zip(keys, row)) for row in _native.variables()]


_STARTS = variable_starts()


def chart(start_values: Mapping[str, float] | None = None, tau: Sequence[float] | None = None,
          u: Sequence[float] | None = None, kf: Sequence[float] | None = None, regions: bool = True) -> dict:
    """The fold and Hopf curves in the (kp, kv) plane, one branch per combination of the
    delays `tau` [s], co-contractions `u` and force gains `kf` [1/N] (each defaults to the
    parameter's value), the other parameters from `start_values` (kp and kv are the axes):
    the dict of `reflex-stance chart --json` (docs/analysis.md), computed in-process.
    Refused (ValueError) with the command line's reasons."""
    import json

    def floats(name, values):
        if values is None:
            return None
        if isinstance(values, (int, float)):
            values = [values]
        out = [float(v) for v in values]
        if not out:
            raise ValueError(f"{name}: an empty list; give at least one value or None")
        return out

    text = _native.chart(_start_values(start_values), floats("tau", tau), floats("u", u), floats("kf", kf),
                         bool(regions))
    return json.loads(text)


def run_plan(n: int, h: float, values: dict, changes: dict, params, outputs, tolerance, stop_on_fall):
    """`reflexstance.fmu.run` on the native simulation: the same steps (t_k = k h), the
    inputs held over each step as the FMU holds what fmi2SetReal gave it before fmi2DoStep,
    the scheduled tunables as held input columns, and the same Run (columns, calculated
    values, events, fell_at), equal to the FMU path's (tests/python/test_native_experiments.py)."""
    params, outputs, names, start, calculated = _prepared(params, outputs)
    columns = dict(values)
    events = []
    current = dict(params)
    for name in sorted({name for change in changes.values() for name in change}):
        if _STARTS.get(name) is None:
            raise FmuError(f"setting {name}: the model has no parameter or input of that name")
        column = np.empty(n)
        value = float(params.get(name, _STARTS[name]))
        for k in range(n):
            if k in changes and name in changes[k]:
                value = float(changes[k][name])
            column[k] = value
        columns.setdefault(name, column)
    for k in sorted(changes):
        current.update(changes[k])
        try:
            after = _calculated(_start_values(current))
        except ValueError as error:
            raise FmuError(f"setting {changes[k]}: {error}") from None
        events.append(dict(time=k * h, changes=dict(changes[k]), calculated=after))
    time, table = _table(n, h, columns)
    try:
        raw, messages = _native.simulate(start, float(n * h), float(h), time, table, names, _tolerance(tolerance), 0.0,
                                         held_steps=True)
    except ValueError as error:
        raise FmuError(str(error)) from None
    except RuntimeError as error:  # the integration failed: the FMU path discards the step
        raise FmuError(f"the simulation failed: {error}") from None
    _warn(messages)
    return _as_run(_result(raw, names), n, h, values, outputs, params, calculated, events, stop_on_fall)


def run_plan_many(n: int, h: float, values: dict, list_of_params, outputs, tolerance, threads: int | None = None):
    """`run_plan` for experiments that differ only in their parameters, on `threads`
    threads (all cores when None) with the GIL released; a list in the order given, each
    item a Run or the FmuError that experiment raises on its own (falls kept, as with
    stop_on_fall = False)."""
    outputs = list(outputs)
    prepared = []
    for params in list_of_params:
        try:
            prepared.append(_prepared(params, outputs))
        except FmuError as error:
            prepared.append(error)
    good = [p for p in prepared if not isinstance(p, FmuError)]
    time, table = _table(n, h, dict(values))
    runs = {}
    if good:
        names = good[0][2]
        try:
            raws, messages = _native.simulate_many([p[3] for p in good], float(n * h), float(h), time, table, names,
                                                   _tolerance(tolerance), 0.0, threads, held_steps=True)
        except (ValueError, RuntimeError):
            raws = None  # one of them failed: run each alone, so that each failure stays its own
        else:
            _warn(messages)
            for p, raw in zip(good, raws):
                runs[id(p)] = _as_run(_result(raw, names), n, h, values, outputs, p[0], p[4], [], False)
    results = []
    for params, p in zip(list_of_params, prepared):
        if isinstance(p, FmuError):
            results.append(p)
        elif id(p) in runs:
            results.append(runs[id(p)])
        else:
            try:
                results.append(run_plan(n, h, values, {}, params, outputs, tolerance, False))
            except FmuError as error:
                results.append(error)
    return results


def _prepared(params, outputs):
    """(params, outputs, the outputs in the model's order, start values, calculated values)."""
    params = dict(params or {})
    outputs = list(outputs)
    unknown = [name for name in outputs if name not in _VARIABLE_ORDER]
    if unknown:
        raise KeyError(f"the model has no variables {unknown}")
    start = _start_values(params)
    try:
        calculated = _calculated(start)
    except ValueError as error:  # the FMU refuses the same parameter with the same reason
        raise FmuError(f"setting {params}: {error}") from None
    return params, outputs, sorted(set(outputs), key=_VARIABLE_ORDER.__getitem__), start, calculated


def _tolerance(tolerance):
    return None if tolerance is None else float(tolerance)


def _table(n: int, h: float, columns: dict):
    """The per-step values as the input table of `_native.simulate`: one row per step start."""
    table = [(name, np.asarray(column, np.float64).tolist()) for name, column in columns.items()]
    return ((np.arange(n) * h).tolist() if table else None), table


def _as_run(rows, n, h, values, outputs, params, calculated, events, stop_on_fall):
    """The Run that the FMU path records: rows at t_k = k h, input columns holding the value
    applied over the step starting there, NaN after a fall and fell_at the start of the
    step in which it fell."""
    recorder = Recorder(n, h, outputs, list(values))
    grid = rows[:-1] if rows.fell_at is not None else rows
    if outputs:
        recorder.record_outputs(slice(0, len(grid)), np.column_stack([grid[name] for name in outputs]))
    filled = min(len(grid), n) if rows.fell_at is not None else n
    if values:
        recorder.record_inputs(slice(0, filled), np.column_stack([values[name][:filled] for name in values]))
    fell_at = None
    if rows.fell_at is not None:
        fell_step = (len(grid) - 1) * h
        if stop_on_fall:
            raise BodyFell(fell_step, f"the body fell at t = {rows.fell_at:.9g} s, in the communication step from "
                                      f"{fell_step:g} s (|theta| reached theta_fall)")
        fell_at = fell_step
    return recorder.finish(params=dict(params), calculated=calculated, events=events, fell_at=fell_at,
                           backend="native")


def _calculated(start: list[tuple[str, float]]) -> dict[str, float]:
    lambda_re, lambda_im, kp_min, k_ankle, message = _native.stability(start)
    if message is not None:
        warnings.warn(message, RuntimeWarning, stacklevel=4)
    return {"lambda_re": lambda_re, "lambda_im": lambda_im, "kp_min": kp_min, "K_ankle": k_ankle}
