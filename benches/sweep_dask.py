"""The 1,000-experiment pulse sweep (as benches/sweep_summaries.py) on a Dask LocalCluster of
1 and of 2 worker processes (one thread each), the package shipped to the workers as its
wheel, beside the native sweep on 1 and 2 threads in this process; checks that every run
gives the same rows, bit for bit.

    .venv-native/bin/pip install dask==2026.11.0 distributed==2026.11.0
    REFLEXSTANCE_WHEEL=target/wheels/reflexstance-0.1.0-cp310-abi3-linux_x86_64.whl \\
        .venv-native/bin/python benches/sweep_dask.py [--rounds 2]

The cluster's start and the wheel's installation are timed apart from the sweep. Besides the
wall time, the CPU time of the sweep: of this process for the native runs, of the workers'
processes (`client.run`) for Dask; on a loaded machine, where a second worker finds no free
core, the wall time cannot show the scaling that the CPU time bounds.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import numpy as np

from reflexstance import cluster, frames, sweep

KPS = np.linspace(20, 300, 40).tolist()
KVS = np.linspace(2, 30, 25).tolist()


def same(a, b) -> bool:
    return all(x.keys() == y.keys() and all(frames.same_value(x[k], y[k]) for k in x) for x, y in zip(a, b))


def cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def workers_cpu(client) -> float:
    return sum(client.run(cpu_seconds).values())


def main() -> None:
    from dask.distributed import Client, LocalCluster

    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=2)
    a = p.parse_args()
    wheel = cluster.find_wheel()
    assert wheel is not None, "set REFLEXSTANCE_WHEEL (pip install ./python leaves the wheel in target/wheels/)"
    reference = sweep.sweep(KPS, KVS, (0.05,), n_workers=1, backend="native", progress=False)
    times: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    setup: dict[str, float] = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
                Client(lc) as client:
            cluster.install_wheel(client, wheel)
            setup[f"Dask, {workers} worker(s)"] = time.perf_counter() - t0
            for _ in range(a.rounds):
                c0, t0 = workers_cpu(client), time.perf_counter()
                rows = sweep.sweep(KPS, KVS, (0.05,), scheduler=client, backend="native", progress=False)
                times.setdefault(f"Dask, {workers} worker(s)", []).append(time.perf_counter() - t0)
                cpu.setdefault(f"Dask, {workers} worker(s)", []).append(workers_cpu(client) - c0)
                assert same(rows, reference), "Dask rows differ from the serial sweep"
    for threads in (1, 2):
        for _ in range(a.rounds):
            c0, t0 = cpu_seconds(), time.perf_counter()
            rows = sweep.sweep(KPS, KVS, (0.05,), n_workers=threads, backend="native", progress=False)
            times.setdefault(f"native, {threads} thread(s)", []).append(time.perf_counter() - t0)
            cpu.setdefault(f"native, {threads} thread(s)", []).append(cpu_seconds() - c0)
            assert same(rows, reference), "threaded rows differ from the serial sweep"
    for name, values in times.items():
        extra = f"  (+ {setup[name]:.1f} s to start the cluster and install the wheel)" if name in setup else ""
        print(f"{name:>22}: wall {statistics.median(values):6.2f} s of {', '.join(f'{v:.2f}' for v in values)}, "
              f"CPU {statistics.median(cpu[name]):6.2f} s{extra}")
    d1, d2 = (statistics.median(times[f"Dask, {w} worker(s)"]) for w in (1, 2))
    print(f"2 workers vs 1: {d1 / d2:.2f}x faster; all {len(reference)} rows equal in every run; "
          f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
