"""What every body FMU of reflexstance.bodies shares (pythonfmu, FMI 2.0 Co-Simulation):
the push, the checks on the moments it is handed, the fall, and fixed substeps.

* Moments in [N.m] are inputs; a value that is not finite is refused: the input keeps its
  previous value, the FMU logs the variable, the value and the reason with status
  fmi2Error, and every fmi2DoStep returns fmi2Discard, naming it, without advancing, until
  a finite value is set. (pythonfmu maps any Python exception to fmi2Fatal and destroys the
  instance, so no callback here raises; fmi2SetReal itself returns fmi2OK.) A model that
  cannot be built from its parameters is reported the same way at the first step. A push `M_p` [N.m] about the ankle axis is an input too, and a rectangular
  push (`push_amplitude` [N.m] on [`push_onset`, `push_onset` + `push_duration`) [s], edges
  on communication points) is added to it, so an SSP system with no source runs the
  reference push.
* A body that falls (|lean| >= `theta_fall` [rad], or a simulator that fails) ends the run
  as ReflexStance.fmu does: fmi2DoStep returns fmi2Discard with the reason logged, the
  outputs `fell` (1) and `fall_time` [s] (the start of the step in which it fell) say so
  (pythonfmu has no fmi2GetBooleanStatus(fmi2Terminated); fmi2GetRealStatus
  (fmi2LastSuccessfulTime) gives the same time), and every later fmi2DoStep is refused.
* Each communication step h is integrated in n = ceil(h / max_substep) equal substeps with
  the inputs held.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

EDGE_TOLERANCE = 1e-9


class BodySlave(Fmi2Slave):
    #: (name, description) of the moment inputs [N.m], set by the subclass before super().__init__
    MOMENTS = ()
    #: (name, description) of further inputs that must be finite (e.g. an interface stiffness)
    OTHER_INPUTS = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.push_amplitude = 0.0
        self.push_onset = 1.0
        self.push_duration = 0.1
        self.theta_fall = 0.5
        self.max_substep = 1e-4
        self.fell = 0
        self.fall_time = math.nan
        self.message = ""
        self._refused = {}     # input -> why its last value was refused
        self._broken = None    # why the model could not be built
        self._moments = {name: 0.0 for name, _ in self.MOMENTS + self.OTHER_INPUTS + (("M_p", ""),)}
        tunable = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        for name, doc in (("push_amplitude", "rectangular push added to M_p [N.m]"),
                          ("push_onset", "its start [s]"), ("push_duration", "its length [s]"),
                          ("theta_fall", "lean at which the body has fallen [rad]"),
                          ("max_substep", "longest internal step of the simulator [s]")):
            self.register_variable(Real(name, description=doc, **tunable))
        for name, doc in self.MOMENTS + self.OTHER_INPUTS + (("M_p", "external push about the ankle axis, positive tilts forward [N.m]"),):
            self.register_variable(Real(name, causality=Fmi2Causality.input, description=doc,
                                        getter=lambda n=name: self._moments[n],
                                        setter=lambda v, n=name: self._set_moment(n, v)))
        self.register_variable(Integer("fell", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                       description="1 once the body has fallen (the run is over)"))
        self.register_variable(String("message", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                      description="the last refusal, failure or fall, with its reason ('' while none)"))
        self.register_variable(Real("fall_time", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                    description="start of the step in which the body fell [s], NaN while standing"))

    def report(self, text, status):
        """Logs `text` (pythonfmu passes it on only with debug logging on) and keeps it in `message`."""
        self.message = text
        self.log(text, status)

    def register_outputs(self, outputs):
        """outputs: (name, description, getter) of continuous outputs."""
        for name, doc, getter in outputs:
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        description=doc, getter=getter))

    def _set_moment(self, name, value):
        value = float(value)
        if not math.isfinite(value):
            what = "a moment must be finite [N.m]" if name not in dict(self.OTHER_INPUTS) else "it must be finite"
            reason = f"{name} = {value} refused: {what}; {name} stays {self._moments[name]!r}"
            self._refused[name] = reason
            self.report(reason, Fmi2Status.error)
            return
        self._refused.pop(name, None)
        self._moments[name] = value

    def moment(self, name):
        return self._moments[name]

    def push(self, t):
        on = self.push_onset - EDGE_TOLERANCE <= t < self.push_onset + self.push_duration - EDGE_TOLERANCE
        return self._moments["M_p"] + (self.push_amplitude if on else 0.0)

    # -- to be written by each body
    def build(self):
        """Creates the simulator's model at the parameters set (before initialization ends)."""
        raise NotImplementedError

    def begin_step(self):
        """Called once at the communication point, before the substeps."""

    def advance(self, t, dt, push):
        """Integrates [t, t + dt] with the inputs held; returns None or the reason it failed."""
        raise NotImplementedError

    def lean(self):
        """The lean [rad] that decides a fall."""
        raise NotImplementedError

    # -- FMI
    def setup_experiment(self, start_time, stop_time, tolerance):
        self.start_time = start_time

    def exit_initialization_mode(self):
        try:
            self.build()
        except Exception as e:  # noqa: BLE001  (pythonfmu turns an exception into fmi2Fatal)
            self._broken = f"the model could not be built: {e}"
            self.report(self._broken, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            return self._do_step(current_time, step_size)
        except Exception as e:  # noqa: BLE001
            self.report(f"fmi2DoStep({current_time:g}, {step_size:g}) failed: {type(e).__name__}: {e}", Fmi2Status.error)
            return False

    def _do_step(self, current_time, step_size):
        if self._broken or self._refused:
            reason = self._broken or "; ".join(self._refused.values())
            self.report(f"fmi2DoStep({current_time:g}) not taken: {reason}", Fmi2Status.discard)
            return False
        if self.fell:
            self.report(f"fmi2DoStep({current_time:g}): the body fell at t = {self.fall_time:g} s; the run is over",
                        Fmi2Status.discard)
            return False
        if not step_size > 0:
            self.report(f"fmi2DoStep: step size {step_size} must be positive", Fmi2Status.error)
            return False
        n = max(1, math.ceil(step_size / self.max_substep - 1e-9))
        push = self.push(current_time)
        self.begin_step()
        failure = None
        for i in range(n):
            failure = self.advance(current_time + i * step_size / n, step_size / n, push)
            if failure:
                break
        if failure is None and abs(self.lean()) >= self.theta_fall:
            failure = f"|lean| = {abs(self.lean()):.4g} rad reached theta_fall = {self.theta_fall:g} rad"
        if failure:
            self.fell, self.fall_time = 1, current_time
            self.report(f"the body fell in the step from t = {current_time:g} s: {failure}", Fmi2Status.discard)
            return False
        return True
