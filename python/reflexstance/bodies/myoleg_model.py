"""MyoLeg standing on both feet about coaxial ankles, built from myo-sim's `myolegs` MJCF
(MuJoCo), and the mass properties of what stands above the ankles.

Self-contained (imports mujoco, myo_sim and numpy only): the MyoLeg FMU ships this file in
its resources and imports it there; `reflexstance.bodies` imports it as a module of the
package.

What `build` changes in `myo_sim.load_spec("myolegs")` (legs with 80 muscles and a passive
torso without arms or lumbar joints, on a free joint), and why:

* Locked joints: hips, knees (with their coupled translations and the 14 equalities that
  drive them), subtalar and mtp are deleted, so pelvis, thighs, shanks and torso are one
  rigid body and each foot (talus, calcaneus, toes) another. Left: the free joint of the
  torso (6 DOF) and both ankles, 8 DOF. Deleting is exact and the cheapest lock (joint
  equalities would be slightly compliant and cost twice the time a step).
* Coaxial ankles: the stock axes are tilted 11.7 deg each and 23.4 deg apart; with both
  feet on the floor two non-parallel hinges lock the body. Both axes are set along the line
  through the two ankle centres, keeping each axis' sign (dorsiflexion positive).
* No MyoLeg muscles: all 80 actuators (and the tendons they pull on) are deleted, so no
  active or passive muscle force remains; the ankle moments come only from the inputs. The
  ankle's joint damping (0.5 N.m.s/rad) is set to zero (the paper's body has none); its
  armature (0.01 kg.m^2, the model's) is kept: with zero armature the foot rocks on the
  soft contact at ~10 Hz until MuJoCo reports a bad acceleration.
* Floor: myo-sim's floor at z = -0.4 and its pedestal are replaced by a plane at z = 0. The
  feet stand on it through contacts (not welded): a foot can then rock, lift and slip, as
  a real one can, and the run can tell when it does; under the reference push the centre
  of pressure moves a few mm and the feet neither lift nor slip. The floor's contact
  parameters decide (priority 1; else MuJoCo averages them with the feet's solref of
  0.02 s): solref time constant `contact_timeconst` (0.002 s, eight MuJoCo steps of 0.25
  ms) and solimp `contact_solimp`. The softer the contact, the more the feet rock under the
  ankle moment (rotational stiffness ~5e3 N.m/rad at 0.004 s, ~4e4 at 0.002 s), which an
  ankle fed the joint angle sees and the paper's pendulum, whose foot is the ground, has not.
* Pose: the body is turned about the ankle line, the feet kept flat, until the centre of
  mass above the ankles is straight over the ankle axis (the paper's theta = 0), then let
  settle into the contacts with its ankles held.

World frame of myo-sim: x lateral (left), -y forward, z up.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

ANKLES = ("ankle_angle_l", "ankle_angle_r")
KEPT_JOINTS = ("root",) + ANKLES
FOOT_BODIES = ("talus_l", "calcn_l", "toes_l", "talus_r", "calcn_r", "toes_r")
# |lean| [rad] accepted as upright: the soft friction of MuJoCo's contacts lets the feet creep
# by ~1e-5 rad while the body settles; the gravity moment of such a lean (~0.01 N.m) is a
# thousandth of the reference push.
UPRIGHT_TOLERANCE = 5e-5
# Damping of every degree of freedom while settling [N.m.s/rad, N.s/m]: overdamped, the body
# creeps into static equilibrium on the contacts (the gravity moment near upright, ~600 N.m/rad
# times the lean, then turns it by less than 1e-6 rad/s) instead of rocking on its feet.
SETTLE_DAMPING = 1e5


@dataclass
class MassProperties:
    """Of everything above the ankles (all but talus, calcaneus and toes of both feet)."""

    mass: float          # [kg]
    l_com: float         # distance of the centre of mass from the ankle axis [m]
    inertia: float       # moment of inertia about the ankle axis [kg.m^2]
    total_mass: float    # the whole model [kg]


class MujocoMessages:
    """MuJoCo's warnings collected (`messages`) instead of printed and appended to
    MUJOCO_LOG.TXT in the working directory, while the context lasts."""

    def __init__(self):
        self.messages = []

    def __enter__(self):
        import mujoco

        self._previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self.messages.append)
        return self

    def __exit__(self, *exc):
        import mujoco

        mujoco.set_mju_user_warning(self._previous)


def _load_spec():
    import myo_sim

    with warnings.catch_warnings(), MujocoMessages():
        # myo-sim attaches its parts with an empty prefix; MuJoCo warns that such a spec
        # may not save back to XML (never done here).
        warnings.simplefilter("ignore")
        return myo_sim.load_spec("myolegs")


def _compile(spec):
    with warnings.catch_warnings(), MujocoMessages():
        warnings.simplefilter("ignore")
        return spec.compile()


def build(timestep: float = 2.5e-4, contact_timeconst: float = 0.002, contact_solimp=(0.9, 0.95, 0.001),
          integrator: str = "implicitfast", ankle_armature: float | None = None):
    """(model, data, info): the standing MyoLeg (module text), at rest upright on the floor.

    info: dict with `ankle_dofs` (dof indices, left, right), `q_upright` (ankle angles of
    the settled upright pose [rad]), `upper_body` (the body on which a push acts), `axis`
    (unit ankle axis, world, positive = dorsiflexion), `forward` (unit forward direction).
    """
    import mujoco

    spec = _load_spec()
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for tendon in list(spec.tendons):
        spec.delete(tendon)
    for equality in list(spec.equalities):
        spec.delete(equality)
    for joint in list(spec.joints):
        if joint.name not in KEPT_JOINTS:
            spec.delete(joint)
    for geom in list(spec.worldbody.geoms):
        spec.delete(geom)
    # priority 1: the floor's solref and solimp decide every foot contact (MuJoCo would
    # otherwise average them with the feet's own, solref 0.02 s).
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1],
                            contype=1, conaffinity=1, priority=1, solref=[contact_timeconst, 1.0],
                            solimp=list(contact_solimp) + [0.5, 2.0])
    spec.option.timestep = timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")

    # Coaxial ankles: the line through both ankle centres, in each talus' frame.
    m = _compile(spec)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    ids = [m.joint(n).id for n in ANKLES]
    centre_l, centre_r = (d.xanchor[i].copy() for i in ids)
    line = centre_l - centre_r
    line /= np.linalg.norm(line)
    for name, jid in zip(ANKLES, ids):
        sign = np.sign(line @ d.xaxis[jid])
        body_rot = d.xmat[m.jnt_bodyid[jid]].reshape(3, 3)
        joint = spec.joint(name)
        joint.axis = body_rot.T @ (sign * line)
        joint.damping = [0.0, 0.0, 0.0]
        if ankle_armature is not None:
            joint.armature = ankle_armature
    m = _compile(spec)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    axis = d.xaxis[ids[0]].copy()
    if axis @ d.xaxis[ids[1]] < 0.999999:
        raise RuntimeError("the ankle axes did not come out coaxial")
    forward = np.cross(axis, [0.0, 0.0, 1.0])
    forward /= np.linalg.norm(forward)
    info = dict(ankle_dofs=tuple(int(m.jnt_dofadr[i]) for i in ids), ankle_qpos=tuple(int(m.jnt_qposadr[i]) for i in ids),
                axis=axis, forward=forward, upper_body=int(m.body("Full Body").id),
                foot_bodies=tuple(int(m.body(b).id) for b in FOOT_BODIES))
    # Which way is forward: dorsiflexion (positive ankle angle, feet fixed) leans the body
    # towards the toes. Checked, since the sign of everything else follows from it.
    toes = d.xpos[m.body("toes_l").id] - d.xpos[m.body("calcn_l").id]
    if toes @ forward < 0:
        forward = -forward
        info["forward"] = forward
    _stand_upright(m, d, info)
    return m, d, info


def upper_mask(m, info) -> np.ndarray:
    mask = np.ones(m.nbody, bool)
    mask[0] = False
    mask[list(info["foot_bodies"])] = False
    return mask


def ankle_line(d, info):
    """A point on the ankle axis (midway between the ankle centres) and its direction."""
    ids = info["ankle_joints"]
    return 0.5 * (d.xanchor[ids[0]] + d.xanchor[ids[1]]), d.xaxis[ids[0]]


def lean(m, d, info) -> tuple[float, np.ndarray]:
    """(theta, com): the lean [rad] of the centre of mass above the ankles about the ankle
    axis, forward positive, in the plane normal to the axis; and that centre of mass."""
    mask = info["upper_mask"]
    mass = m.body_mass[mask]
    com = (mass[:, None] * d.xipos[mask]).sum(0) / mass.sum()
    point, axis = ankle_line(d, info)
    r = com - point
    r -= (r @ axis) * axis
    up = np.array([0.0, 0.0, 1.0])
    up -= (up @ axis) * axis
    forward = np.cross(axis, up)
    if forward @ info["forward"] < 0:
        forward = -forward
    return float(np.arctan2(r @ forward, r @ up)), com


def _rotate_about_line(qpos_root, point, axis, angle):
    """Free-joint pose (pos, quat) turned by `angle` about the line (point, axis)."""
    import mujoco

    dq = np.zeros(4)
    mujoco.mju_axisAngle2Quat(dq, axis, angle)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, dq)
    pos = point + rot.reshape(3, 3) @ (qpos_root[:3] - point)
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, dq, qpos_root[3:7])
    return np.concatenate([pos, quat])


def _pose(m, d, info, base_root, point, turn):
    """The body turned by `turn` about the ankle line, the feet turned back (kept flat)."""
    import mujoco

    d.qpos[:7] = _rotate_about_line(base_root, point, info["axis"], turn)
    for adr in info["ankle_qpos"]:
        d.qpos[adr] = -turn
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)


def _foot_bottom(m, d, info, bodies=None) -> float:
    """Lowest z of the collision geoms of `bodies` (default: the feet)."""
    lowest = np.inf
    feet = set(bodies or info["foot_bodies"])
    for g in range(m.ngeom):
        if m.geom_bodyid[g] not in feet or not m.geom_contype[g]:
            continue
        rot = d.geom_xmat[g].reshape(3, 3)
        size = m.geom_size[g]
        kind = m.geom_type[g]
        if kind == 3:  # capsule: segment along local z of half-length size[1], radius size[0]
            ends = [d.geom_xpos[g] + s * size[1] * rot[:, 2] for s in (-1, 1)]
            lowest = min(lowest, min(e[2] for e in ends) - size[0])
        elif kind == 4:  # ellipsoid: support point along -z
            lowest = min(lowest, d.geom_xpos[g][2] - np.sqrt(((rot.T[:, 2] * size) ** 2).sum()))
        elif kind == 2:  # sphere
            lowest = min(lowest, d.geom_xpos[g][2] - size[0])
        elif kind == 6:  # box
            lowest = min(lowest, d.geom_xpos[g][2] - (np.abs(rot[2, :]) * size).sum())
    return lowest


def _stand_upright(m, d, info, settle_time: float = 0.3):
    import mujoco

    ids = [m.joint(n).id for n in ANKLES]
    info["ankle_joints"] = tuple(ids)
    info["upper_mask"] = upper_mask(m, info)
    mujoco.mj_resetData(m, d)
    mujoco.mj_kinematics(m, d)
    point, _ = ankle_line(d, info)
    # Feet flat: myo-sim's pose has the toes ~3 mm below the heels; the whole body is
    # tilted about the ankle line until heels and toes touch a level floor together
    # (standing on the toes first, it would rock back over the heels, which lie only 4 cm
    # behind the centre of mass).
    heels = [m.body(b).id for b in ("calcn_l", "calcn_r")]
    toes = [m.body(b).id for b in ("toes_l", "toes_r")]
    base_root = d.qpos[:7].copy()

    def level(tilt):
        d.qpos[:7] = _rotate_about_line(base_root, point, info["axis"], tilt)
        mujoco.mj_kinematics(m, d)
        return _foot_bottom(m, d, info, heels) - _foot_bottom(m, d, info, toes)

    a, b = 0.0, 0.01
    fa = level(a)
    for _ in range(30):
        fb = level(b)
        if abs(fb) < 1e-12:
            break
        a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
    base_root = d.qpos[:7].copy()
    # Secant on the turn that puts the centre of mass over the ankle axis.
    a, b = 0.0, 0.01
    _pose(m, d, info, base_root, point, a)
    fa = lean(m, d, info)[0]
    for _ in range(30):
        _pose(m, d, info, base_root, point, b)
        fb = lean(m, d, info)[0]
        if abs(fb) < 1e-13:
            break
        a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
    slope = (fb - fa) / (b - a)  # d lean / d turn: +-1
    # Feet on the floor: the lowest collision point at z = 0; then settle into the contacts
    # with every joint held by a large damping (integrated implicitly, so stable at any size),
    # and turn the body over the settled ankle line again until the lean is zero (the
    # contacts sink unevenly).
    d.qpos[2] -= _foot_bottom(m, d, info)
    qadr, dofs = list(info["ankle_qpos"]), list(info["ankle_dofs"])
    d.qvel[:] = 0.0
    damping = m.dof_damping.copy()
    m.dof_damping[:] = SETTLE_DAMPING
    for attempt in range(8):
        with MujocoMessages():
            for _ in range(round(settle_time / m.opt.timestep)):
                mujoco.mj_step(m, d)
        if d.warning.number.any():
            raise RuntimeError(f"MyoLeg did not settle on the floor (MuJoCo warnings {list(d.warning.number)})")
        theta = lean(m, d, info)[0]
        if abs(theta) < UPRIGHT_TOLERANCE:
            break
        point, axis = ankle_line(d, info)
        turn = -theta / slope
        d.qpos[:7] = _rotate_about_line(d.qpos[:7].copy(), point, axis, turn)
        d.qpos[qadr] -= turn
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
    else:
        raise RuntimeError(f"MyoLeg did not settle upright (lean {theta:.3g} rad)")
    m.dof_damping[:] = damping
    d.qfrc_applied[:] = 0.0
    d.qvel[:] = 0.0
    d.time = 0.0
    mujoco.mj_forward(m, d)
    info["q_upright"] = d.qpos[list(info["ankle_qpos"])].copy()
    info["qpos_upright"] = d.qpos.copy()


def mass_properties(m, d, info) -> MassProperties:
    """Mass, centre-of-mass distance and moment of inertia about the ankle axis of the
    bodies above the ankles, summed from each body's mass, centre of mass and central
    inertia (parallel axis theorem), in the current pose."""
    mask = info["upper_mask"]
    point, axis = ankle_line(d, info)
    total = float(m.body_mass[mask].sum())
    _, com = lean(m, d, info)
    r = com - point
    l_com = float(np.linalg.norm(r - (r @ axis) * axis))
    inertia = 0.0
    for b in np.flatnonzero(mask):
        rot = d.ximat[b].reshape(3, 3)
        a_local = rot.T @ axis
        inertia += float(a_local @ (m.body_inertia[b] * a_local))
        rb = d.xipos[b] - point
        inertia += m.body_mass[b] * float(rb @ rb - (rb @ axis) ** 2)
    return MassProperties(mass=total, l_com=l_com, inertia=float(inertia), total_mass=float(m.body_mass.sum()))
