"""Symbolic factorisations: no general symbolic inverse of a matrix larger than 3×3.

- :func:`tree_ldl`: Featherstone's LTDL factorisation M = Lᵀ D L of the joint-space
  inertia, whose L has the sparsity of the kinematic tree (no fill-in), processed
  leaf-first (Featherstone, "Efficient factorization of the joint-space inertia matrix
  for branched kinematic trees", IJRR 2005, Table 1).
- :func:`spd_ldl`: square-root-free LDLᵀ of a small dense SPD matrix (a task-space
  inverse inertia Λ⁻¹) whose small pivots are damped, so a singular task gives a bounded
  Λ and a status flag instead of NaN (damped least squares: Nakamura & Hanafusa,
  "Inverse kinematic solutions with singularity robustness for robot manipulator
  control", J. Dyn. Sys. Meas. Control 1986; Chiaverini, "Singularity-robust
  task-priority redundancy resolution for real-time kinematic control of robot
  manipulators", IEEE Trans. Robot. Autom. 1997).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import casadi as ca


@contextmanager
def simplification_off():
    """Switch CasADi's on-the-fly SX simplification off inside the block, then restore it.

    CasADi rewrites ``1 / d`` into an OP_INV node and every ``x * inv(d)`` back into
    ``x / d``, both when an expression is built and when ``Function(..., {"cse": True})``
    rebuilds it, which would turn a shared :func:`reciprocal` into one division per use
    again. Building the reciprocal, and the CSE pass, inside this block keeps them as
    written. Constants still fold. The option is process-global: not thread-safe.
    """
    previous = ca.GlobalOptions.getSimplificationOnTheFly()
    ca.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        yield
    finally:
        ca.GlobalOptions.setSimplificationOnTheFly(previous)


def reciprocal(d: ca.SX) -> ca.SX:
    """1/d as one division node that products with it keep (x · reciprocal(d) stays a product).

    See :func:`simplification_off`; the CSE of generated functions
    (``symosc.controllers.spec.make_function``) runs inside it as well.

    Args:
        d: SX scalar, nonzero.
    """
    with simplification_off():
        return 1 / d


def symmetric_product(A: ca.SX, B: ca.SX) -> ca.SX:
    """Aᵀ B for a product known to be symmetric (e.g. Yᵀ D⁻¹ Y, E Λ Eᵀ as E Pᵀ): the lower
    triangle computed, the upper one its mirror image.

    Entry (p, q) of ``ca.mtimes(A.T, B)`` sums A_kp B_kq and entry (q, p) sums A_kq B_kp,
    other products that CSE cannot merge, so the full product computes the off-diagonal
    part twice (and a later ½(X + Xᵀ) adds both). Here each entry is computed once and
    the result is exactly symmetric.

    Used where the symmetry is structural (the same factors on both sides). Not for a later
    task's J N_iᵀ M⁻¹ Jᵀ (opspace, TPFL), whose symmetry rests on the projectors' dynamic
    consistency and holds up to rounding: there ½(X + Xᵀ) stays. Put there, it changed
    Λ_i⁻¹ at rounding level and turned the one compatibility change of ``python -m
    symosc.reproduce basso`` into nine: TPFL's rank decision at that crossing is that
    sensitive (tests/reproduce/test_basso_reproduce.py).

    Args:
        A, B: k×m SX matrices with Aᵀ B symmetric.
    """
    m = A.shape[1]
    rows = [[None] * m for _ in range(m)]
    for p in range(m):
        for q in range(p + 1):
            rows[p][q] = rows[q][p] = ca.mtimes(A[:, p].T, B[:, q])
    return ca.SX(ca.blockcat(rows))


@dataclass(frozen=True, eq=False)
class TreeFactor:
    """M = Lᵀ D L with L unit lower triangular, nonzero only at (i, ancestor of i).

    Attributes:
        parent: parent DOF index of each DOF (-1 at a root).
        L: dict {(i, j): L_ij} for j an ancestor DOF of i.
        D: diagonal pivots (SX scalars), positive for SPD M.
        D_inv: their reciprocals 1/D_i, one division each, shared by every use.
    """

    parent: tuple[int, ...]
    L: dict
    D: tuple
    D_inv: tuple

    def ancestors(self, i: int):
        """Ancestor DOFs of DOF ``i``, nearest first."""
        return _ancestors(self.parent, i)

    def solve_lt(self, B: ca.SX) -> ca.SX:
        """Y = L⁻ᵀ B (B is n×c)."""
        Y = [B[i, :] for i in range(B.shape[0])]
        for i in range(len(Y) - 1, -1, -1):
            for j in self.ancestors(i):
                Y[j] = Y[j] - self.L[i, j] * Y[i]
        return ca.vertcat(*Y)

    def solve_l(self, B: ca.SX) -> ca.SX:
        """X = L⁻¹ B."""
        X = [B[i, :] for i in range(B.shape[0])]
        for i in range(len(X)):
            for j in self.ancestors(i):
                X[i] = X[i] - self.L[i, j] * X[j]
        return ca.vertcat(*X)

    def scale(self, Y: ca.SX) -> ca.SX:
        """D⁻¹ Y, as products with the stored reciprocals."""
        return ca.vertcat(*[Y[i, :] * self.D_inv[i] for i in range(Y.shape[0])])

    def solve(self, B: ca.SX) -> ca.SX:
        """M⁻¹ B = L⁻¹ D⁻¹ L⁻ᵀ B."""
        return self.solve_l(self.scale(self.solve_lt(B)))


def dof_parents(model) -> tuple[int, ...]:
    """Parent DOF of every velocity index of a Pinocchio model (-1 at a root).

    Within a multi-DOF joint each DOF's parent is the previous DOF; the first DOF of a
    joint has the last DOF of the parent joint as parent.
    """
    parent = [-1] * model.nv
    for j in range(1, model.njoints):
        first, count = model.idx_vs[j], model.nvs[j]
        up = model.parents[j]
        parent[first] = model.idx_vs[up] + model.nvs[up] - 1 if up > 0 else -1
        for k in range(1, count):
            parent[first + k] = first + k - 1
    return tuple(parent)


def tree_ldl(M: ca.SX, parent: tuple[int, ...]) -> TreeFactor:
    """Featherstone's LTDL of the joint-space inertia: M = Lᵀ D L, leaf-first, no fill-in.

    Each pivot H_kk is final when row k is reached (its descendants have larger indices),
    so its reciprocal is taken once and the row is scaled by products, not divisions.

    Args:
        M: symmetric positive definite n×n SX matrix with branch-induced sparsity.
        parent: parent DOF of each DOF (``dof_parents``), parent[i] < i.

    Returns:
        The :class:`TreeFactor`.
    """
    n = M.shape[0]
    H = {(i, j): M[i, j] for i in range(n) for j in range(n) if j == i or j in _ancestors(parent, i)}
    D_inv = [None] * n
    for k in range(n - 1, -1, -1):
        D_inv[k] = reciprocal(H[k, k])
        for i in _ancestors(parent, k):
            a = H[k, i] * D_inv[k]
            for j in (i, *_ancestors(parent, i)):
                H[i, j] = H[i, j] - a * H[k, j]
            H[k, i] = a
    L = {(i, j): H[i, j] for (i, j) in H if i != j}
    return TreeFactor(parent=tuple(parent), L=L, D=tuple(H[i, i] for i in range(n)), D_inv=tuple(D_inv))


def _ancestors(parent: tuple[int, ...], i: int):
    """Ancestor DOFs of DOF ``i`` (``parent`` as from :func:`dof_parents`), nearest first."""
    j = parent[i]
    while j >= 0:
        yield j
        j = parent[j]


@dataclass(frozen=True, eq=False)
class DenseFactor:
    """L D Lᵀ = A + diag(δ) of a small dense SPD matrix A, L unit lower triangular.

    Attributes:
        L: nested lists, L[i][j] for j < i.
        D_inv: reciprocals 1/D_i of the (damped) pivots D_i ≥ t_i, one division each.
        damped: SX flag, 1 if a pivot was damped (δ_i > 0: near a singularity), else 0.
    """

    L: list
    D_inv: list
    damped: ca.SX

    def solve(self, b: ca.SX) -> ca.SX:
        """A⁻¹ b by forward substitution, scaling and back substitution (b is m×1)."""
        m = len(self.D_inv)
        y = [b[i] for i in range(m)]
        for i in range(m):
            for k in range(i):
                y[i] = y[i] - self.L[i][k] * y[k]
        x = [y[i] * self.D_inv[i] for i in range(m)]
        for i in range(m - 1, -1, -1):
            for k in range(i + 1, m):
                x[i] = x[i] - self.L[k][i] * x[k]
        return ca.vertcat(*x)

    def inverse(self) -> ca.SX:
        """A⁻¹ = L⁻ᵀ D⁻¹ L⁻¹, symmetric."""
        m = len(self.D_inv)
        X = ca.SX.eye(m)  # X = L⁻¹, unit lower triangular
        for i in range(m):
            for j in range(i):
                X[i, j] = -sum((self.L[i][k] * X[k, j] for k in range(j, i)), ca.SX(0))
        inverse = ca.SX.zeros(m, m)
        for i in range(m):
            for j in range(i + 1):
                value = sum((X[k, i] * X[k, j] * self.D_inv[k] for k in range(i, m)), ca.SX(0))
                inverse[i, j] = value
                inverse[j, i] = value
        return inverse


def spd_ldl(A: ca.SX, thresholds) -> DenseFactor:
    """Square-root-free LDLᵀ of a small SPD matrix with smoothly damped small pivots.

    A pivot d_j below its threshold t_j > 0 is raised by a scheduled damping: the
    damped-least-squares schedule λ² = λ₀²(1 − (σ/ε)²)₊ (Nakamura & Hanafusa 1986;
    Chiaverini 1997; the standard references, not among symosc's papers) written for
    the pivot, which scales like σ², with λ₀² = ε = t_j:

        x_j = max(d_j, 0) / t_j,   d_j' = max(d_j, 0) + t_j · max(1 − x_j², 0).

    So d_j' = d_j for d_j ≥ t_j (the exact factor), d_j' ≥ t_j always, and d_j' is
    continuous in d_j (Λ stays bounded and continuous). Later rows use the damped pivots,
    so L D' Lᵀ = A + diag(δ) exactly with 0 ≤ δ_j ≤ t_j (δ_j > 0 only if d_j < t_j): Λ is
    the exact inverse of a slightly stiffened Λ⁻¹. Each pivot's reciprocal is taken once
    and the column below it is scaled by the product.

    Args:
        A: symmetric m×m SX matrix (only the lower triangle is read).
        thresholds: the m positive numbers t_j, in A's units.
    """
    m = A.shape[0]
    L = [[None] * m for _ in range(m)]
    D = [None] * m
    D_inv = [None] * m
    damped = ca.SX(0)
    for j in range(m):
        t = float(thresholds[j])
        d = A[j, j] - sum((L[j][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))
        damped = ca.fmax(damped, d < t)
        d = ca.fmax(d, 0)
        x = d * (1.0 / t)
        D[j] = d + t * ca.fmax(1 - x * x, 0)
        D_inv[j] = reciprocal(D[j])  # of the damped pivot
        for i in range(j + 1, m):
            s = A[i, j] - sum((L[i][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))
            L[i][j] = s * D_inv[j]
    return DenseFactor(L=L, D_inv=D_inv, damped=damped)
