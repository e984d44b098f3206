"""SSP 1.0 systems of each body FMU with its ReflexAnkle instances (the wiring of
coupled.py, the reference push in the body's push_* parameters), run by fmpy's
simulate_ssp (fixed-step Jacobi, held values) and by libcosim (fixed step).

    write_ssp("myoleg", "out/myoleg.ssp", body_fmu, ankle_fmu, kp=50, kv=10)
"""
from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from ..coupling import ssp_parameter_set, write_system_ssp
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
    """(time, body.<lean>) from fmpy's simulate_ssp; its rows hold the values after the step
    that starts at their time stamp (corrected here), and it may take one step past t_end."""
    from fmpy.ssp.simulation import simulate_ssp

    res = simulate_ssp(str(ssp), stop_time=t_end, step_size=h, parameter_set=ssp_parameter_set(ssp))
    res = res[: int(round(t_end / h))]
    time = np.concatenate([[0.0], (np.arange(len(res)) + 1) * h])
    return time, np.concatenate([[0.0], res[f"body.{lean}"]])


def simulate_libcosim(ssp, t_end: float, h: float, lean: str = "theta") -> tuple[np.ndarray, np.ndarray]:
    """(time, body.<lean>) from libcosim's fixed-step algorithm on the SSP file."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    work = Path(tempfile.mkdtemp(prefix="reflexstance-bodies-ssp-"))
    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(work)
        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_ssp_file(str(work), step_size=round(h * 1e9))
        index = {info.name.decode(): info.index for info in execution.slave_infos()}["body"]
        ref = {v.name.decode(): v.reference for v in execution.slave_variables(index)}[lean]
        n = round(t_end / h)
        observer = CosimObserver.create_time_series(buffer_size=n + 10)
        execution.add_observer(observer)
        observer.start_time_series(index, ref, CosimVariableType.REAL)
        if not execution.step(n + 1):
            raise RuntimeError("libcosim failed to step the system")
        # libcosimpy 0.0.6 returns one sample fewer than sample_count asks for.
        values = observer.time_series_real_samples(index, ref, from_step=0, sample_count=n + 2)
        return np.asarray(values[1], float)[: n + 1] * h, np.asarray(values[2], float)[: n + 1]
    finally:
        shutil.rmtree(work, ignore_errors=True)
