"""Tables (reflexstance.frames): DataFrames with their units, CSV or Parquet by the file's
extension, and nothing forced on a user without pandas.

tests/run.sh runs this file twice: in .venv (no pandas, no pyarrow: the package must still
import and write CSV from rows, and say what to install for a DataFrame) and in
.venv-native (pandas and pyarrow: the round trips)."""
import math

import pytest

try:
    import reflexstance  # noqa: F401  (installed: .venv-native)
except ImportError:
    import experiments_support  # noqa: F401  (the source tree: .venv)
from reflexstance import frames

try:
    import pandas  # noqa: F401
    HAS_PANDAS = True
except ImportError:
    HAS_PANDAS = False

ROWS = [
    dict(kp=50.0, kv=10.0, tau=0.05, status="settled", peak_sway_rad=1.7e-3, settling_time_s=2.5,
         late_amplitude_rad=1e-6, sigma_fit=-1.456, omega_fit=4.539, lambda_re=-1.456, lambda_im=4.539,
         kp_min=11.73, K_ankle=230.0, fell_at=float("nan")),
    dict(kp=1000.0, kv=10.0, tau=0.05, status="fell", peak_sway_rad=0.5, settling_time_s=float("nan"),
         late_amplitude_rad=float("nan"), sigma_fit=float("nan"), omega_fit=float("nan"), lambda_re=6.88,
         lambda_im=12.31, kp_min=11.73, K_ankle=9000.0, fell_at=1.9),
]


def test_rows_write_to_csv_without_pandas(tmp_path):
    path = frames.write_table(ROWS, tmp_path / "t.csv")
    lines = path.read_text().splitlines()
    assert lines[0].split(",") == list(ROWS[0]) and len(lines) == 3
    assert lines[2].split(",")[3] == "fell"


def test_another_extension_is_refused_before_a_sweep_runs(tmp_path):
    from reflexstance import sweep

    with pytest.raises(ValueError, match="one of .csv, .parquet"):
        frames.write_table(ROWS, tmp_path / "t.xlsx")
    with pytest.raises(ValueError, match="t.xlsx: the extension says the format"):
        sweep.run_sweep([50.0], [10.0], table=tmp_path / "t.xlsx", out=tmp_path, quiet=True)
    assert not (tmp_path / "sweep.png").exists()


@pytest.mark.skipif(HAS_PANDAS, reason="pandas is installed here; .venv (the suite's) has none")
def test_without_pandas_a_frame_names_the_extra(tmp_path):
    with pytest.raises(ImportError, match=r"pip install 'reflexstance\[frames\]'"):
        frames.rows_frame(ROWS)
    with pytest.raises(ImportError, match=r"reflexstance\[frames\]"):
        frames.write_table(ROWS, tmp_path / "t.parquet")


@pytest.mark.skipif(not HAS_PANDAS, reason="pandas not installed here; .venv-native has it (tests/run.sh)")
def test_a_frame_keeps_its_units_through_parquet_and_its_values_through_csv(tmp_path):
    frame = frames.rows_frame(ROWS)
    assert list(frame.columns) == list(ROWS[0])
    assert frame.attrs["units"]["kp"] == "1/m" and frame.attrs["units"]["sigma_fit"] == "1/s"
    back = frames.read_table(frames.write_table(frame, tmp_path / "t.parquet"))
    assert back.equals(frame) and back.attrs["units"] == frame.attrs["units"]
    again = frames.read_table(frames.write_table(frame, tmp_path / "t.csv"))
    assert list(again.columns) == list(frame.columns)
    for a, b in zip(again.itertuples(index=False), frame.itertuples(index=False)):
        assert all(frames.same_value(x, y) for x, y in zip(a, b)), (a, b)
    assert again.attrs["units"] == frame.attrs["units"]  # the sweep's columns are known by name


@pytest.mark.skipif(not HAS_PANDAS, reason="pandas not installed here; .venv-native has it (tests/run.sh)")
def test_a_run_frame_has_time_as_index_and_the_model_units():
    frame = frames.run_frame([0.0, 0.1], {"theta": [0.0, 1e-3], "M_mus": [0.0, -2.0], "F_sol": [800.0, 801.0]})
    assert frame.index.name == "time" and list(frame.columns) == ["theta", "M_mus", "F_sol"]
    assert frame.attrs["units"] == {"theta": "rad", "M_mus": "N.m", "F_sol": "N", "time": "s"}
    named = frames.run_frame([0.0], {"theta": [0.0], "a_ta": [0.1]}, units_in_names=True)
    assert list(named.columns) == ["theta [rad]", "a_ta"] and named.index.name == "time [s]"
    assert math.isclose(frame.loc[0.1, "theta"], 1e-3)


@pytest.mark.skipif(not HAS_PANDAS, reason="pandas not installed here; .venv-native has it (tests/run.sh)")
def test_experiment_summaries_and_runs_become_frames():
    from reflexstance import experiments

    pulse = experiments.pulse(10.0, 0.1, 1.0, 4.0, 1e-3, kp=60.0, out=None, quiet=True, plot=False)
    step = experiments.step(2.0, 1.0, 4.0, 1e-3, out=None, quiet=True, plot=False)
    table = frames.summary_frame([pulse, step])
    assert list(table["experiment"]) == ["pulse", "step"] and "run" not in table.columns
    assert table.loc[0, "peak_sway_rad"] == pulse["peak_sway_rad"] and table.loc[1, "kp"] == step["kp"]
    assert math.isnan(table.loc[0, "final_lean_rad"]) and table.loc[1, "final_lean_rad"] == step["final_lean_rad"]
    units = table.attrs["units"]
    assert (units["peak_sway_rad"], units["settling_time_s"], units["amplitude_Nm"], units["kp"]) == \
        ("rad", "s", "N.m", "1/m")
    run = pulse["run"].to_pandas()
    assert run.index.name == "time" and (run["theta"].to_numpy() == pulse["run"]["theta"]).all()
    assert run.attrs["units"]["theta"] == "rad" and run.attrs["params"]["kp"] == 60.0
