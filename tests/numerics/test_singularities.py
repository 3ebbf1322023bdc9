"""The generated `osc` torque at and near singular configurations, against the same law
in numpy on Pinocchio's M, h, g, J, J̇q̇ (Basso eqs. 16-19, 24-25) with Λ from the damped
LDLᵀ of Λ⁻¹ written out here (``symosc.linalg.spd_ldl``: pivot d_j < t_j = ε s_j becomes
d_j + t_j (1 − (d_j/t_j)²), ε = ``TASK_DAMPING``, s_j = ``task_scales``).

Along paths through a singularity (UR5 wrist, exo4 orientation, arm1 tip y) the torque
must equal that law to 10 κ ε relative (κ the condition number of the damped Λ⁻¹, ε the
double-precision epsilon), status bit 0 must be set exactly where a pivot of Λ⁻¹ is below
its threshold, and ‖Λ‖ must respect the damping's bound ‖Λ‖ ≤ ‖L⁻¹‖² / (ε min_j s_j)
(= 1/(ε s) for a 1×1 Λ⁻¹). Where no pivot is below its threshold the law is the plain
textbook one. The task error is fixed: 1 cm along â = (1, 1, 1)/√3 and 0.01 rad about â
(world), q̇ = 0.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import symosc
from conftest import DATA, frame_tasks, pinocchio_quantities, random_state, task_matrices
from symosc.opspace import TASK_DAMPING, task_scales
from symosc.robot import load_robot

AXIS = np.ones(3) / np.sqrt(3.0)
EPS = np.finfo(float).eps

# (robot, configuration at the singularity, moving joint)
CASES = [
    # UR5 wrist: q5 = 0 makes the wrist_1 and wrist_3 axes parallel (rank 5).
    ("ur5", [0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, 0.0, 0.0], 4),
    # exo4: q2 = q3 = 0, where every 3x3 minor of the angular Jacobian (admittance paper eq. 44) vanishes.
    ("exo4", [0.0, 0.0, 0.0, 1.0], 1),
    # arm1: q = pi/2, dy/dq = l cos q = 0 (a 1x1 Λ⁻¹ that vanishes).
    ("arm1", [np.pi / 2], 0),
]
#: Robots swept with another task than their shipped one: exo4's Euler task has the
#: representation singularity (status bit 16, tests/symbolic/test_euler.py) instead of the
#: kinematic one of its world-axes angular rows, which these tests are about.
CONFIGS = {"exo4": DATA / "exo4_world_orientation.toml"}


def swept_robot(name):
    return load_robot(name, config=CONFIGS.get(name))


@pytest.fixture(scope="module")
def swept_controller(tmp_path_factory):
    out, cache = tmp_path_factory.mktemp("swept"), {}

    def get(name):
        if name not in cache:
            cache[name] = symosc.load(symosc.generate(swept_robot(name), out=out))
        return cache[name]

    return get


#: Offsets from the singular value of the moving joint (rad), both sides, and 0.
OFFSETS = np.concatenate([[0.0], np.logspace(-9, np.log10(0.4), 24), -np.logspace(-9, np.log10(0.4), 24)])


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


def damped_ldl(A, thresholds):
    """Unit lower L and pivots D with L D Lᵀ = A + diag(δ), and the undamped pivots d_j."""
    m = len(A)
    L, D, raw = np.eye(m), np.zeros(m), np.zeros(m)
    for j in range(m):
        raw[j] = A[j, j] - np.sum(L[j, :j] ** 2 * D[:j])
        d, t = max(raw[j], 0.0), thresholds[j]
        D[j] = d + t * max(1.0 - (d / t) ** 2, 0.0)
        for i in range(j + 1, m):
            L[i, j] = (A[i, j] - np.sum(L[i, :j] * L[j, :j] * D[:j])) / D[j]
    return L, D, raw


def damped_law(robot, q, inputs, placement, thresholds):
    """τ = x + JᵀΛ(u − J̇q̇ + J M⁻¹(h − x)), x = g − K_np(q − q_rest), q̇ = 0, Λ = (L D Lᵀ)⁻¹."""
    task = robot.tasks[0]
    ref = pinocchio_quantities(robot.model, q, np.zeros(robot.nv), frame_tasks(robot))
    (J,), (dJdq,) = task_matrices(robot, ref)
    full = np.zeros(6)
    if "x1_d" in inputs:
        full[:3] = inputs["x1_d"] - placement.translation
    if "R1_d" in inputs:
        full[3:] = pin.log3(inputs["R1_d"] @ placement.rotation.T)
    u = np.array(task.kp) * full[list(task.rows)]
    x = ref["g"] - robot.posture_kp * (q - robot.q_rest)
    A = J @ np.linalg.solve(ref["M"], J.T)
    L, D, raw = damped_ldl(A, thresholds)
    stiffened = L @ np.diag(D) @ L.T
    Lambda = np.linalg.inv(stiffened)
    tau = x + J.T @ Lambda @ (u - dJdq + J @ np.linalg.solve(ref["M"], ref["h"] - x))
    return tau, Lambda, L, raw, np.linalg.cond(stiffened), np.linalg.svd(J, compute_uv=False)[-1]


@pytest.mark.parametrize("name,q_singular,joint", CASES, ids=[c[0] for c in CASES])
def test_damped_law_through_singularity(swept_controller, name, q_singular, joint):
    robot = swept_robot(name)
    controller = swept_controller(name)
    (scales,) = task_scales(robot)
    thresholds = TASK_DAMPING * np.array(scales)
    flagged = plain = 0
    for offset in OFFSETS:
        q = np.array(q_singular)
        q[joint] += offset
        inputs, placement = references(robot, q)
        expected, Lambda, L, raw, kappa, sigma = damped_law(robot, q, inputs, placement, thresholds)
        out = controller.tau(q=q, dq=np.zeros(robot.nv), **inputs)
        status = int(out["status"][0])
        ratio = raw / thresholds
        if offset == 0.0:
            assert sigma < 1e-15  # the singular configuration itself
        if np.all(np.abs(ratio - 1.0) > 1e-6):  # away from the switching point itself
            assert status & 1 == int(np.any(ratio < 1.0)), (offset, ratio)
        flagged += status & 1
        plain += int(np.all(ratio > 1.0))
        tolerance = 10 * kappa * EPS
        assert tolerance < 1e-3  # the comparison means something
        assert np.all(np.isfinite(out["tau"]))
        assert np.linalg.norm(out["tau"] - expected) <= tolerance * np.linalg.norm(expected), offset
        generated_Lambda = controller.opspace(q=q, dq=np.zeros(robot.nv))["Lambda1"].reshape(Lambda.shape)
        bound = np.linalg.norm(np.linalg.inv(L), 2) ** 2 / thresholds.min()  # ‖L⁻ᵀ D⁻¹ L⁻¹‖, D ≥ t
        assert np.linalg.norm(generated_Lambda, 2) <= bound * (1 + 1e-9)
        if len(scales) == 1:
            assert generated_Lambda[0, 0] <= 1 / thresholds[0] * (1 + 1e-12)
    assert flagged >= 10 and plain >= 4  # both regimes were visited


def test_arm1_singular_tip_is_damped_and_flagged(generated):
    """q = π/2: Λ⁻¹ = 0, so Λ = 1/(ε s) exactly and the status says so."""
    robot = load_robot("arm1")
    controller = generated("arm1")
    (scales,) = task_scales(robot)
    q = np.array([np.pi / 2])
    out = controller.opspace(q=q, dq=np.zeros(1))
    assert int(out["status"][0]) == 1
    assert abs(float(np.reshape(out["Lambda1"], -1)[0]) * TASK_DAMPING * scales[0] - 1.0) < 1e-9


@pytest.mark.parametrize("name", ["ur5", "pa10", "exo4"])
def test_scales_bound_the_inverse_task_inertia_in_the_box(name):
    """s_j is the box maximum of (J M⁻¹ Jᵀ)_jj: 300 fresh states (another seed) stay below
    1.05 s_j and reach above 0.8 s_j (the sampled maximum is close to the supremum)."""
    robot = swept_robot(name)
    (scales,) = task_scales(robot)
    rng = np.random.default_rng(21)
    largest = np.zeros(len(scales))
    for _ in range(300):
        q, _ = random_state(robot.model, rng, margin=1.0)
        ref = pinocchio_quantities(robot.model, q, np.zeros(robot.nv), frame_tasks(robot))
        (J,), _ = task_matrices(robot, ref)
        largest = np.maximum(largest, np.diag(J @ np.linalg.solve(ref["M"], J.T)))
    assert np.all(largest <= 1.05 * np.array(scales)), (largest, scales)
    assert np.all(largest >= 0.8 * np.array(scales)), (largest, scales)
