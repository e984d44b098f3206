"""The packed FMU beyond the paper's parameters, against the
independent jitcdde model of stance_jitcdde.py.
"""
import numpy as np
import pytest

import stance_jitcdde as independent


def envelope_rate(times, theta, t_start):
    """Slope of log|theta| through the extrema after t_start, [1/s]."""
    peaks = [i for i in range(1, len(theta) - 1)
             if times[i] > t_start and abs(theta[i]) >= abs(theta[i - 1]) and abs(theta[i]) > abs(theta[i + 1])]
    return np.polyfit(times[peaks], np.log(np.abs(theta[peaks])), 1)[0]


def test_no_root_where_the_excitation_sits_on_its_clip(slave_factory):
    """At u = 1 the excitation sits on its clip: a reflex can lower it and not raise it, so the
    root of the reflexes acting both ways (-1.0394) does not describe the motion and lambda_re
    is NaN with a warning; the independent simulation decays at about -0.78 1/s. Next to the clip (u = 0.999, a push
    small enough to stay off it) the reported root is the decay."""
    push, t_end, dt = independent.Pulse(1.0, 0.2, 0.3), 6.0, 1e-3
    slave = slave_factory("clip")
    slave.initialize(u=1.0)
    n = len(slave.messages)
    assert np.isnan(slave.get("lambda_re")[0])  # fmi2Warning: fmpy raises only for errors
    assert any(status == 1 and "exactly on its upper clip 1" in m for status, _, m in slave.messages[n:]), slave.messages[n:]
    # The independent linearisation refuses the kink as well.
    with pytest.raises(ValueError, match="kink"):
        independent.characteristic_roots(independent.params(u=1.0))

    times, states = independent.simulate(independent.params(u=1.0), push, t_end, dt)
    at_clip = envelope_rate(times, states[:, 4], 1.0)

    near = slave_factory("near")
    near.initialize(u=0.999)
    reported = near.get("lambda_re")[0]
    times, states = independent.simulate(independent.params(u=0.999), push, t_end, dt)
    assert np.max(np.abs(states[:, 4])) * 50.0 * 0.04 < 1e-3, "the push must stay off the clip"
    assert envelope_rate(times, states[:, 4], 1.0) == pytest.approx(reported, abs=2e-3)
    # At the clip the decay is not the reported root's of the side that acts near it.
    assert abs(at_clip - reported) > 0.1, (at_clip, reported)
