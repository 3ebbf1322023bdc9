"""The branch-free square solve (symosc.square_solve) against numpy's LAPACK solve.

Oracles: np.linalg.solve (LU with partial pivoting) on seeded matrices, dense and with the
structural zeros of g1_upper's stacked hierarchy Jacobian (a random row/column permutation
of unit rows, a 3×3 torso block, two 6×6 hand blocks coupled through the waist), well
and ill conditioned (cond₂ up to 1e7, by an SVD with prescribed singular values); the
residual ‖A x − b‖ / (‖A‖ ‖x‖) of a backward-stable solve; np.linalg.cond for the
singularity flag; the osf controller's status at an exactly singular configuration.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from symosc.square_solve import SINGULAR_TOLERANCE, square_factor

#: Rows (columns touched) of the g1_upper hierarchy J (robots/g1_upper/hierarchy.toml):
#: 6 left-hand rows on waist + left arm, 6 right-hand rows on waist + right arm, 3 torso
#: rows on the waist, 2 unit rows (shoulder rolls 4, 11).
WAIST, LEFT, RIGHT = [0, 1, 2], list(range(3, 10)), list(range(10, 17))
HIERARCHY_ROWS = [WAIST + LEFT] * 6 + [WAIST + RIGHT] * 6 + [WAIST] * 3 + ["unit 4", "unit 11"]


def hierarchy_pattern(rng):
    """A 17×17 SX matrix with the structure of :data:`HIERARCHY_ROWS`, rows and columns
    shuffled: a symbol per structural nonzero, constant 1 on unit rows, constant 0 elsewhere.

    Returns:
        ``(A, symbols, positions, ones)``: the matrix, its symbols (stacked), the (i, j) of
        each symbol and of each unit entry.
    """
    n = 17
    rows, cols = rng.permutation(n), rng.permutation(n)
    A = ca.SX.zeros(n, n)
    symbols, positions, ones = [], [], []
    for r, touched in enumerate(HIERARCHY_ROWS):
        if isinstance(touched, str):
            ones.append((rows[r], cols[int(touched.split()[1])]))
            A[ones[-1]] = 1
            continue
        for c in touched:
            symbols.append(ca.SX.sym(f"a_{r}_{c}"))
            positions.append((rows[r], cols[c]))
            A[positions[-1]] = symbols[-1]
    return A, ca.vertcat(*symbols), positions, ones


def solver(A: ca.SX, parameters: ca.SX):
    """ca.Function (parameters, b, c) → (A⁻¹ b, A⁻ᵀ c, singular) of :func:`square_factor`."""
    n = A.shape[0]
    b, c = ca.SX.sym("b", n), ca.SX.sym("c", n)
    factor = square_factor(A)
    return ca.Function("solve", [parameters, b, c], [factor.solve(b), factor.solve_transpose(c), factor.singular],
                       {"cse": True}), factor


def with_condition(rng, n, condition):
    """U diag(σ) Vᵀ with σ log-spaced from 1 down to 1/condition (random orthogonal U, V)."""
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return U @ np.diag(np.logspace(0, -np.log10(condition), n)) @ V.T


def check(function, parameters, A, rng):
    """Both solves against numpy: residual 1e-15-scale, forward error within cond · 1e-14."""
    n = A.shape[0]
    b, c = rng.standard_normal(n), rng.standard_normal(n)
    x, y, singular = (np.array(v).ravel() for v in function(parameters, b, c))
    condition = np.linalg.cond(A)
    for M, rhs, got in ((A, b, x), (A.T, c, y)):
        expected = np.linalg.solve(M, rhs)
        assert np.linalg.norm(M @ got - rhs) <= 1e-14 * np.linalg.norm(M, 2) * np.linalg.norm(got)
        assert np.linalg.norm(got - expected) <= 1e-14 * condition * np.linalg.norm(expected)
    return singular[0], condition


@pytest.mark.parametrize("n", [1, 2, 6, 17])
def test_dense_matrices_match_numpy(n):
    """Dense symbolic n×n (one block): random and cond 1e3 / 1e7 matrices, none flagged."""
    rng = np.random.default_rng(n)
    A = ca.SX.sym("A", n, n)
    function, factor = solver(A, ca.vec(A))
    assert factor.blocks == ((0, n),)
    for k in range(12):
        An = rng.standard_normal((n, n)) if k < 4 or n == 1 else with_condition(rng, n, 10.0 ** (3 + 4 * (k % 2)))
        singular, _ = check(function, An.ravel(order="F"), An, rng)
        assert singular == 0


def test_structured_matrix_matches_numpy_and_uses_its_blocks():
    """The hierarchy structure, shuffled: blocks 1, 1, 3, 6, 6 found; random values, half of
    them with one hand block's σ_min shrunk by 1e3-1e6, match numpy; the solve takes fewer
    than half the instructions of the dense 17×17 one."""
    rng = np.random.default_rng(5)
    A, symbols, positions, ones = hierarchy_pattern(rng)
    function, factor = solver(A, symbols)
    assert sorted(e - s for s, e in factor.blocks) == [1, 1, 3, 6, 6]
    start, stop = next(block for block in factor.blocks if block[1] - block[0] == 6)  # a hand block
    hand_rows, hand_cols = list(factor.rows[start:stop]), list(factor.cols[start:stop])
    conditions = []
    for k in range(20):
        An = np.zeros((17, 17))
        An[tuple(np.array(positions).T)] = rng.standard_normal(len(positions))
        An[tuple(np.array(ones).T)] = 1.0
        if k % 2:
            U, s, Vt = np.linalg.svd(An[np.ix_(hand_rows, hand_cols)])
            s[-1] = s[0] * 10.0 ** -rng.uniform(3, 6)
            An[np.ix_(hand_rows, hand_cols)] = U @ np.diag(s) @ Vt
        singular, condition = check(function, An[tuple(np.array(positions).T)], An, rng)
        assert singular == 0
        conditions.append(condition)
    assert max(conditions) > 1e5
    dense = ca.SX.sym("D", 17, 17)
    dense_function, _ = solver(dense, ca.vec(dense))
    print("instructions: structured", function.n_instructions(), "dense", dense_function.n_instructions())
    assert function.n_instructions() < 0.5 * dense_function.n_instructions()


def test_singular_flag_follows_the_condition_number():
    """Flagged ⟹ cond₂(A) > 1/t and cond₂(A) < 1/t ⟹ not flagged, on 6×6 matrices with cond
    1e2-1e14; matrices of cond ≥ 1e12 are flagged; every output stays finite."""
    rng = np.random.default_rng(7)
    A = ca.SX.sym("A", 6, 6)
    function, _ = solver(A, ca.vec(A))
    flagged = {}
    for exponent in np.linspace(2, 14, 25):
        for _ in range(4):
            An = with_condition(rng, 6, 10.0 ** exponent)
            x, y, singular = (np.array(v).ravel() for v in function(An.ravel(order="F"), np.ones(6), np.ones(6)))
            condition = np.linalg.cond(An)
            assert np.all(np.isfinite(x)) and np.all(np.isfinite(y))
            if singular[0]:
                assert condition > 1 / SINGULAR_TOLERANCE
            if condition < 1 / SINGULAR_TOLERANCE:
                assert singular[0] == 0
            flagged[exponent] = flagged.get(exponent, True) and bool(singular[0])
    assert all(flagged[e] for e in flagged if e >= 12)


@pytest.mark.parametrize("case", ["repeated column", "zero", "singular hand block"])
def test_singular_matrix_is_flagged_with_finite_solves(case):
    """Exactly singular matrices: ``singular`` = 1 and finite solves (never NaN/inf), and
    the raised solve still solves the consistent part: for b in the range of A, A x = b
    to 1e-6 relative (the raise perturbs A by ≤ t max |R_jj| in the flagged direction)."""
    rng = np.random.default_rng(11)
    if case == "singular hand block":
        A, symbols, positions, ones = hierarchy_pattern(rng)
        An = np.zeros((17, 17))
        An[tuple(np.array(positions).T)] = rng.standard_normal(len(positions))
        An[tuple(np.array(ones).T)] = 1.0
        factor = square_factor(A)
        start, stop = next(block for block in factor.blocks if block[1] - block[0] == 6)
        hand_rows, hand_cols = list(factor.rows[start:stop]), list(factor.cols[start:stop])
        An[hand_rows, hand_cols[-1]] = An[hand_rows, hand_cols[0]]  # two equal columns in the block
        values = An[tuple(np.array(positions).T)]
    else:
        A = ca.SX.sym("A", 6, 6)
        symbols = ca.vec(A)
        An = rng.standard_normal((6, 6)) if case != "zero" else np.zeros((6, 6))
        if case == "repeated column":
            An[:, 4] = An[:, 1]
        values = An.ravel(order="F")
    function, _ = solver(A, symbols)
    n = An.shape[0]
    b = An @ rng.standard_normal(n)  # consistent right-hand side
    x, y, singular = (np.array(v).ravel() for v in function(values, b, rng.standard_normal(n)))
    assert singular[0] == 1
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(y))
    if case != "zero":
        assert np.linalg.norm(An @ x - b) <= 1e-6 * np.linalg.norm(b)


def test_structurally_singular_matrix_is_refused():
    """A structurally zero column cannot be factored: ValueError naming the structural rank."""
    A = ca.SX.sym("A", 3, 3)
    A[:, 1] = 0
    with pytest.raises(ValueError, match="structural rank 2"):
        square_factor(A)


@pytest.fixture(scope="module")
def osf_tau():
    """g1_upper's ``osf`` tau (Wu eqs. 8-9) as a CasADi function (not compiled) and its robot."""
    from symosc.controllers.spec import make_function
    from symosc.controllers.wu import wu_tau_draft
    from symosc.opspace import opspace, task_scales
    from symosc.symbolic import symbolic_model
    from wu_oracle import g1_hierarchy

    robot = g1_hierarchy()
    sym = symbolic_model(robot)
    draft = wu_tau_draft("g1_upper_osf", "osf", sym, opspace(sym, scales=task_scales(robot)))
    return make_function(draft.name, draft.role, draft.inputs, draft.outputs, draft.defaults), robot


def test_osf_flags_the_singular_stacked_jacobian(osf_tau):
    """At the waist-roll singularity (roll = π/2: the torso rows of J lose rank, σ_min(J) ~ 1e-17)
    osf's status is bit 1 and τ is finite; approaching it (roll π/2 − 0.1 … 0.005 rad: cond(J)
    2.5e3-9.6e6) status is 0 and τ is the numpy law (explicit solves, tests/wu_oracle.py) to
    1e-15 · cond(J) relative (measured 3.5e-15 … 3.2e-10, numpy's own cond · ε error)."""
    from symosc.hierarchy import numeric_stacked_jacobian
    from wu_oracle import law_inputs, numpy_law, relative

    function, robot = osf_tau
    rng = np.random.default_rng(17)
    for distance in [0.0, 0.1, 0.05, 0.02, 0.01, 0.005]:
        q = np.asarray(robot.q_rest) + rng.uniform(-0.1, 0.1, robot.nv)
        q[1] = np.pi / 2 - distance
        v, tau_ext = rng.standard_normal(robot.nv), 10 * rng.standard_normal(robot.nv)
        inputs = law_inputs(robot, "osf", q, rng) | {"tau_ext": tau_ext}
        defaults = {p.name: np.reshape(p.default, p.shape, order="F") for p in function.inputs if p.default}
        out = function.function.call(defaults | {k: x for k, x in inputs.items() if k in function.function.name_in()}
                                     | {"q": q, "dq": v})
        tau, status = np.array(out["tau"]).ravel(), float(out["status"])
        condition = np.linalg.cond(numeric_stacked_jacobian(robot, q))
        print(distance, f"cond {condition:.3g}", "status", status)
        assert np.all(np.isfinite(tau))
        if distance == 0.0:
            assert condition > 1e15 and status == 1
            continue
        assert 1e3 < condition < 1e7 and status == 0
        error = relative(tau, numpy_law(robot, "osf", q, v, inputs)[0])
        print(f"  relative error {error:.2e}")
        assert error < 1e-15 * condition
