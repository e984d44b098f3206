"""The reference pulse experiment in Python: a 10 N.m push on [1.0, 1.1) s, kp=50, kv=10.

    python tests/python/pulse_experiment.py [--fmu target/fmu/ReflexStance.fmu] [--out out]

Writes pulse.csv and pulse.png, prints the peak sway and the settling time (after the
push, the time from which |theta| stays below 2 % of its peak).
"""
import argparse
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import simulate_fmu  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--fmu", default="target/fmu/ReflexStance.fmu")
parser.add_argument("--out", default="target/pulse-python")
parser.add_argument("--kp", type=float, default=50.0)
parser.add_argument("--kv", type=float, default=10.0)
args = parser.parse_args()

# Repeated times make fmpy step exactly onto the edges (it interpolates linearly otherwise).
push = np.array([(0, 0), (1.0, 0), (1.0, 10), (1.1, 10), (1.1, 0), (10, 0)],
                dtype=[("time", float), ("M_p", float)])
res = simulate_fmu(args.fmu, fmi_type="CoSimulation", stop_time=10.0, output_interval=1e-3,
                   start_values={"kp": args.kp, "kv": args.kv}, input=push,
                   output=["theta", "omega", "F_ta", "F_sol", "M_mus"])

t, theta_deg = res["time"], np.degrees(res["theta"])
peak = theta_deg[np.argmax(np.abs(theta_deg))]
outside = np.nonzero((t > 1.0) & (np.abs(theta_deg) > 0.02 * abs(peak)))[0]
settling = t[outside[-1] + 1] - 1.0 if len(outside) and outside[-1] + 1 < len(t) else float("nan")

out = Path(args.out)
out.mkdir(parents=True, exist_ok=True)
np.savetxt(out / "pulse.csv", np.column_stack([res[n] for n in res.dtype.names]),
           delimiter=",", header=",".join(res.dtype.names), comments="")
plt.plot(t, theta_deg)
plt.xlabel("time [s]"), plt.ylabel("theta [deg]"), plt.title(f"10 N.m push, kp={args.kp:g}, kv={args.kv:g}")
plt.savefig(out / "pulse.png", dpi=120)
print(f"peak sway {peak:.4f} deg; settling time (2 % of peak) {settling:.3f} s; wrote {out}/pulse.csv, pulse.png")
