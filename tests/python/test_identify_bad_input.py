"""Bad input to reflexstance.identify gets a clear error naming the problem, or
converged: false with the reason; never a confident wrong number. And the command line
writes the JSON the documentation describes, and the figure."""
import json
import subprocess
import sys

import numpy as np
import pytest

try:
    from reflexstance import _native, identify, signals
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error})", allow_module_level=True)

H = 0.01
TRUTH = dict(kp=60.0, kv=12.0, tau=0.09)


@pytest.fixture(scope="module")
def record():
    t = np.round(np.arange(0.0, 24.0 + H / 2, H), 10)
    m_p = signals.prts(t, 0.01, 0.05, stages=4)
    raw = _native.simulate_recording(list(TRUTH.items()), t.tolist(), m_p.tolist(), [], 1e-9, 1e-5)[0]
    states = np.frombuffer(raw).reshape(-1, 6)
    rng = np.random.default_rng(3)
    theta = states[:, 4] + 0.1 * np.std(states[:, 4]) * rng.standard_normal(len(t))
    return t, m_p, theta


def write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
    return path


def test_missing_column_is_named(tmp_path, record):
    t, m_p, theta = record
    path = write(tmp_path / "r.csv", ["time", "theta"], zip(t, theta))
    with pytest.raises(ValueError, match="missing column M_p"):
        identify.fit(path)


def test_unsorted_repeated_time_and_nan_are_refused(record):
    t, m_p, theta = record
    bad = t.copy()
    bad[10] = bad[9]
    with pytest.raises(ValueError, match="repeated"):
        identify.Recording.from_arrays(bad, m_p, theta)
    bad[10] = bad[8] - 1e-3
    with pytest.raises(ValueError, match="not sorted"):
        identify.Recording.from_arrays(bad, m_p, theta)
    th = theta.copy()
    th[100] = np.nan
    with pytest.raises(ValueError, match="column theta is not a finite number at row 102"):
        identify.Recording.from_arrays(t, m_p, th)


def test_a_record_shorter_than_the_slowest_mode_is_refused(record):
    t, m_p, theta = record
    n = int(3.0 / H)
    with pytest.raises(ValueError, match="shorter than 3 times the slowest time scale"):
        identify.fit(identify.Recording.from_arrays(t[:n], m_p[:n], theta[:n]), fixed={"u": 0.1})


def test_parameter_out_of_range_or_unknown_is_named(record):
    rec = identify.Recording.from_arrays(*record)
    with pytest.raises(ValueError, match="u = 1.5 is out of range"):
        identify.fit(rec, fit=("kp",), fixed={"u": 1.5})
    with pytest.raises(ValueError, match="`kq` is not a parameter"):
        identify.fit(rec, fit=("kq",))
    with pytest.raises(ValueError, match="both fitted and fixed"):
        identify.fit(rec, fit=("kp",), fixed={"kp": 50.0})


def test_no_period_no_frequency_fit(record):
    t, _, theta = record
    noise = signals.band_limited_noise(t, 0.01, 2.0, seed=1)
    with pytest.raises(ValueError, match="does not repeat"):
        identify.fit(identify.Recording.from_arrays(t, noise, theta), method="frequency")


def test_a_fit_cut_short_reports_not_converged(record):
    rec = identify.Recording.from_arrays(*record)
    result = identify.fit(rec, fit=("kp", "kv", "tau"), initial={"kp": 40.0, "kv": 8.0, "tau": 0.12}, max_iterations=1,
                          baseline=False)
    assert not result.converged
    assert "not converged in 1 iterations" in result.reason


def test_co_contraction_against_gains_is_unresolved_from_sway_and_resolved_with_emg(record):
    # Sway alone: u and kp move the loop's stiffness together; named, not a confident number.
    # The EMG envelopes (activations, 10 % noise) pin u: their rest level is u itself.
    t, m_p, theta = record
    rec = identify.Recording.from_arrays(t, m_p, theta)
    result = identify.fit(rec, fit=("u", "kp", "kv", "tau"), initial={"u": 0.1, **TRUTH}, baseline=False)
    unresolved = " ".join(u["combination"] for u in result.identifiable["unresolved"])
    assert "dln(u)" in unresolved and "u" in result.identifiable["poorly_determined"], result.identifiable
    assert result.estimates["u"]["identified"] is False
    assert "do not separate" in result.reason

    raw = _native.simulate_recording([("u", 0.1), *TRUTH.items()], t.tolist(), m_p.tolist(), [], 1e-9, 1e-5)[0]
    states = np.frombuffer(raw).reshape(-1, 6)
    rng = np.random.default_rng(4)
    emg = {k: states[:, i] + 0.1 * np.std(states[:, i]) * rng.standard_normal(len(t)) for k, i in (("a_ta", 0), ("a_sol", 1))}
    with_emg = identify.fit(identify.Recording.from_arrays(t, m_p, theta, **emg), fit=("u", "kp", "kv", "tau"),
                            initial={"u": 0.1, **TRUTH}, baseline=False)
    assert with_emg.estimates["u"]["identified"] is True
    assert with_emg.estimates["u"]["stderr"] < 1e-3 * result.estimates["u"]["stderr"]
    assert "u" in with_emg.identifiable["without_emg"]["poorly_determined"]


def test_command_line_writes_the_documented_json_and_figure(tmp_path, record):
    t, m_p, theta = record
    path = write(tmp_path / "r.csv", ["time", "M_p", "theta"], zip(t, m_p, theta))
    out, fig = tmp_path / "fit.json", tmp_path / "fit.png"
    run = subprocess.run([sys.executable, "-m", "reflexstance.identify", str(path), "--fit", "kp,kv,tau",
                          "--fixed", "u=0.1,kf=0", "--method", "frequency", "--json", str(out), "--plot", str(fig)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    assert set(doc) >= {"estimates", "converged", "iterations", "vaf", "method", "correlations", "identifiable"}
    for name in ("kp", "kv", "tau"):
        e = doc["estimates"][name]
        lo, hi = e["ci95"]
        assert lo < e["value"] < hi and e["stderr"] > 0
        assert abs(e["value"] - TRUTH[name]) < 5 * e["stderr"]
    assert doc["method"] == "frequency" and doc["converged"] is True
    assert set(doc["correlations"]) == {"kp,kv", "kp,tau", "kv,tau"}
    assert doc["baseline"]["frf_vaf"] > 0
    assert fig.stat().st_size > 10_000
    bad = subprocess.run([sys.executable, "-m", "reflexstance.identify", str(path), "--fixed", "u=2"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "u = 2 is out of range" in bad.stderr
