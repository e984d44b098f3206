"""ReflexStance (through the packed FMU's C API) side by side with jitcdde on the same
perturbed-stance experiment, at matched accuracy.

    cargo run --release -- pack && cargo build --release --example experiment
    /tmp/pyenv/bin/python benches/compare_jitcdde.py [--repeat 7] [--quick]

Experiment: start at the upright equilibrium (constant initial history), 60 s of a
pseudo-random ankle torque M_p, piecewise constant with a new value every 50 ms drawn
uniformly from [-5, 5] N.m (numpy default_rng(SEED)), theta recorded every 1 ms. Cases:
the paper's gains (kp=50, kv=10); the clonus region (kp=200, kv=20: an oscillation in
which the muscles switch off); kp=1000, kv=10 (unstable: run until the body falls,
|theta| >= 0.5 rad).

ReflexStance: crates/cli/examples/experiment.rs drives the FMU's C API at 1 ms communication steps
(fmi2SetReal M_p, fmi2DoStep, fmi2GetReal theta), timing fmi2SetupExperiment .. the last
call (unpacking and dlopen excluded). jitcdde: the independent model of
tests/python/stance_jitcdde.py; its adaptive steps land exactly on every torque switch
(where M_p changes and adjust_diff refreshes the derivative), outputs in between come
from its dense output (get_recent_state), as jitcdde.integrate does; only the integration
loop is timed, the C compilation is reported separately.

Accuracy: both sides are compared with a tight reference run (ReflexStance in-process at
rtol = 1e-11), itself checked against jitcdde at 1e-10 (printed). Each side runs a small
tolerance ladder once (all printed); ReflexStance's default tolerance (1e-5) is the
operating point, and jitcdde's is the tightest one of its ladder whose max |theta error|
is still at least ReflexStance's: jitcdde is never asked to be more accurate than we are,
so the ratio errs in its favour. A work-precision table also pairs every jitcdde ladder
point with our cheapest ladder point that is at least as accurate (thread CPU time), and the
pair at jitcdde's loosest point is timed in the same alternation. Then both sides run alternately --repeat times; medians, spread and ratio printed.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
import stance_jitcdde as model  # noqa: E402

SEED = 20261213
HOLD = 0.05  # [s] torque held this long
AMPLITUDE = 5.0  # [N.m]
T_END = 60.0  # [s]
DT = 1e-3  # [s] communication / output step
EXAMPLE = ROOT / "target" / "release" / "examples" / "experiment"
FMU = ROOT / "target" / "fmu" / "ReflexStance.fmu"

# name, kp, kv, jitcdde tolerance ladder (explicit jitcdde is slow in the stiff clonus
# cases: ~13 s per run at 1e-5..1e-7, so 1e-8 is left out there).
CASES = [
    ("reference kp=50 kv=10", 50.0, 10.0, [1e-5, 1e-6, 1e-7, 1e-8]),
    ("clonus kp=200 kv=20", 200.0, 20.0, [1e-5, 1e-6, 1e-7]),
    ("falls kp=1000 kv=10", 1000.0, 10.0, [1e-5, 1e-6, 1e-7]),
]
OURS_TOL = 1e-5  # the FMU's default (crates/sim/src/simulation.rs DEFAULT_RTOL)
# Dense near the operating point, so that "our cheapest run at least as accurate as
# jitcdde's" is not a whole factor of 3 more accurate than needed. Since the error weights
# follow each state's motion, a tolerance buys about 10x more accuracy than it
# did: the ladder starts a decade looser.
OURS_LADDER = [1e-4, 5e-5, 3e-5, 2e-5, 1.5e-5, 1.3e-5, 1.2e-5, 1e-5, 7e-6, 5e-6, 3e-6, 2e-6, 1e-6, 3e-7, 1e-7, 1e-8]
REF_TOL = 1e-11
THETA_FALL = 0.5  # [rad] the FMU's default theta_fall


def torque_values(t_end=T_END):
    rng = np.random.default_rng(SEED)
    return rng.uniform(-AMPLITUDE, AMPLITUDE, int(round(t_end / HOLD)))


def write_torque(path: Path, values) -> None:
    per_hold = int(round(HOLD / DT))
    np.savetxt(path, np.repeat(values, per_hold), fmt="%.17g")


def ours(torque_file: Path, kp, kv, tol, repeat=1, direct=False, out: Path | None = None):
    cmd = [str(EXAMPLE), "--torque", str(torque_file), "--kp", str(kp), "--kv", str(kv),
           "--tol", str(tol), "--repeat", str(repeat), "--fmu", str(FMU)]
    if direct:
        cmd.append("--direct")
    if out is not None:
        cmd += ["--out", str(out)]
    result = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    theta = np.loadtxt(out)[:, 1] if out is not None else None
    return result, theta


class Jit:
    """One compiled jitcdde model for a parameter set (compile time kept)."""

    def __init__(self, kp, kv):
        self.p = model.params(kp=kp, kv=kv)
        start = time.perf_counter()
        self.dde = model.build_dde(self.p)
        self.compile_s = time.perf_counter() - start
        self.eq = model.equilibrium(self.p)

    def run(self, values, tol):
        """theta every DT until T_END or the fall; returns (seconds, theta, fell_at, cpu_seconds)."""
        dde = self.dde
        n_out = int(round(len(values) * HOLD / DT))
        theta = np.empty(n_out + 1)
        theta[0] = self.eq.state[4]
        start, cpu_start = time.perf_counter(), time.thread_time()
        dde.constant_past(self.eq.state, time=0.0)
        dde.set_integration_parameters(atol=tol * 1e-3, rtol=tol, first_step=1e-4, min_step=1e-14,
                                       max_step=HOLD)
        next_out = 1
        fell_at = None
        per_hold = int(round(HOLD / DT))
        for k, m in enumerate(values):
            dde.set_parameters(float(m))
            dde.adjust_diff(shift_ratio=model.JUMP_WIDTH_ONSET if k == 0 else model.JUMP_RATIO_OFFSET)
            core = dde.DDE  # (re)created by the first adjust_diff after constant_past
            seg_end = (k + 1) * HOLD
            last_out = (k + 1) * per_hold
            while True:
                now = core.get_t()
                remaining = seg_end - now
                if remaining <= 1e-13 * max(1.0, seg_end):
                    break
                if dde.try_single_step(min(dde.dt, remaining)):
                    core.accept_step()
                    now = core.get_t()
                    while next_out <= last_out and next_out * DT <= now + 1e-13:
                        theta[next_out] = core.get_recent_state(min(next_out * DT, now))[4]
                        next_out += 1
                    core.forget(dde.max_delay)
                    if abs(core.get_current_state()[4]) >= THETA_FALL:
                        fell_at = now
                        break
            if fell_at is not None:
                break
        seconds, cpu_seconds = time.perf_counter() - start, time.thread_time() - cpu_start
        return seconds, theta[:next_out], fell_at, cpu_seconds


def error(theta, ref):
    n = min(len(theta), len(ref))
    d = np.abs(theta[:n] - ref[:n])
    return float(d.max()), float(np.sqrt(np.mean(d * d))), n


def stats(xs):
    xs = np.asarray(xs)
    return float(np.median(xs)), float(xs.min()), float(xs.max())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="10 s instead of 60 s, 3 repeats")
    ap.add_argument("--cases", default="0,1,2")
    args = ap.parse_args()
    t_end = 10.0 if args.quick else T_END
    repeat = 3 if args.quick else args.repeat
    if not EXAMPLE.is_file() or not FMU.is_file():
        sys.exit("run `cargo run --release -- pack && cargo build --release --example experiment` first")
    values = torque_values(t_end)
    work = Path(tempfile.mkdtemp(prefix="compare_jitcdde_"))
    torque_file = work / "torque.txt"
    write_torque(torque_file, values)
    print(f"experiment: {t_end:g} s, torque U[-{AMPLITUDE:g}, {AMPLITUDE:g}] N.m held {HOLD * 1e3:g} ms "
          f"(numpy default_rng({SEED})), theta every {DT * 1e3:g} ms; timings are medians of {repeat} "
          f"alternating runs [min, max] on a shared 2-core machine")
    summary = []
    for index in [int(i) for i in args.cases.split(",")]:
        name, kp, kv, jit_ladder = CASES[index]
        print(f"\n== {name}")
        ref_run, ref = ours(torque_file, kp, kv, REF_TOL, direct=True, out=work / "ref.txt")
        jit = Jit(kp, kv)
        print(f"jitcdde compile (not timed below): {jit.compile_s:.2f} s")
        # The reference itself, against the independent model at a tight tolerance.
        _, jit_ref, jit_ref_fell, _ = jit.run(values, 1e-10)
        e_max, e_rms, n = error(jit_ref, ref)
        print(f"reference (ours in-process, rtol {REF_TOL:g}; fell at {ref_run['fell_at']}) vs jitcdde 1e-10 "
              f"(fell at {jit_ref_fell}): max |dtheta| {e_max:.2e} rad, rms {e_rms:.2e} over {n * DT:g} s")
        # Ladder timings are thread CPU time (ours: median of 3 runs in one process;
        # jitcdde: one run): on a shared machine single wall times once ranked a tight
        # tolerance of ours cheaper than a loose one.
        ladder_ours = {}
        for tol in OURS_LADDER:
            r, th = ours(torque_file, kp, kv, tol, repeat=3, out=work / "ours.txt")
            ladder_ours[tol] = (error(th, ref)[0], r["median_cpu_s"])
            print(f"  ours    tol {tol:7.2g}: max err {ladder_ours[tol][0]:.2e} rad, {r['median_cpu_s'] * 1e3:8.1f} ms CPU")
        ladder_jit = {}
        for tol in jit_ladder:
            try:
                _, th, _, c = jit.run(values, tol)
            except ValueError as e:  # chspy refuses an anchor when a step gets tiny
                print(f"  jitcdde tol {tol:7.0e}: failed ({e})")
                continue
            ladder_jit[tol] = (error(th, ref)[0], c)
            print(f"  jitcdde tol {tol:7.0e}: max err {ladder_jit[tol][0]:.2e} rad, {c * 1e3:8.1f} ms CPU")
        # Work-precision: at every jitcdde ladder point, our cheapest run that is at least
        # as accurate (ladder runs, so rougher than the alternating medians below).
        print("  equal accuracy at each jitcdde tolerance (ours: cheapest ladder point with error <= jitcdde's; CPU):")
        equal_accuracy = {}
        for tol, (e_jit, s_jit) in ladder_jit.items():
            good = [(s_o, t_o, e_o) for t_o, (e_o, s_o) in ladder_ours.items() if e_o <= e_jit]
            if not good:
                print(f"    jitcdde {tol:7.0e} ({e_jit:.1e} rad, {s_jit * 1e3:7.1f} ms): no ladder point of ours that accurate")
                continue
            s_o, t_o, e_o = min(good)
            equal_accuracy[tol] = t_o
            print(f"    jitcdde {tol:7.0e} ({e_jit:.1e} rad, {s_jit * 1e3:7.1f} ms) vs ours {t_o:7.0e} "
                  f"({e_o:.1e} rad, {s_o * 1e3:6.1f} ms): {s_jit / s_o:5.1f}x")
        target = ladder_ours[OURS_TOL][0]
        no_better = [t for t in ladder_jit if ladder_jit[t][0] >= target]
        jit_tol = min(no_better) if no_better else max(ladder_jit)
        print(f"matched: ours tol {OURS_TOL:g} (max err {target:.2e}) vs jitcdde tol {jit_tol:g} "
              f"(max err {ladder_jit[jit_tol][0]:.2e})")
        # Each alternation: ours as the median of 3 runs in one process (warm, like jitcdde's
        # runs in this process), then one jitcdde run. Wall and thread CPU time of both:
        # on a machine shared with other builds, CPU time is the work, wall what the load
        # left of it.
        # Also, alternated the same way, ours at the tolerance that matches jitcdde's
        # loosest ladder point in accuracy (the work-precision pairing above).
        loosest = max(ladder_jit)
        ours_equal = equal_accuracy.get(loosest)
        t_ours, t_jit, c_ours, c_jit, c_equal = [], [], [], [], []
        for _ in range(repeat):
            r, _ = ours(torque_file, kp, kv, OURS_TOL, repeat=3)
            t_ours.append(r["median_s"])
            c_ours.append(r["median_cpu_s"])
            if ours_equal is not None and ours_equal != OURS_TOL:
                c_equal.append(ours(torque_file, kp, kv, ours_equal, repeat=3)[0]["median_cpu_s"])
            s, _, _, c = jit.run(values, jit_tol)
            t_jit.append(s)
            c_jit.append(c)
        mo, mj = stats(t_ours), stats(t_jit)
        co, cj = stats(c_ours), stats(c_jit)
        simulated = ref_run["simulated_s"] if ref_run["fell_at"] is None else ref_run["fell_at"]
        print(f"ReflexStance (C API, 1 ms steps): {mo[0] * 1e3:.1f} ms [{mo[1] * 1e3:.1f}, {mo[2] * 1e3:.1f}]"
              f" = {simulated / mo[0]:.0f}x real time")
        print(f"jitcdde:                          {mj[0] * 1e3:.1f} ms [{mj[1] * 1e3:.1f}, {mj[2] * 1e3:.1f}]")
        print(f"ratio jitcdde / ReflexStance: {mj[0] / mo[0]:.1f}x (wall)")
        print(f"thread CPU: ReflexStance {co[0] * 1e3:.1f} ms [{co[1] * 1e3:.1f}, {co[2] * 1e3:.1f}], "
              f"jitcdde {cj[0] * 1e3:.1f} ms [{cj[1] * 1e3:.1f}, {cj[2] * 1e3:.1f}]: ratio {cj[0] / co[0]:.1f}x (CPU)")
        if c_equal and jit_tol == loosest:
            ce = stats(c_equal)
            print(f"equal accuracy: ours tol {ours_equal:g} (max err {ladder_ours[ours_equal][0]:.2e}) "
                  f"{ce[0] * 1e3:.1f} ms CPU [{ce[1] * 1e3:.1f}, {ce[2] * 1e3:.1f}] vs jitcdde tol {jit_tol:g} "
                  f"(max err {ladder_jit[jit_tol][0]:.2e}): ratio {cj[0] / ce[0]:.1f}x (CPU)")
        summary.append((name, mo[0], mj[0], target, ladder_jit[jit_tol][0], jit_tol, co[0], cj[0]))
    print("\nsummary (medians, matched max |theta error|; wall, then thread CPU):")
    for name, o, j, eo, ej, jt, co, cj in summary:
        print(f"  {name:24s} ours {o * 1e3:7.1f} ms (err {eo:.1e})  jitcdde {j * 1e3:8.1f} ms (tol {jt:g}, err {ej:.1e})"
              f"  ratio {j / o:5.1f}x | CPU ours {co * 1e3:6.1f} ms, jitcdde {cj * 1e3:7.1f} ms: {cj / co:5.1f}x")


if __name__ == "__main__":
    main()
