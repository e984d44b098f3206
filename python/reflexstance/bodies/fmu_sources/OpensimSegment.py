"""The paper's body (Appendix A: mass, l_com, inertia about the ankle, g) as an OpenSim model:
one Body on a PinJoint to ground, driven by a CoordinateActuator, built through OpenSim's
API (not our equations) and stepped by one OpenSim Manager, exported as an FMI 2.0
Co-Simulation FMU with pythonfmu (`reflexstance.bodies.build_fmu("opensim")`).

Model: Body `segment` (mass `mass` [kg], centre of mass `l_com` [m] up its y axis, central
inertia `inertia - mass l_com^2` [kg.m^2]) on PinJoint `ankle` (about ground z), gravity
`g` [m/s^2] along -y. A rotation about +z carries +y into -x: the coordinate is the lean
towards -x, theta [rad], forward positive as in the stance model. The moment M_mus + M_p
[N.m] is the CoordinateActuator's overridden actuation (optimal force 1 N.m), set before
each substep (then the state realized to Dynamics, which the Manager needs). The Manager's
integrator (Runge-Kutta-Merson, error controlled) at accuracy `accuracy` (1e-9): it decides
the coupling error, not the substep.

Inputs M_mus (the muscles: ReflexAnkle.M_mus) and M_p [N.m]; outputs theta [rad], omega
[rad/s]; the push, refusals and fall as body_slave.py says.
"""
from body_slave import BodySlave
from pythonfmu import Fmi2Causality, Fmi2Variability, Real


class OpensimSegment(BodySlave):
    author = "ReflexStance"
    description = "The stance model's body as an OpenSim PinJoint model: I theta'' = M_p + M_mus + m g l sin(theta), in OpenSim's own terms"
    MOMENTS = (("M_mus", "muscle moment of both legs, positive tilts forward [N.m]"),)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass, self.l_com, self.inertia, self.g, self.theta_0, self.accuracy = 80.0, 1.0, 121.6, 9.81, 0.0, 1e-9
        for name, doc in (("mass", "body mass [kg]"), ("l_com", "ankle to centre of mass [m]"),
                          ("inertia", "moment of inertia about the ankle [kg.m2]"), ("g", "gravity [m/s2]"),
                          ("theta_0", "initial angle [rad]"), ("accuracy", "accuracy of OpenSim's integrator [-]")):
            self.register_variable(Real(name, description=doc, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.max_substep = 1.0  # the Manager controls its own error: one integrate per step
        self.state = None
        self.register_outputs((("theta", "forward lean about the ankle [rad]", lambda: self._q(0)),
                               ("omega", "its angular velocity [rad/s]", lambda: self._q(1))))

    def _q(self, which):
        if self.state is None:
            return self.theta_0 if which == 0 else 0.0
        return self.coordinate.getValue(self.state) if which == 0 else self.coordinate.getSpeedValue(self.state)

    def build(self):
        import math

        import opensim as osim

        osim.Logger.setLevelString("error")
        central = self.inertia - self.mass * self.l_com ** 2
        if not central > 0:
            raise ValueError(f"inertia = {self.inertia} kg.m2 must exceed mass * l_com^2 = {self.mass * self.l_com ** 2:g} "
                             "(the segment's inertia about its own centre of mass must be positive)")
        model = osim.Model()
        model.setName("single_segment")
        model.setGravity(osim.Vec3(0, -self.g, 0))
        body = osim.Body("segment", self.mass, osim.Vec3(0, self.l_com, 0), osim.Inertia(central, central, central))
        model.addBody(body)
        joint = osim.PinJoint("ankle", model.getGround(), osim.Vec3(0), osim.Vec3(0), body, osim.Vec3(0), osim.Vec3(0))
        joint.updCoordinate().setName("theta")
        model.addJoint(joint)
        actuator = osim.CoordinateActuator("theta")
        actuator.setName("ankle_moment")
        actuator.setOptimalForce(1.0)
        actuator.setMinControl(-math.inf)
        actuator.setMaxControl(math.inf)
        model.addForce(actuator)
        state = model.initSystem()
        self.coordinate = model.getCoordinateSet().get("theta")
        self.coordinate.setValue(state, self.theta_0)
        actuator.overrideActuation(state, True)
        actuator.setOverrideActuation(state, 0.0)
        self.model, self.actuator = model, actuator
        self.manager = osim.Manager(model)
        self.manager.setIntegratorAccuracy(self.accuracy)
        state.setTime(self.start_time)
        self.manager.initialize(state)
        self.state = self.manager.getState()
        model.realizeVelocity(self.state)

    def advance(self, t, dt, push):
        state = self.manager.getState()
        self.actuator.setOverrideActuation(state, self.moment("M_mus") + push)
        self.model.realizeDynamics(state)
        try:
            self.state = self.manager.integrate(t + dt)
        except RuntimeError as e:
            return f"OpenSim's integrator failed: {e}"
        self.model.realizeVelocity(self.state)
        return None

    def lean(self):
        return self._q(0)
