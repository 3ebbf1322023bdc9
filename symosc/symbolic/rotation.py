"""Orientation errors on SO(3) in CasADi SX, NaN-free on the whole group."""

from __future__ import annotations

import casadi as ca

#: Below this squared sine-half-angle the series form of log3 is used.
SMALL_ANGLE = 1e-16
#: Largest max |RᵀR − I| of a rotation input accepted as orthonormal (:func:`not_rotation`).
ORTHONORMAL_TOLERANCE = 1e-6


def rotation_to_quaternion(R: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Unit quaternion (w ≥ 0, vector part) of a rotation matrix, Shepperd's method.

    The branch is chosen by the largest of tr R, R_00, R_11, R_22, so every square root
    argument is ≥ 1 (no loss of accuracy near π). Square-root arguments are clamped at 0
    and unselected branches never reach the result, so no input gives NaN.
    """
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    candidates = [
        (trace, lambda s: (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s),
         1 + trace),
        (R[0, 0], lambda s: ((R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s),
         1 + R[0, 0] - R[1, 1] - R[2, 2]),
        (R[1, 1], lambda s: ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s),
         1 - R[0, 0] + R[1, 1] - R[2, 2]),
        (R[2, 2], lambda s: ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s),
         1 - R[0, 0] - R[1, 1] + R[2, 2]),
    ]
    quaternions = []
    for _, build, radicand in candidates:
        s = 2 * ca.sqrt(ca.fmax(radicand, 1.0))  # = 4 × the largest component, ≥ 2
        quaternions.append(build(s))
    # Select the branch with the largest diagonal key (ties go to the first).
    keys = [c[0] for c in candidates]
    best = quaternions[3]
    for index in (2, 1, 0):
        wins = 1
        for other in range(4):
            if other != index:
                wins = ca.logic_and(wins, keys[index] >= keys[other])
        best = tuple(ca.if_else(wins, a, b) for a, b in zip(quaternions[index], best))
    w, x, y, z = best
    sign = ca.if_else(w < 0, -1, 1)
    return sign * w, ca.vertcat(sign * x, sign * y, sign * z)


def log3(R: ca.SX) -> ca.SX:
    """Rotation vector θ·axis of R (|θ| ≤ π), continuous across the whole group.

    log3(R) = 2 atan2(‖v‖, w) v/‖v‖ for the quaternion (w ≥ 0, v) of R; for ‖v‖ → 0 the
    series 2 v / w (1 − ‖v‖²/(3 w²)) is used.
    """
    w, v = rotation_to_quaternion(R)
    n2 = ca.dot(v, v)
    n = ca.sqrt(ca.fmax(n2, SMALL_ANGLE))
    w_safe = ca.fmax(w, 0.5)  # the series branch is only taken for w ≈ 1
    factor = ca.if_else(n2 > SMALL_ANGLE, 2 * ca.atan2(n, w) / n, 2 / w_safe * (1 - n2 / (3 * w_safe * w_safe)))
    return factor * v


def orientation_error(R_d: ca.SX, R: ca.SX) -> ca.SX:
    """e_o = log3(R_d Rᵀ) in world axes: the rotation that takes R to R_d (rad)."""
    return log3(ca.mtimes(R_d, R.T))


def not_rotation(R: ca.SX) -> ca.SX:
    """1 if the 3×3 input R is not a rotation, else 0 (SX).

    R is not a rotation when max |RᵀR − I| > :data:`ORTHONORMAL_TOLERANCE` or
    det R = r₁ · (r₂ × r₃) < 0 (a reflection); NaN entries are left to the C guard.
    """
    deviation = ca.SX(0)
    gram = ca.mtimes(R.T, R)
    for i in range(3):
        for j in range(i + 1):
            deviation = ca.fmax(deviation, ca.fabs(gram[i, j] - (1 if i == j else 0)))
    determinant = ca.dot(R[:, 0], ca.cross(R[:, 1], R[:, 2]))
    return ca.logic_or(deviation > ORTHONORMAL_TOLERANCE, determinant < 0)
