"""Tree-sparse LDLᵀ of M and the damped dense SPD inverse against numpy."""

import casadi as ca
import numpy as np
import pinocchio as pin

from conftest import random_state
from symosc.controllers.spec import make_function
from symosc.linalg import dof_parents, spd_ldl, symmetric_product, tree_ldl
from symosc.robot import load_robot
from symosc.symbolic import symbolic_model


def test_tree_ldl_solves_branched_inertia():
    """g1_upper (waist + two arms): M⁻¹B and the factors agree with numpy; L has no fill-in."""
    robot = load_robot("g1_upper")
    sym = symbolic_model(robot)
    parents = dof_parents(robot.model)
    factor = tree_ldl(sym.M, parents)
    B = ca.SX.sym("B", robot.nv, 3)
    f = ca.Function("s", [sym.q, B], [factor.solve(B), ca.vertcat(*factor.D)])
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, _ = random_state(robot.model, rng)
        b = rng.standard_normal((robot.nv, 3))
        M = pin.crba(robot.model, robot.model.createData(), q)
        M = np.triu(M) + np.triu(M, 1).T
        x, d = (np.array(v) for v in f(q, b))
        assert np.abs(M @ x - b).max() < 1e-10 * np.abs(b).max() * np.linalg.cond(M) ** 0.5
        assert np.all(d > 0)
    # Branches: the right-arm DOFs never couple to left-arm DOFs in L.
    left = set(range(3, 10))
    assert not any(i in left and j in left for (i, j) in factor.L if i >= 10)
    assert all(j in _ancestors(parents, i) for (i, j) in factor.L)


def _ancestors(parents, i):
    out = []
    while parents[i] >= 0:
        i = parents[i]
        out.append(i)
    return out


def test_spd_ldl_exact_above_thresholds_damped_below():
    """Pivots ≥ t: the exact inverse, flag 0. A rank-2 4×4: flag 1 and the returned Λ is
    the inverse of A + diag(δ) with 0 ≤ δ_j ≤ t_j, its pivots ≥ t_j (the damping's bound)."""
    A = ca.SX.sym("A", 4, 4)
    thresholds = (1e-3, 2e-3, 5e-4, 1e-3)
    factor = spd_ldl(A, thresholds)
    f = ca.Function("inv", [A], [factor.inverse(), factor.damped])
    rng = np.random.default_rng(8)
    X = rng.standard_normal((4, 4))
    spd = X @ X.T + 0.1 * np.eye(4)
    assert np.min(_pivots(spd) / thresholds) > 10  # nothing to damp
    out, flag = (np.array(v) for v in f(spd))
    assert np.abs(out - np.linalg.inv(spd)).max() < 1e-10 * np.abs(np.linalg.inv(spd)).max()
    assert flag == 0
    singular = np.outer(X[0], X[0]) + np.outer(X[1], X[1])  # rank 2
    out, flag = (np.array(v) for v in f(singular))
    assert flag == 1 and np.all(np.isfinite(out))
    stiffened = np.linalg.inv(out)
    delta = stiffened - singular
    assert np.abs(delta - np.diag(np.diag(delta))).max() < 1e-9 * np.abs(singular).max()
    assert np.all(np.diag(delta) >= -1e-9) and np.all(np.diag(delta) <= np.array(thresholds) * (1 + 1e-6))
    assert np.all(_pivots(stiffened) >= np.array(thresholds) * (1 - 1e-6))


def test_spd_ldl_damping_is_continuous_and_bounded():
    """1×1: d' = d + t(1 − (d/t)²)₊ against numpy on a grid through d = t; d' ≥ t; flag iff d < t."""
    a = ca.SX.sym("a", 1, 1)
    t = 0.25
    factor = spd_ldl(a, (t,))
    f = ca.Function("d", [a], [factor.inverse(), factor.damped])
    grid = np.linspace(0.0, 2 * t, 2001)
    expected = grid + t * np.maximum(1 - (grid / t) ** 2, 0)
    values = np.array([1 / float(f(d)[0]) for d in grid])
    flags = np.array([float(f(d)[1]) for d in grid])
    assert np.abs(values - expected).max() < 1e-14
    assert values.min() >= t * (1 - 1e-15)
    assert np.abs(np.diff(values)).max() < 3 * (grid[1] - grid[0])  # no jump at d = t
    assert np.array_equal(flags == 1, grid < t)


def _pivots(A):
    """Pivots of the unpivoted LDLᵀ of A (numpy)."""
    m = len(A)
    return np.array([np.linalg.det(A[:j + 1, :j + 1]) / (np.linalg.det(A[:j, :j]) if j else 1.0) for j in range(m)])


def _divisions(function: ca.Function) -> int:
    ops = [function.instruction_id(k) for k in range(function.n_instructions())]
    return ops.count(ca.OP_DIV) + ops.count(ca.OP_INV)


def test_one_division_per_pivot_through_generated_function_cse():
    """Pivots are inverted once and multiplied by, also after make_function's CSE pass."""
    n, m = 5, 4
    parents = (-1, 0, 1, 1, 3)  # a branch at DOF 1
    M, B = ca.SX.sym("M", n, n), ca.SX.sym("B", n, 3)
    A, b = ca.SX.sym("A", m, m), ca.SX.sym("b", m)
    tree, dense = tree_ldl(M, parents), spd_ldl(A, (1e-9,) * m)
    spec = make_function("f", "test", [("M", M, ""), ("B", B, ""), ("A", A, ""), ("b", b, "")],
                         [("x", tree.solve(B), ""), ("y", dense.solve(b), ""), ("Ainv", dense.inverse(), "")])
    assert _divisions(spec.function) == n + m
    rng = np.random.default_rng(5)
    X = rng.standard_normal((n, n))
    Mn = X @ X.T + n * np.eye(n)
    for i in range(n):  # the tree's sparsity: zero between DOFs on different branches
        for j in range(i):
            if j not in _ancestors(parents, i):
                Mn[i, j] = Mn[j, i] = 0.0
    Y = rng.standard_normal((m, m))
    An = Y @ Y.T + 0.1 * np.eye(m)
    Bn, bn = rng.standard_normal((n, 3)), rng.standard_normal(m)
    x, y, inverse = (np.array(v) for v in spec.function(Mn, Bn, An, bn))
    assert np.abs(x - np.linalg.solve(Mn, Bn)).max() < 1e-13 * np.linalg.cond(Mn) * np.abs(x).max()
    assert np.abs(y.ravel() - np.linalg.solve(An, bn)).max() < 1e-13 * np.linalg.cond(An) * np.abs(y).max()
    assert np.abs(inverse - np.linalg.inv(An)).max() < 1e-13 * np.linalg.cond(An) * np.abs(inverse).max()


def test_symmetric_product_computes_each_entry_once():
    """Yᵀ D⁻¹ Y from its lower triangle: the numpy product, exactly symmetric, and cheaper
    than the full product symmetrised as ½(X + Xᵀ) (whose two triangles CSE cannot merge)."""
    Y, d = ca.SX.sym("Y", 9, 5), ca.SX.sym("d", 9)
    scaled = ca.mtimes(ca.diag(d), Y)
    X = symmetric_product(Y, scaled)
    full = ca.mtimes(Y.T, scaled)
    f = ca.Function("f", [Y, d], [X], {"cse": True})
    g = ca.Function("g", [Y, d], [0.5 * (full + full.T)], {"cse": True})
    rng = np.random.default_rng(7)
    y, dd = rng.standard_normal((9, 5)), rng.uniform(0.5, 2.0, 9)
    value = np.array(f(y, dd))
    assert np.array_equal(value, value.T)
    assert np.allclose(value, y.T @ np.diag(dd) @ y, rtol=1e-14, atol=1e-14)
    assert f.n_instructions() < 0.7 * g.n_instructions()
