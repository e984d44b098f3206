"""The sweep's summaries computed in the native core (reflex_sim::push_summary through
`_native.pulse_rows` and `pulse_row`) against the Python measures (reflexstance.measures and
experiments.push_summary, scipy's least squares started from six phases): on a grid that
settles, oscillates (clonus), falls and is refused, every column is equal but the two fitted
ones, which agree to 1e-8 where the fit is good and 1e-6 where it is poor; there, the
independent least-squares cost of both answers is the same to 1e-9. The fit alone recovers a
known damped cosine with noise as scipy does.

Needs the native module (tests/run.sh runs it in .venv-native).
"""
import math

import numpy as np
import pytest

try:
    from reflexstance import _native, native  # noqa: F401
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error}); tests/run.sh runs this file in .venv-native",
                allow_module_level=True)

from reflexstance import experiments, frames, measures, sweep
from reflexstance.runs import plan

GRID = [(tau, kp, kv) for tau in (0.05, 0.08) for kp in np.linspace(20, 260, 9) for kv in np.linspace(3, 30, 6)] \
    + [(0.05, 1000.0, 10.0), (-0.05, 50.0, 10.0), (1.5, 50.0, 10.0)]
FITTED = ("sigma_fit", "omega_fit")


@pytest.fixture(scope="module")
def rows():
    return sweep.native_rows(GRID, threads=2), sweep.native_rows(GRID, threads=2, summaries="python")


def test_every_column_equals_the_python_summaries_but_the_fit(rows):
    native_rows, python_rows = rows
    statuses = [r["status"] for r in native_rows]
    assert {"settled", "clonus", "fell"} <= set(statuses)
    assert sum(s.startswith("error") for s in statuses) == 2  # tau < 0 and tau beyond the 1 s history: refused, with the reason
    for n, p in zip(native_rows, python_rows):
        assert list(n) == list(p) == list(sweep.COLUMNS)
        for key in sweep.COLUMNS:
            if key not in FITTED:
                assert frames.same_value(n[key], p[key]), (key, n, p)
        assert math.isnan(n["sigma_fit"]) == math.isnan(p["sigma_fit"]), (n, p)


def _cost(t, y, sigma, omega):
    """The least-squares cost of the best A e^{sigma t} cos(omega t + phi) at (sigma, omega)."""
    dt = t - t[0]
    basis = np.column_stack([np.exp(sigma * dt) * np.cos(omega * dt), np.exp(sigma * dt) * np.sin(omega * dt)])
    coefficients, *_ = np.linalg.lstsq(basis, y, rcond=None)
    r = basis @ coefficients - y
    return float(r @ r)


def test_the_fitted_decay_agrees_with_scipys_where_it_is_good_and_costs_the_same_where_it_is_not():
    n, values, _ = plan(8.0, 2e-3, experiments.push_input(1.0, 0.1, 1.0), ())
    grid = [(0.05, kp, kv) for kp in np.linspace(30, 140, 6) for kv in np.linspace(6, 30, 5)]
    runs = native.run_plan_many(n, 2e-3, values, [dict(kp=kp, kv=kv, tau=tau) for tau, kp, kv in grid], ("theta",),
                                1e-9, 2)
    fitted = 0
    for (tau, kp, kv), run in zip(grid, runs):
        s = experiments.push_summary("pulse", run, 1.0, 0.1, 1.0, 8.0, 2e-3, dict(kp=kp, kv=kv, tau=tau), out=None)
        if "sigma_fit" not in s:
            continue
        fitted += 1
        _, _, sigma, omega, _, _, rms = _native.fit_decay(run["theta"].tolist(), 0.0, 2e-3, s["fit_t_start"],
                                                          s["fit_t_stop"], False)
        good = s["fit_rms_residual"] < 1e-2
        assert sigma == pytest.approx(s["sigma_fit"], rel=1e-8 if good else 1e-6)
        assert omega == pytest.approx(s["omega_fit"], rel=1e-8 if good else 1e-6)
        assert rms == pytest.approx(s["fit_rms_residual"], rel=1e-7)
        t, y = run.time, run["theta"]
        window = (t >= s["fit_t_start"]) & (t <= s["fit_t_stop"])
        ours, scipys = _cost(t[window], y[window], sigma, omega), _cost(t[window], y[window], s["sigma_fit"],
                                                                        s["omega_fit"])
        assert ours == pytest.approx(scipys, rel=1e-9), (kp, kv)
    assert fitted >= 15


@pytest.mark.parametrize("offset", [False, True])
def test_a_noisy_damped_cosine_is_fitted_as_scipy_fits_it(offset):
    rng = np.random.default_rng(3)
    h, t = 2e-3, np.arange(4001) * 2e-3
    y = 1e-3 * np.exp(-0.7 * (t - 2.0)) * np.cos(5.1 * (t - 2.0) + 1.3) + (2e-4 if offset else 0.0)
    y += 2e-6 * rng.standard_normal(len(t))
    ref = measures.fit_decay(t, y, 2.0, 7.5, offset=offset)
    sigma_env, omega_cross, sigma, omega, amplitude, _, rms = _native.fit_decay(y.tolist(), 0.0, h, 2.0, 7.5, offset)
    assert sigma == pytest.approx(ref.sigma, rel=1e-7) and omega == pytest.approx(ref.omega, rel=1e-8)
    assert amplitude == pytest.approx(ref.amplitude, rel=1e-7) and rms == pytest.approx(ref.rms_residual, rel=1e-7)
    assert sigma == pytest.approx(-0.7, rel=1e-2) and omega == pytest.approx(5.1, rel=1e-3)
    assert sigma_env == pytest.approx(ref.sigma_envelope, rel=1e-6)
    assert omega_cross == pytest.approx(ref.omega_crossings, rel=1e-12)


def test_no_oscillation_is_refused_with_the_reason():
    with pytest.raises(ValueError, match="fewer than 3 zero crossings"):
        _native.fit_decay(np.exp(-np.arange(1000) * 1e-3).tolist(), 0.0, 1e-3, 0.0, 0.9, False)
    with pytest.raises(ValueError, match="holds only 11 samples"):
        _native.fit_decay([0.0] * 1000, 0.0, 1e-3, 0.0, 0.01, False)
