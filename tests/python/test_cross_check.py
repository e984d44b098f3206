"""`reflex-stance pack --cross-check DIR`: the FMI Cross-Check package, checked with fmpy's
own validators (fmpy.cross_check.validate_vendor_repo, what the cross-check repository's CI
runs), and fmpy's simulation of it written as an importer's result.

The reference CSVs are the FMU's own solution (the rules: "as computed by the exporting
tool"); the reference push's is checked here against the independent jitcdde solution in
resources/reference (the fall has no jitcdde solution).
"""
import os
import shutil
import subprocess
import tomllib
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.cross_check.validate_vendor_repo import (read_csv, validate_cross_check_result,
                                                   validate_repo, validate_test_fmu)
from fmpy.util import read_ref_opt_file

from conftest import REPO_ROOT
from fmu_helpers import reference
from reference_cases import CASES

TOOL = "ReflexStance"
VERSION = tomllib.loads((REPO_ROOT / "Cargo.toml").read_text())["package"]["version"]
MODELS = ("ReflexStance", "ReflexStanceFall")


def reflex_stance(*args, check=True):
    return subprocess.run(["cargo", "run", "--release", "--quiet", "--", *args], cwd=REPO_ROOT,
                          capture_output=True, text=True, check=check)


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """A vendor repository with the package as `pack --cross-check` writes it."""
    root = tmp_path_factory.mktemp("xc")
    out = reflex_stance("pack", "--cross-check", str(root))
    assert "ReflexStanceFall" in out.stdout, out.stdout + out.stderr
    return root


def model_dir(repo: Path, model: str) -> Path:
    return repo / "fmus" / "2.0" / "cs" / "linux64" / TOOL / VERSION / model


def test_the_package_has_the_files_the_rules_ask_for(repo):
    for model in MODELS:
        d = model_dir(repo, model)
        names = sorted(p.name for p in d.iterdir())
        assert names == sorted([f"{model}.fmu", f"{model}_in.csv", f"{model}_ref.csv",
                                f"{model}_ref.opt", "README.md"]), names
        assert (d / f"{model}_ref.csv").stat().st_size < 1e6
        header = (d / f"{model}_ref.csv").read_text().splitlines()[0]
        assert header.startswith('"time","theta"'), header  # names quoted (rules, appendix B)


def test_fmpy_validates_each_exported_fmu_without_problems(repo):
    for model in MODELS:
        assert validate_test_fmu(str(model_dir(repo, model))) == []


def test_the_reference_csv_names_only_outputs_and_the_input_csv_only_inputs(repo):
    md = read_model_description(str(model_dir(repo, MODELS[0]) / f"{MODELS[0]}.fmu"))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    for model in MODELS:
        d = model_dir(repo, model)
        assert set(read_csv(str(d / f"{model}_ref.csv")).dtype.names[1:]) <= outputs
        assert set(read_csv(str(d / f"{model}_in.csv")).dtype.names[1:]) == inputs


def test_the_reference_push_agrees_with_the_independent_jitcdde_solution(repo):
    """Same bound as test_fmu_simulate.py at the FMU's default tolerance: 1e-3 of each
    column's peak (the jitcdde reference is good to 1.4e-9 of it)."""
    d = model_dir(repo, "ReflexStance")
    ours = read_csv(str(d / "ReflexStance_ref.csv"))
    jit = reference(CASES["pulse_kp50_kv10"])
    idx = np.searchsorted(jit["time"], ours["time"] - 1e-9)
    assert np.allclose(jit["time"][idx], ours["time"], atol=1e-9, rtol=0)
    assert ours["time"][0] == 0.0 and ours["time"][-1] == 10.0
    for name in ("theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus"):
        peak = np.max(np.abs(jit[name]))
        error = np.max(np.abs(ours[name] - jit[name][idx]))
        assert error <= 1e-3 * peak, f"{name}: {error:.3e} vs peak {peak:.3e}"


def test_the_fall_stops_before_the_fall_with_the_body_far_out(repo):
    d = model_dir(repo, "ReflexStanceFall")
    opts = read_ref_opt_file(str(d / "ReflexStanceFall_ref.opt"))
    ref = read_csv(str(d / "ReflexStanceFall_ref.csv"))
    assert ref["time"][-1] == pytest.approx(opts["StopTime"], abs=1e-12)
    assert 0.3 < abs(ref["theta"][-1]) < 0.5  # well on its way to theta_fall = 0.5 rad
    assert "falls at t = 1.92" in (d / "README.md").read_text()


def simulate_as_importer(fmu_dir: Path, model: str):
    """fmpy as the cross-check's importer: the options and inputs of the package only."""
    opts = read_ref_opt_file(str(fmu_dir / f"{model}_ref.opt"))
    ref = read_csv(str(fmu_dir / f"{model}_ref.csv"))
    inputs = read_csv(str(fmu_dir / f"{model}_in.csv"))
    return simulate_fmu(str(fmu_dir / f"{model}.fmu"), fmi_type="CoSimulation",
                        start_time=opts["StartTime"], stop_time=opts["StopTime"],
                        output_interval=opts["StepSize"], relative_tolerance=opts["RelTol"],
                        input=inputs, output=list(ref.dtype.names[1:]))


def test_fmpys_simulation_of_the_package_passes_the_result_validation(repo):
    for model in MODELS:
        fmu_dir = model_dir(repo, model)
        result = simulate_as_importer(fmu_dir, model)
        out = (repo / "results" / "2.0" / "cs" / "linux64" / "fmpy" / fmpy.__version__ / TOOL / VERSION / model)
        out.mkdir(parents=True)
        header = ",".join(f'"{n}"' for n in result.dtype.names)
        np.savetxt(out / f"{model}_out.csv", result, delimiter=",", header=header, comments="", fmt="%.17g")
        (out / "passed").touch()
        (out / "README.md").write_text(
            f"# {model}\n\nImported with FMPy {fmpy.__version__} (fmpy.simulate_fmu, co-simulation) with the "
            f"options of {model}_ref.opt and the inputs of {model}_in.csv, by "
            "tests/python/test_cross_check.py of ReflexStance.\n")
        assert validate_cross_check_result(str(out)) == [], model
        # Not just inside fmpy's band: the same FMU, the same tolerance and grid.
        ref = read_csv(str(fmu_dir / f"{model}_ref.csv"))
        assert len(result) == len(ref)
        for name in ref.dtype.names[1:]:
            scale = np.max(np.abs(ref[name]))
            assert np.max(np.abs(result[name] - ref[name])) <= 1e-9 * scale, name
    fmus, results, problems = validate_repo(str(repo))
    assert (fmus, results, problems) == (2, 2, [])


def test_a_result_that_misses_the_reference_is_reported(repo, tmp_path):
    """The validator is not a rubber stamp: a result with the sway offset by half its peak
    fails (fmpy's band is 10 % of the signal's range and allows 10 % outliers, so a doubled
    sway, near 0 most of the time, passes)."""
    copy = tmp_path / "repo"
    shutil.copytree(repo / "fmus", copy / "fmus")
    fmu_dir = model_dir(copy, "ReflexStance")
    result = simulate_as_importer(fmu_dir, "ReflexStance")
    result["theta"] += 0.5 * np.max(np.abs(result["theta"]))
    out = copy / "results" / "2.0" / "cs" / "linux64" / "fmpy" / fmpy.__version__ / TOOL / VERSION / "ReflexStance"
    out.mkdir(parents=True)
    header = ",".join(f'"{n}"' for n in result.dtype.names)
    np.savetxt(out / "ReflexStance_out.csv", result, delimiter=",", header=header, comments="", fmt="%.17g")
    (out / "passed").touch()
    problems = validate_cross_check_result(str(out))
    assert problems and "theta" in problems[0], problems
