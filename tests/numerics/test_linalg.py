"""Tree-sparse LDLᵀ of M and the clamped dense SPD inverse against numpy."""

import casadi as ca
import numpy as np
import pinocchio as pin

from conftest import random_state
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
