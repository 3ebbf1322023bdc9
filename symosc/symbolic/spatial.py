"""Spatial algebra on CasADi SX, and the joint models symosc supports.

Joints: every type Pinocchio builds from a URDF (revolute, continuous, prismatic, with
aligned or unaligned axes; planar; floating as a free flyer, also below the root) and
the spherical joint.

Motion and force vectors are pairs of 3-vectors ``(linear, angular)``, expressed in the
world frame at the world origin unless stated otherwise (Featherstone's spatial vectors;
Pinocchio's "world convention"). Rotations are 3×3 SX matrices.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from symosc.errors import InputError

SNAP_TOLERANCE = 1e-12


def snap(value: float) -> float:
    """Round a constant within 1e-12 of -1, 0 or 1 to it, so CasADi folds it away."""
    for exact in (-1.0, 0.0, 1.0):
        if abs(value - exact) < SNAP_TOLERANCE:
            return exact
    return float(value)


def constant(array: np.ndarray) -> ca.SX:
    """A numeric vector or matrix as SX constants, with near-exact entries snapped."""
    array = np.atleast_1d(np.asarray(array, dtype=float))
    snapped = np.vectorize(snap)(array) if array.size else array
    return ca.SX(ca.DM(snapped))


def skew(v: ca.SX) -> ca.SX:
    """[v]× such that skew(v) @ w = v × w."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def axis_rotation(axis: np.ndarray, cos_t: ca.SX, sin_t: ca.SX) -> ca.SX:
    """Rodrigues' rotation about a unit ``axis`` given cos and sin of the angle.

    R_ij = c δ_ij + s [k]×_ij + (1 − c) k_i k_j with constant coefficients, which CasADi
    folds when they are 0 or ±1; the diagonal entry c + (1 − c) of a coordinate axis
    (k_i² = 1), which it does not fold, is the constant 1. RX/RY/RZ thus give exactly
    1, c, ±s and 0.

    Args:
        axis: unit rotation axis (3,); entries within 1e-12 of -1, 0, 1 are snapped.
        cos_t: cosine of the angle (SX scalar).
        sin_t: sine of the angle (SX scalar).

    Returns:
        The 3×3 SX rotation matrix.
    """
    k = np.vectorize(snap)(np.asarray(axis, dtype=float).reshape(3))
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])  # [k]×
    versine = 1 - cos_t
    R = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            if i == j and k[i] * k[i] == 1.0:
                R[i, j] = 1
            else:
                R[i, j] = (cos_t if i == j else 0) + float(K[i, j]) * sin_t + float(k[i] * k[j]) * versine
    return R


def quaternion_rotation(x: ca.SX, y: ca.SX, z: ca.SX, w: ca.SX) -> ca.SX:
    """Rotation matrix of a unit quaternion (Pinocchio order x, y, z, w)."""
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def joint_transform(joint: pin.JointModel, q: ca.SX, name: str):
    """Joint motion: rotation, translation (parent joint frame → child) and subspace S.

    Args:
        joint: the Pinocchio joint model.
        q: the joint's configuration slice (nq_j).
        name: joint name, for error messages.

    Returns:
        ``(R, p, S)``: 3×3 rotation, 3-vector translation and the 6×nv_j motion subspace
        in the child (joint) frame, linear rows first.
    """
    kind = joint.shortname().removeprefix("JointModel")
    S = np.zeros((6, joint.nv))
    zero3 = ca.SX.zeros(3, 1)
    if kind in ("RX", "RY", "RZ", "RevoluteUnaligned"):
        S[:, 0] = _subspace(joint)
        return axis_rotation(S[3:, 0], ca.cos(q[0]), ca.sin(q[0])), zero3, S
    if kind in ("RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned"):
        S[:, 0] = _subspace(joint)
        return axis_rotation(S[3:, 0], q[0], q[1]), zero3, S
    if kind in ("PX", "PY", "PZ", "PrismaticUnaligned"):
        S[:, 0] = _subspace(joint)
        return ca.SX.eye(3), constant(S[:3, 0]) * q[0], S
    if kind == "FreeFlyer":
        return quaternion_rotation(q[3], q[4], q[5], q[6]), q[0:3], np.eye(6)
    if kind == "Spherical":
        S[3:, :] = np.eye(3)
        return quaternion_rotation(q[0], q[1], q[2], q[3]), zero3, S
    if kind == "Planar":  # URDF planar: q = (x, y, cos θ, sin θ), v = (v_x, v_y, ω_z) in the child frame
        S[0, 0] = S[1, 1] = S[5, 2] = 1.0
        return axis_rotation(np.array([0.0, 0.0, 1.0]), q[2], q[3]), ca.vertcat(q[0], q[1], 0), S
    raise InputError(f"joint '{name}': joint type {kind} is not supported by symosc")


def _subspace(joint: pin.JointModel) -> np.ndarray:
    """Constant motion subspace (6,) of a 1-DOF joint, read from Pinocchio.

    Not snapped here: :func:`axis_rotation` and :func:`constant` snap where it is used.
    """
    data = joint.createData()
    q0 = np.zeros(joint.nq)
    if joint.nq == 2:
        q0[0] = 1.0  # (cos, sin) of a continuous joint at angle 0
    joint.calc(data, q0)
    return np.asarray(data.S).reshape(6)


def cross_motion(v_lin, v_ang, m_lin, m_ang):
    """Spatial motion cross product v × m."""
    return ca.cross(v_ang, m_lin) + ca.cross(v_lin, m_ang), ca.cross(v_ang, m_ang)



def inertia_times(mass, first_moment, rotational, m_lin, m_ang):
    """Spatial inertia (m, h = m c, I_O about the origin) applied to motion vector(s)."""
    H = skew(first_moment)
    f_lin = mass * m_lin - ca.mtimes(H, m_ang)
    f_ang = ca.mtimes(rotational, m_ang) + ca.mtimes(H, m_lin)
    return f_lin, f_ang
