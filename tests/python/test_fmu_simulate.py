"""fmpy.simulate_fmu on the packed FMU against the independent jitcdde references.

Tolerances: the reference CSVs are accurate to <= 1.4e-9 of each column's peak
(resources/reference/README.md: tol 1e-12 vs 1e-13). The bounds below (1e-3 of the peak
at the FMU's default tolerance, 1e-5 at tolerance 1e-9) are 3 to 6 orders of magnitude
above that, so a failure is the FMU's error, not the reference's.
"""
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import OUTPUTS, pulse_signal, reference
from reference_cases import CASES

BOUNDS = {None: 1e-3, 1e-9: 1e-5}  # FMU relative tolerance -> allowed error / peak


def run_case(fmu_path, case, tolerance):
    return simulate_fmu(
        str(fmu_path), fmi_type="CoSimulation", stop_time=case.t_end,
        output_interval=case.csv_step, start_values=dict(case.params),
        relative_tolerance=tolerance,
        input=pulse_signal(case.amplitude, case.t_on, case.t_off, case.t_end),
        output=list(OUTPUTS),
    )


def on_reference_grid(result, ref):
    """Rows of the fmpy result at the reference times (all must be present)."""
    t = result["time"]
    idx = np.searchsorted(t, ref["time"] - 1e-9)
    idx = np.minimum(idx, len(t) - 1)
    missing = np.abs(t[idx] - ref["time"]) > 1e-9
    assert not missing.any(), f"no FMU output at t = {ref['time'][missing][:5]}"
    return result[idx]


def test_a_three_row_table_is_the_reference_push(fmu_path):
    """The shortest simulate_fmu call of the push. M_p is a discrete (zero-order hold) input, so fmpy
    holds each row's value until the next row: this table is a 10 N.m push from 1.0 s to
    1.1 s, and the run must be the jitcdde reference pulse."""
    sig = np.array([(0.0, 0.0), (1.0, 10.0), (1.1, 0.0)], dtype=[("time", float), ("M_p", float)])
    res = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=10,
                       output_interval=1e-3, start_values={"kp": 50, "kv": 10}, input=sig,
                       output=["theta", "omega", "F_sol"])
    theta = res["theta"]
    assert np.all(np.isfinite(theta)) and np.all(np.isfinite(res["F_sol"]))
    assert res["time"][-1] == pytest.approx(10.0)
    assert theta[np.argmax(np.abs(theta))] > 0, "a forward (positive) moment tilts forward"
    assert abs(theta[-1]) < 1e-4 and abs(res["omega"][-1]) < 1e-3
    ref = reference(CASES["pulse_kp50_kv10"])
    res = on_reference_grid(res, ref)
    for col in ("theta", "omega", "F_sol"):
        scale = np.max(np.abs(ref[col] - ref[col][0]))
        err = np.max(np.abs(res[col] - ref[col]))
        assert err < BOUNDS[None] * scale, f"{col}: error {err:.3e} vs motion {scale:.3e}"


@pytest.mark.parametrize("tolerance", list(BOUNDS), ids=["default-tol", "tol1e-9"])
@pytest.mark.parametrize("name", list(CASES))
def test_pulse_matches_the_jitcdde_reference(fmu_path, name, tolerance):
    case = CASES[name]
    ref = reference(case)
    res = on_reference_grid(run_case(fmu_path, case, tolerance), ref)
    bound = BOUNDS[tolerance]
    report = []
    for col in OUTPUTS:
        # Compare the motion, i.e. the deviation from the upright equilibrium, so that
        # large constant offsets (forces of ~840 N) do not hide errors.
        scale = np.max(np.abs(ref[col] - ref[col][0]))
        err = np.max(np.abs(res[col] - ref[col]))
        report.append(f"{col}: err {err:.3e}, scale {scale:.3e}, ratio {err / scale:.2e}")
        assert np.all(np.isfinite(res[col])), col
    worst = [r for r, col in zip(report, OUTPUTS)
             if np.max(np.abs(res[col] - ref[col])) > bound * np.max(np.abs(ref[col] - ref[col][0]))]
    assert not worst, f"{name} (tolerance {tolerance}): beyond {bound:g} of the motion:\n" + "\n".join(report)


def test_reference_pulse_sway_is_plausible(fmu_path):
    """The 10 N.m, 0.1 s push at the paper's gains: a sway of a tenth of a degree that peaks a
    few hundred ms after the push and has died out after 10 s."""
    case = CASES["pulse_kp50_kv10"]
    res = run_case(fmu_path, case, None)
    theta, t = res["theta"], res["time"]
    i = int(np.argmax(np.abs(theta)))
    assert 0.03 < math.degrees(theta[i]) < 0.5, f"peak sway {math.degrees(theta[i])} deg"
    assert case.t_on + 0.1 < t[i] < case.t_on + 1.0
    assert np.max(np.abs(theta[t <= case.t_on])) < 1e-12, "upright until the push"
    assert abs(theta[-1]) < 1e-4
    # It oscillates (the rightmost roots are complex): several sign changes after the push.
    after = theta[t > case.t_off]
    crossings = np.count_nonzero(np.diff(np.sign(after[np.abs(after) > 1e-7])))
    assert crossings >= 6


def test_clonus_case_switches_a_muscle_off(fmu_path):
    """Case (c) must really exercise the boundary conditions: the activation reaches the
    floor, and the FMU follows the reference there."""
    case = CASES["clonus_kp200_kv20"]
    ref = reference(case)
    assert min(ref["a_ta"].min(), ref["a_sol"].min()) < 1e-3, "the reference case lost its point"
    res = on_reference_grid(run_case(fmu_path, case, 1e-9), ref)
    for col in ("a_ta", "a_sol"):
        assert res[col].min() == pytest.approx(ref[col].min(), abs=1e-4)
        assert res[col].min() > 0.0
