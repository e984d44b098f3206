"""MyoLeg (myo-sim's `myolegs`, MuJoCo) standing on both feet about coaxial ankles, its own
muscles removed and the other joints locked (myoleg_model.py says what is changed and why),
as an FMI 2.0 Co-Simulation FMU with pythonfmu (`reflexstance.bodies.build_fmu("myoleg")`),
to be balanced by two ReflexAnkle instances (n_legs = 1 each).

Inputs [N.m], positive tilts the body forward:
* M_ank_l, M_ank_r: the moment at each ankle (generalised force of the joint
  ankle_angle_l / _r: between shank and foot);
* M_p: a push about the ankle axis, applied as a pure couple to the body above the ankles
  (as M_p acts on the stance model's pendulum), plus the push_* rectangle (body_slave.py).

Outputs, in the stance model's convention (forward positive, zero upright):
* theta_l, omega_l, theta_r, omega_r [rad, rad/s]: each ankle's joint angle less its
  upright value (positive = dorsiflexion, which leans the body forward on flat feet);
* theta_lean, omega_lean [rad, rad/s]: the lean of the centre of mass above the ankles about
  the ankle axis (the pendulum's theta); com_sway [m]: its forward displacement from upright;
* cop [m]: the centre of pressure of the floor on the feet, forward of the ankle axis;
  foot_lift [m]: the largest rise of a foot's origin above its upright height (0 while the
  feet stay down).

Parameters: timestep (MuJoCo's, 0.25 ms; each communication step is a whole number of
them, `max_substep`), contact_timeconst (solref of the floor, 0.002 s), ankle_armature
(myo-sim's 0.01 kg.m^2), theta_fall (0.5 rad as ReflexStance). A MuJoCo warning (a bad acceleration: MuJoCo would reset the data and go
on) ends the run as a fall does, with the warning as the reason.
"""
import math

import numpy as np
from body_slave import BodySlave
from pythonfmu import Fmi2Causality, Fmi2Variability, Real


class MyoLegStanding(BodySlave):
    author = "ReflexStance"
    description = "MyoLeg (myo-sim, MuJoCo) standing on both feet about coaxial ankles, without its own muscles: ankle moments and a push in, ankle angles and sway out"
    MOMENTS = (("M_ank_l", "moment at the left ankle, positive leans forward (dorsiflexes) [N.m]"),
               ("M_ank_r", "moment at the right ankle, positive leans forward (dorsiflexes) [N.m]"))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.timestep = 2.5e-4
        self.contact_timeconst = 0.002
        self.ankle_armature = 0.01
        for name, doc in (("timestep", "MuJoCo's time step [s]"),
                          ("contact_timeconst", "time constant of the floor contact (solref) [s]"),
                          ("ankle_armature", "armature of each ankle joint (myo-sim's: 0.01) [kg.m2]")):
            self.register_variable(Real(name, description=doc, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.model = None
        self._out = dict.fromkeys(("theta_l", "omega_l", "theta_r", "omega_r", "theta_lean", "omega_lean",
                                   "com_sway", "cop", "foot_lift"), 0.0)
        self.register_outputs([(name, doc, lambda n=name: self._out[n]) for name, doc in (
            ("theta_l", "left ankle angle less upright, dorsiflexion positive [rad]"),
            ("omega_l", "its velocity [rad/s]"),
            ("theta_r", "right ankle angle less upright, dorsiflexion positive [rad]"),
            ("omega_r", "its velocity [rad/s]"),
            ("theta_lean", "lean of the centre of mass above the ankles about the ankle axis, forward positive [rad]"),
            ("omega_lean", "its velocity [rad/s]"),
            ("com_sway", "forward displacement of that centre of mass from upright [m]"),
            ("cop", "centre of pressure forward of the ankle axis [m]"),
            ("foot_lift", "largest rise of a foot above its upright height [m]"))])

    def build(self):
        import myoleg_model

        self.mm = myoleg_model
        self.max_substep = self.timestep
        self.model, self.data, self.info = myoleg_model.build(timestep=self.timestep,
                                                              contact_timeconst=self.contact_timeconst,
                                                              ankle_armature=self.ankle_armature)
        m, d, info = self.model, self.data, self.info
        self.dofs = list(info["ankle_dofs"])
        self.qadr = list(info["ankle_qpos"])
        self.feet = [m.body(b).id for b in ("calcn_l", "calcn_r")]
        self.feet_z0 = d.xpos[self.feet, 2].copy()
        self.com0 = myoleg_model.lean(m, d, info)[1].copy()
        self.root = info["upper_body"]
        self.com_local = d.xmat[self.root].reshape(3, 3).T @ (self.com0 - d.xpos[self.root])
        self.fwd = np.asarray(info["forward"], float)
        self._f6 = np.zeros(6)
        self._update()

    def _update(self):
        """All outputs from the current state (once per communication point)."""
        import mujoco

        m, d, info = self.model, self.data, self.info
        q = d.qpos[self.qadr] - info["q_upright"]
        out = self._out
        out["theta_l"], out["theta_r"] = float(q[0]), float(q[1])
        out["omega_l"], out["omega_r"] = float(d.qvel[self.dofs[0]]), float(d.qvel[self.dofs[1]])
        # The body above the ankles is one rigid body (hips and knees locked): its centre of
        # mass is fixed in the free joint's frame, and its angular velocity is the free
        # joint's (qvel[3:6], in that frame). The same lean as myoleg_model.lean, cheaper.
        rot = d.xmat[self.root].reshape(3, 3)
        com = d.xpos[self.root] + rot @ self.com_local
        w = rot @ d.qvel[3:6]
        left, right = info["ankle_joints"]
        point = 0.5 * (d.xanchor[left] + d.xanchor[right])
        ax, ay, az = d.xaxis[left]
        rx, ry, rz = com - point
        ra = rx * ax + ry * ay + rz * az
        rx, ry, rz = rx - ra * ax, ry - ra * ay, rz - ra * az
        ux, uy, uz = -az * ax, -az * ay, 1.0 - az * az            # up, normal to the axis
        fx, fy, fz = ay * uz - az * uy, az * ux - ax * uz, ax * uy - ay * ux  # axis x up
        if fx * self.fwd[0] + fy * self.fwd[1] + fz * self.fwd[2] < 0:
            fx, fy, fz = -fx, -fy, -fz
        vx, vy, vz = w[1] * rz - w[2] * ry, w[2] * rx - w[0] * rz, w[0] * ry - w[1] * rx  # w x r
        rf, ru = rx * fx + ry * fy + rz * fz, rx * ux + ry * uy + rz * uz
        vf, vu = vx * fx + vy * fy + vz * fz, vx * ux + vy * uy + vz * uz
        out["theta_lean"] = math.atan2(rf, ru)
        out["omega_lean"] = (vf * ru - vu * rf) / (rf * rf + ru * ru)
        out["com_sway"] = float((com - self.com0) @ self.fwd)
        # Centre of pressure: the floor's normal forces on the feet, weighted by position.
        force, moment = 0.0, 0.0
        f6 = self._f6
        for i in range(d.ncon):
            mujoco.mj_contactForce(m, d, i, f6)
            fn = f6[0]  # along the contact normal (the floor's z)
            force += fn
            moment += fn * float((d.contact[i].pos - point) @ self.fwd)
        out["cop"] = moment / force if force > 0 else math.nan
        out["foot_lift"] = float(np.max(d.xpos[self.feet, 2] - self.feet_z0))

    def advance(self, t, dt, push):
        import mujoco

        m, d = self.model, self.data
        if abs(dt - m.opt.timestep) > 1e-12 * m.opt.timestep:
            return (f"the communication step must be a whole number of MuJoCo time steps "
                    f"({m.opt.timestep:g} s): got a substep of {dt:g} s")
        d.qfrc_applied[self.dofs[0]] = self.moment("M_ank_l")
        d.qfrc_applied[self.dofs[1]] = self.moment("M_ank_r")
        # The joint turns the foot about +axis against the shank: with the feet down, a
        # forward lean turns the body above them about -axis.
        d.xfrc_applied[self.info["upper_body"], 3:6] = -push * self.info["axis"]
        before = d.warning.number.copy()
        with self.mm.MujocoMessages() as said:
            mujoco.mj_step(m, d)
        if (d.warning.number > before).any():
            names = [mujoco.mjtWarning(i).name for i in np.flatnonzero(d.warning.number > before)]
            return (f"MuJoCo warned {', '.join(names)} ({' '.join(said.messages)}) at t = {d.time:g} s "
                    "(it would reset the model and go on)")
        return None

    def do_step(self, current_time, step_size):
        ok = super().do_step(current_time, step_size)
        if self.model is not None:
            self._update()
        return ok

    def lean(self):
        self._update()
        return self._out["theta_lean"]
