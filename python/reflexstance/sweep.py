"""(kp, kv, tau) sweeps of pulse experiments: on the native module (the default where it is
installed), else through the FMU on Dask (dask.distributed).

    python -m reflexstance.sweep --kp 20,60,100,140 --kv 4,12,20,28 --tau 0.05
    python -m reflexstance.sweep --backend fmu --scheduler tcp://scheduler:8786 ...

Native, without a scheduler: the experiments of each tau run together in-process on
`n_workers` threads (`reflexstance.native.run_plan_many`, the GIL released), no Dask needed.
Native with `scheduler`: one Dask task per experiment, on workers where this package is
installed with its native module (`pip install ./python`; no code is shipped).
FMU path (`backend="fmu"`, or an `fmu` given): a LocalCluster (processes, one thread each) by
default, or the cluster at `scheduler`; nothing has to be pre-installed on the workers but
fmpy, numpy and scipy: the FMU's bytes are scattered to every worker once (each worker
extracts it once), and this package is zipped and shipped to the workers (distributed's
UploadFile worker plugin; not to the scheduler, which with a LocalCluster runs in this
process and would re-import this package from the zip, replacing the modules in use). Both
paths give the same rows (tests/python/test_native_experiments.py).

Each task is one pulse experiment (`experiments.pulse`, no plot); its row holds peak sway,
settling time, the fitted decay, the model's rightmost root, fold gain kp_min, and a
classification from the *simulation*: `fell` (|theta| reached theta_fall), `clonus` (the
oscillation in the last 2 s is at least half the peak: sustained or growing), else `settled`.
The map overlays the analysis' Hopf curves and fold line: `reflexstance.chart` of the native
module, else `reflex-stance chart --json` (target/release/reflex-stance or $REFLEXSTANCE_CLI);
with neither only the fold line (from kp_min) is drawn and the summary says the Hopf overlay
is missing.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from . import report
from .fmu import fmu_path
from .runs import REPO_ROOT, choose_backend, native_available, plan

_WORKER_FMUS: dict[str, str] = {}
#: Each experiment of a sweep: a push of amplitude [N.m] for duration [s] from ONSET, run to
#: t_end [s] in communication steps of h [s] (the defaults of every function here and of the
#: command line).
TASK = dict(amplitude=1.0, duration=0.1, t_end=8.0, h=2e-3)
ONSET = 1.0
#: The delays of a sweep unless given [s].
TAUS = (0.05,)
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


def pulse_task(kp: float, kv: float, tau: float, fmu_bytes: bytes | None = None, amplitude: float = TASK["amplitude"],
               duration: float = TASK["duration"], t_end: float = TASK["t_end"], h: float = TASK["h"],
               backend: str | None = None) -> dict:
    """One row, on the FMU given as bytes or, without one, on the native module where it is
    installed; a failure (bad parameters, the model refusing) is a row with status
    'error: ...' rather than an exception that would stop the whole gather."""
    try:
        _check_t_end(t_end, duration)
        if fmu_bytes is not None:
            path = _local_fmu(fmu_bytes)
            if backend == "native":
                raise ValueError("backend = 'native' takes no FMU bytes")
            backend = "fmu"
        else:
            path = None
        from . import experiments
        s = experiments.pulse(amplitude, duration, ONSET, t_end, h, kp=kp, kv=kv, tau=tau, fmu=path, backend=backend,
                              out=None, quiet=True, plot=False)
        return row_of(kp, kv, tau, s, t_end)
    except Exception as e:  # noqa: BLE001 (reported in the table)
        return error_row(kp, kv, tau, e)


def error_row(kp: float, kv: float, tau: float, error: Exception) -> dict:
    row = {c: float("nan") for c in COLUMNS}
    row.update(kp=kp, kv=kv, tau=tau, status=f"error: {type(error).__name__}: {error}"[:200])
    return row


def _check_t_end(t_end: float, duration: float) -> None:
    if t_end < ONSET + duration + 4.0:
        raise ValueError(f"t_end = {t_end} s: the clonus test needs 4 s after the push (ends at {ONSET + duration} s)")


def row_of(kp: float, kv: float, tau: float, s: dict, t_end: float) -> dict:
    """The sweep's row of one pulse experiment's summary (`experiments.pulse`, `push_summary`)."""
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


def native_rows(grid, amplitude: float = TASK["amplitude"], duration: float = TASK["duration"],
                t_end: float = TASK["t_end"], h: float = TASK["h"],
                threads: int | None = None) -> list[dict]:
    """The rows of (tau, kp, kv) points in grid order: the simulations of each tau run
    together on the native module (`run_plan_many`, `threads` threads, theta recorded), and
    each is summarised as `pulse_task` does. The summaries (a least-squares fit of the free
    response each, ~40 ms, in Python) are what a big sweep spends its time on: from
    `PARALLEL_SUMMARIES` experiments on they run in `threads` processes."""
    from . import experiments, native

    try:
        _check_t_end(t_end, duration)
    except ValueError as e:
        return [error_row(kp, kv, tau, e) for tau, kp, kv in grid]
    n, values, _ = plan(t_end, h, experiments.push_input(amplitude, duration, ONSET), ())
    jobs = []
    for tau in dict.fromkeys(t for t, _, _ in grid):
        members = [(i, kp, kv) for i, (t, kp, kv) in enumerate(grid) if t == tau]
        params = [dict(kp=float(kp), kv=float(kv), tau=float(tau)) for _, kp, kv in members]
        runs = native.run_plan_many(n, h, values, params, ("theta",), 1e-9, threads)
        jobs += [(i, kp, kv, tau, run) for (i, kp, kv), run in zip(members, runs)]
    task = (amplitude, duration, t_end, h)
    workers = threads or os.cpu_count() or 1
    if workers > 1 and len(jobs) >= PARALLEL_SUMMARIES:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=workers) as pool:
            done = list(pool.map(_summary_row, [job[1:] + (task,) for job in jobs], chunksize=16))
    else:
        done = [_summary_row(job[1:] + (task,)) for job in jobs]
    rows = {job[0]: row for job, row in zip(jobs, done)}
    return [rows[i] for i in range(len(grid))]


#: Sweeps of at least this many experiments summarise them in parallel processes (below it
#: starting the processes costs more than it saves).
PARALLEL_SUMMARIES = 64


def _summary_row(job) -> dict:
    kp, kv, tau, run, (amplitude, duration, t_end, h) = job
    if isinstance(run, Exception):
        return error_row(kp, kv, tau, run)
    from . import experiments
    try:
        s = experiments.push_summary("pulse", run, amplitude, duration, ONSET, t_end, h,
                                     dict(kp=float(kp), kv=float(kv), tau=float(tau)), out=None)
        return row_of(kp, kv, tau, s, t_end)
    except Exception as e:  # noqa: BLE001 (reported in the table)
        return error_row(kp, kv, tau, e)


def _package_zip() -> Path:
    pkg = Path(__file__).resolve().parent
    path = Path(tempfile.mkdtemp(prefix="reflexstance-pkg-")) / "reflexstance.zip"
    with zipfile.ZipFile(path, "w") as z:
        for f in pkg.rglob("*.py"):
            z.write(f, Path("reflexstance") / f.relative_to(pkg))
    return path


def sweep(kps, kvs, taus=TAUS, scheduler: str | None = None, n_workers: int = 2, fmu=None,
          amplitude: float = TASK["amplitude"], duration: float = TASK["duration"], t_end: float = TASK["t_end"],
          h: float = TASK["h"],
          ship_code: bool = True, backend: str | None = None) -> list[dict]:
    """Runs every (kp, kv, tau) pulse experiment; returns the rows in grid order. The
    backend as `runs.choose_backend` picks it (native where installed, unless an FMU is given)."""
    backend = choose_backend(backend, fmu)
    grid = [(float(tau), float(kp), float(kv)) for tau, kp, kv in itertools.product(taus, kps, kvs)]
    if backend == "native" and scheduler is None:
        return native_rows(grid, amplitude, duration, t_end, h, threads=n_workers)
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if backend == "native":
            fmu_bytes = None  # the workers' installed package runs it; shipping code would shadow it
        else:
            if ship_code:
                z = _package_zip()
                from distributed.diagnostics.plugin import UploadFile

                client.register_plugin(UploadFile(str(z)), name=f"reflexstance-{z.parent.name}")
                shutil.rmtree(z.parent, ignore_errors=True)
            fmu_bytes = client.scatter(fmu_path(fmu).read_bytes(), broadcast=True)
        futures = [client.submit(pulse_task, kp, kv, tau, fmu_bytes, amplitude, duration, t_end, h, backend,
                                 pure=False) for tau, kp, kv in grid]
        return client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def write_rows(rows: list[dict], path: Path) -> Path:
    """sweep.csv: one row per experiment, the columns `COLUMNS`."""
    return report.write_rows(path, rows, COLUMNS)


def chart_curves(taus) -> dict | None:
    """The analysis' fold and Hopf curves for these delays: `reflexstance.chart` where the
    native module is installed, else `reflex-stance chart --json --tau ...`, else None (no
    binary either)."""
    if native_available():
        from .native import chart
        return chart(tau=list(taus), regions=False)
    cli = Path(os.environ.get("REFLEXSTANCE_CLI", REPO_ROOT / "target" / "release" / "reflex-stance"))
    if not cli.is_file():
        return None
    text = subprocess.run([str(cli), "chart", "--json", "--tau", ",".join(f"{t:g}" for t in taus)],
                          check=True, capture_output=True, text=True, timeout=600).stdout
    return json.loads(text)


#: The map of a sweep: settling time over (kp, kv), clonus and falls marked, the fold line and
#: Hopf curves drawn (`reflexstance.report.sweep_map`).
plot_map = report.sweep_map


def run_sweep(kps, kvs, taus=TAUS, scheduler=None, n_workers=2, out="out/sweep", quiet=False, **task) -> dict:
    """sweep + sweep.csv + sweep.png (+ a printed table); returns rows and the chart used."""
    rows = sweep(kps, kvs, taus, scheduler=scheduler, n_workers=n_workers, **task)
    out = Path(out)
    write_rows(rows, out / "sweep.csv")
    try:
        chart = chart_curves(taus)
    except (subprocess.SubprocessError, OSError, ValueError, RuntimeError) as e:
        chart = None
        if not quiet:
            print(f"the chart failed ({e}); no Hopf overlay")
    report.sweep_map(rows, out / "sweep.png", chart)
    if not quiet:
        report.print_sweep(rows)
        print(f"wrote {out}/sweep.csv, sweep.png" + ("" if chart else " (Hopf overlay missing: no native module, no reflex-stance binary)"))
    return dict(rows=rows, chart=chart)


def main(argv=None) -> int:
    import argparse

    floats = lambda s: [float(v) for v in s.split(",")]  # noqa: E731
    p = argparse.ArgumentParser(prog="python -m reflexstance.sweep", description=__doc__.splitlines()[0])
    p.add_argument("--kp", type=floats, default=[30.0, 80.0, 130.0])
    p.add_argument("--kv", type=floats, default=[5.0, 15.0, 25.0])
    p.add_argument("--tau", type=floats, default=list(TAUS))
    p.add_argument("--scheduler", default=None, help="address of a running dask scheduler (default: LocalCluster)")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster workers (native: threads)")
    p.add_argument("--amplitude", type=float, default=TASK["amplitude"],
                   help=f"push [N.m] for {TASK['duration']:g} s at {ONSET:g} s")
    p.add_argument("--t-end", type=float, default=TASK["t_end"])
    p.add_argument("--fmu", default=None, help="run on this FMU through fmpy (implies --backend fmu)")
    p.add_argument("--backend", choices=("native", "fmu"), default=None,
                   help="native (the default where the module is installed) or fmu (fmpy on Dask)")
    p.add_argument("--out", default="out/sweep")
    a = p.parse_args(argv)
    run_sweep(a.kp, a.kv, a.tau, scheduler=a.scheduler, n_workers=a.workers, out=a.out, amplitude=a.amplitude,
              t_end=a.t_end, fmu=a.fmu, backend=a.backend)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
