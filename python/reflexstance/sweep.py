"""(kp, kv, tau) sweeps of pulse experiments through the FMU on Dask (dask.distributed).

    PYTHONPATH=python python -m reflexstance.sweep --kp 20,60,100,140 --kv 4,12,20,28 --tau 0.05
    PYTHONPATH=python python -m reflexstance.sweep --scheduler tcp://scheduler:8786 ...

By default a LocalCluster (processes, one thread each); with `scheduler` the same code runs on
an existing cluster. Nothing has to be pre-installed on the workers but fmpy, numpy and scipy:
the FMU's bytes are scattered to every worker once (each worker extracts it once), and this
package is zipped and shipped with Client.upload_file.

Each task is one pulse experiment (`experiments.pulse`, no plot); its row holds peak sway,
settling time, the fitted decay, the FMU's reported rightmost root, fold gain kp_min, and a
classification from the *simulation*: `fell` (|theta| reached theta_fall), `clonus` (the
oscillation in the last 2 s is at least half the peak: sustained or growing), else `settled`.
The map overlays the analysis' Hopf curves and fold line from `reflex-stance chart --json`
(target/release/reflex-stance or $REFLEXSTANCE_CLI); without the binary only the fold line
(from the FMU's kp_min) is drawn and the summary says the Hopf overlay is missing.
"""
from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from .fmu import REPO_ROOT, fmu_path

_WORKER_FMUS: dict[str, str] = {}
COLUMNS = ("kp", "kv", "tau", "status", "peak_sway_rad", "settling_time_s", "late_amplitude_rad", "sigma_fit",
           "omega_fit", "lambda_re", "lambda_im", "kp_min", "K_ankle", "fell_at")


def _local_fmu(fmu_bytes: bytes) -> str:
    """Writes the scattered FMU bytes to a file once per worker process."""
    digest = hashlib.sha256(fmu_bytes).hexdigest()[:16]
    if digest not in _WORKER_FMUS:
        path = Path(tempfile.mkdtemp(prefix="reflexstance-worker-")) / "ReflexStance.fmu"
        path.write_bytes(fmu_bytes)
        _WORKER_FMUS[digest] = str(path)
    return _WORKER_FMUS[digest]


def pulse_task(kp: float, kv: float, tau: float, fmu_bytes: bytes, amplitude: float = 1.0, duration: float = 0.1,
               t_end: float = 8.0, h: float = 2e-3) -> dict:
    """One row; a failure (bad parameters, the FMU refusing) is a row with status
    'error: ...' rather than an exception that would stop the whole gather."""
    try:
        return _pulse_row(kp, kv, tau, fmu_bytes, amplitude, duration, t_end, h)
    except Exception as e:  # noqa: BLE001 (reported in the table)
        row = {c: float("nan") for c in COLUMNS}
        row.update(kp=kp, kv=kv, tau=tau, status=f"error: {type(e).__name__}: {e}"[:200])
        return row


def _pulse_row(kp, kv, tau, fmu_bytes, amplitude, duration, t_end, h) -> dict:
    from . import experiments

    if t_end < 1.0 + duration + 4.0:
        raise ValueError(f"t_end = {t_end} s: the clonus test needs 4 s after the push (ends at {1.0 + duration} s)")
    path = _local_fmu(fmu_bytes)
    with tempfile.TemporaryDirectory() as out:
        s = experiments.pulse(amplitude, duration, 1.0, t_end, h, kp=kp, kv=kv, tau=tau, fmu=path, out=out,
                              quiet=True, plot=False)
    t, theta = s["run"].time, s["run"]["theta"]
    late = float(np.nanmax(np.abs(theta[t >= t_end - 2.0]))) if s["run"].fell_at is None else float("nan")
    if s["run"].fell_at is not None:
        status = "fell"
    elif late >= 0.5 * abs(s["peak_sway_rad"]):
        status = "clonus"
    else:
        status = "settled"
    calc = s["run"].calculated
    return dict(kp=kp, kv=kv, tau=tau, status=status, peak_sway_rad=s["peak_sway_rad"],
                settling_time_s=s["settling_time_s"] if status == "settled" else float("nan"),
                late_amplitude_rad=late, sigma_fit=s.get("sigma_fit", float("nan")),
                omega_fit=s.get("omega_fit", float("nan")), lambda_re=calc["lambda_re"], lambda_im=calc["lambda_im"],
                kp_min=calc["kp_min"], K_ankle=calc["K_ankle"], fell_at=s["fell_at"])


def _package_zip() -> Path:
    pkg = Path(__file__).resolve().parent
    path = Path(tempfile.mkdtemp(prefix="reflexstance-pkg-")) / "reflexstance.zip"
    with zipfile.ZipFile(path, "w") as z:
        for f in pkg.rglob("*.py"):
            z.write(f, Path("reflexstance") / f.relative_to(pkg))
    return path


def sweep(kps, kvs, taus=(0.05,), scheduler: str | None = None, n_workers: int = 2, fmu=None,
          amplitude: float = 1.0, duration: float = 0.1, t_end: float = 8.0, h: float = 2e-3,
          ship_code: bool = True) -> list[dict]:
    """Runs every (kp, kv, tau) pulse experiment as one Dask task; returns the rows in grid order."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if ship_code:
            z = _package_zip()
            client.upload_file(str(z))
            shutil.rmtree(z.parent, ignore_errors=True)
        fmu_bytes = client.scatter(fmu_path(fmu).read_bytes(), broadcast=True)
        grid = list(itertools.product(taus, kps, kvs))
        futures = [client.submit(pulse_task, float(kp), float(kv), float(tau), fmu_bytes, amplitude, duration,
                                 t_end, h, pure=False) for tau, kp, kv in grid]
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def write_rows(rows: list[dict], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(COLUMNS))
        w.writeheader()
        w.writerows(rows)
    return path


def chart_curves(taus) -> dict | None:
    """`reflex-stance chart --json --tau ...` (the analysis' fold and Hopf curves), or None
    if the binary is not there."""
    cli = Path(os.environ.get("REFLEXSTANCE_CLI", REPO_ROOT / "target" / "release" / "reflex-stance"))
    if not cli.is_file():
        return None
    text = subprocess.run([str(cli), "chart", "--json", "--tau", ",".join(f"{t:g}" for t in taus)],
                          check=True, capture_output=True, text=True, timeout=600).stdout
    return json.loads(text)


def plot_map(rows: list[dict], path: Path, chart: dict | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _edges(values):
    v = np.asarray(values, float)
    if len(v) == 1:
        return np.array([v[0] - 1, v[0] + 1])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def run_sweep(kps, kvs, taus=(0.05,), scheduler=None, n_workers=2, out="out/sweep", quiet=False, **task) -> dict:
    """sweep + sweep.csv + sweep.png (+ a printed table); returns rows and the chart used."""
    rows = sweep(kps, kvs, taus, scheduler=scheduler, n_workers=n_workers, **task)
    out = Path(out)
    write_rows(rows, out / "sweep.csv")
    try:
        chart = chart_curves(taus)
    except (subprocess.SubprocessError, OSError, ValueError) as e:
        chart = None
        if not quiet:
            print(f"reflex-stance chart failed ({e}); no Hopf overlay")
    plot_map(rows, out / "sweep.png", chart)
    if not quiet:
        print(f"{'tau':>6} {'kp':>7} {'kv':>6} {'status':>8} {'peak[deg]':>10} {'settle[s]':>9} {'lambda_re':>10}")
        for r in rows:
            print(f"{r['tau']:6.3f} {r['kp']:7.2f} {r['kv']:6.2f} {r['status']:>8} "
                  f"{math.degrees(r['peak_sway_rad']):10.4f} {r['settling_time_s']:9.3f} {r['lambda_re']:10.4f}")
        print(f"wrote {out}/sweep.csv, sweep.png" + ("" if chart else " (Hopf overlay missing: no reflex-stance binary)"))
    return dict(rows=rows, chart=chart)


def main(argv=None) -> int:
    import argparse

    floats = lambda s: [float(v) for v in s.split(",")]  # noqa: E731
    p = argparse.ArgumentParser(prog="python -m reflexstance.sweep", description=__doc__.splitlines()[0])
    p.add_argument("--kp", type=floats, default=[30.0, 80.0, 130.0])
    p.add_argument("--kv", type=floats, default=[5.0, 15.0, 25.0])
    p.add_argument("--tau", type=floats, default=[0.05])
    p.add_argument("--scheduler", default=None, help="address of a running dask scheduler (default: LocalCluster)")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    p.add_argument("--amplitude", type=float, default=1.0, help="push [N.m] for 0.1 s at 1 s")
    p.add_argument("--t-end", type=float, default=8.0)
    p.add_argument("--fmu", default=None)
    p.add_argument("--out", default="out/sweep")
    a = p.parse_args(argv)
    run_sweep(a.kp, a.kv, a.tau, scheduler=a.scheduler, n_workers=a.workers, out=a.out, amplitude=a.amplitude,
              t_end=a.t_end, fmu=a.fmu)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
