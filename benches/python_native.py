"""reflexstance.simulate (the native module, `pip install ./python`) against
fmpy.simulate_fmu on the packed FMU, side by side in one run, and simulate_many on 1 and 2
threads. The reference push: kp 50, kv 10, M_p 10 N.m from 1.0 to 1.1 s, 10 s, outputs
every 1 ms (10,001 rows of the nine outputs). Median of 5 runs each.

    cargo run --release --quiet -- pack
    python3 -m venv /tmp/pyvenv && /tmp/pyvenv/bin/pip install ./python
    REFLEXSTANCE_FMU=target/fmu/ReflexStance.fmu /tmp/pyvenv/bin/python benches/python_native.py
"""
import os
import statistics
import time
import warnings

import numpy as np
from fmpy import simulate_fmu

import reflexstance

FMU = os.environ.get("REFLEXSTANCE_FMU", "target/fmu/ReflexStance.fmu")
PUSH = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 10.0), (1.1, 10.0), (1.1, 0.0), (10.0, 0.0)],
                dtype=[("time", np.float64), ("M_p", np.float64)])
KWARGS = dict(stop_time=10.0, output_interval=1e-3, input=PUSH, start_values={"kp": 50.0, "kv": 10.0})
REPEATS = 5


def median_seconds(run):
    times = []
    for _ in range(REPEATS):
        started = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - started)
    return statistics.median(times), result


def through_fmpy():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate_fmu(FMU, fmi_type="CoSimulation", **KWARGS)


def main():
    fmpy_s, a = median_seconds(through_fmpy)
    native_s, b = median_seconds(lambda: reflexstance.simulate(**KWARGS))
    largest = max(float(np.max(np.abs(a[n] - b[n]))) for n in a.dtype.names)
    print(f"reference push, 10 s at 1 ms outputs ({len(b)} rows), median of {REPEATS}:")
    print(f"  fmpy.simulate_fmu on the FMU  {fmpy_s * 1e3:8.2f} ms")
    print(f"  reflexstance.simulate         {native_s * 1e3:8.2f} ms   {fmpy_s / native_s:6.1f}x faster,"
          f" largest difference {largest:.1e}")
    experiments = [{"kp": 40.0 + 10.0 * i, "kv": 10.0} for i in range(8)]
    common = {k: v for k, v in KWARGS.items() if k != "start_values"}
    for threads in (1, 2):
        seconds, _ = median_seconds(lambda: reflexstance.simulate_many(experiments, threads=threads, **common))
        print(f"  simulate_many, 8 experiments, {threads} thread{'s' if threads > 1 else ' '}  {seconds * 1e3:8.2f} ms"
              f"   ({seconds / 8 * 1e3:.2f} ms per experiment)")
    print(f"  (cores available: {os.cpu_count()})")
    sweep_simulations()


def sweep_simulations():
    """The simulations of a 1,000-experiment `reflexstance.sweep` (its pulse task: 1 N.m
    for 0.1 s at 1 s, 8 s at 2 ms, tau 0.05 s; a 40 x 25 (kp, kv) grid), theta recorded,
    and the calculated parameters of each."""
    pulse = np.array([(0.0, 0.0), (1.0, 1.0), (1.1, 0.0)], dtype=[("time", np.float64), ("M_p", np.float64)])
    grid = [{"kp": kp, "kv": kv, "tau": 0.05} for kp in np.linspace(20, 300, 40) for kv in np.linspace(2, 30, 25)]
    print(f"sweep simulations, {len(grid)} experiments (8 s at 2 ms, theta only), one run each:")
    for threads in (1, 2):
        started = time.perf_counter()
        runs = reflexstance.simulate_many(grid, stop_time=8.0, output_interval=2e-3, input=pulse, output=["theta"],
                                          threads=threads)
        seconds = time.perf_counter() - started
        print(f"  simulate_many, {threads} thread{'s' if threads > 1 else ' '}  {seconds:6.2f} s"
              f"   ({sum(r.fell_at is not None for r in runs)} fell)")
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for start_values in grid:
            reflexstance.stability(start_values)
    print(f"  stability of each, sequential   {time.perf_counter() - started:6.2f} s")


if __name__ == "__main__":
    main()
