"""The two SSP runners of reflexstance.ssp give a row at every communication point 0, h, ..,
t_end, each holding the values at that time: checked on the exoskeleton system with zero
gains, where the exo only passes the push on and the coupled stance must equal the stance
FMU driven directly, row for row (a row shifted by one step, or a missing last row, would
differ by the sway of one step)."""
import numpy as np
import pytest

import experiments_support  # noqa: F401
from reflexstance import coupling, exoskeleton, ssp
from reflexstance.fmu import run
from reflexstance.signals import Push

PUSH = Push(10.0, 0.5, 0.1)
STANCE = dict(kp=60.0, kv=12.0)
T_END, H = 2.0, 0.01
N = round(T_END / H)


@pytest.fixture(scope="module")
def zero_gains(fmu_path, tmp_path_factory):
    exo = exoskeleton.build(tmp_path_factory.mktemp("exo"))
    return coupling.write_ssp(tmp_path_factory.mktemp("ssp") / "zero.ssp", fmu_path, exo, STANCE,
                              dict(K=0.0, B=0.0, **PUSH.exo_parameters()), T_END)


@pytest.fixture(scope="module")
def direct(fmu_path):
    return run(T_END, H, inputs={"M_p": PUSH.on_steps}, params=STANCE, fmu=fmu_path, tolerance=None)


@pytest.mark.parametrize("runner", [coupling.simulate_ssp_fmpy, coupling.simulate_libcosim], ids=["fmpy", "libcosim"])
def test_every_communication_point_once_with_its_own_values(runner, zero_gains, direct):
    coupled = runner(zero_gains, T_END, H)
    np.testing.assert_array_equal(coupled.time, np.arange(N + 1) * H)
    assert coupled.time[-1] == pytest.approx(T_END)
    peak = np.max(np.abs(direct["theta"]))
    assert peak > 1e-3
    np.testing.assert_allclose(coupled.theta, direct["theta"], rtol=0, atol=1e-9 * peak)
    # the exo's moment is the push at each row's time (its t_now: the time reached)
    np.testing.assert_array_equal(coupled.torque, [PUSH.at(t) for t in coupled.time])


def test_libcosimpy_drops_the_last_sample_of_a_request_from_step_zero(zero_gains):
    """Why ssp.simulate_libcosim reads step 0 alone: libcosimpy 0.0.6 counts the slots whose
    step number is 0 as unfilled, so asking for the n + 1 samples of steps 0 .. n returns the
    first n. If a later libcosimpy returns all n + 1, this fails and the workaround can go."""
    import shutil
    import tempfile
    import zipfile

    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    work = tempfile.mkdtemp()
    try:
        with zipfile.ZipFile(zero_gains) as z:
            z.extractall(work)
        execution = CosimExecution.from_ssp_file(work, step_size=round(H * 1e9))
        index = {info.name.decode(): info.index for info in execution.slave_infos()}[coupling.STANCE]
        ref = {v.name.decode(): v.reference for v in execution.slave_variables(index)}["theta"]
        observer = CosimObserver.create_time_series(buffer_size=N + 10)
        execution.add_observer(observer)
        observer.start_time_series(index, ref, CosimVariableType.REAL)
        assert execution.step(N)
        _, steps, _ = observer.time_series_real_samples(index, ref, from_step=0, sample_count=N + 1)
        assert list(steps) == list(range(N))
        _, steps, _ = observer.time_series_real_samples(index, ref, from_step=1, sample_count=N)
        assert list(steps) == list(range(1, N + 1))
    finally:
        shutil.rmtree(work, ignore_errors=True)


def test_a_grid_that_misses_t_end_is_refused(zero_gains):
    for runner in (ssp.simulate_fmpy, ssp.simulate_libcosim):
        with pytest.raises(ValueError, match="not a positive multiple"):
            runner(zero_gains, 1.005, 0.01 * 1.3, [(coupling.STANCE, "theta")])
