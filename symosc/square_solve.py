"""Fixed-size, branch-free solves with a square SX matrix: x = A⁻¹ b and y = A⁻ᵀ c.

A square matrix built from kinematics has many structural zeros (SX entries that are the
constant 0: joints that do not move a frame, unit rows of joint tasks). :func:`square_factor`

1. permutes A by rows and columns into block lower-triangular form, Ã = A[rows, cols]
   (the Dulmage–Mendelsohn / Tarjan block-triangular form of its structure, CasADi
   ``Sparsity.btf``; Duff & Reid, "An implementation of Tarjan's algorithm for the block
   triangularization of a matrix", ACM TOMS 1978). The permutation is static (it depends
   on the structure, not on values), so every diagonal block stays dense and small;
2. factors each diagonal block X = Q R by unpivoted Householder QR (Golub & Van Loan,
   Matrix Computations, 4th ed., Alg. 5.2.1; reflections of :func:`symosc.pivoted_qr.
   householder`), backward stable for every nonsingular X, with no pivot choice to make;
3. solves by block forward substitution, x̃_b = R_b⁻¹ Q_bᵀ (b̃_b − Σ_{c<b} Ã_bc x̃_c), and
   the transpose by block back substitution, ỹ_b = Q_b R_b⁻ᵀ (c̃_b − Σ_{c>b} Ã_cbᵀ ỹ_c).

Every step is an SX expression: the generated C has no branch, loop bound or library call
that depends on the values, and the off-diagonal blocks keep their structural zeros.

**Near-singular A.** The diagonal blocks' |R_kk| bound the smallest singular value:
σ_min(A) ≤ σ_min(X_b) ≤ |R_kk| (an eigenvalue of the triangular R_b, and A⁻¹ contains X_b⁻¹
as a block), while |R_jj| ≤ ‖A‖₂. With r_max = max_j |R_jj| and s = t · r_max, a diagonal
entry with |R_kk| < s therefore proves cond₂(A) > 1/t; there, |R_kk| is raised to

    |R_kk|' = |R_kk| + max(s² − |R_kk|², 0) / s   (≥ s, continuous, = |R_kk| for |R_kk| ≥ s)

(sign kept; the damped-pivot schedule of :func:`symosc.linalg.spd_ldl` written for σ
rather than σ²) and ``singular`` is 1. The solves are then the exact solves of A + E with
E = Q diag(δ) on the flagged blocks (‖E‖ ≤ s): bounded, never NaN or ±inf. An exactly
singular A (some R_kk = 0) is always flagged; a well-conditioned A (cond₂(A) < 1/t) never
is, and then the solves are the unmodified QR solves.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from symosc.linalg import reciprocal
from symosc.pivoted_qr import householder, reflect

#: t: a diagonal |R_kk| below t · max_j |R_jj| is raised and flagged. Flagged implies
#: cond₂(A) > 1/t = 1e8, where a double-precision solve keeps at most ~8 digits; every A
#: with cond₂(A) < 1e8 is solved unmodified.
SINGULAR_TOLERANCE = 1e-8
#: Lower bound of s = t · max_j |R_jj| (so that s² and 1/s stay finite doubles for A = 0).
SMALLEST_FLOOR = 1e-150


@dataclass(frozen=True, eq=False)
class BlockQR:
    """X = Q R of one dense k×k SX block by unpivoted Householder QR.

    Attributes:
        reflections: (v_j, β_j) for j = 0..k−2, Q = H_0 H_1 … H_{k−2}, H_j acting on rows j..k−1.
        R: upper triangle, R[i][j] for j ≥ i (nested lists of SX scalars).
    """

    reflections: tuple
    R: tuple

    @property
    def diagonal(self) -> list:
        """R_kk, k = 0..k−1 (SX scalars)."""
        return [self.R[i][i] for i in range(len(self.R))]

    def solve(self, b: list, R_inv: tuple) -> list:
        """X⁻¹ b = R⁻¹ Qᵀ b (back substitution), with 1/R_kk taken from ``R_inv``."""
        return back_substitution(self.R, self.apply_qt(b), R_inv)

    def solve_transpose(self, c: list, R_inv: tuple) -> list:
        """X⁻ᵀ c = Q R⁻ᵀ c (forward substitution with Rᵀ), with 1/R_kk from ``R_inv``."""
        z = [None] * len(c)
        for i in range(len(c)):
            z[i] = (c[i] - _dot([self.R[k][i] for k in range(i)], z[:i])) * R_inv[i]
        return self.apply_q(z)

    def apply_qt(self, b: list) -> list:
        """Qᵀ b = H_{k−2} … H_0 b for b a list of k SX scalars."""
        return self._reflect(b, range(len(self.reflections)))

    def apply_q(self, b: list) -> list:
        """Q b = H_0 … H_{k−2} b for b a list of k SX scalars."""
        return self._reflect(b, reversed(range(len(self.reflections))))

    def _reflect(self, b: list, order) -> list:
        """The reflections H_j, j in ``order`` (each acting on entries j..k−1), applied to b."""
        b = list(b)
        for j in order:
            v, beta = self.reflections[j]
            y = reflect(v, beta, ca.vertcat(*b[j:]))
            b[j:] = [y[i] for i in range(y.numel())]
        return b


def block_qr(X: ca.SX) -> BlockQR:
    """Householder QR of the dense square SX block ``X`` (no pivoting, no branch).

    The last column needs no reflection: R_{k−1,k−1} is its remaining entry.
    """
    k = X.shape[0]
    columns = [X[:, j] for j in range(k)]
    reflections, R = [], [[None] * k for _ in range(k)]
    for j in range(k):
        x = columns[j][j:]
        if j == k - 1:
            R[j][j] = x[0]
            break
        alpha, v, beta = householder(x, ca.norm_2(x))
        reflections.append((v, beta))
        R[j][j] = alpha
        for c in range(j + 1, k):
            y = reflect(v, beta, columns[c][j:])
            R[j][c] = y[0]
            columns[c] = ca.vertcat(columns[c][:j], y)
    return BlockQR(reflections=tuple(reflections), R=tuple(tuple(row) for row in R))


@dataclass(frozen=True, eq=False)
class SquareFactor:
    """Block-triangular form and per-block QR of a square SX matrix A (:func:`square_factor`).

    Attributes:
        rows: row k of Ã is row ``rows[k]`` of A.
        cols: column l of Ã is column ``cols[l]`` of A.
        blocks: [start, stop) of each diagonal block of Ã, in order (Ã block lower triangular).
        A: Ã = A[rows, cols] (n×n SX).
        factors: the factor of each diagonal block (:class:`BlockQR` by default; any object
            with ``diagonal``, ``solve(b, R_inv)`` and ``solve_transpose(c, R_inv)``).
        R_inv: per block, the reciprocals of its (raised) diagonal R_kk', one division each.
        singular: 1 if some |R_kk| was raised (cond₂(A) > 1/t), else 0 (SX).
    """

    rows: tuple[int, ...]
    cols: tuple[int, ...]
    blocks: tuple[tuple[int, int], ...]
    A: ca.SX
    factors: tuple[BlockQR, ...]
    R_inv: tuple
    singular: ca.SX

    def solve(self, b: ca.SX) -> ca.SX:
        """x = A⁻¹ b (b n×1): block forward substitution with R⁻¹ Qᵀ per block."""
        b_t = [b[r] for r in self.rows]
        x_t = [None] * len(b_t)
        for (s, e), qr, R_inv in zip(self.blocks, self.factors, self.R_inv):
            rhs = [b_t[i] - _dot([self.A[i, j] for j in range(s)], x_t[:s]) for i in range(s, e)]
            x_t[s:e] = qr.solve(rhs, R_inv)
        x = [None] * len(x_t)
        for l, c in enumerate(self.cols):
            x[c] = x_t[l]
        return ca.vertcat(*x)

    def solve_transpose(self, c: ca.SX) -> ca.SX:
        """y = A⁻ᵀ c (c n×1): block back substitution with Q R⁻ᵀ per block."""
        n = len(self.rows)
        c_t = [c[k] for k in self.cols]
        y_t = [None] * n
        for (s, e), qr, R_inv in reversed(list(zip(self.blocks, self.factors, self.R_inv))):
            rhs = [c_t[j] - _dot([self.A[i, j] for i in range(e, n)], y_t[e:]) for j in range(s, e)]
            y_t[s:e] = qr.solve_transpose(rhs, R_inv)
        y = [None] * n
        for k, r in enumerate(self.rows):
            y[r] = y_t[k]
        return ca.vertcat(*y)


def back_substitution(U: tuple, z: list, U_inv: tuple) -> list:
    """U⁻¹ z for an upper-triangular U (rows of SX scalars, U[i][j] for j ≥ i), with 1/U_ii
    taken from ``U_inv`` (the factors' shared last step)."""
    z = list(z)
    for i in range(len(z) - 1, -1, -1):
        z[i] = (z[i] - _dot(U[i][i + 1:], z[i + 1:])) * U_inv[i]
    return z


def _dot(a: list, b: list) -> ca.SX:
    """Σ a_i b_i of SX scalars, skipping structural zeros of ``a``."""
    total = ca.SX(0)
    for x, y in zip(a, b):
        if not x.is_zero():
            total = total + x * y
    return total


def structure(A: ca.SX) -> ca.Sparsity:
    """The structural nonzeros of A: entries that are not the SX constant 0."""
    n, m = A.shape
    entries = [(i, j) for j in range(m) for i in range(n) if not A[i, j].is_zero()]
    return ca.Sparsity.triplet(n, m, [i for i, _ in entries], [j for _, j in entries])


def block_triangular(A: ca.SX) -> tuple[list[int], list[int], list[tuple[int, int]]]:
    """Static row and column permutations putting A into block lower-triangular form.

    Returns:
        ``(rows, cols, blocks)`` as in :class:`SquareFactor`.

    Raises:
        ValueError: A is structurally singular (no permutation with a zero-free diagonal).
    """
    sp = structure(A)
    if ca.sprank(sp) < A.shape[0]:
        raise ValueError(f"square_factor: the {A.shape[0]}×{A.shape[1]} matrix is structurally singular "
                         f"(structural rank {ca.sprank(sp)})")
    _, rows, cols, row_blocks, col_blocks, _, _ = sp.btf()
    blocks = list(zip(row_blocks[:-1], row_blocks[1:]))
    if list(row_blocks) != list(col_blocks):
        raise RuntimeError("square_factor: row and column blocks differ (casadi btf changed form)")
    pattern = np.array(ca.DM(sp, 1).full())[np.ix_(rows, cols)] != 0
    upper = any(pattern[s:e, e:].any() for s, e in blocks)
    if upper:  # CasADi returns either orientation: reverse both orders to get a lower one
        n = A.shape[0]
        rows, cols = rows[::-1], cols[::-1]
        blocks = [(n - e, n - s) for s, e in reversed(blocks)]
        pattern = pattern[::-1, ::-1]
        if any(pattern[s:e, e:].any() for s, e in blocks):
            raise RuntimeError("square_factor: casadi btf gave no block-triangular form")
    return list(rows), list(cols), blocks


def raised_reciprocals(diagonals: list, tolerance: float) -> tuple[tuple, ca.SX]:
    """1/R_kk' of every block's diagonal, |R_kk| raised below s = t · max_j |R_jj| (module
    docstring), and the flag (1 if some |R_kk| < s).

    Args:
        diagonals: per block the list of its diagonal entries R_kk (SX scalars).
        tolerance: t.
    """
    r_max = ca.SX(0)
    for R_kk in (R_kk for block in diagonals for R_kk in block):
        r_max = ca.fmax(r_max, ca.fabs(R_kk))
    s = ca.fmax(tolerance * r_max, SMALLEST_FLOOR)
    s_inv = reciprocal(s)
    singular, R_inv = ca.SX(0), []
    for block in diagonals:
        inverses = []
        for R_kk in block:
            r = ca.fabs(R_kk)
            singular = ca.fmax(singular, r < s)
            raised = r + ca.fmax(s * s - r * r, 0) * s_inv
            inverses.append(reciprocal(ca.if_else(R_kk >= 0, raised, -raised)))
        R_inv.append(tuple(inverses))
    return tuple(R_inv), singular


def square_factor(A: ca.SX, tolerance: float = SINGULAR_TOLERANCE, block_factor=None) -> SquareFactor:
    """Factor the square SX matrix ``A`` for :meth:`SquareFactor.solve` and ``solve_transpose``.

    Args:
        A: n×n SX matrix, structurally nonsingular.
        tolerance: t of the module docstring (relative to max_j |R_jj|).
        block_factor: the factorisation of a dense diagonal block, SX → factor
            (:attr:`SquareFactor.factors`); default :func:`block_qr`.

    Returns:
        The :class:`SquareFactor`; its ``singular`` is the near-singularity flag.

    Raises:
        ValueError: A is structurally singular.
    """
    rows, cols, blocks = block_triangular(A)
    A_t = A[rows, cols]
    factors = tuple((block_factor or block_qr)(A_t[s:e, s:e]) for s, e in blocks)
    R_inv, singular = raised_reciprocals([factor.diagonal for factor in factors], tolerance)
    return SquareFactor(rows=tuple(rows), cols=tuple(cols), blocks=tuple(blocks), A=A_t,
                        factors=factors, R_inv=R_inv, singular=singular)
