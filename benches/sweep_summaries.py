"""A 1,000-experiment pulse sweep (`reflexstance.sweep.sweep`, native backend: 1 N.m for
0.1 s at 1 s, 8 s at 2 ms, tau 0.05 s, 40 kp in 20-300 x 25 kv in 2-30) against
`reflexstance.simulate_many` of the same 1,000 runs (theta recorded, the same push table),
side by side on the same threads, interleaved `--rounds` times (medians printed): what the
summaries (peak, settling, decay fit, classification) add to the simulations.

    .venv-native/bin/python benches/sweep_summaries.py [--threads 2] [--rounds 3] [--python-summaries]

--python-summaries also times the sweep with the summaries computed in Python (scipy's
least squares, in processes), the path used where the native module is missing.
"""
from __future__ import annotations

import argparse
import os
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


def the_sweep(threads: int, **options) -> float:
    t0 = time.perf_counter()
    rows = sweep.sweep(KPS, KVS, (0.05,), n_workers=threads, backend="native", **options)
    assert len(rows) == 1000
    return time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--python-summaries", action="store_true")
    a = p.parse_args()
    times: dict[str, list[float]] = {"simulate_many": [], "sweep": []}
    if a.python_summaries:
        times["sweep, Python summaries"] = []
    for _ in range(a.rounds):
        times["simulate_many"].append(simulations(a.threads))
        times["sweep"].append(the_sweep(a.threads))
        if a.python_summaries:
            times["sweep, Python summaries"].append(the_sweep(a.threads, summaries="python"))
    load = os.getloadavg()[0]
    base = statistics.median(times["simulate_many"])
    for name, values in times.items():
        m = statistics.median(values)
        print(f"{name:>26}: median {m:6.2f} s of {', '.join(f'{v:.2f}' for v in values)}  ({m / base:.2f}x simulate_many)")
    print(f"{a.threads} threads, {a.rounds} rounds, load average at the end {load:.1f}")


if __name__ == "__main__":
    main()
