"""The independent Python model itself (no FMU): it reproduces the paper's numbers, and the
committed reference CSVs are what make_reference.py produces."""
import numpy as np
import pytest

import stance_jitcdde as model
from fmu_helpers import reference
from reference_cases import CASES, KP1000_ROOT, PAPER_ROOT


def test_equilibrium_matches_the_paper():
    eq = model.equilibrium(model.params())
    assert eq.l_ce_normalised == pytest.approx(0.09362, abs=5e-6)  # docs/model.md §4
    assert eq.l_ce == pytest.approx(0.02856, abs=5e-6)
    assert eq.f_se == pytest.approx(840.4, abs=0.05)
    assert eq.activation == 0.1


def test_rightmost_roots_and_fold():
    root = model.characteristic_roots(model.params())[0]
    assert root == pytest.approx(PAPER_ROOT, abs=1e-4)
    root = model.characteristic_roots(model.params(kp=1000.0))[0]
    assert root == pytest.approx(KP1000_ROOT, abs=1e-4)
    assert model.fold_gain(model.params()) == pytest.approx(11.7, abs=0.05)  # paper, Sect. 3
    assert model.static_ankle_stiffness(model.params(kp=model.fold_gain(model.params()))) == pytest.approx(0.0, abs=1e-6)


def test_reference_csv_is_reproduced_and_decays_at_the_root():
    case = CASES["pulse_kp50_kv10"]
    p = model.params(**case.params)
    times, states = model.simulate(p, model.Pulse(case.amplitude, case.t_on, case.t_off),
                                   case.t_end, 1e-3, atol=1e-10, rtol=1e-10)
    ref = reference(case)
    assert np.array_equal(times, ref["time"])
    out = model.outputs(p, states)
    for col in ("theta", "omega", "a_ta", "F_sol", "M_mus"):
        scale = np.max(np.abs(ref[col] - ref[col][0]))
        assert np.max(np.abs(out[col] - ref[col])) < 1e-6 * scale, col
    sigma, omega = model.fit_damped_oscillation(times, states[:, 4], 6.0, 9.5)
    root = model.characteristic_roots(p)[0]
    assert sigma == pytest.approx(root.real, rel=1e-4) and omega == pytest.approx(root.imag, rel=1e-4)
