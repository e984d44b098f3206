"""References for coupled runs from the independent model of tests/python/stance_jitcdde.py
(written from the paper, integrated by jitcdde; `reflexstance.linear.reference_model` loads
it), never from the FMU under test.

`monolithic_reference`: the stance model with the exoskeleton's PD moment inside its
equation of motion,
    omega' = c11 (push(t) - K theta - B omega) + n_legs c12 (F_ta - F_sol) + c13 sin theta,
integrated with tolerances of 1e-10 and every step landing on the push edges. It is a fair
reference because it is what the coupled system approximates (the continuous PD loop with
no hold and no exchange delay), it is a second implementation of the stance model (so
coupling error is not confused with the FMU's own integration error, which the FMU tests
bound separately), and its own error is orders of magnitude below the coupling errors
measured. Running ReflexStance with tiny communication steps instead would converge to the
same limit but inherit the FMU's error and is a statement about the coupling scheme
itself, not an independent check.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from .linear import reference_model
from .signals import Push


def monolithic_reference(stance_params: Mapping[str, float], K: float, B: float, push: Push, t_end: float,
                         dt_out: float = 1e-3, tol: float = 1e-10):
    """(times, theta, omega) of the stance model with the PD moment inside its equation of
    motion, integrated by jitcdde (independent model), outputs at multiples of dt_out."""
    import symengine as se
    from jitcdde import jitcdde, t as t_sym, y

    model = reference_model()
    p = model.params(**{k: v for k, v in stance_params.items() if k in model.DEFAULTS})
    m_p = se.Symbol("M_p")
    x = [y(i) for i in range(6)]
    xd = [y(i, t_sym - p["tau"]) for i in range(6)]
    f = model.rhs_symbolic(p, x, xd, m_p - K * x[4] - B * x[5])
    dde = jitcdde(f, control_pars=[m_p], max_delay=p["tau"], verbose=False)
    dde.compile_C(simplify=False, do_cse=False, verbose=False)
    eq = model.equilibrium(p)
    t_on, t_off = push.onset, push.onset + push.duration
    dde.constant_past(eq.state, time=t_on)
    dde.set_integration_parameters(atol=tol, rtol=tol, first_step=1e-4, min_step=1e-14, max_step=dt_out)
    dde.set_parameters(push.amplitude)
    dde.adjust_diff(shift_ratio=model.JUMP_WIDTH_ONSET)
    n_out = int(round(t_end / dt_out))
    times = np.round(np.arange(n_out + 1) * dt_out, 12)
    states = np.tile(eq.state, (n_out + 1, 1))
    breaks = {t_off} | {b + k * p["tau"] for b in (t_on, t_off) for k in (1, 2)}
    targets = sorted(set(times[times > t_on]) | {round(b, 12) for b in breaks if t_on < b < t_end})
    row = {float(tt): i for i, tt in enumerate(times)}
    on = True
    for target in targets:
        state = model._advance_exactly(dde, target)
        if on and abs(target - t_off) < 1e-12:
            dde.set_parameters(0.0)
            dde.adjust_diff(shift_ratio=model.JUMP_RATIO_OFFSET)
            on = False
        i = row.get(float(target))
        if i is not None:
            states[i] = state
    return times, states[:, 4], states[:, 5]
