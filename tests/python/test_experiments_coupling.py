"""ReflexStance coupled with the pythonfmu exoskeleton FMU (PD: M = push - K theta - B omega)
through fmpy's SSP support, a Python master with FMU-state rollback, and libcosim, against
the monolithic reference: the independent jitcdde model with the PD moment in its equation
of motion (no hold, no exchange delay)."""
import zipfile

import numpy as np
import pytest

import experiments_support  # noqa: F401
from reflexstance import coupling, exoskeleton
from reflexstance.fmu import run

K, B = 600.0, 100.0
PUSH = coupling.Push(10.0, 1.0, 0.1)
STANCE = dict(kp=60.0, kv=12.0)  # not the defaults: the SSP parameter bindings must arrive
T_END = 5.0
STEPS = (0.02, 0.01, 0.005)


@pytest.fixture(scope="module")
def exo_fmu(tmp_path_factory):
    return exoskeleton.build(tmp_path_factory.mktemp("exo"))


@pytest.fixture(scope="module")
def ssp(fmu_path, exo_fmu, tmp_path_factory):
    return coupling.write_ssp(tmp_path_factory.mktemp("ssp") / "stance_exo.ssp", fmu_path, exo_fmu, STANCE,
                              dict(K=K, B=B, **PUSH.exo_parameters()), T_END)


@pytest.fixture(scope="module")
def reference():
    times, theta, _ = coupling.monolithic_reference(STANCE, K, B, PUSH, T_END, dt_out=0.00125)
    return times, theta


def errors(reference, simulate):
    return [coupling.coupling_error(simulate(h), *reference) for h in STEPS]


def assert_first_order(errs):
    ratios = [a / b for a, b in zip(errs, errs[1:])]
    assert all(1.8 < r < 2.2 for r in ratios), (errs, ratios)


def test_ssp_archive_layout(ssp):
    with zipfile.ZipFile(ssp) as z:
        assert set(z.namelist()) == {"SystemStructure.ssd", "resources/ReflexStance.fmu", "resources/AnkleExo.fmu"}
    from fmpy.ssp.ssd import read_ssd
    read_ssd(str(ssp), validate=True)  # SSP 1.0 schema


def test_ssp_with_zero_gains_is_the_uncoupled_push(fmu_path, exo_fmu, tmp_path):
    """With K = B = 0 the exo only passes the push on: fmpy's SSP run must equal the FMU
    driven directly (which also shows the stance parameters of the SSD were applied)."""
    ssp0 = coupling.write_ssp(tmp_path / "zero.ssp", fmu_path, exo_fmu, STANCE, dict(K=0.0, B=0.0, **PUSH.exo_parameters()),
                              T_END)
    h = 0.01
    coupled = coupling.simulate_ssp_fmpy(ssp0, T_END, h)
    direct = run(T_END, h, inputs={"M_p": lambda t: np.where((t >= 1.0 - 1e-9) & (t < 1.1 - 1e-9), 10.0, 0.0)},
                 params=STANCE, fmu=fmu_path, tolerance=None)
    assert np.max(np.abs(coupled.theta - direct["theta"])) < 1e-9 * np.max(np.abs(direct["theta"])) + 1e-12
    default_kp = run(T_END, h, inputs={"M_p": lambda t: np.where((t >= 1.0 - 1e-9) & (t < 1.1 - 1e-9), 10.0, 0.0)},
                     fmu=fmu_path, tolerance=None)
    assert np.max(np.abs(coupled.theta - default_kp["theta"])) > 1e-5, "kp, kv of the SSD made a difference"


def test_fmpy_ssp_converges_to_the_monolithic_system(ssp, reference):
    errs = errors(reference, lambda h: coupling.simulate_ssp_fmpy(ssp, T_END, h))
    assert_first_order(errs)  # Jacobi exchange + zero-order hold: first order
    assert errs[-1] < 0.02 * np.max(np.abs(reference[1]))


def test_libcosim_converges_to_the_monolithic_system(ssp, reference):
    errs = errors(reference, lambda h: coupling.simulate_libcosim(ssp, T_END, h))
    assert_first_order(errs)
    assert errs[-1] < 0.02 * np.max(np.abs(reference[1]))


def test_python_master_converges_and_rollback_refines_where_needed(fmu_path, exo_fmu, reference):
    fixed = errors(reference, lambda h: coupling.master(fmu_path, exo_fmu, STANCE, K, B, PUSH, T_END, h))
    assert_first_order(fixed)
    adaptive = coupling.master(fmu_path, exo_fmu, STANCE, K, B, PUSH, T_END, h_max=0.02, h_min=0.02 / 64,
                               tolerance=0.01)
    assert adaptive.rejected > 0 and min(adaptive.steps) < 0.02 and max(adaptive.steps) == pytest.approx(0.02)
    assert coupling.coupling_error(adaptive, *reference) < fixed[0] / 4
    # Rolled-back steps leave no trace: the accepted times are increasing multiples of h_min.
    assert np.all(np.diff(adaptive.time) > 0)


def test_exoskeleton_reduces_peak_sway(fmu_path, exo_fmu, reference):
    alone = coupling.no_exoskeleton(fmu_path, STANCE, PUSH, T_END, 0.005)
    with_exo = coupling.master(fmu_path, exo_fmu, STANCE, K, B, PUSH, T_END, 0.005)
    peak_alone = np.max(np.abs(alone["theta"]))
    assert np.max(np.abs(with_exo.theta)) < 0.9 * peak_alone
    assert np.max(np.abs(reference[1])) < 0.9 * peak_alone


def test_jacobi_error_is_three_times_gauss_seidel(fmu_path, exo_fmu, ssp, reference):
    """The exchange acts as a delay in the PD loop. The Python master (Gauss-Seidel) holds
    M(t_k) over [t_k, t_k+1): a mean lag of h/2. fmpy's and libcosim's Jacobi loops hand
    the exo theta(t_k-1) for that step: 3h/2. A first-order error proportional to the lag
    makes the ratio 3."""
    h = 0.01
    gauss_seidel = coupling.coupling_error(coupling.master(fmu_path, exo_fmu, STANCE, K, B, PUSH, T_END, h), *reference)
    jacobi = coupling.coupling_error(coupling.simulate_ssp_fmpy(ssp, T_END, h), *reference)
    assert 2.6 < jacobi / gauss_seidel < 3.4
