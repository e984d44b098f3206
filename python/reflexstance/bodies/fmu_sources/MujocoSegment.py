"""The paper's body (Appendix A: mass, l_com, inertia about the ankle, g) as a MuJoCo model:
one rigid segment on a hinge at the ankle, written in MJCF (not our equations), exported as
an FMI 2.0 Co-Simulation FMU with pythonfmu (`reflexstance.bodies.build_fmu("mujoco")`).

MJCF: a body with its centre of mass `l_com` [m] above a hinge about world y through the
origin, mass `mass` [kg], central inertia `inertia - mass l_com^2` [kg.m^2] (so `inertia` is
about the ankle), gravity `g` [m/s^2] along -z, no damping, armature or limit; MuJoCo's RK4
on substeps of at most `max_substep` (0.1 ms). A rotation about +y carries +z into +x: the
hinge angle is the forward lean, theta [rad], as in the stance model; the moments are applied
as the hinge's generalised force (qfrc_applied), M_mus + M_p [N.m], positive tilts forward.

Inputs M_mus (the muscles: ReflexAnkle.M_mus) and M_p [N.m]; outputs theta [rad], omega
[rad/s]; the push, refusals and fall as body_slave.py says.

Interface stiffness: the input dM_mus_dtheta [N.m/rad] (ReflexAnkle's directional derivative
of M_mus along theta, from fmi2GetDirectionalDerivative) makes the held moment follow the
body's motion over the step, M_mus + dM_mus_dtheta (theta - theta_k) with theta_k the angle
at the communication point: a joint spring in MuJoCo's terms (jnt_stiffness =
-dM_mus_dtheta, qpos_spring = theta_k), evaluated at every RK4 stage. 0 (the default): held.
"""
from body_slave import BodySlave
from pythonfmu import Fmi2Causality, Fmi2Variability, Real

MJCF = """<mujoco model="single_segment">
  <option timestep="1e-4" integrator="RK4" gravity="0 0 {minus_g!r}"/>
  <worldbody>
    <body name="segment">
      <joint name="ankle" type="hinge" axis="0 1 0" pos="0 0 0" damping="0" armature="0" limited="false"/>
      <inertial pos="0 0 {l_com!r}" mass="{mass!r}" diaginertia="{ic!r} {ic!r} {ic!r}"/>
    </body>
  </worldbody>
</mujoco>"""


class MujocoSegment(BodySlave):
    author = "ReflexStance"
    description = "The stance model's body as a MuJoCo hinge: I theta'' = M_p + M_mus + m g l sin(theta), in MuJoCo's own terms"
    MOMENTS = (("M_mus", "muscle moment of both legs, positive tilts forward [N.m]"),)
    OTHER_INPUTS = (("dM_mus_dtheta", "slope of M_mus in theta over the step (0: held) [N.m/rad]"),)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass, self.l_com, self.inertia, self.g, self.theta_0 = 80.0, 1.0, 121.6, 9.81, 0.0
        for name, doc in (("mass", "body mass [kg]"), ("l_com", "ankle to centre of mass [m]"),
                          ("inertia", "moment of inertia about the ankle [kg.m2]"), ("g", "gravity [m/s2]"),
                          ("theta_0", "initial angle [rad]")):
            self.register_variable(Real(name, description=doc, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.model = self.data = None
        self.register_outputs((("theta", "forward lean about the ankle [rad]", lambda: float(self.data.qpos[0]) if self.data else self.theta_0),
                               ("omega", "its angular velocity [rad/s]", lambda: float(self.data.qvel[0]) if self.data else 0.0)))

    def build(self):
        import mujoco

        central = self.inertia - self.mass * self.l_com ** 2
        if not central > 0:
            raise ValueError(f"inertia = {self.inertia} kg.m2 must exceed mass * l_com^2 = {self.mass * self.l_com ** 2:g} "
                             "(the segment's inertia about its own centre of mass must be positive)")
        self.model = mujoco.MjModel.from_xml_string(MJCF.format(minus_g=-self.g, l_com=self.l_com, mass=self.mass, ic=central))
        self.data = mujoco.MjData(self.model)
        self.data.qpos[0] = self.theta_0
        mujoco.mj_forward(self.model, self.data)

    def begin_step(self):
        self.model.jnt_stiffness[0] = -self.moment("dM_mus_dtheta")
        self.model.qpos_spring[0] = self.data.qpos[0]

    def advance(self, t, dt, push):
        import mujoco

        self.model.opt.timestep = dt
        self.data.qfrc_applied[0] = self.moment("M_mus") + push
        mujoco.mj_step(self.model, self.data)
        if self.data.warning.number.any():
            return f"MuJoCo warnings {list(self.data.warning.number)} (bad acceleration or instability)"
        return None

    def lean(self):
        return float(self.data.qpos[0])
