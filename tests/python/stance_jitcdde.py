"""Independent Python implementation of the stance model, integrated with jitcdde.

This is the *second method* the Rust FMU is checked against. It was written from
Appendix A of Verdaasdonk et al. (seed paper) and the readings in docs/model.md, not
translated from the Rust code; only the state order and the FMI variable names are shared:

    x = [a_ta, a_sol, l_ce_ta, l_ce_sol, theta, omega]   (CE lengths normalised on l_m0)

Equations (per muscle m; stretch sign s_ta = -1, s_sol = +1 since dl_ta = -r theta,
dl_sol = +r theta; subscript d = value at t - tau):

    Fl     = exp(-(c2 l - c3)^2)                               force-length
    spring = c7 (exp(c8 (1 - c1 - l) + s c9 theta) - 1)        SE spring (docs/model.md §3)
    F      = max(0, min(c10 a Fl, spring))                     SE force per leg (docs/model.md §7)
    Fv     = F / (c5 a Fl)
    vmax   = c14 (1 - c15 (1 - a Fl))
    l'     = (1 - w(Fv - 1)) c4 vmax (Fv - 1)/(Fv + c4)        contracting
           +      w(Fv - 1) (-c6) vmax (Fv - 1)/(Fv - c17)     lengthening (docs/model.md §6)
             (and l' >= 0 when l <= 0: no shortening below zero length)
    e      = clip(u + du + s (kp r theta_d + kv r omega_d) + kf F_d, a_min, 1)
    a'     = (e - a) / (w(e - a) tau_ac + (1 - w(e - a)) tau_da)  (blended time constant)
    theta' = omega
    omega' = c11 M_p + n_legs c12 (F_ta - F_sol) + c13 sin(theta)  (docs/model.md §2)

with w(x) = (1 + tanh(SC x))/2 (Appendix B, SC = 1000) and the constants c1..c17 of
Appendix A with the OCR readings of docs/model.md §5 (c6 = mv_sh mv_shl, c10 = F_max mv_ml).

Hard min/max/clip are written with symengine Max/Min (jitcdde emits C fmax/fmin), not
jitcxde_common.conditional (a tanh sigmoid), so the reference has exactly the kinks the
model defines; the adaptive step control of jitcdde copes with them.

Time-dependent input: M_p is a jitcdde control parameter. The integration is advanced by
our own loop over jitcdde's single steps (`try_single_step` / `accept_step`, the loop that
`jitcdde.integrate` itself runs) with every step cut so that it lands *exactly* on every
output time and on every breaking point (pulse on/off and their first two propagations
by tau). So no dense-output interpolation enters the results. When M_p changes, the
stored derivative of the last anchor (jitcdde's FSAL k1) belongs to the old input;
`adjust_diff()` recomputes it (a zero-amplitude backward jump of width 1e-4 of the last
step, i.e. ~1e-8 s; its effect on the delayed feedback is far below the tolerances).

History (docs/model.md §9): constant initial function equal to the upright equilibrium.
Since the equilibrium is an exact solution until the pulse starts, integration starts at
the pulse onset with the constant past anchored there and outputs before it are the
equilibrium itself.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, asdict

import numpy as np
import symengine as se
from scipy.optimize import brentq

# FMI variable names -> defaults (Appendix A; docs/model.md for SC, n_legs, a_min).
DEFAULTS = dict(
    u=0.1, kp=50.0, kv=10.0, kf=0.0, tau=0.05,
    SC=1000.0, n_legs=2.0, a_min=1e-5,
    mass=80.0, inertia=121.6, l_com=1.0, g=9.81, r=0.04,
    l_m0=0.305, l_t=0.27, l_ce0=0.1, l_cesh=0.03, F_max=8792.0,
    mv_er=0.5, mv_vm=2.0, mv_sh=0.2, mv_shl=0.5, mv_ml=1.3,
    se_sh=4.4, se_xm=0.043, tau_ac=0.01133, tau_da=0.03158,
)

STATE_NAMES = ("a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "theta", "omega")
TA, SOL = -1.0, +1.0  # stretch signs


def params(**overrides) -> dict:
    unknown = set(overrides) - set(DEFAULTS)
    if unknown:
        raise KeyError(f"unknown parameters {sorted(unknown)}")
    p = dict(DEFAULTS)
    p.update(overrides)
    return p


def constants(p: dict) -> dict:
    """c1..c17 of Appendix A (lengths normalised on l_m0)."""
    return dict(
        c1=p["l_t"] / p["l_m0"],
        c2=1.0 / p["l_cesh"],
        c3=p["l_ce0"] / p["l_cesh"],
        c4=p["mv_sh"],
        c5=p["F_max"],
        c6=p["mv_sh"] * p["mv_shl"],
        c7=p["F_max"] / (math.exp(p["se_sh"]) - 1.0),
        c8=p["se_sh"] / p["se_xm"],
        c9=p["r"] * p["se_sh"] / (p["l_m0"] * p["se_xm"]),
        c10=p["F_max"] * p["mv_ml"],
        c11=1.0 / p["inertia"],
        c12=p["r"] / p["inertia"],
        c13=p["mass"] * p["g"] * p["l_com"] / p["inertia"],
        c14=p["mv_vm"],
        c15=p["mv_er"],
        c16=p["r"],
        c17=(1.0 + p["mv_sh"] * p["mv_shl"]) * (p["mv_ml"] - 1.0) + 1.0,
    )


# ---------------------------------------------------------------- symbolic equations
# Written once over a "math" namespace so the same formulas serve symengine (jitcdde,
# linearisation) and plain floats (equilibrium, outputs).

class _SymMath:
    exp = staticmethod(se.exp)
    tanh = staticmethod(se.tanh)
    sin = staticmethod(se.sin)

    @staticmethod
    def max(a, b):
        return se.Max(a, b)

    @staticmethod
    def min(a, b):
        return se.Min(a, b)

    @staticmethod
    def nonnegative_if_empty(v, l):
        # docs/model.md §7: no further CE shortening at l_ce = 0.
        return se.Piecewise((se.Max(v, 0.0), l <= 0.0), (v, True))


class _BranchMath(_SymMath):
    """Symbolic, but every max/min/guard resolved to the branch active at `point`.

    For exact derivatives at a point where no kink is active (the linearisation at the
    equilibrium); raises if a kink sits exactly at the point.
    """

    def __init__(self, point: dict):
        self.point = point

    def _value(self, expr):
        return float(se.sympify(expr).subs(self.point))

    def max(self, a, b):
        va, vb = self._value(a), self._value(b)
        if abs(va - vb) <= 1e-12 * max(1.0, abs(va), abs(vb)):
            raise ValueError("max() at its kink: no derivative")
        return a if va > vb else b

    def min(self, a, b):
        va, vb = self._value(a), self._value(b)
        if abs(va - vb) <= 1e-12 * max(1.0, abs(va), abs(vb)):
            raise ValueError("min() at its kink: no derivative")
        return a if va < vb else b

    def nonnegative_if_empty(self, v, l):
        if self._value(l) <= 0.0:
            raise ValueError("CE length at zero: guard active")
        return v


class _FloatMath:
    exp = staticmethod(np.exp)
    tanh = staticmethod(np.tanh)
    sin = staticmethod(np.sin)
    max = staticmethod(np.maximum)
    min = staticmethod(np.minimum)

    @staticmethod
    def nonnegative_if_empty(v, l):
        return np.where(l <= 0.0, np.maximum(v, 0.0), v)


def force_length(c, l, m):
    return m.exp(-(c["c2"] * l - c["c3"]) ** 2)


def se_spring(c, sign, l, theta, m):
    return c["c7"] * (m.exp(c["c8"] * (1.0 - c["c1"] - l) + sign * c["c9"] * theta) - 1.0)


def se_force(c, sign, a, l, theta, m):
    """SE force of one muscle of one leg [N]."""
    afl = a * force_length(c, l, m)
    return m.max(0.0, m.min(c["c10"] * afl, se_spring(c, sign, l, theta, m)))


def smooth_step(x, sc, m):
    return 0.5 * (1.0 + m.tanh(sc * x))


def ce_velocity(c, p, a, l, f_se, m):
    """CE velocity [l_m0/s]; the l <= 0 guard is added by the caller (needs Piecewise)."""
    afl = a * force_length(c, l, m)
    fv = f_se / (c["c5"] * afl)
    vmax = c["c14"] * (1.0 - c["c15"] * (1.0 - afl))
    v_con = c["c4"] * vmax * (fv - 1.0) / (fv + c["c4"])
    v_len = -c["c6"] * vmax * (fv - 1.0) / (fv - c["c17"])
    w = smooth_step(fv - 1.0, p["SC"], m)
    return (1.0 - w) * v_con + w * v_len


def excitation(c, p, sign, xd, m, du=0.0):
    a_d = xd[0] if sign == TA else xd[1]
    l_d = xd[2] if sign == TA else xd[3]
    f_d = se_force(c, sign, a_d, l_d, xd[4], m)
    e = p["u"] + du + sign * (p["kp"] * c["c16"] * xd[4] + p["kv"] * c["c16"] * xd[5]) + p["kf"] * f_d
    return m.min(1.0, m.max(p["a_min"], e))


def activation_rate(p, e, a, m):
    w = smooth_step(e - a, p["SC"], m)
    return (e - a) / (w * p["tau_ac"] + (1.0 - w) * p["tau_da"])


def rhs_symbolic(p: dict, x, xd, m_p, m=_SymMath):
    """x'(t) as symengine expressions of current state x, delayed state xd and M_p."""
    c = constants(p)
    a_ta, a_sol, l_ta, l_sol, theta, omega = x
    f_ta = se_force(c, TA, a_ta, l_ta, theta, m)
    f_sol = se_force(c, SOL, a_sol, l_sol, theta, m)
    e_ta = excitation(c, p, TA, xd, m)
    e_sol = excitation(c, p, SOL, xd, m)
    guarded = m.nonnegative_if_empty
    return [
        activation_rate(p, e_ta, a_ta, m),
        activation_rate(p, e_sol, a_sol, m),
        guarded(ce_velocity(c, p, a_ta, l_ta, f_ta, m), l_ta),
        guarded(ce_velocity(c, p, a_sol, l_sol, f_sol, m), l_sol),
        omega,
        c["c11"] * m_p + p["n_legs"] * c["c12"] * (f_ta - f_sol) + c["c13"] * m.sin(theta),
    ]


# ---------------------------------------------------------------- equilibrium

@dataclass
class Equilibrium:
    activation: float
    l_ce_normalised: float
    l_ce: float  # [m]
    f_se: float  # [N] per muscle and leg
    state: np.ndarray = field(repr=False)


def equilibrium(p: dict) -> Equilibrium:
    """Upright equilibrium: theta = omega = 0, Fv = 1 (CE at rest), a = clip(u + kf F).

    Solves spring(l) - c5 Fl(l) clip(u + kf spring(l)) = 0 for the normalised CE length
    with brentq. The bracket is found by scanning down from the slack length 1 - c1
    (where the function is negative) and taking the first sign change: the root at the
    largest l, i.e. the branch continuing from kf = 0.
    """
    c = constants(p)
    m = _FloatMath

    def g(l):
        spring = se_spring(c, 0.0, l, 0.0, m)
        a = min(1.0, max(p["a_min"], p["u"] + p["kf"] * spring))
        return spring - c["c5"] * force_length(c, l, m) * a

    l_slack = 1.0 - c["c1"]
    grid = np.linspace(l_slack, 0.0, 20001)
    values = np.array([g(l) for l in grid])
    change = np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0]
    if len(change) == 0:
        raise ValueError(f"no upright equilibrium for u={p['u']}, kf={p['kf']}")
    i = change[0]
    l_eq = brentq(g, grid[i + 1], grid[i], xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    f_eq = float(se_spring(c, 0.0, l_eq, 0.0, m))
    a_eq = min(1.0, max(p["a_min"], p["u"] + p["kf"] * f_eq))
    state = np.array([a_eq, a_eq, l_eq, l_eq, 0.0, 0.0])
    return Equilibrium(a_eq, l_eq, l_eq * p["l_m0"], f_eq, state)


# ---------------------------------------------------------------- outputs

def outputs(p: dict, states: np.ndarray) -> dict:
    """FMU outputs (SI) from rows of states [a_ta, a_sol, l_ta, l_sol, theta, omega]."""
    c = constants(p)
    m = _FloatMath
    a_ta, a_sol, l_ta, l_sol, theta, omega = states.T
    f_ta = se_force(c, TA, a_ta, l_ta, theta, m)
    f_sol = se_force(c, SOL, a_sol, l_sol, theta, m)
    return dict(
        theta=theta, omega=omega, a_ta=a_ta, a_sol=a_sol,
        l_ce_ta=l_ta * p["l_m0"], l_ce_sol=l_sol * p["l_m0"],
        F_ta=f_ta, F_sol=f_sol, M_mus=p["n_legs"] * p["r"] * (f_ta - f_sol),
    )


OUTPUT_COLUMNS = ("theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus")


# ---------------------------------------------------------------- integration

@dataclass
class Pulse:
    """Rectangular perturbation moment: amplitude [N.m] on [t_on, t_off)."""
    amplitude: float
    t_on: float
    t_off: float


# Widths of the zero-amplitude jumps that refresh the stored derivative when M_p switches.
# The past inside a jump interval is a Hermite cubic with the old derivative at its left
# end: a bump of about 0.15 * width * (jump of x') that the delayed feedback later reads.
# jitcdde's default (1e-4 of the last anchor distance, i.e. 1e-4 s at the onset) leaves a
# ~1e-8 relative error in a_ta; 1e-9 s makes it ~1e-13, below the integration error.
JUMP_WIDTH_ONSET = 1e-9   # [s] (ratio to the 1 s anchor spacing of constant_past)
JUMP_RATIO_OFFSET = 1e-6  # of the last step (<= the output step, so <= 1e-9 s)


def build_dde(p: dict, verbose: bool = False):
    from jitcdde import jitcdde, y, t

    m_p = se.Symbol("M_p")
    x = [y(i) for i in range(6)]
    xd = [y(i, t - p["tau"]) for i in range(6)]
    f = rhs_symbolic(p, x, xd, m_p)
    dde = jitcdde(f, control_pars=[m_p], max_delay=p["tau"], verbose=verbose)
    dde.compile_C(simplify=False, do_cse=False, verbose=verbose)
    return dde


def _advance_exactly(dde, target: float) -> np.ndarray:
    """Adaptive jitcdde steps, the last one cut to land exactly on `target`."""
    core = dde.DDE
    while True:
        now = core.get_t()
        remaining = target - now
        if remaining <= 1e-13 * max(1.0, abs(target)):
            break
        if dde.try_single_step(min(dde.dt, remaining)):
            core.accept_step()
            core.forget(dde.max_delay)
    return np.array(core.get_current_state()[:6], dtype=float)


def simulate(p: dict, pulse: Pulse, t_end: float, dt_out: float, atol: float = 1e-10,
             rtol: float = 1e-10, first_step: float = 1e-4, verbose: bool = False):
    """Returns (times, states[N, 6]) of the pulse experiment started from the equilibrium."""
    eq = equilibrium(p)
    n_out = int(round(t_end / dt_out))
    times = np.round(np.arange(n_out + 1) * dt_out, 12)
    states = np.empty((n_out + 1, 6))

    dde = build_dde(p, verbose=verbose)
    # Constant past = equilibrium, anchored at the pulse onset (exact solution up to there).
    dde.constant_past(eq.state, time=pulse.t_on)
    dde.set_integration_parameters(atol=atol, rtol=rtol, first_step=first_step,
                                   min_step=1e-14, max_step=dt_out)
    dde.set_parameters(pulse.amplitude)
    # Derivative at the onset with M_p on (initial discontinuity). constant_past puts its
    # anchors 1 s apart, so the jump width is JUMP_WIDTH_ONSET * 1 s.
    dde.adjust_diff(shift_ratio=JUMP_WIDTH_ONSET)

    tau = p["tau"]
    breaks = {pulse.t_off}
    for k in (1, 2):
        breaks.update({pulse.t_on + k * tau, pulse.t_off + k * tau})
    breaks = sorted(round(b, 12) for b in breaks if pulse.t_on < b < t_end)
    targets = sorted(set(times[times > pulse.t_on]).union(breaks))

    before = times <= pulse.t_on
    states[before] = eq.state
    pulse_on = True
    row = {float(tt): i for i, tt in enumerate(times)}
    for target in targets:
        if pulse_on and target > pulse.t_off:
            raise AssertionError("missed the pulse end")
        state = _advance_exactly(dde, target)
        if pulse_on and target == pulse.t_off:
            dde.set_parameters(0.0)
            dde.adjust_diff(shift_ratio=JUMP_RATIO_OFFSET)
            pulse_on = False
        i = row.get(float(target))
        if i is not None:
            states[i] = state
    return times, states


# ---------------------------------------------------------------- linearisation and roots

def linearization(p: dict):
    """A0 = df/dx, A1 = df/dx(t - tau) at the equilibrium, exact symbolic derivatives."""
    eq = equilibrium(p)
    xs = se.symbols("x0:6")
    xds = se.symbols("xd0:6")
    subs = {s: v for s, v in zip(xs, eq.state)}
    subs.update({s: v for s, v in zip(xds, eq.state)})
    f = rhs_symbolic(p, list(xs), list(xds), 0.0, m=_BranchMath(subs))
    a0 = np.array([[float(se.diff(fi, s).subs(subs)) for s in xs] for fi in f])
    a1 = np.array([[float(se.diff(fi, s).subs(subs)) for s in xds] for fi in f])
    return a0, a1


def characteristic_roots(p: dict, re_range=(-40.0, 30.0), im_range=(0.0, 80.0), grid=(15, 17)):
    """Roots of det(lambda I - A0 - A1 exp(-lambda tau)) by Newton from a grid of starts.

    d/dlambda det M = det M * trace(M^-1 M'), M' = I + tau A1 exp(-lambda tau).
    Returns the distinct roots with Im >= 0, sorted by real part (rightmost first).
    """
    a0, a1 = linearization(p)
    tau = p["tau"]
    eye = np.eye(6)

    def newton(lam):
        for _ in range(100):
            e = np.exp(-lam * tau)
            mtx = lam * eye - a0 - a1 * e
            dm = eye + tau * a1 * e
            try:
                step = 1.0 / np.trace(np.linalg.solve(mtx, dm))
            except np.linalg.LinAlgError:
                return lam
            lam = lam - step
            if abs(step) < 1e-13 * max(1.0, abs(lam)):
                return lam
        return None

    roots = []
    for re0 in np.linspace(*re_range, grid[0]):
        for im0 in np.linspace(*im_range, grid[1]):
            lam = newton(complex(re0, im0))
            if lam is None or not np.isfinite(lam) or lam.imag < -1e-9:
                continue
            lam = complex(lam.real, abs(lam.imag))
            det = abs(np.linalg.det(lam * eye - a0 - a1 * np.exp(-lam * tau)))
            scale = abs(np.linalg.det(lam * eye)) + 1.0
            if det > 1e-8 * scale:
                continue
            if all(abs(lam - r) > 1e-7 * max(1.0, abs(lam)) for r in roots):
                roots.append(lam)
    roots.sort(key=lambda z: -z.real)
    return roots


def fit_damped_oscillation(times, theta, t_start, t_stop):
    """Fits theta = A exp(sigma t) cos(omega t + phi) + B exp(mu t) on [t_start, t_stop].

    The slow real exponential takes up a non-oscillating mode if one is excited; the fit
    starts from zero crossings (frequency) and the envelope of the extrema (decay).
    Returns (sigma, omega_d).
    """
    from scipy.optimize import curve_fit

    sel = (times >= t_start) & (times <= t_stop)
    tt, yy = times[sel], theta[sel]
    crossings = tt[:-1][np.sign(yy[:-1]) != np.sign(yy[1:])]
    omega0 = math.pi / np.mean(np.diff(crossings))
    peaks = [i for i in range(1, len(yy) - 1) if abs(yy[i]) >= abs(yy[i - 1]) and abs(yy[i]) > abs(yy[i + 1])]
    sigma0 = np.polyfit(tt[peaks], np.log(np.abs(yy[peaks])), 1)[0]
    t0 = tt[0]

    def model(t, a, sigma, om, phi, b, mu):
        return a * np.exp(sigma * (t - t0)) * np.cos(om * (t - t0) + phi) + b * np.exp(mu * (t - t0))

    best = None
    for phi0 in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        try:
            popt, _ = curve_fit(model, tt, yy, p0=[abs(yy[0]) + 1e-12, sigma0, omega0, phi0, 0.0, -5.0],
                                maxfev=20000)
        except RuntimeError:
            continue
        resid = np.sum((model(tt, *popt) - yy) ** 2)
        if best is None or resid < best[0]:
            best = (resid, popt)
    return best[1][1], abs(best[1][2])


def static_ankle_stiffness(p: dict) -> float:
    """K = M_p / theta of the static response to a small constant moment, [N.m/rad].

    At a steady state x' = 0 = (A0 + A1) dx + b M_p with b = c11 e_omega (the delayed and
    current states coincide), so theta/M_p = -e_theta . (A0 + A1)^-1 b. Positive: the
    body leans into a push and stays (muscles beat gravity); zero at the fold.
    """
    a0, a1 = linearization(p)
    b = np.zeros(6)
    b[5] = constants(p)["c11"]
    dx = np.linalg.solve(a0 + a1, -b)
    return 1.0 / dx[4]


def fold_gain(p: dict, kp_low: float = 0.0, kp_high: float = 1e4) -> float:
    """The kp at which a real root crosses zero, det(A0 + A1) = 0 (the fold), at the
    other parameters of p."""
    def det(kp):
        a0, a1 = linearization(dict(p, kp=kp))
        return np.linalg.det(a0 + a1)

    return brentq(det, kp_low, kp_high, xtol=1e-12)
