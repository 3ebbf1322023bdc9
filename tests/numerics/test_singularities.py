"""The generated `osc` torque at and near singular configurations, against the textbook
law with plain inverses (Basso eqs. 16-19, 24-25 on Pinocchio's M, h, g, J, J̇q̇).

At an exactly singular pose the clamped LDLᵀ of Λ⁻¹ (``symosc.linalg.spd_ldl``) must give
a finite torque and set status bit 0. At σ_min(J) ≈ 1e-3 nothing is clamped, so the
generated torque must equal the plain law to the accuracy a backward-stable solve of
Λ⁻¹ allows: relative error ≤ 10 κ(Λ⁻¹) ε, ε = 2.2e-16 the double-precision epsilon.
The task error is fixed: 1 cm along â = (1, 1, 1)/√3 and 0.01 rad about â (world), q̇ = 0.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import frame_tasks, pinocchio_quantities, task_matrices, textbook_opspace
from symosc.robot import load_robot

AXIS = np.ones(3) / np.sqrt(3.0)
EPS = np.finfo(float).eps

# (robot, configuration at the singularity, moving joint, offset giving σ_min(J) ≈ 1e-3)
CASES = [
    # UR5 wrist: q5 = 0 makes the wrist_1 and wrist_3 axes parallel (rank 5).
    ("ur5", [0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0, 0.0], 4, 3.7e-3),
    # exo4: q2 = q3 = 0, where every 3x3 minor of the angular Jacobian (admittance paper eq. 44) vanishes.
    ("exo4", [0.0, 0.0, 0.0, 1.0], 1, 1.414e-3),
]


def references(robot, q):
    """x_d = x(q) + 1 cm â, R_d = exp(0.01 â^) R(q) for the rows the task has."""
    task = robot.tasks[0]
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.model.getFrameId(task.frame)]
    inputs = {}
    if task.has_position:
        inputs["x1_d"] = placement.translation + 0.01 * AXIS
    if task.has_orientation:
        inputs["R1_d"] = pin.exp3(0.01 * AXIS) @ placement.rotation
    return inputs, placement


def task_quantities(robot, q):
    """Pinocchio's M, h, g at q̇ = 0 and the task's J, J̇q̇."""
    ref = pinocchio_quantities(robot.model, q, np.zeros(robot.nv), frame_tasks(robot))
    (J,), (dJdq,) = task_matrices(robot, ref)
    return ref, J, dJdq


def sigma_min(robot, q):
    return np.linalg.svd(task_quantities(robot, q)[1], compute_uv=False)[-1]


def plain_torque(robot, q, inputs, placement):
    """τ = Jᵀ(Λu + μ + p) + N₂(g − K_np(q − q_rest)) at q̇ = 0, Λ = inv(J M⁻¹ Jᵀ); and Λ⁻¹."""
    task = robot.tasks[0]
    ref, J, dJdq = task_quantities(robot, q)
    ops = textbook_opspace(ref["M"], ref["h"], ref["g"], [J], [dJdq])
    full = np.zeros(6)
    if "x1_d" in inputs:
        full[:3] = inputs["x1_d"] - placement.translation
    if "R1_d" in inputs:
        full[3:] = pin.log3(inputs["R1_d"] @ placement.rotation.T)
    u = np.array(task.kp) * full[list(task.rows)]
    tau_null = -robot.posture_kp * (q - robot.q_rest)
    tau = J.T @ (ops["Lambda"][0] @ u + ops["mu"][0] + ops["p"][0]) + ops["N"][1] @ (ref["g"] + tau_null)
    return tau, J @ np.linalg.solve(ref["M"], J.T)


@pytest.mark.parametrize("name,q_singular,joint,offset", CASES, ids=[c[0] for c in CASES])
def test_exact_singularity_is_finite_and_flagged(generated, name, q_singular, joint, offset):
    robot = load_robot(name)
    controller = generated(name)
    q = np.array(q_singular)
    inputs, _ = references(robot, q)
    assert sigma_min(robot, q) < 1e-15
    out = controller.tau(q=q, dq=np.zeros(robot.nv), **inputs)
    assert np.all(np.isfinite(out["tau"]))
    assert int(out["status"][0]) & 1 == 1


@pytest.mark.parametrize("name,q_singular,joint,offset", CASES, ids=[c[0] for c in CASES])
def test_near_singularity_equals_plain_inverse_law(generated, name, q_singular, joint, offset):
    """σ_min(J) ≈ 1e-3 on both sides of the singularity: no clamp, the textbook torque."""
    robot = load_robot(name)
    controller = generated(name)
    for sign in (-1.0, 1.0):
        q = np.array(q_singular)
        q[joint] += sign * offset
        inputs, placement = references(robot, q)
        expected, Lambda_inv = plain_torque(robot, q, inputs, placement)
        assert 0.9e-3 < sigma_min(robot, q) < 1.1e-3
        out = controller.tau(q=q, dq=np.zeros(robot.nv), **inputs)
        assert int(out["status"][0]) == 0
        tolerance = 10 * np.linalg.cond(Lambda_inv) * EPS
        assert tolerance < 1e-3  # the comparison means something
        assert np.linalg.norm(out["tau"] - expected) <= tolerance * np.linalg.norm(expected)
