"""Beyond the paper: a two-segment body (legs and trunk, fmu_sources/DoublePendulum.py,
pythonfmu) driven by two ReflexAnkle.fmu instances, the ankle pair at the ankle and a hip
pair (its own moment arm, strength and gains) at the hip, as an SSP 1.0 system that fmpy
simulates (`fmpy.ssp.simulation.simulate_ssp`: fixed-step Jacobi, held values).

Connections: body.theta_ankle -> ankle.theta, body.omega_ankle -> ankle.omega,
ankle.M_mus -> body.M_ankle; body.theta_hip -> hip.theta, body.omega_hip -> hip.omega,
hip.M_mus -> body.M_hip. Parameters as SSD ParameterBindings (applied through
`coupling.ssp_parameter_set`, since simulate_ssp does not apply bindings itself).

`python -m reflexstance.two_segment` writes docs/img/two_segment_push.png and prints the
summary docs/coupling.md quotes.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .coupling import ssp_parameter_set, write_system_ssp

SOURCE = Path(__file__).resolve().parent / "fmu_sources" / "DoublePendulum.py"
BODY, ANKLE, HIP = "body", "ankle", "hip"
CONNECTIONS = (
    (BODY, "theta_ankle", ANKLE, "theta"), (BODY, "omega_ankle", ANKLE, "omega"), (ANKLE, "M_mus", BODY, "M_ankle"),
    (BODY, "theta_hip", HIP, "theta"), (BODY, "omega_hip", HIP, "omega"), (HIP, "M_mus", BODY, "M_hip"),
)
# The hip pair: a longer moment arm than the ankle's and much lower gains. The trunk's
# inertia about the hip (I2 + m2 c2^2 = 7.3 kg m^2) is a seventeenth of the body's about the
# ankle (121.6 kg m^2), so the ankle's gains (kp = 50 1/m, kv = 10 s/m) at the hip make a loop
# seventeen times stronger relative to inertia behind the same 50 ms delay: it oscillates
# and grows (docs/coupling.md has the scan).
HIP_PARAMETERS = dict(r=0.05, kp=10.0, kv=0.25)
# A velocity gain three times higher: unstable (a growing hip oscillation).
HIP_UNSTABLE = dict(r=0.05, kp=10.0, kv=0.75)


def build(dest: str | Path = "target/fmu") -> Path:
    from pythonfmu.builder import FmuBuilder

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(SOURCE, dest=dest, canGetAndSetFMUstate=True))


def write_ssp(path: str | Path, ankle_fmu: str | Path, body_fmu: str | Path, body_params: dict,
              ankle_params: dict, hip_params: dict, t_end: float) -> Path:
    actuator = (("theta", "input"), ("omega", "input"), ("M_mus", "output"))
    body = (("M_ankle", "input"), ("M_hip", "input"), ("theta_ankle", "output"), ("omega_ankle", "output"),
            ("theta_hip", "output"), ("omega_hip", "output"), ("theta_trunk", "output"))
    return write_system_ssp(
        path, "TwoSegmentStance", "Legs and trunk held by reflex-controlled ankle and hip muscles",
        [(BODY, "resources/DoublePendulum.fmu", body, body_params),
         (ANKLE, "resources/ReflexAnkle.fmu", actuator, ankle_params),
         (HIP, "resources/ReflexAnkle.fmu", actuator, hip_params)],
        CONNECTIONS, {"resources/DoublePendulum.fmu": body_fmu, "resources/ReflexAnkle.fmu": ankle_fmu}, t_end)


@dataclass
class Response:
    time: np.ndarray
    theta_ankle: np.ndarray
    theta_hip: np.ndarray
    theta_trunk: np.ndarray
    m_ankle: np.ndarray
    m_hip: np.ndarray


def simulate(ssp: str | Path, t_end: float, h: float = 1e-3) -> Response:
    from fmpy.ssp.simulation import simulate_ssp

    res = simulate_ssp(str(ssp), stop_time=t_end, step_size=h, parameter_set=ssp_parameter_set(ssp))
    res = res[: int(round(t_end / h))]
    # fmpy stamps each row with its step's start time; it holds the values after the step.
    time = (np.arange(len(res)) + 1) * h
    return Response(time, res["body.theta_ankle"], res["body.theta_hip"], res["body.theta_trunk"],
                    res["ankle.M_mus"], res["hip.M_mus"])


def simulate_libcosim(ssp: str | Path, t_end: float, h: float = 1e-3) -> Response:
    """The same SSP file through libcosim's fixed-step algorithm (it applies the inline
    ParameterBindings itself); rows at t = h, 2h, ... like `simulate`."""
    import shutil
    import tempfile

    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    work = Path(tempfile.mkdtemp(prefix="two-segment-ssp-"))
    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(work)
        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_ssp_file(str(work), step_size=round(h * 1e9))
        indices = {info.name.decode(): info.index for info in execution.slave_infos()}
        n = round(t_end / h)
        observer = CosimObserver.create_time_series(buffer_size=n + 10)
        execution.add_observer(observer)
        wanted = ((BODY, "theta_ankle"), (BODY, "theta_hip"), (BODY, "theta_trunk"), (ANKLE, "M_mus"), (HIP, "M_mus"))
        refs = {}
        for comp, name in wanted:
            variables = {v.name.decode(): v.reference for v in execution.slave_variables(indices[comp])}
            refs[(comp, name)] = variables[name]
            observer.start_time_series(indices[comp], variables[name], CosimVariableType.REAL)
        if not execution.step(n + 1):
            raise RuntimeError("libcosim failed to step the system")

        def series(comp, name):
            # libcosimpy 0.0.6 returns one sample fewer than sample_count asks for; sample k
            # is the value at k h.
            vals = observer.time_series_real_samples(indices[comp], refs[(comp, name)], from_step=0, sample_count=n + 2)
            return np.asarray(vals[2], float)[1: n + 1]

        return Response((np.arange(n) + 1) * h, *(series(c, v) for c, v in wanted))
    finally:
        shutil.rmtree(work, ignore_errors=True)


def settled(response: Response, after: float) -> float:
    """max |joint angle| after `after` s [rad]."""
    keep = response.time >= after
    return float(max(np.max(np.abs(response.theta_ankle[keep])), np.max(np.abs(response.theta_hip[keep]))))


def main() -> None:
    import argparse

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parser = argparse.ArgumentParser(description="two-segment body on two ReflexAnkle instances: push response")
    parser.add_argument("--ankle", default="target/fmu/ReflexAnkle.fmu")
    parser.add_argument("--png", default="docs/img/two_segment_push.png")
    parser.add_argument("--work", default="target/fmu")
    parser.add_argument("--force", type=float, default=40.0)
    parser.add_argument("--t-end", type=float, default=5.0)
    args = parser.parse_args()
    body = build(args.work)
    push = dict(push_force=args.force, push_onset=0.5, push_duration=0.1)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for hip, style in ((HIP_PARAMETERS, "-"), (HIP_UNSTABLE, "--")):
        ssp = write_ssp(Path(args.work) / "two_segment.ssp", args.ankle, body, push, {}, hip, args.t_end)
        r = simulate(ssp, args.t_end)
        label = f"hip kv = {hip['kv']:g}"
        window = lambda a, b: np.degrees(max(np.max(np.abs(r.theta_ankle[(r.time >= a) & (r.time < b)])),  # noqa: E731
                                             np.max(np.abs(r.theta_hip[(r.time >= a) & (r.time < b)]))))
        print(f"{label}: peak ankle {np.degrees(np.max(np.abs(r.theta_ankle))):.3f} deg, peak hip "
              f"{np.degrees(np.max(np.abs(r.theta_hip))):.3f} deg, max |joint angle| 2-3 s {window(2, 3):.4f} deg, "
              f"4-5 s {window(4, 5):.4f} deg")
        shown = r.time <= (r.time[np.argmax(np.abs(r.theta_hip) > np.radians(3))] if np.any(np.abs(r.theta_hip) > np.radians(3)) else r.time[-1])
        r = Response(*(getattr(r, f)[shown] for f in ("time", "theta_ankle", "theta_hip", "theta_trunk", "m_ankle", "m_hip")))
        axes[0].plot(r.time, np.degrees(r.theta_ankle), "C0" + style, label=f"ankle, {label}")
        axes[0].plot(r.time, np.degrees(r.theta_hip), "C1" + style, label=f"hip, {label}")
        axes[1].plot(r.time, r.m_ankle, "C0" + style, label=f"ankle M_mus, {label}")
        axes[1].plot(r.time, r.m_hip, "C1" + style, label=f"hip M_mus, {label}")
    axes[0].set_ylabel("joint angle [deg] (unstable run shown until 3 deg)")
    axes[1].set_ylabel("muscle moment [N.m]")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=8)
    axes[0].set_title(f"{args.force:g} N push at the trunk, 100 ms (fmpy simulate_ssp, h = 1 ms)")
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)


if __name__ == "__main__":
    main()
