"""SSP 1.0 systems of each body FMU with its ReflexAnkle instances (the wiring of
coupled.py, the reference push in the body's push_* parameters), run by fmpy's
simulate_ssp (fixed-step Jacobi, held values) and by libcosim (fixed step), through the
package's SSP runners (reflexstance.ssp).

    write_ssp("myoleg", "out/myoleg.ssp", body_fmu, ankle_fmu, kp=50, kv=10)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import ssp as runner
from ..ssp import write_system_ssp
from .coupled import Push, wiring

NAMES = {"mujoco": "MujocoSegment", "opensim": "OpensimSegment", "myoleg": "MyoLegStanding"}


def write_ssp(body: str, path, body_fmu, ankle_fmu, t_end: float = 10.0, push: Push = Push(),
              angle: str = "lean", **ankle_params) -> Path:
    wires = wiring(body, angle)
    if body == "myoleg":
        ankle_params.setdefault("n_legs", 1.0)
    body_src = f"resources/{NAMES[body]}.fmu"
    outputs = sorted({w[1] for w in wires} | {w[2] for w in wires})
    body_connectors = tuple((w[3], "input") for w in wires) + tuple((o, "output") for o in outputs)
    components = [("body", body_src, body_connectors, push.parameters())]
    connections = []
    for name, angle_out, velocity_out, moment_in in wires:
        components.append((name, "resources/ReflexAnkle.fmu",
                           (("theta", "input"), ("omega", "input"), ("M_mus", "output")), dict(ankle_params)))
        connections += [("body", angle_out, name, "theta"), ("body", velocity_out, name, "omega"),
                        (name, "M_mus", "body", moment_in)]
    return write_system_ssp(path, f"{NAMES[body]}WithReflexAnkle",
                            f"{NAMES[body]} balanced by ReflexAnkle ({len(wires)} instance(s))", components,
                            connections, {body_src: body_fmu, "resources/ReflexAnkle.fmu": ankle_fmu}, t_end)


def simulate_fmpy(ssp, t_end: float, h: float, lean: str = "theta") -> tuple[np.ndarray, np.ndarray]:
    """(time, body.<lean>) from fmpy's simulate_ssp (reflexstance.ssp says what it does)."""
    run = runner.simulate_fmpy(ssp, t_end, h, [("body", lean)])
    return run.time, run[f"body.{lean}"]


def simulate_libcosim(ssp, t_end: float, h: float, lean: str = "theta") -> tuple[np.ndarray, np.ndarray]:
    """(time, body.<lean>) from libcosim's fixed-step algorithm on the SSP file."""
    run = runner.simulate_libcosim(ssp, t_end, h, [("body", lean)])
    return run.time, run[f"body.{lean}"]
