"""The feedback-linearization form of the task-priority law, with Algorithm 1 (SX).

Basso & Pettersen, Secs. 3.2-4.4. For task errors y_i with Jacobians J_i (m_i×n) and
J̇_i q̇, in priority order:

- Algorithm 1 (incompatible tasks), per task i: the kept rows E_i of y_i are the
  linearly independent columns of Ň_i J_iᵀ, from a Householder QR with column pivoting
  (:func:`symosc.pivoted_qr.pivoted_qr`; the paper's "QR factorization of J_i N_iᵀ" read
  as the column-pivoted QR of its transpose, whose columns are y_i's rows). A column is
  kept if its |R_kk| > :data:`RANK_TOLERANCE` · max_j ‖J_i[j, :]‖ (step 2). Then
  Ĵ_i = diag(E_i) J_i (step 3, at fixed size: a dropped row is zero), Λ̌_i by eq. (17)
  and Ň_{i+1} by eq. (19) with Ĵ_i (steps 5-6).
- A = J M⁻¹ Ť, block (i, j) = Ĵ_i M⁻¹ Ň_j Ĵ_jᵀ for j ≤ i, 0 above (eq. 66; the reduced
  Ǎ of eq. 97), b_i = E_i (J̇_i q̇ − J_i M⁻¹ h) with h = C q̇ + D q̇ + G (eqs. 65, 95).
- A⁻¹ in closed form (eqs. 73-74): diagonal blocks Λ̌_i, below them −Λ̌_i Ĵ_i M⁻¹ Γ_ij
  with M⁻¹ Γ_{j+1,j} = J̄̌_j = M⁻¹ Ň_j Ĵ_jᵀ Λ̌_j and M⁻¹ Γ_ij = (I − J̄̌_{i−1} Ĵ_{i−1})
  M⁻¹ Γ_{(i−1)j} (eq. 74's "M_{i−1}" is Λ_{i−1}; checked by A A⁻¹ = I in the tests).

All at the fixed size m = Σ m_i: the row and column of a dropped dimension hold the
identity in A (and so in A⁻¹), so A A⁻¹ = I always holds. Λ̌_i comes from the damped
LDLᵀ of :func:`symosc.linalg.spd_ldl` (thresholds of :func:`symosc.opspace.task_scales`),
so near a kept but weak direction A⁻¹ is the inverse of a slightly stiffened A and the
``damped`` flag is set.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from symosc.linalg import dof_parents, spd_ldl, tree_ldl
from symosc.pivoted_qr import pivoted_qr
from symosc.symbolic import SymbolicModel

#: Rank threshold of Algorithm 1 step 2, relative to the largest row norm of J_i: a row of
#: y_i is kept while its direction keeps more than 0.1 % of a unit task direction's length
#: after projection into the null space of the higher-priority tasks (|R_kk| of Ň_i J_iᵀ).
#: Structurally dependent rows have |R_kk| ~ 1e-15 of that norm; a kept row at the
#: threshold has Λ̌_i amplified ~1e6 times over the unprojected task inertia.
RANK_TOLERANCE = 1e-3


@dataclass(frozen=True, eq=False)
class FeedbackForm:
    """Algorithm 1's reduced quantities and A, b, A⁻¹ at fixed size (all SX).

    Attributes:
        E: per task the kept-row mask E_i (m_i×1, 1 kept, 0 dropped).
        R_abs: per task the |R_kk| of the pivoted QR of Ň_i J_iᵀ (m_i×1, non-increasing).
        J_hat: Ĵ_i = diag(E_i) J_i (m_i×nv).
        Lambda: Λ̌_i (m_i×m_i), identity in a dropped row and column.
        Jbar: J̄̌_i = M⁻¹ Ň_i Ĵ_iᵀ Λ̌_i (nv×m_i).
        projectors: Ň_1 = I, …, Ň_{k+1} (nv×nv), Basso eq. (19) with Ĵ_i.
        A: Ǎ (m×m), Basso eqs. (66), (97).
        b: b̌ (m×1), Basso eqs. (65), (97).
        A_inv: Ǎ⁻¹ (m×m), Basso eqs. (73)-(74).
        damped: 1 if a pivot of some Λ̌_i⁻¹ was damped, else 0.
    """

    E: tuple
    R_abs: tuple
    J_hat: tuple
    Lambda: tuple
    Jbar: tuple
    projectors: tuple
    A: ca.SX
    b: ca.SX
    A_inv: ca.SX
    damped: ca.SX

    def torque(self, u: ca.SX) -> ca.SX:
        """τ = Σ_i Ň_i Ĵ_iᵀ ǔ_i = Ť ǔ (Basso eq. 86) for the stacked ǔ (m×1)."""
        tau, start = 0, 0
        for i, J_hat in enumerate(self.J_hat):
            m = J_hat.shape[0]
            tau = tau + ca.mtimes(self.projectors[i], ca.mtimes(J_hat.T, u[start:start + m]))
            start += m
        return tau


def _row_norm_max(J: ca.SX) -> ca.SX:
    """max_j ‖J[j, :]‖ (SX)."""
    largest = ca.SX(0)
    for j in range(J.shape[0]):
        largest = ca.fmax(largest, ca.norm_2(J[j, :].T))
    return largest


def feedback_form(sym: SymbolicModel, J: list, dJdq: list, thresholds,
                  rank_tolerance: float = RANK_TOLERANCE) -> FeedbackForm:
    """Algorithm 1 and A, b, A⁻¹ (Basso eqs. 65-66, 73-74, 97) for tasks with Jacobians ``J``.

    Args:
        sym: the symbolic model (M, h with hydrodynamics where the robot has them).
        J: per task its m_i×nv Jacobian of the task error y_i.
        dJdq: per task J̇_i q̇ (m_i×1).
        thresholds: per task the m_i pivot thresholds of :func:`symosc.linalg.spd_ldl`.
        rank_tolerance: the relative rank threshold of step 2 (default :data:`RANK_TOLERANCE`).
    """
    nv = sym.robot.nv
    factor = tree_ldl(sym.M, dof_parents(sym.robot.model))
    N = ca.SX.eye(nv)
    masks, R_abs, J_hats, Lambdas, Jbars, Zs, projectors = [], [], [], [], [], [], [N]
    damped = ca.SX(0)
    for i, J_i in enumerate(J):
        m = J_i.shape[0]
        qr = pivoted_qr(ca.mtimes(N, J_i.T), rank_tolerance * _row_norm_max(J_i))  # step 2
        E = qr.kept
        J_hat = ca.mtimes(ca.diag(E), J_i)  # step 3
        Z = ca.mtimes(N.T, factor.solve(J_hat.T))  # M⁻¹ Ň_i Ĵ_iᵀ = Ň_iᵀ M⁻¹ Ĵ_iᵀ
        Lambda_inv = ca.mtimes(J_hat, Z)
        Lambda_inv = 0.5 * (Lambda_inv + Lambda_inv.T) + ca.diag(1 - E)  # identity where dropped
        Lambda_factor = spd_ldl(Lambda_inv, thresholds[i])  # step 5, eq. (17)
        damped = ca.fmax(damped, Lambda_factor.damped)
        Lambda = Lambda_factor.inverse()
        Jbar = ca.mtimes(Z, Lambda)
        N = N - ca.mtimes(ca.mtimes(N, J_hat.T), Jbar.T)  # step 6, eq. (19b)
        masks.append(E)
        R_abs.append(qr.R_abs)
        J_hats.append(J_hat)
        Lambdas.append(Lambda)
        Jbars.append(Jbar)
        Zs.append(Z)
        projectors.append(N)
    sizes = [J_i.shape[0] for J_i in J]
    k = len(J)
    A_rows, A_inv_rows, b = [], [], []
    Minv_h = factor.solve(sym.h)
    for i in range(k):
        blocks, inverse_blocks = [], []
        for j in range(k):
            if j < i:
                blocks.append(ca.mtimes(J_hats[i], Zs[j]))  # Ĵ_i M⁻¹ Ň_j Ĵ_jᵀ, eq. (66)
                G = Jbars[j]  # M⁻¹ Γ_{j+1,j}, eq. (74)
                for r in range(j + 1, i):
                    G = G - ca.mtimes(Jbars[r], ca.mtimes(J_hats[r], G))
                inverse_blocks.append(-ca.mtimes(Lambdas[i], ca.mtimes(J_hats[i], G)))  # eq. (73)
            elif j == i:
                blocks.append(ca.mtimes(J_hats[i], Zs[i]) + ca.diag(1 - masks[i]))
                inverse_blocks.append(Lambdas[i])
            else:
                blocks.append(ca.SX.zeros(sizes[i], sizes[j]))
                inverse_blocks.append(ca.SX.zeros(sizes[i], sizes[j]))
        A_rows.append(ca.horzcat(*blocks))
        A_inv_rows.append(ca.horzcat(*inverse_blocks))
        b.append(masks[i] * (dJdq[i] - ca.mtimes(J[i], Minv_h)))  # eq. (65)
    return FeedbackForm(E=tuple(masks), R_abs=tuple(R_abs), J_hat=tuple(J_hats), Lambda=tuple(Lambdas),
                        Jbar=tuple(Jbars), projectors=tuple(projectors), A=ca.vertcat(*A_rows),
                        b=ca.vertcat(*b), A_inv=ca.vertcat(*A_inv_rows), damped=damped)
