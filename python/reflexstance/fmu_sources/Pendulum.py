"""The body of the stance model without its muscles: an inverted pendulum about the ankle,
exported as an FMI 2.0 Co-Simulation FMU with pythonfmu (`reflexstance.ankle_coupling.build_pendulum`),
written independently of the Rust code to be driven by ReflexAnkle.fmu:

    I theta'' = M_p(t) + M_mus(t) + m g l sin(theta)            (docs/model.md, Eq. 1)

with I = 121.6 kg m^2, m = 80 kg, g = 9.81 m/s^2, l = 1 m (the stance model's defaults),
theta forward positive [rad], omega = theta' [rad/s]. M_p is a rectangular push of
push_amplitude [N.m] on [push_onset, push_onset + push_duration) [s] (edges on communication
points). M_mus [N.m] is the muscle moment from the actuator.

pythonfmu 0.7 has no fmi2SetRealInputDerivatives, so the moment's Taylor polynomial over a
step comes in as two more inputs: dM_mus [N.m/s] and ddM_mus [N.m/s^2] (zero: held). Over a
step starting at t0 the pendulum sees M_mus(t) = M_mus + dM_mus (t - t0) + ddM_mus (t - t0)^2 / 2
and integrates with classical RK4 on substeps of at most 0.1 ms (its own error, ~h^4, is far
below any coupling error measured).

Outputs: theta, omega (states: no direct feedthrough); alpha = theta'' [rad/s^2] and
jerk = theta''' [rad/s^3], which do depend on M_mus, dM_mus at the current time (a master
uses them for the actuator's input derivatives: theta' = omega, theta'' = alpha, omega' = alpha,
omega'' = jerk).
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

EDGE_TOLERANCE = 1e-9
MAX_SUBSTEP = 1e-4


class Pendulum(Fmi2Slave):
    author = "ReflexStance"
    description = "Inverted pendulum about the ankle: I theta'' = M_p + M_mus + m g l sin(theta)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.inertia = 121.6
        self.mass = 80.0
        self.g = 9.81
        self.l_com = 1.0
        self.theta_0 = 0.0
        self.push_amplitude = 0.0
        self.push_onset = 0.5
        self.push_duration = 0.1
        self.M_mus = 0.0
        self.dM_mus = 0.0
        self.ddM_mus = 0.0
        self.theta = 0.0
        self.omega = 0.0
        self.t_now = 0.0
        fixed = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        for name, doc in (("inertia", "moment of inertia about the ankle [kg.m2]"), ("mass", "body mass [kg]"),
                          ("g", "gravity [m/s2]"), ("l_com", "ankle to centre of mass [m]"),
                          ("theta_0", "initial angle [rad]"), ("push_amplitude", "push [N.m]"),
                          ("push_onset", "push start [s]"), ("push_duration", "push length [s]")):
            self.register_variable(Real(name, description=doc, **fixed))
        for name, doc in (("M_mus", "muscle moment [N.m]"), ("dM_mus", "its time derivative [N.m/s]"),
                          ("ddM_mus", "its second time derivative [N.m/s2]")):
            self.register_variable(Real(name, causality=Fmi2Causality.input, description=doc))
        self.register_variable(Real("theta", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    description="ankle angle [rad]"))
        self.register_variable(Real("omega", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    description="angular velocity [rad/s]"))
        self.register_variable(Real("alpha", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    description="angular acceleration [rad/s2]", getter=self.alpha))
        self.register_variable(Real("jerk", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    description="its time derivative [rad/s3]", getter=self.jerk))
        self.register_variable(Real("t_now", causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
                                    description="time reached by the last step [s]"))

    def push(self, t):
        on = self.push_onset - EDGE_TOLERANCE <= t < self.push_onset + self.push_duration - EDGE_TOLERANCE
        return self.push_amplitude if on else 0.0

    def acceleration(self, t, theta, moment):
        return (self.push(t) + moment + self.mass * self.g * self.l_com * math.sin(theta)) / self.inertia

    def alpha(self):
        return self.acceleration(self.t_now, self.theta, self.M_mus)

    def jerk(self):
        return (self.dM_mus + self.mass * self.g * self.l_com * math.cos(self.theta) * self.omega) / self.inertia

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t_now = start_time

    def exit_initialization_mode(self):
        self.theta = self.theta_0
        self.omega = 0.0

    def do_step(self, current_time, step_size):
        n = max(1, math.ceil(step_size / MAX_SUBSTEP - 1e-9))
        h = step_size / n
        # The push is piecewise constant with edges on communication points: its value
        # over this step is the one at its start.
        t0, push = current_time, self.push(current_time)
        m0, m1, m2 = self.M_mus, self.dM_mus, self.ddM_mus
        k = (self.mass * self.g * self.l_com, self.inertia)

        def f(s, theta, omega):
            moment = m0 + s * (m1 + 0.5 * s * m2)
            return omega, (push + moment + k[0] * math.sin(theta)) / k[1]

        theta, omega = self.theta, self.omega
        for i in range(n):
            s = i * h
            a1, b1 = f(s, theta, omega)
            a2, b2 = f(s + h / 2, theta + h / 2 * a1, omega + h / 2 * b1)
            a3, b3 = f(s + h / 2, theta + h / 2 * a2, omega + h / 2 * b2)
            a4, b4 = f(s + h, theta + h * a3, omega + h * b3)
            theta += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            omega += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
        self.theta, self.omega = theta, omega
        self.t_now = t0 + step_size
        return True
