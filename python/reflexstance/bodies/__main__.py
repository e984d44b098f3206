"""python -m reflexstance.bodies mujoco|opensim|myoleg [options]: one push on the body FMU
balanced by ReflexAnkle.fmu; writes DIR/<body>.csv and DIR/<body>.png and prints the peak
sway and whether the body stood."""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from .coupled import BODIES, Push, build_fmu, couple
from ..fmu import fmu_path

RECORD = {"myoleg": ("theta_lean", "omega_lean", "theta_r", "omega_r", "com_sway", "cop", "foot_lift")}


def parse(argv=None):
    p = argparse.ArgumentParser(prog="python -m reflexstance.bodies", description=__doc__)
    p.add_argument("body", choices=list(BODIES))
    p.add_argument("--kp", type=float, default=50.0, help="length reflex gain [1/m] (default 50)")
    p.add_argument("--kv", type=float, default=10.0, help="velocity reflex gain [s/m] (default 10)")
    p.add_argument("--amplitude", type=float, default=10.0, help="push [N.m] (default 10)")
    p.add_argument("--duration", type=float, default=0.1, help="push length [s] (default 0.1)")
    p.add_argument("--onset", type=float, default=1.0, help="push start [s] (default 1)")
    p.add_argument("--stop", type=float, default=10.0, help="end of the run [s] (default 10)")
    p.add_argument("--step", type=float, default=1e-3, help="communication step [s] (default 1e-3)")
    p.add_argument("--angle", choices=("lean", "joint"), default="lean",
                   help="myoleg: the angle the ankles see, the body's lean about the ankle axis (default) or each ankle's joint angle")
    p.add_argument("--out-dir", default="out/bodies", help="where <body>.csv and <body>.png go (default out/bodies)")
    p.add_argument("--ankle", default=None, help="ReflexAnkle.fmu (default: beside $REFLEXSTANCE_FMU or target/fmu)")
    p.add_argument("--fmu-dir", default="target/fmu/bodies", help="where the body FMU is built (default target/fmu/bodies)")
    args = p.parse_args(argv)
    for name in ("kp", "kv", "amplitude", "duration", "onset", "stop", "step"):
        if not math.isfinite(getattr(args, name)):
            p.error(f"--{name} must be finite")
    if args.step <= 0 or args.stop <= 0:
        p.error("--step and --stop must be positive")
    n = round(args.stop / args.step)
    if n < 1 or abs(n * args.step - args.stop) > 1e-9 * args.stop:
        p.error(f"--stop {args.stop} is not a multiple of --step {args.step}")
    for edge in (args.onset, args.onset + args.duration):
        if abs(round(edge / args.step) * args.step - edge) > 1e-9:
            p.error(f"the push edge {edge:g} s is not on the communication grid of --step {args.step:g}")
    return args


def write_csv(path: Path, run) -> None:
    names = list(run.columns)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time"] + names)
        for k, t in enumerate(run.time):
            w.writerow([repr(float(t))] + [repr(float(run.columns[n][k])) for n in names])


def plot(path: Path, run, body: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    lean = run.columns.get("theta_lean", run["theta"])
    axes[0].plot(run.time, np.degrees(lean), "k", label="lean above the ankles" if body == "myoleg" else "theta")
    if body == "myoleg":
        axes[0].plot(run.time, np.degrees(run["theta"]), "C0--", lw=1, label="the angle the ankles see")
    axes[0].set_ylabel("sway [deg]")
    axes[0].legend(fontsize=8)
    axes[0].set_title(title, fontsize=10)
    ankles = [k[: -len(".M_mus")] for k in run.columns if k.endswith(".M_mus")]
    for a in ankles:
        axes[1].plot(run.time, run[f"{a}.M_mus"], label=f"{a}.M_mus")
        axes[2].plot(run.time, run[f"{a}.F_ta"], label=f"{a}.F_ta (tibialis anterior)")
        axes[2].plot(run.time, run[f"{a}.F_sol"], label=f"{a}.F_sol (soleus)")
    axes[1].set_ylabel("ankle moment [N.m]")
    axes[2].set_ylabel("muscle force, one leg [N]")
    axes[2].set_xlabel("t [s]")
    for ax in axes[1:]:
        ax.legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv=None) -> int:
    args = parse(argv)
    ankle = Path(args.ankle) if args.ankle else fmu_path().with_name("ReflexAnkle.fmu")
    if not ankle.is_file():
        print(f"error: ReflexAnkle.fmu not found at {ankle} (`cargo run --release -- pack` writes it)", file=sys.stderr)
        return 2
    body_fmu = build_fmu(args.body, args.fmu_dir)
    push = Push(args.amplitude, args.onset, args.duration)
    run = couple(body_fmu, ankle, args.body, args.stop, args.step, push, ankle_params=dict(kp=args.kp, kv=args.kv),
                 angle=args.angle, record=RECORD.get(args.body, ()))
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / f"{args.body}.csv", run)
    title = (f"{args.body} + ReflexAnkle: push {args.amplitude:g} N.m at {args.onset:g} s for {args.duration * 1e3:g} ms, "
             f"kp = {args.kp:g} 1/m, kv = {args.kv:g} s/m, h = {args.step * 1e3:g} ms")
    plot(out / f"{args.body}.png", run, args.body, title)
    lean = run.columns.get("theta_lean", run["theta"])
    finite = np.isfinite(lean)
    i = int(np.argmax(np.where(finite, np.abs(lean), -1)))
    print(f"peak sway {math.degrees(lean[i]):+.4f} deg ({lean[i]:+.6g} rad) at t = {run.time[i]:.3f} s")
    if run.fell_at is None:
        growing = run.time[i] >= args.stop - 0.1 * (args.stop - args.onset)
        note = "; the sway was still growing at the end: run longer to see whether it falls" if growing else ""
        print(f"stood: yes, no fall by {args.stop:g} s (|sway| then {abs(math.degrees(lean[-1])):.3g} deg{note})")
    else:
        print(f"stood: no, fell at t = {run.fell_at:.3f} s")
    print(f"wrote {out / (args.body + '.csv')} and {out / (args.body + '.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
