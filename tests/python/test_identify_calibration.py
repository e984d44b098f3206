"""Calibration of the 95 % intervals of reflexstance.identify: 50 recordings of one PRTS
perturbation with sensor noise on theta (20 dB) and motor noise on du_ta, du_sol
(identify_calibration.py), each fitted by both methods; the intervals must contain the
truth in 88-98 % of the replicates for every parameter (calibrated, not merely wide), and
the standardised errors (estimate - truth) / stderr must have a spread near 1.

Needs the native module (tests/run.sh: .venv-native)."""
import numpy as np
import pytest

try:
    from reflexstance import _native, identify  # noqa: F401  (fails where _native is not built)
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error})", allow_module_level=True)

import identify_calibration as calibration

REPLICATES = 50
NAMES = ("kp", "kv", "tau")


@pytest.fixture(scope="module")
def data():
    return calibration.replicates(REPLICATES, motor_rms=calibration.MOTOR_RMS, seed=11)


@pytest.mark.parametrize("method", ["time", "frequency"])
def test_intervals_contain_the_truth_at_their_level(data, method):
    t, m_p, thetas, _ = data
    truth = calibration.TRUTH
    hits = {n: 0 for n in NAMES}
    z = {n: [] for n in NAMES}
    for theta in thetas:
        rec = identify.Recording.from_arrays(t, m_p, theta)
        result = identify.fit(rec, fit=NAMES, fixed={"u": truth["u"]}, method=method,
                              initial={n: truth[n] for n in NAMES}, baseline=False)
        assert result.converged, result.reason
        for n in NAMES:
            e = result.estimates[n]
            hits[n] += e["ci95"][0] <= truth[n] <= e["ci95"][1]
            z[n].append((e["value"] - truth[n]) / e["stderr"])
    coverage = {n: hits[n] / REPLICATES for n in NAMES}
    spread = {n: float(np.std(z[n])) for n in NAMES}
    print(method, "coverage", coverage, "spread of z", spread)
    for n in NAMES:
        assert 0.88 <= coverage[n] <= 0.98, (n, coverage, spread)
        assert 0.7 < spread[n] < 1.4, (n, coverage, spread)
