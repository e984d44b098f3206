"""ReflexAnkle.fmu's directional derivatives (fmi2GetDirectionalDerivative and
fmi3GetDirectionalDerivative, providesDirectionalDerivative(s) = true in both model
descriptions): the outputs' slopes in the inputs at a communication point, the muscle states
held, exact (the model's dual numbers). Checked through fmpy against central differences of
the outputs read after setting theta +- h at the same point (the FMU's direct feedthrough),
along a driven run, at the paper's parameters and beyond; linear in the seed; zero for the
outputs without feedthrough and for omega, du_ta, du_sol; refused with the reason for a
non-output unknown, a non-input known, a NaN seed, mismatched FMI 3 lengths; the stance FMU
provides none and says so."""
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from fmu_helpers import packed_fmu

OUTS = ["M_mus", "F_ta", "F_sol", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol"]
INS = ["theta", "omega", "du_ta", "du_sol"]
PARAMS = [dict(), dict(kp=150.0, kv=20.0, kf=2e-5, n_legs=1.0, r=0.05, u=0.2)]


class Ankle:
    """One instance through FMU2Slave or FMU3Slave, the same few calls either way."""

    def __init__(self, path, fmi3, tmp, name="ankle"):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmi3, self.messages = fmi3, []
        unzip = extract(str(path), unzipdir=str(tmp))
        cls = FMU3Slave if fmi3 else FMU2Slave
        self.s = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        if fmi3:
            self.s.instantiate(logMessage=lambda env, status, cat, msg: self.messages.append(msg.decode()))
        else:
            from fmpy.fmi2 import fmi2CallbackLoggerTYPE, fmi2CallbackFunctions, defaultCallbacks
            self._logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self.messages.append(msg.decode()))
            cb = fmi2CallbackFunctions()
            cb.logger, cb.allocateMemory, cb.freeMemory = self._logger, defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
            self.s.instantiate(callbacks=cb, loggingOn=True)

    def set(self, **values):
        refs = [self.vr[n] for n in values]
        (self.s.setFloat64 if self.fmi3 else self.s.setReal)(refs, [float(v) for v in values.values()])

    def get(self, *names):
        return list((self.s.getFloat64 if self.fmi3 else self.s.getReal)([self.vr[n] for n in names]))

    def dd(self, unknowns, knowns, seed):
        return list(self.s.getDirectionalDerivative([self.vr[n] for n in unknowns], [self.vr[n] for n in knowns], seed))

    def start(self, **params):
        self.set(**params)
        if self.fmi3:
            self.s.enterInitializationMode(tolerance=1e-10, startTime=0.0)
        else:
            self.s.setupExperiment(tolerance=1e-10, startTime=0.0)
            self.s.enterInitializationMode()
        self.s.exitInitializationMode()

    def step(self, t, h):
        self.s.doStep(t, h) if not self.fmi3 else self.s.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def free(self):
        try:
            self.s.terminate()
        except FMICallException:  # after an error FMI 3 allows only fmi3FreeInstance
            pass
        self.s.freeInstance()


@pytest.fixture(params=[False, True], ids=["fmi2", "fmi3"])
def ankle(request, fmu_path, tmp_path):
    path = packed_fmu(fmu_path, "ReflexAnkle.fmu", fmi3=request.param)
    a = Ankle(path, request.param, tmp_path)
    yield a
    a.free()


def test_both_model_descriptions_say_so(fmu_path):
    # Read from the packed XML itself: fmpy 0.3.32 looks for FMI 3's attribute under FMI 2's
    # name (providesDirectionalDerivative, without the s) and so reads it as false.
    import zipfile
    import xml.etree.ElementTree as ET

    for fmi3, attribute in ((False, "providesDirectionalDerivative"), (True, "providesDirectionalDerivatives")):
        for name, expected in (("ReflexAnkle.fmu", "true"), ("ReflexStance.fmu", "false")):
            with zipfile.ZipFile(packed_fmu(fmu_path, name, fmi3=fmi3)) as z:
                cs = ET.fromstring(z.read("modelDescription.xml")).find("CoSimulation")
            assert cs.get(attribute) == expected, (name, fmi3)


def central(ankle, name, h=1e-7):
    theta = ankle.get("theta")[0]
    ankle.set(theta=theta + h)
    up = ankle.get(*OUTS)
    ankle.set(theta=theta - h)
    down = ankle.get(*OUTS)
    ankle.set(theta=theta)
    return [(u - d) / (2 * h) for u, d in zip(up, down)]


@pytest.mark.parametrize("params", PARAMS, ids=["paper", "beyond"])
def test_exact_against_central_differences_along_a_run(ankle, params):
    ankle.start(**params)
    h, worst = 1e-3, 0.0
    for k in range(400):
        t = k * h
        ankle.set(theta=0.03 * math.sin(2 * math.pi * 1.1 * t), omega=0.03 * 2 * math.pi * 1.1 * math.cos(2 * math.pi * 1.1 * t))
        if k % 40 == 0:
            exact = ankle.dd(OUTS, ["theta"], [1.0])
            fd = central(ankle, "theta")
            scale = abs(fd[1]) + abs(fd[2])
            for name, e, f in zip(OUTS, exact, fd):
                assert abs(e - f) <= 1e-6 * scale, (t, name, e, f)
                worst = max(worst, abs(e - f) / scale)
            m, f_ta, f_sol = exact[:3]
            n_legs, r = params.get("n_legs", 2.0), params.get("r", 0.04)
            assert m == pytest.approx(n_legs * r * (f_ta - f_sol), rel=1e-12)
            assert exact[3:] == [0.0] * 4  # states: no feedthrough
            assert m < 0  # the tendons resist a new lean
        ankle.step(t, h)


def test_linear_in_the_seed_and_zero_for_the_other_inputs(ankle):
    ankle.start()
    for k in range(100):
        ankle.set(theta=0.01 * k / 100)
        ankle.step(k * 1e-3, 1e-3)
    (k_theta,) = ankle.dd(["M_mus"], ["theta"], [1.0])
    assert ankle.dd(["M_mus"], ["omega", "du_ta", "du_sol"], [1.0, 1.0, 1.0]) == [0.0]
    (combined,) = ankle.dd(["M_mus"], ["theta", "omega", "du_ta"], [2.5, -3.0, 7.0])
    assert combined == pytest.approx(2.5 * k_theta, rel=1e-15)
    # At the upright rest before any step: the tendons alone, -n_legs r (k_ta + k_sol).


def test_initialization_mode_gives_the_rest_states_slopes(ankle):
    if ankle.fmi3:
        ankle.s.enterInitializationMode(tolerance=1e-10, startTime=0.0)
    else:
        ankle.s.setupExperiment(tolerance=1e-10, startTime=0.0)
        ankle.s.enterInitializationMode()
    (m,) = ankle.dd(["M_mus"], ["theta"], [1.0])
    ankle.s.exitInitializationMode()
    (after,) = ankle.dd(["M_mus"], ["theta"], [1.0])
    assert m == after and -2100 < m < -2000


@pytest.mark.parametrize("unknown, known, seed, expected", [
    ("theta", "theta", 1.0, "theta (value reference {theta}) is not an output"),
    ("M_mus", "M_mus", 1.0, "M_mus (value reference {M_mus}) is not an input"),
    ("M_mus", "kp", 1.0, "kp (value reference {kp}) is not an input"),
    ("M_mus", "theta", math.nan, "the seed of theta, NaN, is not a finite number; nothing was written"),
])
def test_bad_calls_are_refused_with_the_reason(ankle, unknown, known, seed, expected):
    ankle.start()
    with pytest.raises(FMICallException):
        ankle.dd([unknown], [known], [seed])
    expected = expected.format(**ankle.vr)
    assert any(expected in m for m in ankle.messages), ankle.messages[-3:]


def test_fmi3_lengths_must_match(fmu_path, tmp_path):
    a = Ankle(packed_fmu(fmu_path, "ReflexAnkle.fmu", fmi3=True), True, tmp_path)
    try:
        a.start()
        with pytest.raises(FMICallException):
            a.s.getDirectionalDerivative([a.vr["M_mus"]], [a.vr["theta"]], [1.0], nSensitivity=2)
        assert any("nSensitivity = 2" in m and "nothing was written" in m for m in a.messages), a.messages[-3:]
    finally:
        a.free()


def test_the_stance_fmu_provides_none(fmu_path, tmp_path):
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_path), unzipdir=str(tmp_path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="stance")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.getDirectionalDerivative([vr["M_mus"]], [vr["M_p"]], [1.0])
    s.terminate()
    s.freeInstance()
