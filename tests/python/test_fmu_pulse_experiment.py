"""The README's Python example (pulse_experiment.py) runs and reports the reference sway."""
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from fmu_helpers import reference
from reference_cases import CASES


def test_pulse_experiment_script(fmu_path, tmp_path):
    script = Path(__file__).with_name("pulse_experiment.py")
    done = subprocess.run([sys.executable, str(script), "--fmu", str(fmu_path), "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    m = re.search(r"peak sway (\S+) deg; settling time \(2 % of peak\) (\S+) s", done.stdout)
    assert m, done.stdout
    peak_deg, settling = float(m.group(1)), float(m.group(2))
    ref = reference(CASES["pulse_kp50_kv10"])
    theta_deg = np.degrees(ref["theta"])
    ref_peak = theta_deg[np.argmax(np.abs(theta_deg))]
    assert abs(peak_deg - ref_peak) < 1e-3 * abs(ref_peak) + 1e-4, (peak_deg, ref_peak)
    # same definition on the reference: 2.714 s (envelope exp(-1.456 t): ln(50)/1.456 = 2.7 s)
    late = np.nonzero((ref["time"] > 1.0) & (np.abs(theta_deg) > 0.02 * abs(ref_peak)))[0]
    ref_settling = ref["time"][late[-1] + 1] - 1.0
    assert abs(settling - ref_settling) < 0.01, (settling, ref_settling)
    assert (tmp_path / "pulse.png").stat().st_size > 1000
    table = np.genfromtxt(tmp_path / "pulse.csv", delimiter=",", names=True)
    assert {"time", "theta", "omega", "F_ta", "F_sol", "M_mus"} <= set(table.dtype.names)
    assert len(table) == 10001
