"""Candidate factorisations of the square stacked J (Wu eq. 3) for the generated ``osf``
torque (Wu eq. 8: J y = ẍ_ref − J̇ q̇, F_ext = J⁻ᵀ τ_ext, eq. 4): their cost and accuracy.

Candidates, all fixed-size CasADi SX with no branch:

- ``btf + householder``: :func:`symosc.square_solve.square_factor` (static block-triangular
  permutation, unpivoted Householder QR per diagonal block) — what ``osf`` uses;
- ``btf + partial-pivot LU``: the same blocks, Doolittle LU with partial pivoting by
  ``if_else`` row selects (Golub & Van Loan, Alg. 3.4.1);
- ``btf + static LU``: the same blocks, LU in the static order (no pivoting: unstable where a
  leading pivot of a block is small);
- ``dense householder``: one Householder QR of the whole 17×17 J (no permutation);
- ``casadi solve``: ``casadi.solve(J, b)`` on SX (CasADi's own symbolic QR).

The former ``osf`` (the Sentis–Khatib route, M J⁻¹ = J̄ᵀ Λ B, F_ext = Bᵀ J̄⁻ᵀ τ_ext) had
34562 instructions.

Cost: ``n_instructions`` of g1_upper's ``osf`` tau function (CSE) with each candidate in place
of ``square_factor``. Accuracy: the relative error of y = J⁻¹ r and F = J⁻ᵀ τ against a
50-digit mpmath solve, on seeded states of the joint-limit box and on states approaching
the waist-roll singularity (roll → π/2, cond(J) up to ~1e6), next to numpy's
``np.linalg.solve`` (LAPACK getrf/getrs) on the same J; and the states each flags (status
bit 1), with their cond(J), on states closer to the singularity (cond up to ~1e14); and the
worst error / cond(J) of y over 3000 states uniform in the joint-limit box (against numpy,
cond(J) < 1e6), where a static pivot order meets its small pivots.

Not a test: prints tables. Run: ``python benchmarks/square_solve_candidates.py`` (~2 min).
"""

from __future__ import annotations

from dataclasses import dataclass
from unittest import mock

import casadi as ca
import mpmath
import numpy as np

import symosc.controllers  # noqa: F401  (import order: controllers before hierarchy)
from symosc.controllers import wu
from symosc.controllers.spec import make_function
from symosc.hierarchy import hierarchy, numeric_stacked_jacobian
from symosc.opspace import opspace, task_scales
from symosc.robot import load_robot, robots_dir
from symosc.square_solve import (
    SINGULAR_TOLERANCE, SquareFactor, back_substitution, block_qr, raised_reciprocals, square_factor,
)
from symosc.symbolic import symbolic_model


@dataclass(frozen=True, eq=False)
class BlockLU:
    """P X = L U of a dense block; ``steps[j]`` selects the pivot row (index as SX) at step j."""

    L: tuple
    U: tuple
    steps: tuple

    @property
    def diagonal(self) -> list:
        return [self.U[i][i] for i in range(len(self.U))]

    def solve(self, b: list, U_inv: tuple) -> list:
        b = list(b)
        for j, index in enumerate(self.steps):
            b = _swap(b, j, index)
        for i in range(len(b)):
            b[i] = b[i] - sum((self.L[i][k] * b[k] for k in range(i)), ca.SX(0))
        return back_substitution(self.U, b, U_inv)

    def solve_transpose(self, c: list, U_inv: tuple) -> list:
        n = len(c)
        z = [None] * n
        for i in range(n):
            z[i] = (c[i] - sum((self.U[k][i] * z[k] for k in range(i)), ca.SX(0))) * U_inv[i]
        for i in range(n - 1, -1, -1):
            z[i] = z[i] - sum((self.L[k][i] * z[k] for k in range(i + 1, n)), ca.SX(0))
        for j in range(len(self.steps) - 1, -1, -1):
            z = _swap(z, j, self.steps[j])
        return z


def _swap(values: list, j: int, index) -> list:
    """Swap entry j with entry ``index`` (SX, ≥ j) by selects; a Python int index swaps directly."""
    values = list(values)
    if isinstance(index, int):
        values[j], values[index] = values[index], values[j]
        return values
    chosen = values[j]
    for i in range(j + 1, len(values)):
        here = index == i
        chosen = ca.if_else(here, values[i], chosen)
        values[i] = ca.if_else(here, values[j], values[i])
    values[j] = chosen
    return values


def block_lu(X: ca.SX, pivoting: bool) -> BlockLU:
    """Doolittle LU of X, partial pivoting by ``if_else`` selects when ``pivoting``."""
    k = X.shape[0]
    rows = [[X[i, j] for j in range(k)] for i in range(k)]
    L = [[ca.SX(0)] * k for _ in range(k)]
    steps = []
    for j in range(k):
        index = j
        if pivoting and j < k - 1:
            best, index = ca.fabs(rows[j][j]), ca.SX(j)
            for i in range(j + 1, k):
                larger = ca.fabs(rows[i][j]) > best
                best = ca.if_else(larger, ca.fabs(rows[i][j]), best)
                index = ca.if_else(larger, i, index)
            columns = list(zip(*rows))
            rows = [list(r) for r in zip(*[_swap(list(c), j, index) for c in columns])]
            L = [list(r) for r in zip(*[_swap(list(c), j, index) for c in zip(*L)])]
        steps.append(index)
        inverse = 1 / rows[j][j]
        for i in range(j + 1, k):
            factor = rows[i][j] * inverse
            L[i][j] = factor
            rows[i] = [rows[i][c] - factor * rows[j][c] if c > j else (ca.SX(0) if c == j else rows[i][c])
                       for c in range(k)]
    return BlockLU(L=tuple(map(tuple, L)), U=tuple(map(tuple, rows)), steps=tuple(steps))


@dataclass(frozen=True, eq=False)
class CasadiSolve:
    """``casadi.solve`` on SX (no singularity flag)."""

    A: ca.SX
    singular: ca.SX = ca.SX(0)

    def solve(self, b):
        return ca.solve(self.A, b)

    def solve_transpose(self, c):
        return ca.solve(self.A.T, c)


def dense_householder(A: ca.SX, tolerance: float = SINGULAR_TOLERANCE):
    """One Householder QR of the whole matrix (identity permutation)."""
    n = A.shape[0]
    factor = block_qr(A)
    R_inv, singular = raised_reciprocals([factor.diagonal], tolerance)
    return SquareFactor(rows=tuple(range(n)), cols=tuple(range(n)), blocks=((0, n),), A=A,
                        factors=(factor,), R_inv=R_inv, singular=singular)


CANDIDATES = {
    "btf + householder": square_factor,
    "btf + partial-pivot LU": lambda A: square_factor(A, block_factor=lambda X: block_lu(X, True)),
    "btf + static LU": lambda A: square_factor(A, block_factor=lambda X: block_lu(X, False)),
    "dense householder": dense_householder,
    "casadi solve": CasadiSolve,
}


def osf_instructions(sym, ops, candidate) -> int:
    with mock.patch.object(wu, "square_factor", candidate):
        draft = wu.wu_tau_draft("g1_upper_osf", "osf", sym, ops)
    return make_function(draft.name, draft.role, draft.inputs, draft.outputs).function.n_instructions()


def exact_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    with mpmath.workdps(50):
        return np.array(mpmath.lu_solve(mpmath.matrix(A.tolist()), mpmath.matrix(b.tolist())).tolist(),
                        dtype=float).ravel()


def states(robot, rng, closest: float):
    """30 seeded joint-limit-box states and 30 near q_rest with the waist roll at
    π/2 − 10^-U(1, closest) rad (σ_min(J) shrinks like the square of that distance)."""
    model = robot.model
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    out = [low + (high - low) * rng.uniform(0.05, 0.95, model.nq) for _ in range(30)]
    for _ in range(30):
        q = np.asarray(robot.q_rest) + rng.uniform(-0.2, 0.2, model.nq)
        q[1] = np.pi / 2 - 10.0 ** -rng.uniform(1, closest)
        out.append(q)
    return out


def table(robot, sym, J, counts, closest: float, seed: int):
    """Print each candidate's errors against mpmath on :func:`states` (``closest``): the largest
    relative error of y and F, the largest error / cond(J) (all states, unflagged states), and
    the states flagged singular with the smallest cond(J) among them."""
    n = robot.nv
    rng = np.random.default_rng(seed)
    qs = states(robot, rng, closest)
    rhs = [(rng.standard_normal(n), 10 * rng.standard_normal(n)) for _ in qs]
    exact = []
    for q, (r, tau) in zip(qs, rhs):
        Jn = numeric_stacked_jacobian(robot, q)
        exact.append((exact_solve(Jn, r), exact_solve(Jn.T, tau), np.linalg.cond(Jn), Jn))
    conditions = [e[2] for e in exact]
    print(f"\n{len(qs)} states, cond(J) {min(conditions):.3g}-{max(conditions):.3g}")
    print(f"{'candidate':24s} {'instructions':>12s} {'max err y':>10s} {'max err F':>10s} "
          f"{'max err/cond':>12s} {'unflagged':>10s} {'flagged':>7s} {'min cond flagged':>16s}")
    b, c = ca.SX.sym("b", n), ca.SX.sym("c", n)
    rows = {"numpy solve": [(np.linalg.solve(e[3], r), np.linalg.solve(e[3].T, tau), [0.0])
                            for e, (r, tau) in zip(exact, rhs)]}
    for name, candidate in CANDIDATES.items():
        factor = candidate(J)
        f = ca.Function("f", [sym.q, b, c], [factor.solve(b), factor.solve_transpose(c), factor.singular])
        rows[name] = [tuple(np.array(v).ravel() for v in f(q, r, tau)) for q, (r, tau) in zip(qs, rhs)]
    for name, results in rows.items():
        err_y = [np.linalg.norm(y - e[0]) / np.linalg.norm(e[0]) for (y, _, _), e in zip(results, exact)]
        err_f = [np.linalg.norm(F - e[1]) / np.linalg.norm(e[1]) for (_, F, _), e in zip(results, exact)]
        scaled = [max(a, b_) / e[2] for a, b_, e in zip(err_y, err_f, exact)]
        unflagged = max(x for x, (_, _, s) in zip(scaled, results) if not s[0])
        flagged = [e[2] for (_, _, s), e in zip(results, exact) if s[0]]
        count = f"{counts[name]:12d}" if name in counts else f"{'':12s}"
        print(f"{name:24s} {count} {max(err_y):10.2e} {max(err_f):10.2e} {max(scaled):12.2e} {unflagged:10.2e} "
              f"{len(flagged):7d} "
              f"{(min(flagged) if flagged else float('nan')):16.3g}")


def box_sweep(robot, sym, J, count: int = 3000, seed: int = 1):
    """Print the worst relative error of y = J⁻¹ r over cond(J) on ``count`` box states."""
    model = robot.model
    low, high = model.lowerPositionLimit, model.upperPositionLimit
    b = ca.SX.sym("b", robot.nv)
    functions = {name: ca.Function("f", [sym.q, b], [candidate(J).solve(b)]) for name, candidate in CANDIDATES.items()}
    rng = np.random.default_rng(seed)
    worst = {name: (0.0, 0.0) for name in functions}
    for _ in range(count):
        q = low + (high - low) * rng.uniform(0, 1, model.nq)
        Jn = numeric_stacked_jacobian(robot, q)
        condition = np.linalg.cond(Jn)
        if condition > 1e6:
            continue
        r = rng.standard_normal(robot.nv)
        x = np.linalg.solve(Jn, r)
        for name, f in functions.items():
            error = np.linalg.norm(np.array(f(q, r)).ravel() - x) / np.linalg.norm(x) / condition
            worst[name] = max(worst[name], (error, condition))
    print(f"\n{count} joint-limit-box states (cond(J) < 1e6), against numpy solve")
    print(f"{'candidate':24s} {'max err/cond':>12s} {'at cond':>10s}")
    for name, (error, condition) in worst.items():
        print(f"{name:24s} {error:12.2e} {condition:10.3g}")


def main():
    robot = load_robot("g1_upper", config=robots_dir() / "g1_upper" / "hierarchy.toml")
    sym = symbolic_model(robot)
    ops = opspace(sym, scales=task_scales(robot))
    J = hierarchy(ops).J
    counts = {name: osf_instructions(sym, ops, candidate) for name, candidate in CANDIDATES.items()}
    print("g1_upper osf tau; errors: relative 2-norm against a 50-digit mpmath solve")
    table(robot, sym, J, counts, closest=3.0, seed=3)
    table(robot, sym, J, counts, closest=7.0, seed=4)
    box_sweep(robot, sym, J)


if __name__ == "__main__":
    main()
