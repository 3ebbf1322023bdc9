"""Euler-angle orientation coordinates O(q) and the orientation-only analytic Jacobian.

Two conventions (world axes, angles in rad):

- ``xyz``: R = Rz(γ) Ry(β) Rx(α), O = (α, β, γ), β ∈ [−π/2, π/2] (the admittance paper's
  α, β, γ about x, y, z; Pinocchio's roll-pitch-yaw, ``pin.rpy.matrixToRpy``). Rates:
  ω = T(O) Ȯ with T = [Rz(γ)Ry(β) e_x, Rz(γ) e_y, e_z], det T = cos β.
- ``zyz``: R = Rz(α) Ry(β) Rz(γ), β ∈ [0, π]. T = [e_z, Rz(α) e_y, Rz(α)Ry(β) e_z],
  det T = −sin β.

The analytic Jacobian of the angles is J_aω = T(O)⁻¹ J_gω (admittance paper, eq. (39),
angular block), with J_gω the angular rows of the frame Jacobian (world axes), and
J̇_aω q̇ = T⁻¹ (J̇_gω q̇ − Ṫ(O, Ȯ) Ȯ) with Ȯ = J_aω q̇ (from d(T⁻¹)/dt = −T⁻¹ Ṫ T⁻¹).

Representation singularity: T is singular where cos β = 0 (xyz) or sin β = 0 (zyz), the
gimbal lock. There 1/cos β (1/sin β) is replaced by 1/(sign(c)·max(|c|, tol)) with
tol = :data:`SINGULARITY_TOLERANCE`, so every output stays finite, and the flag
``singular`` is 1 (status bit :data:`EULER_SINGULAR_BIT`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

#: The Euler-angle conventions of ``kind = "euler"`` tasks.
CONVENTIONS = ("xyz", "zyz")
#: |cos β| (xyz) or |sin β| (zyz) below this flags the representation singularity and
#: bounds T⁻¹. At 1e-3, β is within 1e-3 rad (0.06°) of the gimbal lock and the Euler
#: rates of α and γ are up to 1e3 times the angular velocity: beyond that an acceleration
#: command of 1 rad/s² in α asks ~1e3 rad/s² of the joints, which no robot follows, and
#: the angles α, γ themselves lose ~3 more digits (atan2 of entries of size |cos β|). It is
#: also the tolerance of the usual gimbal-lock tests (e.g. Pinocchio's pre-Eigen
#: matrixToRpy used |β ∓ π/2| < 1e-3).
SINGULARITY_TOLERANCE = 1e-3
#: Status bit of a generated function whose Euler representation is singular.
EULER_SINGULAR_BIT = 16


def _check(convention: str) -> None:
    if convention not in CONVENTIONS:
        raise ValueError(f"unknown Euler convention '{convention}' (known: {', '.join(CONVENTIONS)})")


def euler_angles(R: ca.SX, convention: str) -> ca.SX:
    """O = (α, β, γ) of a rotation matrix R (world axes), rad.

    xyz: β = atan2(−R₂₀, √(R₀₀² + R₁₀²)), α = atan2(R₂₁, R₂₂), γ = atan2(R₁₀, R₀₀).
    zyz: β = atan2(√(R₀₂² + R₁₂²), R₂₂), α = atan2(R₁₂, R₀₂), γ = atan2(R₂₁, −R₂₀).

    Near the lock (|cos β|, resp. |sin β| < :data:`SINGULARITY_TOLERANCE`) the entries
    of γ's atan2 are of the size of that divisor, and 0/0 at the lock itself; there γ is
    solved from α and the entries R₀₁, R₁₁ (xyz) or R₁₀, R₁₁ (zyz), which are
    [cos γ, sin γ] turned by an angle-like 2×2 map of α and β (determinant ≥ cos² α):
    the same γ wherever both apply, and R(O) = R also at the lock, where only α ± γ is
    defined.
    """
    _check(convention)
    if convention == "xyz":
        c = ca.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2)  # |cos β|
        s_b = -R[2, 0]
        alpha = ca.atan2(R[2, 1], R[2, 2])
        c_a, s_a = ca.cos(alpha), ca.sin(alpha)
        # [R11, −R01] = [[c_a, s_b s_a], [−s_b s_a, c_a]] [cos γ, sin γ]
        locked = ca.atan2(s_b * s_a * R[1, 1] - c_a * R[0, 1], c_a * R[1, 1] + s_b * s_a * R[0, 1])
        gamma = ca.if_else(c < SINGULARITY_TOLERANCE, locked, ca.atan2(R[1, 0], R[0, 0]))
        return ca.vertcat(alpha, ca.atan2(s_b, c), gamma)
    s = ca.sqrt(R[0, 2] ** 2 + R[1, 2] ** 2)  # |sin β|
    c_b = R[2, 2]
    alpha = ca.atan2(R[1, 2], R[0, 2])
    c_a, s_a = ca.cos(alpha), ca.sin(alpha)
    # [R11, R10] = [[c_a, −s_a c_b], [s_a c_b, c_a]] [cos γ, sin γ]
    locked = ca.atan2(c_a * R[1, 0] - s_a * c_b * R[1, 1], c_a * R[1, 1] + s_a * c_b * R[1, 0])
    gamma = ca.if_else(s < SINGULARITY_TOLERANCE, locked, ca.atan2(R[2, 1], -R[2, 0]))
    return ca.vertcat(alpha, ca.atan2(s, c_b), gamma)


def rate_map(O: ca.SX, convention: str) -> ca.SX:
    """T(O) (3×3) with ω_world = T(O) Ȯ (rad/s)."""
    _check(convention)
    a, b, g = O[0], O[1], O[2]
    if convention == "xyz":
        return ca.vertcat(ca.horzcat(ca.cos(g) * ca.cos(b), -ca.sin(g), 0),
                          ca.horzcat(ca.sin(g) * ca.cos(b), ca.cos(g), 0),
                          ca.horzcat(-ca.sin(b), 0, 1))
    return ca.vertcat(ca.horzcat(0, -ca.sin(a), ca.cos(a) * ca.sin(b)),
                      ca.horzcat(0, ca.cos(a), ca.sin(a) * ca.sin(b)),
                      ca.horzcat(1, 0, ca.cos(b)))


def inverse_rate_map(O: ca.SX, convention: str, floor: float = SINGULARITY_TOLERANCE) -> tuple[ca.SX, ca.SX]:
    """T(O)⁻¹ in closed form with its divisor bounded, and that divisor.

    The divisor is c = cos β (xyz) or sin β (zyz); it is replaced by sign(c)·max(|c|,
    ``floor``), so the result equals T⁻¹ where |c| ≥ ``floor`` and stays finite elsewhere.

    Returns:
        ``(T_inv, c)``: 3×3 and the unbounded divisor.
    """
    _check(convention)
    a, b, g = O[0], O[1], O[2]
    c = ca.cos(b) if convention == "xyz" else ca.sin(b)
    r = 1 / (ca.if_else(c < 0, -1, 1) * ca.fmax(ca.fabs(c), floor))
    if convention == "xyz":
        c_g, s_g, s_b = ca.cos(g), ca.sin(g), ca.sin(b)
        T_inv = ca.vertcat(ca.horzcat(c_g * r, s_g * r, 0),
                           ca.horzcat(-s_g, c_g, 0),
                           ca.horzcat(c_g * s_b * r, s_g * s_b * r, 1))
    else:
        c_a, s_a, c_b = ca.cos(a), ca.sin(a), ca.cos(b)
        T_inv = ca.vertcat(ca.horzcat(-c_b * c_a * r, -c_b * s_a * r, 1),
                           ca.horzcat(-s_a, c_a, 0),
                           ca.horzcat(c_a * r, s_a * r, 0))
    return T_inv, c


@dataclass(frozen=True, eq=False)
class EulerRows:
    """Euler-angle coordinates of a frame and their analytic Jacobian (all SX).

    Attributes:
        O: (α, β, γ) of the frame's rotation (3), rad.
        Ja: J_aω = T(O)⁻¹ J_gω (3×nv), admittance paper eq. (39); rad/s per joint velocity.
        dJadq: J̇_aω q̇ (3), rad/s².
        singular: 1 where |cos β| (xyz) or |sin β| (zyz) < :data:`SINGULARITY_TOLERANCE`
            (T⁻¹ bounded there), else 0.
    """

    O: ca.SX
    Ja: ca.SX
    dJadq: ca.SX
    singular: ca.SX


def singular_status(rows) -> ca.SX:
    """Status bit :data:`EULER_SINGULAR_BIT` if the representation of any task's Euler angles is
    singular, else 0 (SX; the constant 0 when ``rows``, one :class:`EulerRows` or None per task,
    holds none)."""
    present = [r for r in rows if r is not None]
    if not present:
        return ca.SX(0)
    singular = ca.SX(0)
    for r in present:
        singular = ca.fmax(singular, r.singular)
    return EULER_SINGULAR_BIT * singular


def analytic_jacobian(sym, frame: str, convention: str) -> EulerRows:
    """Euler angles of ``frame`` and their analytic Jacobian on a symbolic model.

    Args:
        sym: :class:`~symosc.symbolic.SymbolicModel`.
        frame: Pinocchio frame name.
        convention: one of :data:`CONVENTIONS`.

    Returns:
        The :class:`EulerRows`: Ja = T⁻¹ J_gω (eq. 39), J̇_a q̇ = T⁻¹ (J̇_gω q̇ − Ṫ Ȯ).
    """
    R, _ = sym.frame_placement(frame)
    O = euler_angles(R, convention)
    J_w = sym.frame_jacobian(frame)[3:6, :]  # world angular rows (rad/s per dq)
    dJdq_w = sym.frame_dJdq(frame)[3:6]  # J̇_gω q̇, rad/s²
    T_inv, c = inverse_rate_map(O, convention)
    Ja = ca.mtimes(T_inv, J_w)
    dO = ca.mtimes(Ja, sym.dq)  # Ȯ, rad/s
    dJadq = _angle_bias(O, dO, T_inv, dJdq_w, convention)
    return EulerRows(O=O, Ja=Ja, dJadq=dJadq, singular=ca.fabs(c) < SINGULARITY_TOLERANCE)


def _angle_bias(O: ca.SX, dO: ca.SX, T_inv: ca.SX, dJdq_w: ca.SX, convention: str) -> ca.SX:
    """J̇_aω q̇ = T⁻¹ (J̇_gω q̇ − Ṫ(O, Ȯ) Ȯ) (rad/s²), from d(T⁻¹)/dt = −T⁻¹ Ṫ T⁻¹."""
    O_s, dO_s = ca.SX.sym("O", 3), ca.SX.sym("dO", 3)
    Tdot_dO = ca.jtimes(ca.mtimes(rate_map(O_s, convention), dO_s), O_s, dO_s)  # Ṫ(O, Ȯ) Ȯ
    Tdot_dO = ca.substitute(Tdot_dO, ca.vertcat(O_s, dO_s), ca.vertcat(O, dO))
    return ca.mtimes(T_inv, dJdq_w - Tdot_dO)


@lru_cache(maxsize=None)
def _numeric_function(convention: str) -> ca.Function:
    R, omega, dJdq_w = ca.SX.sym("R", 3, 3), ca.SX.sym("omega", 3), ca.SX.sym("dJdq_w", 3)
    O = euler_angles(R, convention)
    T_inv, c = inverse_rate_map(O, convention)
    dO = ca.mtimes(T_inv, omega)
    return ca.Function(f"euler_{convention}", [R, omega, dJdq_w],
                       [O, T_inv, _angle_bias(O, dO, T_inv, dJdq_w, convention), ca.fabs(c) < SINGULARITY_TOLERANCE])


def numeric_euler(R, convention: str, omega=None, dJdq_w=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The formulas of :func:`analytic_jacobian` evaluated on numbers (simulation
    references and errors, verify constants).

    Args:
        R: rotation world ← frame (3×3).
        convention: one of :data:`CONVENTIONS`.
        omega: ω = J_gω q̇ (3, rad/s, world); default 0.
        dJdq_w: J̇_gω q̇ (3, rad/s², world); default 0.

    Returns:
        ``(O, T_inv, dJadq, singular)``: the angles (3, rad), T(O)⁻¹ bounded as in
        :func:`inverse_rate_map` (so J_aω = T_inv J_gω, eq. (39)), J̇_aω q̇ (3, rad/s²)
        and the representation-singularity flag.
    """
    _check(convention)
    zero = np.zeros(3)
    O, T_inv, dJadq, singular = _numeric_function(convention)(
        np.asarray(R, dtype=float), zero if omega is None else np.asarray(omega, dtype=float),
        zero if dJdq_w is None else np.asarray(dJdq_w, dtype=float))
    return (np.asarray(O).reshape(3), np.asarray(T_inv), np.asarray(dJadq).reshape(3), bool(float(singular)))


def wrap_angle(angle):
    """Angles (rad) wrapped to (−π, π] like the generated laws: atan2(sin e, cos e)."""
    angle = np.asarray(angle, dtype=float)
    return np.arctan2(np.sin(angle), np.cos(angle))
