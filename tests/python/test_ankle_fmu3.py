"""The FMI 3.0 ReflexAnkle.fmu (target/fmu/fmi3/ReflexAnkle.fmu) checked against the
FMI 2.0 ReflexAnkle.fmu (itself checked against an independent pendulum and the
stance FMU in test_ankle_fmu.py):

* fmpy's validator (FMI 3.0 schema) and fmu-manipulation-toolbox's checker: no problems;
* the same interface as the FMI 2.0 ReflexAnkle: names, value references, units,
  causalities, variabilities, start values; M_mus, F_ta, F_sol depend on theta (FMI 3
  `<Output dependencies>`), the others on nothing; no early return (the actuator cannot fall);
* driven by one fixed sequence of held inputs (FMI 3 has no input derivatives), through fmpy's
  FMU2Slave and FMU3Slave step by step: every output, read after each step and right after
  setting theta at a communication point (direct feedthrough), and the output derivatives,
  bit for bit equal;
* upright rest (theta = 0 held): M_mus stays at its initial value, 0, bit for bit;
* FMU state get/set and serialize/deserialize continue bit for bit in a fresh instance;
* one library, two models: the ankle FMU's binary instantiates the stance model by its token;
  a stance FMU state (live or serialized) given to an ankle instance, and an ankle one to a
  stance instance, is refused with the reason in the log; an unknown token is refused naming
  both models' tokens.
"""
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmu_helpers import assert_fmutool_finds_no_error, packed_fmu

H = 1e-3
N = 600
OUTS = ["M_mus", "F_ta", "F_sol", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol"]


@pytest.fixture(scope="module")
def ankle2_path(fmu_path):
    return packed_fmu(fmu_path, "ReflexAnkle.fmu")


@pytest.fixture(scope="module")
def ankle3_path(fmu_path):
    return packed_fmu(fmu_path, "ReflexAnkle.fmu", fmi3=True)


@pytest.fixture(scope="module")
def md2(ankle2_path):
    return read_model_description(str(ankle2_path))


@pytest.fixture(scope="module")
def md3(ankle3_path):
    return read_model_description(str(ankle3_path))


@pytest.fixture(scope="module")
def dir2(ankle2_path, tmp_path_factory):
    return extract(str(ankle2_path), unzipdir=str(tmp_path_factory.mktemp("ankle2")))


@pytest.fixture(scope="module")
def dir3(ankle3_path, tmp_path_factory):
    return extract(str(ankle3_path), unzipdir=str(tmp_path_factory.mktemp("ankle3")))


def vr(md, name):
    return next(v.valueReference for v in md.modelVariables if v.name == name)


def slave3(md, unzip, name="ankle3", messages=None, token=None):
    def log(env, status, category, message):
        if messages is not None:
            messages.append((status, category.decode(), message.decode()))
    s = FMU3Slave(guid=token or md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(logMessage=log)
    return s


def slave2(md, unzip, name="ankle2"):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate()
    return s


def joint(k):
    """The fixed held input sequence: a lean forward and back with a jolt, theta [rad] and
    omega [rad/s] sampled at the communication points (not each other's derivative: the
    FMU takes them as given)."""
    t = k * H
    theta = 0.02 * np.sin(2 * np.pi * 1.3 * t) + (0.01 if 0.25 <= t < 0.3 else 0.0)
    omega = 0.02 * 2 * np.pi * 1.3 * np.cos(2 * np.pi * 1.3 * t)
    return float(theta), float(omega)


def test_fmpy_and_fmutool_validate_it(ankle3_path, md3):
    assert md3.fmiVersion == "3.0" and md3.coSimulation.modelIdentifier == "ReflexAnkle"
    problems = validate_fmu(str(ankle3_path))
    assert problems == [], "\n".join(problems)
    assert_fmutool_finds_no_error(ankle3_path, "3.0")


def test_same_interface_as_the_fmi2_ankle(md2, md3, model_description):
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables if v.causality != "independent"}
    assert list(v2) == list(v3)
    for name, a in v2.items():
        b = v3[name]
        assert b.type == "Float64", name
        assert (a.valueReference, a.causality, a.variability, a.initial, a.description, a.start) == \
               (b.valueReference, b.causality, b.variability, b.initial, b.description, b.start), name
        t = b.declaredType
        assert (a.unit, a.displayUnit) == ((t.unit, t.displayUnit) if t else (None, None)), name
    depends = {o.variable.name: [d.name for d in o.dependencies] for o in md3.outputs}
    assert depends == {o.variable.name: [d.name for d in o.dependencies] for o in md2.outputs}
    assert depends["M_mus"] == depends["F_ta"] == depends["F_sol"] == ["theta"] and depends["a_sol"] == []
    cs = md3.coSimulation
    assert cs.maxOutputDerivativeOrder == md2.coSimulation.maxOutputDerivativeOrder == 2
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.mightReturnEarlyFromDoStep
    # Its own identity: not the FMI 2 ankle's GUID, not the FMI 3 stance token.
    assert md3.guid not in (md2.guid, model_description.guid)


def drive(set_real, get_real, get_derivatives, do_step, sequence):
    """Steps through `sequence` (theta, omega per communication point): the outputs right after
    the inputs are set (feedthrough) and after each step, and the output derivatives."""
    fed, stepped, derivs = [], [], []
    for k, (theta, omega) in enumerate(sequence):
        set_real(theta, omega)
        fed.append(get_real())
        derivs.append(get_derivatives())
        do_step(k * H)
        stepped.append(get_real())
    return [np.array(x) for x in (fed, stepped, derivs)]


def fmi2_run(md, unzip, sequence, start=None):
    s = slave2(md, unzip)
    s.setupExperiment(startTime=0.0)
    if start:
        s.setReal([vr(md, k) for k in start], list(start.values()))
    s.enterInitializationMode()
    s.exitInitializationMode()
    ins, outs = [vr(md, "theta"), vr(md, "omega")], [vr(md, n) for n in OUTS]
    d_vrs = outs * 2
    d_orders = [1] * len(outs) + [2] * len(outs)
    runs = drive(lambda th, om: s.setReal(ins, [th, om]), lambda: s.getReal(outs),
                 lambda: s.getRealOutputDerivatives(d_vrs, d_orders), lambda t: s.doStep(t, H), sequence)
    s.terminate()
    s.freeInstance()
    return runs


def fmi3_run(md, unzip, sequence, start=None):
    s = slave3(md, unzip)
    s.enterInitializationMode(startTime=0.0)
    if start:
        s.setFloat64([vr(md, k) for k in start], list(start.values()))
    s.exitInitializationMode()
    ins, outs = [vr(md, "theta"), vr(md, "omega")], [vr(md, n) for n in OUTS]
    d_vrs = outs * 2
    d_orders = [1] * len(outs) + [2] * len(outs)

    def step(t):
        event, terminate, early, last = s.doStep(t, H)
        assert (event, terminate, early, last) == (False, False, False, t + H)

    runs = drive(lambda th, om: s.setFloat64(ins, [th, om]), lambda: s.getFloat64(outs),
                 lambda: s.getOutputDerivatives(d_vrs, d_orders), step, sequence)
    s.terminate()
    s.freeInstance()
    return runs


@pytest.mark.parametrize("start", [None, {"kp": 120.0, "tau": 0.03}], ids=["defaults", "kp120-tau30ms"])
def test_held_inputs_give_the_fmi2_ankles_numbers_bit_for_bit(md2, md3, dir2, dir3, start):
    sequence = [joint(k) for k in range(N)]
    r2 = fmi2_run(md2, dir2, sequence, start)
    r3 = fmi3_run(md3, dir3, sequence, start)
    for what, a, b in zip(("after setting theta", "after the step", "output derivatives"), r2, r3):
        same = a.view(np.uint64) == b.view(np.uint64)
        assert same.all(), f"{what}: first difference at row {np.argwhere(~same)[0]}"
    # Not a run that stands still: the moment answers the lean, the reflexes the delayed one.
    m_mus, a_sol = r3[1][:, 0], r3[1][:, 4]
    assert np.ptp(m_mus) > 10.0 and np.ptp(a_sol) > 1e-3


def test_upright_rest_keeps_the_rest_moment_bit_for_bit(md3, dir3):
    s = slave3(md3, dir3, "rest")
    s.enterInitializationMode(startTime=0.0)
    outs = [vr(md3, n) for n in OUTS]
    at_init = s.getFloat64(outs)
    s.exitInitializationMode()
    rows = []
    for k in range(2000):
        s.setFloat64([vr(md3, "theta"), vr(md3, "omega")], [0.0, 0.0])
        s.doStep(k * H, H)
        rows.append(s.getFloat64(outs))
    s.terminate()
    s.freeInstance()
    rows = np.array(rows)
    assert at_init[0] == 0.0, "at rest upright the two muscles' moments cancel"
    assert np.array_equal(rows.view(np.uint64), np.tile(np.array(at_init), (len(rows), 1)).view(np.uint64))


def test_state_continues_bit_for_bit_in_a_fresh_instance(md3, dir3):
    sequence = [joint(k) for k in range(N)]
    ins, outs = [vr(md3, "theta"), vr(md3, "omega")], [vr(md3, n) for n in OUTS]
    a = slave3(md3, dir3, "a")
    a.enterInitializationMode(startTime=0.0)
    a.exitInitializationMode()
    half = N // 2
    for k in range(half):
        a.setFloat64(ins, list(sequence[k]))
        a.doStep(k * H, H)
    state = a.getFMUState()
    blob = a.serializeFMUState(state)

    def rest(s):
        rows = []
        for k in range(half, N):
            s.setFloat64(ins, list(sequence[k]))
            s.doStep(k * H, H)
            rows.append(s.getFloat64(outs))
        return np.array(rows)

    first = rest(a)
    a.setFMUState(state)
    again = rest(a)
    b = slave3(md3, dir3, "b")
    restored = b.deserializeFMUState(blob)
    b.setFMUState(restored)
    fresh = rest(b)
    assert np.array_equal(first.view(np.uint64), again.view(np.uint64))
    assert np.array_equal(first.view(np.uint64), fresh.view(np.uint64))
    # The held piece from before the snapshot is in the state: the delayed reflexes see it.
    assert np.ptp(first[:, 4]) > 0
    for s, st in ((a, state), (b, restored)):
        s.freeFMUState(st)
        s.freeInstance()


@pytest.fixture(scope="module")
def stance_token():
    from conftest import REPO_ROOT
    text = (REPO_ROOT / "modelDescription-fmi3.xml").read_text()
    return text.split('instantiationToken="', 1)[1].split('"', 1)[0]


def test_states_of_one_model_are_refused_by_the_other(md3, dir3, stance_token):
    """One library (the ankle FMU's binary) hosts both models: the stance one by its token."""
    ankle_log, stance_log = [], []
    ankle = slave3(md3, dir3, "ankle", ankle_log)
    stance = slave3(md3, dir3, "stance", stance_log, token=stance_token)
    for s in (ankle, stance):
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        s.doStep(0.0, H)
    # The stance instance is the stance model: it has the pendulum's variables, the ankle's vr differ.
    assert stance.getFloat64([1_000_000]) == [H]
    ankle_state, stance_state = ankle.getFMUState(), stance.getFMUState()
    ankle_blob, stance_blob = ankle.serializeFMUState(ankle_state), stance.serializeFMUState(stance_state)
    cases = [
        (ankle, ankle_log, lambda: ankle.setFMUState(stance_state), "fmi3SetFMUState", "other model"),
        (stance, stance_log, lambda: stance.setFMUState(ankle_state), "fmi3SetFMUState", "other model"),
        (ankle, ankle_log, lambda: ankle.deserializeFMUState(stance_blob), "fmi3DeserializeFMUState", "different FMU"),
        (stance, stance_log, lambda: stance.deserializeFMUState(ankle_blob), "fmi3DeserializeFMUState", "different FMU"),
    ]
    for s, log, call, function, reason in cases:
        s.reset()  # an fmi3Error leaves the instance Terminated; Reset makes it usable again
        del log[:]
        with pytest.raises(FMICallException):
            call()
        assert any(st == 3 and function in m and reason in m for st, _, m in log), log
    # Each still takes its own.
    for s, state, blob in ((ankle, ankle_state, ankle_blob), (stance, stance_state, stance_blob)):
        s.reset()
        s.setFMUState(state)
        own = s.deserializeFMUState(blob)
        s.setFMUState(own)
        s.freeFMUState(own)
        s.freeFMUState(state)
        s.freeInstance()


def test_an_unknown_token_is_refused_naming_both_models(md3, dir3, stance_token):
    messages = []

    def log(env, status, category, message):
        messages.append(message.decode())
    s = FMU3Slave(guid="{not-a-token}", unzipDirectory=dir3, modelIdentifier="ReflexAnkle", instanceName="bad")
    with pytest.raises(Exception):
        s.instantiate(logMessage=log)
    assert any("{not-a-token}" in m and md3.guid in m and stance_token in m for m in messages), messages
