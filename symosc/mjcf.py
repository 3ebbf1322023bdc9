"""Stage 1 (MJCF): a MuJoCo file → the Pinocchio model of MuJoCo's *compiled* model.

MuJoCo compiles the file (``mujoco.MjModel.from_xml_path``: ``<include>``, default
classes, ``inertiafromgeom``, geom ``mass``/``density``, ``settotalmass``, angle units,
``autolimits``, ...) and the Pinocchio model is built from the compiled arrays, so its
mass matrix, bias and Jacobians are MuJoCo's (no XML rule of symosc's own):

- bodies: ``body_pos``/``body_quat`` (frame in the parent's frame at ``qpos0``),
  ``body_mass``, ``body_ipos``/``body_iquat``/``body_inertia`` (centre of mass and
  principal inertia in the body frame);
- joints: ``jnt_type``, ``jnt_axis`` and ``jnt_pos`` (axis and anchor in the body frame),
  ``jnt_range`` where ``jnt_limited``, ``qpos0``; ``dof_armature`` → ``model.armature``;
- ``opt.gravity`` → ``model.gravity`` (zero when the gravity flag is disabled);
- effort limits from a joint's single ``motor`` actuator (symmetric ``ctrlrange`` ×
  |gear|, ``forcerange``) and the joint's ``actuatorfrcrange``; else unlimited.

Joints (MuJoCo ``mj_kinematics``): the joints of one body act in order, each in the
frame moved by the previous ones, and rotate about their anchor ``a``: the body frame is
``X_parent · T_body · Π_k (Trans(a_k) J_k(qpos_k − qpos0_k) Trans(−a_k))``. Each joint
becomes one Pinocchio joint placed at its anchor; the ones before the last of a body are
massless intermediate bodies. Configuration and velocity of symosc (Pinocchio) vs MuJoCo:

- hinge → revolute about ``jnt_axis``, slide → prismatic: ``q = qpos`` and ``v = qvel``
  (rad or m). MuJoCo moves by ``qpos − qpos0`` (``qpos0`` = the joint's ``ref``); the
  offset is baked into the joint placement (Rot(axis, −ref), Trans(−ref·axis)), so
  ``q`` equals MuJoCo's ``qpos``, ``ref`` included. Unlimited hinges stay revolute
  (nq = 1), not Pinocchio's (cos, sin) joints.
- ball → spherical: q = quaternion (x, y, z, w), MuJoCo's qpos is (w, x, y, z); v is
  the angular velocity in the child frame in both.
- free (world children only) → free flyer placed at the world origin: q = (p, x, y, z,
  w) of the body frame in the world, MuJoCo's qpos (p, w, x, y, z). Pinocchio's v has
  the linear velocity in the body frame, MuJoCo's qvel in the world frame:
  ``qvel[:3] = R v[:3]`` (:mod:`symosc.sim.plant` has the maps). Armature on a free
  joint is refused: MuJoCo applies it to the world-frame acceleration, which no
  constant joint-space armature of Pinocchio's coordinates reproduces.

Which bodies form the robot: every tree attached to the world (a world child and its
descendants) is either static (no joint: its bodies become frames on the universe), or
moving. A moving tree is kept when it carries one of the names in ``keep`` (a body, site
or joint: the task frames); when none of them is found, the moving tree with the most
dofs that are not a free joint's is kept (ties: the first in the file), so free objects
and slide-jointed targets are not the robot. The other moving trees are dropped: trees
do not couple in M, h or g, so the robot's M is MuJoCo's M restricted to its dofs.
Locked joints (robot.toml ``locked_joints``) are welded at their qpos before the trees
are counted; MuJoCo's M restricted to the other dofs, at that qpos, is the robot's M.

Frames: every kept body is a Pinocchio BODY frame of its name (world: ``world``), every
site on it an OP_FRAME of its name; there are no JOINT frames, so a body and a joint of
the same name do not collide. A site named like a body is called ``<name>_site``;
unnamed bodies, sites and joints are ``body<i>``, ``site<i>``, ``joint<i>`` (MuJoCo ids).
Frames are ordered static trees first, then the kept trees in file order, each body
followed by its sites, so the model's last frame (the default task frame of a bare
file) is the last body of the robot or a site on it.
"""

from __future__ import annotations

import threading
import warnings
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import Callable, Iterable, Mapping

import mujoco
import numpy as np
import pinocchio as pin

from symosc.errors import InputError

_FREE, _BALL, _SLIDE, _HINGE = (int(getattr(mujoco.mjtJoint, "mjJNT_" + k)) for k in ("FREE", "BALL", "SLIDE", "HINGE"))
_NV = {_FREE: 6, _BALL: 3, _SLIDE: 1, _HINGE: 1}  # dofs of each MuJoCo joint type
_COMPILE_LOCK = threading.Lock()  # MuJoCo's warning handler is process-global
#: Compiled arrays that determine the Pinocchio model (hashed with the file's bytes, so
#: an edited ``<include>``d file changes the source hash).
_HASHED = ("body_parentid", "body_pos", "body_quat", "body_mass", "body_ipos", "body_iquat",
           "body_inertia", "jnt_type", "jnt_bodyid", "jnt_pos", "jnt_axis", "jnt_limited",
           "jnt_range", "jnt_actfrclimited", "jnt_actfrcrange", "qpos0", "dof_armature",
           "site_bodyid", "site_pos", "site_quat", "actuator_trntype", "actuator_trnid",
           "actuator_dyntype", "actuator_gaintype", "actuator_biastype", "actuator_gainprm",
           "actuator_gear", "actuator_ctrllimited", "actuator_ctrlrange",
           "actuator_forcelimited", "actuator_forcerange", "names")


def compile_mjcf(path: Path, edit: Callable[[mujoco.MjSpec, mujoco.MjModel], None] | None = None) -> mujoco.MjModel:
    """Compile an MJCF file with MuJoCo; its error becomes one line naming the file.

    MuJoCo's compiler warnings are re-issued as Python warnings (MuJoCo's own handler
    would write ``MUJOCO_LOG.TXT`` into the working directory).

    Args:
        path: the MJCF file.
        edit: None compiles the file as it is. Else it is called with the file's
            ``mujoco.MjSpec`` and its compiled model (the spec's elements carry their
            compiled ``id``), and the model is compiled again from the edited spec (e.g.
            with added sites).

    Raises:
        InputError: MuJoCo refuses the file (or the edit raises it).
    """
    _refuse_special_files(path)
    messages: list[str] = []
    with _COMPILE_LOCK:
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(messages.append)
        try:
            if edit is None:
                mj = _refusing(path, lambda: mujoco.MjModel.from_xml_path(str(path)))
            else:
                spec = _refusing(path, lambda: mujoco.MjSpec.from_file(str(path)))
                edit(spec, _refusing(path, spec.compile))
                mj = _refusing(path, spec.compile)
        finally:
            mujoco.set_mju_user_warning(previous)
    for message in messages:
        warnings.warn(f"{path}: MuJoCo: {message.strip()}", stacklevel=2)
    return mj


def _refuse_special_files(path: Path) -> None:
    """Refuse a file that an MJCF (or a file it includes) names and that exists but is not
    a regular file: MuJoCo's read of a named pipe never returns, and a device or folder is
    no model. Paths are tried as MuJoCo resolves them: absolute, or relative to the main
    file's folder and to its compiler ``meshdir``/``texturedir``/``assetdir``."""
    pending, seen = [path], set()
    while pending:
        current = pending.pop()
        seen.add(current)
        try:
            root = ElementTree.parse(current).getroot()
        except (ElementTree.ParseError, OSError):
            continue  # MuJoCo reports it
        folders = [path.parent] + [path.parent / c.get(key) for c in root.iter("compiler")
                                   for key in ("meshdir", "texturedir", "assetdir") if c.get(key)]
        for element in root.iter():
            for key, value in element.attrib.items():
                if not key.startswith("file"):
                    continue
                for candidate in {Path(value) if Path(value).is_absolute() else f / value for f in folders}:
                    if candidate.exists() and not candidate.is_file():
                        raise InputError(f"{path}: <{element.tag} {key}={value!r}>: not a regular file")
                    if element.tag == "include" and candidate.is_file() and candidate not in seen:
                        pending.append(candidate)


def _refusing(path: Path, compile_step: Callable):
    """``compile_step()``, MuJoCo's error as one :class:`InputError` line naming ``path``."""
    try:
        return compile_step()
    except (ValueError, RuntimeError) as error:
        lines = [line.strip() for line in str(error).splitlines() if line.strip()]
        message = "; ".join(lines).removeprefix("Error: ")
        raise InputError(f"{path}: MuJoCo refuses the model: {message}") from None


def model_from_mjcf(path: Path, keep: Iterable[str] = (),
                    locked: Mapping[str, float] | None = None) -> tuple[pin.Model, bytes]:
    """The Pinocchio model of the MuJoCo model compiled from ``path``.

    Args:
        path: an MJCF file.
        keep: names of bodies, sites or joints whose trees are the robot (the task
            frames); empty or unknown names: the tree with the most non-free dofs.
        locked: joints to fix, by name, with their qpos (rad or m; hinge and slide). A
            locked ball joint is fixed at the identity, a free joint at the body's pose
            in the file (qpos0). The joint's frames move with its parent.

    Returns:
        The model (see the module docstring for its frames and q convention) and the
        bytes of its source hash: the file's bytes and the compiled arrays used.

    Raises:
        InputError: MuJoCo refuses the file, a locked joint it does not have, or
            armature on a kept free joint.
    """
    raw = path.read_bytes()
    mj = compile_mjcf(path)
    names = _Names(mj)
    fixed = {}  # MuJoCo joint id → locked qpos
    for name, value in (locked or {}).items():
        if name not in names.joints:
            raise InputError(f"{path}: field robot.locked_joints: cannot lock joint '{name}': the model has no such joint")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise InputError(f"{path}: field robot.locked_values: joint '{name}': the locked value must be a finite "
                             f"number, got {value!r}")
        fixed[names.joints.index(name)] = float(value)
    moving = _moving_trees(mj, fixed)
    kept = _kept_trees(mj, names, moving, set(keep))
    model = _build(mj, names, lambda b: mj.body_rootid[b] not in moving or mj.body_rootid[b] in kept, fixed, path)
    hashed = b"".join(np.ascontiguousarray(getattr(mj, field)).tobytes() for field in _HASHED)
    return model, raw + b"\0mujoco-compiled\0" + hashed + np.asarray(_gravity(mj)).tobytes()


def mujoco_frames(mj: mujoco.MjModel) -> dict[str, tuple[mujoco.mjtObj, int]]:
    """Pinocchio frame name → (MuJoCo object type, id): every body and site of ``mj``."""
    names = _Names(mj)
    frames = {name: (mujoco.mjtObj.mjOBJ_BODY, b) for b, name in enumerate(names.bodies)}
    frames.update((name, (mujoco.mjtObj.mjOBJ_SITE, s)) for s, name in enumerate(names.sites))
    return frames


def mujoco_joints(mj: mujoco.MjModel) -> dict[str, int]:
    """Pinocchio joint name → MuJoCo joint id, for every joint of ``mj`` (the names
    :func:`model_from_mjcf` gives: MuJoCo's, ``joint<i>`` for an unnamed one)."""
    return {name: j for j, name in enumerate(_Names(mj).joints)}


class _Names:
    """Pinocchio names of MuJoCo's joints, body frames and site frames (all unique)."""

    def __init__(self, mj: mujoco.MjModel):
        taken = {"universe"}
        self.joints = [_unique(mj.joint(i).name or f"joint{i}", taken) for i in range(mj.njnt)]
        frames = {"universe"}
        self.bodies = ["world"] + [_unique(mj.body(b).name or f"body{b}", frames) for b in range(1, mj.nbody)]
        frames.add("world")
        self.sites = []
        for s in range(mj.nsite):
            name = mj.site(s).name or f"site{s}"
            self.sites.append(_unique(name + "_site" if name in frames else name, frames))


def _unique(name: str, taken: set) -> str:
    candidate, k = name, 1
    while candidate in taken:
        candidate, k = f"{name}_{k}", k + 1
    taken.add(candidate)
    return candidate


def _moving_trees(mj: mujoco.MjModel, fixed: dict) -> dict[int, tuple[int, int]]:
    """World-child root body id → (non-free dofs, dofs) of every tree with unlocked joints."""
    trees: dict[int, tuple[int, int]] = {}
    for j in set(range(mj.njnt)) - set(fixed):
        root = int(mj.body_rootid[mj.jnt_bodyid[j]])
        free = int(mj.jnt_type[j]) == _FREE
        nv = _NV[int(mj.jnt_type[j])]
        other, total = trees.get(root, (0, 0))
        trees[root] = (other + (0 if free else nv), total + nv)
    return trees


def _kept_trees(mj, names: _Names, moving: dict, keep: set) -> set[int]:
    """Roots of the moving trees that carry a name of ``keep``, else of the largest one."""
    owners = [(names.bodies[b], b) for b in range(1, mj.nbody)]
    owners += [(names.sites[s], mj.site_bodyid[s]) for s in range(mj.nsite)]
    owners += [(names.joints[j], mj.jnt_bodyid[j]) for j in range(mj.njnt)]
    kept = {int(mj.body_rootid[b]) for name, b in owners if name in keep} & set(moving)
    if not kept and moving:
        kept = {max(moving, key=lambda root: (moving[root], -root))}
    return kept


def _gravity(mj: mujoco.MjModel) -> np.ndarray:
    """Gravity MuJoCo applies (m/s², world axes): ``opt.gravity`` unless disabled."""
    if mj.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY):
        return np.zeros(3)
    return np.array(mj.opt.gravity, dtype=float)


def _se3(quat_wxyz, pos) -> pin.SE3:
    w, x, y, z = (float(c) for c in quat_wxyz)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), np.array(pos, dtype=float))


def _joint_model(kind: int, axis: np.ndarray):
    """Pinocchio joint of a MuJoCo joint type; coordinate axes give RX/RY/RZ, PX/PY/PZ."""
    if kind == _FREE:
        return pin.JointModelFreeFlyer()
    if kind == _BALL:
        return pin.JointModelSpherical()
    revolute = kind == _HINGE
    for k, letter in enumerate("XYZ"):
        if np.array_equal(axis, np.eye(3)[k]):
            return getattr(pin, f"JointModel{'R' if revolute else 'P'}{letter}")()
    return pin.JointModelRevoluteUnaligned(axis) if revolute else pin.JointModelPrismaticUnaligned(axis)


def _reference(kind: int, axis: np.ndarray, ref: float) -> pin.SE3:
    """Placement offset so that Pinocchio's q equals MuJoCo's qpos (motion qpos − ref)."""
    if kind == _HINGE:
        return pin.SE3(pin.AngleAxis(-ref, axis).matrix(), np.zeros(3))
    if kind == _SLIDE:
        return pin.SE3(np.eye(3), -ref * axis)
    return pin.SE3.Identity()


def _effort_limits(mj: mujoco.MjModel) -> dict[int, float]:
    """MuJoCo joint id → |τ| limit (N·m or N) where one motor drives a hinge or slide."""
    actuators: dict[int, list[int]] = {}
    for a in range(mj.nu):
        if int(mj.actuator_trntype[a]) in (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT)):
            actuators.setdefault(int(mj.actuator_trnid[a, 0]), []).append(a)
    limits = {}
    for j, ids in actuators.items():
        a = ids[0]
        motor = (len(ids) == 1 and mj.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
                 and mj.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
                 and mj.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
                 and int(mj.jnt_type[j]) in (_HINGE, _SLIDE))
        if not motor:
            continue
        bounds = []
        scale = abs(mj.actuator_gainprm[a, 0] * mj.actuator_gear[a, 0])  # τ = gain·gear·ctrl
        for limited, (low, high), factor in (
                (mj.actuator_ctrllimited[a], mj.actuator_ctrlrange[a], scale),
                (mj.actuator_forcelimited[a], mj.actuator_forcerange[a], abs(mj.actuator_gear[a, 0])),
                (mj.jnt_actfrclimited[j], mj.jnt_actfrcrange[j], 1.0)):
            if limited and low == -high:
                bounds.append(float(high) * factor)
        if bounds:
            limits[j] = min(bounds)
    return limits


def _build(mj: mujoco.MjModel, names: _Names, kept, fixed: dict, path: Path) -> pin.Model:
    """Joints, inertias and frames of the bodies ``kept(body)``, the joints ``fixed``
    (id → qpos) welded (see the module docstring)."""
    model = pin.Model()
    model.name = path.stem
    model.gravity = pin.Motion(np.r_[_gravity(mj), 0.0, 0.0, 0.0])
    lower, upper = [], []
    effort_of = _effort_limits(mj)
    armature, effort = [], []
    attached = {0: (0, pin.SE3.Identity())}  # body → (Pinocchio joint, body frame in it)
    for b in range(1, mj.nbody):
        if not kept(b):
            continue
        joint, X = attached[int(mj.body_parentid[b])]
        X = X * _se3(mj.body_quat[b], mj.body_pos[b])
        for j in range(mj.body_jntadr[b], mj.body_jntadr[b] + mj.body_jntnum[b]):
            kind, axis, anchor = int(mj.jnt_type[j]), np.array(mj.jnt_axis[j]), np.array(mj.jnt_pos[j])
            qpos0 = mj.qpos0[mj.jnt_qposadr[j]]
            if j in fixed:  # the motion at qpos = value, Rot(axis, value − ref) or its slide twin
                if kind in (_HINGE, _SLIDE):
                    X = X * pin.SE3(np.eye(3), anchor) * _reference(kind, axis, qpos0 - fixed[j]) \
                        * pin.SE3(np.eye(3), -anchor)
                continue  # ball: identity; free: the body's pose in the file, already in X
            dofs = range(mj.jnt_dofadr[j], mj.jnt_dofadr[j] + _NV[kind])
            if kind == _FREE:
                if np.any(mj.dof_armature[dofs] != 0.0):
                    raise InputError(f"{path}: joint '{names.joints[j]}': armature on a free joint "
                                     "is not supported (MuJoCo applies it to world-frame accelerations)")
                placement, after = pin.SE3.Identity(), pin.SE3.Identity()  # q = world pose
            else:
                placement = X * pin.SE3(np.eye(3), anchor) * _reference(kind, axis, qpos0)
                after = pin.SE3(np.eye(3), -anchor)
            jm = _joint_model(kind, axis)
            joint = model.addJoint(joint, jm, placement, names.joints[j])
            X = after
            limited = mj.jnt_limited[j] and kind in (_HINGE, _SLIDE)
            lower.extend([float(mj.jnt_range[j, 0])] if limited else [-np.inf] * jm.nq)
            upper.extend([float(mj.jnt_range[j, 1])] if limited else [np.inf] * jm.nq)
            armature.extend(float(mj.dof_armature[d]) for d in dofs)
            effort.extend([effort_of.get(j, np.inf)] * jm.nv)
        if joint > 0:
            R = _se3(mj.body_iquat[b], np.zeros(3)).rotation
            inertia = pin.Inertia(float(mj.body_mass[b]), np.array(mj.body_ipos[b]),
                                  R @ np.diag(mj.body_inertia[b]) @ R.T)  # about the COM, body axes
            model.appendBodyToJoint(joint, inertia, X)
        attached[b] = (joint, X)
    _finite = np.finfo(float).max  # Pinocchio's "no limit"
    model.lowerPositionLimit = np.nan_to_num(np.array(lower, dtype=float), neginf=-_finite)
    model.upperPositionLimit = np.nan_to_num(np.array(upper, dtype=float), posinf=_finite)
    model.effortLimit = np.nan_to_num(np.array(effort, dtype=float), posinf=_finite)
    model.armature = np.array(armature, dtype=float)
    _add_frames(model, mj, names, attached)
    return model


def _add_frames(model: pin.Model, mj: mujoco.MjModel, names: _Names, attached: dict) -> None:
    """BODY frames of the attached bodies (static trees first), each followed by its sites."""
    sites: dict[int, list[int]] = {}
    for s in range(mj.nsite):
        sites.setdefault(int(mj.site_bodyid[s]), []).append(s)
    static = [b for b in attached if attached[b][0] == 0]
    frame_of = {}
    for b in static + [b for b in attached if attached[b][0] != 0]:
        joint, X = attached[b]
        parent = frame_of.get(int(mj.body_parentid[b]), 0)
        frame_of[b] = model.addFrame(pin.Frame(names.bodies[b], joint, parent, X, pin.FrameType.BODY), False)
        for s in sites.get(b, ()):
            placement = X * _se3(mj.site_quat[s], mj.site_pos[s])
            model.addFrame(pin.Frame(names.sites[s], joint, frame_of[b], placement, pin.FrameType.OP_FRAME), False)
