"""MyoLeg's mass properties above the ankles, our analysis's prediction of the coupled
MyoLeg + ReflexAnkle from them, and the runs that test it (`study`, docs/bodies.md).

The prediction: ReflexStance with `mass`, `l_com`, `inertia` set to MyoLeg's (the command
line `reflex-stance roots --set mass=... --set l_com=... --set inertia=...` for the fold
gain kp_min, the Hopf gain and the rightmost characteristic root; ReflexStance.fmu with the
same parameters for the push response). The test: MyoLeg.fmu with two ReflexAnkle
instances (n_legs = 1 each) under the same push, fed each ankle's joint angle or the body's
lean about the ankle axis.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..runs import REPO_ROOT
from .coupled import Push, couple, reference

RECORD = ("theta_lean", "omega_lean", "theta_r", "com_sway", "cop", "foot_lift")


def mass_properties(**build_options):
    """myoleg_model.MassProperties of the standing MyoLeg, upright (its build options)."""
    from . import myoleg_model

    m, d, info = myoleg_model.build(**build_options)
    return myoleg_model.mass_properties(m, d, info)


def inertia_from_mass_matrix(**build_options) -> float:
    """The inertia about the ankle axis again, from MuJoCo's joint-space mass matrix
    (mj_fullM, composite rigid bodies): v^T M v for the velocity that turns the body above
    the ankles about the ankle axis at 1 rad/s with the feet still, less the two ankles'
    armature (which that velocity also spins)."""
    import mujoco

    from . import myoleg_model

    m, d, info = myoleg_model.build(**build_options)
    point, axis = myoleg_model.ankle_line(d, info)
    root = info["upper_body"]
    v = np.zeros(m.nv)
    v[0:3] = np.cross(axis, d.xpos[root] - point)          # free joint: linear velocity, world
    v[3:6] = d.xmat[root].reshape(3, 3).T @ axis           # angular velocity, body frame
    v[list(info["ankle_dofs"])] = -1.0                      # the feet turned back: still
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)  # MuJoCo 4: (model, data, destination)
    return float(v @ full @ v - m.dof_armature[list(info["ankle_dofs"])].sum())


def cli() -> list[str]:
    """The reflex-stance command line: $REFLEX_STANCE_BIN, else target/release/reflex-stance."""
    path = Path(os.environ.get("REFLEX_STANCE_BIN", REPO_ROOT / "target" / "release" / "reflex-stance"))
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: `cargo build --release` builds it (or set REFLEX_STANCE_BIN)")
    return [str(path)]


def body_settings(props) -> list[str]:
    return ["--set", f"mass={props.mass!r}", "--set", f"l_com={props.l_com!r}", "--set", f"inertia={props.inertia!r}"]


def roots(props, kp: float, kv: float) -> dict:
    """`reflex-stance roots --json` at MyoLeg's body: {kp_min, re, im} of the rightmost root."""
    out = subprocess.run(cli() + ["roots", "--json", "--count", "1", "--kp", repr(kp), "--kv", repr(kv)] + body_settings(props),
                         check=True, capture_output=True, text=True).stdout
    data = json.loads(out)
    root = data["roots"][0]
    return dict(kp_min=data["kp_min"], k_ankle=data["k_ankle"], re=root["re"], im=root["im"])


def hopf_gain(props, kv: float, lo: float, hi: float, tol: float = 1e-3) -> float:
    """kp [1/m] at which the rightmost root crosses into the right half plane (bisection
    on `roots`; `lo` stable, `hi` unstable, both above the fold)."""
    if roots(props, lo, kv)["re"] >= 0 or roots(props, hi, kv)["re"] <= 0:
        raise ValueError(f"no Hopf crossing in kp [{lo}, {hi}] at kv = {kv}")
    while hi - lo > tol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if roots(props, mid, kv)["re"] < 0 else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass
class Measured:
    peak: float           # largest |lean| after the push [rad]
    rate: float           # late decay (<0) or growth (>0) rate [1/s], NaN where not measured
    frequency: float      # [Hz] of the late oscillation, NaN where none
    fell_at: float | None  # [s]


def measure(time, lean, onset, fell_at, window) -> Measured:
    """Peak; rate and frequency on `window` (t0, t1): a fit of A e^{sigma t} cos(w t + phi)
    where the lean oscillates there, else the slope of log|lean|."""
    from ..measures import fit_decay

    ok = np.isfinite(lean)
    after = ok & (time >= onset)
    peak = float(np.max(np.abs(lean[after])))
    rate = frequency = math.nan
    t0, t1 = window
    if fell_at is None or fell_at > t1:
        sel = ok & (time >= t0) & (time <= t1)
        try:
            fit = fit_decay(time, lean, t0, t1)
            rate, frequency = fit.sigma, fit.omega / (2 * math.pi)
        except ValueError:  # no oscillation in the window: a monotone decay or drift
            rate = float(np.polyfit(time[sel], np.log(np.abs(lean[sel])), 1)[0])
    return Measured(peak, rate, frequency, fell_at)


CASES = {
    # name: (kp as a function of kp_min and kp_hopf, kv, fit window after the onset [s], stop [s])
    "1.5 kp_min": (lambda kmin, khopf: 1.5 * kmin, 10.0, (4.0, 9.0), 10.0),
    "0.7 kp_min": (lambda kmin, khopf: 0.7 * kmin, 10.0, (1.0, 6.0), 30.0),
    "1.2 kp_Hopf": (lambda kmin, khopf: 1.2 * khopf, 10.0, (0.1, 1.3), 10.0),
}


def study(myoleg_fmu, ankle_fmu, h: float = 1e-3, push: Push = Push(), cases=CASES,
          angles=("joint", "lean")) -> dict:
    """For each case: kp, the predicted root, and the measured response of ReflexStance.fmu
    (MyoLeg's body) and of MyoLeg.fmu for each angle fed to the ankles."""
    props = mass_properties()
    kv0 = 10.0
    kp_min = roots(props, 50.0, kv0)["kp_min"]
    kp_hopf = hopf_gain(props, kv0, 2 * kp_min, 40 * kp_min)
    body = dict(mass=props.mass, l_com=props.l_com, inertia=props.inertia)
    results = {"props": props, "kp_min": kp_min, "kp_hopf": kp_hopf, "cases": {}}
    for name, (kp_of, kv, window, stop) in cases.items():
        kp = kp_of(kp_min, kp_hopf)
        gains = dict(kp=kp, kv=kv)
        window = (push.onset + window[0], push.onset + window[1])
        root = roots(props, kp, kv)
        ref = reference(push, stop, h, params={**body, **gains})
        runs = {"ReflexStance": (ref, measure(ref.time, ref["theta"], push.onset, ref.fell_at, window))}
        case = dict(kp=kp, kv=kv, root=root, runs=runs, window=window)
        for angle in angles:
            run = couple(myoleg_fmu, ankle_fmu, "myoleg", stop, h, push, ankle_params=gains, angle=angle, record=RECORD)
            runs[f"MyoLeg ({angle})"] = (run, measure(run.time, run["theta_lean"], push.onset, run.fell_at, window))
            if angle == "joint" and root["im"] == 0.0:  # quasi-static: the feet's stiffness means something
                case["k_foot"] = foot_stiffness(run, push.onset)
                case["k_series"] = series_stiffness(root["k_ankle"], props, case["k_foot"])
        results["cases"][name] = case
    return results


def foot_stiffness(run, onset: float) -> float:
    """[N.m/rad]: the feet's rotational stiffness on the floor, K in M_mus = -K (lean - joint
    angle): the ankle moment turns the feet back against the floor by M_mus / K, which the
    joint angle sees and the lean does not. Least squares over the run after `onset` while
    standing (|lean| < 0.05 rad), from a run fed the joint angle."""
    sel = (run.time >= onset) & np.isfinite(run["theta_lean"]) & (np.abs(run["theta_lean"]) < 0.05)
    rotation = run["theta_lean"][sel] - run["theta"][sel]
    return float(-np.sum(run["M_mus"][sel] * rotation) / np.sum(rotation * rotation))


def series_stiffness(k_ankle_net: float, props, k_foot: float) -> float:
    """Net static stiffness [N.m/rad] of the lean when the muscles (stiffness k_ankle_net +
    m g l, as the analysis reports it net of gravity) act through feet of rotational
    stiffness k_foot: 1 / (1 / k_muscles + 1 / k_foot) - m g l; negative: it falls."""
    mgl = props.mass * 9.81 * props.l_com
    k_muscles = k_ankle_net + mgl
    return 1.0 / (1.0 / k_muscles + 1.0 / k_foot) - mgl


def _fmt(x, spec):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def table(results) -> str:
    lines = ["| case | kp [1/m] | predicted root [1/s] | run | peak lean [deg] | rate [1/s] | frequency [Hz] | fell at [s] | centre of pressure [cm] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, case in results["cases"].items():
        r = case["root"]
        root = f"{r['re']:.3f}" + (f" ± {r['im']:.3f}j ({r['im'] / (2 * math.pi):.3f} Hz)" if r["im"] > 1e-9 else "")
        for i, (run_name, (run, m)) in enumerate(case["runs"].items()):
            head = f"| {name} | {case['kp']:.3f} | {root} |" if i == 0 else "| | | |"
            cop = "-"
            if "cop" in run.columns:
                # Until the feet leave the floor (then there is no pressure to centre).
                c = run["cop"][np.isfinite(run["cop"]) & (run["foot_lift"] < 1e-3)] * 100
                cop = f"{c.min():+.1f} .. {c.max():+.1f}"
            lines.append(f"{head} {run_name} | {_fmt(math.degrees(m.peak), '.4f')} | {_fmt(m.rate, '.3f')} | "
                         f"{_fmt(m.frequency, '.3f')} | {_fmt(m.fell_at, '.3f')} | {cop} |")
        if "k_foot" in case:
            lines.append(f"| | | | feet on the floor {case['k_foot']:.3g} N.m/rad: net static stiffness seen through them "
                         f"{case['k_series']:+.0f} N.m/rad (lean-fed: {r['k_ankle']:+.0f}) | | | | | |")
    return "\n".join(lines)


def figure(results, png) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = results["cases"]
    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 3.8))
    for ax, (name, case) in zip(np.atleast_1d(axes), cases.items()):
        for (run_name, (run, _)), style in zip(case["runs"].items(), ("k-", "C0--", "C1:")):
            lean = run["theta"] if run_name == "ReflexStance" else run["theta_lean"]
            ax.plot(run.time, np.degrees(lean), style, lw=1.4, label=run_name)
        ax.set_title(f"{name}: kp = {case['kp']:.2f} 1/m, kv = {case['kv']:g} s/m", fontsize=10)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("lean above the ankles [deg]")
        lim = 3 * max(math.degrees(c[1].peak) for c in case["runs"].values() if c[1].fell_at is None) \
            if any(c[1].fell_at is None for c in case["runs"].values()) else None
        if lim:
            ax.set_ylim(-lim, lim)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
