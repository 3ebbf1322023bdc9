"""Fixed-size Householder QR with column pivoting, branch-free in CasADi SX.

P Π = Q R for an n×m SX matrix P (n ≥ m): at step k the remaining column of largest
norm (over rows k..n−1) is swapped into place — the first one on a tie, as LAPACK's
xGEQP3, which scipy.linalg.qr(pivoting=True) calls — and a Householder reflection
zeroes it below row k. Every choice is an ``if_else`` on SX values, so the factorisation
is one expression graph: the generated C has no branch and no library call.

Basso & Pettersen, Algorithm 1 step 2: the kept (linearly independent) columns of
N_i J_iᵀ are the first r pivots, r the number of |R_kk| above a rank threshold. Column
pivoting makes |R_00| ≥ |R_11| ≥ … (the trailing norms only decrease), so a per-step test
|R_kk| > t is the usual rank decision.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True, eq=False)
class PivotedQR:
    """Diagonal, pivots and rank mask of P Π = Q R (all SX).

    Attributes:
        R_abs: |R_kk|, k = 0..m−1 (m×1), non-increasing.
        pivots: Π as column indices (m×1, exact small integers as doubles): column k of
            P Π is column ``pivots[k]`` of P.
        kept: per column j of P (m×1), 1 if j is among the pivots whose |R_kk| exceeds the
            threshold (a linearly independent column), else 0.
    """

    R_abs: ca.SX
    pivots: ca.SX
    kept: ca.SX


def householder(x: ca.SX, norm: ca.SX):
    """The reflection H = I − β v vᵀ with H x = α e₁ (Golub & Van Loan, Matrix
    Computations, 4th ed., Sec. 5.1.2).

    v = x − α e₁ with α = −sign(x₀)‖x‖ (no cancellation in v₀); β = 2 / vᵀv, and 0 for a
    zero x (H = I, nothing to eliminate). Branch-free (``if_else``).

    Args:
        x: SX column (k×1).
        norm: ‖x‖ (SX scalar), computed by the caller.

    Returns:
        ``(alpha, v, beta)``.
    """
    alpha = ca.if_else(x[0] >= 0, -norm, norm)
    v = ca.vertcat(x[0] - alpha, x[1:])
    vv = ca.sumsqr(v)
    beta = ca.if_else(vv > 0, 2 / vv, 0)
    return alpha, v, beta


def reflect(v: ca.SX, beta: ca.SX, y: ca.SX) -> ca.SX:
    """H y = y − β (vᵀy) v for the reflection (v, β) of :func:`householder` (y is k×1)."""
    return y - beta * ca.dot(v, y) * v


def pivoted_qr(P: ca.SX, threshold) -> PivotedQR:
    """Householder QR with column pivoting of the n×m matrix ``P`` (n ≥ m).

    Args:
        P: the n×m SX matrix.
        threshold: scalar (SX or float) t; column ``pivots[k]`` is kept if |R_kk| > t.

    Returns:
        The :class:`PivotedQR`.
    """
    n, m = P.shape
    columns = [P[:, j] for j in range(m)]
    pivots = [ca.SX(j) for j in range(m)]
    R_abs = []
    for k in range(m):
        norms = [ca.sumsqr(columns[j][k:n]) for j in range(k, m)]  # squared trailing norms
        best, index = norms[0], ca.SX(k)
        for offset, value in enumerate(norms[1:], start=k + 1):
            larger = value > best  # strict: the first maximum wins, as in xGEQP3
            best = ca.if_else(larger, value, best)
            index = ca.if_else(larger, offset, index)
        chosen = columns[k]
        chosen_pivot = pivots[k]
        for j in range(k + 1, m):  # swap columns k and index
            here = index == j
            chosen = ca.if_else(here, columns[j], chosen)
            chosen_pivot = ca.if_else(here, pivots[j], chosen_pivot)
            columns[j] = ca.if_else(here, columns[k], columns[j])
            pivots[j] = ca.if_else(here, pivots[k], pivots[j])
        columns[k], pivots[k] = chosen, chosen_pivot
        norm = ca.sqrt(best)
        R_abs.append(norm)
        _, v, beta = householder(chosen[k:n], norm)
        for j in range(k + 1, m):
            columns[j] = ca.vertcat(columns[j][:k], reflect(v, beta, columns[j][k:n]))
    R_abs = ca.vertcat(*R_abs)
    kept = [ca.SX(0)] * m
    for k in range(m):
        above = R_abs[k] > threshold
        for j in range(m):
            kept[j] = ca.if_else(ca.logic_and(above, pivots[k] == j), 1, kept[j])
    return PivotedQR(R_abs=R_abs, pivots=ca.vertcat(*pivots), kept=ca.vertcat(*kept))
