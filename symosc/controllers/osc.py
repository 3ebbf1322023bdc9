"""Controller ``osc``: conventional operational-space control with a posture null space.

Task-priority form of Khatib's OSC (Basso eqs. 20-23; for one task Vuong eq. 7 with
references, u_x as in Vuong eq. 26):

    a_i = u_i − J_i M⁻¹ Σ_{j<i} N_j J_jᵀ (Λ_j a_j + μ_j + p_j)          (Basso eq. 22, corrected)
    u_i = ẍ_{d,i} + K_{d,i}(ẋ_{d,i} − ẋ_i) + K_{p,i}(x_{d,i} ⊖ x_i)      (Vuong eq. 26)
    τ   = Σ_i N_i J_iᵀ (Λ_i a_i + μ_i + p_i) + N_{k+1}(g + τ_null)       (Basso eqs. 20-21)
    τ_null = −K_nd q̇ − K_np (q ⊖ q_rest)                                 (Vuong eqs. 31-32)

Every task then has ẍ_i = u_i exactly (while its Λ_i is undamped): J_i M⁻¹ N_j = 0 for
j > i and J_i M⁻¹ N_i J_iᵀ = Λ_i⁻¹, so the higher-priority forces enter task i only through
J_i M⁻¹ Σ_{j<i} N_j J_jᵀ u_j, which a_i cancels. **Basso eq. (22) as printed** couples only
Λ_j a_j and leaves J_i M⁻¹ Σ_{j<i} N_j J_jᵀ (μ_j + p_j) in task i's acceleration (Coriolis
and gravity forces of the higher tasks seen by the lower ones; measured in
tests/controllers/test_osc_priority.py); it is exact for one task only. The paper's own
claim that its feedback-linearising law equals (20) (Basso Sec. 4.2) holds with the
corrected coupling, which is what its closed-form A⁻¹ (73)-(74) implies.

N_{k+1} g completes the gravity compensation: for one task Jᵀp + N_2 g = g exactly, so
the posture is not pulled by gravity; N_{k+1} leaves every task's dynamics unchanged
(J_i M⁻¹ N_{k+1} = 0). Position errors are x_d − x (m, world axes); orientation errors
log3(R_d Rᵀ) (rad, world axes); joint errors q_d − q; Euler-angle errors O_d − O wrapped
to (−π, π] (rad), with J_i = J_aω of the kept angles (admittance paper eq. 39).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from symosc.controllers.spec import (
    STATUS_DOC, ControllerSpec, Draft, identifier, make_functions, opspace_draft, state_inputs,
)
from symosc.errors import InputError
from symosc.opspace import OpspaceModel, damping_config, opspace, task_scales
from symosc.robot import RobotModel
from symosc.symbolic import SymbolicModel
from symosc.symbolic.rotation import log3, not_rotation, orientation_error
from symosc.symbolic.spatial import quaternion_rotation


def configuration_error(robot: RobotModel, q: ca.SX, q_ref: ca.SX, free_flyer: bool = False) -> ca.SX:
    """q ⊖ q_ref in the tangent space (nv): differences, wrapped angles for continuous joints.

    With ``free_flyer`` a free-flyer root is allowed: its 6 rows are p − p_ref (m, world)
    and log3(R_refᵀ R) (rad, base axes, the axes of its angular velocity).
    """
    model = robot.model
    parts = []
    for j in range(1, model.njoints):
        iq, nq_j, nv_j = model.idx_qs[j], model.nqs[j], model.nvs[j]
        if nq_j == nv_j == 1:
            parts.append(q[iq] - q_ref[iq])
        elif nq_j == 2 and nv_j == 1:  # (cos θ, sin θ): θ − θ_ref wrapped to (−π, π]
            c, s, c_r, s_r = q[iq], q[iq + 1], q_ref[iq], q_ref[iq + 1]
            parts.append(ca.atan2(s * c_r - c * s_r, c * c_r + s * s_r))
        elif free_flyer and model.joints[j].shortname() == "JointModelFreeFlyer":
            R, R_ref = (quaternion_rotation(*ca.vertsplit(x[iq + 3:iq + 7])) for x in (q, q_ref))  # (x, y, z, w)
            parts += [q[iq:iq + 3] - q_ref[iq:iq + 3], log3(ca.mtimes(R_ref.T, R))]
        else:
            raise InputError(f"joint '{model.names[j]}': controllers do not support "
                             f"{model.joints[j].shortname()} joints yet (floating base or ball joint)")
    return ca.vertcat(*parts)


#: Status bit set when a rotation input is not a rotation (see symosc.codegen.guard).
NOT_ROTATION_BIT = 8


def task_inputs(sym: SymbolicModel, ops: OpspaceModel):
    """Reference/gain inputs and the commanded accelerations u_i (Vuong eq. 26) per task.

    Returns:
        ``(inputs, commands, status)``: (name, SX, doc) triples, u_i per task, and the
        SX status bit :data:`NOT_ROTATION_BIT` (8) if a rotation input ``R<i>_d`` is not a
        rotation (:func:`~symosc.symbolic.rotation.not_rotation`), else 0.
    """
    inputs, commands = [], []
    not_rotations = []
    if any(task.kind == "joints" for task in ops.tasks):
        # Joint coordinates relative to the neutral configuration (angle 0 of a
        # continuous joint is (cos, sin) = (1, 0)).
        neutral = ca.SX(ca.DM(pin.neutral(sym.robot.model)))
        joint_coordinates = configuration_error(sym.robot, sym.q, neutral)
    for i, task in enumerate(ops.tasks, start=1):
        m = task.dim
        v_d = ca.SX.sym(f"v{i}_d", m)
        a_d = ca.SX.sym(f"a{i}_d", m)
        kp = ca.SX.sym(f"kp{i}", m)
        kd = ca.SX.sym(f"kd{i}", m)
        if task.kind == "joints":
            x_d = ca.SX.sym(f"x{i}_d", m)
            error = x_d - joint_coordinates[list(task.rows)]
            inputs.append((f"x{i}_d", x_d, f"task {i}: desired joint positions (rad or m)"))
        elif task.kind == "euler":
            O_d = ca.SX.sym(f"O{i}_d", m)
            difference = O_d - ops.euler[i - 1].O[list(task.rows)]
            error = ca.atan2(ca.sin(difference), ca.cos(difference))  # wrapped to (−π, π]
            inputs.append((f"O{i}_d", O_d, f"task {i}: desired {task.convention} Euler angles, rows "
                           f"{list(task.rows)} of (α, β, γ) of frame '{task.frame}' (rad)"))
        else:
            R, p = sym.frame_placement(task.frame)
            full = ca.SX.zeros(6, 1)
            if task.has_position:
                x_d = ca.SX.sym(f"x{i}_d", 3)
                full[0:3] = x_d - p
                inputs.append((f"x{i}_d", x_d, f"task {i}: desired position of frame '{task.frame}' (m, world)"))
            if task.has_orientation:
                R_d = ca.SX.sym(f"R{i}_d", 3, 3)
                full[3:6] = orientation_error(R_d, R)
                not_rotations.append(not_rotation(R_d))
                inputs.append((f"R{i}_d", R_d, f"task {i}: desired rotation of frame '{task.frame}' (world, column-major)"))
            error = full[list(task.rows)]
        velocity = ops.task_velocity(i)
        rows = f"rows {list(task.rows)}"
        units = ("(rad/s, Euler-angle rates)", "(rad/s²)") if task.kind == "euler" else ("(m/s, rad/s, world)",
                                                                                         "(m/s², rad/s²)")
        inputs += [
            (f"v{i}_d", v_d, f"task {i}: desired task velocity, {rows} {units[0]}"),
            (f"a{i}_d", a_d, f"task {i}: desired task acceleration, {rows} {units[1]}"),
            (f"kp{i}", kp, f"task {i}: diagonal stiffness K_p (1/s²), Vuong eq. 26"),
            (f"kd{i}", kd, f"task {i}: diagonal damping K_v (1/s), Vuong eq. 26"),
        ]
        commands.append(a_d + kd * (v_d - velocity) + kp * error)
    flag = ca.SX(0)
    for bad in not_rotations:
        flag = ca.logic_or(flag, bad)
    return inputs, commands, NOT_ROTATION_BIT * flag


def single_task_torque(sym: SymbolicModel, ops: OpspaceModel, u: ca.SX, tau_null: ca.SX) -> ca.SX:
    """One task: τ = Jᵀ(Λu + μ + p) + N_2 x with x = g + τ_null, fused to one solve.

    Since μ + p = Λ(J M⁻¹ h − J̇q̇) (Basso eqs. 24-25) and N_2 x = x − JᵀΛ J M⁻¹ x
    (eq. 15), τ = x + JᵀΛ(u − J̇q̇ + J M⁻¹(h − x)), with J M⁻¹ v by ``ops.J_Minv`` and Λ
    applied through the LDLᵀ of Λ⁻¹: neither M⁻¹, Λ nor J̄ is formed.
    """
    x = sym.g + tau_null
    projected = ops.J_Minv(1, sym.c - tau_null)  # h − x
    force = ops.Lambda_factor[0].solve(u - ops.dJdq[0] + projected)
    return x + ca.mtimes(ops.J[0].T, force)


def osc_torque(sym: SymbolicModel, ops: OpspaceModel, commands: list, tau_null: ca.SX) -> ca.SX:
    """Basso eqs. (20-22), (22) with the whole u_j coupled (see the module docstring), and
    the null-space torque projected by N_{k+1}."""
    if len(commands) == 1:
        return single_task_torque(sym, ops, commands[0], tau_null)
    tau = ca.SX.zeros(sym.robot.nv, 1)
    forces = []  # N_j J_jᵀ (Λ_j a_j + μ_j + p_j) of higher-priority tasks
    for k, u in enumerate(commands):
        a = u
        if forces:
            coupling = sum(forces[1:], forces[0])
            # J_i M⁻¹ x = (M⁻¹ J_iᵀ)ᵀ x
            a = u - ca.mtimes(ops.Minv_JT[k].T, coupling)
        pushed = ops.apply_N(k + 1, ca.mtimes(ops.J[k].T, ca.mtimes(ops.Lambda[k], a) + ops.mu[k] + ops.p[k]))
        tau = tau + pushed
        forces.append(pushed)
    return tau + ops.apply_N(len(commands) + 1, sym.g + tau_null)


def posture_torque(robot: RobotModel, sym: SymbolicModel, stiffness: bool = True):
    """τ_null = −K_nd q̇ − K_np (q ⊖ q_rest) (Vuong eqs. 31-32), its inputs and defaults.

    With ``stiffness=False`` only the damping term (and input ``kd_null``) is kept.
    """
    kd_null = ca.SX.sym("kd_null", robot.nv)
    inputs = [("kd_null", kd_null, "posture damping K_nd (N·m·s/rad), Vuong eq. 31")]
    defaults = {"kd_null": robot.posture_kd}
    tau_null = -kd_null * sym.dq
    if stiffness:
        q_rest = ca.SX.sym("q_rest", robot.nq)
        kp_null = ca.SX.sym("kp_null", robot.nv)
        tau_null = tau_null - kp_null * configuration_error(robot, sym.q, q_rest)
        inputs = [("q_rest", q_rest, "posture reference q_rest (rad), Vuong eq. 32"),
                  ("kp_null", kp_null, "posture stiffness K_np (N·m/rad), Vuong eq. 32")] + inputs
        defaults.update({"q_rest": robot.q_rest, "kp_null": robot.posture_kp})
    return tau_null, inputs, defaults


def task_defaults(robot: RobotModel) -> dict:
    """Default gains (robot.toml) and zero feed-forward of every task's inputs."""
    defaults = {}
    for i, task in enumerate(robot.tasks, start=1):
        defaults.update({f"kp{i}": task.kp, f"kd{i}": task.kd,
                         f"v{i}_d": np.zeros(task.dim), f"a{i}_d": np.zeros(task.dim)})
    return defaults


def build_osc(robot: RobotModel, controller: str = "osc") -> ControllerSpec:
    """Generate-ready task-space controller of ``robot`` (roles ``tau`` and ``opspace``).

    Args:
        robot: the robot (its model is the controller's Â, Ĉ, ĝ).
        controller: ``osc`` (posture null space, Vuong eqs. 31-32) or ``ct_task``, the
            task-space PD computed torque of Vuong eq. (7) with gravity, whose null
            space is only damped (−K_nd q̇), so redundant robots do not drift.
    """
    prefix = identifier(f"{robot.name}_{controller}")

    scales = task_scales(robot)

    def drafts(sym: SymbolicModel) -> list[Draft]:
        ops = opspace(sym, scales=scales)
        tau_null, posture, defaults = posture_torque(robot, sym, stiffness=controller == "osc")
        inputs, commands, rotation_status = task_inputs(sym, ops)
        tau = osc_torque(sym, ops, commands, tau_null)
        outputs = [("tau", tau, "joint torque command (N·m or N)"),
                   ("status", ops.status + rotation_status, STATUS_DOC)]
        return [Draft(f"{prefix}_tau", "tau", state_inputs(sym) + inputs + posture, outputs,
                      {**defaults, **task_defaults(robot)}),
                opspace_draft(prefix, ops)]

    functions = make_functions(robot, drafts)
    return ControllerSpec(robot=robot, controller=controller, prefix=prefix, functions=functions,
                          config={"law": controller, "tasks": [task.__dict__ for task in robot.tasks],
                                  **damping_config(scales)})
