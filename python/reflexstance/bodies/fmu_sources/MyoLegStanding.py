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
them, `max_substep`), contact_timeconst (solref of the floor, 0.002 s), theta_fall (0.5 rad
as ReflexStance). A MuJoCo warning (a bad acceleration: MuJoCo would reset the data and go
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
        for name, doc in (("timestep", "MuJoCo's time step [s]"),
                          ("contact_timeconst", "time constant of the floor contact (solref) [s]")):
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
                                                              contact_timeconst=self.contact_timeconst)
        m, d, info = self.model, self.data, self.info
        self.dofs = list(info["ankle_dofs"])
        self.qadr = list(info["ankle_qpos"])
        self.feet = [m.body(b).id for b in ("calcn_l", "calcn_r")]
        self.feet_z0 = d.xpos[self.feet, 2].copy()
        self.com0 = myoleg_model.lean(m, d, info)[1].copy()
        self._update()

    def _update(self):
        import mujoco

        m, d, info = self.model, self.data, self.info
        q = d.qpos[self.qadr] - info["q_upright"]
        out = self._out
        out["theta_l"], out["theta_r"] = float(q[0]), float(q[1])
        out["omega_l"], out["omega_r"] = float(d.qvel[self.dofs[0]]), float(d.qvel[self.dofs[1]])
        theta, com = self.mm.lean(m, d, info)
        point, axis = self.mm.ankle_line(d, info)
        # The body above the ankles is one rigid body (hips and knees locked): its angular
        # velocity is the free joint's, whose qvel[3:6] is in the body's frame.
        root = info["upper_body"]
        w = d.xmat[root].reshape(3, 3) @ d.qvel[3:6]
        r = com - point
        r -= (r @ axis) * axis
        v = np.cross(w, r)
        up = np.array([0.0, 0.0, 1.0]) - axis[2] * axis
        fwd = np.cross(axis, up)
        if fwd @ info["forward"] < 0:
            fwd = -fwd
        rf, ru, vf, vu = r @ fwd, r @ up, v @ fwd, v @ up
        out["theta_lean"] = theta
        out["omega_lean"] = float((vf * ru - vu * rf) / (rf * rf + ru * ru))
        out["com_sway"] = float((com - self.com0) @ info["forward"])
        # Centre of pressure: the floor's normal forces on the feet, weighted by position.
        force, moment = 0.0, 0.0
        f6 = np.zeros(6)
        for i in range(d.ncon):
            mujoco.mj_contactForce(m, d, i, f6)
            fn = f6[0]  # along the contact normal (the floor's z)
            force += fn
            moment += fn * float((d.contact[i].pos - point) @ info["forward"])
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
        self._update()
        return ok

    def lean(self):
        return self.mm.lean(self.model, self.data, self.info)[0]
