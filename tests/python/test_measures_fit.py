"""measures.fit_decay on signals whose decay rate and frequency are known exactly: the fit
(with its exact Jacobian) recovers them, with and without a settled offset, on noise-free
and slightly noisy samples."""
import numpy as np
import pytest

import experiments_support  # noqa: F401
from reflexstance import measures


@pytest.mark.parametrize("offset", [0.0, 3e-3])
@pytest.mark.parametrize("sigma,omega,phase", [(-0.6, 2.8, 0.3), (-2.3, 10.4, 2.9), (-0.05, 1.9, 5.5)])
def test_a_damped_cosine_is_recovered(sigma, omega, phase, offset):
    t = np.arange(0.0, 8.0, 2e-3)
    y = 1e-3 * np.exp(sigma * (t - 2.0)) * np.cos(omega * (t - 2.0) + phase) + offset
    fit = measures.fit_decay(t, y, 2.0, 8.0, offset=offset != 0.0)
    assert fit.sigma == pytest.approx(sigma, rel=1e-9, abs=1e-11)
    assert fit.omega == pytest.approx(omega, rel=1e-9)
    assert fit.rms_residual < 1e-9


def test_noise_moves_the_fit_by_about_its_size():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 8.0, 2e-3)
    y = 1e-3 * np.exp(-0.7 * t) * np.cos(3.0 * t + 1.0) + 1e-7 * rng.standard_normal(t.size)
    fit = measures.fit_decay(t, y, 0.0, 8.0)
    assert fit.sigma == pytest.approx(-0.7, rel=1e-3)
    assert fit.omega == pytest.approx(3.0, rel=1e-3)
    assert 1e-5 < fit.rms_residual < 1e-3
