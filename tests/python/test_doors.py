"""Every door onto the core gives the same numbers, bit for bit, on one experiment (the
reference push, 10 N.m on [1, 1.1) s, kp 50, kv 10, 3 s at 1 ms; and a fall at kp 1000):
ReflexStance.fmu (FMI 2.0) through fmpy, the FMI 3.0 FMU through fmpy, the native Python
module (`reflexstance.simulate`) and the command line (`reflex-stance pulse`, which drives
the FMU through its C API from Rust, and `reflex-stance simulate`, the core without the FMU).

Needs fmpy and the native module: tests/run.sh runs it in .venv-native; elsewhere it skips.
"""
import csv
import os
import re
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

try:
    import reflexstance
    from reflexstance import native  # noqa: F401  (fails where _native is not built)
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error}); tests/run.sh runs this file in .venv-native",
                allow_module_level=True)

from fmpy import simulate_fmu

REPO_ROOT = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("REFLEXSTANCE_CLI", REPO_ROOT / "target" / "release" / "reflex-stance"))
OUTPUTS = ["theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus"]


def push(stop: float) -> np.ndarray:
    return np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 10.0), (1.1, 10.0), (1.1, 0.0), (stop, 0.0)],
                    dtype=[("time", np.float64), ("M_p", np.float64)])


def cli(*args: str) -> str:
    assert CLI.is_file(), f"{CLI}: built by `cargo run --release -- pack` (tests/run.sh)"
    done = subprocess.run([str(CLI), *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def cli_pulse(tmp_path: Path, kp: float, stop: float) -> dict[str, np.ndarray]:
    cli("pulse", "--kp", repr(kp), "--stop-time", repr(stop), "--out-dir", str(tmp_path))
    with open(tmp_path / "pulse.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {name: np.array([float(r[name]) for r in rows]) for name in ["time"] + OUTPUTS}


@pytest.mark.parametrize("kp,stop", [(50.0, 3.0), (1000.0, 5.0)], ids=["push", "fall"])
def test_every_door_gives_the_same_numbers(kp, stop, fmu_path, tmp_path):
    kwargs = dict(stop_time=stop, output_interval=1e-3, input=push(stop), start_values={"kp": kp}, output=OUTPUTS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # fmpy: "missing input for variable du_ta", ...
        fmi2 = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", **kwargs)
        fmi3 = simulate_fmu(str(fmu_path.parent / "fmi3" / fmu_path.name), fmi_type="CoSimulation",
                            early_return_allowed=True, **kwargs)
    on_native = reflexstance.simulate(**kwargs)
    on_cli = cli_pulse(tmp_path, kp, stop)
    assert len(fmi2) == len(fmi3) == len(on_native) == len(on_cli["time"])
    for name in ["time"] + OUTPUTS:
        np.testing.assert_array_equal(fmi3[name], fmi2[name], err_msg=f"FMI 3 {name}")
        np.testing.assert_array_equal(on_native[name], fmi2[name], err_msg=f"native {name}")
        np.testing.assert_array_equal(on_cli[name], fmi2[name], err_msg=f"CLI pulse {name}")
    fell = kp == 1000.0
    assert (on_native.fell_at is not None) == fell
    if fell:
        assert on_native.fell_at == fmi2["time"][-1] < stop
    # The core without the FMU: `simulate` reports the peak over the same points.
    text = cli("simulate", "--kp", repr(kp), "--stop-time", repr(stop))
    peak_deg = float(re.search(r"peak sway (\S+) deg", text).group(1))
    assert peak_deg == pytest.approx(np.degrees(np.max(np.abs(fmi2["theta"]))), rel=1e-4)  # printed to 5 digits
