"""The packed FMU's modelDescription.xml as fmpy reads it."""
import math
import zipfile

import pytest
from fmpy.validation import validate_fmu

PARAMETER_UNITS = {
    "u": None, "kp": "1/m", "kv": "s/m", "kf": "1/N", "tau": "s", "SC": None, "n_legs": None,
    "a_min": None, "theta_0": "rad", "omega_0": "rad/s", "mass": "kg", "inertia": "kg.m2",
    "l_com": "m", "g": "m/s2", "r": "m", "l_m0": "m", "l_t": "m", "F_max": "N",
    "tau_ac": "s", "tau_da": "s",
}
PAPER_DEFAULTS = {
    "u": 0.1, "kp": 50.0, "kv": 10.0, "kf": 0.0, "tau": 0.05, "SC": 1000.0, "n_legs": 2.0,
    "theta_0": 0.0, "omega_0": 0.0, "mass": 80.0, "inertia": 121.6, "l_com": 1.0, "g": 9.81,
    "r": 0.04, "l_m0": 0.305, "l_t": 0.27, "l_ce0": 0.1, "l_cesh": 0.03, "F_max": 8792.0,
    "mv_er": 0.5, "mv_vm": 2.0, "mv_sh": 0.2, "mv_shl": 0.5, "mv_ml": 1.3, "se_sh": 4.4,
    "se_xm": 0.043, "tau_ac": 0.01133, "tau_da": 0.03158,
}
OUTPUT_UNITS = {
    "theta": "rad", "omega": "rad/s", "a_ta": None, "a_sol": None, "l_ce_ta": "m",
    "l_ce_sol": "m", "F_ta": "N", "F_sol": "N", "M_mus": "N.m",
}
INPUT_UNITS = {"M_p": "N.m", "M_ext": "N.m", "du_ta": None, "du_sol": None}
# M_p is held over each communication step (zero-order hold): declared discrete, so fmpy's
# signal tables hand the FMU steps (a three-row table is a push). The others are
# continuous: they follow the Taylor polynomial of the derivatives a master sets.
INPUT_VARIABILITY = {"M_p": "discrete", "M_ext": "continuous", "du_ta": "continuous", "du_sol": "continuous"}


def variables(md):
    return {v.name: v for v in md.modelVariables}


def test_fmpy_validate_finds_no_problems(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_archive_layout(fmu_path):
    names = set(zipfile.ZipFile(fmu_path).namelist())
    for required in ("modelDescription.xml", "binaries/linux64/ReflexStance.so",
                     "documentation/index.html"):
        assert required in names, f"{required} missing from the FMU ({sorted(names)})"
    assert any(n.startswith("resources/") for n in names), "no resources/ folder"


def test_co_simulation_capabilities(model_description):
    md = model_description
    assert md.fmiVersion == "2.0"
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == "ReflexStance"
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate
    assert cs.canInterpolateInputs
    assert cs.maxOutputDerivativeOrder == 2


def test_angles_are_rad_with_deg_display_unit(model_description):
    units = {u.name: u for u in model_description.unitDefinitions}
    rad = units["rad"]
    assert rad.baseUnit.rad == 1 and rad.baseUnit.m == 0 and rad.baseUnit.s == 0
    deg = {d.name: d for d in rad.displayUnits}["deg"]
    assert deg.factor == pytest.approx(180.0 / math.pi, rel=1e-12) and deg.offset == 0.0
    rad_s = units["rad/s"]
    assert rad_s.baseUnit.rad == 1 and rad_s.baseUnit.s == -1
    assert {d.name for d in rad_s.displayUnits} == {"deg/s"}
    v = variables(model_description)
    for name in ("theta", "theta_0"):
        assert v[name].unit == "rad" and v[name].displayUnit == "deg", name
    for name in ("omega", "omega_0"):
        assert v[name].unit == "rad/s" and v[name].displayUnit == "deg/s", name


def test_units_are_si_and_defined(model_description):
    units = {u.name: u for u in model_description.unitDefinitions}
    v = variables(model_description)
    for table in (PARAMETER_UNITS, OUTPUT_UNITS, INPUT_UNITS):
        for name, unit in table.items():
            assert name in v, f"variable {name} missing"
            assert v[name].unit == unit, f"{name}: unit {v[name].unit!r}, expected {unit!r}"
            if unit is not None:
                assert unit in units, f"unit {unit} of {name} not in UnitDefinitions"
    si = {"m": (0, 1, 0, 0), "N": (1, 1, -2, 0), "N.m": (1, 2, -2, 0), "s": (0, 0, 1, 0),
          "1/m": (0, -1, 0, 0), "s/m": (0, -1, 1, 0), "1/N": (-1, -1, 2, 0)}
    for name, (kg, m, s, rad) in si.items():
        b = units[name].baseUnit
        assert (b.kg, b.m, b.s, b.rad, b.factor, b.offset) == (kg, m, s, rad, 1.0, 0.0), name


def test_causality_variability_and_paper_defaults(model_description):
    v = variables(model_description)
    for name in ("u", "kp", "kv", "kf"):
        assert (v[name].causality, v[name].variability) == ("parameter", "tunable"), name
    assert v["tau"].causality == "parameter"
    for name, variability in INPUT_VARIABILITY.items():
        assert (v[name].causality, v[name].variability) == ("input", variability), name
        assert float(v[name].start) == 0.0
    for name in OUTPUT_UNITS:
        assert (v[name].causality, v[name].variability) == ("output", "continuous"), name
    for name in ("lambda_re", "lambda_im"):
        assert v[name].causality == "calculatedParameter", name
    for name, value in PAPER_DEFAULTS.items():
        assert float(v[name].start) == pytest.approx(value, rel=1e-12), name
    a_min = float(v["a_min"].start)
    assert 0.0 < a_min <= 1e-3


def test_model_structure_lists_every_output(model_description):
    md = model_description
    listed = {u.variable.name for u in md.outputs}
    assert listed == set(OUTPUT_UNITS)
    initial = {u.variable.name for u in md.initialUnknowns}
    assert set(OUTPUT_UNITS) <= initial
    value_refs = [v.valueReference for v in md.modelVariables]
    assert len(value_refs) == len(set(value_refs)), "value references are not unique"
