"""Ankle exoskeleton / perturbation platform controller, exported as an FMI 2.0
Co-Simulation FMU with pythonfmu (`reflexstance.exoskeleton.build`).

Reads the ankle angle theta [rad] and velocity omega [rad/s] of ReflexStance and returns the
moment on the body M [N.m] = M_ext - K theta - B omega: an assistive PD torque (K [N.m/rad],
B [N.m.s/rad]) plus an external perturbation M_ext passed through (the platform's push).
M is a direct feedthrough of the inputs (computed when read, no internal state), so a
master that sets theta, omega and reads M at the same communication point gets
M(t) = M_ext(t) - K theta(t) - B omega(t).
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class AnkleExo(Fmi2Slave):
    author = "ReflexStance"
    description = "Ankle exoskeleton PD controller: M = M_ext - K theta - B omega"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.K = 300.0
        self.B = 50.0
        self.theta = 0.0
        self.omega = 0.0
        self.M_ext = 0.0
        self.register_variable(Real("K", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                    description="stiffness [N.m/rad]"))
        self.register_variable(Real("B", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                    description="damping [N.m.s/rad]"))
        self.register_variable(Real("theta", causality=Fmi2Causality.input, description="ankle angle [rad]"))
        self.register_variable(Real("omega", causality=Fmi2Causality.input, description="ankle velocity [rad/s]"))
        self.register_variable(Real("M_ext", causality=Fmi2Causality.input, description="external push [N.m]"))
        self.register_variable(Real("M", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    description="moment on the body [N.m]",
                                    getter=lambda: self.M_ext - self.K * self.theta - self.B * self.omega))

    def do_step(self, current_time, step_size):
        return True
