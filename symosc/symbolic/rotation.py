"""Orientation errors on SO(3) in CasADi SX, NaN-free on the whole group."""

from __future__ import annotations

import casadi as ca

from symosc.linalg import reciprocal

#: log3 clamps the squared sine of the half angle, ‖v‖², below at this value (θ < 2e-8 rad).
SMALL_ANGLE = 1e-16
#: Largest max |RᵀR − I| of a rotation input accepted as orthonormal (:func:`not_rotation`).
ORTHONORMAL_TOLERANCE = 1e-6


def rotation_to_quaternion(R: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Unit quaternion (w ≥ 0, vector part) of a rotation matrix, Shepperd's method.

    The branch is chosen by the largest of tr R, R_00, R_11, R_22, so its radicand r
    (4 × the square of the largest component: 1 + tr R, 1 + R_00 − R_11 − R_22, ...) is
    ≥ 1 and there is no loss of accuracy near π. Only the chosen branch's square root
    and one reciprocal are taken: with s = 2√r, every component is a numerator times
    1/s, the largest one's numerator being r itself (r/s = s/4). The radicand is clamped
    at 1 and the numerators are plain sums, so no input gives NaN.
    """
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    d0, d1, d2 = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    s01, s02, s12 = R[0, 1] + R[1, 0], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1]
    keys = [trace, R[0, 0], R[1, 1], R[2, 2]]
    radicands = [1 + trace, 1 + R[0, 0] - R[1, 1] - R[2, 2], 1 - R[0, 0] + R[1, 1] - R[2, 2],
                 1 - R[0, 0] - R[1, 1] + R[2, 2]]
    # Per branch the numerators of (w, x, y, z), its own component's being its radicand, then the radicand.
    numerators = [[radicands[0], d0, d1, d2, radicands[0]], [d0, radicands[1], s01, s02, radicands[1]],
                  [d1, s01, radicands[2], s12, radicands[2]], [d2, s02, s12, radicands[3], radicands[3]]]
    # Select the branch with the largest diagonal key (ties go to the first).
    best = numerators[3]
    for index in (2, 1, 0):
        wins = 1
        for other in range(4):
            if other != index:
                wins = ca.logic_and(wins, keys[index] >= keys[other])
        best = [ca.if_else(wins, a, b) for a, b in zip(numerators[index], best)]
    *best, radicand = best  # numerators of (w, x, y, z) and the radicand of the chosen branch
    scale = reciprocal(2 * ca.sqrt(ca.fmax(radicand, 1.0)))  # 1/s
    scale = ca.if_else(best[0] < 0, -scale, scale)  # w ≥ 0
    w, x, y, z = (numerator * scale for numerator in best)
    return w, ca.vertcat(x, y, z)


def log3(R: ca.SX) -> ca.SX:
    """Rotation vector θ·axis of R (|θ| ≤ π), continuous across the whole group.

    log3(R) = 2 atan2(‖v‖, w) v/‖v‖ for the quaternion (w ≥ 0, v) of R, with ‖v‖² clamped
    below at :data:`SMALL_ANGLE`. The clamp needs no series branch: for ‖v‖ → 0 (w → 1)
    the factor 2 atan2(n, w)/n = (2/w)(1 − n²/(3w²) + O(n⁴)), so using n = 1e-8 for a
    smaller ‖v‖ changes it by at most 1e-16/3 relative, below half an ulp.
    """
    w, v = rotation_to_quaternion(R)
    n = ca.sqrt(ca.fmax(ca.dot(v, v), SMALL_ANGLE))
    return (2 * ca.atan2(n, w) * reciprocal(n)) * v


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
