"""reflexstance.identify on noise-free recordings of the independent jitcdde model
(identify_recordings.py) at parameter sets drawn at random in the physiological ranges:
the true values come back to ~1e-5 relative (time domain: all five reflex parameters with
the EMG columns; frequency domain: kp, kv, tau from a PRTS inside the linear range), and the
sensitivities the time-domain fit uses agree with central differences of whole runs.

Needs the native module (tests/run.sh: .venv-native) and jitcdde."""
import numpy as np
import pytest

try:
    from reflexstance import _native, identify, signals
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error})", allow_module_level=True)

import identify_recordings as recordings

H = 0.01


def random_sets(count, seed):
    """Stable sets: tau 0.05-0.2 s, u 0.05-0.2, kp 30-90 1/m, kv 5-20 s/m, kf +-1e-4 1/N
    (around the paper's u = 0.1, kp = 50, kv = 10, kf = 0, tau = 0.05..0.1)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        p = dict(tau=rng.uniform(0.05, 0.2), u=rng.uniform(0.05, 0.2), kp=rng.uniform(30, 90),
                 kv=rng.uniform(5, 20), kf=rng.uniform(-1e-4, 1e-4))
        if _native.roots(list(p.items()), 1)[0][0] < -0.3:  # decays within the record
            out.append(p)
    return out


@pytest.mark.parametrize("truth", random_sets(2, seed=2026), ids=lambda p: f"tau{p['tau']:.3f}")
def test_time_domain_recovers_all_reflex_parameters_from_jitcdde(truth):
    t = np.round(np.arange(0.0, 30.0 + H / 2, H), 10)
    m_p = signals.prts(t, 2.0, 0.1, stages=4)
    states = recordings.record(truth, t, m_p)
    rec = identify.Recording.from_arrays(t, m_p, states[:, 4], a_ta=states[:, 0], a_sol=states[:, 1])
    result = identify.fit(rec, fit=("u", "kp", "kv", "kf", "tau"), baseline=False)
    assert result.converged, result.reason
    for name, value in truth.items():
        assert result.value(name) == pytest.approx(value, rel=1e-5), (name, result.estimates[name])
    assert result.vaf > 99.99


@pytest.mark.parametrize("truth", random_sets(2, seed=7), ids=lambda p: f"tau{p['tau']:.3f}")
def test_frequency_domain_recovers_gains_and_delay_from_jitcdde(truth):
    fixed = {k: truth[k] for k in ("u", "kf")}
    t, m_p = signals.design_stimulus("prts", truth, h=H, periods=14, state_duration=0.05, stages=4, fraction=0.01)
    states = recordings.record(truth, t, m_p, atol=1e-16)
    rec = identify.Recording.from_arrays(t, m_p, states[:, 4])
    result = identify.fit(rec, fit=("kp", "kv", "tau"), fixed=fixed, method="frequency")
    assert result.converged, result.reason
    for name in ("kp", "kv", "tau"):
        assert result.value(name) == pytest.approx(truth[name], rel=1e-4), (name, result.estimates[name])
    # The baseline fits the same FRF; the stance model, which generated it, fits it better.
    assert result.baseline["stance_model_frf_vaf"] > result.baseline["frf_vaf"]


def test_sensitivities_equal_central_differences():
    p = dict(u=0.12, kp=55.0, kv=14.0, kf=-5e-5, tau=0.11)
    t = np.round(np.arange(0.0, 12.0 + H / 2, H), 10)
    m_p = signals.prts(t, 3.0, 0.1, stages=4)
    which = ["u", "kp", "kv", "kf", "tau"]
    raw, sens, _ = _native.simulate_recording(list(p.items()), t.tolist(), m_p.tolist(), which, 1e-10, 3e-3)
    s = np.frombuffer(sens).reshape(len(t), len(which), 6)
    for j, name in enumerate(which):
        h = 1e-5 * abs(p[name])
        runs = []
        for sign in (1, -1):
            q = dict(p)
            q[name] += sign * h
            runs.append(np.frombuffer(_native.simulate_recording(list(q.items()), t.tolist(), m_p.tolist(), [], 1e-11,
                                                                 3e-3)[0]).reshape(-1, 6))
        fd = (runs[0] - runs[1]) / (2 * h)
        for state in (0, 4):  # a_ta and theta
            scale = np.max(np.abs(s[:, j, state]))
            assert np.max(np.abs(fd[:, state] - s[:, j, state])) < 1e-5 * scale, (name, state)
