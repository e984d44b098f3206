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

from pathlib import Path

import numpy as np

from . import ssp
from .runs import Run
from .signals import Push

SOURCE = Path(__file__).resolve().parent / "fmu_sources" / "DoublePendulum.py"
BODY, ANKLE, HIP = "body", "ankle", "hip"
CONNECTIONS = (
    (BODY, "theta_ankle", ANKLE, "theta"), (BODY, "omega_ankle", ANKLE, "omega"), (ANKLE, "M_mus", BODY, "M_ankle"),
    (BODY, "theta_hip", HIP, "theta"), (BODY, "omega_hip", HIP, "omega"), (HIP, "M_mus", BODY, "M_hip"),
)
#: What a run records: (component, variable) -> its column.
SIGNALS = {(BODY, "theta_ankle"): "theta_ankle", (BODY, "theta_hip"): "theta_hip", (BODY, "theta_trunk"): "theta_trunk",
           (ANKLE, "M_mus"): "m_ankle", (HIP, "M_mus"): "m_hip"}
#: The push of `main`: 40 N at the trunk's centre of mass for 0.1 s at 0.5 s.
PUSH = Push(40.0, 0.5, 0.1)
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
    return ssp.write_system_ssp(
        path, "TwoSegmentStance", "Legs and trunk held by reflex-controlled ankle and hip muscles",
        [(BODY, "resources/DoublePendulum.fmu", body, body_params),
         (ANKLE, "resources/ReflexAnkle.fmu", actuator, ankle_params),
         (HIP, "resources/ReflexAnkle.fmu", actuator, hip_params)],
        CONNECTIONS, {"resources/DoublePendulum.fmu": body_fmu, "resources/ReflexAnkle.fmu": ankle_fmu}, t_end)


#: A two-segment run: the package's `Run`, columns theta_ankle, theta_hip, theta_trunk [rad],
#: m_ankle, m_hip [N.m], rows at h, 2 h, .., t_end.
Response = Run


def _from_first_step(run: Run) -> Run:
    """The run without its row at t = 0 (the upright start), columns renamed."""
    return Run(time=run.time[1:], columns={column: run.columns[f"{c}.{v}"][1:] for (c, v), column in SIGNALS.items()},
               master=run.master, accepted=run.accepted)


def simulate(ssp_file: str | Path, t_end: float, h: float = 1e-3) -> Run:
    """The SSP file through fmpy's simulate_ssp (fixed-step Jacobi), rows at t = h, 2h, .., t_end."""
    return _from_first_step(ssp.simulate_fmpy(ssp_file, t_end, h, list(SIGNALS)))


def simulate_libcosim(ssp_file: str | Path, t_end: float, h: float = 1e-3) -> Run:
    """The same SSP file through libcosim's fixed-step algorithm (it applies the inline
    ParameterBindings itself); rows at t = h, 2h, ... like `simulate`."""
    return _from_first_step(ssp.simulate_libcosim(ssp_file, t_end, h, list(SIGNALS)))


def settled(response: Response, after: float) -> float:
    """max |joint angle| after `after` s [rad]."""
    keep = response.time >= after
    return float(max(np.max(np.abs(response.theta_ankle[keep])), np.max(np.abs(response.theta_hip[keep]))))


def push_responses(ankle_fmu: str | Path, work: str | Path, push: Push = PUSH, t_end: float = 5.0) -> dict:
    """{hip gains' label: Run} of the stable and the unstable hip (fmpy, h = 1 ms)."""
    body = build(work)
    runs = {}
    for hip in (HIP_PARAMETERS, HIP_UNSTABLE):
        ssp_file = write_ssp(Path(work) / "two_segment.ssp", ankle_fmu, body, push.parameters("push_force"), {}, hip,
                             t_end)
        runs[f"hip kv = {hip['kv']:g}"] = simulate(ssp_file, t_end)
    return runs


def main() -> None:
    import argparse

    from . import report

    parser = argparse.ArgumentParser(description="two-segment body on two ReflexAnkle instances: push response")
    parser.add_argument("--ankle", default="target/fmu/ReflexAnkle.fmu")
    parser.add_argument("--png", default="docs/img/two_segment_push.png")
    parser.add_argument("--work", default="target/fmu")
    parser.add_argument("--force", type=float, default=PUSH.amplitude)
    parser.add_argument("--t-end", type=float, default=5.0)
    args = parser.parse_args()
    push = Push(args.force, PUSH.onset, PUSH.duration)
    runs = push_responses(args.ankle, args.work, push, args.t_end)
    report.two_segment(runs, push, args.png)


if __name__ == "__main__":
    main()
