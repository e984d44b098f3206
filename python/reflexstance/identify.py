"""From a recorded sway to the model parameters that explain it, with uncertainty.

    python -m reflexstance.identify RECORDING.csv --fit kp,kv,tau [--fixed u=0.1,kf=0]
        [--method time|frequency] [--json OUT.json] [--plot OUT.png]

or `reflexstance.identify.fit(recording, fit=("kp", "kv", "tau"), ...)`, which returns an
`Identification` (its `.to_dict()` is the JSON). The recording: CSV with a header and the
columns `time` [s], `M_p` [N.m] (the applied perturbation moment, the FMU's input, held
from each sample to the next), `theta` [rad], optionally `omega` [rad/s] (checked, not
fitted) and `a_ta`, `a_sol` (normalised EMG envelopes read as the model's activations:
fitted with theta in the time domain, where they separate co-contraction u from the gains).
The model starts at its upright equilibrium at the first sample (theta and M_p ~ 0 there).
Parameters not fitted are the FMU's defaults unless `fixed` sets them.

Methods (docs/identification.md): `time`, output-error Levenberg-Marquardt on the
simulation driven by the recorded M_p (identify_time); `frequency`, the FRF theta / M_p of a
periodic stimulus fitted with the linearised model's H(i w), with Peterka's
independent-channel model fitted to the same FRF as a baseline (identify_frequency).
Uncertainty and the identifiability report: identify_stats.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

REQUIRED = ("time", "M_p", "theta")
OPTIONAL = ("omega", "a_ta", "a_sol")
#: Records shorter than this many of the slowest mode's time scale are refused.
MIN_SLOW_PERIODS = 3.0


def _defaults() -> dict:
    from . import _native
    return {name: start for name, causality, _, _, start, _ in _native.variables() if causality == "parameter"}


def _ranges_check(values: Mapping[str, float]) -> None:
    """Raises ValueError naming a parameter outside its declared range (the native check)."""
    from . import _native
    try:
        _native.linearization(list(values.items()))
    except ValueError as error:
        message = str(error)
        if "equilibrium" in message.lower() and "out of range" not in message:
            return
        raise ValueError(message) from None


@dataclass
class Recording:
    time: np.ndarray
    m_p: np.ndarray
    theta: np.ndarray
    omega: np.ndarray | None = None
    a_ta: np.ndarray | None = None
    a_sol: np.ndarray | None = None
    source: str = ""

    @classmethod
    def from_csv(cls, path) -> "Recording":
        path = Path(path)
        with open(path, newline="") as f:
            reader = csv.reader(f)
            try:
                header = [h.strip() for h in next(reader)]
            except StopIteration:
                raise ValueError(f"{path}: empty file, expected a header with {', '.join(REQUIRED)}") from None
            rows = [row for row in reader if row and any(c.strip() for c in row)]
        missing = [c for c in REQUIRED if c not in header]
        if missing:
            raise ValueError(f"{path}: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                             f"(found {', '.join(header)}); need {', '.join(REQUIRED)}, optionally {', '.join(OPTIONAL)}")
        columns = {}
        for name in REQUIRED + OPTIONAL:
            if name not in header:
                continue
            j = header.index(name)
            values = np.empty(len(rows))
            for i, row in enumerate(rows):
                try:
                    values[i] = float(row[j])
                except (ValueError, IndexError):
                    raise ValueError(f"{path}: row {i + 2}, column {name}: {row[j] if j < len(row) else '(missing)'!r} "
                                     "is not a number") from None
            columns[name] = values
        return cls(columns["time"], columns["M_p"], columns["theta"], columns.get("omega"), columns.get("a_ta"),
                   columns.get("a_sol"), source=str(path)).checked()

    @classmethod
    def from_arrays(cls, time, m_p, theta, omega=None, a_ta=None, a_sol=None) -> "Recording":
        arr = lambda v: None if v is None else np.asarray(v, float).ravel()  # noqa: E731
        return cls(arr(time), arr(m_p), arr(theta), arr(omega), arr(a_ta), arr(a_sol)).checked()

    def checked(self) -> "Recording":
        n = len(self.time)
        for name in ("time", "M_p", "theta") + OPTIONAL:
            v = getattr(self, "m_p" if name == "M_p" else name)
            if v is None:
                continue
            if len(v) != n:
                raise ValueError(f"recording: column {name} has {len(v)} values for {n} times")
            bad = np.nonzero(~np.isfinite(v))[0]
            if len(bad):
                raise ValueError(f"recording: column {name} is not a finite number at row {bad[0] + 2} "
                                 f"(time index {bad[0]}; {len(bad)} such rows): NaN or inf cannot be fitted")
        if n < 10:
            raise ValueError(f"recording: {n} samples; a fit needs a record of many samples")
        d = np.diff(self.time)
        if np.any(d == 0):
            i = int(np.nonzero(d == 0)[0][0])
            raise ValueError(f"recording: time {self.time[i]} s is repeated (rows {i + 2} and {i + 3})")
        if np.any(d < 0):
            i = int(np.nonzero(d < 0)[0][0])
            raise ValueError(f"recording: time is not sorted: {self.time[i]} s then {self.time[i + 1]} s (rows {i + 2}, {i + 3})")
        return self

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0])

    def channels(self) -> list[str]:
        return ["theta"] + [c for c in ("a_ta", "a_sol") if getattr(self, c) is not None]


@dataclass
class Identification:
    method: str
    names: list[str]
    estimates: dict
    converged: bool
    iterations: int
    vaf: float | None
    correlations: dict
    identifiable: dict
    reason: str = ""
    baseline: dict | None = None
    details: dict = field(default_factory=dict)

    def value(self, name: str) -> float:
        return self.estimates[name]["value"]

    def to_dict(self) -> dict:
        out = {"estimates": self.estimates, "converged": self.converged, "iterations": self.iterations,
               "vaf": self.vaf, "method": self.method, "correlations": self.correlations,
               "identifiable": self.identifiable, "reason": self.reason}
        if self.baseline is not None:
            out["baseline"] = self.baseline
        out["fixed"] = self.details.get("fixed", {})
        return out

    def to_json(self, path=None) -> str:
        # JSON has no NaN or infinity: a number that does not exist (a singular direction's
        # standard error) is null.
        text = json.dumps(_finite(self.to_dict()), indent=2, allow_nan=False, default=_json_default)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    def plot(self, path) -> None:
        from .identify_plot import plot_identification
        plot_identification(self, path)


def _finite(value):
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    return value


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _finite_or_none(x):
    return float(x) if x is not None and np.isfinite(x) else None


def _slowest_time_scale(values: Mapping[str, float]) -> float:
    from . import _native
    roots = _native.roots(list(values.items()), 3)
    scales = []
    for re, im in roots:
        scales.append(2 * math.pi / im if im > 1e-9 else 0.0)
        scales.append(1.0 / abs(re) if abs(re) > 1e-9 else 0.0)
    return max(scales)


def _slowest_decay(values: Mapping[str, float]) -> float:
    """|Re| of the rightmost characteristic root [1/s] (0 if unstable or unknown)."""
    from . import _native
    try:
        re = _native.roots(list(values.items()), 1)[0][0]
    except ValueError:
        return 0.0
    return -re if re < 0 else 0.0


def _bounds(name: str, defaults: dict) -> tuple[float, float]:
    return {"u": (0.0, 1.0), "tau": (0.0, 1.0), "kf": (-1.0, 1.0)}.get(name, (-np.inf, np.inf))


def parse_assignments(text: str | None) -> dict:
    """`u=0.1,kf=0` -> {"u": 0.1, "kf": 0.0}."""
    out = {}
    for item in filter(None, (s.strip() for s in (text or "").split(","))):
        if "=" not in item:
            raise ValueError(f"--fixed {item!r}: expected NAME=VALUE")
        name, value = item.split("=", 1)
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--fixed {item!r}: {value!r} is not a number") from None
    return out


def fit(recording, fit: Iterable[str] = ("kp", "kv", "tau"), fixed: Mapping[str, float] | None = None,
        method: str = "time", initial: Mapping[str, float] | None = None, rtol: float = 1e-8,
        max_iterations: int = 50, period: float | None = None, use_emg: bool = True,
        baseline: bool = True, min_vaf: float = 50.0) -> Identification:
    """Fits the parameters `fit` to `recording` (a Recording, or a CSV path). A fit that
    stops where the model explains less than `min_vaf` % of the sway's variance is reported
    `converged: false`: a local minimum, or a model that does not describe the data."""
    from .identify_frequency import (detect_period, estimate_frf, estimate_frf_welch, fit_frequency,
                                     fit_independent_channel, transient_periods)
    from .identify_stats import summarise
    from .identify_time import fit_time

    rec = recording if isinstance(recording, Recording) else Recording.from_csv(recording)
    names = [n.strip() for n in (fit.split(",") if isinstance(fit, str) else fit) if n.strip()]
    if not names:
        raise ValueError("fit: name at least one parameter to fit")
    if len(set(names)) != len(names):
        raise ValueError(f"fit: a parameter is named twice in {names}")
    defaults = _defaults()
    fixed = dict(fixed or {})
    for name in list(names) + list(fixed) + list(initial or {}):
        if name not in defaults:
            raise ValueError(f"`{name}` is not a parameter of the model (parameters: {', '.join(sorted(defaults))})")
    both = sorted(set(names) & set(fixed))
    if both:
        raise ValueError(f"{', '.join(both)} both fitted and fixed")
    if method not in ("time", "frequency"):
        raise ValueError(f"method {method!r}: 'time' or 'frequency'")
    base = {k: v for k, v in defaults.items() if k not in names}
    base.update(fixed)
    start = {n: defaults[n] for n in names}
    start.update({k: float(v) for k, v in (initial or {}).items()})
    _ranges_check({**base, **start})
    try:
        slow = _slowest_time_scale({**base, **start})
    except ValueError:
        slow = 0.0
    if rec.duration < MIN_SLOW_PERIODS * slow:
        raise ValueError(f"recording: {rec.duration:.3g} s is shorter than {MIN_SLOW_PERIODS:g} times the slowest "
                         f"time scale of the model at the start values ({slow:.3g} s): too short to fit")
    bounds = {n: _bounds(n, defaults) for n in names}

    frf = None
    n_per = None
    if period is not None:
        n_per = int(round(period / (rec.time[1] - rec.time[0])))
    elif method == "frequency" or baseline:
        n_per = detect_period(rec.m_p)
    if method == "frequency" and n_per is None:
        raise ValueError("frequency method: M_p does not repeat (no period found); give a periodic stimulus "
                         "(reflexstance.signals.prts / multisine) or period=")
    dt = float(rec.time[1] - rec.time[0])
    skip = 1
    if n_per is not None:
        skip = transient_periods(_slowest_decay({**base, **start}), n_per * dt)
        try:
            frf = estimate_frf(rec.time, rec.m_p, rec.theta, n_per, skip)
        except ValueError:
            if method == "frequency":
                raise
            frf = None

    if method == "frequency":
        res = fit_frequency(frf, names, start, base, bounds, max_iterations)
        if "values" in res:
            # The transient as the fitted model decays: refit if it needs more periods.
            fitted_skip = transient_periods(_slowest_decay({**base, **dict(zip(names, res["values"]))}), n_per * dt)
            available = len(rec.time) // n_per - 3
            if fitted_skip > skip and skip < available:
                skip = min(fitted_skip, available)
                frf = estimate_frf(rec.time, rec.m_p, rec.theta, n_per, skip)
                res = fit_frequency(frf, names, dict(zip(names, map(float, res["values"]))), base, bounds, max_iterations)
            if fitted_skip > skip and "values" in res:
                res["reason"] += (f"; the fitted model's slowest mode needs {fitted_skip} periods to decay, the record "
                                  f"leaves {skip} for it: the FRF still holds part of the transient")
        vaf = res.get("vaf")
    else:
        channels = rec.channels() if use_emg else ["theta"]
        if frf is not None and not (initial and set(initial) >= set(names)):
            pre = fit_frequency(frf, names, start, base, bounds, max_iterations)
            if pre.get("converged"):
                start = _from_prefit(pre, names, start)
        elif not (initial and set(initial) >= set(names)):
            # Not periodic: start values from the fit to a Welch FRF estimate, else a delay scan.
            rough = estimate_frf_welch(rec.time, rec.m_p, rec.theta)
            pre = fit_frequency(rough, names, start, base, bounds, max_iterations) if rough is not None else {}
            if pre.get("converged"):
                start = _from_prefit(pre, names, start)
            elif "tau" in names and not (initial and "tau" in initial):
                start = _scan_delay(rec, names, start, base, rtol)
        res = fit_time(rec, names, start, base, bounds, rtol, max_iterations, channels)
        vaf = None
        if "fitted" in res:
            y, yhat = res["data"][0], res["fitted"][0]
            vaf = float(100.0 * (1.0 - np.var(y - yhat) / np.var(y)))
    details = {"fixed": base, "simulations": res.get("simulations")}
    if "values" not in res:
        return Identification(method, names, {n: {"value": None, "stderr": None, "ci95": None} for n in names}, False,
                              res["iterations"], None, {}, {}, reason=res["reason"], details=details)
    extra = {}
    if "fisher_relative_theta_only" in res:
        extra["without_emg"] = res["fisher_relative_theta_only"]
    estimates, correlations, identifiable = summarise(names, res["values"], res["cov"], res["fisher_relative"], extra)
    converged = bool(res["converged"])
    reason = res["reason"]
    if converged and vaf is not None and vaf < min_vaf:
        converged = False
        reason += (f"; but the model explains only {vaf:.1f} % of the variance (below {min_vaf:g} %): a local minimum "
                   "or a model that does not describe the record; try other --initial values")
    if converged and identifiable["unresolved"]:
        reason += "; the data do not separate " + "; ".join(u["combination"] for u in identifiable["unresolved"])
    details.update({k: res[k] for k in ("fitted", "data", "ar_orders", "cov_white", "chi2_per_dof", "residual_variance") if k in res})
    details["frf"] = frf
    out = Identification(method, names, estimates, converged, int(res["iterations"]), _finite_or_none(vaf), correlations,
                         identifiable, reason=reason, details=details)
    out.details["recording"] = rec
    if baseline and frf is not None:
        ic = fit_independent_channel(frf, base.get("inertia", defaults["inertia"]),
                                     base.get("mass", defaults["mass"]) * base.get("g", defaults["g"]) * base.get("l_com", defaults["l_com"]))
        if "values" in ic:
            est, _, _ = summarise(ic["names"], ic["values"], ic["cov"], ic["fisher_relative"])
            stance_vaf = res.get("vaf")
            if stance_vaf is None:
                from .identify_frequency import stance_response
                p = dict(base)
                p.update(zip(names, res["values"]))
                fitted = stance_response(p, frf.omega, frf.dt)
                stance_vaf = float(100 * (1 - np.sum(np.abs(frf.h - fitted) ** 2) / np.sum(np.abs(frf.h) ** 2)))
            out.baseline = {"model": "independent channel (Peterka 2002): Kp, Kd relative to m g h, tau, Kt; tau_f = 10 s",
                            "estimates": est, "converged": bool(ic["converged"]), "frf_vaf": ic["vaf"],
                            "stance_model_frf_vaf": stance_vaf}
            out.details["baseline_fitted"] = ic["frf_fitted"]
    return out


def _from_prefit(pre: dict, names, start: dict) -> dict:
    """Start values from a frequency pre-fit, for the parameters it determines to 10 %
    (the FRF of sway alone hardly fixes u, for one: its value there is noise)."""
    from .identify_stats import identifiability
    weak = set(identifiability(list(names), pre["fisher_relative"])["poorly_determined"])
    out = dict(start)
    for name, value in zip(names, pre["values"]):
        if name not in weak:
            out[name] = float(value)
    return out


def _scan_delay(rec, names, start, base, rtol):
    """The delay from a coarse scan (the other start values kept): output-error costs in
    tau have local minima a period of the sway apart."""
    from . import _native
    from .identify_time import _threads
    taus = np.linspace(0.03, 0.25, 12)
    sets = []
    for tau in taus:
        p = dict(base)
        p.update(start)
        p["tau"] = float(tau)
        sets.append(list(p.items()))
    sway = float(max(np.max(np.abs(rec.theta)), 1e-9))
    runs = _native.simulate_recordings(sets, rec.time.tolist(), rec.m_p.tolist(), [], min(rtol * 100, 1e-5), _threads(), sway)
    best = None
    for tau, (run, _) in zip(taus, runs):
        if run is None:
            continue
        theta = np.frombuffer(run[0]).reshape(-1, 6)[:, 4]
        cost = float(np.sum((theta - rec.theta) ** 2))
        if best is None or cost < best[0]:
            best = (cost, tau)
    out = dict(start)
    if best is not None:
        out["tau"] = float(best[1])
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reflexstance.identify", description=__doc__.split("\n\n")[0])
    parser.add_argument("recording", help="CSV with time [s], M_p [N.m], theta [rad]; optional omega, a_ta, a_sol")
    parser.add_argument("--fit", default="kp,kv,tau", help="parameters to fit, comma-separated (default kp,kv,tau)")
    parser.add_argument("--fixed", default="", help="NAME=VALUE,... parameters held at given values (others: the FMU's defaults)")
    parser.add_argument("--initial", default="", help="NAME=VALUE,... start values of fitted parameters")
    parser.add_argument("--method", choices=("time", "frequency"), default="time")
    parser.add_argument("--period", type=float, default=None, help="stimulus period [s] (default: detected from M_p)")
    parser.add_argument("--no-emg", action="store_true", help="fit theta only, even if a_ta, a_sol are recorded")
    parser.add_argument("--json", help="write the result as JSON here")
    parser.add_argument("--plot", help="write data, fit, residuals and the Bode plot here (PNG)")
    args = parser.parse_args(argv)
    try:
        result = fit(args.recording, fit=args.fit, fixed=parse_assignments(args.fixed), method=args.method,
                     initial=parse_assignments(args.initial), period=args.period, use_emg=not args.no_emg)
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    text = result.to_json(args.json)
    if args.plot:
        result.plot(args.plot)
    if not args.json:
        print(text)
    else:
        summary = ", ".join(f"{n} = {e['value']:.6g} +- {e['stderr']:.2g}" for n, e in result.estimates.items()
                            if e["value"] is not None)
        print(f"{result.method}: converged={result.converged} ({result.reason}); {summary}; VAF {result.vaf}")
    return 0 if result.converged else 1


if __name__ == "__main__":
    raise SystemExit(main())
