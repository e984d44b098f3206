"""Quiet stance with noise on the neural inputs, and scripted gain changes (clonus)."""
import numpy as np
import pytest

import experiments_support  # noqa: F401
from reflexstance import experiments, report


def test_quiet_stance_sway_matches_the_linear_spectrum(fmu_path, tmp_path, saved_figures):
    s = experiments.noise(rms=3e-5, cutoff=2.0, t_end=60.0, h=5e-3, seed=1, fmu=fmu_path, out=tmp_path, quiet=True)
    assert s["sway_rms_rad"] < s["linear_sway_limit_rad"]
    # The same held input sequences through H_ta, H_sol of the independent model
    # (linearised DDE, FFT over the record) predict the sway sample by sample.
    assert s["rms_deviation_from_linear"] < 0.02
    assert s["rms_ratio_to_linear"] == pytest.approx(1.0, abs=0.01)
    f, measured, predicted = s["psd_frequency"], s["psd"], s["psd_prediction"]
    band = (f >= 0.2) & (f <= 1.5)
    assert np.all(np.abs(measured[band] / predicted[band] - 1) < 0.03)
    assert 0.3 <= s["psd_peak_Hz"] <= 0.8, "sway power peaks near the rightmost root (0.72 Hz)"
    assert s["mean_speed_rad_s"] > 0
    [(path, figure)] = saved_figures
    assert path == tmp_path / "noise.png" and path.is_file()
    sway, spectra = figure.axes
    np.testing.assert_array_equal(sway.lines[0].get_ydata(), s["run"]["theta"] * report.DEG)
    shown = (f > 0) & (f <= 5 * 2.0)
    welch, linear = spectra.lines
    np.testing.assert_array_equal(welch.get_xdata(), f[shown])
    np.testing.assert_array_equal(welch.get_ydata(), measured[shown] * report.DEG ** 2)
    np.testing.assert_array_equal(linear.get_ydata(), predicted[shown] * report.DEG ** 2)
    table = np.genfromtxt(tmp_path / "noise_psd.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(table["psd_theta"], measured)


def test_raising_kp_provokes_clonus_that_dies_out_when_lowered(fmu_path, tmp_path, saved_figures):
    s = experiments.gain_change(low_kp=50.0, high_kp=200.0, raise_at=1.0, lower_at=7.0, t_end=14.0,
                                fmu=fmu_path, out=tmp_path, quiet=True)
    assert s["lambda_re_high"] > 0 > s["lambda_re_low"]
    assert s["growth_extrema"] >= 5 and s["decay_extrema"] >= 3
    assert s["growth_rate"] == pytest.approx(s["lambda_re_high"], rel=0.01)
    assert s["decay_rate"] == pytest.approx(s["lambda_re_low"], rel=0.01)
    # The clonus reached well beyond the seed and the linear range, then died out.
    assert s["clonus_amplitude_rad"] > 100 * s["final_sway_rad"]
    assert s["clonus_frequency_Hz"] == pytest.approx(s["hopf_frequency_Hz"], rel=0.15)
    assert np.isnan(s["fell_at"])
    [(path, figure)] = saved_figures
    assert path == tmp_path / "gain-change.png" and path.is_file()
    linear_axis, log_axis = figure.axes
    np.testing.assert_array_equal(linear_axis.lines[0].get_ydata(), s["run"]["theta"] * report.DEG)
    # each change of kp marked where it happened, labelled with the root reported after it
    changes = [line.get_xdata()[0] for line in linear_axis.lines[1:]]
    assert changes == [1.0, 7.0]
    labels = [text.get_text() for text in log_axis.texts]
    assert labels == [f"lambda = {s['lambda_re_high']:.2f} +- {s['lambda_im_high']:.2f}i",
                      f"lambda = {s['lambda_re_low']:.2f} +- {s['lambda_im_low']:.2f}i"]
    table = np.genfromtxt(tmp_path / "gain-change.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(table["theta"], s["run"]["theta"])
