"""One FMI 2.0 Co-Simulation instance of any FMU, driven through fmpy's FMU2Slave: values set
and read by variable name, input and output derivatives, FMU states, and errors that carry
the FMU's own logged reason (`FmuError`; a refused step is `BodyFell`, with its time).

Every FMU this package drives goes through `Slave`: ReflexStance.fmu and ReflexAnkle.fmu
(`reflexstance.fmu.StanceFMU` is a Slave that finds the stance FMU by default), the
exoskeleton and the pythonfmu bodies. A master for a new body needs only this:

    with Slave("Body.fmu", name="body") as body, StanceFMU(ankle_fmu, name="ankle") as ankle:
        body.initialize(tolerance=None, push_amplitude=10.0)
        ankle.initialize()
        for k in range(n):
            theta, omega = body.get("theta", "omega")
            ankle.set(theta=theta, omega=omega)
            body.set(M_mus=ankle.get("M_mus")[0])
            body.step(k * h, h)
            ankle.step(k * h, h)

Each FMU file is extracted once per process (`extracted`) and the folder removed at exit.
"""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path
from typing import Sequence

from .runs import BodyFell, FmuError

# One extraction per FMU file and process (workers of a Dask cluster each keep their own).
_EXTRACTED: dict[tuple[str, float], str] = {}


def extracted(path: str | os.PathLike) -> str:
    """The folder `path` (an .fmu) is extracted into, once per file and modification time."""
    from fmpy import extract

    path = Path(path)
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _EXTRACTED:
        if not _EXTRACTED:
            atexit.register(_remove_extracted)
        _EXTRACTED[key] = extract(str(path), unzipdir=tempfile.mkdtemp(prefix="reflexstance-"))
    return _EXTRACTED[key]


def _remove_extracted() -> None:
    for directory in _EXTRACTED.values():
        shutil.rmtree(directory, ignore_errors=True)


class Slave:
    """One co-simulation instance of the FMU at `path` (FMI 2.0), named `name`. What the FMU
    logs is kept in `messages` ((status, text) pairs) and quoted in the errors."""

    def __init__(self, path: str | os.PathLike, name: str):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        self.path = Path(path)
        self.model_description = read_model_description(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.model_description.modelVariables}
        self.fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=extracted(self.path),
                             modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                             instanceName=name)
        self.messages: list[tuple[int, str]] = []  # (status, message) the FMU logged
        self._logger = fmi2CallbackLoggerTYPE(self._log)  # kept alive with the instance
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self._freed = False
        self.fmu.instantiate(callbacks=callbacks, loggingOn=False)

    def _log(self, env, instance_name, status, category, message):
        self.messages.append((int(status), message.decode("utf-8", "replace") if message else ""))

    def _logged_since(self, n: int) -> str:
        return "; ".join(m for st, m in self.messages[n:] if st >= 2)

    def _call(self, what: str, fn, *args, **kwargs):
        """fn(*args) with the FMU's own error message in the exception if it fails."""
        n = len(self.messages)
        try:
            return fn(*args, **kwargs)
        except Exception as e:
            raise FmuError(f"{what}: {self._logged_since(n) or e}") from e

    # -- values
    def _refs(self, names: Sequence[str]) -> list[int]:
        unknown = [n for n in names if n not in self.vr]
        if unknown:
            raise KeyError(f"{self.path.name} has no variables {unknown}")
        return [self.vr[n] for n in names]

    def set(self, **values: float) -> None:
        if values:
            self._call(f"setting {values}", self.fmu.setReal, self._refs(list(values)),
                       [float(v) for v in values.values()])

    def get(self, *names: str) -> list[float]:
        return list(self.fmu.getReal(self._refs(names)))

    def set_derivatives(self, order: int, **values: float) -> None:
        """fmi2SetRealInputDerivatives: the `order`-th time derivative of each named input at
        the current communication point, for the step that starts there (the FMU follows
        the Taylor polynomial; a later fmi2SetReal of the input without derivatives resets
        them)."""
        if values:
            self._call(f"setting derivatives of order {order} {values}", self.fmu.setRealInputDerivatives,
                       self._refs(list(values)), [int(order)] * len(values), [float(v) for v in values.values()])

    def derivatives(self, order: int, *names: str) -> list[float]:
        """fmi2GetRealOutputDerivatives: the `order`-th time derivative of each named output at
        the current time (exact for the model, with the inputs as set now)."""
        return list(self._call(f"derivatives of order {order} of {names}", self.fmu.getRealOutputDerivatives,
                               self._refs(names), [int(order)] * len(names)))

    # -- lifecycle
    def initialize(self, tolerance: float | None = 1e-9, start_time: float = 0.0, **params: float) -> None:
        """Sets `params`, then fmi2SetupExperiment (no tolerance passed when None: the FMU's
        default), fmi2EnterInitializationMode and fmi2ExitInitializationMode."""
        self.set(**params)
        self._call("fmi2SetupExperiment", self.fmu.setupExperiment, tolerance=tolerance, startTime=start_time)
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def step(self, t: float, h: float) -> None:
        n = len(self.messages)
        try:
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except Exception as e:  # fmpy raises FMICallException on fmi2Discard / fmi2Error
            raise BodyFell(t, f"fmi2DoStep({t:g}, {h:g}) failed: {self._logged_since(n) or e}") from e

    def get_state(self):
        return self.fmu.getFMUstate()

    def set_state(self, state) -> None:
        self.fmu.setFMUstate(state)

    def free_state(self, state) -> None:
        self.fmu.freeFMUstate(state)

    def free(self) -> None:
        if not self._freed:
            self._freed = True
            try:
                self.fmu.terminate()
            except Exception:  # not initialized (e.g. a parameter was refused): nothing to end
                pass
            self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()
