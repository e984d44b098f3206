"""Body FMUs (fmu_sources/, pythonfmu) coupled with ReflexAnkle.fmu, by an fmpy master at
a fixed communication step, and the same pushes on ReflexStance.fmu for comparison.

Bodies:
* "mujoco", "opensim": the paper's single segment (MujocoSegment.py, OpensimSegment.py);
  one ReflexAnkle (n_legs = 2, its default) on theta, omega; its M_mus drives the body.
* "myoleg": MyoLeg standing (MyoLegStanding.py); two ReflexAnkle instances, left and
  right, n_legs = 1 each, fed the lean of the body about the ankle axis (`angle="lean"`,
  the default: the paper's theta) or that ankle's joint angle and velocity
  (`angle="joint"`; docs/bodies.md says why both); their M_mus are M_ank_l, M_ank_r.

The master (`couple`): at each communication point t_k = k h, the body's outputs (states:
no feedthrough) go to the ankles (fmi2SetReal, held over the step), the ankles' M_mus at
t_k (direct feedthrough: the tendons feel the new angle) go to the body (held), all step.
Each side sees the other's signal held: error O(h). With `stiffness=True` (the MuJoCo
segment) the master also asks the ankle for dM_mus/dtheta (fmi2GetDirectionalDerivative)
and hands it to the body's dM_mus_dtheta input: over the step the body feels
M_mus + dM_mus/dtheta (theta - theta_k), the tendons' answer to its own motion
(docs/bodies.md).

The push is the body's own (push_* parameters), so the SSP systems (`ssp.py`) run it too.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fmu import StanceFMU, fmu_path
from ..runs import BodyFell
from ..slave import Slave

SOURCES = Path(__file__).resolve().parent / "fmu_sources"
BODIES = {
    "mujoco": ("MujocoSegment.py", ()),
    "opensim": ("OpensimSegment.py", ()),
    "myoleg": ("MyoLegStanding.py", (Path(__file__).resolve().parent / "myoleg_model.py",)),
}
#: ReflexAnkle instances of each body: (instance, body output angle, velocity, body moment input)
WIRING = {
    "single": (("ankle", "theta", "omega", "M_mus"),),
    "joint": (("ankle_l", "theta_l", "omega_l", "M_ank_l"), ("ankle_r", "theta_r", "omega_r", "M_ank_r")),
    "lean": (("ankle_l", "theta_lean", "omega_lean", "M_ank_l"), ("ankle_r", "theta_lean", "omega_lean", "M_ank_r")),
}
# ReflexAnkle's tolerance: tight enough that its own error does not show beside the
# single segments' coupling error (1e-8 of the sway at 0.1 ms); for MyoLeg, whose contacts
# add a little high-frequency jitter to the angles, the FMU default 1e-9 (at 1e-12 its
# error control chases that jitter below the minimum step).
TOLERANCE = 1e-12
MYOLEG_TOLERANCE = 1e-9


@dataclass
class Push:
    """The reference push of ReflexStance (resources/reference/pulse_kp50_kv10.csv)."""

    amplitude: float = 10.0  # [N.m]
    onset: float = 1.0       # [s]
    duration: float = 0.1    # [s]

    def parameters(self) -> dict:
        return dict(push_amplitude=self.amplitude, push_onset=self.onset, push_duration=self.duration)


def build_fmu(body: str, dest: str | Path = "target/fmu/bodies") -> Path:
    """Builds the body's FMU (pythonfmu) into `dest`; returns its path."""
    from pythonfmu.builder import FmuBuilder

    if body not in BODIES:
        raise ValueError(f"body {body!r}: one of {', '.join(BODIES)}")
    script, extra = BODIES[body]
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(SOURCES / script, dest=dest,
                                     project_files=[SOURCES / "body_slave.py", *extra]))


def open_body(path: str | Path, name: str = "body") -> Slave:
    """An instance of a body FMU with fmi2SetDebugLogging on: pythonfmu passes no message at
    all to the logger otherwise, not even an error's reason (the FMU's `message` output
    holds the last one either way)."""
    slave = Slave(path, name=name)
    slave.fmu.setDebugLogging(True, [])
    return slave


def wiring(body: str, angle: str = "lean"):
    if body == "myoleg":
        if angle not in ("joint", "lean"):
            raise ValueError(f"angle {angle!r}: 'joint' (each ankle's angle) or 'lean' (the body's about the ankle axis)")
        return WIRING[angle]
    return WIRING["single"]


@dataclass
class Run:
    time: np.ndarray
    columns: dict
    h: float
    fell_at: float | None = None
    #: why the body FMU ended the run (its logged reason), None while it stood
    fell_reason: str | None = None
    #: wall time [s]: "body initialization" (building the body's model), then over the steps
    #: "body" and each ankle (their calls) and "total" (the whole loop, the master included)
    wall: dict = field(default_factory=dict)

    def __getitem__(self, name):
        return self.time if name == "time" else self.columns[name]


def couple(body_fmu: str | Path, ankle_fmu: str | Path, body: str, t_end: float, h: float,
           push: Push = Push(), ankle_params: dict | None = None, body_params: dict | None = None,
           angle: str = "lean", stiffness: bool = False, record=(), tolerance: float | None = None) -> Run:
    """fmpy master (module text). Columns: theta (the angle the ankles see, left one for
    MyoLeg), omega, M_mus (sum of the ankles), the body's `record` outputs, and for each ankle
    its M_mus, F_ta, F_sol. A fall ends the run (rows after it NaN, `fell_at` its time)."""
    n = round(t_end / h)
    if n < 1 or abs(n * h - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end = {t_end} is not a positive multiple of h = {h}")
    wires = wiring(body, angle)
    if stiffness and body != "mujoco":
        raise ValueError("stiffness=True needs a body with a dM_mus_dtheta input: the MuJoCo segment has one")
    if tolerance is None:
        tolerance = TOLERANCE if body != "myoleg" else MYOLEG_TOLERANCE
    params = dict(ankle_params or {})
    if body == "myoleg":
        params.setdefault("n_legs", 1.0)
    wall = {"body": 0.0, **{w[0]: 0.0 for w in wires}}
    body_slave = open_body(body_fmu)
    ankles = {}
    try:
        for w in wires:
            ankles[w[0]] = StanceFMU(ankle_fmu, name=w[0])
        clock = _time.perf_counter
        t0 = clock()
        body_slave.initialize(tolerance=None, **push.parameters(), **(body_params or {}))
        wall["body initialization"] = clock() - t0
        names = ["theta", "omega", "M_mus", *record] + [f"{a}.{v}" for a in ankles for v in ("M_mus", "F_ta", "F_sol")]
        data = np.full((n + 1, len(names)), np.nan)
        started = False
        fell_at = fell_reason = None
        start = clock()
        for k in range(n + 1):
            t = k * h
            c = clock()
            angles = {w[0]: body_slave.get(w[1], w[2]) for w in wires}
            extra = body_slave.get(*record) if record else []
            wall["body"] += clock() - c
            moments, row = {}, []
            for w in wires:
                c = clock()
                ankle = ankles[w[0]]
                th, om = angles[w[0]]
                if not started:
                    ankle.initialize(tolerance=tolerance, theta=th, omega=om, **params)
                else:
                    ankle.set(theta=th, omega=om)
                m, f_ta, f_sol = ankle.get("M_mus", "F_ta", "F_sol")
                moments[w[3]] = m
                if stiffness:
                    moments[f"d{w[3]}_dtheta"] = interface_stiffness(ankle)
                row += [m, f_ta, f_sol]
                wall[w[0]] += clock() - c
            started = True
            first = wires[0]
            data[k] = [angles[first[0]][0], angles[first[0]][1], sum(r for r in row[0::3]), *extra, *row]
            if k == n:
                break
            try:
                c = clock()
                body_slave.set(**moments)
                body_slave.step(t, h)
                wall["body"] += clock() - c
            except BodyFell as fell:
                fell_at, fell_reason = fell.time, str(fell)
                break
            for w in wires:
                c = clock()
                ankles[w[0]].step(t, h)
                wall[w[0]] += clock() - c
        wall["total"] = clock() - start
        return Run(np.arange(n + 1) * h, {nm: data[:, i] for i, nm in enumerate(names)}, h, fell_at, fell_reason, wall)
    finally:
        for a in ankles.values():
            a.free()
        body_slave.free()


def interface_stiffness(ankle) -> float:
    """dM_mus/dtheta [N.m/rad] of a ReflexAnkle instance at its current point, with the
    inputs as set: fmi2GetDirectionalDerivative of M_mus along theta (seed 1)."""
    vr = ankle.vr
    return float(ankle._call("fmi2GetDirectionalDerivative of M_mus along theta", ankle.fmu.getDirectionalDerivative,
                             [vr["M_mus"]], [vr["theta"]], [1.0])[0])


def reference(push: Push, t_end: float, h: float = 1e-3, params: dict | None = None,
              stance_fmu: str | Path | None = None) -> Run:
    """ReflexStance.fmu with the same push (as its M_p input) at TOLERANCE; a fall ends it."""
    n = round(t_end / h)
    on, off = round(push.onset / h), round((push.onset + push.duration) / h)
    data = np.full((n + 1, 3), np.nan)
    fell_at = None
    with StanceFMU(fmu_path(stance_fmu), name="reference") as stance:
        stance.initialize(tolerance=TOLERANCE, **(params or {}))
        calculated = stance.calculated()
        data[0] = stance.get("theta", "omega", "M_mus")
        for k in range(n):
            if k in (on, off):
                stance.set(M_p=push.amplitude if k == on else 0.0)
            try:
                stance.step(k * h, h)
            except BodyFell as fell:
                fell_at = fell.time
                break
            data[k + 1] = stance.get("theta", "omega", "M_mus")
    run = Run(np.arange(n + 1) * h, {"theta": data[:, 0], "omega": data[:, 1], "M_mus": data[:, 2]}, h, fell_at)
    run.calculated = calculated
    return run


def error(run: Run, ref: Run) -> float:
    """max |theta - theta_ref| over the reference's communication points, relative to the
    reference's peak |theta|."""
    stride = round(ref.h / run.h)
    theta = run["theta"][::stride][: len(ref.time)]
    if len(theta) != len(ref.time):
        raise ValueError("the run does not cover the reference's communication points")
    return float(np.max(np.abs(theta - ref["theta"])) / np.max(np.abs(ref["theta"])))


def fitted_order(steps, errors) -> float:
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


def convergence_table(bodies: dict, ankle_fmu, steps=(2e-3, 1e-3, 5e-4, 2.5e-4), push: Push = Push(),
                      t_end: float = 3.0) -> tuple[str, dict]:
    """Markdown table of error vs step for each body FMU in `bodies` (name -> path), against
    ReflexStance.fmu's run of the same push, and the errors."""
    ref = reference(push, t_end, h=max(steps))
    errors = {name: [error(couple(path, ankle_fmu, name, t_end, h, push), ref) for h in steps]
              for name, path in bodies.items()}
    lines = ["| h [ms] | " + " | ".join(f"{n} + ReflexAnkle" for n in bodies) + " |", "|---|" + "---|" * len(bodies)]
    for i, h in enumerate(steps):
        lines.append(f"| {h * 1e3:g} | " + " | ".join(f"{errors[n][i]:.2e}" for n in bodies) + " |")
    lines.append("| fitted order | " + " | ".join(f"{fitted_order(steps, errors[n]):.2f}" for n in bodies) + " |")
    return "\n".join(lines), errors


def stiffness_table(segment_fmu, ankle_fmu, steps=(1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2), push: Push = Push(),
                    t_end: float = 4.0) -> str:
    """Markdown: the MuJoCo segment + ReflexAnkle, held and with the interface stiffness,
    error against ReflexStance.fmu at each step (its points every h; docs/bodies.md)."""
    ref = reference(push, t_end, 1e-3)
    peak = float(np.max(np.abs(ref["theta"])))
    lines = ["| h [ms] | held | held + interface stiffness |", "|---|---|---|"]
    for h in steps:
        cells = []
        for stiffness in (False, True):
            try:
                run = couple(segment_fmu, ankle_fmu, "mujoco", t_end, h, push, stiffness=stiffness)
            except BodyFell as failed:  # ReflexAnkle's integrator gave up on the stairs
                cells.append(f"ReflexAnkle's step fails at {failed.time:g} s")
                continue
            theta = run["theta"]
            cells.append(f"{np.nanmax(np.abs(theta - ref['theta'][:: round(h / 1e-3)][: len(theta)])) / peak:.2e}")
        lines.append(f"| {h * 1e3:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
