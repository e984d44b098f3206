"""The native module (`pip install ./python`: reflexstance._native from crates/python)
against the packed FMU through fmpy: `reflexstance.simulate` takes simulate_fmu's
arguments and must give its rows (same times, values to rounding), falls included; bad
input raises ValueError with the reason; simulate_many equals the experiments one by one;
stability and roots equal the FMU's calculated parameters.

Run with the interpreter the module is installed in (tests/run.sh: .venv-native); where it
is not importable (the suite's .venv, which tests the FMU) the module is skipped.
"""
import math
import time
import warnings

import numpy as np
import pytest

try:
    import reflexstance
    from reflexstance import native  # noqa: F401  (fails where _native is not built)
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error}); "
                "install it with `pip install ./python` (tests/run.sh does, into .venv-native)",
                allow_module_level=True)

from fmpy import simulate_fmu

PUSH = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 10.0), (1.1, 10.0), (1.1, 0.0), (10.0, 0.0)],
                dtype=[("time", np.float64), ("M_p", np.float64)])


def both(fmu_path, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        through_fmu = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", **kwargs)
    return through_fmu, reflexstance.simulate(**kwargs)


def assert_same_rows(through_fmu, native):
    assert native.dtype.names == through_fmu.dtype.names
    assert len(native) == len(through_fmu)
    np.testing.assert_array_equal(native["time"], through_fmu["time"])
    for name in through_fmu.dtype.names[1:]:
        scale = max(np.ptp(through_fmu[name]), np.max(np.abs(through_fmu[name])), 1e-300)
        error = np.max(np.abs(native[name] - through_fmu[name]))
        assert error <= 1e-12 * scale, f"{name}: differs by {error:.3e} (scale {scale:.3e})"


def test_reference_push_equals_the_fmu(fmu_path):
    through_fmu, native = both(fmu_path, stop_time=10.0, output_interval=1e-3, input=PUSH,
                               start_values={"kp": 50.0, "kv": 10.0})
    assert len(native) == 10001
    assert_same_rows(through_fmu, native)
    assert native.fell_at is None
    assert 1e-3 < np.max(np.abs(native["theta"])) < 0.1


def test_clonus_equals_the_fmu(fmu_path):
    through_fmu, native = both(fmu_path, stop_time=10.0, output_interval=2e-3, input=PUSH,
                               start_values={"kp": 200.0, "kv": 20.0}, relative_tolerance=1e-7)
    assert_same_rows(through_fmu, native)
    # A sustained oscillation, not a decaying sway: the last seconds still swing.
    late = native["theta"][native["time"] > 8.0]
    assert np.ptp(late) > 1e-3


def test_continuous_input_and_other_parameters_equal_the_fmu(fmu_path):
    # du_ta a ramp between rows (fmpy interpolates continuous inputs linearly at each
    # communication point), M_p a step at a row that is not on the output grid.
    signal = np.array([(0.5, 0.0, 0.0), (2.0, 0.05, 0.0), (2.0137, 0.05, 5.0), (4.0, -0.02, 5.0), (6.0, 0.0, 0.0)],
                      dtype=[("time", np.float64), ("du_ta", np.float64), ("M_p", np.float64)])
    kwargs = dict(stop_time=6.0, output_interval=5e-3, input=signal, start_time=0.5, relative_tolerance=1e-8,
                  start_values={"kp": 80.0, "kv": 15.0, "u": 0.05, "kf": 1e-3, "tau": 0.12, "theta_0": 0.005},
                  output=["M_mus", "theta", "F_ta", "a_ta", "lambda_re"])
    through_fmu, native = both(fmu_path, **kwargs)
    assert_same_rows(through_fmu, native)
    assert 2.0137 in native["time"], "the M_p step is a communication point, as fmpy makes it"


GAIN_CHANGE = np.array([(0.0, 50.0, 0.0), (2.0, 50.0, 0.0), (2.0, 200.0, 0.0), (3.0, 200.0, 5.0), (5.0, 80.0, 5.0)],
                       dtype=[("time", np.float64), ("kp", np.float64), ("M_ext", np.float64)])


@pytest.mark.parametrize("kwargs", [
    # a tunable parameter as an input column (fmpy holds it as a discrete input) and M_ext
    dict(stop_time=6.0, output_interval=1e-3, input=GAIN_CHANGE, start_values={"kv": 20.0, "theta_0": 0.01}),
    # inputs given as start values
    dict(stop_time=3.0, output_interval=1e-2, start_values={"M_p": 5.0, "du_sol": 0.01}),
    # a stop time off the output grid, parameters, inputs and a calculated parameter recorded
    dict(stop_time=2.5, output_interval=0.3, output=["kp_min", "M_p", "theta", "kp"]),
], ids=["tunable-gain-column", "inputs-as-start-values", "stop-off-grid"])
def test_other_ways_of_calling_equal_the_fmu(fmu_path, kwargs):
    assert_same_rows(*both(fmu_path, **kwargs))


def test_a_tolerance_beyond_the_bound_is_held_there_with_a_warning(fmu_path):
    kwargs = dict(stop_time=2.0, output_interval=1e-2, relative_tolerance=0.5, start_values={"theta_0": 0.01})
    with pytest.warns(RuntimeWarning, match="looser"):
        native = reflexstance.simulate(**kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert_same_rows(simulate_fmu(str(fmu_path), fmi_type="CoSimulation", **kwargs), native)


def test_a_fall_ends_the_run_as_fmpy_ends_it(fmu_path):
    push = PUSH.copy()
    push["M_p"] *= 200.0  # 2,000 N.m for 0.1 s: the body falls at about 1.5 s
    through_fmu, native = both(fmu_path, stop_time=10.0, output_interval=1e-3, input=push,
                               start_values={"kp": 50.0, "kv": 10.0})
    assert_same_rows(through_fmu, native)
    assert native.fell_at is not None and 1.0 < native.fell_at < 10.0
    assert native["time"][-1] == native.fell_at
    assert len(native) < 10001


@pytest.mark.parametrize("kwargs, reason", [
    (dict(start_values={"kq": 50.0}), "kq"),
    (dict(start_values={"u": 2.0}), "u"),
    (dict(output_interval=-1e-3), "output_interval"),
    (dict(output=["theta", "tehta"]), "tehta"),
    (dict(start_values={"theta": 0.1}), "output"),
    (dict(relative_tolerance=-1.0), "relative_tolerance"),
    (dict(start_values={"tau": 1.5}), "tau"),
])
def test_bad_input_raises_value_error_with_the_reason(kwargs, reason):
    arguments = dict(stop_time=1.0, output_interval=1e-3)
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=reason):
        reflexstance.simulate(**arguments)


def test_out_of_range_parameter_reason_is_the_fmus(fmu_path):
    from reflexstance._native import stability as _  # noqa: F401
    with pytest.raises(ValueError) as raised:
        reflexstance.simulate(stop_time=1.0, output_interval=1e-3, start_values={"u": 2.0})
    # The FMU's own words for it (Params::validate), as its logger gives them to fmpy.
    messages = []
    try:
        with pytest.raises(Exception):
            simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=1.0, output_interval=1e-3,
                         start_values={"u": 2.0}, logger=lambda *args: messages.append(args[-1].decode()),
                         debug_logging=False)
    finally:
        restore_fmpy_logger()
    assert any(str(raised.value) in m for m in messages), (str(raised.value), messages)


def restore_fmpy_logger():
    """fmpy 0.3.32 routes every FMU's log through one process-wide proxy (fmpy/logging), and
    `simulate_fmu(logger=...)` points that proxy at a callback that dies with the call: the
    next FMU that logs through fmpy's default callbacks then calls freed memory (a segfault
    in fmi2DoStep, seen in test_doors when garbage collection came late). Point it back at
    fmpy's own printer, kept alive here (a fresh struct each time: the proxy overwrites the
    logger field of the one it is given with itself)."""
    from ctypes import byref

    from fmpy.fmi1 import printLogMessage
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(printLogMessage)
    _KEPT.append(callbacks)
    addLoggerProxy(byref(callbacks))


_KEPT: list = []  # the structs the proxy's printer lives in, for the life of the process


def test_simulate_many_equals_one_by_one():
    experiments = [{"kp": kp, "kv": kv} for kp, kv in [(50, 10), (80, 15), (200, 20), (40, 5), (60, 12)]]
    kwargs = dict(stop_time=4.0, output_interval=1e-3, input=PUSH)
    one_by_one = [reflexstance.simulate(start_values=s, **kwargs) for s in experiments]
    for threads in (1, 2, None):
        many = reflexstance.simulate_many(experiments, threads=threads, **kwargs)
        assert len(many) == len(experiments)
        for a, b in zip(many, one_by_one):
            np.testing.assert_array_equal(a, b)
            assert a.fell_at == b.fell_at
    with pytest.raises(ValueError, match="experiment 1"):
        reflexstance.simulate_many([{"kp": 50}, {"u": 2.0}], **kwargs)


def test_stability_and_roots_equal_the_fmus_calculated_parameters(fmu_path):
    names = ["lambda_re", "lambda_im", "kp_min", "K_ankle"]
    start = {"kp": 50.0, "kv": 10.0}
    through_fmu = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=1e-3, output_interval=1e-3,
                               start_values=start, output=names)
    native = reflexstance.stability(start)
    for name in names:
        assert native[name] == through_fmu[name][0], name
    roots = reflexstance.roots(start, 3)
    assert len(roots) == 3
    assert roots[0].real == native["lambda_re"] and roots[0].imag == native["lambda_im"]
    assert roots[0].real >= roots[1].real >= roots[2].real


def test_kp_min_nan_with_the_reason_where_the_reflexes_cannot_act():
    with pytest.warns(RuntimeWarning, match="kp_min"):
        values = reflexstance.stability({"u": 0.0})
    assert math.isnan(values["kp_min"])
    assert math.isfinite(values["lambda_re"]) and math.isfinite(values["K_ankle"])


def test_the_gil_is_released_while_it_runs():
    # The main thread spins while a thread runs the native call; with the GIL held it
    # would barely run (measured with the release removed: 1 % of the rate it spins at
    # beside a sleeping thread; released: 30-100 %).
    import threading
    experiments = [{"kp": 50.0 + i, "kv": 10.0, "theta_0": 0.01} for i in range(96)]

    def spin_rate(target):
        thread = threading.Thread(target=target)
        spins, started = 0, time.perf_counter()
        thread.start()
        while thread.is_alive():
            spins += 1
        return spins / (time.perf_counter() - started)

    beside_sleep = spin_rate(lambda: time.sleep(0.1))
    beside_native = spin_rate(lambda: reflexstance.simulate_many(experiments, stop_time=10.0, output_interval=1.0,
                                                                  output=["theta"], threads=1))
    assert beside_native > 0.15 * beside_sleep, (beside_native, beside_sleep)
