"""Bad input through fmpy: every one must be refused with fmi2Error (fmpy raises
FMICallException), with a logged reason, and leave the instance as it was -- proven by
continuing it next to a clean twin and comparing the outputs bit for bit."""
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_helpers import FMI2_ERROR, OUTPUTS, Slave

H = 1e-3
PULSE = (10.0, 1.0, 1.1)
K_BAD = 1200  # t = 1.2 s, mid-sway
STANDARD_CATEGORIES = {"logEvents", "logSingularLinearSystems", "logNonlinearSystems",
                       "logDynamicStateSelection", "logStatusWarning", "logStatusDiscard",
                       "logStatusError", "logStatusFatal", "logStatusPending", "logAll"}


def running_pair(slave_factory):
    bad, clean = slave_factory("bad"), slave_factory("clean")
    for s in (bad, clean):
        s.initialize()
        s.run(0, K_BAD, H, pulse=PULSE)
    return bad, clean


def assert_refused(slave, call, *words, status=FMI2_ERROR):
    n = len(slave.messages)
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == status, f"status {info.value.status}, expected {status}"
    new = slave.messages[n:]
    errors = [m for s, _, m in new if s >= status]
    assert errors, f"nothing logged with status >= {status}; got {new}"
    text = " ".join(errors).lower()
    for w in words:
        assert w.lower() in text, f"{w!r} not in the logged reason: {errors}"
    for s, category, _ in new:
        assert category, "a message without category"


def assert_same_continuation(bad, clean, k_from=K_BAD, k_to=K_BAD + 500):
    _, rows_bad = bad.run(k_from, k_to, H, pulse=PULSE)
    _, rows_clean = clean.run(k_from, k_to, H, pulse=PULSE)
    assert rows_bad.tobytes() == rows_clean.tobytes(), "the refused call changed the instance"


BAD_CALLS = {
    "M_p NaN": (lambda s: s.set(M_p=math.nan), ("M_p",)),
    "M_p inf": (lambda s: s.set(M_p=math.inf), ("M_p",)),
    "du_sol NaN": (lambda s: s.set(du_sol=math.nan), ("du_sol",)),
    "kp NaN": (lambda s: s.set(kp=math.nan), ("kp",)),
    "u = 2": (lambda s: s.set(u=2.0), ()),
    "u = -0.1": (lambda s: s.set(u=-0.1), ()),
    "tau = -1 (fixed, after init)": (lambda s: s.set(tau=-1.0), ("tau",)),
    "mass changed after init (fixed)": (lambda s: s.set(mass=70.0), ("mass",)),
    "setReal unknown value reference": (lambda s: s.fmu.setReal([99999], [1.0]), ("99999",)),
    "getReal unknown value reference": (lambda s: s.fmu.getReal([99999]), ("99999",)),
    "doStep h = 0": (lambda s: s.step(K_BAD * H, 0.0), ()),
    "doStep h < 0": (lambda s: s.step(K_BAD * H, -1e-3), ()),
    "doStep h NaN": (lambda s: s.step(K_BAD * H, math.nan), ()),
    "doStep at the wrong time": (lambda s: s.step(K_BAD * H + 0.5, 1e-3), ()),
}


@pytest.mark.parametrize("name", list(BAD_CALLS))
def test_bad_call_is_refused_and_changes_nothing(slave_factory, name):
    call, words = BAD_CALLS[name]
    bad, clean = running_pair(slave_factory)
    before = bad.get("M_p", "u", "kp", "tau", "mass", "du_sol", *OUTPUTS)
    assert_refused(bad, lambda: call(bad), *words)
    assert bad.get("M_p", "u", "kp", "tau", "mass", "du_sol", *OUTPUTS) == before
    assert_same_continuation(bad, clean)


def test_communication_point_jitter_is_accepted(slave_factory):
    """0.1 accumulated from ten steps of 0.01 is 0.09999999999999999: not an error."""
    s = slave_factory("jitter")
    s.initialize()
    t = 0.0
    for _ in range(10):
        s.step(t, 0.01)
        t += 0.01
    assert t != 0.1
    s.step(t, 0.01)
    s.step(0.11, 0.01)
    assert all(math.isfinite(v) for v in s.get(*OUTPUTS))


def test_do_step_before_initialization_is_refused(slave_factory):
    s = slave_factory("early")
    assert_refused(s, lambda: s.step(0.0, 1e-3))
    # still usable afterwards
    s.initialize()
    clean = slave_factory("clean")
    clean.initialize()
    assert_same_continuation(s, clean, 0, 1200)


@pytest.mark.parametrize("values,word", [
    (dict(tau=-1.0), "tau"),
    (dict(tau=1e6), "tau"),  # beyond any history the instance could allocate
    (dict(u=2.0), "u"),
    (dict(kp=math.nan), "kp"),
    (dict(mass=math.inf), "mass"),
], ids=["tau<0", "tau huge", "u=2", "kp NaN", "mass inf"])
def test_bad_parameter_before_initialization_is_refused(slave_factory, values, word):
    """Refused either by setReal or, at the latest, by exitInitializationMode."""
    s = slave_factory("params")
    n = len(s.messages)
    with pytest.raises(FMICallException):
        s.set(**values)
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
    errors = s.errors_after(n)
    assert errors, "no reason logged"
    assert word in " ".join(errors), f"{word!r} not named in {errors}"


def test_wrong_guid_is_refused_with_a_reason(model_description, unzip_dir):
    messages = []
    with pytest.raises(Exception, match="instantiate"):
        Slave(model_description, unzip_dir, "wrong-guid",
              guid="{00000000-0000-0000-0000-000000000000}", messages=messages)
    assert any(s >= FMI2_ERROR and "guid" in m.lower() for s, _, m in messages), messages


def test_error_messages_use_standard_categories(slave_factory, model_description):
    bad, _ = running_pair(slave_factory)
    n = len(bad.messages)
    with pytest.raises(FMICallException):
        bad.set(M_p=math.nan)
    declared = {c.name for c in model_description.logCategories}
    for status, category, message in bad.messages[n:]:
        assert category in (declared or STANDARD_CATEGORIES), category


def test_a_fall_is_reported_not_turned_into_nan(slave_factory):
    """Below the fold gain (kp_min = 11.7 1/m at u = 0.1) the ankle stiffness is negative:
    after a push the body falls (kp = 0: real root +0.933 1/s; jitcdde has theta = 0.17 rad
    at 6 s and accelerating). The step that crosses theta_fall ends with fmi2Discard
    (variable table), outputs stay finite, and a reason is logged."""
    s = slave_factory("fall")
    s.initialize(kp=0.0, kv=10.0)
    theta_fall = s.get("theta_fall")[0]
    n = len(s.messages)
    with pytest.raises(FMICallException) as info:
        s.run(0, 30000, H, pulse=PULSE)
    assert info.value.status == 2, "expected fmi2Discard"
    values = s.get(*OUTPUTS)
    assert all(math.isfinite(v) for v in values), values
    assert abs(values[0]) >= theta_fall * 0.99
    assert [m for st, _, m in s.messages[n:] if st >= 2], "the fall was not logged"
