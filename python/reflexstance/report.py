"""Files, figures and printed summaries of the package's studies: what the experiments
(`reflexstance.experiments`), the coupling studies (`reflexstance.coupling`,
`reflexstance.ankle_coupling`, `reflexstance.two_segment`) and the sweeps
(`reflexstance.sweep`) write. Those modules compute and return their data; this one only
writes it, plots it and prints it, and imports none of them (so each can call it).

Figures are written with matplotlib's Agg backend, as PNG or SVG by the file's suffix.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Sequence

import numpy as np

DEG = 180.0 / math.pi


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def outdir(out) -> Path:
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_rows(path: Path, rows: Sequence[dict], columns: Sequence[str] | None = None) -> Path:
    """A CSV file of dict rows, the columns those of the first row unless given."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns or rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def _save(fig, path: Path):
    """Writes the figure and closes it; returns it (its artists keep the data they show)."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return fig


# ------------------------------------------------------------------ experiments

def print_summary(summary: dict, quiet: bool) -> None:
    """`== name` and one line per number or word of an experiment's summary (lists,
    tables, runs and fits are left out)."""
    if quiet:
        return
    name = summary.get("experiment", "experiment")
    print(f"== {name}")
    for key, value in summary.items():
        if key == "experiment" or not isinstance(value, (int, float, str, np.number)):
            continue
        print(f"  {key:28s} {value:.6g}" if isinstance(value, float) else f"  {key:28s} {value}")


def push(summary: dict, res, fit, out, figure: Path | None):
    """<name>.csv (the run) and, unless `figure` is None, the sway with the fitted envelope
    and the push (`reflexstance.experiments.pulse`, `step`)."""
    name = summary["experiment"]
    out = outdir(out)
    res.write_csv(out / f"{name}.csv")
    if figure is None:
        return None
    t, theta = res.time, res["theta"]
    final = summary.get("expected_final_lean_rad", 0.0)
    amplitude, duration, pk = summary["amplitude_Nm"], summary["duration_s"], summary["peak_sway_rad"]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(t, theta * DEG, lw=1.2, label="theta")
    if fit is not None:
        sel = t >= fit.t_start
        env = fit.amplitude * np.exp(fit.sigma * (t[sel] - fit.t_start)) * DEG
        ax.plot(t[sel], final * DEG + env, "k--", lw=0.8,
                label=f"fitted envelope, sigma = {fit.sigma:.4f} 1/s (root {summary['lambda_re']:.4f})")
        ax.plot(t[sel], final * DEG - env, "k--", lw=0.8)
        ax.axvspan(fit.t_start, fit.t_stop, color="0.92", zorder=-1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("theta [deg]")
    ax2 = ax.twinx()
    ax2.plot(t, res["M_p"], color="tab:red", lw=0.8, alpha=0.6)
    ax2.set_ylabel("M_p [N.m]", color="tab:red")
    ax.set_title(f"{name}: {amplitude:g} N.m" + ("" if not math.isfinite(duration) else f" for {duration:g} s")
                 + f", kp={summary['kp']:g}, kv={summary['kv']:g}; peak {pk * DEG:.3f} deg")
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, figure)


def bode(path: Path, title: str, rows: list[dict], analytic, extra=None):
    """Gain and phase measured (points) and analytic (`analytic`: dense frequencies [Hz] and
    H(i w)), with the input and the sway below where `extra` = (t, u, theta) is given."""
    plt = pyplot()
    f_meas = np.array([r["frequency_Hz"] for r in rows])
    dense, h_dense = analytic
    fig, axes = plt.subplots(2 + (extra is not None), 1, figsize=(7, 6.5 if extra is None else 8.5))
    ax_g, ax_p = axes[0], axes[1]
    ax_g.loglog(dense, np.abs(h_dense) * DEG, "k-", lw=1, label="analytic H(iw), linearised DDE")
    ax_g.loglog(f_meas, [r["gain_measured"] * DEG for r in rows], "o", color="tab:blue", ms=4, label="measured (FMU)")
    ax_g.set_ylabel("|theta / M_p| [deg / N.m]")
    ax_g.legend(fontsize=8)
    ax_g.set_title(title)
    ax_p.semilogx(dense, np.degrees(np.unwrap(np.angle(h_dense))), "k-", lw=1)
    ph = np.degrees(np.unwrap(np.radians([r["phase_measured_deg"] for r in rows])))
    ax_p.semilogx(f_meas, ph, "o", color="tab:blue", ms=4)
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    if extra is not None:
        t, u, y = extra
        ax = axes[2]
        ax.plot(t, y * DEG, lw=0.8)
        ax.set_ylabel("theta [deg]")
        ax.set_xlabel("time [s]")
        ax2 = ax.twinx()
        ax2.plot(t, u, color="tab:red", lw=0.5, alpha=0.5)
        ax2.set_ylabel("M_p [N.m]", color="tab:red")
    return _save(fig, path)


def sine(summary: dict, segments, out, analytic, figure: Path | None, title: str):
    """<name>_response.csv (one row per frequency), <name>.csv (the analysed periods of
    each run: frequency, time, M_p, theta) and the Bode plot unless `figure` is None
    (`reflexstance.experiments.sine`)."""
    name, rows = summary["experiment"], summary["rows"]
    out = outdir(out)
    write_rows(out / f"{name}_response.csv", rows)
    with open(out / f"{name}.csv", "w") as fcsv:
        fcsv.write("frequency_Hz,time,M_p,theta\n")
        for f_used, t, u, y in segments:
            for a, b, c in zip(t, u, y):
                fcsv.write(f"{f_used!r},{a!r},{b!r},{c!r}\n")
    return None if figure is None else bode(figure, title, rows, analytic)


def print_frequency_rows(rows: list[dict], quiet: bool) -> None:
    """One line per frequency: measured gain and phase beside the model's."""
    if quiet:
        return
    for r in rows:
        print(f"  f = {r['frequency_Hz']:.4f} Hz: gain {r['gain_measured']:.5e} (model {r['gain_model']:.5e}, "
              f"{100 * r['gain_rel_error']:+.3f} %), phase {r['phase_measured_deg']:+.2f} deg "
              f"(model {r['phase_model_deg']:+.2f})")


def frequency_response(summary: dict, res, rows: list[dict], out, analytic, figure: Path | None, title: str, extra):
    """<name>.csv (the run), <name>_response.csv and the Bode plot unless `figure` is None
    (`reflexstance.experiments.prts`)."""
    name = summary["experiment"]
    out = outdir(out)
    res.write_csv(out / f"{name}.csv")
    write_rows(out / f"{name}_response.csv", rows)
    return None if figure is None else bode(figure, title, rows, analytic, extra=extra)


def noise(summary: dict, res, spectra, rms: float, cutoff: float, out, figure: Path | None):
    """<name>.csv (the run), <name>_psd.csv (frequency, measured and predicted PSD) and the
    sway with its spectrum beside the linear prediction (`reflexstance.experiments.noise`)."""
    name = summary["experiment"]
    f, s_theta, predicted = spectra
    out = outdir(out)
    res.write_csv(out / f"{name}.csv")
    write_rows(out / f"{name}_psd.csv", [dict(frequency_Hz=a, psd_theta=b, psd_linear_prediction=c)
                                         for a, b, c in zip(f, s_theta, predicted)])
    if figure is None:
        return None
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6))
    ax1.plot(res.time, res["theta"] * DEG, lw=0.6)
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("theta [deg]")
    ax1.set_title(f"quiet stance: noise {rms:g} (<{cutoff:g} Hz) on du_ta, du_sol; "
                  f"RMS {summary['sway_rms_rad'] * DEG:.3g} deg")
    keep = (f > 0) & (f <= 5 * cutoff)
    ax2.loglog(f[keep], s_theta[keep] * DEG ** 2, lw=1, label="measured (Welch)")
    ax2.loglog(f[keep], predicted[keep] * DEG ** 2, "k--", lw=1, label="linear prediction")
    ax2.set_xlabel("frequency [Hz]")
    ax2.set_ylabel("PSD theta [deg^2/Hz]")
    ax2.legend(fontsize=8)
    return _save(fig, figure)


def gain_change(summary: dict, res, roots: dict, title: str, out, figure: Path | None):
    """<name>.csv (the run) and the sway, linear and logarithmic, with each change of kp and
    the root the model reports after it (`reflexstance.experiments.gain_change`)."""
    out = outdir(out)
    res.write_csv(out / f"{summary['experiment']}.csv")
    if figure is None:
        return None
    t, theta = res.time, res["theta"]
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax1.plot(t, theta * DEG, lw=0.8)
    ax1.set_ylabel("theta [deg]")
    ax1.set_title(title)
    ax2.semilogy(t, np.abs(theta) * DEG + 1e-15, lw=0.6)
    ax2.set_ylabel("|theta| [deg]")
    ax2.set_xlabel("time [s]")
    for when, (re, im) in roots.items():
        for ax in (ax1, ax2):
            ax.axvline(when, color="tab:red", lw=0.8, ls=":")
        ax2.text(when + 0.05, 1e-9, f"lambda = {re:.2f} +- {im:.2f}i", fontsize=7, color="tab:red")
    ax2.set_ylim(1e-10, None)
    return _save(fig, figure)


# ------------------------------------------------------------------ coupling with the exoskeleton

def coupling_study(summary: dict, runs: dict, alone, reference, steps, push, t_end: float, out: Path, plot: bool,
                   quiet: bool) -> None:
    """coupling.csv (one row per master and step), coupling.png (the sway with and without
    the exoskeleton; the error against the monolithic reference by step) and the printed
    summary of `reflexstance.coupling.convergence_study`."""
    rows = summary["rows"]
    write_rows(out / "coupling.csv", rows)
    if plot:
        ref_t, ref_theta = reference
        K, B, h_max = summary["K"], summary["B"], max(steps)
        plt = pyplot()
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
        ax1.plot(alone.time, np.degrees(alone["theta"]), color="0.6", label="no exoskeleton")
        ax1.plot(ref_t, np.degrees(ref_theta), "k-", lw=1.2, label=f"monolithic PD (jitcdde), K={K:g}, B={B:g}")
        r = runs[("fmpy-ssp", h_max)]
        ax1.plot(r.time, np.degrees(r.theta), "--", lw=1, label=f"fmpy SSP, h={h_max:g} s")
        ax1.set_xlim(0.8, min(t_end, 4.0))
        ax1.set_xlabel("time [s]")
        ax1.set_ylabel("theta [deg]")
        ax1.legend(fontsize=7)
        ax1.set_title(f"{push.amplitude:g} N.m push, {push.duration:g} s")
        for name, marker in (("python-master", "o"), ("fmpy-ssp", "s"), ("libcosim", "x"), ("taylor-1", "d"),
                             ("taylor-2", "v")):
            pts = [(r["h"], r["max_error_rad"]) for r in rows if r["master"] == name]
            if pts:
                ax2.loglog(*zip(*pts), marker + "-", label=name)
        pts = [(r["h"], r["max_error_rad"]) for r in rows if r["master"] == "python-master-rollback"]
        ax2.loglog(*zip(*pts), "^", label="rollback master (mean h)")
        hs = np.array(steps)
        ax2.loglog(hs, rows[0]["max_error_rad"] * hs / hs[0], "k:", lw=0.8, label="order 1")
        for p in (1, 2):
            first = [r["max_error_rad"] for r in rows if r["master"] == f"taylor-{p}"][0]
            ax2.loglog(hs, first * (hs / hs[0]) ** (p + 1), "k--" if p == 1 else "k-.", lw=0.8, label=f"order {p + 1}")
        ax2.set_xlabel("communication step h [s]")
        ax2.set_ylabel("max |theta - theta_mono| [rad]")
        ax2.legend(fontsize=7)
        _save(fig, out / "coupling.png")
    if not quiet:
        for k, v in summary.items():
            if k != "rows":
                print(f"  {k:34s} {v:.6g}" if isinstance(v, float) else f"  {k:34s} {v}")
        for r in rows:
            print(f"  {r['master']:24s} h={r['h']:.5f} tol={r['tolerance']:<6g} accepted={r['accepted']:5d} "
                  f"rejected={r['rejected']:3d} error={r['max_error_rad']:.3e} rad")


# ------------------------------------------------------------------ ReflexAnkle driving a pendulum

def ankle_convergence_table(study: dict) -> str:
    """The Markdown table of docs/coupling.md: error by step and master, and the fitted order,
    of `reflexstance.ankle_coupling.convergence`."""
    steps, errors = study["steps"], study["errors"]
    lines = ["| h [ms] | " + " | ".join(errors) + " |", "|---|" + "---|" * len(errors)]
    for i, h in enumerate(steps):
        lines.append(f"| {h * 1e3:g} | " + " | ".join(f"{errors[n][i]:.2e}" for n in errors) + " |")
    lines.append("| fitted order | " + " | ".join(f"{study['fitted_order'][n]:.2f}" for n in errors) + " |")
    return "\n".join(lines)


def ankle_convergence_figure(study: dict, png):
    """The coupled sway at the largest step beside the reference, and the error by step."""
    steps, errors, ref, push = study["steps"], study["errors"], study["reference"], study["push"]
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    ax1.plot(ref.time, np.degrees(ref.theta), "k", lw=2.5, label="ReflexStance.fmu (reference)")
    for name, style in zip(errors, ("C0--", "C1:", "C2-.")):
        r = study["first"][name]
        ax1.plot(r.time, np.degrees(r.theta), style, lw=1.2, label=f"{name}, h = {steps[0] * 1e3:g} ms")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("theta [deg]")
    ax1.set_title(f"push {push.amplitude:g} N.m at {push.onset:g} s for {push.duration * 1e3:g} ms")
    ax1.legend(fontsize=8)
    for name, marker in zip(errors, "oso"):
        ax2.loglog(np.array(steps) * 1e3, errors[name], marker + "-", label=name)
    ax2.set_xlabel("communication step h [ms]")
    ax2.set_ylabel("max |theta - theta_ref| / max |theta_ref|")
    ax2.set_title("coupled vs ReflexStance.fmu")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8)
    return _save(fig, png)


# ------------------------------------------------------------------ the two-segment body

def two_segment(runs: dict, push, png):
    """Prints each run's peak joint angles and late sway, and plots the joint angles and
    muscle moments (`reflexstance.two_segment.main`); an unstable run is shown until a joint
    angle reaches 3 deg."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for (label, r), style in zip(runs.items(), ("-", "--")):
        def window(a, b):
            keep = (r.time >= a) & (r.time < b)
            return np.degrees(max(np.max(np.abs(r.theta_ankle[keep])), np.max(np.abs(r.theta_hip[keep]))))

        print(f"{label}: peak ankle {np.degrees(np.max(np.abs(r.theta_ankle))):.3f} deg, peak hip "
              f"{np.degrees(np.max(np.abs(r.theta_hip))):.3f} deg, max |joint angle| 2-3 s {window(2, 3):.4f} deg, "
              f"4-5 s {window(4, 5):.4f} deg")
        big = np.abs(r.theta_hip) > np.radians(3)
        shown = r.time <= (r.time[np.argmax(big)] if np.any(big) else r.time[-1])
        axes[0].plot(r.time[shown], np.degrees(r.theta_ankle[shown]), "C0" + style, label=f"ankle, {label}")
        axes[0].plot(r.time[shown], np.degrees(r.theta_hip[shown]), "C1" + style, label=f"hip, {label}")
        axes[1].plot(r.time[shown], r.m_ankle[shown], "C0" + style, label=f"ankle M_mus, {label}")
        axes[1].plot(r.time[shown], r.m_hip[shown], "C1" + style, label=f"hip M_mus, {label}")
    axes[0].set_ylabel("joint angle [deg] (unstable run shown until 3 deg)")
    axes[1].set_ylabel("muscle moment [N.m]")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=8)
    axes[0].set_title(f"{push.amplitude:g} N push at the trunk, {push.duration * 1e3:g} ms (fmpy simulate_ssp, h = 1 ms)")
    return _save(fig, png)


# ------------------------------------------------------------------ sweeps

def sweep_map(rows: list[dict], path: Path, chart: dict | None):
    """The settling time of each (kp, kv) of a sweep as a map per tau, clonus and falls
    marked, the FMU's fold line and the analysis' Hopf curves (`chart`) drawn over it."""
    plt = pyplot()

    taus = sorted({r["tau"] for r in rows})
    fig, axes = plt.subplots(1, len(taus), figsize=(5.2 * len(taus), 5.4), squeeze=False)
    for ax, tau in zip(axes[0], taus):
        sub = [r for r in rows if r["tau"] == tau]
        kps = sorted({r["kp"] for r in sub})
        kvs = sorted({r["kv"] for r in sub})
        grid = np.full((len(kvs), len(kps)), np.nan)
        for r in sub:
            grid[kvs.index(r["kv"]), kps.index(r["kp"])] = r["settling_time_s"]
        mesh = ax.pcolormesh(_edges(kps), _edges(kvs), grid, cmap="viridis", shading="flat")
        fig.colorbar(mesh, ax=ax, label="settling time [s] (2 % of peak)")
        for status, marker, colour in (("clonus", "x", "tab:red"), ("fell", "v", "black")):
            pts = [(r["kp"], r["kv"]) for r in sub if r["status"] == status]
            if pts:
                ax.plot(*zip(*pts), marker, color=colour, ms=9, mew=2, ls="", label=status)
        slow = [(r["kp"], r["kv"]) for r in sub if r["status"] == "settled" and math.isnan(r["settling_time_s"])]
        if slow:
            ax.plot(*zip(*slow), "o", mfc="none", color="tab:gray", ms=9, mew=1.5, ls="",
                    label="decaying, not settled within the run")
        kp_min = sub[0]["kp_min"]
        if math.isfinite(kp_min):  # NaN where the FMU has no fold gain (reflexes saturated)
            ax.axvline(kp_min, color="tab:orange", lw=1.5, label=f"fold kp_min = {kp_min:.2f} (FMU)")
        if chart is not None:
            for b in chart["branches"]:
                if abs(b["tau"] - tau) < 1e-12 and b["hopf"]:
                    ax.plot([p["kp"] for p in b["hopf"]], [p["kv"] for p in b["hopf"]], "w-", lw=2.2)
                    ax.plot([p["kp"] for p in b["hopf"]], [p["kv"] for p in b["hopf"]], "k-", lw=1.2,
                            label="Hopf curve (reflex-stance chart)")
        ax.set_xlim(_edges(kps)[0], _edges(kps)[-1])
        ax.set_ylim(_edges(kvs)[0], _edges(kvs)[-1])
        ax.set_xlabel("kp [1/m]")
        ax.set_ylabel("kv [s/m]")
        ax.set_title(f"pulse sweep, tau = {tau:g} s" + ("" if chart else " (Hopf overlay missing)"))
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    return _save(fig, path)


def _edges(values):
    v = np.asarray(values, float)
    if len(v) == 1:
        return np.array([v[0] - 1, v[0] + 1])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def print_sweep(rows: list[dict]) -> None:
    print(f"{'tau':>6} {'kp':>7} {'kv':>6} {'status':>8} {'peak[deg]':>10} {'settle[s]':>9} {'lambda_re':>10}")
    for r in rows:
        print(f"{r['tau']:6.3f} {r['kp']:7.2f} {r['kv']:6.2f} {r['status']:>8} "
              f"{math.degrees(r['peak_sway_rad']):10.4f} {r['settling_time_s']:9.3f} {r['lambda_re']:10.4f}")
