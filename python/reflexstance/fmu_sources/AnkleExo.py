"""Ankle exoskeleton / perturbation platform controller, exported as an FMI 2.0
Co-Simulation FMU with pythonfmu (`reflexstance.exoskeleton.build`).

Reads the ankle angle theta [rad] and velocity omega [rad/s] of ReflexStance and returns the
moment on the body
    M [N.m] = push(t) + M_ext - K theta - B omega
an assistive PD torque (K [N.m/rad], B [N.m.s/rad]) plus the platform's perturbation: a
rectangular push of push_amplitude [N.m] on [push_onset, push_onset + push_duration) [s],
and any external moment M_ext a master feeds in. M is a direct feedthrough of the inputs,
computed when read, at the time reached by the last fmi2DoStep (t_now), so a master that
steps, sets theta, omega at t and reads M gets M(t). t_now is a registered (local)
variable, so pythonfmu's FMU state (canGetAndSetFMUstate) rolls it back too.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

# Pushes start and end on communication points; t_now is a sum of step sizes.
EDGE_TOLERANCE = 1e-9


class AnkleExo(Fmi2Slave):
    author = "ReflexStance"
    description = "Ankle exoskeleton PD controller and push platform: M = push(t) + M_ext - K theta - B omega"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.K = 300.0
        self.B = 50.0
        self.push_amplitude = 0.0
        self.push_onset = 1.0
        self.push_duration = 0.1
        self.theta = 0.0
        self.omega = 0.0
        self.M_ext = 0.0
        self.t_now = 0.0
        tunable = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        self.register_variable(Real("K", description="stiffness [N.m/rad]", **tunable))
        self.register_variable(Real("B", description="damping [N.m.s/rad]", **tunable))
        self.register_variable(Real("push_amplitude", description="platform push [N.m]", **tunable))
        self.register_variable(Real("push_onset", description="push start [s]", **tunable))
        self.register_variable(Real("push_duration", description="push length [s]", **tunable))
        self.register_variable(Real("theta", causality=Fmi2Causality.input, description="ankle angle [rad]"))
        self.register_variable(Real("omega", causality=Fmi2Causality.input, description="ankle velocity [rad/s]"))
        self.register_variable(Real("M_ext", causality=Fmi2Causality.input, description="external moment [N.m]"))
        self.register_variable(Real("t_now", causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
                                    description="time reached by the last step [s]"))
        self.register_variable(Real("M", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    description="moment on the body [N.m]", getter=self.moment))

    def push(self, t):
        on = self.push_onset - EDGE_TOLERANCE <= t < self.push_onset + self.push_duration - EDGE_TOLERANCE
        return self.push_amplitude if on else 0.0

    def moment(self):
        return self.push(self.t_now) + self.M_ext - self.K * self.theta - self.B * self.omega

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t_now = start_time

    def do_step(self, current_time, step_size):
        self.t_now = current_time + step_size
        return True
