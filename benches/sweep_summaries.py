"""A 1,000-experiment pulse sweep (`reflexstance.sweep.sweep`, native backend: 1 N.m for
0.1 s at 1 s, 8 s at 2 ms, tau 0.05 s, 40 kp in 20-300 x 25 kv in 2-30) against
`reflexstance.simulate_many` of the same 1,000 runs (theta recorded, the same push table),
side by side on the same threads, interleaved `--rounds` times (medians printed): what the
summaries (peak, settling, decay fit, classification) add to the simulations. Wall time and
CPU time (this process and its children: the Python summaries run in worker processes) are
printed; on a loaded machine the CPU time is the steadier of the two.

    .venv-native/bin/python benches/sweep_summaries.py [--threads 2] [--rounds 3] [--python-summaries]

--python-summaries also times the sweep with the summaries computed in Python (scipy's
least squares, in processes), the path used where the native module is missing.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import time

import numpy as np

import reflexstance
from reflexstance import sweep

KPS = np.linspace(20, 300, 40).tolist()
KVS = np.linspace(2, 30, 25).tolist()


def simulations(threads: int) -> float:
    push = np.array([(0.0, 0.0), (1.0, 1.0), (1.1, 0.0)], dtype=[("time", float), ("M_p", float)])
    starts = [{"kp": kp, "kv": kv, "tau": 0.05} for kp in KPS for kv in KVS]
    t0 = time.perf_counter()
    reflexstance.simulate_many(starts, stop_time=8.0, output_interval=2e-3, input=push, output=["theta"],
                               relative_tolerance=1e-9, threads=threads)
    return time.perf_counter() - t0


def the_sweep(threads: int) -> float:
    t0 = time.perf_counter()
    rows = sweep.sweep(KPS, KVS, (0.05,), n_workers=threads, backend="native", progress=False)
    assert len(rows) == 1000
    return time.perf_counter() - t0


def python_summaries(threads: int) -> float:
    grid = [(0.05, kp, kv) for kp in KPS for kv in KVS]
    t0 = time.perf_counter()
    rows = sweep.native_rows(grid, threads=threads, summaries="python")
    assert len(rows) == 1000
    return time.perf_counter() - t0


def cpu_seconds() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timed(work, threads: int) -> tuple[float, float]:
    c0 = cpu_seconds()
    wall = work(threads)
    return wall, cpu_seconds() - c0


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--python-summaries", action="store_true")
    a = p.parse_args()
    works = {"simulate_many": simulations, "sweep": the_sweep}
    if a.python_summaries:
        works["sweep, Python summaries"] = python_summaries
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in works}
    load0 = os.getloadavg()[0]
    for _ in range(a.rounds):
        for name, work in works.items():
            times[name].append(timed(work, a.threads))
    base_wall = statistics.median(w for w, _ in times["simulate_many"])
    base_cpu = statistics.median(c for _, c in times["simulate_many"])
    for name, values in times.items():
        wall, cpu = statistics.median(w for w, _ in values), statistics.median(c for _, c in values)
        print(f"{name:>24}: wall {wall:6.2f} s ({wall / base_wall:.2f}x), CPU {cpu:6.2f} s ({cpu / base_cpu:.2f}x)"
              f"  [walls {', '.join(f'{w:.2f}' for w, _ in values)}]")
    print(f"ratios against simulate_many of the same runs; {a.threads} threads, {a.rounds} rounds, "
          f"load average {load0:.1f} -> {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
