"""Tree-sparse LDLᵀ of M and the clamped dense SPD inverse against numpy."""

import casadi as ca
import numpy as np
import pinocchio as pin

from conftest import random_state
from symosc.controllers.spec import make_function
from symosc.linalg import dof_parents, spd_ldl, tree_ldl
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


def test_spd_ldl_inverse_exact_and_clamped():
    A = ca.SX.sym("A", 4, 4)
    factor = spd_ldl(A)
    inverse, clamped = factor.inverse(), factor.clamped
    f = ca.Function("inv", [A], [inverse, clamped])
    rng = np.random.default_rng(8)
    X = rng.standard_normal((4, 4))
    spd = X @ X.T + 0.1 * np.eye(4)
    out, flag = (np.array(v) for v in f(spd))
    assert np.abs(out - np.linalg.inv(spd)).max() < 1e-10 * np.abs(np.linalg.inv(spd)).max()
    assert flag == 0
    singular = np.outer(X[0], X[0]) + np.outer(X[1], X[1])  # rank 2
    out, flag = (np.array(v) for v in f(singular))
    assert flag == 1 and np.all(np.isfinite(out))


def _divisions(function: ca.Function) -> int:
    ops = [function.instruction_id(k) for k in range(function.n_instructions())]
    return ops.count(ca.OP_DIV) + ops.count(ca.OP_INV)


def test_one_division_per_pivot_through_generated_function_cse():
    """Pivots are inverted once and multiplied by, also after make_function's CSE pass."""
    n, m = 5, 4
    parents = (-1, 0, 1, 1, 3)  # a branch at DOF 1
    M, B = ca.SX.sym("M", n, n), ca.SX.sym("B", n, 3)
    A, b = ca.SX.sym("A", m, m), ca.SX.sym("b", m)
    tree, dense = tree_ldl(M, parents), spd_ldl(A)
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
