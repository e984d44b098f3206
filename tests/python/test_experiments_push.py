"""Pulse and step pushes through the packed FMU (reflexstance.experiments): the free
response decays at the rightmost root the FMU reports, the step settles at M / K_ankle."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import experiments_support
from reference_cases import KP1000_ROOT
from reflexstance import experiments, report


def test_pulse_free_response_decays_at_the_reported_root(fmu_path, tmp_path, saved_figures):
    s = experiments.pulse(10.0, 0.1, 1.0, 10.0, 1e-3, fmu=fmu_path, out=tmp_path, quiet=True)
    assert s["fit_in_linear_range"], "the fit window must be where the tanh switch is linear"
    # The paper's root (reference_cases.PAPER_ROOT): the fit of the simulation must find it.
    assert s["sigma_fit"] == pytest.approx(s["lambda_re"], rel=0.01)
    assert s["omega_fit"] == pytest.approx(s["lambda_im"], rel=0.01)
    # The cruder estimates (extrema envelope, zero crossings) agree too.
    assert s["sigma_envelope"] == pytest.approx(s["lambda_re"], rel=0.03)
    assert s["omega_crossings"] == pytest.approx(s["lambda_im"], rel=0.03)
    # The push leans the body forward; the sway then stays within 2 % of the peak after
    # about ln(50) / |sigma| (envelope law, up to where in the cycle the band is crossed).
    assert s["peak_sway_rad"] > 0
    assert 0.5 < s["settling_time_s"] / (math.log(50) / abs(s["lambda_re"])) < 1.5
    # The largest sway is the first swing: within half a damped period after the onset.
    assert 1.1 < s["peak_time_s"] < 1.0 + np.pi / s["lambda_im"]
    data = np.genfromtxt(tmp_path / "pulse.csv", delimiter=",", names=True)
    assert len(data) == 10001 and data["M_p"][(data["time"] >= 1.0) & (data["time"] < 1.1 - 1e-9)].min() == 10.0
    [(path, figure)] = saved_figures
    assert path == tmp_path / "pulse.png" and experiments_support.png_size(path) == (770, 396)
    assert_push_plot_shows(figure, s)


def assert_push_plot_shows(figure, s):
    """The plot shows the run's sway in degrees, the push on the right axis, and the fitted
    envelope: decaying at sigma_fit, enclosing the sway over the fit window and touching it."""
    ax, right = figure.axes
    run = s["run"]
    sway, upper, lower = ax.lines
    np.testing.assert_array_equal(sway.get_xdata(), run.time)
    np.testing.assert_array_equal(sway.get_ydata(), run["theta"] * report.DEG)
    np.testing.assert_array_equal(right.lines[0].get_ydata(), run["M_p"])
    t, envelope = upper.get_xdata(), upper.get_ydata()
    np.testing.assert_allclose(lower.get_ydata(), -envelope, rtol=1e-12)
    assert t[0] == pytest.approx(s["fit_t_start"], abs=1e-3)
    assert np.polyfit(t, np.log(envelope), 1)[0] == pytest.approx(s["sigma_fit"], rel=1e-9)
    window = (run.time >= s["fit_t_start"]) & (run.time <= s["fit_t_stop"])
    ratio = np.abs(run["theta"][window] * report.DEG) / envelope[: window.sum()]
    assert 0.95 < ratio.max() < 1.05
    assert f"peak {s['peak_sway_deg']:.3f} deg" in ax.get_title()


def test_step_from_the_command_line_settles_at_the_static_stiffness(fmu_path, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(experiments_support.PYTHON_DIR))
    out = subprocess.run([sys.executable, "-m", "reflexstance.experiments", "--fmu", str(fmu_path), "--out",
                          str(tmp_path), "step", "--amplitude", "2", "--t-end", "8"],
                         env=env, capture_output=True, text=True, check=True, timeout=120).stdout
    values = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 2:
            try:
                values[parts[0]] = float(parts[1])
            except ValueError:
                pass
    # Static balance: the lean is the push over the ankle stiffness the FMU reports.
    assert values["final_lean_rad"] == pytest.approx(2.0 / values["K_ankle"], rel=2e-3)
    assert values["sigma_fit"] == pytest.approx(values["lambda_re"], rel=0.01)
    assert values["omega_fit"] == pytest.approx(values["lambda_im"], rel=0.01)
    assert values["overshoot"] > 0  # an underdamped root overshoots
    table = np.genfromtxt(tmp_path / "step.csv", delimiter=",", names=True)
    assert np.mean(table["theta"][table["time"] >= 7.5]) == pytest.approx(values["final_lean_rad"], rel=1e-5)  # printed to 6 digits
    assert experiments_support.png_size(tmp_path / "step.png") == (770, 396)


def test_a_push_far_beyond_the_hopf_curve_ends_in_a_fall(fmu_path, tmp_path):
    """kp = 1000 (lambda_re = +6.88): the oscillation grows until |theta| = theta_fall =
    0.5 rad, where the FMU discards the step; the run stops there and says when."""
    s = experiments.pulse(10.0, 0.1, 1.0, 8.0, 1e-3, kp=1000.0, fmu=fmu_path, out=tmp_path, quiet=True, plot=False)
    assert s["lambda_re"] == pytest.approx(KP1000_ROOT.real, abs=1e-4)
    assert 1.1 < s["fell_at"] < 8.0
    assert abs(s["peak_sway_rad"]) == pytest.approx(0.5, rel=0.02)
    assert math.isnan(s["settling_time_s"]) and "sigma_fit" not in s
