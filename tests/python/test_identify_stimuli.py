"""The stimulus designer (reflexstance.signals.design_stimulus, write_input_table): PRTS of
80 and 242 states and multisines whose sway stays inside the model's linear range; the
input table read back and run through the FMU's simulation (reflexstance.simulate) gives
the run the identification simulates (its own integrator); and each stimulus, noise-free,
gives back kp, kv, tau in the frequency domain."""
import numpy as np
import pytest

try:
    import reflexstance
    from reflexstance import _native, identify, signals
    from reflexstance.measures import linear_sway_limit
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error})", allow_module_level=True)

TRUTH = dict(u=0.1, kp=45.0, kv=11.0, tau=0.1)
H = 0.01


@pytest.mark.parametrize("kind,options", [("prts", dict(stages=4, state_duration=0.05, periods=12)),
                                          ("prts", dict(stages=5, state_duration=0.05, periods=5)),
                                          ("multisine", dict(period=5.0, f_min=0.1, f_max=4.0, periods=10))],
                         ids=["prts80", "prts242", "multisine"])
def test_designed_stimulus_stays_linear_runs_in_the_fmu_and_identifies(kind, options, tmp_path):
    t, m_p = signals.design_stimulus(kind, TRUTH, h=H, **options)
    path = tmp_path / "input.csv"
    signals.write_input_table(path, t, m_p)
    table = np.genfromtxt(path, delimiter=",", names=True)
    assert np.array_equal(table["M_p"], m_p) and np.array_equal(table["time"], t)

    ours = np.frombuffer(_native.simulate_recording(list(TRUTH.items()), t.tolist(), m_p.tolist(), [], 1e-10,
                                                    1e-5)[0]).reshape(-1, 6)[:, 4]
    fmu = reflexstance.simulate(stop_time=float(t[-1]), output_interval=H, input=table, start_values=TRUTH,
                                output=["theta"], relative_tolerance=1e-10)
    assert np.allclose(fmu["time"], t)
    assert np.max(np.abs(fmu["theta"] - ours)) < 1e-6 * np.max(np.abs(ours))

    root = _native.roots(list(TRUTH.items()), 1)[0]
    limit = linear_sway_limit(TRUTH["kp"], TRUTH["kv"], abs(complex(*root)))
    period = options.get("period") or options["state_duration"] * (3 ** options["stages"] - 1)
    steady = ours[len(ours) // 2:]
    assert 0.5 * limit < np.max(np.abs(steady)) <= 1.02 * limit

    result = identify.fit(identify.Recording.from_arrays(t, m_p, ours), fit=("kp", "kv", "tau"), fixed={"u": 0.1},
                          method="frequency", period=period)
    assert result.converged, result.reason
    for n in ("kp", "kv", "tau"):
        # At the designer's default (10 % of 1/SC) the activation switch's distortion moves
        # the estimates by up to ~1.2e-4 relative (noise-free, so the intervals, which know only
        # noise, are far narrower than that).
        assert result.value(n) == pytest.approx(TRUTH[n], rel=3e-4), (n, result.estimates[n])
