"""Numpy Euler-angle oracle, independent of symosc: elementary rotations, R(O), T(O) from
the rotation axes, Ṫ (Pinocchio's RPY time derivative for xyz, by hand for zyz), and
O, J_a = T⁻¹ J_gω, J̇_a q̇ of a frame on Pinocchio (xyz: ``pin.rpy`` maps)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def rot(axis: str, angle: float) -> np.ndarray:
    """Elementary rotation about x, y or z (numpy, independent of symosc)."""
    c, s = np.cos(angle), np.sin(angle)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def rotation_of(O, convention: str) -> np.ndarray:
    """xyz: Rz(γ) Ry(β) Rx(α); zyz: Rz(α) Ry(β) Rz(γ)."""
    a, b, g = O
    if convention == "xyz":
        return rot("z", g) @ rot("y", b) @ rot("x", a)
    return rot("z", a) @ rot("y", b) @ rot("z", g)


def divisor(O, convention: str) -> float:
    """cos β (xyz) or sin β (zyz): det T up to sign."""
    return np.cos(O[1]) if convention == "xyz" else np.sin(O[1])


def world_rates(O, dO, convention: str, h: float = 1e-6) -> np.ndarray:
    """ω_world = vee(Ṙ Rᵀ), Ṙ by central differences of R(O + t Ȯ)."""
    dR = (rotation_of(O + h * dO, convention) - rotation_of(O - h * dO, convention)) / (2 * h)
    W = dR @ rotation_of(O, convention).T
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def numpy_T(O, convention: str) -> np.ndarray:
    """T(O) of ω = T Ȯ written from the axes of the elementary rotations."""
    a, b, g = O
    e = np.eye(3)
    if convention == "xyz":
        return np.column_stack([rot("z", g) @ rot("y", b) @ e[0], rot("z", g) @ e[1], e[2]])
    return np.column_stack([e[2], rot("z", a) @ e[1], rot("z", a) @ rot("y", b) @ e[2]])


def numpy_Tdot(O, dO, convention: str) -> np.ndarray:
    """Ṫ(O, Ȯ) by hand (zyz) or Pinocchio (xyz)."""
    if convention == "xyz":
        return pin.rpy.computeRpyJacobianTimeDerivative(O, dO, pin.WORLD)
    a, b, _ = O
    da, db, _ = dO
    return np.array([[0, -np.cos(a) * da, -np.sin(a) * np.sin(b) * da + np.cos(a) * np.cos(b) * db],
                     [0, -np.sin(a) * da, np.cos(a) * np.sin(b) * da + np.sin(a) * np.cos(b) * db],
                     [0, 0, -np.sin(b) * db]])


def numpy_euler(model, q, v, frame: str, convention: str):
    """O, Ja = T⁻¹ J_gω, J̇a q̇ = T⁻¹(J̇_gω q̇ − Ṫ Ȯ) from Pinocchio (xyz: its rpy maps)."""
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId(frame)
    R = data.oMf[fid].rotation
    J_w = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[3:6]
    dJdq_w = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).angular
    if convention == "xyz":
        O = pin.rpy.matrixToRpy(R)
        T_inv = pin.rpy.computeRpyJacobianInverse(O, pin.WORLD)
    else:
        O = np.array([np.arctan2(R[1, 2], R[0, 2]), np.arctan2(np.hypot(R[0, 2], R[1, 2]), R[2, 2]),
                      np.arctan2(R[2, 1], -R[2, 0])])
        T_inv = np.linalg.inv(numpy_T(O, convention))
    Ja = T_inv @ J_w
    dO = Ja @ v
    return O, Ja, T_inv @ (dJdq_w - numpy_Tdot(O, dO, convention) @ dO), R
