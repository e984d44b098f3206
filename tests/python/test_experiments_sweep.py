"""A (kp, kv) sweep of pulse experiments on Dask: a LocalCluster started by the test and
handed over by scheduler address (the cluster path), and the default LocalCluster path."""
import math

import numpy as np
import pytest

import experiments_support  # noqa: F401
from reflexstance import sweep

KPS, KVS = (30.0, 80.0, 130.0), (4.0, 15.0, 28.0)
T_AFTER_PUSH = 8.0 - 1.1  # the sweep's default pulse: 1 s onset, 0.1 s, runs to 8 s


def hopf_kv_below(chart, tau, kp):
    """kv of the Hopf curve's lower branch (from the Bogdanov-Takens point to the turning
    point) at kp: below it the upright posture oscillates unstably."""
    branch = next(b for b in chart["branches"] if abs(b["tau"] - tau) < 1e-12)
    pts = branch["hopf"]
    turn = int(np.argmax([p["kp"] for p in pts]))
    lower = pts[: turn + 1]
    return float(np.interp(kp, [p["kp"] for p in lower], [p["kv"] for p in lower]))


def assert_map_shows(figure, rows, chart, tau):
    """One panel per tau: the settling time of every (kp, kv) in its cell, the clonus and
    fall markers on exactly those points, the fold line at the FMU's kp_min and the Hopf
    curve of the chart."""
    ax = figure.axes[[a.get_title() for a in figure.axes].index(f"pulse sweep, tau = {tau:g} s")]
    sub = [r for r in rows if r["tau"] == tau]
    kps, kvs = sorted({r["kp"] for r in sub}), sorted({r["kv"] for r in sub})
    cells = np.asarray(ax.collections[0].get_array()).reshape(len(kvs), len(kps))
    for r in sub:
        np.testing.assert_equal(cells[kvs.index(r["kv"]), kps.index(r["kp"])], r["settling_time_s"])
    lines = {line.get_label(): line for line in ax.lines}
    for status in ("clonus", "fell"):
        points = {(r["kp"], r["kv"]) for r in sub if r["status"] == status}
        shown = set(zip(lines[status].get_xdata(), lines[status].get_ydata())) if status in lines else set()
        assert shown == points, status
    fold = next(line for label, line in lines.items() if label.startswith("fold kp_min"))
    assert fold.get_xdata()[0] == sub[0]["kp_min"]
    hopf = next(b for b in chart["branches"] if abs(b["tau"] - tau) < 1e-12)["hopf"]
    curve = lines["Hopf curve (reflex-stance chart)"]
    np.testing.assert_array_equal(curve.get_xdata(), [p["kp"] for p in hopf])
    np.testing.assert_array_equal(curve.get_ydata(), [p["kv"] for p in hopf])


def test_sweep_on_a_scheduler_address(fmu_path, tmp_path, saved_figures):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rows = sweep.sweep(KPS, KVS, (0.05,), scheduler=cluster.scheduler_address, fmu=fmu_path)
    assert [(r["kp"], r["kv"]) for r in rows] == [(kp, kv) for kp in KPS for kv in KVS]
    chart = sweep.chart_curves((0.05,))
    assert chart is not None, "reflex-stance chart (built by cargo) gives the Hopf curves"
    for r in rows:
        unstable_side = r["kv"] < hopf_kv_below(chart, 0.05, r["kp"])
        # simulation, FMU analysis and the analysis' Hopf curve agree on every point
        assert (r["lambda_re"] > 0) == unstable_side, r
        assert r["status"] == ("clonus" if unstable_side else "settled"), r
        assert r["kp_min"] == pytest.approx(chart["fold_kp"], rel=1e-6)
        if r["status"] == "settled":
            # The 2 % band is reached after about ln(50) / |sigma| (envelope law); where
            # that is longer than the run after the push (6.9 s), it must not have settled.
            expected = math.log(50) / abs(r["lambda_re"])
            if expected < 0.8 * T_AFTER_PUSH:
                assert 0.6 < r["settling_time_s"] / expected < 1.4, r
            elif expected > 1.2 * T_AFTER_PUSH:
                assert math.isnan(r["settling_time_s"]), r
    sweep.write_rows(rows, tmp_path / "sweep.csv")
    sweep.plot_map(rows, tmp_path / "sweep.png", chart)
    table = np.genfromtxt(tmp_path / "sweep.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert len(table) == 9 and list(table["status"]) == [r["status"] for r in rows]
    [(path, figure)] = saved_figures
    assert path == tmp_path / "sweep.png" and path.is_file()
    assert {r["status"] for r in rows} == {"clonus", "settled"}  # both kinds of point on the map
    assert_map_shows(figure, rows, chart, 0.05)


def test_sweep_default_local_cluster(fmu_path, tmp_path, saved_figures):
    result = sweep.run_sweep((40.0,), (10.0, 20.0), (0.05, 0.08), n_workers=2, out=tmp_path, quiet=True,
                             fmu=fmu_path, t_end=6.0)
    rows = result["rows"]
    assert len(rows) == 4 and {r["tau"] for r in rows} == {0.05, 0.08}
    # A longer delay destabilises: at the same gains the rightmost root moves right.
    by = {(r["tau"], r["kv"]): r for r in rows}
    assert by[(0.08, 10.0)]["lambda_re"] > by[(0.05, 10.0)]["lambda_re"]
    table = np.genfromtxt(tmp_path / "sweep.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    np.testing.assert_array_equal(table["lambda_re"], [r["lambda_re"] for r in rows])
    [(path, figure)] = saved_figures
    assert path == tmp_path / "sweep.png"
    for tau in (0.05, 0.08):
        assert_map_shows(figure, rows, result["chart"], tau)
