"""The experiments and sweeps on the native module (their default where it is installed)
give what they give through the packed FMU, bit for bit: every column of every run, the
calculated values after each scheduled change, the fall, and every summary and sweep row.
`reflexstance.chart` equals `reflex-stance chart --json`; `reflexstance.variables` equals
modelDescription.xml.

Run with the interpreter the native module is installed in (tests/run.sh: .venv-native);
in the suite's .venv, which imports reflexstance from the source tree, it skips itself.
"""
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

try:
    from reflexstance import native  # noqa: F401  (fails where _native is not built)
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error}); tests/run.sh runs this file in .venv-native",
                allow_module_level=True)

from reflexstance import experiments, fmu, sweep

REPO_ROOT = Path(__file__).resolve().parents[2]


def assert_same_run(a: fmu.Run, b: fmu.Run):
    assert (a.backend, b.backend) == ("fmu", "native")
    assert list(a.columns) == list(b.columns)
    np.testing.assert_array_equal(a.time, b.time)
    for name in a.columns:
        np.testing.assert_array_equal(a.columns[name], b.columns[name], err_msg=name)
    assert a.fell_at == b.fell_at
    assert a.calculated == b.calculated or all(
        x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a.calculated.values(), b.calculated.values()))
    assert [(e["time"], e["changes"], e["calculated"]) for e in a.events] == \
        [(e["time"], e["changes"], e["calculated"]) for e in b.events]


def same_row(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])) for k in a)


def both(fmu_path, **kwargs):
    return fmu.run(fmu=fmu_path, backend="fmu", **kwargs), fmu.run(backend="native", **kwargs)


def test_the_default_backend_is_native_unless_an_fmu_is_named(fmu_path):
    assert fmu.choose_backend(None, None) == "native"
    assert fmu.choose_backend(None, fmu_path) == "fmu"
    assert fmu.run(0.01, 1e-3).backend == "native"
    with pytest.raises(ValueError, match="leave fmu unset"):
        fmu.choose_backend("native", fmu_path)
    with pytest.raises(ValueError, match="one of native, fmu"):
        fmu.choose_backend("jit", None)


def test_a_push_is_the_same_run(fmu_path):
    assert_same_run(*both(fmu_path, t_end=4.0, h=1e-3, inputs=experiments.push_input(10.0, 0.1, 1.0),
                          params=dict(kp=50.0, kv=10.0)))


def test_a_fall_is_the_same_run_with_nan_after_it(fmu_path):
    a, b = both(fmu_path, t_end=6.0, h=1e-3, inputs=experiments.push_input(10.0, 0.1, 1.0),
                params=dict(kp=1000.0, kv=10.0), stop_on_fall=False)
    assert_same_run(a, b)
    assert b.fell_at is not None and 1.0 < b.fell_at < 6.0
    after = b.time > b.fell_at
    assert np.all(np.isnan(b["theta"][after])) and np.all(np.isfinite(b["theta"][~after]))
    with pytest.raises(fmu.BodyFell) as fell:
        fmu.run(6.0, 1e-3, inputs=experiments.push_input(10.0, 0.1, 1.0), params=dict(kp=1000.0, kv=10.0))
    assert fell.value.time == b.fell_at


def test_a_gain_schedule_is_the_same_run_and_the_same_roots_after_each_change(fmu_path):
    a, b = both(fmu_path, t_end=5.0, h=1e-3, inputs={"M_p": lambda t: np.where(t < 0.05, 0.5, 0.0)},
                schedule=[(1.0, {"kp": 200.0}), (3.0, {"kp": 50.0, "kv": 12.0})], params=dict(kv=20.0))
    assert_same_run(a, b)
    assert [e["changes"] for e in b.events] == [{"kp": 200.0}, {"kp": 50.0, "kv": 12.0}]
    assert b.events[0]["calculated"]["lambda_re"] != b.calculated["lambda_re"]


def test_a_sine_run_is_the_same_run(fmu_path):
    # The sine, prts and noise experiments add a comparison with the repository's
    # independent model (symengine), not installed beside the wheel: their runs are compared.
    assert_same_run(*both(fmu_path, t_end=3.0, h=2e-3, inputs={"M_p": lambda t: 0.005 * np.sin(2 * np.pi * 2.0 * t)}))


def test_continuous_inputs_held_per_step_are_the_same_run(fmu_path):
    inputs = {"du_ta": lambda t: 1e-3 * np.sin(7.0 * t), "du_sol": lambda t: 1e-3 * np.cos(5.0 * t),
              "M_ext": lambda t: 0.2 * np.sin(3.0 * t)}
    assert_same_run(*both(fmu_path, t_end=2.0, h=5e-3, inputs=inputs, tolerance=None))


@pytest.mark.parametrize("make", [
    lambda **k: experiments.pulse(10.0, 0.1, 1.0, 6.0, 1e-3, kp=60.0, **k),
    lambda **k: experiments.step(2.0, 1.0, 6.0, 1e-3, **k),
    lambda **k: experiments.gain_change(50.0, 200.0, 1.0, 4.0, 7.0, h=1e-3, **k),
], ids=["pulse", "step", "gain_change"])
def test_each_experiment_summarises_the_same(make, fmu_path, tmp_path):
    through_fmu = make(fmu=fmu_path, out=tmp_path / "fmu", quiet=True, plot=False)
    on_native = make(out=tmp_path / "native", quiet=True, plot=False)
    keys = [k for k in through_fmu if k != "run" and not isinstance(through_fmu[k], (list, dict, np.ndarray))]
    assert keys == [k for k in on_native if k != "run" and not isinstance(on_native[k], (list, dict, np.ndarray))]
    for key in keys:
        x, y = through_fmu[key], on_native[key]
        assert x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y)), key
    files = sorted(p.name for p in (tmp_path / "fmu").iterdir())
    assert files == sorted(p.name for p in (tmp_path / "native").iterdir()) and files
    for name in files:
        assert (tmp_path / "fmu" / name).read_bytes() == (tmp_path / "native" / name).read_bytes(), name


def test_sweep_rows_equal_the_fmu_path_settled_clonus_fell_and_refused(fmu_path):
    grid = [(0.05, 30.0, 5.0), (0.05, 80.0, 5.0), (0.05, 80.0, 25.0), (0.05, 1000.0, 10.0), (-0.05, 50.0, 10.0)]
    native_rows = sweep.native_rows(grid)
    fmu_bytes = fmu_path.read_bytes()
    fmu_rows = [sweep.pulse_task(kp, kv, tau, fmu_bytes) for tau, kp, kv in grid]
    assert [r["status"] for r in native_rows][:4] == ["settled", "clonus", "settled", "fell"]
    assert native_rows[4]["status"].startswith("error") and "tau" in native_rows[4]["status"]
    for n, f in zip(native_rows[:4], fmu_rows[:4]):
        assert same_row(n, f), (n, f)
    assert fmu_rows[4]["status"].startswith("error")
    assert all(same_row(a, b) for a, b in zip(sweep.sweep([30.0, 80.0], [5.0], (0.05,)), native_rows[:2]))


def test_a_big_sweep_summarises_in_processes_with_the_same_rows():
    grid = [(0.05, float(kp), float(kv)) for kp in np.linspace(20, 120, 8) for kv in np.linspace(4, 28, 8)]
    assert len(grid) >= sweep.PARALLEL_SUMMARIES
    parallel = sweep.native_rows(grid, threads=2)
    serial = sweep.native_rows(grid, threads=1)
    assert len(parallel) == len(grid)
    assert all(same_row(p, s) for p, s in zip(parallel, serial))


def cli_chart(*args) -> dict:
    cli = Path(os.environ.get("REFLEXSTANCE_CLI", REPO_ROOT / "target" / "release" / "reflex-stance"))
    assert cli.is_file(), f"{cli}: build the command line (cargo run --release -- pack does)"
    return json.loads(subprocess.run([str(cli), "chart", "--json", *args], check=True, capture_output=True,
                                     text=True, timeout=600).stdout)


def test_chart_equals_the_command_line():
    assert native.chart(tau=[0.04, 0.08]) == cli_chart("--tau", "0.04,0.08")
    assert native.chart({"u": 0.2}, kf=[0.0, 2e-4], regions=False) == cli_chart("--set", "u=0.2", "--kf", "0,2e-4",
                                                                               "--no-regions")


def test_chart_refuses_what_the_command_line_refuses():
    with pytest.raises(ValueError, match="kp and kv are the chart's axes"):
        native.chart({"kp": 10.0})
    with pytest.raises(ValueError, match="tau"):
        native.chart(tau=[-0.05])
    with pytest.raises(ValueError, match="at most 64"):
        native.chart(tau=list(np.linspace(0.01, 0.1, 9)), u=list(np.linspace(0.05, 0.4, 8)))
    with pytest.raises(ValueError, match="empty list"):
        native.chart(tau=[])


def test_variables_are_the_model_description(model_description):
    table = native.variables()
    assert [v["name"] for v in table] == [v.name for v in model_description.modelVariables]
    for row, v in zip(table, model_description.modelVariables):
        assert (row["causality"], row["variability"]) == (v.causality, v.variability), v.name
        assert (row["unit"] or None) == v.unit, v.name
        assert row["description"] == v.description, v.name
        if row["start"] is None:
            assert v.start is None or v.causality in ("calculatedParameter", "output"), v.name
        else:
            assert float(v.start) == row["start"], v.name


def test_held_steps_refuse_a_stop_time_off_the_grid():
    with pytest.raises(ValueError, match="not a positive multiple"):
        native._native.simulate([], 1.0005, 1e-3, None, [], ["theta"], None, 0.0, held_steps=True)
    with pytest.raises(ValueError, match="rows for 10 held steps"):
        native._native.simulate([], 0.01, 1e-3, [0.0, 0.001], [("M_p", [0.0, 1.0])], ["theta"], None, 0.0,
                                held_steps=True)


def test_the_experiments_command_line_runs_native_and_reports_refusals(fmu_path, tmp_path, capsys):
    assert experiments.main(["--out", str(tmp_path), "pulse", "--t-end", "3"]) == 0
    # the default pulse, on the native module, as the FMU runs it (bit for bit)
    table = np.genfromtxt(tmp_path / "pulse.csv", delimiter=",", names=True)
    on_fmu = fmu.run(3.0, 1e-3, inputs=experiments.push_input(10.0, 0.1, 1.0), fmu=fmu_path, backend="fmu")
    np.testing.assert_array_equal(table["time"], on_fmu.time)
    for name in ("theta", "omega", "F_ta", "F_sol", "M_p"):
        np.testing.assert_array_equal(table[name], on_fmu[name], err_msg=name)
    assert experiments.main(["--out", str(tmp_path), "--backend", "native", "--tau", "-0.05", "pulse"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "tau" in err and "Traceback" not in err
