"""Scripted perturbation experiments on the stance model: on the native module where it is
installed (`pip install ./python`), else on ReflexStance.fmu through fmpy (`--backend`, `--fmu`).

    PYTHONPATH=python python -m reflexstance.experiments pulse --amplitude 10 --duration 0.1
    PYTHONPATH=python python -m reflexstance.experiments step --amplitude 2
    PYTHONPATH=python python -m reflexstance.experiments sine --frequencies 0.2,0.5,1,2
    PYTHONPATH=python python -m reflexstance.experiments prts --amplitude 0.005
    PYTHONPATH=python python -m reflexstance.experiments noise --rms 2e-4 --t-end 60
    PYTHONPATH=python python -m reflexstance.experiments gain-change --high-kp 1000

Every experiment is also a function (`pulse`, `step`, `sine`, `prts`, `noise`,
`gain_change`) that returns a summary dict (its run under "run"); `reflexstance.report`
writes <out>/<name>.csv and <name>.png (.svg with --format svg or FIGURE_FORMAT = "svg"),
nothing with out=None, and, unless quiet, prints the summary. This module only runs and measures. Units: SI (rad,
N.m, s); plots show degrees. Parameters not given are the model's defaults
(`reflexstance.runs.default`, from its variable table).

What each one compares with (never with the FMU's own earlier output):
- pulse / step: the fitted decay rate and frequency of the free response against the FMU's
  reported rightmost root lambda_re +- i lambda_im; the step's final lean against
  amplitude / K_ankle (the FMU's static stiffness);
- sine / prts: the measured theta / M_p against the analytic H(i w) of the linearised DDE of
  the independent Python model (reflexstance.linear);
- noise: the sway spectrum against |H_ta|^2 S_ta + |H_sol|^2 S_sol of the same model;
- gain-change: growth and decay rates of each phase against the root the FMU reports after
  each change of the tunable gain.

The model is linear only while the excitation swing stays below ~1/SC (the activation time
constant switches with tanh(SC (e - a)), SC = 1000): `measures.linear_sway_limit`. The
comparisons with linear theory use windows or amplitudes inside that range; bigger pushes
are fine for the experiments themselves, the summaries say when the range was left.
"""
from __future__ import annotations

import argparse
import inspect
import math
import sys
from typing import Mapping

import numpy as np

from . import linear, measures, report, signals
from .fmu import FmuError, Run, run
from .runs import default

DEG = report.DEG
# File type of the plots ("png" or "svg"); the command line sets it with --format.
FIGURE_FORMAT = "png"


def _params(params: Mapping[str, float] | None, kp, kv, tau) -> dict:
    p = dict(params or {})
    for name, value in (("kp", kp), ("kv", kv), ("tau", tau)):
        if value is not None:
            p[name] = float(value)
    return p


def _param(p: Mapping[str, float], name: str) -> float:
    """The parameter as the run used it: given, else the model's default (read only then: a
    sweep's Dask workers, which get this package's code but no repository, always give it)."""
    return p[name] if name in p else default(name)


def _model_params(p: Mapping[str, float]) -> dict:
    """The parameters the independent model knows (it has no theta_0, theta_fall, ...)."""
    known = linear.reference_model().DEFAULTS
    return {k: v for k, v in p.items() if k in known}


def _figure(out, name: str, plot: bool):
    """The plot's file in `out`, None when no plot is asked for (or no files: out None)."""
    return report.outdir(out) / f"{name}.{FIGURE_FORMAT}" if plot and out is not None else None


# ------------------------------------------------------------------ pushes

def push_input(amplitude: float, duration: float, onset: float):
    """The push of `pulse` (finite duration) and `step` (duration inf) as run's input."""
    return {"M_p": lambda t: signals.rectangle(t, amplitude, onset, duration)}


def _push(name: str, amplitude: float, duration: float, onset: float, t_end: float, h: float,
          params: dict, fmu, backend, out, settle_band: float, fit_window, quiet: bool, plot: bool) -> dict:
    res = run(t_end, h, inputs=push_input(amplitude, duration, onset), params=params, fmu=fmu, backend=backend,
              stop_on_fall=False)
    return push_summary(name, res, amplitude, duration, onset, t_end, h, params, out, settle_band, fit_window,
                        quiet, plot)


def push_summary(name: str, res: Run, amplitude: float, duration: float, onset: float, t_end: float, h: float,
                 params: dict, out, settle_band: float = 0.02, fit_window=None, quiet: bool = True,
                 plot: bool = False) -> dict:
    """The summary of a push experiment from its run (`pulse`, `step`; sweeps of runs made
    together by `simulate_many`); `out` None writes no files."""
    summary, fit = measure_push(name, res, amplitude, duration, onset, t_end, h, params, settle_band, fit_window)
    if out is not None:
        report.push(summary, res, fit, out, _figure(out, name, plot))
    report.print_summary(summary, quiet)
    summary["run"] = res
    return summary


def measure_push(name: str, res: Run, amplitude: float, duration: float, onset: float, t_end: float, h: float,
                 params: dict, settle_band: float = 0.02, fit_window=None) -> tuple[dict, measures.DecayFit | None]:
    """(summary, decay fit or None) of a push experiment's run: peak sway, settling time, the
    final lean of a step, and the decay rate and frequency fitted to the free response in
    the linear range next to the rightmost root the model reports."""
    t, theta = res.time, res["theta"]
    calc = res.calculated
    kp, kv, tau = _param(params, "kp"), _param(params, "kv"), _param(params, "tau")
    is_step = not math.isfinite(duration)
    push_end = onset if is_step else onset + duration
    final = amplitude / calc["K_ankle"] if is_step else 0.0
    summary = dict(experiment=name, amplitude_Nm=amplitude, duration_s=duration, onset_s=onset,
                   kp=kp, kv=kv, tau=tau, h=h,
                   lambda_re=calc["lambda_re"], lambda_im=calc["lambda_im"], K_ankle=calc["K_ankle"],
                   fell_at=res.fell_at if res.fell_at is not None else float("nan"))
    pk, t_pk = measures.peak(t, theta, after=onset)
    summary.update(peak_sway_rad=pk, peak_sway_deg=pk * DEG, peak_time_s=t_pk)
    band = settle_band * abs(pk - final) if not is_step else settle_band * abs(final)
    summary["settling_time_s"] = (measures.settling_time(t, theta, push_end, band, final)
                                  if res.fell_at is None else float("nan"))
    if is_step:
        tail = t >= t_end - 0.5
        summary.update(final_lean_rad=float(np.mean(theta[tail])), expected_final_lean_rad=final,
                       overshoot=pk / final - 1.0)
    limit = measures.linear_sway_limit(kp, kv, calc["lambda_im"] if math.isfinite(calc["lambda_im"]) else 0.0)
    summary["linear_sway_limit_rad"] = limit
    fit = None
    if res.fell_at is None and calc["lambda_re"] < 0 and calc["lambda_im"] > 0:
        if fit_window is None:
            start = push_end + 3 * tau
            big = np.nonzero((t >= start) & (np.abs(theta - final) > limit))[0]
            if len(big):
                start = t[big[-1]] + h
            summary["fit_in_linear_range"] = bool(t_end - start >= 3 * math.pi / calc["lambda_im"])
            if not summary["fit_in_linear_range"]:
                start = push_end + 0.5 * (t_end - push_end)
            fit_window = (start, t_end)
        try:
            fit = measures.fit_decay(t, theta, fit_window[0], fit_window[1], offset=is_step)
        except ValueError as e:
            summary["fit_error"] = str(e)
    if fit is not None:
        summary.update(
            fit_t_start=fit.t_start, fit_t_stop=fit.t_stop,
            sigma_envelope=fit.sigma_envelope, omega_crossings=fit.omega_crossings,
            sigma_fit=fit.sigma, omega_fit=fit.omega, fit_rms_residual=fit.rms_residual,
            sigma_rel_error=fit.sigma / calc["lambda_re"] - 1.0,
            omega_rel_error=fit.omega / calc["lambda_im"] - 1.0)
    return summary, fit


def pulse(amplitude: float = 10.0, duration: float = 0.1, onset: float = 1.0, t_end: float = 10.0,
          h: float = 1e-3, kp: float | None = None, kv: float | None = None, tau: float | None = None,
          params: Mapping[str, float] | None = None, fmu=None, backend=None, out="out/experiments",
          settle_band: float = 0.02, fit_window=None, quiet: bool = False, plot: bool = True,
          name: str = "pulse") -> dict:
    """A rectangular push of `amplitude` [N.m] for `duration` [s] from `onset` [s].

    Returns peak sway, settling time (|theta| within settle_band of the peak for good) and
    the decay rate / frequency fitted to the free response in the linear range, next to
    the FMU's reported rightmost root."""
    return _push(name, amplitude, duration, onset, t_end, h, _params(params, kp, kv, tau), fmu, backend, out,
                 settle_band, fit_window, quiet, plot)


def step(amplitude: float = 2.0, onset: float = 1.0, t_end: float = 10.0, h: float = 1e-3,
         kp: float | None = None, kv: float | None = None, tau: float | None = None,
         params: Mapping[str, float] | None = None, fmu=None, backend=None, out="out/experiments",
         settle_band: float = 0.02, fit_window=None, quiet: bool = False, plot: bool = True,
         name: str = "step") -> dict:
    """A constant push from `onset` on: the body leans to amplitude / K_ankle and the
    approach to that lean decays at the rightmost root."""
    return _push(name, amplitude, math.inf, onset, t_end, h, _params(params, kp, kv, tau), fmu, backend, out,
                 settle_band, fit_window, quiet, plot)


# ------------------------------------------------------------------ frequency response

def _compare_response(freqs, measured, params) -> tuple[np.ndarray, list[dict]]:
    model = linear.transfer_function(2 * np.pi * np.asarray(freqs), "M_p", **_model_params(params))
    rows = []
    for f, hm, ha in zip(freqs, measured, model):
        rows.append(dict(frequency_Hz=float(f), gain_measured=abs(hm), gain_model=abs(ha),
                         phase_measured_deg=math.degrees(np.angle(hm)), phase_model_deg=math.degrees(np.angle(ha)),
                         gain_rel_error=abs(hm) / abs(ha) - 1.0,
                         phase_error_deg=math.degrees(np.angle(hm / ha))))
    return model, rows


def _analytic_curve(rows: list[dict], params) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [Hz], H(i w)) of the linearised DDE, dense over the measured band, for the Bode plot."""
    f_meas = np.array([r["frequency_Hz"] for r in rows])
    dense = np.logspace(np.log10(min(f_meas) / 1.5), np.log10(max(f_meas) * 1.5), 300)
    return dense, linear.transfer_function(2 * np.pi * dense, "M_p", **_model_params(params))


def _response_summary(summary: dict, rows: list[dict]) -> None:
    summary["max_gain_rel_error"] = max(abs(r["gain_rel_error"]) for r in rows)
    summary["max_phase_error_deg"] = max(abs(r["phase_error_deg"]) for r in rows)
    summary["rows"] = rows


def sine(frequencies=(0.2, 0.5, 1.0, 2.0), amplitude: float = 0.005, periods: int = 3, settle: float = 8.0,
         h: float = 2e-3, kp=None, kv=None, tau=None, params=None, fmu=None, backend=None, out="out/experiments",
         quiet: bool = False, plot: bool = True, name: str = "sine") -> dict:
    """One run per frequency: amplitude sin(2 pi f t) on M_p, `settle` seconds (rounded up
    to whole periods) for the transient to die out, then `periods` periods analysed.
    Each period is rounded to a whole number of steps; the rows give the frequency used."""
    p = _params(params, kp, kv, tau)
    rows_runs, measured, used = [], [], []
    for f in frequencies:
        n_per = max(4, int(round(1.0 / (f * h))))
        period = n_per * h
        f_used = 1.0 / period
        n_settle = math.ceil(settle / period)
        t_end = (n_settle + periods) * period
        res = run(t_end, h, inputs={"M_p": lambda t: signals.sine(t, amplitude, f_used)}, params=p, fmu=fmu,
                  backend=backend)
        hm = measures.frequency_response(res.time, res["theta"], res["M_p"], 2 * np.pi * f_used,
                                         n_settle * period, period)[0]
        measured.append(hm)
        used.append(f_used)
        sel = res.time >= n_settle * period
        rows_runs.append((f_used, res.time[sel], res["M_p"][sel], res["theta"][sel]))
    _, rows = _compare_response(used, measured, p)
    summary = dict(experiment=name, amplitude_Nm=amplitude, kp=_param(p, "kp"), kv=_param(p, "kv"), h=h)
    summary["max_sway_rad"] = max(float(np.max(np.abs(r[3]))) for r in rows_runs)
    _response_summary(summary, rows)
    title = f"sinusoidal torque, {amplitude:g} N.m, kp={summary['kp']:g}, kv={summary['kv']:g}"
    if out is not None:
        report.sine(summary, rows_runs, out, _analytic_curve(rows, p) if plot else None, _figure(out, name, plot),
                    title)
    report.print_summary(summary, quiet)
    report.print_frequency_rows(summary["rows"], quiet)
    return summary


def prts(amplitude: float = 0.005, state_duration: float = 0.05, periods: int = 2, stages: int = 5,
         max_frequency: float = 4.0, h: float = 1e-3, kp=None, kv=None, tau=None, params=None, fmu=None, backend=None,
         out="out/experiments", quiet: bool = False, plot: bool = True, name: str = "prts") -> dict:
    """PRTS torque (3^stages - 1 states of `state_duration`), `periods` periods of which the
    first is the transient; H estimated at the odd harmonics of the period up to
    max_frequency (the even ones carry no power in an inverse-repeat sequence)."""
    p = _params(params, kp, kv, tau)
    n_states = 3 ** stages - 1
    period = n_states * state_duration
    t_end = periods * period
    res = run(t_end, h, inputs={"M_p": lambda t: signals.prts(t, amplitude, state_duration, stages)}, params=p, fmu=fmu,
                  backend=backend)
    harmonics = np.arange(1, int(max_frequency * period) + 1, 2)
    freqs = harmonics / period
    measured = measures.frequency_response(res.time, res["theta"], res["M_p"], 2 * np.pi * freqs,
                                           (periods - 1) * period, period)
    _, rows = _compare_response(freqs, measured, p)
    summary = dict(experiment=name, amplitude_Nm=amplitude, state_duration_s=state_duration, sequence_length=n_states,
                   period_s=period, harmonics=len(freqs), kp=_param(p, "kp"), kv=_param(p, "kv"), h=h,
                   max_sway_rad=float(np.max(np.abs(res["theta"]))))
    _response_summary(summary, rows)
    sel = res.time >= (periods - 1) * period
    title = f"PRTS torque ({n_states} states x {state_duration:g} s, {amplitude:g} N.m)"
    if out is not None:
        report.frequency_response(summary, res, rows, out, _analytic_curve(rows, p) if plot else None,
                                  _figure(out, name, plot), title,
                                  extra=(res.time[sel], res["M_p"][sel], res["theta"][sel]))
    report.print_summary(summary, quiet)
    summary["run"] = res
    return summary


# ------------------------------------------------------------------ quiet stance

def _linear_response(res: Run, inputs, model_params) -> np.ndarray:
    """theta of the linearised DDE driven by the run's held inputs, by FFT over the record:
    Theta(w) = sum_j H_j(i w) U_j(w) (1 - e^{-i w h}) / (i w h), the last factor being the
    zero-order hold. The FFT treats the record as periodic, so the first seconds (until the
    wrapped-around response of the end has decayed) are not meaningful: discard them."""
    h = res.h
    n = len(res.time) - 1
    w = 2 * np.pi * np.fft.rfftfreq(n, h)
    hold = np.ones(len(w), complex)
    hold[1:] = (1 - np.exp(-1j * w[1:] * h)) / (1j * w[1:] * h)
    spectrum = np.zeros(len(w), complex)
    for name in inputs:
        spectrum += linear.transfer_function(np.maximum(w, 1e-12), name, **model_params) * np.fft.rfft(res[name][:n]) * hold
    theta = np.fft.irfft(spectrum, n)
    # theta[m] is the response at t_m, as the run's row m; t_n closes the period (= t_0).
    return np.concatenate([theta, theta[:1]])


def noise(rms: float = 2e-4, cutoff: float = 2.0, t_end: float = 120.0, h: float = 5e-3, seed: int = 0,
          discard: float = 10.0, kp=None, kv=None, tau=None, params=None, fmu=None, backend=None, out="out/experiments",
          quiet: bool = False, plot: bool = True, name: str = "noise") -> dict:
    """Quiet stance: independent band-limited Gaussian noise (std `rms`, low-pass `cutoff`
    Hz) on du_ta and du_sol. Sway RMS, mean angular speed and the power spectrum of theta
    after `discard` seconds, next to the linear prediction: the same held input sequences
    through H_ta, H_sol of the independent model (`_linear_response`), compared sample by
    sample (rms_deviation_from_linear) and as spectra."""
    from scipy.signal import welch

    p = _params(params, kp, kv, tau)
    res = run(t_end, h, params=p, fmu=fmu, backend=backend, inputs={
        "du_ta": lambda t: signals.band_limited_noise(t, rms, cutoff, seed=seed),
        "du_sol": lambda t: signals.band_limited_noise(t, rms, cutoff, seed=seed + 1)})
    stats = measures.sway_statistics(res.time, res["theta"], res["omega"], t_from=discard)
    f, s_theta = stats["psd_frequency"], stats["psd"]
    sel = res.time >= discard
    nper = min(int(sel.sum()), int(round(20.0 / h)))
    theta_linear = _linear_response(res, ("du_ta", "du_sol"), _model_params(p))
    _, predicted = welch(theta_linear[sel] - theta_linear[sel].mean(), fs=1.0 / h, nperseg=nper)
    predicted_rms = float(np.std(theta_linear[sel]))
    deviation = float(np.std(res["theta"][sel] - theta_linear[sel]) / np.std(theta_linear[sel]))
    summary = dict(experiment=name, input_rms=rms, cutoff_Hz=cutoff, t_end=t_end, h=h, seed=seed,
                   kp=_param(p, "kp"), kv=_param(p, "kv"),
                   sway_rms_rad=stats["rms"], sway_rms_deg=stats["rms"] * DEG,
                   mean_speed_rad_s=stats["mean_speed"], mean_speed_deg_s=stats["mean_speed"] * DEG,
                   psd_peak_Hz=stats["peak_frequency"], predicted_rms_rad=predicted_rms,
                   rms_ratio_to_linear=stats["rms"] / predicted_rms,
                   rms_deviation_from_linear=deviation,
                   root_frequency_Hz=res.calculated["lambda_im"] / (2 * np.pi),
                   linear_sway_limit_rad=measures.linear_sway_limit(_param(p, "kp"), _param(p, "kv"),
                                                                    res.calculated["lambda_im"]))
    if out is not None:
        report.noise(summary, res, (f, s_theta, predicted), rms, cutoff, out, _figure(out, name, plot))
    report.print_summary(summary, quiet)
    summary.update(run=res, psd_frequency=f, psd=s_theta, psd_prediction=predicted, theta_linear=theta_linear)
    return summary


# ------------------------------------------------------------------ gain changes

def _envelope_rate(t, y, t0, t1, below: float | None = None, above: float = 0.0):
    """Slope of log|extrema| on [t0, t1] for extrema with above < |y| < below."""
    sel = (t >= t0) & (t <= t1)
    tt, yy = t[sel], y[sel]
    ext = [measures.parabolic_extremum(tt, yy, i) for i in measures.extrema(tt, yy)]
    ext = [(a, abs(b)) for a, b in ext if abs(b) > above and (below is None or abs(b) < below)]
    if len(ext) < 3:
        return float("nan"), len(ext)
    te, ye = np.array(ext).T
    return float(np.polyfit(te, np.log(ye), 1)[0]), len(ext)


def gain_change(low_kp: float = 50.0, high_kp: float = 200.0, raise_at: float = 1.0, lower_at: float = 7.0,
                t_end: float = 14.0, kick: float = 1e-3, kick_duration: float = 0.05, h: float = 1e-3,
                kv=None, tau=None, params=None, fmu=None, backend=None, out="out/experiments", quiet: bool = False,
                plot: bool = True, name: str = "gain-change") -> dict:
    """kp = low_kp, a tiny push at t = 0.5 s, kp raised to high_kp at raise_at (beyond the
    Hopf curve: clonus grows), lowered back at lower_at (it dies out). The growth rate of
    the small oscillation after the raise and the decay rate after the lowering are measured
    from the extrema envelope inside the linear range and compared with lambda_re the FMU
    reports after each change; the clonus amplitude and frequency are read off the last
    two seconds before the lowering. (At kv = 10 the Hopf curve crosses kp ~ 97; the
oscillation keeps growing with a lengthening period, and for high_kp >~ 1000 the body
falls, |theta| = theta_fall, which ends the run: `fell_at`.)"""
    p = _params(params, low_kp, kv, tau)
    res = run(t_end, h, params=p, fmu=fmu, backend=backend, stop_on_fall=False,
              inputs={"M_p": lambda t: signals.rectangle(t, kick, 0.5, kick_duration)},
              schedule=[(raise_at, {"kp": high_kp}), (lower_at, {"kp": low_kp})])
    t, theta = res.time, res["theta"]
    roots = {}
    for event in res.events:
        roots[event["time"]] = (event["calculated"]["lambda_re"], event["calculated"]["lambda_im"])
    nan2 = (float("nan"), float("nan"))  # a change the run did not reach (the body fell first)
    (re_high, im_high), (re_low, im_low) = roots.get(raise_at, nan2), roots.get(lower_at, nan2)
    kv_ = _param(p, "kv")
    lim_high = measures.linear_sway_limit(high_kp, kv_, im_high if np.isfinite(im_high) else 0.0)
    lim_low = measures.linear_sway_limit(low_kp, kv_, im_low if np.isfinite(im_low) else 0.0)
    growth, n_growth = _envelope_rate(t, theta, raise_at + 0.2, lower_at, below=lim_high, above=1e-12)
    decay, n_decay = _envelope_rate(t, theta, lower_at, t_end, below=lim_low, above=1e-12)
    last = (t >= lower_at - 2.0) & (t < lower_at)
    clonus_amplitude = float(np.nanmax(np.abs(theta[last])))
    z = theta[last] - np.mean(theta[last])
    crossings = np.nonzero(np.sign(z[:-1]) * np.sign(z[1:]) < 0)[0]
    clonus_hz = float(0.5 / np.mean(np.diff(t[last][crossings]))) if len(crossings) > 2 else float("nan")
    summary = dict(experiment=name, low_kp=low_kp, high_kp=high_kp, raise_at=raise_at, lower_at=lower_at, kv=kv_,
                   lambda_re_high=re_high, lambda_im_high=im_high, lambda_re_low=re_low, lambda_im_low=im_low,
                   growth_rate=growth, growth_extrema=n_growth, growth_rel_error=growth / re_high - 1.0,
                   decay_rate=decay, decay_extrema=n_decay, decay_rel_error=decay / re_low - 1.0,
                   clonus_amplitude_rad=clonus_amplitude, clonus_amplitude_deg=clonus_amplitude * DEG,
                   clonus_frequency_Hz=clonus_hz, hopf_frequency_Hz=im_high / (2 * np.pi),
                   final_sway_rad=float(np.max(np.abs(theta[t >= t_end - 0.5]))),
                   fell_at=res.fell_at if res.fell_at is not None else float("nan"))
    title = f"kp {low_kp:g} -> {high_kp:g} at {raise_at:g} s -> {low_kp:g} at {lower_at:g} s"
    if out is not None:
        report.gain_change(summary, res, roots, title, out, _figure(out, name, plot))
    report.print_summary(summary, quiet)
    summary["run"] = res
    return summary


# ------------------------------------------------------------------ command line

def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reflexstance.experiments", description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", default=None, help="run on this ReflexStance.fmu through fmpy (implies --backend fmu)")
    parser.add_argument("--backend", choices=("native", "fmu"), default=None,
                        help="native: the installed module reflexstance._native (the default where installed); "
                             "fmu: ReflexStance.fmu through fmpy (--fmu, else $REFLEXSTANCE_FMU or target/fmu)")
    parser.add_argument("--out", default="out/experiments", help="directory for the CSV and PNG files")
    parser.add_argument("--kp", type=float, default=None, help=f"length feedback gain [1/m] (model default {default('kp'):g})")
    parser.add_argument("--kv", type=float, default=None, help=f"velocity feedback gain [s/m] (model default {default('kv'):g})")
    parser.add_argument("--tau", type=float, default=None, help=f"reflex delay [s] (model default {default('tau'):g})")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="any other FMU parameter")
    parser.add_argument("--format", choices=("png", "svg"), default="png", help="plot file type")
    sub = parser.add_subparsers(dest="experiment", required=True)
    for name, (experiment, help, options) in COMMANDS.items():
        command = sub.add_parser(name, help=help)
        defaults = {arg: p.default for arg, p in inspect.signature(experiment).parameters.items()}
        for flag, kind, option_help in options:
            value = defaults[flag[2:].replace("-", "_")]
            command.add_argument(flag, type=kind, default=list(value) if isinstance(value, tuple) else value,
                                 help=option_help)
    args = parser.parse_args(argv)
    global FIGURE_FORMAT
    FIGURE_FORMAT = args.format
    params = {}
    for item in args.set:
        key, _, value = item.partition("=")
        params[key] = float(value)
    common = dict(fmu=args.fmu, backend=args.backend, out=args.out, params=params, kv=args.kv, tau=args.tau)
    try:
        _run_experiment(args, common)
    except (FmuError, ValueError) as error:
        # A refused parameter or a bad schedule is the user's input: its reason, not a traceback.
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(f"wrote {args.out}/")
    return 0


def _run_experiment(args, common: dict) -> None:
    experiment, _, options = COMMANDS[args.experiment]
    kwargs = {flag[2:].replace("-", "_"): getattr(args, flag[2:].replace("-", "_")) for flag, _, _ in options}
    if "kp" in inspect.signature(experiment).parameters:
        kwargs["kp"] = args.kp
    experiment(**kwargs, **common)


#: The command line's experiments: name -> (function, help, its options (flag, type, help));
#: each option's default is the function's own.
COMMANDS = {
    "pulse": (pulse, "pulse push on M_p", (("--amplitude", float, "[N.m]"), ("--duration", float, "[s]"),
                                           ("--onset", float, "[s]"), ("--t-end", float, None),
                                           ("--h", float, "communication step [s]"))),
    "step": (step, "step push on M_p", (("--amplitude", float, "[N.m]"), ("--onset", float, "[s]"),
                                        ("--t-end", float, None), ("--h", float, "communication step [s]"))),
    "sine": (sine, "sinusoidal torque, one run per frequency",
             (("--frequencies", _floats, "comma-separated [Hz]"), ("--amplitude", float, "[N.m]"),
              ("--periods", int, None), ("--settle", float, "transient to discard [s]"), ("--h", float, None))),
    "prts": (prts, "pseudo-random ternary sequence torque",
             (("--amplitude", float, "[N.m]"), ("--state-duration", float, "[s]"),
              ("--stages", int, "shift-register stages (length 3^n - 1)"), ("--periods", int, None),
              ("--max-frequency", float, "[Hz]"), ("--h", float, None))),
    "noise": (noise, "quiet stance: band-limited noise on du_ta, du_sol",
              (("--rms", float, None), ("--cutoff", float, "[Hz]"), ("--t-end", float, None), ("--seed", int, None),
               ("--h", float, None))),
    "gain-change": (gain_change, "raise kp mid-run to provoke clonus, then lower it",
                    (("--low-kp", float, None), ("--high-kp", float, None), ("--raise-at", float, None),
                     ("--lower-at", float, None), ("--t-end", float, None), ("--kick", float, "seed push [N.m]"),
                     ("--h", float, None))),
}


if __name__ == "__main__":
    sys.exit(main())
