"""Analytic frequency responses of the linearised stance DDE, from the independent Python
model (tests/python/stance_jitcdde.py: written from the paper, symbolic Jacobians), not from
the FMU, so that a measured response checks the FMU against a second implementation.

Around the upright equilibrium  dx' = A0 dx + A1 dx(t - tau) + b_M M_p + b_ta du_ta + b_sol du_sol
with b_M = c11 e_omega (omega' = c11 M_p + ...) and b_m = (da_m'/de_m) e_{a_m} (du enters the
excitation e_m = u + du_m + ... directly; at e = a the blended time constant is
(tau_ac + tau_da)/2). Hence, for input j,
    H_j(i w) = e_theta^T (i w I - A0 - A1 e^{-i w tau})^{-1} b_j.
"""
from __future__ import annotations

import functools
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np

from .runs import REPO_ROOT

THETA = 4


@functools.lru_cache(maxsize=1)
def reference_model():
    """The module tests/python/stance_jitcdde.py ($REFLEXSTANCE_REFERENCE_MODEL overrides)."""
    path = Path(os.environ.get("REFLEXSTANCE_REFERENCE_MODEL", REPO_ROOT / "tests" / "python" / "stance_jitcdde.py"))
    if not path.is_file():
        raise FileNotFoundError(f"independent reference model not found at {path}: the sine, prts and noise "
                                "experiments compare with tests/python/stance_jitcdde.py of the repository (it needs "
                                "symengine); set REFLEXSTANCE_REFERENCE_MODEL to that file")
    spec = importlib.util.spec_from_file_location("stance_jitcdde", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("stance_jitcdde", module)
    spec.loader.exec_module(module)
    return module


@functools.lru_cache(maxsize=64)
def _linear_system(items: tuple) -> tuple[np.ndarray, np.ndarray, dict, float]:
    import symengine as se

    model = reference_model()
    p = model.params(**dict(items))
    a0, a1 = model.linearization(p)
    c = model.constants(p)
    e, a = se.symbols("e a")
    rate = model.activation_rate(p, e, a, model._SymMath)
    a_eq = model.equilibrium(p).activation
    dadot_de = float(se.diff(rate, e).subs({e: a_eq, a: a_eq}))
    b = {name: np.zeros(6) for name in ("M_p", "du_ta", "du_sol")}
    b["M_p"][5] = c["c11"]
    b["du_ta"][0] = dadot_de
    b["du_sol"][1] = dadot_de
    return a0, a1, b, p["tau"]


def linear_system(**params: float):
    """(A0, A1, {input: b}, tau) of the independent model at the given parameters."""
    return _linear_system(tuple(sorted(params.items())))


def transfer_function(omegas, input_name: str = "M_p", output_index: int = THETA, **params: float) -> np.ndarray:
    """H(i w) from `input_name` to state `output_index` (theta by default) [rad per input unit]."""
    a0, a1, b, tau = linear_system(**params)
    eye = np.eye(6)
    out = []
    for w in np.atleast_1d(np.asarray(omegas, float)):
        m = 1j * w * eye - a0 - a1 * np.exp(-1j * w * tau)
        out.append(np.linalg.solve(m, b[input_name])[output_index])
    return np.array(out)
