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

try:
    from . import _native
except ImportError as error:  # the source tree, not an installed wheel
    raise ImportError("reflexstance._native is not built: install the package with `pip install ./python` "
                      f"(maturin builds crates/python) ({error})") from error

#: The FMU's outputs in the order of its modelDescription.xml: what fmpy records when
#: `output` is None.
DEFAULT_OUTPUTS = ("theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus")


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
