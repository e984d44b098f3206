"""Sinusoidal and PRTS torque perturbations: the frequency response theta / M_p measured
from FMU runs against the analytic H(iw) = e_theta^T (iw I - A0 - A1 e^{-iw tau})^-1 b of the
independent model's linearisation (symbolic Jacobians of tests/python/stance_jitcdde.py)."""
import numpy as np
import pytest

import experiments_support  # noqa: F401
from reflexstance import experiments, measures, signals


def test_sine_response_matches_the_linearised_dde(fmu_path, tmp_path):
    s = experiments.sine((0.3, 0.8, 2.0), amplitude=0.005, periods=2, settle=8.0, h=2e-3, fmu=fmu_path,
                         out=tmp_path, quiet=True)
    assert s["max_sway_rad"] < measures.linear_sway_limit(50, 10, 4.54), "amplitude must stay linear"
    for row in s["rows"]:
        assert row["gain_measured"] == pytest.approx(row["gain_model"], rel=0.01), row
        assert abs(row["phase_error_deg"]) < 0.5, row
    # Physics of the curve itself: near-static gain ~ 1 / K_ankle-ish, resonance near the
    # root's frequency (0.72 Hz), inertial roll-off above it with the phase near -180 deg.
    gains = {round(r["frequency_Hz"], 3): r["gain_measured"] for r in s["rows"]}
    assert gains[0.8] > gains[0.3] > gains[2.0]
    assert s["rows"][-1]["phase_measured_deg"] < -150
    assert (tmp_path / "sine.png").is_file() and (tmp_path / "sine_response.csv").is_file()


def test_prts_is_a_maximal_inverse_repeat_ternary_sequence():
    seq = signals.prts_sequence(5)
    assert len(seq) == 242 and set(seq) == {-1.0, 0.0, 1.0}
    assert np.array_equal(seq[121:], -seq[:121])
    spectrum = np.abs(np.fft.fft(seq))
    assert np.all(spectrum[0::2] < 1e-9), "even harmonics carry no power"
    assert np.allclose(spectrum[1::2], spectrum[1]), "flat over the odd harmonics"


def test_prts_response_matches_the_linearised_dde(fmu_path, tmp_path):
    s = experiments.prts(amplitude=0.005, state_duration=0.05, periods=2, max_frequency=4.0, h=2e-3,
                         fmu=fmu_path, out=tmp_path, quiet=True)
    assert s["sequence_length"] == 242 and s["harmonics"] == 24
    assert s["max_sway_rad"] < measures.linear_sway_limit(50, 10, 4.54)
    for row in s["rows"]:
        assert row["gain_measured"] == pytest.approx(row["gain_model"], rel=0.01), row
        assert abs(row["phase_error_deg"]) < 0.5, row
    assert (tmp_path / "prts.csv").is_file() and (tmp_path / "prts.png").is_file()
