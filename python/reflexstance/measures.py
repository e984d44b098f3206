"""Measures taken from a run: peak sway, settling time, free-response decay and frequency,
frequency response from periodic perturbations, sway statistics and spectra.

Free response (after a push): the rightmost characteristic root lambda = sigma +- i w of
the linearised DDE dominates late in the response, theta ~ A e^{sigma t} cos(w t + phi).
Two estimates: (1) zero crossings (w = pi / mean half period) and the log envelope of the
extrema (sigma = slope of log|theta_peak| against t); (2) a least-squares fit of
A e^{sigma t} cos(w t + phi) + c started from (1). The fit is only meaningful where the
model is linear: the activation time constant switches between tau_ac and tau_da with
tanh(SC (e - a)), SC = 1000, so the excitation swing kp r |theta| + kv r |omega| must stay
well below 1/SC (`linear_sway_limit`).

Frequency response: for a periodic input held constant over each communication step of h,
the Fourier coefficient at w over whole periods is exact:
    U(w) = (2/T) sum_k u_k int_{t_k}^{t_k + h} e^{-i w t} dt = (2/T) sum_k u_k e^{-i w t_k} (1 - e^{-i w h}) / (i w)
and the output's, from samples of the smooth theta over whole periods (trapezoid = DFT),
Theta(w) = (2/T) h sum_k theta_k e^{-i w t_k}. In the periodic steady state of the linear
system Theta(w) = H(i w) U(w) with no correction for the hold.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def peak(time: np.ndarray, y: np.ndarray, after: float = 0.0) -> tuple[float, float]:
    """(signed value, time) of the largest |y| at t >= after."""
    sel = np.nonzero((time >= after) & np.isfinite(y))[0]  # a run that ended early has NaN rows
    i = sel[np.argmax(np.abs(y[sel]))]
    return float(y[i]), float(time[i])


def settling_time(time: np.ndarray, y: np.ndarray, onset: float, band: float, final: float = 0.0) -> float:
    """Time after `onset` from which |y - final| stays within `band` (nan if it never does)."""
    outside = np.nonzero((time >= onset) & (np.abs(y - final) > band))[0]
    if len(outside) == 0:
        return 0.0
    if outside[-1] + 1 >= len(time):
        return float("nan")
    return float(time[outside[-1] + 1] - onset)


def linear_sway_limit(kp: float, kv: float, omega: float, r: float = 0.04, sc: float = 1000.0,
                      fraction: float = 0.1) -> float:
    """|theta| [rad] below which the excitation swing r (kp + kv |lambda|) |theta| stays under
    `fraction` / SC, i.e. the tanh activation switch is in its linear range."""
    return fraction / (sc * r * (kp + kv * abs(omega)))


def extrema(time: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the local extrema of |y| (one per half period of an oscillation)."""
    a = np.abs(y)
    return np.nonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:]))[0] + 1


def parabolic_extremum(time, y, i):
    """Time and value of the vertex of the parabola through y[i-1], y[i], y[i+1]."""
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    denom = y0 - 2 * y1 + y2
    d = 0.5 * (y0 - y2) / denom if denom != 0 else 0.0
    h = time[i + 1] - time[i]
    return time[i] + d * h, y1 - 0.25 * (y0 - y2) * d


@dataclass
class DecayFit:
    sigma_envelope: float  # [1/s] from the log envelope of the extrema
    omega_crossings: float  # [rad/s] from the zero crossings
    sigma: float  # [1/s] least-squares damped sinusoid
    omega: float  # [rad/s]
    amplitude: float
    t_start: float
    t_stop: float
    rms_residual: float  # relative to the largest |y| in the window


def fit_decay(time: np.ndarray, y: np.ndarray, t_start: float, t_stop: float, offset: bool = False) -> DecayFit:
    """Decay rate and frequency of the free oscillation on [t_start, t_stop].
    offset=True also fits a constant (a step response settling to a new lean)."""
    from scipy.optimize import least_squares

    sel = (time >= t_start) & (time <= t_stop)
    tt, yy = time[sel], y[sel]
    if len(tt) < 20:
        raise ValueError(f"fit window [{t_start}, {t_stop}] holds only {len(tt)} samples")
    c0 = float(yy[-1]) if offset else 0.0
    z = yy - c0
    s = np.sign(z)
    idx = np.nonzero(s[:-1] * s[1:] < 0)[0]
    crossings = tt[idx] - z[idx] * (tt[idx + 1] - tt[idx]) / (z[idx + 1] - z[idx])
    if len(crossings) < 3:
        raise ValueError(f"fewer than 3 zero crossings on [{t_start}, {t_stop}]: no oscillation to fit")
    omega0 = math.pi / float(np.mean(np.diff(crossings)))
    ext = [parabolic_extremum(tt, z, i) for i in extrema(tt, z)]
    te = np.array([e[0] for e in ext])
    ye = np.array([abs(e[1]) for e in ext])
    sigma0 = float(np.polyfit(te, np.log(ye), 1)[0]) if len(ext) >= 2 else 0.0
    t0 = tt[0]
    scale = float(np.max(np.abs(z)))

    def model(q, t):
        a, sig, om, ph = q[:4]
        c = q[4] if offset else c0
        return a * np.exp(sig * (t - t0)) * np.cos(om * (t - t0) + ph) + c

    dt = tt - t0

    def jacobian(q):
        # Exact derivatives of the residual (model - y) / scale: a sweep spends most of its
        # Python time in these fits, and finite differences cost 4-5 model evaluations each.
        a, sig, om, ph = q[:4]
        e = np.exp(sig * dt)
        cos, sin = np.cos(om * dt + ph), np.sin(om * dt + ph)
        columns = [e * cos, a * dt * e * cos, -a * dt * e * sin, -a * e * sin]
        if offset:
            columns.append(np.ones_like(dt))
        return np.column_stack(columns) / scale

    best = None
    for phi0 in np.linspace(0, 2 * np.pi, 6, endpoint=False):
        q0 = [scale, sigma0, omega0, phi0] + ([c0] if offset else [])
        sol = least_squares(lambda q: (model(q, tt) - yy) / scale, q0, jac=jacobian, method="lm", xtol=1e-14,
                            ftol=1e-14)
        if best is None or sol.cost < best.cost:
            best = sol
    a, sig, om, _ = best.x[:4]
    resid = float(np.sqrt(2 * best.cost / len(tt)))
    return DecayFit(sigma0, omega0, float(sig), float(abs(om)), float(abs(a)), float(t_start), float(t_stop), resid)


def fourier_coefficient(time: np.ndarray, y: np.ndarray, omega: float) -> complex:
    """(2/T) int y e^{-i w t} dt over samples covering whole periods [time[0], time[-1])."""
    h = time[1] - time[0]
    span = time[-1] - time[0] + h
    return complex(2.0 / span * h * np.sum(y * np.exp(-1j * omega * time)))


def held_input_coefficient(starts: np.ndarray, u: np.ndarray, omega: float) -> complex:
    """The same coefficient of the piecewise-constant input u_k on [t_k, t_k + h)."""
    h = starts[1] - starts[0]
    span = starts[-1] - starts[0] + h
    hold = (1.0 - np.exp(-1j * omega * h)) / (1j * omega)
    return complex(2.0 / span * np.sum(u * np.exp(-1j * omega * starts)) * hold)


def frequency_response(time: np.ndarray, y: np.ndarray, u: np.ndarray, omegas, t_from: float, period: float):
    """H(i w) = Theta(w) / U(w) over the whole periods of `period` from t_from on.
    `u[k]` is the input held over [time[k], time[k+1]); returns complex H per omega."""
    h = time[1] - time[0]
    k0 = int(round(t_from / h))
    n_per = int(round(period / h))
    n_periods = (len(time) - 1 - k0) // n_per
    if n_periods < 1:
        raise ValueError("run too short for one whole period after the transient")
    k1 = k0 + n_periods * n_per
    t, yy, uu = time[k0:k1], y[k0:k1], u[k0:k1]
    return np.array([fourier_coefficient(t, yy, w) / held_input_coefficient(t, uu, w) for w in np.atleast_1d(omegas)])


def sway_statistics(time: np.ndarray, theta: np.ndarray, omega: np.ndarray, t_from: float = 0.0) -> dict:
    """RMS sway [rad] about the mean, mean angular speed [rad/s], and the Welch power
    spectral density of theta [rad^2/Hz]."""
    from scipy.signal import welch

    sel = time >= t_from
    th, om = theta[sel], omega[sel]
    h = time[1] - time[0]
    nper = min(len(th), int(round(20.0 / h)))
    f, pxx = welch(th - th.mean(), fs=1.0 / h, nperseg=nper)
    return dict(rms=float(np.std(th)), mean_speed=float(np.mean(np.abs(om))),
                path_speed=float(np.sum(np.abs(np.diff(th))) / (time[sel][-1] - time[sel][0])),
                psd_frequency=f, psd=pxx, peak_frequency=float(f[1:][np.argmax(pxx[1:])]))
