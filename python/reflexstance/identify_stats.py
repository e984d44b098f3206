"""Uncertainty of a least-squares fit: covariance, correlations, and the identifiability
report (which parameter combinations the data cannot separate), shared by the time- and
frequency-domain fits of reflexstance.identify.

All of it works in relative parameters, d ln p (a parameter's Jacobian column times its
value), so that gains of 50 1/m and delays of 0.1 s are compared on one footing: an
eigenvalue lambda of the Fisher information F = J^T W J in those units means the data
fix the combination of its eigenvector to a relative standard deviation 1/sqrt(lambda).
"""
from __future__ import annotations

import numpy as np

#: A combination known to better than this relative standard deviation counts as identified.
IDENTIFIED_RELATIVE_STD = 0.1


MAX_AR_ORDER = 40


def autoregression(resid: np.ndarray, max_order: int = MAX_AR_ORDER) -> tuple[np.ndarray, float]:
    """AR model of the residuals, r_t + a_1 r_{t-1} + .. + a_p r_{t-p} = e_t: (a = [1, a_1..a_p],
    innovation variance), order p <= max_order by Akaike's criterion, from the
    autocovariance by Levinson-Durbin (Yule-Walker)."""
    r = resid - resid.mean()
    n = len(r)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spectrum = np.fft.rfft(r, size)
    acov = np.fft.irfft(spectrum * np.conj(spectrum), size)[: max_order + 1] / n
    if acov[0] <= 0:
        return np.array([1.0]), 0.0
    a = np.array([1.0])
    err = acov[0]
    best = (n * np.log(err), a.copy(), err)
    for p in range(1, min(max_order, n // 10) + 1):
        k = -np.dot(a, acov[p:0:-1]) / err
        a = np.concatenate([a, [0.0]])
        a = a + k * a[::-1]
        err *= (1.0 - k * k)
        if err <= 0:
            break
        aic = n * np.log(err) + 2 * p
        if aic < best[0]:
            best = (aic, a.copy(), err)
    return best[1], float(best[2])


def colored_noise_meat(jac: np.ndarray, resid: np.ndarray) -> tuple[np.ndarray, int]:
    """J^T Sigma J for residuals following their AR model (`autoregression`): with the
    whitening filter A (A r = e, white of variance s_e^2), Sigma = s_e^2 A^-1 A^-T, so
    J^T Sigma J = s_e^2 G^T G with G = A^-T J, the AR synthesis filter run backwards in time
    over the columns of J. Returns (meat, AR order)."""
    from scipy.signal import lfilter

    a, s2 = autoregression(resid)
    g = lfilter([1.0], a, jac[::-1], axis=0)[::-1]
    return s2 * (g.T @ g), len(a) - 1


def summarise(names: list[str], values: np.ndarray, cov: np.ndarray, fisher_relative: np.ndarray,
              extra_fishers: dict[str, np.ndarray] | None = None) -> tuple[dict, dict, dict]:
    """(estimates, correlations, identifiable) as reflexstance.identify reports them.
    `fisher_relative`: J^T W J in relative parameters (the information the covariance came
    from); `extra_fishers`: the same for other subsets of the data (e.g. without EMG)."""
    z = 1.959963984540054
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    estimates = {}
    for i, name in enumerate(names):
        estimates[name] = {"value": float(values[i]), "stderr": float(std[i]),
                           "ci95": [float(values[i] - z * std[i]), float(values[i] + z * std[i])]}
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    correlations = {}
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            correlations[f"{names[i]},{names[j]}"] = float(corr[i, j]) if np.isfinite(corr[i, j]) else None
    identifiable = identifiability(names, fisher_relative)
    for label, fisher in (extra_fishers or {}).items():
        identifiable[label] = identifiability(names, fisher)
    for name in names:
        estimates[name]["identified"] = name not in identifiable["poorly_determined"]
    return estimates, correlations, identifiable


def identifiability(names: list[str], fisher: np.ndarray) -> dict:
    """The eigen-directions of the Fisher information (relative parameters) that the data
    fix to worse than IDENTIFIED_RELATIVE_STD, named as combinations, and the parameters
    that take part in them."""
    lam, vec = np.linalg.eigh(0.5 * (fisher + fisher.T))
    lam_max = float(max(lam.max(), 0.0)) if len(lam) else 0.0
    order = np.argsort(lam)
    unresolved = []
    involved = set()
    for k in order:
        rel_std = float(1.0 / np.sqrt(lam[k])) if lam[k] > 0 else float("inf")
        if rel_std <= IDENTIFIED_RELATIVE_STD:
            continue
        v = vec[:, k] / np.max(np.abs(vec[:, k]))
        terms = [(names[i], float(v[i])) for i in range(len(names)) if abs(v[i]) >= 0.1]
        involved.update(n for n, c in terms if abs(c) >= 0.3)
        combination = " ".join(f"{'+' if c >= 0 else '-'} {abs(c):.2f} dln({n})" for n, c in terms).lstrip("+ ")
        unresolved.append({"combination": combination, "relative_std": rel_std,
                           "eigenvalue_ratio": float(lam[k] / lam_max) if lam_max > 0 else 0.0})
    return {
        "fisher_eigenvalues": [float(v) for v in np.sort(lam)[::-1]],
        "condition_number": float(lam_max / lam.min()) if len(lam) and lam.min() > 0 else float("inf"),
        "unresolved": unresolved,
        "poorly_determined": sorted(involved),
        "threshold_relative_std": IDENTIFIED_RELATIVE_STD,
    }
