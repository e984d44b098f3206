"""The 60 s perturbed-stance experiment of compare_jitcdde.py through fmpy's simulate_fmu,
and how much of its time is the FMU.

    cargo run --release -- pack && cargo build --release --example experiment
    /tmp/pyenv/bin/python benches/fmpy_overhead.py [--repeat 5]

fmpy: simulate_fmu(ReflexStance.fmu, stop_time=60, output_interval=1e-3, input=<the torque
table: one row per 1 ms, the held value>, output=['theta']), which per communication step
sets M_p (zero-order hold: the input is discrete), calls fmi2DoStep and reads the outputs.
Its wall time includes unpacking the FMU, reading modelDescription.xml and loading the
library; to separate that fixed cost the script also times simulate_fmu for a 1 ms
experiment and subtracts it.

FMU: the same experiment through the C API with crates/cli/examples/experiment.rs (fmi2SetReal M_p,
fmi2DoStep, fmi2GetReal theta per 1 ms, timed from fmi2SetupExperiment). fmpy's own share
= fmpy loop time - FMU time. Both theta series are compared (same FMU, same inputs: they
should agree to the last bit).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_jitcdde import DT, EXAMPLE, FMU, HOLD, T_END, torque_values, write_torque  # noqa: E402


def fmpy_run(values, t_end, output=("theta",)):
    per_hold = int(round(HOLD / DT))
    n = int(round(t_end / DT))
    samples = np.repeat(values, per_hold)[:n]
    table = np.zeros(n + 1, dtype=[("time", np.float64), ("M_p", np.float64)])
    table["time"] = np.arange(n + 1) * DT
    table["M_p"][:n] = samples
    table["M_p"][n] = samples[-1]
    start = time.perf_counter()
    result = simulate_fmu(str(FMU), stop_time=t_end, output_interval=DT, input=table, output=list(output),
                          start_values={"kp": 50.0, "kv": 10.0})
    return time.perf_counter() - start, result


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    values = torque_values()
    work = Path(tempfile.mkdtemp(prefix="fmpy_overhead_"))
    torque_file = work / "torque.txt"
    write_torque(torque_file, values)
    fixed, loop, fmu = [], [], []
    for _ in range(args.repeat):
        s_fixed, _ = fmpy_run(values[:1], DT)
        s_total, result = fmpy_run(values, T_END)
        fixed.append(s_fixed)
        loop.append(s_total - s_fixed)
        out = json.loads(subprocess.run([str(EXAMPLE), "--torque", str(torque_file), "--fmu", str(FMU),
                                         "--out", str(work / "theta.txt")],
                                        check=True, capture_output=True, text=True).stdout)
        fmu.append(out["median_s"])
    ours = np.loadtxt(work / "theta.txt")[:, 1]
    theirs = np.asarray(result["theta"])
    n = min(len(ours), len(theirs))
    med = lambda xs: float(np.median(xs))  # noqa: E731
    print(f"60 s at 1 ms communication steps, medians of {args.repeat} (shared 2-core machine):")
    print(f"  fmpy simulate_fmu total          {med(fixed) + med(loop):7.3f} s")
    print(f"    fixed cost (1 ms experiment)   {med(fixed):7.3f} s  [{min(fixed):.3f}, {max(fixed):.3f}]")
    print(f"    simulation loop                {med(loop):7.3f} s  [{min(loop):.3f}, {max(loop):.3f}]")
    print(f"  FMU alone (C API, same calls)    {med(fmu):7.3f} s  [{min(fmu):.3f}, {max(fmu):.3f}]")
    print(f"  FMU share of fmpy's loop         {100 * med(fmu) / med(loop):6.1f} %")
    print(f"  max |theta(fmpy) - theta(C API)| {np.max(np.abs(ours[:n] - theirs[:n])):.1e} rad over {n} points")


if __name__ == "__main__":
    main()
