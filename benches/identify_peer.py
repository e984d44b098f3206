"""reflexstance.identify against the fit a user would otherwise write: scipy.optimize on the
independent jitcdde model (tests/python/stance_jitcdde.py), same recording, same start.

    .venv-native/bin/python benches/identify_peer.py [--repeats 3]

Recording: 60 s at 100 Hz of the jitcdde model (kp = 60 1/m, kv = 12 s/m, tau = 0.09 s,
u = 0.1) under a PRTS of 80 states of 0.1 s (8 s period), 2 N.m (time domain) and 0.01 N.m
(frequency domain, inside the linear range), 20 dB white sensor noise. Both sides start
from kp = 50, kv = 10, tau = 0.08.
- time domain: ours = identify.fit(method="time") (native simulation with exact
  sensitivities, Levenberg-Marquardt); peer = scipy.optimize.least_squares (trf, 2-point
  finite differences) on jitcdde runs (its compiled module cached, u/kp/kv/tau as control
  parameters so nothing recompiles; rtol 1e-7, atol 1e-10).
- frequency domain: ours = FRF estimate plus identify's weighted fit (native H(i w));
  peer = scipy.optimize.least_squares on the same FRF estimate and weights, H(i w) from
  the independent model's symbolic linearisation (reflexstance.linear.transfer_function).
Prints wall and process CPU time (median of the repeats) and the estimates of both.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))

import identify_recordings as recordings  # noqa: E402
from reflexstance import identify, signals  # noqa: E402
from reflexstance import identify_frequency as freq  # noqa: E402

TRUTH = dict(u=0.1, kp=60.0, kv=12.0, tau=0.09)
START = dict(kp=50.0, kv=10.0, tau=0.08)
NAMES = ("kp", "kv", "tau")


def timed(f, repeats):
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        out = f()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return out, float(np.median(walls)), float(np.median(cpus)), (min(walls), max(walls))


def record(amplitude, seed):
    t = np.round(np.arange(0.0, 60.0 + 0.005, 0.01), 10)
    m_p = signals.prts(t, amplitude, 0.1, stages=4)
    states = recordings.record(TRUTH, t, m_p, atol=1e-10 if amplitude > 0.1 else 1e-15)
    rng = np.random.default_rng(seed)
    theta = states[:, 4] + 0.1 * np.std(states[:, 4]) * rng.standard_normal(len(t))
    return t, m_p, theta


def peer_time(t, m_p, theta):
    from scipy.optimize import least_squares

    def residual(x):
        p = dict(TRUTH)
        p.update(zip(NAMES, x))
        return recordings.record(p, t, m_p, rtol=1e-7, atol=1e-10)[:, 4] - theta

    sol = least_squares(residual, [START[n] for n in NAMES], x_scale=[START[n] for n in NAMES])
    return dict(zip(NAMES, sol.x)), sol.nfev + sol.njev * len(NAMES)


def peer_frequency(frf):
    from scipy.optimize import least_squares
    from reflexstance import linear

    sd = np.sqrt(frf.var / 2)

    def residual(x):
        p = dict(TRUTH)
        p.update(zip(NAMES, x))
        h = freq.sampled(lambda w: linear.transfer_function(w, **p), frf.omega, frf.dt)
        d = (frf.h - h) / sd
        return np.concatenate([d.real, d.imag])

    sol = least_squares(residual, [START[n] for n in NAMES], x_scale=[START[n] for n in NAMES])
    return dict(zip(NAMES, sol.x)), sol.nfev


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--peer-repeats", type=int, default=1)
    args = ap.parse_args()
    recordings._dde()  # compile (or load) the peer's module outside the timings

    t, m_p, theta = record(2.0, seed=1)
    rec = identify.Recording.from_arrays(t, m_p, theta)
    ours, w, c, span = timed(lambda: identify.fit(rec, fit=NAMES, fixed={"u": 0.1}, initial=START, baseline=False),
                             args.repeats)
    print(f"time domain, ours: wall {w:.3f} s [{span[0]:.3f}, {span[1]:.3f}], cpu {c:.3f} s, "
          f"{ours.iterations} iterations, {ours.details['simulations']} simulations, converged {ours.converged}: "
          + ", ".join(f"{n} = {ours.value(n):.6g} +- {ours.estimates[n]['stderr']:.2g}" for n in NAMES))
    (peer, evals), pw, pc, pspan = timed(lambda: peer_time(t, m_p, theta), args.peer_repeats)
    print(f"time domain, peer (scipy least_squares on jitcdde): wall {pw:.3f} s, cpu {pc:.3f} s, {evals} simulations: "
          + ", ".join(f"{n} = {peer[n]:.6g}" for n in NAMES))
    print(f"time domain: peer / ours wall {pw / w:.1f}, largest difference of estimates "
          f"{max(abs(peer[n] - ours.value(n)) / ours.estimates[n]['stderr'] for n in NAMES):.3f} stderr")

    t, m_p, theta = record(0.01, seed=2)
    n_per = freq.detect_period(m_p)
    skip = 3
    frf = freq.estimate_frf(t, m_p, theta, n_per, skip)

    def ours_frequency():
        f = freq.estimate_frf(t, m_p, theta, n_per, skip)
        return freq.fit_frequency(f, list(NAMES), START, {"u": 0.1}, {n: (0.0, 1e3) for n in NAMES}, 50)

    res, w, c, span = timed(ours_frequency, max(args.repeats, 5))
    ours_f = dict(zip(NAMES, res["values"]))
    stderr = np.sqrt(np.diag(res["cov"]))
    print(f"frequency domain, ours (FRF estimate + fit): wall {w * 1e3:.1f} ms [{span[0] * 1e3:.1f}, {span[1] * 1e3:.1f}], "
          f"cpu {c * 1e3:.1f} ms, {res['iterations']} iterations: "
          + ", ".join(f"{n} = {ours_f[n]:.6g} +- {s:.2g}" for n, s in zip(NAMES, stderr)))
    (peer_f, evals), pw, pc, _ = timed(lambda: peer_frequency(frf), args.peer_repeats)
    print(f"frequency domain, peer (scipy least_squares, symbolic linearisation): wall {pw * 1e3:.1f} ms, "
          f"cpu {pc * 1e3:.1f} ms, {evals} evaluations: " + ", ".join(f"{n} = {peer_f[n]:.6g}" for n in NAMES))
    print(f"frequency domain: peer / ours wall {pw / w:.1f}, largest difference of estimates "
          f"{max(abs(peer_f[n] - ours_f[n]) / s for n, s in zip(NAMES, stderr)):.3f} stderr")


if __name__ == "__main__":
    main()
