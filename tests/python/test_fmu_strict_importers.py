"""The packed FMU read the way strict importers read it (fmusim, the FMU Compliance
Checker): every Real variable of modelDescription.xml, after initialization and after a
step, for parameter sets the FMU accepts but whose calculated parameters may not exist.
fmusim ends a run at the first status above OK, so every read answers fmi2OK / fmi3OK; a
value that does not exist is NaN with the reason logged under logStatusWarning. fmusim
itself is not on PyPI (it ships in the Reference-FMUs release archives, which this machine
cannot fetch), so its reading pattern is reproduced through the C API, by
tests/c/fmu_runner.c in its strict mode (it ends at the first status other than OK, as
fmusim does), and by fmpy's simulate_fmu asking for every variable.
"""
import ctypes
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import Slave

FMI2_OK, FMI2_WARNING = 0, 1
CALCULATED = {"lambda_re", "lambda_im", "kp_min", "K_ankle"}
A_MIN = 1e-5  # the start value of a_min in modelDescription.xml (checked below)

EDGE_CASES = {
    "u = 0": dict(u=0.0),
    "u = a_min": dict(u=A_MIN),
    "u = 1": dict(u=1.0),
    "SC = 1e10": dict(SC=1e10),
    "kp = kv = 0": dict(kp=0.0, kv=0.0),
    "u = 0, kf = 2e-4": dict(u=0.0, kf=2e-4),
}


def real_variables(model_description):
    return [(v.name, v.valueReference) for v in model_description.modelVariables if v.type == "Real"]


def raw_get_real(slave, vrs):
    """fmi2GetReal through the C function itself: fmpy's getReal hides the status."""
    function = slave.fmu.dll.fmi2GetReal
    function.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.POINTER(ctypes.c_double)]
    function.restype = ctypes.c_int
    refs = (ctypes.c_uint * len(vrs))(*vrs)
    values = (ctypes.c_double * len(vrs))()
    status = function(slave.fmu.component, refs, len(vrs), values)
    return status, list(values)


def read_everything(slave, variables, where):
    """Every variable alone and all in one call; returns the names read as NaN."""
    unavailable = []
    singles = []
    for name, vr in variables:
        n = len(slave.messages)
        status, (value,) = raw_get_real(slave, [vr])
        assert status == FMI2_OK, (where, name, status, slave.messages[n:])
        if math.isnan(value):
            reasons = [m for s, c, m in slave.messages[n:] if s == FMI2_WARNING and c == "logStatusWarning"
                       and name in m and "NaN" in m]
            assert reasons, (where, name, slave.messages[n:])
            unavailable.append(name)
        else:
            assert math.isfinite(value), (where, name, value, status)
        singles.append(value)
    status, values = raw_get_real(slave, [vr for _, vr in variables])
    assert status == FMI2_OK, where
    np.testing.assert_array_equal(values, singles, err_msg=where)  # NaN equals NaN here
    return unavailable


def test_the_start_value_of_a_min_is_the_one_tested(model_description):
    start = {v.name: v.start for v in model_description.modelVariables}
    assert float(start["a_min"]) == A_MIN


@pytest.mark.parametrize("case", EDGE_CASES)
def test_every_real_variable_reads_without_error(slave_factory, model_description, case):
    variables = real_variables(model_description)
    assert len(variables) > 40
    slave = slave_factory(case, logging_on=True)
    slave.set(**EDGE_CASES[case])
    slave.fmu.setupExperiment(tolerance=1e-6, startTime=0.0)
    slave.fmu.enterInitializationMode()
    in_initialization = read_everything(slave, variables, f"{case}, in initialization mode")
    slave.fmu.exitInitializationMode()
    after_initialization = read_everything(slave, variables, f"{case}, after initialization")
    slave.step(0.0, 0.01)
    after_step = read_everything(slave, variables, f"{case}, after a step")
    assert in_initialization == after_initialization == after_step
    assert set(after_step) <= CALCULATED, after_step
    # The cases whose values do not exist (no fold gain, the excitation on its clip) do show it.
    if case in ("u = 0", "u = a_min", "u = 1", "SC = 1e10"):
        assert after_step, f"{case}: every calculated parameter exists?"


def test_the_reasons_describe_the_case_at_hand(slave_factory):
    messages = {}
    for case in ("u = a_min", "u = 1", "u = 0"):
        slave = slave_factory(case, logging_on=True)
        slave.initialize(tolerance=1e-6, **EDGE_CASES[case])
        n = len(slave.messages)
        assert all(math.isnan(v) for v in slave.get("kp_min"))
        messages[case] = " ".join(m for s, _, m in slave.messages[n:] if s == FMI2_WARNING)
    assert "lower clip a_min = 1e-5" in messages["u = a_min"] and "upper" not in messages["u = a_min"], messages
    assert "upper clip 1" in messages["u = 1"] and "a_min" not in messages["u = 1"], messages
    assert "no fold gain" in messages["u = 0"], messages


@pytest.mark.parametrize("case", EDGE_CASES)
def test_simulate_fmu_asking_for_every_variable_completes(fmu_path, model_description, case):
    """fmpy's simulate_fmu reads the requested variables at every output point and raises
    on fmi2Error; asked for all of them it runs to the end, NaN where a value does not
    exist, numbers everywhere else."""
    names = [name for name, _ in real_variables(model_description)]
    result = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=0.05, output_interval=0.01,
                          relative_tolerance=1e-6, start_values=EDGE_CASES[case], output=names)
    assert result["time"][-1] == pytest.approx(0.05)
    for name in names:
        column = result[name]
        if np.isnan(column).any():
            assert name in CALCULATED and np.isnan(column).all(), (case, name)
        else:
            assert np.isfinite(column).all(), (case, name)


def test_resource_locations_as_importers_write_them(model_description, unzip_dir):
    """fmi2Instantiate of the packed library with the fmuResourceLocation forms importers
    pass (fmpy writes file:///...; others FILE:///..., file:/..., file://localhost/...,
    a plain path, nothing): all accepted; a relative path is refused with the reason."""
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation

    resources = (unzip_dir / "resources").resolve()
    uri = resources.as_uri()  # file:///...
    path = uri[len("file://"):]
    messages = []
    logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: messages.append(message.decode()))
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger
    slave = FMU2Slave(guid=model_description.guid, unzipDirectory=str(unzip_dir),
                      modelIdentifier=model_description.coSimulation.modelIdentifier, instanceName="locations")
    try:
        def instantiate(location):
            encoded = None if location is None else location.encode()
            return slave.fmi2Instantiate(b"locations", fmi2CoSimulation, model_description.guid.encode(), encoded,
                                         ctypes.byref(callbacks), 0, 0)
        for location in (uri, "FILE://" + path, "file:" + path, "file://LOCALHOST" + path, str(resources),
                         uri.replace("resources", "re%73ources"), "", None):
            component = instantiate(location)
            assert component, (location, messages)
            slave.fmi2FreeInstance(component)
        messages.clear()
        assert not instantiate("fmu/resources")
        assert any("'fmu/resources' cannot be a location" in m and "relative path" in m for m in messages), messages
    finally:
        slave.freeLibrary()


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("case", EDGE_CASES)
def test_an_importer_that_stops_at_the_first_status_above_ok_runs_every_edge_case(fmu_path, case, version, tmp_path):
    """fmu_runner in strict mode (as fmusim: the run ends at the first status other than
    OK, initialization included) reads every Real variable after initialization and at
    every output point of 0.5 s: it runs to the end, NaN only where a calculated parameter
    does not exist, with the reason logged as a warning."""
    import shutil
    import struct
    import subprocess
    import zipfile
    from fmpy import read_model_description
    from conftest import REPO_ROOT

    fmu = fmu_path if version == 2 else fmu_path.parent / "fmi3" / fmu_path.name
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path / "fmu")
    description = read_model_description(str(fmu))
    library = next((tmp_path / "fmu" / "binaries").glob(f"{'linux64' if version == 2 else 'x86_64-linux'}/*.so"))
    runner = tmp_path / "runner"
    c_dir = REPO_ROOT / "tests" / "c"
    subprocess.run([shutil.which("gcc") or "cc", "-std=c99", "-O1", "-D_POSIX_C_SOURCE=200809L", f"-I{c_dir}",
                    str(c_dir / "fmu_runner.c"), "-o", str(runner), "-ldl"], check=True)
    bits = lambda x: format(struct.unpack("<Q", struct.pack("<d", x))[0], "016x")
    real = "Real" if version == 2 else "Float64"
    vrs = {v.name: v.valueReference for v in description.modelVariables if v.type == real}
    assert len(vrs) > 40
    everything = " ".join(str(vr) for vr in vrs.values())
    script = ["strict", "instantiate strict"] + [f"set {vrs[n]} {bits(x)}" for n, x in EDGE_CASES[case].items()] + [
        f"init {bits(1e-6)} {bits(0.0)}", f"get {everything}", f"steps {bits(0.0)} {bits(0.01)} 0 50 {everything}", "free"]
    token = description.guid if version == 2 else description.instantiationToken
    location = (tmp_path / "fmu" / "resources").as_uri() if version == 2 else f"{tmp_path / 'fmu' / 'resources'}/"
    run = subprocess.run([str(runner), str(library), str(version), token, location], input="\n".join(script) + "\n",
                         capture_output=True, text=True, timeout=120)
    lines = run.stdout.splitlines()
    assert run.returncode == 0 and not any(line.startswith("strict stop") for line in lines), (case, lines[-5:])
    rows = [line.split() for line in lines if line.startswith(("get", "row"))]
    assert len(rows) == 51 and lines[-1] == "free 0", lines[-3:]
    names = list(vrs)
    value = lambda text: struct.unpack("<d", struct.pack("<Q", int(text, 16)))[0]
    nan_names = {names[i] for row in rows for i, word in enumerate(row[-len(names):]) if math.isnan(value(word))}
    assert nan_names <= CALCULATED, (case, nan_names)
    if case in ("u = 0", "u = a_min", "u = 1", "SC = 1e10"):
        assert nan_names, f"{case}: every calculated parameter exists?"
        reasons = [line for line in lines if line.startswith("log 1 logStatusWarning") and "NaN" in line]
        assert reasons, (case, [line for line in lines if line.startswith("log")][:5])
