"""MuJoCo as the oracle of an MJCF robot: M, h, g and frame Jacobians of symosc's symbolic
model and of Pinocchio (crba/rnea on the built model) against the same file compiled by
MuJoCo, at random states. Separate trees of the file are set to random states too (they
must not couple). Free joints: MuJoCo's linear qvel is in world axes, Pinocchio's local
(``qvel = T v``, ``qfrc = T τ``, see :mod:`symosc.sim.plant`); MuJoCo's bias is at
qacc = 0, which is Pinocchio's a0 (a0_lin = −ω × v_lin on free flyers).
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin

from conftest import random_state
from symosc.mjcf import compile_mjcf, mujoco_frames
from symosc.sim.plant import joint_mapping, mujoco_state_from_pinocchio, velocity_map
from symosc.symbolic.model import symbolic_model

QUANTITIES = ("M", "h", "g", "J", "pose")


def robot_frames(model: pin.Model) -> list[str]:
    """Names of the BODY and OP_FRAME frames (MuJoCo bodies and sites) of a model."""
    return [f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]


def _mujoco_jacobian(mj, data, frame: tuple) -> np.ndarray:
    """[jacp; jacr] (6 × mj nv) of a MuJoCo body or site (origin, world axes)."""
    jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    kind, index = frame
    (mujoco.mj_jacSite if kind == mujoco.mjtObj.mjOBJ_SITE else mujoco.mj_jacBody)(mj, data, jacp, jacr, index)
    return np.vstack([jacp, jacr])


def _mujoco_pose(data, frame: tuple) -> np.ndarray:
    """[R | p] (3 × 4) of a MuJoCo body or site in the world (m)."""
    kind, index = frame
    if kind == mujoco.mjtObj.mjOBJ_SITE:
        return np.column_stack([data.site_xmat[index].reshape(3, 3), data.site_xpos[index]])
    return np.column_stack([data.xmat[index].reshape(3, 3), data.xpos[index]])


def _bias_acceleration(model: pin.Model, v: np.ndarray) -> np.ndarray:
    a0 = np.zeros(model.nv)
    for j in range(1, model.njoints):
        if model.joints[j].shortname() == "JointModelFreeFlyer":
            i = model.idx_vs[j]
            a0[i:i + 3] = -np.cross(v[i + 3:i + 6], v[i:i + 3])
    return a0


def mujoco_state(model, mj, q, v, rng, locked=None):
    """qpos/qvel: the robot's state mapped, locked joints at rest at their value, other
    trees random (hinge/slide) about qpos0."""
    qpos, qvel = mj.qpos0.copy(), rng.standard_normal(mj.nv)
    mapped_q, mapped_v = mujoco_state_from_pinocchio(model, mj, q, v)
    robot_joints = set()
    for jm in joint_mapping(model, mj):
        robot_joints.add(jm.mj_joint_id)
        size = {"free_flyer": 7, "spherical": 4}.get(jm.kind, 1)
        qpos[jm.qposadr:jm.qposadr + size] = mapped_q[jm.qposadr:jm.qposadr + size]
        qvel[jm.dofadr:jm.dofadr + jm.nv] = mapped_v[jm.dofadr:jm.dofadr + jm.nv]
    for j in range(mj.njnt):
        if j not in robot_joints and mj.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            qpos[mj.jnt_qposadr[j]] += rng.uniform(-1.0, 1.0)
    for name, value in (locked or {}).items():
        joint = mj.joint(name)
        qpos[joint.qposadr[0]], qvel[joint.dofadr[0]] = value, 0.0
    return qpos, qvel


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖_F / ‖b‖_F (0 when both are exactly zero)."""
    error = np.linalg.norm(a - b)
    return 0.0 if error == 0.0 else float(error / np.linalg.norm(b))


def mujoco_errors(robot, states: int = 50, seed: int = 0, frames: list[str] | None = None,
                  locked: dict[str, float] | None = None):
    """Max relative (Frobenius) errors against MuJoCo over ``states`` random states.

    ``locked``: hinge/slide joints of the file that the robot has locked, with their qpos.

    Returns:
        ``{"symbolic": {...}, "pinocchio": {...}}`` with the errors of M, h, g, and of the
        worst frame's Jacobian J and world pose [R | p].
    """
    model = robot.model
    mj = compile_mjcf(robot.source)
    data, mj_data = model.createData(), mujoco.MjData(mj)
    frames = robot_frames(model) if frames is None else frames
    objects = mujoco_frames(mj)
    sym = symbolic_model(robot)
    outputs = [sym.M, sym.h, sym.g] + [sym.frame_jacobian(name) for name in frames] \
        + [ca.horzcat(*sym.frame_placement(name)) for name in frames]
    evaluate = ca.Function("oracle", [sym.q, sym.dq], outputs)
    rng = np.random.default_rng(seed)
    worst = {source: dict.fromkeys(QUANTITIES, 0.0) for source in ("symbolic", "pinocchio")}
    mj_M = np.zeros((mj.nv, mj.nv))
    for _ in range(states):
        q, v = random_state(model, rng)
        mj_data.qpos[:], mj_data.qvel[:] = mujoco_state(model, mj, q, v, rng, locked)
        mujoco.mj_forward(mj, mj_data)
        mujoco.mj_fullM(mj, mj_data, mj_M)
        T = velocity_map(model, mj, q)  # qvel = T v (robot dofs)
        reference = {"M": T.T @ mj_M @ T, "h": T.T @ mj_data.qfrc_bias,
                     "J": [_mujoco_jacobian(mj, mj_data, objects[name]) @ T for name in frames],
                     "pose": [_mujoco_pose(mj_data, objects[name]) for name in frames]}
        a0 = _bias_acceleration(model, v)
        mj_data.qvel[:] = 0.0
        mujoco.mj_forward(mj, mj_data)
        reference["g"] = T.T @ mj_data.qfrc_bias
        values = [np.array(x) for x in evaluate(q, v)]
        pin.framesForwardKinematics(model, data, q)
        poses = [data.oMf[model.getFrameId(name)].homogeneous[:3] for name in frames]
        M_pin = pin.crba(model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        candidates = {
            "symbolic": {"M": values[0], "h": values[1].ravel() + values[0] @ a0, "g": values[2].ravel(),
                         "J": values[3:3 + len(frames)], "pose": values[3 + len(frames):]},
            "pinocchio": {"M": M_pin, "h": pin.rnea(model, data, q, v, a0),
                          "g": pin.computeGeneralizedGravity(model, data, q),
                          "J": [pin.computeFrameJacobian(model, data, q, model.getFrameId(name), pin.LOCAL_WORLD_ALIGNED)
                                .reshape(6, model.nv) for name in frames], "pose": poses},
        }
        for source, got in candidates.items():
            for key in ("M", "h", "g"):
                worst[source][key] = max(worst[source][key], _relative(got[key], reference[key]))
            for key in ("J", "pose"):
                for value, value_ref in zip(got[key], reference[key]):
                    worst[source][key] = max(worst[source][key], _relative(value, value_ref))
    return worst
