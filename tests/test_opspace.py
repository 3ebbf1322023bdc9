"""Operational-space quantities: properties that must hold, and the compiled `opspace`
function against the textbook formulas (Basso eqs. 16-19, 24-25) on Pinocchio's M, J."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import symosc
from conftest import BUILTIN, DATA, frame_tasks, pinocchio_quantities, random_state, task_matrices, textbook_opspace
from symosc.opspace import opspace
from symosc.robot import Task, load_robot
from symosc.symbolic import symbolic_model

#: Relative accuracy is only meaningful on well-conditioned states (DESIGN: oracles):
#: states whose task Jacobian has a condition number below this are compared.
MAX_CONDITION = 50.0


def relative(a, b) -> float:
    """Error relative to the reference's largest entry, floored at 1 (SI units)."""
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


PATHS = {"branchy.urdf": "left_tool", "arm.xml": "tip"}


@pytest.mark.parametrize("name", BUILTIN + sorted(PATHS))
def test_compiled_opspace_matches_textbook(name, generated, tmp_path):
    """Built-in robots and robots given by path (URDF with continuous/prismatic/fixed
    joints, MJCF): compiled M, h, g, J, J̇q̇ vs Pinocchio, Λ, J̄, N, μ, p vs textbook."""
    if name in PATHS:
        robot = load_robot(DATA / name, frame=PATHS[name])
        controller = symosc.load(symosc.generate(robot, out=tmp_path))
    else:
        controller = generated(name)
        robot = load_robot(name)
    rng = np.random.default_rng(11)
    checked, worst = 0, {}
    for _ in range(200):
        q, v = random_state(robot.model, rng)
        out = controller.opspace(q=q, dq=v)
        ref = pinocchio_quantities(robot.model, q, v, frame_tasks(robot))
        Js, dJdqs = task_matrices(robot, ref)
        for key, value in (("M", ref["M"]), ("h", ref["h"]), ("g", ref["g"]), ("J1", Js[0]), ("dJdq1", dJdqs[0])):
            worst[key] = max(worst.get(key, 0), relative(out[key].reshape(value.shape), value))
        textbook = textbook_opspace(ref["M"], ref["h"], ref["g"], Js, dJdqs)
        if np.linalg.cond(Js[0]) > MAX_CONDITION:
            continue
        checked += 1
        for key, value in (("Lambda1", textbook["Lambda"][0]), ("Jbar1", textbook["Jbar"][0]),
                           ("N2", textbook["N"][1]), ("mu1", textbook["mu"][0]), ("p1", textbook["p"][0])):
            worst[key] = max(worst.get(key, 0), relative(out[key].reshape(value.shape), value))
        assert out["status"] == 0
    assert checked >= 100, f"only {checked} well-conditioned states"
    model_keys = ("M", "h", "g", "J1", "dJdq1")
    assert max(worst[k] for k in model_keys) < 1e-10, worst
    assert max(worst.values()) < 1e-9, worst


def multi_task_function(robot, tasks):
    sym = symbolic_model(robot)
    ops = opspace(sym, tasks)
    k = len(tasks)
    stacked, stacked_inverse = ops.stacked_jacobian()
    outputs = [sym.M, *ops.J, *ops.Lambda, *ops.Jbar, *[ops.N(i) for i in range(1, k + 2)], stacked, stacked_inverse]
    return ca.Function("ops", [sym.q, sym.dq], outputs, {"cse": True}), k


@pytest.mark.parametrize("name,tasks", [
    ("g1_upper", lambda r: (r.tasks[0],
                            Task("right", "position", "right_rubber_hand", (0, 1, 2), (1,) * 3, (1,) * 3),
                            Task("waist", "joints", "", (0, 1), (1,) * 2, (1,) * 2))),
    ("panda", lambda r: (Task("pos", "position", "panda_hand_tcp", (0, 1, 2), (1,) * 3, (1,) * 3),
                         Task("rot", "orientation", "panda_hand_tcp", (3, 4, 5), (1,) * 3, (1,) * 3),
                         Task("elbow", "joints", "", (2,), (1,), (1,)))),
])
def test_task_priority_properties(name, tasks):
    """Λ_i SPD, J_i M⁻¹ N_j = 0 (i < j), N_i² = N_i, J_i J̄_i = I, J̃ J̃⁻¹ = I (Wu eq. 6),
    and agreement with the textbook recursion (Basso eqs. 17-19)."""
    robot = load_robot(name)
    task_list = tasks(robot)
    function, k = multi_task_function(robot, task_list)
    rng = np.random.default_rng(13)
    for _ in range(50):
        q, v = random_state(robot.model, rng)
        out = [np.array(x) for x in function(q, v)]
        M = out[0]
        Js, Lambdas, Jbars = out[1:1 + k], out[1 + k:1 + 2 * k], out[1 + 2 * k:1 + 3 * k]
        Ns = out[1 + 3 * k:2 + 4 * k]
        stacked, stacked_inverse = out[-2], out[-1]
        Minv = np.linalg.inv(M)
        for i in range(k):
            assert np.allclose(Lambdas[i], Lambdas[i].T, atol=1e-10 * np.abs(Lambdas[i]).max())
            assert np.linalg.eigvalsh(Lambdas[i]).min() > 0
            assert np.abs(Js[i] @ Jbars[i] - np.eye(len(Js[i]))).max() < 1e-8
            for j in range(i + 1, k + 1):
                assert np.abs(Js[i] @ Minv @ Ns[j]).max() < 1e-8 * max(1, np.abs(Minv).max())
        for N in Ns:
            assert np.abs(N @ N - N).max() < 1e-8 * max(1.0, np.abs(N).max())
        assert np.abs(stacked @ stacked_inverse - np.eye(len(stacked))).max() < 1e-8
        zero = np.zeros(len(M))
        textbook = textbook_opspace(M, zero, zero, Js, [np.zeros(len(J)) for J in Js])
        if np.linalg.cond(np.vstack(Js)) < MAX_CONDITION:
            for i in range(k):
                assert relative(Lambdas[i], textbook["Lambda"][i]) < 1e-9
                assert relative(Ns[i + 1], textbook["N"][i + 1]) < 1e-9
