"""Time-domain output-error fit: the recorded M_p drives the model (native core, held over
each sample as the FMU holds it), from the upright equilibrium; the parameters minimise
sum_c sum_k ((y_c,k - yhat_c,k) / s_c)^2 over the recorded outputs c (theta, and the EMG
envelopes a_ta, a_sol read as activations where given), by Levenberg-Marquardt.

Jacobian: the exact forward sensitivities of the simulation for u, kp, kv, kf and tau
(crates/sim/src/sensitivity.rs, dual numbers through the model); any other parameter by
central differences of whole simulations (run in parallel).

Weights s_c: each channel's residual standard deviation, re-estimated once after a first
fit (so that EMG and sway count by their own noise).

Covariance at the optimum. The textbook one, s^2 (J^T J)^{-1}, assumes residuals that are
independent, of equal variance, and a correct model (sensor noise on theta). Motor noise
(du_ta, du_sol) makes the residuals a low-passed, correlated process: so the reported
covariance is the sandwich (J^T J)^{-1} J^T Sigma J (J^T J)^{-1} with Sigma the covariance
of an autoregressive model of the residuals (order by Akaike's criterion, identify_stats).
With white residuals the order is 0, Sigma = s^2 I, and it is the textbook one. It still assumes the input M_p is
uncorrelated with the noise (true for an applied perturbation) and that the noise does
not change the mean motion (the model is nonlinear: under motor noise the switches of the
activation dynamics are crossed at random, which biases the fit; docs/identification.md
measures it).
"""
from __future__ import annotations

import numpy as np

from . import _native
from .identify_stats import colored_noise_meat

EXACT = ("u", "kp", "kv", "kf", "tau")
STATE_INDEX = {"a_ta": 0, "a_sol": 1, "theta": 4, "omega": 5}


class FitFailure(RuntimeError):
    pass


def _threads() -> int:
    import os
    return max(1, min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1, 8))


class TimeModel:
    """Simulated outputs and their Jacobian for parameter vectors of `names`."""

    def __init__(self, recording, names, fixed: dict, channels, rtol: float):
        self.rec = recording
        self.names = list(names)
        self.fixed = dict(fixed)
        self.channels = list(channels)
        self.rtol = rtol
        self.times = recording.time.tolist()
        self.m_p = recording.m_p.tolist()
        self.sway = float(max(np.max(np.abs(recording.theta)), 1e-9))
        self.exact = [n for n in self.names if n in EXACT]
        self.numeric = [n for n in self.names if n not in EXACT]
        self.simulations = 0

    def _start(self, values) -> list[tuple[str, float]]:
        p = dict(self.fixed)
        p.update(zip(self.names, map(float, values)))
        return list(p.items())

    def _outputs(self, states: np.ndarray) -> np.ndarray:
        return np.concatenate([states[:, STATE_INDEX[c]] for c in self.channels])

    def evaluate(self, values, jacobian: bool = True):
        """(outputs stacked by channel, d outputs / d parameter [n_out, P] or None)."""
        n = len(self.times)
        which = self.exact if jacobian else []
        raw, sens, _ = _native.simulate_recording(self._start(values), self.times, self.m_p, which, self.rtol, self.sway)
        self.simulations += 1
        states = np.frombuffer(raw).reshape(n, 6)
        y = self._outputs(states)
        if not jacobian:
            return y, None
        jac = np.empty((len(y), len(self.names)))
        if which:
            s = np.frombuffer(sens).reshape(n, len(which), 6)
            for j, name in enumerate(which):
                jac[:, self.names.index(name)] = np.concatenate([s[:, j, STATE_INDEX[c]] for c in self.channels])
        if self.numeric:
            sets, steps = [], []
            for name in self.numeric:
                i = self.names.index(name)
                h = 1e-5 * max(abs(values[i]), 1e-3)
                for sign in (1.0, -1.0):
                    v = np.array(values, float)
                    v[i] += sign * h
                    sets.append(self._start(v))
                steps.append(h)
            runs = _native.simulate_recordings(sets, self.times, self.m_p, [], self.rtol, _threads(), self.sway)
            self.simulations += len(sets)
            for k, name in enumerate(self.numeric):
                (plus, e1), (minus, e2) = runs[2 * k], runs[2 * k + 1]
                if plus is None or minus is None:
                    raise FitFailure(f"finite difference for {name}: {e1 or e2}")
                yp = self._outputs(np.frombuffer(plus[0]).reshape(n, 6))
                ym = self._outputs(np.frombuffer(minus[0]).reshape(n, 6))
                jac[:, self.names.index(name)] = (yp - ym) / (2 * steps[k])
        return y, jac


#: Largest step of a scaled (relative) parameter in one iteration.
MAX_STEP = 0.25


def _stderr(jac, r):
    dof = len(r) - jac.shape[1]
    if dof <= 0:
        return None
    try:
        cov = np.linalg.inv(jac.T @ jac) * (r @ r / dof)
    except np.linalg.LinAlgError:
        return None
    d = np.diag(cov)
    return np.sqrt(d) if np.all(d > 0) else None


def levenberg_marquardt(residual_and_jacobian, x0, lower, upper, max_iterations=50, xtol=1e-10, gtol=1e-12,
                        statistical=1e-2, max_step=None):
    """Minimises 0.5 |r(x)|^2 with Marquardt's scaled damping; a trial that fails (the
    simulation falls or does not run) counts as a rejected step. Returns
    (x, r, J, iterations, converged, reason)."""
    x = np.array(x0, float)
    try:
        r, jac = residual_and_jacobian(x)
    except (FitFailure, RuntimeError, ValueError) as error:
        return x, None, None, 0, False, f"the model does not run at the initial values: {error}"
    cost = 0.5 * r @ r
    lam = 1e-5
    for it in range(1, max_iterations + 1):
        jtj = jac.T @ jac
        g = jac.T @ r
        scale = np.sqrt(np.maximum(np.diag(jtj), 1e-300))
        if np.max(np.abs(g) / scale) <= gtol * max(np.sqrt(2 * cost), 1e-300):
            return x, r, jac, it - 1, True, "gradient below tolerance"
        while True:
            a = jtj + lam * np.diag(np.diag(jtj) + 1e-300)
            try:
                step = -np.linalg.solve(a, g)
            except np.linalg.LinAlgError:
                return x, r, jac, it, False, "singular normal equations: the data do not determine the fitted parameters"
            # No step moves a parameter by more than max_step of its scale (the time-domain
            # fit: MAX_STEP): the output-error cost has other minima (a sway period apart in the delay) that a long
            # Gauss-Newton step from a rough start can land in.
            longest = np.max(np.abs(step))
            if max_step is not None and longest > max_step:
                step = step * (max_step / longest)
            trial = np.clip(x + step, lower, upper)
            try:
                r_new, jac_new = residual_and_jacobian(trial)
                cost_new = 0.5 * r_new @ r_new
            except (FitFailure, RuntimeError, ValueError):
                cost_new = np.inf
            if cost_new < cost:
                small = np.all(np.abs(trial - x) <= xtol * (np.abs(x) + xtol))
                decrease = (cost - cost_new) / max(cost, 1e-300)
                # Statistically converged: the step is a small fraction of each parameter's
                # standard error (s^2 (J^T J)^-1), so further digits are noise.
                stderr = _stderr(jac_new, r_new)
                noise = stderr is not None and np.all(np.abs(trial - x) <= statistical * stderr)
                x, r, jac, cost = trial, r_new, jac_new, cost_new
                lam = max(lam / 10.0, 1e-12)
                if small or decrease < 1e-14:
                    return x, r, jac, it, True, "step below tolerance"
                if noise:
                    return x, r, jac, it, True, f"step below {statistical:g} of the standard errors"
                break
            lam *= 10.0
            if lam > 1e12:
                return x, r, jac, it, True if np.all(np.abs(step) <= 1e-8 * (np.abs(x) + 1e-8)) else False, \
                    "no step reduces the cost (at a minimum to rounding)" if np.all(np.abs(step) <= 1e-8 * (np.abs(x) + 1e-8)) \
                    else "no step reduces the cost: the fit is stuck (the model falls or the cost is not smooth near here)"
    return x, r, jac, max_iterations, False, f"not converged in {max_iterations} iterations"


def fit_time(recording, names, start: dict, fixed: dict, bounds: dict, rtol: float, max_iterations: int,
             channels) -> dict:
    model = TimeModel(recording, names, fixed, channels, rtol)
    data = np.concatenate([getattr(recording, c) for c in channels])
    n = len(recording.time)
    x0 = np.array([start[nm] for nm in names], float)
    # Each parameter's scale: its start value, at least its typical size (a start near 0,
    # e.g. from a rough pre-fit, would make the capped steps crawl).
    scale = np.maximum(np.abs(x0), np.array([_min_scale(nm) for nm in names]))
    lower = np.array([bounds[nm][0] for nm in names]) / scale
    upper = np.array([bounds[nm][1] for nm in names]) / scale
    # First weights: each channel's spread; then its residual standard deviation.
    weights = np.repeat([1.0 / max(np.std(getattr(recording, c)), 1e-300) for c in channels], n)

    def rj(z):
        y, jac = model.evaluate(z * scale)
        return (y - data) * weights, jac * scale[None, :] * weights[:, None]

    z, r, jac, iterations, converged, reason = levenberg_marquardt(rj, x0 / scale, lower, upper, max_iterations,
                                                                   max_step=MAX_STEP)
    if r is not None and len(channels) > 1:
        resid = r / weights
        sd = np.array([max(np.std(resid[c * n:(c + 1) * n]), 1e-300) for c in range(len(channels))])
        weights = np.repeat(1.0 / sd, n)
        z, r, jac, more, converged, reason = levenberg_marquardt(rj, z, lower, upper, max_iterations, max_step=MAX_STEP)
        iterations += more
    out = dict(iterations=iterations, converged=converged, reason=reason, simulations=model.simulations)
    if r is None:
        return out
    values = z * scale
    y_fit = data + r / weights
    out.update(values=values, fitted=y_fit.reshape(len(channels), n), data=data.reshape(len(channels), n))
    # Covariance in the original parameters: J in weighted units.
    jw = jac / scale[None, :]
    dof = max(len(r) - len(names), 1)
    jtj = jw.T @ jw
    try:
        bread = np.linalg.inv(jtj)
    except np.linalg.LinAlgError:
        bread = np.linalg.pinv(jtj)
    s2 = float(r @ r / dof)
    cov_white = s2 * bread
    meat = np.zeros_like(jtj)
    orders = []
    for c in range(len(channels)):
        sl = slice(c * n, (c + 1) * n)
        m, order = colored_noise_meat(jw[sl], r[sl])
        meat += m
        orders.append(order)
    cov = bread @ meat @ bread * (len(r) / dof)
    fisher_rel = (jw * values[None, :]).T @ (jw * values[None, :]) / s2
    out.update(cov=cov, cov_white=cov_white, ar_orders=orders, fisher_relative=fisher_rel, residual_variance=s2)
    # The information the sway alone carries (EMG columns left out).
    if len(channels) > 1:
        th = channels.index("theta")
        sl = slice(th * n, (th + 1) * n)
        jt = jw[sl] * values[None, :]
        out["fisher_relative_theta_only"] = jt.T @ jt / max(float(r[sl] @ r[sl] / max(n - len(names), 1)), 1e-300)
    return out


def _min_scale(name: str) -> float:
    return {"u": 0.05, "kp": 10.0, "kv": 2.0, "kf": 1e-4, "tau": 0.03}.get(name, 1e-6)
