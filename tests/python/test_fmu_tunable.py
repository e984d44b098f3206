"""Tunable gains changed mid-run with setReal between steps."""
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

H = 1e-3
PULSE = (10.0, 1.0, 1.1)
K_CHANGE = 2000  # t = 2 s
K_END = 4000


def run_with_change(slave_factory, name, change):
    s = slave_factory(name)
    s.initialize()

    def on_step(k, slave):
        if k == K_CHANGE and change:
            slave.set(**change)

    return s, s.run(0, K_END, H, pulse=PULSE, on_step=on_step)


@pytest.mark.parametrize("change", [dict(kp=150.0), dict(kv=20.0), dict(kf=2e-5), dict(u=0.15)],
                         ids=lambda c: next(iter(c)))
def test_gain_change_at_2s_changes_only_the_future(slave_factory, change):
    base, (t, rows_base) = run_with_change(slave_factory, "base", None)
    tuned, (_, rows_tuned) = run_with_change(slave_factory, "tuned", change)
    name, value = next(iter(change.items()))
    assert tuned.get(name) == [value] and base.get(name) != [value]
    before = t <= K_CHANGE * H + 1e-12
    assert rows_base[before].tobytes() == rows_tuned[before].tobytes(), "changed the past"
    # Afterwards the trajectories part: by more than a solver could explain (all
    # columns, relative to each column's motion after the push).
    motion = np.max(np.abs(rows_base - rows_base[0]), axis=0)
    diff = np.max(np.abs(rows_base[~before] - rows_tuned[~before]), axis=0)
    assert np.any(diff > 1e-3 * motion), f"{change} made no difference: {diff / motion}"


def test_fixed_parameters_cannot_change_mid_run(slave_factory):
    s = slave_factory("fixed")
    s.initialize()
    s.run(0, 100, H)
    for name, value in (("tau", 0.08), ("mass", 70.0), ("SC", 500.0), ("n_legs", 1.0)):
        with pytest.raises(FMICallException):
            s.set(**{name: value})
    assert s.get("tau", "mass", "SC", "n_legs") == [0.05, 80.0, 1000.0, 2.0]
