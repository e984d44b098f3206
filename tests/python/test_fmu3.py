"""The FMI 3.0 FMU (target/fmu/fmi3/ReflexStance.fmu) checked like the FMI 2.0 one.

* fmpy's validator, on the FMI 3.0 schema: no problems;
* the same interface as the FMI 2.0 FMU: names, value references, units, causalities,
  variabilities and start values read back from both modelDescription.xml files;
* fmpy.simulate_fmu on the reference push gives the FMI 2.0 FMU's numbers bit for bit, and
  both match the independent jitcdde reference;
* the fall: with earlyReturnAllowed, fmi3DoStep returns at the fall (earlyReturn = true,
  terminateSimulation = true, lastSuccessfulTime = the FMI 2.0 FMU's fmi2LastSuccessfulTime,
  |theta| = theta_fall there); without it, fmi3OK with terminateSimulation = true and the time
  at the fall; simulate_fmu ends the run cleanly there in both cases;
* FMU state: get/set and serialize/deserialize continue bit for bit, in a fresh instance too.
"""
import os
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmu_helpers import (OUTPUTS, assert_container_follows_the_reference, assert_fmutool_finds_no_error,
                         pulse_signal, reference, wrap_in_container)
from reference_cases import CASES

HERE = Path(__file__).resolve().parent
H = 1e-3


@pytest.fixture(scope="session")
def fmu3_path(fmu_path) -> Path:
    path = Path(os.environ.get("REFLEXSTANCE_FMU3", fmu_path.parent / "fmi3" / "ReflexStance.fmu"))
    if not path.is_file():
        pytest.fail(f"FMI 3.0 FMU not found at {path}: `cargo run --release -- pack` writes it")
    return path


@pytest.fixture(scope="session")
def md3(fmu3_path):
    return read_model_description(str(fmu3_path))


@pytest.fixture(scope="session")
def unzip3(fmu3_path, tmp_path_factory):
    return extract(str(fmu3_path), unzipdir=str(tmp_path_factory.mktemp("fmu3")))


def test_fmpy_validates_the_fmi3_fmu(fmu3_path, md3):
    assert md3.fmiVersion == "3.0"
    problems = validate_fmu(str(fmu3_path))
    assert problems == [], "\n".join(problems)


def test_same_variables_as_the_fmi2_fmu(fmu_path, md3):
    md2 = read_model_description(str(fmu_path))
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables if v.causality != "independent"}
    assert list(v2) == list(v3)
    for name, a in v2.items():
        b = v3[name]
        assert b.type == "Float64", name
        assert (a.valueReference, a.causality, a.variability, a.initial, a.description) == \
               (b.valueReference, b.causality, b.variability, b.initial, b.description), name
        # FMI 3: the unit and display unit come with the variable's declared type.
        t = b.declaredType
        assert (a.unit, a.displayUnit) == ((t.unit, t.displayUnit) if t else (None, None)), name
        assert a.start == b.start, name
    time = [v for v in md3.modelVariables if v.causality == "independent"]
    assert [(v.name, v.declaredType.unit) for v in time] == [("time", "s")]
    cs = md3.coSimulation
    assert cs.canHandleVariableCommunicationStepSize and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.maxOutputDerivativeOrder == 2 and md2.coSimulation.maxOutputDerivativeOrder == 2
    assert {u.name for u in md2.unitDefinitions} == {u.name for u in md3.unitDefinitions}


def run(path, case, tolerance=None, **kwargs):
    return simulate_fmu(
        str(path), fmi_type="CoSimulation", stop_time=case.t_end, output_interval=case.csv_step,
        start_values=dict(case.params), relative_tolerance=tolerance,
        input=pulse_signal(case.amplitude, case.t_on, case.t_off, case.t_end),
        output=list(OUTPUTS), **kwargs)


@pytest.mark.parametrize("tolerance", [None, 1e-9], ids=["default-tol", "tol1e-9"])
def test_reference_push_is_the_fmi2_fmus_bit_for_bit(fmu_path, fmu3_path, tolerance):
    case = CASES["pulse_kp50_kv10"]
    r2 = run(fmu_path, case, tolerance)
    r3 = run(fmu3_path, case, tolerance)
    assert r2.dtype.names == r3.dtype.names and len(r2) == len(r3)
    for col in r2.dtype.names:
        same = r2[col].view(np.uint64) == r3[col].view(np.uint64)
        assert same.all(), f"{col}: first difference at row {np.argmin(same)}"


@pytest.mark.parametrize("name", list(CASES))
def test_fmi3_matches_the_jitcdde_reference(fmu3_path, name):
    from test_fmu_simulate import BOUNDS, on_reference_grid
    case = CASES[name]
    ref = reference(case)
    res = on_reference_grid(run(fmu3_path, case), ref)
    for col in OUTPUTS:
        scale = np.max(np.abs(ref[col] - ref[col][0]))
        err = np.max(np.abs(res[col] - ref[col]))
        assert err < BOUNDS[None] * scale, f"{name} {col}: error {err:.3e} vs motion {scale:.3e}"


# Below the fold gain (kp = 0) a push makes the body fall (test_fmu_bad_input.py).
FALL = {"kp": 0.0, "kv": 10.0}


def slave3(md3, unzip3, name="fmi3", early_return=False, messages=None):
    def log(env, status, category, message):
        if messages is not None:
            messages.append((status, category.decode(), message.decode()))
    s = FMU3Slave(guid=md3.guid, unzipDirectory=unzip3, modelIdentifier=md3.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(earlyReturnAllowed=early_return, logMessage=log)
    return s


def vr(md, name):
    return next(v.valueReference for v in md.modelVariables if v.name == name)


def fmi2_fall_time(fmu_path, tmp_path):
    """The FMI 2.0 FMU on the same run: fmi2LastSuccessfulTime after the discarded step."""
    md2 = read_model_description(str(fmu_path))
    d = extract(str(fmu_path), unzipdir=str(tmp_path / "fmu2"))
    s = FMU2Slave(guid=md2.guid, unzipDirectory=d, modelIdentifier=md2.coSimulation.modelIdentifier, instanceName="fmi2")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setReal([vr(md2, k) for k in FALL], list(FALL.values()))
    s.enterInitializationMode()
    s.exitInitializationMode()
    m_p = vr(md2, "M_p")
    from fmpy.fmi1 import FMICallException
    try:
        for k in range(30000):
            t = k * H
            s.setReal([m_p], [10.0 if 1.0 <= t < 1.1 - 1e-12 else 0.0])
            s.doStep(t, H)
        pytest.fail("the body did not fall in 30 s")
    except FMICallException as e:
        assert e.status == 2
    fell = s.getRealStatus(fmi2LastSuccessfulTime)
    s.terminate()
    s.freeInstance()
    return fell


def step_until_fall(s, md3):
    s.enterInitializationMode(startTime=0.0)
    s.setFloat64([vr(md3, k) for k in FALL], list(FALL.values()))
    s.exitInitializationMode()
    m_p = vr(md3, "M_p")
    for k in range(30000):
        t = k * H
        s.setFloat64([m_p], [10.0 if 1.0 <= t < 1.1 - 1e-12 else 0.0])
        result = s.doStep(t, H)
        if result[1]:
            return t, result
    pytest.fail("the body did not fall in 30 s")


@pytest.mark.parametrize("early_return", [True, False], ids=["earlyReturnAllowed", "no-early-return"])
def test_the_fall_ends_the_step_at_the_fall_time(fmu_path, md3, unzip3, tmp_path, early_return):
    messages = []
    s = slave3(md3, unzip3, early_return=early_return, messages=messages)
    t, (event, terminate, early, last) = step_until_fall(s, md3)
    assert (event, terminate, early) == (False, True, early_return)
    assert t < last < t + H, "the fall lies inside the step"
    assert last == fmi2_fall_time(fmu_path, tmp_path), "the FMI 2.0 FMU falls at the same time"
    theta, theta_fall = s.getFloat64([vr(md3, "theta"), vr(md3, "theta_fall")])
    assert abs(abs(theta) - theta_fall) < 1e-6 * theta_fall, "the state is the one at the fall"
    assert s.getFloat64([vr(md3, "time")]) == [last]
    # A further step is refused with the reason (and the instance is then terminated).
    from fmpy.fmi1 import FMICallException
    with pytest.raises(FMICallException):
        s.doStep(last, H)
    assert any("terminateSimulation" in m for st, _, m in messages if st == 3), messages
    s.reset()
    s.freeInstance()


@pytest.mark.parametrize("early_return", [True, False], ids=["earlyReturnAllowed", "no-early-return"])
def test_simulate_fmu_ends_cleanly_at_the_fall(fmu3_path, early_return):
    sig = pulse_signal(10.0, 1.0, 1.1, 30.0)
    res = simulate_fmu(str(fmu3_path), fmi_type="CoSimulation", stop_time=30.0, output_interval=H,
                       start_values=FALL, input=sig, output=["theta"], early_return_allowed=early_return)
    assert res["time"][-1] < 29.0, "the run ended at the fall"
    assert abs(res["theta"][-1]) >= 0.5 * (1 - 1e-6)
    if early_return:
        off_grid = abs(res["time"][-1] / H - round(res["time"][-1] / H))
        assert off_grid > 1e-6, "with early return the last row is the fall time itself"


def test_state_restores_bit_for_bit_in_a_fresh_instance(md3, unzip3):
    case = CASES["pulse_kp50_kv10"]
    a = slave3(md3, unzip3, "a")
    a.enterInitializationMode(startTime=0.0)
    a.setFloat64([vr(md3, k) for k in case.params], list(case.params.values()))
    a.exitInitializationMode()
    m_p, outs = vr(md3, "M_p"), [vr(md3, n) for n in OUTPUTS]
    push = lambda t: case.amplitude if case.t_on <= t < case.t_off - 1e-12 else 0.0  # noqa: E731

    def steps(slave, ks):
        """The outputs after each step k of `ks`, the push set before it."""
        out = []
        for k in ks:
            slave.setFloat64([m_p], [push(k * H)])
            slave.doStep(k * H, H)
            out.append(slave.getFloat64(outs))
        return np.array(out)

    steps(a, range(1050))
    state = a.getFMUState()
    blob = a.serializeFMUState(state)
    rest = steps(a, range(1050, 2000))
    a.setFMUState(state)
    again = steps(a, range(1050, 2000))
    assert np.array_equal(rest.view(np.uint64), again.view(np.uint64))
    a.freeFMUState(state)
    b = slave3(md3, unzip3, "b")
    restored = b.deserializeFMUState(blob)
    b.setFMUState(restored)
    fresh = steps(b, range(1050, 2000))
    assert np.array_equal(np.array(rest).view(np.uint64), np.array(fresh).view(np.uint64))
    # The output derivatives agree with the outputs' finite differences.
    d1 = b.getOutputDerivatives([outs[0]], [1])[0]
    b.freeFMUState(restored)
    b.freeInstance()
    a.freeInstance()
    theta = np.array(fresh)[:, 0]
    # second-order backward difference at the last point
    assert d1 == pytest.approx((3 * theta[-1] - 4 * theta[-2] + theta[-3]) / (2 * H), rel=1e-2, abs=1e-9)


def test_other_types_are_refused_with_the_reason(md3, unzip3):
    messages = []
    s = slave3(md3, unzip3, messages=messages)
    assert s.getInt32([]) == []
    from fmpy.fmi1 import FMICallException
    with pytest.raises(FMICallException):
        s.getInt32([vr(md3, "kp")])
    assert any("kp" in m and "Float64" in m and "Int32" in m for _, _, m in messages), messages
    s.freeInstance()


# A second, independent FMI 3 importer: fmu-manipulation-toolbox (PyPI, Renault). Its checker
# reads the FMI 3.0 schema and rules; its container's C runtime (container.so, in the wheel)
# loads ReflexStance.so from binaries/x86_64-linux and drives it through the FMI 3.0 C API,
# while fmpy only talks to the (FMI 2.0) container. A third, the Rust `fmi` crate, is
# tests/fmi3_importer (run by tests/run.sh). libcosimpy 0.0.6 refuses FMI 3 ("Unsupported
# FMI version").

def test_fmutool_checks_the_fmi3_fmu(fmu3_path):
    assert_fmutool_finds_no_error(fmu3_path, "3.0")


def test_container_runtime_drives_the_fmi3_fmu(fmu3_path, tmp_path):
    container = wrap_in_container(fmu3_path, tmp_path / "container3")
    import zipfile
    inner = zipfile.ZipFile(container).namelist()
    assert "resources/00/binaries/x86_64-linux/ReflexStance.so" in inner, inner
    case = CASES["pulse_kp50_kv10"]
    res, theta, peak = assert_container_follows_the_reference(container, case)
    rows = pulse_signal(case.amplitude, case.t_on, case.t_off, case.t_end)
    # And the same motion as fmpy driving the FMI 3 FMU directly (to rounding).
    direct = simulate_fmu(str(fmu3_path), fmi_type="CoSimulation", stop_time=case.t_end, output_interval=1e-3,
                          start_values=dict(case.params), input=rows, output=["theta"])
    n = min(len(direct), len(res))
    assert np.max(np.abs(direct["theta"][:n] - res[theta][:n])) < 1e-12 * peak


def test_state_continues_bit_for_bit_in_another_process(md3, unzip3, tmp_path):
    """Serialized here, restored in a fresh Python process (the blob holds no pointers)."""
    import subprocess
    import sys
    outs = [vr(md3, n) for n in OUTPUTS]
    m_p = vr(md3, "M_p")
    a = slave3(md3, unzip3, "here")
    a.enterInitializationMode(startTime=0.0)
    a.exitInitializationMode()
    for k in range(300):
        a.setFloat64([m_p], [10.0 if 100 <= k < 200 else 0.0])
        a.doStep(k * H, H)
    state = a.getFMUState()
    (tmp_path / "state.bin").write_bytes(a.serializeFMUState(state))
    here = []
    for k in range(300, 800):
        a.doStep(k * H, H)
        here.append(a.getFloat64(outs))
    a.freeFMUState(state)
    a.freeInstance()
    script = f"""
import sys, numpy as np
from fmpy.fmi3 import FMU3Slave
s = FMU3Slave(guid={md3.guid!r}, unzipDirectory={str(unzip3)!r}, modelIdentifier="ReflexStance", instanceName="there")
s.instantiate()
st = s.deserializeFMUState(open({str(tmp_path / 'state.bin')!r}, 'rb').read())
s.setFMUState(st)
rows = []
for k in range(300, 800):
    s.doStep(k * {H!r}, {H!r})
    rows.append(s.getFloat64({outs!r}))
np.save({str(tmp_path / 'there.npy')!r}, np.array(rows))
s.freeFMUState(st)
s.freeInstance()
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    there = np.load(tmp_path / "there.npy")
    assert np.array_equal(np.array(here).view(np.uint64), there.view(np.uint64))
