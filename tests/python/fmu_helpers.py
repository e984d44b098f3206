"""A thin, instrumented wrapper of fmpy's FMU2Slave for the tests.

Keeps the messages the FMU logs (custom fmi2CallbackLogger), looks value references up by
name, and runs the pulse experiment with communication points computed as k * h (not by
accumulating h), the way most importers do.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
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
