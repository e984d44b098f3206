"""Sinusoidal and PRTS torque perturbations: the frequency response theta / M_p measured
from FMU runs against the analytic H(iw) = e_theta^T (iw I - A0 - A1 e^{-iw tau})^-1 b of the
independent model's linearisation (symbolic Jacobians of tests/python/stance_jitcdde.py)."""
import numpy as np
import pytest

import experiments_support  # noqa: F401
from reference_cases import PAPER_ROOT
from reflexstance import experiments, linear, measures, report, signals

# The paper's gains, at which the runs below are made (the model's defaults).
KP, KV = 50.0, 10.0


def assert_bode_shows(figure, rows, title_words):
    """The Bode plot: the measured points are the rows' gains [deg / N.m] and unwrapped
    phases; the dense curve is the independent model's H(i w) at its own frequencies."""
    gain_ax, phase_ax = figure.axes[:2]
    analytic, measured = gain_ax.lines[:2]
    f = np.array([r["frequency_Hz"] for r in rows])
    np.testing.assert_array_equal(measured.get_xdata(), f)
    np.testing.assert_allclose(measured.get_ydata(), [r["gain_measured"] * report.DEG for r in rows], rtol=1e-12)
    dense = analytic.get_xdata()
    assert dense[0] < f.min() and dense[-1] > f.max()
    model = linear.transfer_function(2 * np.pi * dense, "M_p", kp=KP, kv=KV)
    np.testing.assert_allclose(analytic.get_ydata(), np.abs(model) * report.DEG, rtol=1e-9)
    phase = phase_ax.lines[1].get_ydata()
    np.testing.assert_allclose(np.angle(np.exp(1j * np.radians(phase))),
                               np.radians([r["phase_measured_deg"] for r in rows]), atol=1e-9)
    assert all(word in gain_ax.get_title() for word in title_words), gain_ax.get_title()


def test_sine_response_matches_the_linearised_dde(fmu_path, tmp_path, saved_figures):
    s = experiments.sine((0.3, 0.8, 2.0), amplitude=0.005, periods=2, settle=8.0, h=2e-3, fmu=fmu_path,
                         out=tmp_path, quiet=True)
    assert s["max_sway_rad"] < measures.linear_sway_limit(KP, KV, PAPER_ROOT.imag), "amplitude must stay linear"
    for row in s["rows"]:
        assert row["gain_measured"] == pytest.approx(row["gain_model"], rel=0.01), row
        assert abs(row["phase_error_deg"]) < 0.5, row
    # Physics of the curve itself: near-static gain ~ 1 / K_ankle-ish, resonance near the
    # root's frequency (0.72 Hz), inertial roll-off above it with the phase near -180 deg.
    gains = {round(r["frequency_Hz"], 3): r["gain_measured"] for r in s["rows"]}
    assert gains[0.8] > gains[0.3] > gains[2.0]
    assert s["rows"][-1]["phase_measured_deg"] < -150
    [(path, figure)] = saved_figures
    assert path == tmp_path / "sine.png" and path.is_file()
    assert_bode_shows(figure, s["rows"], ["sinusoidal torque", "0.005 N.m", "kp=50"])
    table = np.genfromtxt(tmp_path / "sine_response.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(table["gain_measured"], [r["gain_measured"] for r in s["rows"]])


def test_prts_is_a_maximal_inverse_repeat_ternary_sequence():
    seq = signals.prts_sequence(5)
    assert len(seq) == 242 and set(seq) == {-1.0, 0.0, 1.0}
    assert np.array_equal(seq[121:], -seq[:121])
    spectrum = np.abs(np.fft.fft(seq))
    assert np.all(spectrum[0::2] < 1e-9), "even harmonics carry no power"
    assert np.allclose(spectrum[1::2], spectrum[1]), "flat over the odd harmonics"


def test_prts_response_matches_the_linearised_dde(fmu_path, tmp_path, saved_figures):
    s = experiments.prts(amplitude=0.005, state_duration=0.05, periods=2, max_frequency=4.0, h=2e-3,
                         fmu=fmu_path, out=tmp_path, quiet=True)
    assert s["sequence_length"] == 242 and s["harmonics"] == 24
    assert s["max_sway_rad"] < measures.linear_sway_limit(KP, KV, PAPER_ROOT.imag)
    for row in s["rows"]:
        assert row["gain_measured"] == pytest.approx(row["gain_model"], rel=0.01), row
        assert abs(row["phase_error_deg"]) < 0.5, row
    [(path, figure)] = saved_figures
    assert path == tmp_path / "prts.png" and path.is_file()
    assert_bode_shows(figure, s["rows"], ["PRTS torque", "242 states"])
    # the third panel: the last period of the input and the sway, as run
    sway, torque = figure.axes[2].lines[0], figure.axes[3].lines[0]
    last = s["run"].time >= s["period_s"]
    np.testing.assert_array_equal(sway.get_xdata(), s["run"].time[last])
    np.testing.assert_array_equal(sway.get_ydata(), s["run"]["theta"][last] * report.DEG)
    np.testing.assert_array_equal(torque.get_ydata(), s["run"]["M_p"][last])
    assert set(np.unique(torque.get_ydata())) == {-0.005, 0.0, 0.005}
