"""A 1,000-experiment pulse sweep (`reflexstance.sweep.sweep`: 1 N.m for 0.1 s, 8 s at 2 ms,
tau 0.05 s, 40 kp x 25 kv) end to end, on the native module and through the FMU on Dask,
side by side in one run; checks that both give the same rows.

    .venv-native/bin/pip install './python[sweep]'
    REFLEXSTANCE_FMU=target/fmu/ReflexStance.fmu .venv-native/bin/python benches/sweep_native.py [--fmu-subset N]

--fmu-subset N runs only the first N kp columns through the FMU (each 25 experiments) and
scales its time to 1,000; the native side always runs all 1,000.
"""
from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from reflexstance import sweep


def same(a: dict, b: dict) -> bool:
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y:
            return False
    return True


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--fmu-subset", type=int, default=None, help="kp columns through the FMU (default: all 40)")
    a = p.parse_args()
    kps = np.linspace(20, 300, 40).tolist()
    kvs = np.linspace(2, 30, 25).tolist()
    t0 = time.perf_counter()
    native = sweep.sweep(kps, kvs, (0.05,), n_workers=a.workers, backend="native", progress=False)
    t_native = time.perf_counter() - t0
    fmu_kps = kps[:a.fmu_subset] if a.fmu_subset else kps
    t0 = time.perf_counter()
    # ship_code=False: the LocalCluster's workers import the package installed here, native
    # module included, and summarise the FMU's runs in the native core as the native path does.
    fmu = sweep.sweep(fmu_kps, kvs, (0.05,), n_workers=a.workers, fmu=os.environ.get("REFLEXSTANCE_FMU"),
                      ship_code=False, progress=False)
    t_fmu = time.perf_counter() - t0
    scale = len(kps) / len(fmu_kps)
    equal = sum(same(x, y) for x, y in zip(native, fmu))
    statuses = {s: sum(r["status"] == s for r in native) for s in sorted({r["status"] for r in native})}
    print(f"experiments: {len(native)} native, {len(fmu)} through the FMU; statuses {statuses}")
    print(f"rows equal (every column, NaN = NaN): {equal} of {len(fmu)}")
    print(f"native sweep, {a.workers} threads/processes: {t_native:.2f} s")
    print(f"FMU sweep on Dask, {a.workers} workers: {t_fmu:.2f} s" + (f" (x {scale:g} = {t_fmu * scale:.1f} s for 1,000)" if scale != 1 else ""))
    print(f"ratio: {t_fmu * scale / t_native:.1f}x")


if __name__ == "__main__":
    main()
