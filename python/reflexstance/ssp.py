"""SSP 1.0 systems of FMUs: `write_system_ssp` writes one (SystemStructure.ssd and the FMUs
in resources/), `simulate_fmpy` and `simulate_libcosim` run one at a fixed communication
step h and return a `Run` whose columns are named "component.variable", with a row at every
communication point t_k = k h, k = 0 .. round(t_end / h) (the start included: the values
after initialisation).

Every SSP of this package goes through here (the exoskeleton of `reflexstance.coupling`, the
pendulum of `reflexstance.ankle_coupling`, the two-segment body of
`reflexstance.two_segment`); a new body needs only its components, connections and the
signals to record.

What the two runners do with the file:
- fmpy 0.3.32 (`fmpy.ssp.simulation.simulate_ssp`): a fixed-step Jacobi loop (every
  component steps with the inputs of the previous exchange; connections applied after all
  steps), all connectors start at 0.0 (no initial exchange), time accumulated (time += h),
  each result row stamped with its step's *start* time although it holds the values after
  the step, no tolerance passed to fmi2SetupExperiment (the FMU's default), no rollback. It
  reads ParameterBindings but does not apply them: only its `parameter_set` argument is
  applied, so `simulate_fmpy` collects the SSD's bindings into one (`ssp_parameter_set`)
  and passes it. LinearTransformations on connections are parsed and ignored. Its first row
  is the step to h: the row at t = 0 is taken from the components' start values (`start`).
- libcosim (libcosimpy 0.0.6, fixed-step algorithm): applies the inline ParameterBindings
  itself; its time-series observer samples after initialisation (step 0) and after every
  step. libcosimpy's `time_series_real_samples` counts the slots whose step number is 0 as
  empty, so a request from step 0 returns one sample fewer than it read and drops the last:
  `simulate_libcosim` reads step 0 alone and steps 1 .. n in a second request, and checks
  the step numbers it got (tests/python/test_ssp_runners.py).
"""
from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .runs import Run

#: A signal to record: (component, variable).
Signal = tuple[str, str]


def _parameter_binding(values: Mapping[str, float], indent: str) -> str:
    if not values:
        return ""
    params = "".join(f'{indent}      <ssv:Parameter name="{k}"><ssv:Real value="{float(v)!r}"/></ssv:Parameter>\n'
                     for k, v in values.items())
    return (f"{indent}<ssd:ParameterBindings>\n{indent}  <ssd:ParameterBinding>\n{indent}   <ssd:ParameterValues>\n"
            f'{indent}    <ssv:ParameterSet version="1.0" name="parameters">\n{indent}     <ssv:Parameters>\n'
            f"{params}{indent}     </ssv:Parameters>\n{indent}    </ssv:ParameterSet>\n"
            f"{indent}   </ssd:ParameterValues>\n{indent}  </ssd:ParameterBinding>\n{indent}</ssd:ParameterBindings>\n")


def _component(name: str, source: str, connectors, params: Mapping[str, float]) -> str:
    ind = "      "
    conns = "".join(f'{ind}    <ssd:Connector name="{n}" kind="{k}"><ssc:Real/></ssd:Connector>\n' for n, k in connectors)
    conns += "".join(f'{ind}    <ssd:Connector name="{n}" kind="parameter"><ssc:Real/></ssd:Connector>\n' for n in params)
    return (f'{ind}<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="{source}">\n'
            f"{ind}  <ssd:Connectors>\n{conns}{ind}  </ssd:Connectors>\n"
            f"{_parameter_binding(params, ind + '  ')}{ind}</ssd:Component>\n")


def write_system_ssp(path: str | Path, name: str, description: str, components, connections,
                     resources: Mapping[str, str | Path], t_end: float) -> Path:
    """Writes an SSP 1.0 archive: SystemStructure.ssd of the system `name` with `components`
    ((name, source in the archive, (connector, kind) pairs, parameter values)) and
    `connections` ((start element, connector, end element, connector)), and each file of
    `resources` (archive path -> file) beside it."""
    comps = "".join(_component(*component) for component in components)
    conns = "".join(f'      <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" endConnector="{d}"/>\n'
                    for a, b, c, d in connections)
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="{name}"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
  <ssd:System name="{name}" description="{description}">
    <ssd:Elements>
{comps}    </ssd:Elements>
    <ssd:Connections>
{conns}    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="{t_end!r}"/>
</ssd:SystemStructureDescription>
"""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for inside, file in resources.items():
            z.write(file, inside)
    return path


def ssp_parameter_set(ssp: str | Path):
    """The SSD's component ParameterBindings as one fmpy ParameterSet named component.parameter
    (simulate_ssp applies only such a set, not the bindings it parses)."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, read_ssd

    ssd = read_ssd(str(ssp))
    merged = ParameterSet(name="bindings")
    for comp in find_components(ssd.system):
        for binding in comp.parameterBindings:
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    q = Parameter(name=f"{comp.name}.{p.name}")
                    q.type, q.value, q.unit = p.type, p.value, p.unit
                    merged.parameters.append(q)
    return merged


def _steps(t_end: float, h: float) -> int:
    n = int(round(t_end / h))
    if n < 1 or abs(n * h - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end = {t_end} is not a positive multiple of h = {h}")
    return n


def simulate_fmpy(ssp: str | Path, t_end: float, h: float, signals: Sequence[Signal],
                  start: Mapping[Signal, float] | None = None, master: str = "fmpy simulate_ssp (Jacobi)") -> Run:
    """The SSP file through fmpy's simulate_ssp: rows at 0, h, .., t_end, the first from
    `start` (the signal's value after initialisation, 0.0 where not given: fmpy records no
    row before the first step)."""
    from fmpy.ssp.simulation import simulate_ssp

    n = _steps(t_end, h)
    res = simulate_ssp(str(ssp), stop_time=t_end, step_size=h, parameter_set=ssp_parameter_set(ssp))
    # `while time < stop_time` on an accumulated time may take one step past t_end.
    res = res[:n]
    # Row j holds the values after the step that starts at res['time'][j]: at (j + 1) h.
    columns = {f"{c}.{v}": np.concatenate([[(start or {}).get((c, v), 0.0)], res[f"{c}.{v}"]]) for c, v in signals}
    return Run(time=np.concatenate([[0.0], (np.arange(len(res)) + 1) * h]), columns=columns, master=master,
               accepted=len(res))


def simulate_libcosim(ssp: str | Path, t_end: float, h: float, signals: Sequence[Signal],
                      master: str = "libcosim fixed step") -> Run:
    """The SSP file through libcosim's fixed-step algorithm: rows at 0, h, .., t_end.
    Raises RuntimeError with what failed."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    n = _steps(t_end, h)
    work = Path(tempfile.mkdtemp(prefix="reflexstance-ssp-"))
    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(work)
        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_ssp_file(str(work), step_size=round(h * 1e9))
        indices = {info.name.decode(): info.index for info in execution.slave_infos()}
        observer = CosimObserver.create_time_series(buffer_size=n + 10)
        execution.add_observer(observer)
        refs = {}
        for comp, name in signals:
            variables = {v.name.decode(): v.reference for v in execution.slave_variables(indices[comp])}
            refs[(comp, name)] = variables[name]
            observer.start_time_series(indices[comp], variables[name], CosimVariableType.REAL)
        if not execution.step(n):
            raise RuntimeError("libcosim failed to step the system")

        def series(signal):
            # Step 0 alone (a request of 2 slots from step 0 returns 1), then steps 1 .. n.
            _, first_step, first = observer.time_series_real_samples(indices[signal[0]], refs[signal], from_step=0,
                                                                     sample_count=2)
            _, rest_steps, rest = observer.time_series_real_samples(indices[signal[0]], refs[signal], from_step=1,
                                                                    sample_count=n)
            steps = list(first_step) + list(rest_steps)
            if steps != list(range(n + 1)):
                raise RuntimeError(f"libcosim returned the samples of steps {steps[:3]} .. {steps[-3:]} of "
                                   f"{signal[0]}.{signal[1]}, not 0 .. {n}")
            return np.asarray(list(first) + list(rest), float)

        columns = {f"{c}.{v}": series((c, v)) for c, v in signals}
        return Run(time=np.arange(n + 1) * h, columns=columns, master=master, accepted=n)
    finally:
        shutil.rmtree(work, ignore_errors=True)
