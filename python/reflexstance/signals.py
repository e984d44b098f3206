"""Perturbation signals, one value per communication step (the FMU holds each over its step).

- `rectangle`: a push of `amplitude` on [onset, onset + duration) (duration = inf: a step).
- `sine`: amplitude sin(2 pi f t) sampled at the step starts.
- `prts`: pseudo-random ternary sequence of length 3^n - 1 (242 for the 5-stage register
  posture labs use, e.g. Peterka 2002) from a linear feedback shift register over GF(3);
  states map 0 -> 0, 1 -> +1, 2 -> -1, which gives a zero-mean, inverse-repeat sequence
  (second half = minus the first) whose power sits on the odd harmonics of its period only.
- `band_limited_noise`: Gaussian white noise through a zero-phase Butterworth low-pass.

`Push` is the rectangular push as FMU parameters (the exoskeleton's and the pendulum bodies'
push_amplitude, push_onset, push_duration) and as a function of time, for the masters.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

#: How far a time may lie from a push edge and still count as on it [s]: edges are
#: communication points, reached as sums or multiples of the step.
EDGE_TOLERANCE = 1e-9


@dataclass
class Push:
    """A push of `amplitude` [N.m] (for the two-segment body, a force [N]) on [onset, onset +
    duration) [s]. The default is the paper's reference push: 10 N.m for 0.1 s at 1 s."""

    amplitude: float = 10.0
    onset: float = 1.0
    duration: float = 0.1

    @property
    def edges(self) -> tuple[float, float]:
        return self.onset, self.onset + self.duration

    def parameters(self, amplitude: str = "push_amplitude") -> dict:
        """The push as the parameters of a body or exoskeleton FMU that makes it itself."""
        return {amplitude: self.amplitude, "push_onset": self.onset, "push_duration": self.duration}

    # `parameters()` under the names the exoskeleton's and the pendulum's masters call it by.
    exo_parameters = pendulum_parameters = parameters

    def at(self, t: float) -> float:
        """The push at time t [s] (an edge within EDGE_TOLERANCE counts as reached)."""
        on = self.onset - EDGE_TOLERANCE <= t < self.onset + self.duration - EDGE_TOLERANCE
        return self.amplitude if on else 0.0

    def on_steps(self, starts: np.ndarray) -> np.ndarray:
        """The push held over the communication steps starting at `starts` (`rectangle`)."""
        return rectangle(starts, self.amplitude, self.onset, self.duration)


def rectangle(starts: np.ndarray, amplitude: float, onset: float, duration: float) -> np.ndarray:
    h = starts[1] - starts[0] if len(starts) > 1 else 1.0
    # Compare step indices, not floats: the edges are communication points.
    k = np.round(starts / h)
    k_on = round(onset / h)
    on = k >= k_on
    if np.isfinite(duration):
        on &= k < k_on + round(duration / h)
    return np.where(on, amplitude, 0.0)


def sine(starts: np.ndarray, amplitude: float, frequency: float, onset: float = 0.0) -> np.ndarray:
    return np.where(starts >= onset, amplitude * np.sin(2 * np.pi * frequency * (starts - onset)), 0.0)


def _gf3_period(taps: tuple[int, ...]) -> int:
    """Period of x_k = sum taps[i] x_{k-1-i} (mod 3) from the state 0..01."""
    n = len(taps)
    state = (0,) * (n - 1) + (1,)
    start = state
    for period in range(1, 3 ** n):
        new = sum(t * s for t, s in zip(taps, reversed(state))) % 3
        state = state[1:] + (new,)
        if state == start:
            return period
    return 0


def maximal_gf3_taps(stages: int) -> tuple[int, ...]:
    """The first (in lexicographic order) feedback taps whose sequence has the maximal
    period 3^stages - 1, found by running the register (no table of polynomials needed)."""
    for taps in itertools.product(range(3), repeat=stages):
        if taps[-1] != 0 and _gf3_period(taps) == 3 ** stages - 1:
            return taps
    raise ValueError(f"no maximal-length GF(3) register with {stages} stages")


def prts_sequence(stages: int = 5) -> np.ndarray:
    """One period (3^stages - 1 values in {-1, 0, +1}) of the PRTS."""
    taps = maximal_gf3_taps(stages)
    state = [0] * (stages - 1) + [1]
    out = []
    for _ in range(3 ** stages - 1):
        new = sum(t * s for t, s in zip(taps, reversed(state))) % 3
        state = state[1:] + [new]
        out.append(new)
    seq = np.array([0.0, 1.0, -1.0])[out]
    half = len(seq) // 2
    # A maximal sequence over GF(3) is inverse-repeat only for a suitable starting phase;
    # rotate to one (there always is one, shifted by half a period from the -1 multiple).
    for shift in range(len(seq)):
        rolled = np.roll(seq, -shift)
        if np.array_equal(rolled[half:], -rolled[:half]):
            return rolled
    raise AssertionError("maximal GF(3) sequence without the inverse-repeat property")


def prts(starts: np.ndarray, amplitude: float, state_duration: float, stages: int = 5,
         onset: float = 0.0) -> np.ndarray:
    """PRTS of `amplitude` holding each state for `state_duration` (a multiple of the step)."""
    h = starts[1] - starts[0]
    per_state = round(state_duration / h)
    if per_state < 1 or abs(per_state * h - state_duration) > 1e-9:
        raise ValueError(f"PRTS state duration {state_duration} is not a multiple of the step {h}")
    seq = prts_sequence(stages)
    k = np.round((starts - onset) / h).astype(int)
    idx = np.where(k >= 0, (k // per_state) % len(seq), 0)
    return np.where(k >= 0, amplitude * seq[idx], 0.0)


def band_limited_noise(starts: np.ndarray, rms: float, cutoff: float, seed: int = 0,
                       order: int = 4) -> np.ndarray:
    """Gaussian noise with standard deviation `rms`, low-passed at `cutoff` [Hz]."""
    from scipy.signal import butter, sosfiltfilt

    h = starts[1] - starts[0]
    rng = np.random.default_rng(seed)
    white = rng.standard_normal(len(starts))
    sos = butter(order, cutoff, fs=1.0 / h, output="sos")
    coloured = sosfiltfilt(sos, white)
    return rms * coloured / np.std(coloured)
