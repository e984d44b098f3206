"""Bad input to the experiment tooling is a clear error carrying the FMU's own message; out=None
writes no file at all."""
import pytest

import experiments_support  # noqa: F401
from reflexstance import fmu, signals, sweep


def test_refused_parameter_names_the_reason(fmu_path):
    with pytest.raises(fmu.FmuError, match=r"tau = -0.05 s is out of range"):
        fmu.run(1.0, 1e-3, params=dict(tau=-0.05), fmu=fmu_path)


def test_schedule_and_inputs_are_checked(fmu_path):
    with pytest.raises(ValueError, match="not a positive multiple"):
        fmu.run(1.0005, 1e-3, fmu=fmu_path)
    with pytest.raises(ValueError, match="not a communication point"):
        fmu.run(1.0, 1e-3, schedule=[(0.5004, {"kp": 60.0})], fmu=fmu_path)
    with pytest.raises(ValueError, match="not finite"):
        fmu.run(1.0, 1e-3, inputs={"M_p": float("nan")}, fmu=fmu_path)
    with pytest.raises(ValueError, match="not a multiple of the step"):
        signals.prts(signals.np.arange(100) * 1e-3, 1.0, 0.0105)


def test_a_failing_sweep_point_is_a_row_not_a_crash(fmu_path):
    row = sweep.pulse_task(50.0, 10.0, -0.05, fmu_path.read_bytes())
    assert row["status"].startswith("error") and "tau" in row["status"]


def test_the_command_line_reports_a_refused_parameter_without_a_traceback(fmu_path, capsys):
    """A parameter the FMU refuses is the user's input: the command line prints the FMU's
    reason and exits with status 1, no Python traceback."""
    from reflexstance import experiments
    code = experiments.main(["--fmu", str(fmu_path), "--out", "/tmp/reflexstance-bad-input",
                             "--set", "theta_fall=3", "pulse"])
    assert code == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "theta_fall" in err and "Traceback" not in err


def test_out_none_returns_the_data_and_writes_nothing(fmu_path, tmp_path, monkeypatch):
    from reflexstance import experiments
    monkeypatch.chdir(tmp_path)
    runs = [experiments.pulse(t_end=3.0, fmu=fmu_path, out=None, quiet=True),
            experiments.sine((0.5,), settle=2.0, periods=1, fmu=fmu_path, out=None, quiet=True),
            experiments.prts(stages=3, fmu=fmu_path, out=None, quiet=True),
            experiments.noise(t_end=15.0, discard=2.0, fmu=fmu_path, out=None, quiet=True),
            experiments.gain_change(t_end=4.0, lower_at=2.5, fmu=fmu_path, out=None, quiet=True)]
    assert list(tmp_path.iterdir()) == []
    assert all(s["experiment"] for s in runs) and runs[1]["rows"][0]["frequency_Hz"] == 0.5
