"""Frequency-domain identification from a periodic perturbation (PRTS, multisine).

FRF estimate. The first periods are dropped (the transient: as many as the slowest
mode of the model needs to decay by e^-8, `transient_periods`); over each later whole period p the
Fourier coefficients at the harmonics w_k = 2 pi k / T give H_p(w_k) = Theta_p / U_p, with
U the exact coefficient of the held input (reflexstance.measures) and Theta that of the
theta samples. The estimate is the mean over the P periods. Its variance comes from the
whole record's DFT at the P - 1 bins nearest each excited harmonic, where no input is
(noise only: Pintelon and Schoukens' nonparametric noise estimate), divided by |U|^2;
sensor and motor noise are not periodic, so they average out of the mean, and since M_p is
applied from outside the loop the noise is uncorrelated with it (no closed-loop bias in
theta / M_p). (The spread of the per-period H_p, kept as `var_periods`, overstates the
variance 2-4 times under motor noise: tests/python/test_identify_calibration.py.) Only excited harmonics
(|U| above 1 % of the largest; a PRTS excites the odd ones) are used.

Model fit. The linearised stance DDE about the upright equilibrium (native core:
x' = A0 x + A1 x(t - tau) + b M_p), H(i w) = e_theta^T (i w I - A0 - A1 e^{-i w tau})^{-1} b,
is fitted to the estimate on the excited harmonics, each residual (real and imaginary
part) divided by its standard deviation sqrt(var / 2): weighted least squares by
Levenberg-Marquardt with central-difference derivatives (each H costs microseconds).
Covariance (J^T J)^{-1} in those units, times (P - 1)/(P - 2) for the variances being
estimated from P periods (`_small_sample`); it assumes the periods' deviations independent
and Gaussian, and the model linear over the stimulus' sway.

The linearisation holds only where the activation switch tanh(SC (e - a)) stays in its
linear range (`measures.linear_sway_limit`): beyond it the record's harmonics mix and the
fit returns the describing function, not the model's parameters (docs/identification.md).

Baseline: Peterka's independent-channel model (Peterka 2002), an inverted pendulum of
inertia J and gravity stiffness m g h under the corrective torque
T_c = (K_p + K_d s) e^{-s tau} theta (tau_f s + 1) / (tau_f s + 1 - K_t),
i.e. proportional-derivative feedback with a delay and positive torque feedback of gain
K_t through a low-pass of time constant tau_f (fixed at 10 s), gains relative to m g h:
H_IC(s) = 1 / (J s^2 - m g h + T_c / theta), fitted to the same estimate with the same
weights.
"""
from __future__ import annotations

import numpy as np

from . import _native
from .identify_time import levenberg_marquardt

EXCITED_FRACTION = 1e-2
#: Highest frequency fitted [Hz]: sway FRFs carry little above it (the body's inertia filters
#: the perturbation by ~1/f^2), and posture labs report them up to a few Hz.
MAX_FREQUENCY = 5.0
TORQUE_FEEDBACK_TIME_CONSTANT = 10.0  # [s] tau_f of the independent-channel baseline


def detect_period(m_p: np.ndarray) -> int | None:
    """Smallest lag (samples) over which M_p repeats exactly after its first quarter, or None."""
    n = len(m_p)
    x = m_p[n // 4:]
    scale = max(float(np.max(np.abs(x))), 1e-300)
    for lag in range(2, len(x) // 2 + 1):
        if np.max(np.abs(x[lag:] - x[:-lag])) <= 1e-9 * scale:
            return lag
    return None


def transient_periods(decay_rate: float, period: float) -> int:
    """Whole periods for a mode decaying at `decay_rate` [1/s] to fall by e^-8 (at least 1)."""
    if not decay_rate > 0:
        return 1
    return max(1, int(np.ceil(8.0 / (decay_rate * period))))


class FRF:
    """The estimated frequency response theta / M_p at the excited harmonics."""

    def __init__(self, omega, h, var, periods, period, dt):
        self.omega, self.h, self.var, self.periods, self.period, self.dt = omega, h, var, periods, period, dt


def estimate_frf(time: np.ndarray, m_p: np.ndarray, theta: np.ndarray, period_samples: int, skip: int = 1,
                 max_frequency: float = MAX_FREQUENCY) -> FRF:
    """The FRF over the whole periods after the first `skip` (the transient), at the excited
    harmonics up to `max_frequency` [Hz]."""
    h = float(time[1] - time[0])
    if np.max(np.abs(np.diff(time) - h)) > 1e-6 * h:
        raise ValueError("frequency method: the samples are not equally spaced")
    n_per = period_samples
    periods = len(time) // n_per - skip
    if periods < 2:
        raise ValueError(f"frequency method: the record holds {len(time) * h:.3g} s, {len(time) // n_per} periods "
                         f"of {n_per * h:.3g} s; need {skip} for the transient to decay plus at least 2 more")
    k = np.arange(1, min(n_per // 2, int(max_frequency * n_per * h) + 1))
    omega = 2 * np.pi * k / (n_per * h)
    starts = np.arange(n_per) * h
    hold = (1.0 - np.exp(-1j * omega * h)) / (1j * omega)
    basis = np.exp(-1j * np.outer(starts, omega))  # [n_per, K]
    hs, us = [], []
    for p in range(skip, skip + periods):
        sl = slice(p * n_per, (p + 1) * n_per)
        u_k = 2.0 / (n_per * h) * (m_p[sl] @ basis) * hold
        th_k = 2.0 / (n_per * h) * h * (theta[sl] @ basis)
        hs.append(th_k / np.where(u_k == 0, np.nan, u_k))
        us.append(u_k)
    u_abs = np.abs(us[0])
    excited = (u_abs > EXCITED_FRACTION * u_abs.max()) & (omega <= 2 * np.pi * max_frequency)
    hs = np.array(hs)[:, excited]
    mean = hs.mean(axis=0)
    # The noise in theta at the excited harmonics, from the whole record's DFT at the bins
    # within half a harmonic spacing (narrow: the noise spectrum has a resonance) (no input there: noise only). The spread of the per-period estimates
    # would overstate it where the noise spectrum has a resonance narrower than 1/T (the
    # periods' DFTs leak it with alternating sign, so the mean varies less than they do).
    segment = theta[skip * n_per:(skip + periods) * n_per]
    full = 2.0 / (periods * n_per * h) * h * np.fft.rfft(segment)
    noise_bins = np.zeros(len(full), bool)
    noise_bins[1:] = np.arange(1, len(full)) % periods != 0
    idx = np.nonzero(noise_bins)[0]
    var = np.empty(int(excited.sum()))
    for i, kk in enumerate(k[excited]):
        centre = kk * periods
        near = idx[np.abs(idx - centre) <= periods // 2]
        # Scaled to a mean over P periods: the whole-record coefficient is that mean.
        var[i] = np.mean(np.abs(full[near]) ** 2)
    var /= np.abs(np.array(us)[0, excited]) ** 2
    out = FRF(omega[excited], mean, var, periods, n_per * h, h)
    out.var_periods = np.sum(np.abs(hs - mean) ** 2, axis=0) / (periods * (periods - 1))
    out.noise_bins = 2 * (periods // 2)
    return out


def estimate_frf_welch(time: np.ndarray, m_p: np.ndarray, theta: np.ndarray, segment: float = 10.0,
                       max_frequency: float = MAX_FREQUENCY) -> FRF | None:
    """The FRF of a record whose stimulus is not periodic (noise), from Welch's cross- and
    auto-spectra, H = S_theta,M / S_M,M, at the frequencies where the coherence exceeds 0.5,
    with the variance |H|^2 (1 - gamma^2) / (2 n gamma^2) over n segments (Bendat and
    Piersol). Coarser than the periodic estimate (leakage, bias of the spectra): the time
    domain takes its fit as start values only. None where no frequency is coherent."""
    from scipy.signal import coherence, csd, welch

    h = float(time[1] - time[0])
    nper = min(len(time), int(round(segment / h)))
    f, s_mm = welch(m_p, fs=1 / h, nperseg=nper)
    _, s_tm = csd(m_p, theta, fs=1 / h, nperseg=nper)
    _, coh = coherence(m_p, theta, fs=1 / h, nperseg=nper)
    segments = max(1, 2 * len(time) // nper - 1)
    keep = (f > 0) & (f <= max_frequency) & (coh > 0.5) & (s_mm > 0)
    if keep.sum() < 4:
        return None
    hh = s_tm[keep] / s_mm[keep]
    var = np.abs(hh) ** 2 * (1 - coh[keep]) / (2 * segments * coh[keep])
    out = FRF(2 * np.pi * f[keep], hh, np.maximum(var, (1e-6 * np.abs(hh)) ** 2), segments, nper * h, None)
    out.noise_bins = segments
    return out


ALIASES = 3  # images m = -ALIASES..ALIASES of the sampled response (`sampled`)


def sampled(response, omega: np.ndarray, h: float | None) -> np.ndarray:
    """What the FRF estimate measures of a continuous response H: theta is sampled every h,
    the input held over each sample, so the DFT ratio at w is
    sum_m H(i (w + m w_s)) w / (w + m w_s), w_s = 2 pi / h (the hold's spectrum repeats
    with the input samples' and falls off as 1 / (w + m w_s); H(-i w) = conj H(i w)).
    The images shift the estimate by ~(w / w_s)^3 relative: 1e-4 at 5 Hz sampled at 100 Hz."""
    if h is None:
        return response(omega)
    ws = 2 * np.pi / h
    m = np.arange(-ALIASES, ALIASES + 1)
    w = omega[None, :] + m[:, None] * ws  # [2M+1, K]
    flat = w.ravel()
    values = response(np.abs(flat))
    values = np.where(flat < 0, np.conj(values), values).reshape(w.shape)
    return np.sum(values * (omega[None, :] / w), axis=0)


def stance_response(values: dict, omega: np.ndarray, h: float | None = None) -> np.ndarray:
    """H(i w) of the linearised stance model at the parameters `values` (native core); with
    the sample interval h, as the FRF estimate of a sampled record sees it (`sampled`)."""
    start = list(values.items())

    def continuous(w):
        re, im = _native.moment_response(start, np.asarray(w, float).tolist())
        return np.array(re) + 1j * np.array(im)

    return sampled(continuous, omega, h)


def independent_channel_response(q: dict, omega: np.ndarray, inertia: float, mgh: float,
                                 h: float | None = None) -> np.ndarray:
    tf = TORQUE_FEEDBACK_TIME_CONSTANT

    def continuous(w):
        s = 1j * w
        corrective = (q["Kp"] + q["Kd"] * s) * mgh * np.exp(-s * q["tau"]) * (tf * s + 1) / (tf * s + 1 - q["Kt"])
        return 1.0 / (inertia * s * s - mgh + corrective)

    return sampled(continuous, omega, h)


def _weighted_fit(response, names, x0, lower, upper, frf: FRF, max_iterations):
    sd = np.sqrt(np.maximum(frf.var, (1e-12 * np.abs(frf.h)) ** 2) / 2.0)
    x0 = np.asarray(x0, float)
    scale = np.maximum(np.abs(x0), 1e-3)

    def residual(z):
        d = (frf.h - response(z * scale)) / sd
        return np.concatenate([d.real, d.imag])

    def rj(z):
        r = residual(z)
        jac = np.empty((len(r), len(z)))
        for i in range(len(z)):
            step = 1e-6 * max(abs(z[i]), 1e-3)
            zp, zm = z.copy(), z.copy()
            zp[i] += step
            zm[i] -= step
            jac[:, i] = (residual(zp) - residual(zm)) / (2 * step)
        if not np.all(np.isfinite(r)) or not np.all(np.isfinite(jac)):
            raise ValueError("the model response is not finite here")
        return r, jac

    z, r, jac, iterations, converged, reason = levenberg_marquardt(rj, x0 / scale, lower / scale, upper / scale,
                                                                   max_iterations, xtol=1e-12)
    out = dict(iterations=iterations, converged=converged, reason=reason)
    if r is None:
        return out
    values = z * scale
    jw = jac / scale[None, :]
    jtj = jw.T @ jw
    try:
        cov = np.linalg.inv(jtj)
    except np.linalg.LinAlgError:
        cov = np.linalg.pinv(jtj)
    fitted = response(values)
    vaf = 100.0 * (1.0 - np.sum(np.abs(frf.h - fitted) ** 2) / np.sum(np.abs(frf.h) ** 2))
    dof = max(len(r) - len(names), 1)
    out.update(values=values, cov=cov, fisher_relative=(jw * values[None, :]).T @ (jw * values[None, :]),
               frf_fitted=fitted, vaf=float(vaf), chi2_per_dof=float(r @ r / dof))
    return out


def _small_sample(res: dict, frf: FRF) -> dict:
    """Scales the covariance by M/(M - 1): each frequency's variance is the mean of M noise
    bins (2 M degrees of freedom, real and imaginary part), and weights 1/var-hat are on
    average M/(M - 1) times the true ones (inverse chi-square mean)."""
    m = frf.noise_bins
    if "cov" in res and m > 1:
        res["cov"] = res["cov"] * m / (m - 1)
    return res


def fit_frequency(frf: FRF, names, start: dict, fixed: dict, bounds: dict, max_iterations: int) -> dict:
    def response(x):
        p = dict(fixed)
        p.update(zip(names, map(float, x)))
        return stance_response(p, frf.omega, frf.dt)

    lower = np.array([bounds[n][0] for n in names], float)
    upper = np.array([bounds[n][1] for n in names], float)
    x0 = np.array([start[n] for n in names], float)
    if "tau" in names:
        # The delay makes the cost multimodal in phase: start from the best of a grid.
        i = names.index("tau")
        best = None
        for tau in np.linspace(max(lower[i], 0.02), min(upper[i], 0.3), 15):
            x = x0.copy()
            x[i] = tau
            try:
                d = (frf.h - response(x)) / np.sqrt(np.maximum(frf.var, 1e-300))
                cost = float(np.sum(np.abs(d) ** 2))
            except (ValueError, np.linalg.LinAlgError):
                continue
            if np.isfinite(cost) and (best is None or cost < best[0]):
                best = (cost, x)
        if best is not None:
            x0 = best[1]
    return _small_sample(_weighted_fit(response, names, x0, lower, upper, frf, max_iterations), frf)


def fit_independent_channel(frf: FRF, inertia: float, mgh: float, max_iterations: int = 100) -> dict:
    names = ["Kp", "Kd", "tau", "Kt"]
    lower = np.array([0.0, 0.0, 0.0, -5.0])
    upper = np.array([20.0, 10.0, 0.5, 0.99])

    def response(x):
        return independent_channel_response(dict(zip(names, x)), frf.omega, inertia, mgh, frf.dt)

    best = None
    for tau in (0.05, 0.1, 0.15, 0.2):
        for kp in (1.2, 2.0):
            res = _weighted_fit(response, names, [kp, 0.3, tau, 0.1], lower, upper, frf, max_iterations)
            if "values" in res and (best is None or res["chi2_per_dof"] < best["chi2_per_dof"]):
                best = res
    if best is None:
        return dict(converged=False, reason="the independent-channel model did not fit from any start")
    best["names"] = names
    return _small_sample(best, frf)
