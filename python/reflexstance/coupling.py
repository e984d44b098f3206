"""ReflexStance coupled with the ankle-exoskeleton FMU (AnkleExo.fmu, pythonfmu).

Signals: stance.theta -> exo.theta, stance.omega -> exo.omega, exo.M -> stance.M_p, with
M = push(t) - K theta - B omega (the platform push lives in the exo FMU, so the same
system runs in every master).

Three masters:
(a) `write_ssp` + `simulate_ssp_fmpy`: an SSP 1.0 file (SystemStructure.ssd +
    resources/*.fmu, parameters as inline ParameterBindings) run by fmpy.ssp.simulation.
    simulate_ssp. What fmpy 0.3.32 does there: a fixed-step Jacobi loop (every component
    steps with the inputs of the previous exchange; connections applied after all steps),
    all connectors start at 0.0 (no initial exchange), time accumulated (time += h), the
    result row stamped with the step's *start* time although it holds the values after the
    step (corrected here), no tolerance passed to setupExperiment (FMU default), no
    rollback. It reads ParameterBindings but does not apply them: only its
    `parameter_set` argument is applied, so `simulate_ssp_fmpy` collects the SSD's bindings
    into one and passes it. LinearTransformations on connections are parsed and ignored.
(b) `master`: a Python master with FMU-state rollback. Each macro step saves both FMU
    states, steps the stance FMU with the held coupling torque, updates the exo, and
    accepts if the coupling torque changed by at most `tolerance` (feedback part only:
    the push's own edges are known events and are stepped onto exactly); else restores
    both states and retries with half the step. Steps grow again (x2) after easy steps.
    Times are integer multiples of h_min, so no drift.
(c) `simulate_libcosim`: the same SSP file through libcosim (libcosimpy), fixed step.
(d) `master_taylor`: Gauss-Seidel with the exo's moment extrapolated by its Taylor
    polynomial over each step, from the stance's output derivatives
    (fmi2GetRealOutputDerivatives) into its continuous input M_ext
    (fmi2SetRealInputDerivatives): order p + 1 with derivatives of order p.

Monolithic reference (`monolithic_reference`): the independent jitcdde model of
tests/python/stance_jitcdde.py with the PD moment inside the equation of motion,
    omega' = c11 (push(t) - K theta - B omega) + n_legs c12 (F_ta - F_sol) + c13 sin theta,
integrated with tolerances of 1e-10 and every step landing on the push edges. It is a fair
reference because it is what the coupled system approximates (the continuous PD loop with
no hold and no exchange delay), it is a second implementation of the stance model (so
coupling error is not confused with the FMU's own integration error, which the FMU tests
bound separately), and its own error is orders of magnitude below the coupling errors
measured. Running ReflexStance with tiny communication steps instead would converge to the
same limit but inherit the FMU's error and is a statement about the coupling scheme
itself, not an independent check.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from .fmu import StanceFMU, extracted, fmu_path
from .linear import reference_model

STANCE, EXO = "stance", "exo"
STANCE_CONNECTORS = (("M_p", "input"), ("theta", "output"), ("omega", "output"))
EXO_CONNECTORS = (("theta", "input"), ("omega", "input"), ("M", "output"))
CONNECTIONS = ((STANCE, "theta", EXO, "theta"), (STANCE, "omega", EXO, "omega"), (EXO, "M", STANCE, "M_p"))


@dataclass
class Push:
    amplitude: float = 10.0
    onset: float = 1.0
    duration: float = 0.1

    def exo_parameters(self) -> dict:
        return dict(push_amplitude=self.amplitude, push_onset=self.onset, push_duration=self.duration)


# ------------------------------------------------------------------ SSP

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
    `resources` (archive path -> file) beside it. Every SSP of this package is written here."""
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


def write_ssp(path: str | Path, stance_fmu: str | Path, exo_fmu: str | Path, stance_params: Mapping[str, float],
              exo_params: Mapping[str, float], t_end: float = 10.0, h: float = 1e-3) -> Path:
    """Writes an SSP 1.0 archive: SystemStructure.ssd + resources/ReflexStance.fmu, AnkleExo.fmu."""
    return write_system_ssp(
        path, "StanceWithExoskeleton", "ReflexStance with an ankle exoskeleton PD controller",
        [(STANCE, "resources/ReflexStance.fmu", STANCE_CONNECTORS, stance_params),
         (EXO, "resources/AnkleExo.fmu", EXO_CONNECTORS, exo_params)],
        CONNECTIONS, {"resources/ReflexStance.fmu": stance_fmu, "resources/AnkleExo.fmu": exo_fmu}, t_end)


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


@dataclass
class Coupled:
    time: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    torque: np.ndarray  # exo.M at each time (what stance.M_p is set to next)
    h: float
    accepted: int = 0
    rejected: int = 0
    steps: list = field(default_factory=list)  # accepted step sizes
    master: str = ""


def simulate_ssp_fmpy(ssp: str | Path, t_end: float, h: float) -> Coupled:
    from fmpy.ssp.simulation import simulate_ssp

    res = simulate_ssp(str(ssp), stop_time=t_end, step_size=h, parameter_set=ssp_parameter_set(ssp))
    # `while time < stop_time` on an accumulated time may take one step past t_end.
    res = res[: int(round(t_end / h))]
    # Rows hold the values after the step that starts at res['time'].
    n = len(res)
    time = np.concatenate([[0.0], (np.arange(n) + 1) * h])
    pick = lambda name: np.concatenate([[0.0], res[name]])  # noqa: E731  (the upright start)
    return Coupled(time, pick("stance.theta"), pick("stance.omega"),
                   pick("exo.M"), h, accepted=n, master="fmpy simulate_ssp (Jacobi)")


def simulate_libcosim(ssp: str | Path, t_end: float, h: float) -> Coupled:
    """The SSP file through libcosim's fixed-step algorithm (its SSP parser applies the
    inline ParameterBindings). Raises RuntimeError with libcosim's message on failure."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    work = Path(tempfile.mkdtemp(prefix="reflexstance-ssp-"))
    try:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(work)
        ns = round(h * 1e9)
        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_ssp_file(str(work), step_size=ns)
        indices = {info.name.decode(): info.index for info in execution.slave_infos()}
        observer = CosimObserver.create_time_series(buffer_size=int(round(t_end / h)) + 10)
        execution.add_observer(observer)
        refs = {}
        for comp, names in ((STANCE, ("theta", "omega")), (EXO, ("M",))):
            variables = {v.name.decode(): v.reference for v in execution.slave_variables(indices[comp])}
            for n in names:
                refs[(comp, n)] = variables[n]
                observer.start_time_series(indices[comp], variables[n], CosimVariableType.REAL)
        n_steps = int(round(t_end / h))
        if not execution.step(n_steps):
            raise RuntimeError("libcosim failed to step the system")

        def series(comp, name):
            vals = observer.time_series_real_samples(indices[comp], refs[(comp, name)], from_step=0,
                                                     sample_count=n_steps + 1)
            return np.asarray(vals[1], float), np.asarray(vals[2], float)

        steps_, theta = series(STANCE, "theta")
        _, omega = series(STANCE, "omega")
        _, torque = series(EXO, "M")
        time = np.asarray(steps_, float) * h
        return Coupled(time, theta, omega, torque, h, accepted=n_steps, master="libcosim fixed step")
    finally:
        shutil.rmtree(work, ignore_errors=True)


# ------------------------------------------------------------------ Python master with rollback

class _Exo:
    """AnkleExo.fmu through fmpy."""

    def __init__(self, path: Path, params: Mapping[str, float]):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extracted(Path(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=EXO)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.set(**params)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, **values):
        self.fmu.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, name):
        return self.fmu.getReal([self.vr[name]])[0]

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def master(stance_fmu, exo_fmu, stance_params: Mapping[str, float], K: float, B: float, push: Push,
           t_end: float, h_max: float, h_min: float | None = None, tolerance: float = math.inf) -> Coupled:
    """Gauss-Seidel master with rollback. tolerance = inf: plain fixed steps of h_max.
    h_max must be h_min times a power of two; push edges must be multiples of h_min."""
    h_min = h_max if h_min is None else h_min
    ratio = round(h_max / h_min)
    if ratio < 1 or ratio & (ratio - 1) or abs(ratio * h_min - h_max) > 1e-12:
        raise ValueError(f"h_max / h_min = {h_max / h_min} is not a power of two")
    n_end = round(t_end / h_min)
    edges = {round(push.onset / h_min), round((push.onset + push.duration) / h_min)}
    for e, t in zip(sorted(edges), sorted([push.onset, push.onset + push.duration])):
        if abs(e * h_min - t) > 1e-9:
            raise ValueError(f"push edge {t} is not a multiple of h_min = {h_min}")
    stance = StanceFMU(stance_fmu, name=STANCE)
    exo = _Exo(Path(exo_fmu), dict(K=K, B=B, **push.exo_parameters()))
    try:
        stance.initialize(**stance_params)
        theta, omega = stance.get("theta", "omega")
        exo.set(theta=theta, omega=omega)
        torque = exo.get("M")
        out = Coupled([0.0], [theta], [omega], [torque], h_max, master=f"python master, tolerance {tolerance:g}")
        n, width = 0, ratio
        while n < n_end:
            width = min(width, n_end - n)
            nxt = [e for e in edges if n < e < n + width]
            if nxt:
                width = min(nxt) - n  # land on the push edge
            t, h = n * h_min, width * h_min
            saved = (stance.get_state(), exo.fmu.getFMUstate())
            stance.set(M_p=torque)
            stance.step(t, h)
            theta, omega = stance.get("theta", "omega")
            exo.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            exo.set(theta=theta, omega=omega)
            new_torque = exo.get("M")
            feedback_change = abs((new_torque - torque) - (_push_at(push, t + h) - _push_at(push, t)))
            if feedback_change > tolerance and width > 1:
                stance.set_state(saved[0])
                exo.fmu.setFMUstate(saved[1])
                width //= 2
                out.rejected += 1
            else:
                n += width
                torque = new_torque
                out.accepted += 1
                out.steps.append(h)
                out.time.append(n * h_min)
                out.theta.append(theta)
                out.omega.append(omega)
                out.torque.append(torque)
                if feedback_change < tolerance / 4 and width < ratio:
                    width *= 2
            stance.free_state(saved[0])
            exo.fmu.freeFMUstate(saved[1])
    finally:
        stance.free()
        exo.free()
    out.time, out.theta, out.omega, out.torque = (np.array(v) for v in (out.time, out.theta, out.omega, out.torque))
    return out


def master_taylor(stance_fmu, exo_fmu, stance_params: Mapping[str, float], K: float, B: float, push: Push,
                  t_end: float, h: float, order: int = 1) -> Coupled:
    """Gauss-Seidel master with input extrapolation of the given Taylor `order` (0: the
    coupling torque held over each step, as `master` does; 1: a ramp; 2: a parabola).

    The exo's moment goes to the stance's continuous moment input M_ext (M_p, the discrete
    push input, takes no derivatives). At each communication point t_k, after the exo has
    seen theta(t_k), omega(t_k):
      M_k = exo.M                      -> stance.M_ext by fmi2SetReal,
      theta', omega' at t_k            <- fmi2GetRealOutputDerivatives(order 1) of the stance,
      M'_k                             -> fmi2SetRealInputDerivatives(M_ext, order 1),
      theta'', omega'' at t_k          <- fmi2GetRealOutputDerivatives(order 2),
      M''_k                            -> fmi2SetRealInputDerivatives(M_ext, order 2),
    then both FMUs step over [t_k, t_k + h]. The order matters: omega' depends on M_ext and
    omega'' on M_ext' (the stance's output derivatives are those of its current inputs), so
    each derivative is read after the lower ones were set, and the loop through the exo's
    direct feedthrough is resolved order by order, exactly.

    The exo (pythonfmu) has no derivatives of its own, so M' and M'' are its feedthrough
    differentiated along the stance's Taylor curve c(s) = x + s x' + s^2/2 x'' (x = theta,
    omega), by central differences in s with s = +-h: exact up to rounding for an exo that
    is linear in its inputs, as the PD controller is, and O(h^2) otherwise. The push (the
    exo's own time dependence) is piecewise constant, with its edges on communication
    points, so it has no derivative to add. Extrapolating with the derivatives of order p
    makes the coupling error O(h^(p+1)) (measured: tests/python/test_coupling_derivatives.py).
    """
    if order not in (0, 1, 2):
        raise ValueError(f"order = {order}: this master extrapolates with orders 0, 1 or 2")
    n_end = round(t_end / h)
    for edge in (push.onset, push.onset + push.duration):
        if abs(round(edge / h) * h - edge) > 1e-9:
            raise ValueError(f"push edge {edge} is not a multiple of h = {h}")
    stance = StanceFMU(stance_fmu, name=STANCE)
    exo = _Exo(Path(exo_fmu), dict(K=K, B=B, **push.exo_parameters()))

    def exo_moment(theta, omega):
        exo.set(theta=theta, omega=omega)
        return exo.get("M")

    try:
        stance.initialize(**stance_params)
        theta, omega = stance.get("theta", "omega")
        torque = exo_moment(theta, omega)
        out = Coupled([0.0], [theta], [omega], [torque], h, master=f"python master, Taylor order {order}")
        for k in range(n_end):
            t = k * h
            stance.set(M_ext=torque)
            curve = [(0.0, 0.0), (0.0, 0.0)]  # (theta, omega) derivatives of order 1 and 2
            for j in range(1, order + 1):
                curve[j - 1] = tuple(stance.derivatives(j, "theta", "omega"))

                def along(s):
                    return [x + s * d1 + 0.5 * s * s * d2 for x, d1, d2 in zip((theta, omega), *curve)]

                m_plus, m_minus = exo_moment(*along(h)), exo_moment(*along(-h))
                if j == 1:
                    derivative = (m_plus - m_minus) / (2 * h)
                else:
                    derivative = (m_plus - 2 * torque + m_minus) / (h * h)
                stance.set_derivatives(j, M_ext=derivative)
            exo.set(theta=theta, omega=omega)  # back from the difference quotients
            stance.step(t, h)
            theta, omega = stance.get("theta", "omega")
            exo.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            torque = exo_moment(theta, omega)
            out.accepted += 1
            out.steps.append(h)
            out.time.append((k + 1) * h)
            out.theta.append(theta)
            out.omega.append(omega)
            out.torque.append(torque)
    finally:
        stance.free()
        exo.free()
    out.time, out.theta, out.omega, out.torque = (np.array(v) for v in (out.time, out.theta, out.omega, out.torque))
    return out


def _push_at(push: Push, t: float) -> float:
    return push.amplitude if push.onset - 1e-9 <= t < push.onset + push.duration - 1e-9 else 0.0


def no_exoskeleton(stance_fmu, stance_params, push: Push, t_end: float, h: float):
    """The same push straight on M_p, no exoskeleton (for the comparison of peak sway)."""
    from . import signals
    from .fmu import run

    return run(t_end, h, inputs={"M_p": lambda t: signals.rectangle(t, push.amplitude, push.onset, push.duration)},
               params=stance_params, fmu=stance_fmu)


# ------------------------------------------------------------------ monolithic reference

def monolithic_reference(stance_params: Mapping[str, float], K: float, B: float, push: Push, t_end: float,
                         dt_out: float = 1e-3, tol: float = 1e-10):
    """(times, theta, omega) of the stance model with the PD moment inside its equation of
    motion, integrated by jitcdde (independent model), outputs at multiples of dt_out."""
    import symengine as se
    from jitcdde import jitcdde, t as t_sym, y

    model = reference_model()
    p = model.params(**{k: v for k, v in stance_params.items() if k in model.DEFAULTS})
    m_p = se.Symbol("M_p")
    x = [y(i) for i in range(6)]
    xd = [y(i, t_sym - p["tau"]) for i in range(6)]
    f = model.rhs_symbolic(p, x, xd, m_p - K * x[4] - B * x[5])
    dde = jitcdde(f, control_pars=[m_p], max_delay=p["tau"], verbose=False)
    dde.compile_C(simplify=False, do_cse=False, verbose=False)
    eq = model.equilibrium(p)
    t_on, t_off = push.onset, push.onset + push.duration
    dde.constant_past(eq.state, time=t_on)
    dde.set_integration_parameters(atol=tol, rtol=tol, first_step=1e-4, min_step=1e-14, max_step=dt_out)
    dde.set_parameters(push.amplitude)
    dde.adjust_diff(shift_ratio=model.JUMP_WIDTH_ONSET)
    n_out = int(round(t_end / dt_out))
    times = np.round(np.arange(n_out + 1) * dt_out, 12)
    states = np.tile(eq.state, (n_out + 1, 1))
    breaks = {t_off} | {b + k * p["tau"] for b in (t_on, t_off) for k in (1, 2)}
    targets = sorted(set(times[times > t_on]) | {round(b, 12) for b in breaks if t_on < b < t_end})
    row = {float(tt): i for i, tt in enumerate(times)}
    on = True
    for target in targets:
        state = model._advance_exactly(dde, target)
        if on and abs(target - t_off) < 1e-12:
            dde.set_parameters(0.0)
            dde.adjust_diff(shift_ratio=model.JUMP_RATIO_OFFSET)
            on = False
        i = row.get(float(target))
        if i is not None:
            states[i] = state
    return times, states[:, 4], states[:, 5]


def coupling_error(coupled: Coupled, ref_times: np.ndarray, ref_theta: np.ndarray) -> float:
    """max |theta_coupled - theta_ref| [rad] over all the coupled run's communication points,
    the reference interpolated by a cubic spline (its error, ~dt_out^4 |theta^(4)| away from
    the push edges and ~dt_out^2 times the jump of theta'' at them, is far below the coupling
    errors for dt_out <= 2.5 ms). Sampling only the points that happen to be reference output
    times would skip most of an adaptive run's points and understate its error."""
    from scipy.interpolate import CubicSpline

    inside = (coupled.time >= ref_times[0]) & (coupled.time <= ref_times[-1] + 1e-12)
    spline = CubicSpline(ref_times, ref_theta)
    return float(np.max(np.abs(coupled.theta[inside] - spline(coupled.time[inside]))))


def default_fmus(dest: str | Path = None) -> tuple[Path, Path]:
    """(ReflexStance.fmu, AnkleExo.fmu), building the exo FMU next to the stance FMU if needed."""
    from . import exoskeleton

    stance = fmu_path()
    exo = (Path(dest) if dest else stance.parent) / "AnkleExo.fmu"
    if not exo.is_file() or exo.stat().st_mtime < exoskeleton.SOURCE.stat().st_mtime:
        exo = exoskeleton.build(exo.parent)
    return stance, exo


# ------------------------------------------------------------------ study (CLI)

def convergence_study(steps=(0.02, 0.01, 0.005, 0.0025), K: float = 600.0, B: float = 100.0, push: Push = None,
                      t_end: float = 6.0, stance_params: Mapping[str, float] | None = None, tolerances=(0.1, 0.03, 0.01),
                      libcosim: bool = True, out="out/coupling", quiet: bool = False, plot: bool = True) -> dict:
    """Couples ReflexStance with AnkleExo through every master at every step, compares with
    the monolithic jitcdde reference, writes coupling.csv / coupling.png / stance_exo.ssp."""
    import csv

    push = push or Push()
    stance_params = dict(stance_params or dict(kp=50.0, kv=10.0))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stance, exo = default_fmus()
    ssp = write_ssp(out / "stance_exo.ssp", stance, exo, stance_params, dict(K=K, B=B, **push.exo_parameters()), t_end)
    ref_t, ref_theta, _ = monolithic_reference(stance_params, K, B, push, t_end, dt_out=min(steps) / 2)
    rows, runs = [], {}
    for h in steps:
        masters = [("python-master", lambda: master(stance, exo, stance_params, K, B, push, t_end, h)),
                   ("fmpy-ssp", lambda: simulate_ssp_fmpy(ssp, t_end, h))]
        masters += [(f"taylor-{p}", lambda p=p: master_taylor(stance, exo, stance_params, K, B, push, t_end, h, order=p))
                    for p in (1, 2)]
        if libcosim:
            masters.append(("libcosim", lambda: simulate_libcosim(ssp, t_end, h)))
        for name, fn in masters:
            res = fn()
            runs[(name, h)] = res
            rows.append(dict(master=name, h=h, tolerance=math.inf, accepted=res.accepted, rejected=res.rejected,
                             max_error_rad=coupling_error(res, ref_t, ref_theta)))
    h_max = max(steps)
    for tol in tolerances:
        res = master(stance, exo, stance_params, K, B, push, t_end, h_max, h_min=h_max / 64, tolerance=tol)
        runs[("rollback", tol)] = res
        rows.append(dict(master="python-master-rollback", h=float(np.mean(res.steps)), tolerance=tol,
                         accepted=res.accepted, rejected=res.rejected, max_error_rad=coupling_error(res, ref_t, ref_theta)))
    alone = no_exoskeleton(stance, stance_params, push, t_end, min(steps))
    summary = dict(experiment="coupling", K=K, B=B, push_Nm=push.amplitude, push_s=push.duration,
                   peak_sway_no_exo_rad=float(np.max(np.abs(alone["theta"]))),
                   peak_sway_exo_reference_rad=float(np.max(np.abs(ref_theta))))
    for name in ["python-master", "fmpy-ssp", "taylor-1", "taylor-2"] + (["libcosim"] if libcosim else []):
        errs = [r["max_error_rad"] for r in rows if r["master"] == name]
        summary[f"{name}_observed_order"] = float(np.polyfit(np.log(steps), np.log(errs), 1)[0])
    with open(out / "coupling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
        ax1.plot(alone.time, np.degrees(alone["theta"]), color="0.6", label="no exoskeleton")
        ax1.plot(ref_t, np.degrees(ref_theta), "k-", lw=1.2, label=f"monolithic PD (jitcdde), K={K:g}, B={B:g}")
        r = runs[("fmpy-ssp", h_max)]
        ax1.plot(r.time, np.degrees(r.theta), "--", lw=1, label=f"fmpy SSP, h={h_max:g} s")
        ax1.set_xlim(0.8, min(t_end, 4.0))
        ax1.set_xlabel("time [s]")
        ax1.set_ylabel("theta [deg]")
        ax1.legend(fontsize=7)
        ax1.set_title(f"{push.amplitude:g} N.m push, {push.duration:g} s")
        for name, marker in (("python-master", "o"), ("fmpy-ssp", "s"), ("libcosim", "x"), ("taylor-1", "d"),
                             ("taylor-2", "v")):
            pts = [(r["h"], r["max_error_rad"]) for r in rows if r["master"] == name]
            if pts:
                ax2.loglog(*zip(*pts), marker + "-", label=name)
        pts = [(r["h"], r["max_error_rad"]) for r in rows if r["master"] == "python-master-rollback"]
        ax2.loglog(*zip(*pts), "^", label="rollback master (mean h)")
        hs = np.array(steps)
        ax2.loglog(hs, rows[0]["max_error_rad"] * hs / hs[0], "k:", lw=0.8, label="order 1")
        for p in (1, 2):
            first = [r["max_error_rad"] for r in rows if r["master"] == f"taylor-{p}"][0]
            ax2.loglog(hs, first * (hs / hs[0]) ** (p + 1), "k--" if p == 1 else "k-.", lw=0.8, label=f"order {p + 1}")
        ax2.set_xlabel("communication step h [s]")
        ax2.set_ylabel("max |theta - theta_mono| [rad]")
        ax2.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "coupling.png", dpi=110)
        plt.close(fig)
    summary["rows"] = rows
    if not quiet:
        for k, v in summary.items():
            if k != "rows":
                print(f"  {k:34s} {v:.6g}" if isinstance(v, float) else f"  {k:34s} {v}")
        for r in rows:
            print(f"  {r['master']:24s} h={r['h']:.5f} tol={r['tolerance']:<6g} accepted={r['accepted']:5d} "
                  f"rejected={r['rejected']:3d} error={r['max_error_rad']:.3e} rad")
    summary["runs"] = runs
    return summary


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m reflexstance.coupling",
                                     description="ReflexStance + AnkleExo: SSP (fmpy), rollback master, libcosim, "
                                                 "Taylor-extrapolating masters (input and output derivatives)")
    parser.add_argument("--K", type=float, default=600.0, help="exo stiffness [N.m/rad]")
    parser.add_argument("--B", type=float, default=100.0, help="exo damping [N.m.s/rad]")
    parser.add_argument("--push", type=float, default=10.0, help="push [N.m] for 0.1 s at 1 s")
    parser.add_argument("--steps", default="0.02,0.01,0.005,0.0025")
    parser.add_argument("--t-end", type=float, default=6.0)
    parser.add_argument("--no-libcosim", action="store_true")
    parser.add_argument("--out", default="out/coupling")
    a = parser.parse_args(argv)
    convergence_study(tuple(float(s) for s in a.steps.split(",")), a.K, a.B, Push(a.push), a.t_end,
                      libcosim=not a.no_libcosim, out=a.out)
    print(f"wrote {a.out}/coupling.csv, coupling.png, stance_exo.ssp")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
