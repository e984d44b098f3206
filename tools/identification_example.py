"""The worked example of docs/identification.md, and the figures and tables it shows.

    .venv-native/bin/python tools/identification_example.py [--out out/identification]

1. A recording made by the independent jitcdde model (tests/python/stance_jitcdde.py) at
   u = 0.1, kp = 60 1/m, kv = 12 s/m, kf = 0, tau = 0.09 s: a PRTS of 80 states of 0.1 s,
   2 N.m, 60 s at 100 Hz, 20 dB sensor noise on theta, EMG envelopes (activations with 10 %
   noise) -> out/.../recording.csv; fitted with the command line (time domain, u, kp, kv,
   tau) -> fit_time.json, fit_time.png.
2. The same model and perturbation at 0.01 N.m (inside the linear range) -> fitted in the
   frequency domain with the independent-channel baseline -> fit_frequency.json/.png.
3. Closed-loop bias under motor noise: 20 replicates per motor-noise level, both methods,
   mean error and coverage (identify_calibration.py, native recordings) -> bias.json; and
   at 2 N.m (outside the linear range), the time domain -> bias_large.json.
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))

import identify_calibration as calibration  # noqa: E402
import identify_recordings as recordings  # noqa: E402
from reflexstance import identify, signals  # noqa: E402

TRUTH = dict(u=0.1, kp=60.0, kv=12.0, kf=0.0, tau=0.09)


def write_csv(path, columns):
    names = list(columns)
    np.savetxt(path, np.column_stack([columns[n] for n in names]), delimiter=",", header=",".join(names),
               comments="", fmt="%.10g")


def cli(*args):
    run = subprocess.run([sys.executable, "-m", "reflexstance.identify", *map(str, args)], capture_output=True, text=True)
    print(" ".join(["python -m reflexstance.identify", *map(str, args)]))
    print(run.stdout.strip() or run.stderr.strip())


def bias_table(levels, count, amplitude=calibration.AMPLITUDE, seed=500, methods=("time", "frequency")):
    rows = []
    for motor in levels:
        t, m_p, thetas, clean = calibration.replicates(count, motor_rms=motor, seed=seed, amplitude=amplitude)
        ratio = float(np.std(thetas[0] - clean) / np.std(clean))
        for method in methods:
            err = {n: [] for n in ("kp", "kv", "tau")}
            hit = {n: 0 for n in err}
            for theta in thetas:
                r = identify.fit(identify.Recording.from_arrays(t, m_p, theta), fit=list(err), fixed={"u": 0.1},
                                 method=method, initial={n: calibration.TRUTH[n] for n in err}, baseline=False)
                for n in err:
                    e = r.estimates[n]
                    err[n].append((e["value"] - calibration.TRUTH[n]) / calibration.TRUTH[n])
                    hit[n] += e["ci95"][0] <= calibration.TRUTH[n] <= e["ci95"][1]
            rows.append((motor, ratio, method, {n: (float(np.mean(v)), float(np.std(v)) / np.sqrt(count), hit[n] / count)
                                                for n, v in err.items()}))
            print(rows[-1])
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "out" / "identification"))
    ap.add_argument("--replicates", type=int, default=20)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2026)
    t = np.round(np.arange(0.0, 60.0 + 0.005, 0.01), 10)

    m_p = signals.prts(t, 2.0, 0.1, stages=4)
    x = recordings.record(TRUTH, t, m_p)
    noisy = lambda v: v + 0.1 * np.std(v) * rng.standard_normal(len(v))  # noqa: E731
    write_csv(out / "recording.csv", {"time": t, "M_p": m_p, "theta": noisy(x[:, 4]), "a_ta": noisy(x[:, 0]),
                                      "a_sol": noisy(x[:, 1])})
    cli(out / "recording.csv", "--fit", "u,kp,kv,tau", "--fixed", "kf=0", "--json", out / "fit_time.json",
        "--plot", out / "fit_time.png")
    cli(out / "recording.csv", "--fit", "u,kp,kv,tau", "--fixed", "kf=0", "--no-emg", "--json",
        out / "fit_time_no_emg.json")

    small = signals.prts(t, 0.01, 0.1, stages=4)
    x = recordings.record(TRUTH, t, small, atol=1e-15)
    write_csv(out / "recording_linear.csv", {"time": t, "M_p": small, "theta": noisy(x[:, 4])})
    cli(out / "recording_linear.csv", "--fit", "kp,kv,tau", "--fixed", "u=0.1,kf=0", "--method", "frequency",
        "--json", out / "fit_frequency.json", "--plot", out / "fit_frequency.png")
    # The same FRF at 2 N.m: far outside the linear range.
    cli(out / "recording.csv", "--fit", "kp,kv,tau", "--fixed", "u=0.1,kf=0", "--method", "frequency",
        "--json", out / "fit_frequency_large.json")

    rows = bias_table([calibration.MOTOR_RMS, 4e-6, 1.2e-5], args.replicates)
    (out / "bias.json").write_text(json.dumps(rows, indent=1))
    # Outside the linear range (2 N.m): the time domain only.
    rows = bias_table([0.0, 8e-4], args.replicates, amplitude=2.0, seed=900, methods=("time",))
    (out / "bias_large.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
