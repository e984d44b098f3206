"""A thin, instrumented wrapper of fmpy's FMU2Slave for the tests.

Keeps the messages the FMU logs (custom fmi2CallbackLogger), looks value references up by
name, and runs the pulse experiment with communication points computed as k * h (not by
accumulating h), the way most importers do.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)

OUTPUTS = ("theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus")
FMI2_ERROR = 3


class Slave:
    def __init__(self, model_description, unzip_dir: Path, name: str = "instance",
                 logging_on: bool = True, guid: str | None = None, messages: list | None = None):
        self.vr = {v.name: v.valueReference for v in model_description.modelVariables}
        # (status, category, message); pass a list to see what instantiate logs if it fails
        self.messages: list[tuple[int, str, str]] = [] if messages is None else messages
        # Keep the ctypes callback alive as long as the instance.
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu = FMU2Slave(guid=guid or model_description.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=model_description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.freed = False
        try:
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        except Exception:
            self.fmu.freeLibrary()
            self.freed = True
            raise

    def _log(self, env, instance_name, status, category, message):
        decode = lambda b: b.decode("utf-8", "replace") if b else ""  # noqa: E731
        self.messages.append((int(status), decode(category), decode(message)))

    def errors_after(self, n: int) -> list[str]:
        """Messages with status >= fmi2Error logged after the first n messages."""
        return [m for s, _, m in self.messages[n:] if s >= FMI2_ERROR]

    def set(self, **values: float) -> None:
        self.fmu.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def initialize(self, tolerance: float | None = None, start_time: float = 0.0, **start_values):
        if start_values:
            self.set(**start_values)
        self.fmu.setupExperiment(tolerance=tolerance, startTime=start_time)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def run(self, k_from: int, k_to: int, h: float, pulse=None, names=OUTPUTS, t0: float = 0.0,
            on_step=None):
        """Steps from t0 + k_from*h to t0 + k_to*h; returns (times, rows of `names`) at the
        communication points after each step. pulse = (amplitude, t_on, t_off) sets M_p
        before each step; on_step(k, slave) is called before step k."""
        times, rows = [], []
        if pulse is not None:
            amp, t_on, t_off = pulse
            k_on, k_off = round((t_on - t0) / h), round((t_off - t0) / h)
        for k in range(k_from, k_to):
            if on_step is not None:
                on_step(k, self)
            if pulse is not None:
                self.set(M_p=amp if k_on <= k < k_off else 0.0)
            self.step(t0 + k * h, h)
            times.append(t0 + (k + 1) * h)
            rows.append(self.get(*names))
        return np.array(times), np.array(rows)

    def free(self) -> None:
        if not self.freed:
            self.freed = True
            self.fmu.freeInstance()


def reference(case):
    """The jitcdde reference CSV of a case as a structured array."""
    return np.genfromtxt(case.csv, delimiter=",", names=True)


def pulse_signal(amplitude: float, t_on: float, t_off: float, t_end: float):
    """fmpy input table for a rectangular M_p pulse. M_p is discrete (held between rows),
    so three rows would do ((0, 0), (t_on, amplitude), (t_off, 0)); the repeated times also
    make the pulse exact for an importer that interpolates."""
    rows = [(0.0, 0.0), (t_on, 0.0), (t_on, amplitude), (t_off, amplitude), (t_off, 0.0), (t_end, 0.0)]
    return np.array(rows, dtype=[("time", float), ("M_p", float)])


def packed_fmu(fmu_path: Path, name: str, fmi3: bool = False) -> Path:
    """The FMU `name` packed beside the stance FMU (target/fmu, FMI 3.0 ones in its fmi3/):
    `cargo run --release -- pack` writes all four; a missing one fails the test."""
    path = (fmu_path.parent / "fmi3" if fmi3 else fmu_path.parent) / name
    if not path.is_file():
        pytest.fail(f"{'FMI 3.0 ' if fmi3 else ''}{name} not found at {path}: `cargo run --release -- pack` writes it")
    return path


def toolbox(*args, cwd=None):
    """fmu-manipulation-toolbox (the fmutool command) in this Python."""
    return subprocess.run([sys.executable, "-m", "fmu_manipulation_toolbox", *args],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


def assert_fmutool_finds_no_error(path: Path, fmi_version: str) -> None:
    """fmutool -check: compliant with the standard, no semantic error, no line logged at
    ERROR, CRITICAL or FATAL level ("INFO     | ..." lines)."""
    done = toolbox("-input", str(path), "-check", "-summary")
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    assert f"compliant with FMI-{fmi_version}" in out, out
    assert "No semantic error" in out, out
    bad = [line for line in out.splitlines() if line.split("|")[0].strip().upper() in ("ERROR", "CRITICAL", "FATAL")]
    assert not bad, "\n".join(bad)


def wrap_in_container(fmu: Path, workdir: Path) -> Path:
    """fmu-manipulation-toolbox's fmucontainer around `fmu` alone (steps of 1 ms, its
    parameters exposed): the container FMU, an FMI 2.0 FMU whose own C runtime loads ours."""
    workdir.mkdir()
    (workdir / "ReflexStance.fmu").write_bytes(fmu.read_bytes())
    (workdir / "wrapped.csv").write_text("rule;from_fmu;from_port;to_fmu;to_port\nFMU;ReflexStance.fmu;;;\n")
    done = subprocess.run(
        [sys.executable, "-c", "from fmu_manipulation_toolbox.cli.fmucontainer import fmucontainer; fmucontainer()",
         "-container", "wrapped.csv:0.001", "-fmu-directory", str(workdir), "-auto-parameter"],
        capture_output=True, text=True, timeout=300, cwd=workdir)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    container = workdir / "wrapped.fmu"
    assert container.is_file(), out
    return container


def assert_container_follows_the_reference(container: Path, case):
    """The case's push through the container (its ports are <fmu>.<variable>) lands on the
    jitcdde reference's time points and follows its theta to 1e-3 of the peak; returns
    (the result, the theta port, the reference's peak)."""
    from fmpy import read_model_description, simulate_fmu

    names = {v.name: v for v in read_model_description(str(container)).modelVariables}

    def port(suffix, causality):
        found = [n for n, v in names.items() if n.split(".")[-1] == suffix and v.causality == causality]
        assert len(found) == 1, f"container port for {suffix}: {found} in {sorted(names)}"
        return found[0]

    m_p, theta = port("M_p", "input"), port("theta", "output")
    rows = pulse_signal(case.amplitude, case.t_on, case.t_off, case.t_end)
    sig = np.array(rows.tolist(), dtype=[("time", float), (m_p, float)])
    res = simulate_fmu(str(container), fmi_type="CoSimulation", stop_time=case.t_end, output_interval=1e-3,
                       input=sig, output=[theta])
    ref = reference(case)
    t = res["time"]
    idx = np.minimum(np.searchsorted(t, ref["time"] - 1e-9), len(t) - 1)
    assert np.all(np.abs(t[idx] - ref["time"]) < 1e-9)
    peak = np.max(np.abs(ref["theta"]))
    err = np.max(np.abs(res[theta][idx] - ref["theta"]))
    assert err < 1e-3 * peak, f"container run: max |theta error| {err:.3e}, peak {peak:.3e}"
    return res, theta, peak
