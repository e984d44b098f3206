"""Recordings for the identification tests, made by the independent jitcdde model
(stance_jitcdde.py: written from the paper, not from the Rust code), driven by a sampled
M_p (held from each sample to the next, as the FMU holds its input) and optional motor
noise du_ta, du_sol (held likewise).

The reflex parameters u, kp, kv, kf and the delay tau are jitcdde control parameters, so
one compiled module serves every parameter set; it is cached in
~/.cache/reflexstance/identify_jitcdde.so (compiling costs ~30 s).
"""
from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numpy as np
import symengine as se

import stance_jitcdde as ref

MAX_DELAY = 0.25
CONTROL = ("M_p", "du_ta", "du_sol", "u", "kp", "kv", "kf", "tau")
CACHE = Path(os.environ.get("REFLEXSTANCE_CACHE", Path.home() / ".cache" / "reflexstance"))


def _rhs(p: dict, x, xd, sym: dict):
    m = ref._SymMath
    c = ref.constants(p)
    a_ta, a_sol, l_ta, l_sol, theta, omega = x
    f_ta = ref.se_force(c, ref.TA, a_ta, l_ta, theta, m)
    f_sol = ref.se_force(c, ref.SOL, a_sol, l_sol, theta, m)
    q = dict(p)
    q.update({k: sym[k] for k in ("u", "kp", "kv", "kf")})
    e_ta = ref.excitation(c, q, ref.TA, xd, m, du=sym["du_ta"])
    e_sol = ref.excitation(c, q, ref.SOL, xd, m, du=sym["du_sol"])
    guarded = m.nonnegative_if_empty
    return [
        ref.activation_rate(p, e_ta, a_ta, m),
        ref.activation_rate(p, e_sol, a_sol, m),
        guarded(ref.ce_velocity(c, p, a_ta, l_ta, f_ta, m), l_ta),
        guarded(ref.ce_velocity(c, p, a_sol, l_sol, f_sol, m), l_sol),
        omega,
        c["c11"] * sym["M_p"] + p["n_legs"] * c["c12"] * (f_ta - f_sol) + c["c13"] * m.sin(theta),
    ]


_MODULE = None


def _dde():
    """A jitcdde instance with the cached compiled module (built on first use)."""
    from jitcdde import jitcdde, t, y

    global _MODULE
    sym = {k: se.Symbol(k) for k in CONTROL}
    p = ref.params()
    x = [y(i) for i in range(6)]
    xd = [y(i, t - sym["tau"]) for i in range(6)]
    f = _rhs(p, x, xd, sym)
    key = hashlib.sha256((Path(ref.__file__).read_bytes() + Path(__file__).read_bytes())).hexdigest()[:16]
    path = CACHE / f"identify_jitcdde_{key}.so"
    control = [sym[k] for k in CONTROL]
    if path.is_file():
        dde = jitcdde(f, control_pars=control, max_delay=MAX_DELAY, module_location=str(path), verbose=False)
    else:
        dde = jitcdde(f, control_pars=control, max_delay=MAX_DELAY, verbose=False)
        dde.compile_C(simplify=False, do_cse=False, verbose=False, modulename=path.stem)
        CACHE.mkdir(parents=True, exist_ok=True)
        # jitcdde's save_compiled would compile again with its default simplification (which
        # needs sympy): copy the module just built instead.
        from jitcxde_common.modules import get_module_path
        shutil.copyfile(get_module_path(dde._modulename, dde._tmpfile()), path)
    return dde


def record(params: dict, time: np.ndarray, m_p: np.ndarray, du_ta=None, du_sol=None, rtol: float = 1e-10,
           atol: float = 1e-13) -> np.ndarray:
    """States [n, 6] at `time` from the upright equilibrium, inputs held per sample."""
    p = ref.params(**params)
    if p["tau"] > MAX_DELAY:
        raise ValueError(f"tau {p['tau']} beyond {MAX_DELAY}")
    n = len(time)
    du_ta = np.zeros(n) if du_ta is None else np.asarray(du_ta, float)
    du_sol = np.zeros(n) if du_sol is None else np.asarray(du_sol, float)
    eq = ref.equilibrium(p)
    dde = _dde()
    dde.constant_past(eq.state, time=float(time[0]))
    dde.set_integration_parameters(atol=atol, rtol=rtol, first_step=1e-4, min_step=1e-14,
                                   max_step=float(np.min(np.diff(time))))
    states = np.empty((n, 6))
    states[0] = eq.state
    current = None
    for k in range(n - 1):
        values = (float(m_p[k]), float(du_ta[k]), float(du_sol[k]), p["u"], p["kp"], p["kv"], p["kf"], p["tau"])
        if values != current:
            dde.set_parameters(*values)
            dde.adjust_diff(shift_ratio=ref.JUMP_WIDTH_ONSET if k == 0 else ref.JUMP_RATIO_OFFSET)
            current = values
        states[k + 1] = ref._advance_exactly(dde, float(time[k + 1]))
    return states
