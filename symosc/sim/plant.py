"""MuJoCo plant built in memory (``mujoco.MjSpec``) from a Pinocchio model.

The plant reproduces Pinocchio's rigid-body dynamics exactly: MuJoCo's mass matrix
(``mj_fullM``) and bias forces (``qfrc_bias``) equal ``pinocchio.crba`` and
``pinocchio.rnea(q, v, 0)`` to ~1e-13 relative (no file round trip, which would round
numbers to 6 digits). Every Pinocchio joint ``j > 0`` becomes one MuJoCo body placed at
``model.jointPlacements[j]`` in its parent's body frame, carrying ``model.inertias[j]``
and one MuJoCo joint. Names: the MuJoCo joint (and actuator) is named like the
Pinocchio joint; the body takes the name of the Pinocchio BODY frame sitting on the
joint frame (URDF link name) when there is one, else the joint name; every Pinocchio
BODY/OP_FRAME frame becomes a site of the same name (no dynamics). Use
:func:`joint_mapping` for the index bookkeeping.

Joint kinds and configuration/velocity conventions (Pinocchio -> MuJoCo):

* ``revolute`` (RX/RY/RZ, RevoluteUnaligned) -> hinge; q, v identical [rad, rad/s].
* ``continuous`` (RUBX/RUBY/RUBZ, RevoluteUnboundedUnaligned): Pinocchio q = (cos θ, sin θ)
  (nq = 2, nv = 1) -> hinge with qpos = θ = atan2(sin, cos); v identical.
* ``prismatic`` (PX/PY/PZ, PrismaticUnaligned) -> slide; identical [m, m/s].
* ``spherical`` -> ball; Pinocchio quaternion (x, y, z, w) -> MuJoCo (w, x, y, z);
  velocity is the angular velocity in the joint (child) frame in both [rad/s].
* ``free_flyer`` (root joints only) -> free joint. q: Pinocchio (p, quat xyzw) of the
  joint frame w.r.t. its placement -> MuJoCo world pose (p, quat wxyz) of the body
  (composed with the joint placement). v: Pinocchio (v_lin, ω) are BOTH in the LOCAL
  body frame; MuJoCo's free joint has v_lin in the WORLD frame and ω in the local
  frame: ``qvel[:3] = R v[:3]``, ``qvel[3:] = v[3:]``, R = body rotation (world <- body).
  Generalised forces map the same way (the map is orthogonal): ``qfrc[:3] = R tau[:3]``.
  Accelerations gain a term: ``a_pin[:3] = Rᵀ qacc[:3] - ω × v_lin`` (classical vs
  spatial), so MuJoCo's bias equals ``T rnea(q, v, a0)`` with ``a0[:3] = -ω × v_lin``.
  Free joints get no actuators (the base is unactuated).

Armature (rotor inertia on diag(M)) is ``model.armature`` per dof, as in
``pinocchio.crba``; gravity is ``model.gravity`` unless :class:`PlantOptions` says
otherwise. Everything else stays off so the dynamics match: no joint limits, no
springs, no geoms (contacts disabled by default), ``inertiafromgeom = false``, no
inertia balancing/bounding. Damping and frictionloss (options) are passive or
constraint forces: they enter neither ``qM`` nor ``qfrc_bias``. A moving body with zero
mass or a zero principal moment (e.g. a massless URDF link) is padded to
``MIN_INERTIAL`` (1e-14 kg, kg·m²) because MuJoCo rejects it; real robot URDFs (Panda,
UR5, G1) need no padding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence, Union

import mujoco
import numpy as np
import pinocchio as pin

from symosc.errors import InputError

MIN_INERTIAL = 1e-14  # kg and kg·m²; MuJoCo requires >= mjMINVAL (1e-15) on moving bodies
_INTEGRATORS = {name: getattr(mujoco.mjtIntegrator, "mjINT_" + name.upper())
                for name in ("euler", "rk4", "implicit", "implicitfast")}
_KINDS = {  # Pinocchio shortname -> kind
    **{f"JointModel{p}{a}": k for p, k in (("R", "revolute"), ("RUB", "continuous"),
                                           ("P", "prismatic")) for a in "XYZ"},
    "JointModelRevoluteUnaligned": "revolute", "JointModelPrismaticUnaligned": "prismatic",
    "JointModelRevoluteUnboundedUnaligned": "continuous",
    "JointModelSpherical": "spherical", "JointModelFreeFlyer": "free_flyer",
}
_MJ_TYPES = {"revolute": mujoco.mjtJoint.mjJNT_HINGE, "continuous": mujoco.mjtJoint.mjJNT_HINGE,
             "prismatic": mujoco.mjtJoint.mjJNT_SLIDE, "spherical": mujoco.mjtJoint.mjJNT_BALL}


@dataclass(frozen=True)
class PlantOptions:
    """Simulation options of the MuJoCo plant (they never change M or the bias).

    Attributes:
        timestep: Integration step [s].
        integrator: "implicitfast" (default), "euler", "rk4" or "implicit".
        joint_damping: Viscous damping [N·m·s/rad or N·s/m], a scalar for every
            non-free joint or one value per Pinocchio dof (nv; the dofs of a ball or free
            joint must share one value). Plant only; the controller does not know it.
        joint_frictionloss: Dry friction [N·m or N], same layout as ``joint_damping``.
        effort_limits: None (unlimited) or one limit [N·m or N] per Pinocchio dof (nv,
            free-flyer entries ignored) or per actuator; sets actuator ctrlrange and
            forcerange to ±limit. A non-finite entry leaves that actuator unlimited.
        contacts: False disables contacts (``opt.disableflags |= mjDSBL_CONTACT``).
        gravity: Gravity in the world frame [m/s²]; None: the model's ``gravity``.
    """

    timestep: float = 0.001
    integrator: str = "implicitfast"
    joint_damping: Union[float, Sequence[float]] = 0.0
    joint_frictionloss: Union[float, Sequence[float]] = 0.0
    effort_limits: Optional[Sequence[float]] = None
    contacts: bool = False
    gravity: Optional[Sequence[float]] = None


@dataclass(frozen=True)
class JointMapping:
    """Where one Pinocchio joint lives in the Pinocchio and MuJoCo state vectors."""

    name: str  # Pinocchio joint name == MuJoCo joint name
    kind: str  # revolute | continuous | prismatic | spherical | free_flyer
    pin_id: int  # Pinocchio joint index
    idx_q: int  # Pinocchio configuration slice [idx_q, idx_q + nq)
    nq: int
    idx_v: int  # Pinocchio velocity slice [idx_v, idx_v + nv); MuJoCo nv is the same
    nv: int
    mj_joint_id: int
    qposadr: int  # MuJoCo qpos slice start (hinge/slide 1, ball 4, free 7 entries)
    dofadr: int  # MuJoCo qvel / qfrc slice [dofadr, dofadr + nv)
    actuator_ids: tuple  # MuJoCo actuator ids, one per dof (empty for free_flyer)


def _kind(jmodel, name: str) -> str:
    kind = _KINDS.get(jmodel.shortname())
    if kind is None:  # e.g. a URDF planar joint: symosc generates it, MuJoCo has no such joint
        raise InputError(f"joint '{name}': a {jmodel.shortname().removeprefix('JointModel')} joint cannot be "
                         f"simulated (the MuJoCo plant has hinge, slide, ball and root free joints)")
    return kind


def _axis(jmodel, kind: str) -> np.ndarray:
    """Unit axis of a 1-dof joint in its joint frame, from the motion subspace S."""
    jdata = jmodel.createData()
    jmodel.calc(jdata, np.array([1.0, 0.0]) if kind == "continuous" else np.zeros(1))
    s = np.asarray(jdata.S).reshape(6)  # (linear; angular)
    return s[3:] if kind in ("revolute", "continuous") else s[:3]


def _quat_wxyz(rotation: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(9))
    return quat


def _per_dof(value, nv: int, free_dofs: list, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:  # a scalar applies to every dof except the free-flyer base
        arr = np.full(nv, float(arr))
        arr[free_dofs] = 0.0
    if arr.shape != (nv,):
        raise ValueError(f"PlantOptions.{what}: expected a scalar or {nv} values, got {arr.shape}")
    return arr


def _set_inertia(body, inertia, label: str) -> None:
    """Mass [kg], COM in body frame [m], principal inertia [kg·m²] + iquat (body <- principal)."""
    rot_inertia = 0.5 * (inertia.inertia + inertia.inertia.T)  # about the COM, body axes
    moments, axes = np.linalg.eigh(rot_inertia)  # ascending; axes columns = principal axes
    if np.linalg.det(axes) < 0:
        axes[:, 0] *= -1.0
    moments = np.maximum(moments, MIN_INERTIAL)
    excess = moments[2] - moments[0] - moments[1]  # triangle inequality A + B >= C
    if excess > 0:
        if excess > 1e-9 * moments[2]:
            raise ValueError(f"inertia of joint '{label}' violates A + B >= C (not physical)")
        moments[2] = moments[0] + moments[1]
    body.explicitinertial = True
    body.mass = max(float(inertia.mass), MIN_INERTIAL)
    body.ipos = np.asarray(inertia.lever, dtype=float)
    body.iquat = _quat_wxyz(axes)
    body.inertia = moments


def build_plant(model: pin.Model, options: PlantOptions = PlantOptions()) -> mujoco.MjModel:
    """Build a MuJoCo model whose M and bias equal Pinocchio's for ``model``.

    Args:
        model: Pinocchio model (lock joints beforehand with ``buildReducedModel``).
        options: Simulation options; see :class:`PlantOptions`.

    Returns:
        The compiled ``mujoco.MjModel``. Actuators are ``motor`` (gear 1, ctrl = torque
        [N·m] or force [N]), one per non-free dof in Pinocchio dof order (ball joints get
        three, about the local x, y, z axes), named like the joint (``<joint>_x/_y/_z``
        for ball joints). See :func:`joint_mapping` for index maps.

    Raises:
        InputError: For a joint type the plant cannot build (planar), naming the joint.
        ValueError: For a nested free-flyer, bad option sizes or non-physical inertia.
    """
    if options.integrator not in _INTEGRATORS:
        raise ValueError(f"PlantOptions.integrator: unknown '{options.integrator}', "
                         f"expected one of {sorted(_INTEGRATORS)}")
    spec = mujoco.MjSpec()
    spec.modelname = model.name or "pinocchio_model"
    comp = spec.compiler
    comp.autolimits = True
    comp.degree = False  # radians everywhere
    comp.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    comp.balanceinertia = False
    comp.boundmass = 0.0
    comp.boundinertia = 0.0
    comp.alignfree = False  # keep the free body's frame = Pinocchio joint frame
    comp.fusestatic = False
    spec.option.timestep = float(options.timestep)
    spec.option.integrator = _INTEGRATORS[options.integrator]
    gravity = model.gravity.linear if options.gravity is None else options.gravity
    spec.option.gravity = np.asarray(gravity, dtype=float)
    if not options.contacts:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)

    kinds = [None] + [_kind(model.joints[j], model.names[j]) for j in range(1, model.njoints)]
    dof_lists = {j: list(range(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv))
                 for j in range(1, model.njoints)}
    act_dofs = [v for j, dofs in dof_lists.items() if kinds[j] != "free_flyer" for v in dofs]
    free_dofs = [v for j, dofs in dof_lists.items() if kinds[j] == "free_flyer" for v in dofs]
    damping = _per_dof(options.joint_damping, model.nv, free_dofs, "joint_damping")
    friction = _per_dof(options.joint_frictionloss, model.nv, free_dofs, "joint_frictionloss")
    limits = None
    if options.effort_limits is not None:
        lim = np.asarray(options.effort_limits, dtype=float).reshape(-1)
        if lim.size == model.nv:
            lim = lim[act_dofs]
        elif lim.size != len(act_dofs):
            raise ValueError(f"PlantOptions.effort_limits: expected {model.nv} (nv) or "
                             f"{len(act_dofs)} (actuators) values, got {lim.size}")
        if np.any(lim <= 0):
            raise ValueError("PlantOptions.effort_limits: limits must be positive")
        limits = dict(zip(act_dofs, lim))

    link_names = {}  # joint id -> name of the BODY frame on the joint frame (URDF link)
    for frame in model.frames:
        if (frame.type == pin.FrameType.BODY and frame.parentJoint > 0
                and frame.placement.isIdentity() and frame.parentJoint not in link_names):
            link_names[frame.parentJoint] = frame.name
    bodies = {0: spec.worldbody}
    for j in range(1, model.njoints):
        jm, kind, name, parent = model.joints[j], kinds[j], model.names[j], model.parents[j]
        if kind == "free_flyer" and parent != 0:
            raise ValueError(f"free-flyer joint '{name}' must be a root joint (MuJoCo free joint)")
        placement = model.jointPlacements[j]  # joint frame w.r.t. parent joint frame
        body = bodies[parent].add_body(name=link_names.get(j, name))
        body.pos = placement.translation.copy()  # [m], parent body frame
        body.quat = _quat_wxyz(placement.rotation)
        _set_inertia(body, model.inertias[j], name)
        bodies[j] = body
        if kind == "free_flyer":
            joint = body.add_freejoint(name=name)
        else:
            joint = body.add_joint(name=name, type=_MJ_TYPES[kind])
            if jm.nv == 1:
                joint.axis = _axis(jm, kind)  # unit axis in the joint (body) frame
        dofs = dof_lists[j]  # MuJoCo damping is [linear, 2 polynomial coefficients]
        joint.damping = [_uniform(damping[dofs], name, "joint_damping"), 0.0, 0.0]
        joint.frictionloss = _uniform(friction[dofs], name, "joint_frictionloss")
        armature = np.asarray(model.armature, dtype=float)[dofs]  # kg·m² or kg
        joint.armature = _uniform(armature, name, "armature (model.armature)")
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        if kind == "free_flyer":
            continue
        for k, dof in enumerate(dofs):
            act = spec.add_actuator(name=name + ("_" + "xyz"[k] if jm.nv == 3 else ""),
                                    target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_motor()
            gear = np.zeros(6)
            gear[k] = 1.0  # hinge/slide: gear 1; ball: unit axis in the joint frame
            act.gear = gear
            limit = None if limits is None else limits[dof]
            flag = (mujoco.mjtLimited.mjLIMITED_TRUE if limit is not None and math.isfinite(limit)
                    else mujoco.mjtLimited.mjLIMITED_FALSE)
            act.ctrllimited = act.forcelimited = flag
            if flag == mujoco.mjtLimited.mjLIMITED_TRUE:
                act.ctrlrange = act.forcerange = [-limit, limit]

    seen = set()
    for frame in model.frames:  # sites for task frames; no effect on dynamics
        if frame.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME) and frame.name not in seen:
            seen.add(frame.name)
            site = bodies[frame.parentJoint].add_site(name=frame.name)
            site.pos = frame.placement.translation.copy()
            site.quat = _quat_wxyz(frame.placement.rotation)
    mj_model = spec.compile()
    assert mj_model.nv == model.nv and mj_model.njnt == model.njoints - 1
    return mj_model


def _uniform(values: np.ndarray, joint: str, what: str) -> float:
    if np.ptp(values) != 0.0:  # MuJoCo has one damping/frictionloss per joint
        raise ValueError(f"PlantOptions.{what}: dofs of joint '{joint}' need one common value")
    return float(values[0])


def joint_mapping(model: pin.Model, mj_model: mujoco.MjModel) -> tuple:
    """Index maps between the Pinocchio model and its plant, in Pinocchio joint order.

    Returns:
        A tuple of :class:`JointMapping`, one per Pinocchio joint ``j > 0``, matched by
        joint name. MuJoCo orders dofs depth-first; for URDF-built models this equals
        Pinocchio's order, but use these maps rather than assuming it.
    """
    actuators = {}
    for a in range(mj_model.nu):
        actuators.setdefault(int(mj_model.actuator_trnid[a, 0]), []).append(a)
    out = []
    for j in range(1, model.njoints):
        jm, name = model.joints[j], model.names[j]
        jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ValueError(f"joint '{name}' not found in the MuJoCo model")
        out.append(JointMapping(name, _kind(jm, name), j, jm.idx_q, jm.nq, jm.idx_v, jm.nv, jid,
                                int(mj_model.jnt_qposadr[jid]), int(mj_model.jnt_dofadr[jid]),
                                tuple(actuators.get(jid, ()))))
    return tuple(out)


def _free_pose(model, jm: JointMapping, qi: np.ndarray) -> pin.SE3:
    """World pose of a free-flyer body: placement * M(q), quaternion normalised."""
    return model.jointPlacements[jm.pin_id] * pin.XYZQUATToSE3(
        np.r_[qi[:3], qi[3:7] / np.linalg.norm(qi[3:7])])


def mujoco_state_from_pinocchio(model, mj_model, q, v):
    """Map a Pinocchio state (q [nq], v [nv]) to MuJoCo (qpos [mj nq], qvel [mj nv]).

    Identity for fixed-base revolute/prismatic robots; see the module docstring for the
    continuous, spherical and free-flyer conventions.
    """
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    qpos, qvel = np.zeros(mj_model.nq), np.zeros(mj_model.nv)
    for jm in joint_mapping(model, mj_model):
        qi, vi = q[jm.idx_q:jm.idx_q + jm.nq], v[jm.idx_v:jm.idx_v + jm.nv]
        a, d = jm.qposadr, jm.dofadr
        qvel[d:d + jm.nv] = vi
        if jm.kind == "free_flyer":
            pose = _free_pose(model, jm, qi)
            xyzq = pin.SE3ToXYZQUAT(pose)
            qpos[a:a + 3], qpos[a + 3:a + 7] = xyzq[:3], np.roll(xyzq[3:], 1)
            qvel[d:d + 3] = pose.rotation @ vi[:3]  # local -> world linear velocity [m/s]
        elif jm.kind == "spherical":
            qpos[a:a + 4] = np.roll(qi, 1)  # (x, y, z, w) -> (w, x, y, z)
        elif jm.kind == "continuous":
            qpos[a] = math.atan2(qi[1], qi[0])  # (cos θ, sin θ) -> θ [rad]
        else:
            qpos[a] = qi[0]
    return qpos, qvel


def pinocchio_state_from_mujoco(model, mj_model, qpos, qvel):
    """Inverse of :func:`mujoco_state_from_pinocchio`: (qpos, qvel) -> (q, v)."""
    qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
    q, v = np.zeros(model.nq), np.zeros(model.nv)
    for jm in joint_mapping(model, mj_model):
        a, d = jm.qposadr, jm.dofadr
        vi = qvel[d:d + jm.nv].copy()
        if jm.kind == "free_flyer":
            quat = np.roll(qpos[a + 3:a + 7], -1) / np.linalg.norm(qpos[a + 3:a + 7])
            pose = pin.XYZQUATToSE3(np.r_[qpos[a:a + 3], quat])  # world pose of the body
            q[jm.idx_q:jm.idx_q + 7] = pin.SE3ToXYZQUAT(model.jointPlacements[jm.pin_id].inverse() * pose)
            vi[:3] = pose.rotation.T @ vi[:3]  # world -> local linear velocity [m/s]
        elif jm.kind == "spherical":
            q[jm.idx_q:jm.idx_q + 4] = np.roll(qpos[a:a + 4], -1)
        elif jm.kind == "continuous":
            q[jm.idx_q:jm.idx_q + 2] = math.cos(qpos[a]), math.sin(qpos[a])
        else:
            q[jm.idx_q] = qpos[a]
        v[jm.idx_v:jm.idx_v + jm.nv] = vi
    return q, v


def velocity_map(model, mj_model, q) -> np.ndarray:
    """Orthogonal matrix T (mj nv × nv) with ``qvel = T v`` and ``qfrc = T tau``.

    Consequently ``M_mujoco = T M_pin Tᵀ``. T is a permutation except for free-flyer
    blocks, whose linear rows hold the body rotation R (world <- body).
    """
    tmat = np.zeros((mj_model.nv, model.nv))
    for jm in joint_mapping(model, mj_model):
        d, i, n = jm.dofadr, jm.idx_v, jm.nv
        tmat[d:d + n, i:i + n] = np.eye(n)
        if jm.kind == "free_flyer":
            tmat[d:d + 3, i:i + 3] = _free_pose(model, jm, np.asarray(q)[jm.idx_q:jm.idx_q + 7]).rotation
    return tmat


#: Prefix of the sites a file plant (:mod:`symosc.sim.mjcf_plant`) adds for symosc's frames.
FRAME_SITE_PREFIX = "symosc:"


def frame_site(mj_model: mujoco.MjModel, frame: str) -> int:
    """Site id of the symosc frame ``frame`` in a plant, -1 if it has none.

    A file plant carries the site ``symosc:<frame>`` (MuJoCo's own site names may differ
    from symosc's frame names); a rebuilt plant names its sites like the frames.
    """
    site = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, FRAME_SITE_PREFIX + frame)
    return site if site >= 0 else mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, frame)


def task_sites(robot, mj_model: mujoco.MjModel) -> list[int]:
    """Site id of every task frame of a :class:`~symosc.robot.RobotModel` (-1 for joint tasks)."""
    sites = []
    for task in robot.tasks:
        site = -1
        if task.kind != "joints":
            site = frame_site(mj_model, task.frame)
            if site < 0:
                raise ValueError(f"no site '{task.frame}' in the plant")
        sites.append(site)
    return sites
