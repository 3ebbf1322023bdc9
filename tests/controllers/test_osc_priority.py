"""Task priority (Basso eqs. 20-23): on the plant M q̈ + h = τ (pin.aba), the compiled
``osc`` torque gives every task ẍ_i = u_i, the higher ones and the lower ones, on states
with cond(J_i) < 50 where no Λ_i is damped (status 0). With Basso eq. (22) as printed
(only Λ_j a_j coupled) the lower tasks are off by J_i M⁻¹ Σ_{j<i} N_j J_jᵀ(μ_j + p_j)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import symosc
from conftest import DATA, frame_tasks, pinocchio_quantities, random_state, task_matrices
from controllers.test_osc import random_inputs, reference_torque, task_commands
from symosc.robot import load_robot

CASES = [("panda", "panda_split_tasks.toml"), ("g1_upper", "g1_three_tasks.toml")]


def task_accelerations(robot, q, v, tau):
    """ẍ_i = J_i q̈ + J̇_i q̇ with q̈ = pin.aba(q, q̇, τ), and u_i, of every task."""
    ref = pinocchio_quantities(robot.model, q, v, frame_tasks(robot))
    Js, dJdqs = task_matrices(robot, ref)
    ddq = pin.aba(robot.model, robot.model.createData(), q, v, tau)
    return [J @ ddq + dJdq for J, dJdq in zip(Js, dJdqs)], ref, Js


@pytest.mark.parametrize("name,config", CASES)
def test_every_task_gets_its_commanded_acceleration(name, config, tmp_path):
    robot = load_robot(name, config=DATA / config)
    assert len(robot.tasks) >= 2
    controller = symosc.load(symosc.generate(robot, out=tmp_path))
    rng = np.random.default_rng(19)
    checked, worst, printed_leak = 0, 0.0, []
    while checked < 30:
        q, v = random_state(robot.model, rng)
        inputs = random_inputs(robot, q, rng)
        out = controller.tau(q=q, dq=v, **inputs)
        accelerations, ref, Js = task_accelerations(robot, q, v, out["tau"])
        if out["status"][0] != 0 or max(np.linalg.cond(J) for J in Js) > 50.0:
            continue
        checked += 1
        commands = task_commands(robot, q, v, inputs, ref, Js)
        for ddx, u in zip(accelerations, commands):
            worst = max(worst, np.abs(ddx - u).max() / max(1.0, np.abs(u).max()))
        printed, _ = reference_torque(robot, q, v, inputs, printed_coupling=True)
        printed_accelerations, _, _ = task_accelerations(robot, q, v, printed)
        assert np.abs(printed_accelerations[0] - commands[0]).max() < 1e-8 * max(1.0, np.abs(commands[0]).max())
        printed_leak.append(max(np.abs(ddx - u).max() for ddx, u in zip(printed_accelerations[1:], commands[1:])))
    print(name, "worst", worst, "printed (22): lower-task error median", np.median(printed_leak), "max", max(printed_leak))
    assert worst < 1e-8
    assert np.median(printed_leak) > 1e-2  # (22) as printed: m/s², rad/s² off in the lower tasks
