"""The compiled `osc` torque against an independent numpy implementation of the same law
(Basso eqs. 20-23, Vuong eqs. 26, 31-32) on Pinocchio's M, h, g, J, J̇q̇."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import symosc
from conftest import BUILTIN, DATA, frame_tasks, pinocchio_quantities, random_state, task_matrices, textbook_opspace
from euler_oracle import numpy_euler
from symosc.robot import load_robot


def task_commands(robot, q, v, inputs, ref, Js):
    """u_i = ẍ_d,i + K_d,i(ẋ_d,i − J_i q̇) + K_p,i(x_d,i ⊖ x_i) of every task (Vuong eq. 26)."""
    commands, frame_index = [], 0
    for i, task in enumerate(robot.tasks, start=1):
        if task.kind == "joints":
            error = inputs[f"x{i}_d"] - pin.difference(robot.model, pin.neutral(robot.model), q)[list(task.rows)]
        elif task.kind == "euler":  # wrapped O_d − O (the admittance paper's angles)
            frame_index += 1
            O = numpy_euler(robot.model, q, v, task.frame, task.convention)[0][list(task.rows)]
            error = np.angle(np.exp(1j * (inputs[f"O{i}_d"] - O)))
        else:
            placement = ref["placement"][frame_index]
            frame_index += 1
            full = np.zeros(6)
            if task.has_position:
                full[:3] = inputs[f"x{i}_d"] - placement.translation
            if task.has_orientation:
                full[3:] = pin.log3(inputs[f"R{i}_d"] @ placement.rotation.T)
            error = full[list(task.rows)]
        J = Js[i - 1]
        commands.append(inputs[f"a{i}_d"] + inputs[f"kd{i}"] * (inputs[f"v{i}_d"] - J @ v) + inputs[f"kp{i}"] * error)
    return commands


def reference_torque(robot, q, v, inputs, printed_coupling=False):
    """τ = Σ N_i J_iᵀ(Λ_i a_i + μ_i + p_i) + N_{k+1}(g − K_nd q̇ − K_np(q − q_rest)), with
    a_i = u_i − J_i M⁻¹ Σ_{j<i} N_j J_jᵀ(Λ_j a_j + μ_j + p_j) (Basso eq. 22 corrected), or
    with only Λ_j a_j coupled when ``printed_coupling`` (eq. 22 as printed)."""
    ref = pinocchio_quantities(robot.model, q, v, frame_tasks(robot))
    Js, dJdqs = task_matrices(robot, ref)
    ops = textbook_opspace(ref["M"], ref["h"], ref["g"], Js, dJdqs)
    Minv = np.linalg.inv(ref["M"])
    tau = np.zeros(robot.nv)
    pushed = np.zeros(robot.nv)  # Σ_j N_j J_jᵀ (Λ_j a_j + μ_j + p_j), or Σ_j N_j J_jᵀ Λ_j a_j
    for i, u in enumerate(task_commands(robot, q, v, inputs, ref, Js), start=1):
        J = Js[i - 1]
        a = u - J @ Minv @ pushed
        force = ops["Lambda"][i - 1] @ a
        N = ops["N"][i - 1]
        tau += N @ J.T @ (force + ops["mu"][i - 1] + ops["p"][i - 1])
        pushed += N @ J.T @ (force if printed_coupling else force + ops["mu"][i - 1] + ops["p"][i - 1])
    tau_null = -inputs["kd_null"] * v - inputs["kp_null"] * pin.difference(robot.model, inputs["q_rest"], q)
    return tau + ops["N"][-1] @ (ref["g"] + tau_null), np.linalg.cond(Js[0])


def random_inputs(robot, q, rng):
    """References near the current pose, random gains (the law is checked, not the robot)."""
    inputs = {"q_rest": pin.integrate(robot.model, robot.q_rest, 0.1 * rng.standard_normal(robot.nv)),
              "kp_null": rng.uniform(1, 20, robot.nv), "kd_null": rng.uniform(0.5, 5, robot.nv)}
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    for i, task in enumerate(robot.tasks, start=1):
        m = task.dim
        inputs.update({f"v{i}_d": rng.standard_normal(m), f"a{i}_d": rng.standard_normal(m),
                       f"kp{i}": rng.uniform(50, 500, m), f"kd{i}": rng.uniform(5, 50, m)})
        if task.kind == "joints":
            joints = pin.difference(robot.model, pin.neutral(robot.model), q)[list(task.rows)]
            inputs[f"x{i}_d"] = joints + 0.1 * rng.standard_normal(m)
            continue
        if task.kind == "euler":
            O = numpy_euler(robot.model, q, np.zeros(robot.nv), task.frame, task.convention)[0]
            inputs[f"O{i}_d"] = O[list(task.rows)] + 0.1 * rng.standard_normal(m)
            continue
        placement = data.oMf[robot.model.getFrameId(task.frame)]
        if task.has_position:
            inputs[f"x{i}_d"] = placement.translation + 0.05 * rng.standard_normal(3)
        if task.has_orientation:
            inputs[f"R{i}_d"] = pin.exp3(0.3 * rng.standard_normal(3)) @ placement.rotation
    return inputs


CONFIGS = [(name, None) for name in BUILTIN] + [
    ("panda", DATA / "panda_split_tasks.toml"), ("g1_upper", DATA / "g1_three_tasks.toml"),
    (str(DATA / "branchy.urdf"), DATA / "branchy_tasks.toml")]  # continuous-joint task


@pytest.mark.parametrize("name,config", CONFIGS, ids=[f"{Path(n).stem}-{c.stem}" if c else n for n, c in CONFIGS])
def test_compiled_osc_torque_matches_numpy_law(name, config, tmp_path):
    """Single task (fused form) and task-priority laws (Basso eqs. 20-22) alike."""
    robot = load_robot(name, config=config)
    controller = symosc.load(symosc.generate(robot, out=tmp_path))
    rng = np.random.default_rng(17)
    checked, worst = 0, 0.0
    for _ in range(200):
        q, v = random_state(robot.model, rng)
        inputs = random_inputs(robot, q, rng)
        out = controller.tau(q=q, dq=v, **inputs)
        expected, condition = reference_torque(robot, q, v, inputs)
        assert np.all(np.isfinite(out["tau"]))
        if condition > 50.0:
            continue
        checked += 1
        worst = max(worst, np.abs(out["tau"] - expected).max() / max(1.0, np.abs(expected).max()))
    assert checked >= 100
    assert worst < 1e-9


def test_defaults_come_from_robot_metadata(generated):
    """Gains and q_rest default to robot.toml's values; omitting a reference is an error."""
    controller = generated("panda")
    robot = load_robot("panda")
    q, v = robot.q_rest, np.zeros(robot.nv)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.model.getFrameId(robot.tasks[0].frame)]
    out = controller.tau(q=q, dq=v, x1_d=placement.translation, R1_d=placement.rotation)
    # At rest on the reference and the posture, the torque is pure gravity compensation.
    g = pin.computeGeneralizedGravity(robot.model, data, q)
    assert np.abs(out["tau"] - g).max() < 1e-10
    with pytest.raises(TypeError, match="x1_d"):
        controller.tau(q=q, dq=v)


def test_singular_task_is_flagged_not_nan(generated):
    """At a singular pose (Panda stretched upright) Λ is clamped: finite torque, status 1."""
    controller = generated("panda")
    q = np.zeros(7)
    out = controller.opspace(q=q, dq=np.zeros(7))
    assert out["status"][0] == 1.0
    assert all(np.all(np.isfinite(value)) for value in out.values())
