"""A two-segment body for ReflexAnkle.fmu: legs (ankle to hip) and trunk (above the hip) as a
double inverted pendulum in the sagittal plane, exported with pythonfmu
(`reflexstance.two_segment.build`). Written independently of the Rust code.

Absolute segment angles from vertical, forward positive: phi1 (legs), phi2 (trunk). The
joint angles are theta_ankle = phi1 and theta_hip = phi2 - phi1 (trunk flexed forward on
the legs positive). With the leg COM at c1 above the ankle, the hip at L1, the trunk COM c2
above the hip (Lagrange, generalized forces of the ankle moment M_ankle on the legs, the hip
moment M_hip between legs and trunk, and a horizontal push force F at the trunk's COM):

    M11 phi1'' + M12 phi2'' + m2 L1 c2 sin(phi1 - phi2) phi2'^2 - (m1 c1 + m2 L1) g sin phi1
        = M_ankle - M_hip + F L1 cos phi1
    M12 phi1'' + M22 phi2'' - m2 L1 c2 sin(phi1 - phi2) phi1'^2 - m2 c2 g sin phi2
        = M_hip + F c2 cos phi2
    M11 = I1 + m1 c1^2 + m2 L1^2,  M12 = m2 L1 c2 cos(phi1 - phi2),  M22 = I2 + m2 c2^2

Defaults: 80 kg in all (legs 28 kg, trunk with head and arms 52 kg), L1 = 0.9 m, c1 = 0.5 m,
c2 = 0.3 m, I1 = 2.8 kg m^2, I2 = 2.6 kg m^2 about the segments' COMs. The push is F =
push_force [N] on [push_onset, push_onset + push_duration) (edges on communication points).
Inputs are held over a step (a fixed-step SSP master); classical RK4 on substeps of at most
0.1 ms.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

EDGE_TOLERANCE = 1e-9
MAX_SUBSTEP = 1e-4


class DoublePendulum(Fmi2Slave):
    author = "ReflexStance"
    description = "Legs and trunk as a double inverted pendulum driven by ankle and hip moments"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m1, self.m2, self.L1, self.c1, self.c2, self.I1, self.I2, self.g = 28.0, 52.0, 0.9, 0.5, 0.3, 2.8, 2.6, 9.81
        self.push_force, self.push_onset, self.push_duration = 0.0, 0.5, 0.1
        self.M_ankle = self.M_hip = 0.0
        self.phi1 = self.phi2 = self.w1 = self.w2 = 0.0
        self.t_now = 0.0
        tunable = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        for name, doc in (("m1", "legs mass [kg]"), ("m2", "trunk mass [kg]"), ("L1", "ankle to hip [m]"),
                          ("c1", "ankle to legs COM [m]"), ("c2", "hip to trunk COM [m]"),
                          ("I1", "legs inertia about their COM [kg.m2]"), ("I2", "trunk inertia about its COM [kg.m2]"),
                          ("g", "gravity [m/s2]"), ("push_force", "horizontal push at the trunk COM [N]"),
                          ("push_onset", "push start [s]"), ("push_duration", "push length [s]")):
            self.register_variable(Real(name, description=doc, **tunable))
        self.register_variable(Real("M_ankle", causality=Fmi2Causality.input, description="ankle moment on the legs [N.m]"))
        self.register_variable(Real("M_hip", causality=Fmi2Causality.input, description="hip moment on the trunk [N.m]"))
        out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous)
        self.register_variable(Real("theta_ankle", description="legs from vertical [rad]", getter=lambda: self.phi1, **out))
        self.register_variable(Real("omega_ankle", description="its rate [rad/s]", getter=lambda: self.w1, **out))
        self.register_variable(Real("theta_hip", description="trunk on legs, flexion positive [rad]",
                                    getter=lambda: self.phi2 - self.phi1, **out))
        self.register_variable(Real("omega_hip", description="its rate [rad/s]", getter=lambda: self.w2 - self.w1, **out))
        self.register_variable(Real("theta_trunk", description="trunk from vertical [rad]", getter=lambda: self.phi2, **out))
        for name in ("phi1", "phi2", "w1", "w2", "t_now"):
            self.register_variable(Real(name, causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
                                        description="state"))

    def push(self, t):
        on = self.push_onset - EDGE_TOLERANCE <= t < self.push_onset + self.push_duration - EDGE_TOLERANCE
        return self.push_force if on else 0.0

    def accelerations(self, p1, p2, w1, w2, force):
        m1, m2, L1, c1, c2, g = self.m1, self.m2, self.L1, self.c1, self.c2, self.g
        d = p1 - p2
        a11 = self.I1 + m1 * c1 * c1 + m2 * L1 * L1
        a12 = m2 * L1 * c2 * math.cos(d)
        a22 = self.I2 + m2 * c2 * c2
        b1 = (self.M_ankle - self.M_hip + force * L1 * math.cos(p1) + (m1 * c1 + m2 * L1) * g * math.sin(p1)
              - m2 * L1 * c2 * math.sin(d) * w2 * w2)
        b2 = self.M_hip + force * c2 * math.cos(p2) + m2 * c2 * g * math.sin(p2) + m2 * L1 * c2 * math.sin(d) * w1 * w1
        det = a11 * a22 - a12 * a12
        return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t_now = start_time

    def do_step(self, current_time, step_size):
        n = max(1, math.ceil(step_size / MAX_SUBSTEP - 1e-9))
        h = step_size / n
        force = self.push(current_time)

        def f(y):
            a1, a2 = self.accelerations(y[0], y[1], y[2], y[3], force)
            return (y[2], y[3], a1, a2)

        y = (self.phi1, self.phi2, self.w1, self.w2)
        for _ in range(n):
            k1 = f(y)
            k2 = f(tuple(a + h / 2 * b for a, b in zip(y, k1)))
            k3 = f(tuple(a + h / 2 * b for a, b in zip(y, k2)))
            k4 = f(tuple(a + h * b for a, b in zip(y, k3)))
            y = tuple(a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4))
        self.phi1, self.phi2, self.w1, self.w2 = y
        self.t_now = current_time + step_size
        return True
