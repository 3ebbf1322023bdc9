"""MuJoCo plant of an MJCF robot: the user's own file, as MuJoCo compiles it.

``symosc simulate FILE.xml`` runs the closed loop on this plant rather than on the one
:func:`symosc.sim.plant.build_plant` rebuilds from the Pinocchio model. It keeps what
the file says and the controller does not model: joint damping, frictionloss, springs,
joint limits, the actuators (gear, ``ctrlrange``/``forcerange``/``actuatorfrcrange``
clipping), other trees (free objects, slide-jointed targets: they move freely) and, when
asked, contacts. The armature, inertias and gravity are the controller's too
(:mod:`symosc.mjcf` reads the same compiled model). What symosc changes:

- one site per symosc frame (every body and site, :func:`symosc.mjcf.mujoco_frames`),
  named ``symosc:<frame>``, on the frame's body at its placement, so task errors,
  wrenches and Jacobians use the plant's own bodies and sites under symosc's frame names
  (:func:`symosc.sim.plant.frame_site`); unnamed joints get symosc's names
  (``joint<i>``). Sites and names do not change the dynamics.
- the physics step is chosen as for the built-in robots (the ``timestep`` argument,
  else the scenario's, else the largest step <= 1 ms dividing the control period): the
  controller holds its torque over a control period, and a file's ``opt.timestep`` is
  often tuned for learning with frame skips (gymnasium's pusher: 10 ms, ten times the
  control period). The file's integrator is kept (a scenario's ``[plant] integrator``
  applies to rebuilt plants). Both of the file's values are reported.
- contacts are disabled (``opt.disableflags |= mjDSBL_CONTACT``, as on the rebuilt
  plant) unless ``contacts=True``, which keeps the file's contact settings.
- a scenario's ``[plant]`` damping and frictionloss are added to the file's on the
  robot's dofs.

Actuation. ``"motors"`` (default): the controller's torque τ (N·m or N, per velocity
index of the robot, Pinocchio's v order) drives the file's torque motors: an actuator on
a robot hinge or slide (transmission ``joint``/``jointinparent``, dynamics ``none``, gain
``fixed``, bias ``none``, no delay, one per joint) gets ``ctrl = τ / (gain · gear)``,
then MuJoCo clamps ctrl to ``ctrlrange`` and the force to ``forcerange`` and the
joint's ``actuatorfrcrange`` as it always does (:func:`applied_torque`). A robot joint
without a motor is unactuated: its torque is not applied. Any other actuator acting on a
robot tree (position or velocity servos, filters, tendon/site/body transmissions) is
refused, naming it. ``"direct"``: τ enters ``qfrc_applied`` on every robot dof, and the
actuators acting on the robot's trees produce no force (gain and bias set to zero; their
passive damping and armature stay). Actuators of other trees keep ``ctrl = 0``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.mjcf import compile_mjcf, mujoco_frames, mujoco_joints
from symosc.robot import RobotModel
from symosc.sim.loop import StateMap
from symosc.sim.plant import FRAME_SITE_PREFIX, velocity_map

ACTUATIONS = ("motors", "direct")
_TRN = mujoco.mjtTrn
_JOINT_TRN = (int(_TRN.mjTRN_JOINT), int(_TRN.mjTRN_JOINTINPARENT))
_HINGE_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_CONTACT = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
_CLAMPCTRL = int(mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)
_ACTUATION = int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)


@dataclass(frozen=True)
class Drive:
    """How the controller's torque reaches a file plant (see the module docstring).

    Attributes:
        direct: True: τ enters ``qfrc_applied``; False: the motors below.
        actuators: MuJoCo ids of the motors driven by τ.
        ctrl_index: their ``ctrl`` entries.
        dofs: the robot velocity index each motor drives.
        ctrl_per_torque: 1 / (gain · gear) per motor (ctrl per N·m or N).
        unactuated: robot joints whose torque is not applied (motors mode).
        disabled: names of the actuators set to no force (direct mode).
    """

    direct: bool
    actuators: tuple[int, ...]
    ctrl_index: tuple[int, ...]
    dofs: tuple[int, ...]
    ctrl_per_torque: tuple[float, ...]
    unactuated: tuple[str, ...]
    disabled: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class FilePlant:
    """A file plant and its bookkeeping.

    Attributes:
        model: the compiled ``mujoco.MjModel`` the loop steps.
        source: the MJCF file.
        drive: the torque map.
        contacts: contacts enabled (the file's settings) or disabled.
        file_timestep: the file's ``opt.timestep`` (s), replaced by the loop's step.
        integrator: the file's integrator (``euler``, ``rk4``, ``implicit``, ...).
        robot_dofs: MuJoCo dof of every robot velocity index.
        robot_joints: MuJoCo joint id of every robot joint (Pinocchio order).
    """

    model: mujoco.MjModel
    source: Path
    drive: Drive
    contacts: bool
    file_timestep: float
    integrator: str
    robot_dofs: tuple[int, ...]
    robot_joints: tuple[int, ...]


def is_mjcf(path: Path) -> bool:
    """True if ``path`` is an XML file whose root element is ``<mujoco>``."""
    if path.suffix.lower() not in (".xml", ".mjcf") or not path.is_file():
        return False
    with path.open("rb") as file:
        try:
            return next(ElementTree.iterparse(file, events=("start",)))[1].tag == "mujoco"
        except (ElementTree.ParseError, StopIteration):
            return False


def build_file_plant(robot: RobotModel, timestep: float, *, contacts: bool = False,
                     actuation: str = "motors", extra_damping: float = 0.0,
                     extra_frictionloss: float = 0.0) -> FilePlant:
    """The plant of ``robot`` from its own MJCF file (``robot.source``).

    Args:
        robot: a robot loaded from an MJCF file (no locked joints).
        timestep: physics step (s).
        contacts: keep the file's contacts (default: disabled).
        actuation: ``motors`` or ``direct`` (module docstring).
        extra_damping, extra_frictionloss: added on every robot dof (N·m·s/rad, N·m).

    Raises:
        InputError: a locked joint, a robot joint MuJoCo names otherwise, an actuator
            that is not a torque motor on a robot joint (motors mode), actuation
            disabled by the file, or an unknown actuation.
    """
    path = Path(robot.source)
    if actuation not in ACTUATIONS:
        raise InputError(f"unknown actuation '{actuation}' (expected one of {', '.join(ACTUATIONS)})")
    if robot.locked_joints:
        raise InputError(f"{path}: joint '{robot.locked_joints[0]}' is locked, and the file's own model "
                         "cannot weld it; simulate on the rebuilt plant (--plant rebuilt)")
    mj = compile_mjcf(path, lambda spec, compiled: _name_frames_and_joints(spec, compiled, robot))
    file_timestep = float(mj.opt.timestep)
    mj.opt.timestep = float(timestep)
    if not contacts:
        mj.opt.disableflags |= _CONTACT
    joints = tuple(int(mj.joint(name).id) for name in robot.joint_names)
    dofs = tuple(int(mj.jnt_dofadr[j]) + k for i, j in enumerate(joints) for k in range(robot.model.joints[i + 1].nv))
    mj.dof_damping[list(dofs)] += extra_damping
    mj.dof_frictionloss[list(dofs)] += extra_frictionloss
    drive = _drive(mj, path, robot, joints, actuation)
    integrator = mujoco.mjtIntegrator(int(mj.opt.integrator)).name.removeprefix("mjINT_").lower()
    return FilePlant(mj, path, drive, not bool(mj.opt.disableflags & _CONTACT), file_timestep, integrator,
                     dofs, joints)


def _name_frames_and_joints(spec: mujoco.MjSpec, mj: mujoco.MjModel, robot: RobotModel) -> None:
    """Add the ``symosc:<frame>`` sites; name unnamed robot joints as symosc does.

    ``mj`` is ``spec`` compiled: element ids are the compiled ones until the spec is edited.
    """
    bodies = {body.id: body for body in spec.bodies}
    spec_joints = {joint.id: joint for joint in spec.joints}
    for name, (kind, index) in mujoco_frames(mj).items():
        if kind == mujoco.mjtObj.mjOBJ_SITE:
            body, pos, quat = int(mj.site_bodyid[index]), mj.site_pos[index], mj.site_quat[index]
        else:
            body, pos, quat = index, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        site = bodies[body].add_site(name=FRAME_SITE_PREFIX + name)
        site.pos, site.quat = np.array(pos, dtype=float), np.array(quat, dtype=float)
    ids = mujoco_joints(mj)
    for name in robot.joint_names:
        joint = spec_joints[ids[name]]
        if joint.name != name:
            if joint.name:
                raise InputError(f"{robot.source}: joint '{joint.name}' is called '{name}' by symosc "
                                 "(its name is taken); rename it in the file to simulate on the file's model")
            joint.name = name


def _name(mj: mujoco.MjModel, kind: mujoco.mjtObj, index: int, prefix: str) -> str:
    return mujoco.mj_id2name(mj, kind, index) or f"{prefix}{index}"


def _bodies_moved(mj: mujoco.MjModel, a: int) -> set[int]:
    """Bodies the transmission of actuator ``a`` acts on."""
    trn, ids = int(mj.actuator_trntype[a]), mj.actuator_trnid[a]
    if trn in _JOINT_TRN:
        return {int(mj.jnt_bodyid[ids[0]])}
    if trn == int(_TRN.mjTRN_TENDON):
        bodies = set()
        for w in range(mj.tendon_adr[ids[0]], mj.tendon_adr[ids[0]] + mj.tendon_num[ids[0]]):
            kind, obj = int(mj.wrap_type[w]), int(mj.wrap_objid[w])
            if kind == int(mujoco.mjtWrap.mjWRAP_JOINT):
                bodies.add(int(mj.jnt_bodyid[obj]))
            elif kind == int(mujoco.mjtWrap.mjWRAP_SITE):
                bodies.add(int(mj.site_bodyid[obj]))
            elif obj >= 0 and kind != int(mujoco.mjtWrap.mjWRAP_PULLEY):
                bodies.add(int(mj.geom_bodyid[obj]))
        return bodies
    if trn == int(_TRN.mjTRN_BODY):
        return {int(ids[0])}
    return {int(mj.site_bodyid[i]) for i in ids if i >= 0}  # site, slider-crank, SO(3)


def _not_a_motor(mj: mujoco.MjModel, a: int, robot_joints: set[int]) -> str:
    """Why actuator ``a`` is not a torque motor on a robot hinge/slide ('' if it is)."""
    if int(mj.actuator_trntype[a]) not in _JOINT_TRN:
        return f"transmission {mujoco.mjtTrn(int(mj.actuator_trntype[a])).name[7:].lower()}"
    if int(mj.actuator_trnid[a, 0]) not in robot_joints:
        return "on a joint that is not the robot's"
    if int(mj.jnt_type[mj.actuator_trnid[a, 0]]) not in _HINGE_SLIDE:
        return "on a ball or free joint"
    for field, expected, what in (("actuator_dyntype", mujoco.mjtDyn.mjDYN_NONE, "dynamics"),
                                  ("actuator_gaintype", mujoco.mjtGain.mjGAIN_FIXED, "gain"),
                                  ("actuator_biastype", mujoco.mjtBias.mjBIAS_NONE, "bias")):
        value = int(getattr(mj, field)[a])
        if value != int(expected):
            kind = type(expected)(value).name.split("_", 1)[1].lower()
            servo = ": a position/velocity servo" if what == "bias" and kind == "affine" else ""
            return f"{what} type {kind}{servo}"
    if getattr(mj, "actuator_delay", np.zeros(mj.nu))[a] > 0:
        return "delayed"
    if mj.actuator_gainprm[a, 0] * mj.actuator_gear[a, 0] == 0.0:
        return "zero gain or gear"
    return ""


def _drive(mj: mujoco.MjModel, path: Path, robot: RobotModel, joints: tuple[int, ...], actuation: str) -> Drive:
    trees = {int(mj.body_rootid[mj.jnt_bodyid[j]]) for j in joints}
    acting = [a for a in range(mj.nu) if any(int(mj.body_rootid[b]) in trees for b in _bodies_moved(mj, a))]
    names = {a: _name(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator") for a in acting}
    ctrl_of = getattr(mj, "actuator_ctrladr", np.arange(mj.nu))
    if actuation == "direct":
        for a in acting:  # the file's actuators on the robot apply no force
            mj.actuator_gaintype[a] = int(mujoco.mjtGain.mjGAIN_FIXED)
            mj.actuator_biastype[a] = int(mujoco.mjtBias.mjBIAS_NONE)
            mj.actuator_gainprm[a], mj.actuator_biasprm[a] = 0.0, 0.0
        return Drive(True, (), (), (), (), (), tuple(names[a] for a in acting))
    if mj.opt.disableflags & _ACTUATION:
        raise InputError(f"{path}: the file disables actuation (<flag actuation=\"disable\"/>); "
                         "use --actuation direct to apply the torque as qfrc_applied")
    velocity = {j: int(robot.model.joints[i + 1].idx_v) for i, j in enumerate(joints)}
    motors: dict[int, int] = {}
    for a in acting:
        reason = _not_a_motor(mj, a, set(joints))
        joint = int(mj.actuator_trnid[a, 0])
        if not reason and joint in motors:
            reason = f"a second actuator on joint '{_name(mj, mujoco.mjtObj.mjOBJ_JOINT, joint, 'joint')}'"
        if reason:
            raise InputError(f"{path}: actuator '{names[a]}' acts on the robot but is not a torque motor "
                             f"({reason}); use --actuation direct to apply the torque as qfrc_applied with "
                             "the file's actuators disabled")
        motors[joint] = a
    order = sorted(motors, key=velocity.get)
    return Drive(False, tuple(motors[j] for j in order), tuple(int(ctrl_of[motors[j]]) for j in order),
                 tuple(velocity[j] for j in order),
                 tuple(1.0 / float(mj.actuator_gainprm[motors[j], 0] * mj.actuator_gear[motors[j], 0]) for j in order),
                 tuple(name for name, j in zip(robot.joint_names, joints) if j not in motors))


def applied_torque(plant: FilePlant, tau: np.ndarray) -> np.ndarray:
    """The generalised force (robot v order, N·m or N) MuJoCo applies for torques ``tau``.

    ``tau`` (steps × nv) is what the loop sends; MuJoCo's actuation clamps ctrl to
    ``ctrlrange`` (unless the file disables clamping), the force to ``forcerange`` and
    the sum on a joint to ``actuatorfrcrange``; unactuated dofs get 0. Direct: ``tau``.
    """
    tau = np.atleast_2d(np.asarray(tau, dtype=float))
    drive, mj = plant.drive, plant.model
    if drive.direct:
        return tau.copy()
    out = np.zeros_like(tau)
    for a, dof, scale in zip(drive.actuators, drive.dofs, drive.ctrl_per_torque):
        ctrl = tau[:, dof] * scale
        if mj.actuator_ctrllimited[a] and not mj.opt.disableflags & _CLAMPCTRL:
            ctrl = np.clip(ctrl, *mj.actuator_ctrlrange[a])
        force = mj.actuator_gainprm[a, 0] * ctrl
        if mj.actuator_forcelimited[a]:
            force = np.clip(force, *mj.actuator_forcerange[a])
        out[:, dof] = mj.actuator_gear[a, 0] * force
        joint = int(mj.actuator_trnid[a, 0])
        if mj.jnt_actfrclimited[joint]:
            out[:, dof] = np.clip(out[:, dof], *mj.jnt_actfrcrange[joint])
    return out


def dynamics_difference(plant: FilePlant, model: pin.Model, q: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """Relative (Frobenius) differences of the plant's M and bias from ``model``'s.

    At configuration ``q`` (the start state) and a velocity v ~ N(0, 1) (rad/s or m/s,
    seeded: at rest the bias is gravity alone, zero in a gravity-free file): ‖M_plant −
    crba‖ / ‖crba‖ and ‖h_plant − rnea(q, v, 0)‖ / ‖rnea‖, the plant's restricted to the
    robot's dofs (its other trees do not couple). About 1e-14 for the controller's own
    model: :mod:`symosc.mjcf` reads the plant's compiled arrays.
    """
    v = np.random.default_rng(seed).standard_normal(model.nv)
    d = mujoco.MjData(plant.model)
    StateMap(model, plant.model).write(d, q, v)
    mujoco.mj_forward(plant.model, d)
    M_full = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, d, M_full)
    T = velocity_map(model, plant.model, q)
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, data, q, v, np.zeros(model.nv))
    relative = [float(np.linalg.norm(a - b) / max(np.linalg.norm(b), np.finfo(float).tiny))
                for a, b in ((T.T @ M_full @ T, M), (T.T @ d.qfrc_bias, h))]
    return relative[0], relative[1]
