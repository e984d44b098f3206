"""Replicated noisy recordings for the calibration of the identification's confidence
intervals: one PRTS perturbation, many draws of sensor noise on theta (white, at a given
signal-to-noise ratio) and motor noise on du_ta, du_sol (independent, low-passed white
noise held per sample), simulated by the native core (_native.simulate_recordings, the
fits' own integrator; the noise-free recovery tests use the independent jitcdde model).
"""
from __future__ import annotations

import numpy as np

from reflexstance import _native, signals

TRUTH = dict(u=0.1, kp=60.0, kv=12.0, tau=0.09)
H = 0.01            # [s] sample interval (100 Hz)
STATE_DURATION = 0.05  # [s] PRTS state: 80 states -> 4 s period
AMPLITUDE = 0.01    # [N.m]: theta ~ 1e-5 rad, inside linear_sway_limit
DURATION = 80.0     # [s]: long against the motor-noise sway's ~2 s correlation time (40 s under-covers)
SNR_DB = 20.0
#: Motor noise on du_ta, du_sol [-], low-passed at 2 Hz: its sway is ~0.3 of the stimulus'.
MOTOR_RMS = 1.2e-6


def stimulus(duration=DURATION, amplitude=AMPLITUDE, stages=4):
    t = np.round(np.arange(0.0, duration + H / 2, H), 10)
    return t, signals.prts(t, amplitude, STATE_DURATION, stages=stages)


def motor_noise(n, rms, seed, cutoff=2.0):
    t = np.arange(n) * H
    return (signals.band_limited_noise(t, rms, cutoff, seed=seed),
            signals.band_limited_noise(t, rms, cutoff, seed=seed + 100_000))


def replicates(count, motor_rms=MOTOR_RMS, snr_db=SNR_DB, truth=TRUTH, seed=0, duration=DURATION,
               amplitude=AMPLITUDE):
    """(t, m_p, [theta with noise per replicate], noise-free theta)."""
    t, m_p = stimulus(duration, amplitude)
    start = list(truth.items())
    clean = np.frombuffer(_native.simulate_recording(start, t.tolist(), m_p.tolist(), [], 1e-9,
                                                     1e-5)[0]).reshape(-1, 6)[:, 4]
    sigma = np.std(clean) * 10 ** (-snr_db / 20)
    out = []
    rng = np.random.default_rng(seed)
    for k in range(count):
        if motor_rms > 0:
            du_ta, du_sol = motor_noise(len(t), motor_rms, seed + k)
            raw = _native.simulate_recording(start, t.tolist(), m_p.tolist(), [], 1e-9, 1e-5,
                                             du_ta.tolist(), du_sol.tolist())[0]
            theta = np.frombuffer(raw).reshape(-1, 6)[:, 4].copy()
        else:
            theta = clean.copy()
        out.append(theta + sigma * rng.standard_normal(len(t)))
    return t, m_p, out, clean
