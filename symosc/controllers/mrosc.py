"""Controller ``mrosc``: multi-rate operational-space control (Vuong et al., Section III).

Outer loop, at the task rate (roles ``outer_loop``):

    q̈_d = Ĵ(u_x − J̇q̇) + (I − ĴJ) Â⁻¹ τ_null                        (Vuong eq. 25)
    u_x = ẍ_d + K_V(ẋ_d − ẋ) + K_P(x_d ⊖ x)                           (Vuong eq. 26)
    Ĵ   = Â⁻¹Jᵀ(JÂ⁻¹Jᵀ)⁻¹                                            (Vuong eq. 27)
    τ_null = −K_nd q̇ − K_np(q − q_rest)                               (Vuong eqs. 31-32)

evaluated as q̈_d = Â⁻¹[JᵀΛ̂(u_x − J̇q̇ − JÂ⁻¹τ_null) + τ_null] (since (I − ĴJ)Â⁻¹ =
Â⁻¹(I − JᵀĴᵀ)), with Â factored along the tree and Λ̂⁻¹ = JÂ⁻¹Jᵀ by a damped LDLᵀ.

Inner loop, faster (role ``inner_loop``): PI computed-torque velocity control

    Γ   = Â u_q + Ĉ + ĝ + Γ̂_fric                                     (Vuong eq. 28)
    u_q = q̈_d + K(q̇_d − q̇) + K_I ∫(q̇_d − q̇) dt                      (Vuong eq. 29)
    q̇_d(t_k + s) = q̇(t_k) + s q̈_d,  0 ≤ s < Δt                        (Vuong eq. 30)

t_k is the last outer sample, whose q̇ the outer loop returns as ``dq_d0``. The integral
is the input ``z`` and the output ``z_next = z + dt (q̇_d − q̇)`` (rectangle rule), so
the generated functions stay stateless. Γ̂_fric = f_v q̇ + f_c tanh(q̇ / 0.01 rad/s) is
the controller's friction estimate (viscous, smoothed Coulomb).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.controllers.osc import posture_torque, task_defaults, task_inputs
from symosc.controllers.spec import (
    STATUS_DOC, ControllerSpec, Draft, identifier, make_functions, opspace_draft, state_inputs,
)
from symosc.errors import InputError
from symosc.opspace import damping_config, opspace, task_scales
from symosc.robot import RobotModel
from symosc.symbolic import SymbolicModel

#: Velocity (rad/s) below which the Coulomb friction estimate is smoothed.
COULOMB_SMOOTHING = 0.01
#: Default inner-loop gains: K (1/s) and α with K_I = α K (1/s²), see symosc verify.
DEFAULT_K = 100.0
DEFAULT_ALPHA = 0.5
#: Default outer period as a multiple of the robot's control period (inner rate).
DEFAULT_OUTER_MULTIPLE = 4


def build_mrosc(robot: RobotModel) -> ControllerSpec:
    """Generate-ready ``mrosc`` (roles ``outer_loop``, ``inner_loop``, ``opspace``)."""
    if len(robot.tasks) != 1:
        raise InputError(f"robot '{robot.name}': mrosc controls exactly one task, got {len(robot.tasks)}")
    prefix = identifier(f"{robot.name}_mrosc")

    scales = task_scales(robot)

    def drafts(sym: SymbolicModel) -> list[Draft]:
        ops = opspace(sym, scales=scales)
        return [*_loops(robot, sym, ops, prefix), opspace_draft(prefix, ops)]

    config = {"law": "mrosc", "tasks": [t.__dict__ for t in robot.tasks],
              "inner_dt": robot.control_dt, "outer_dt": DEFAULT_OUTER_MULTIPLE * robot.control_dt,
              "K": DEFAULT_K, "alpha": DEFAULT_ALPHA, **damping_config(scales)}
    return ControllerSpec(robot=robot, controller="mrosc", prefix=prefix,
                          functions=make_functions(robot, drafts), config=config)


def _loops(robot: RobotModel, sym: SymbolicModel, ops, prefix: str) -> tuple[Draft, Draft]:
    """The outer-loop (Vuong eqs. 25-27, 31-32) and inner-loop (eqs. 28-30) drafts."""
    nv = robot.nv
    tau_null, posture, posture_defaults = posture_torque(robot, sym)
    task, commands, rotation_status = task_inputs(sym, ops)
    null_in_task = ops.J_Minv(1, tau_null)  # J Â⁻¹ τ_null
    force = ops.Lambda_factor[0].solve(commands[0] - ops.dJdq[0] - null_in_task)
    ddq_d = ops.factor.solve(ca.mtimes(ops.J[0].T, force) + tau_null)
    outer = Draft(
        f"{prefix}_outer_loop", "outer_loop", state_inputs(sym) + task + posture,
        [("ddq_d", ddq_d, "desired joint acceleration q̈_d (rad/s²), Vuong eq. 25"),
         ("dq_d0", sym.dq, "q̇ at this outer sample, the start of q̇_d, Vuong eq. 30 (rad/s)"),
         ("status", ops.status + rotation_status, STATUS_DOC)],
        {**posture_defaults, **task_defaults(robot)})

    ddq_in, dq_d0 = ca.SX.sym("ddq_d", nv), ca.SX.sym("dq_d0", nv)
    elapsed, dt, z = ca.SX.sym("elapsed"), ca.SX.sym("dt"), ca.SX.sym("z", nv)
    K, K_I = ca.SX.sym("K", nv), ca.SX.sym("K_I", nv)
    f_v, f_c = ca.SX.sym("fv_hat", nv), ca.SX.sym("fc_hat", nv)
    dq_d = dq_d0 + elapsed * ddq_in
    u_q = ddq_in + K * (dq_d - sym.dq) + K_I * z
    friction = f_v * sym.dq + f_c * ca.tanh(sym.dq / COULOMB_SMOOTHING)
    tau = ca.mtimes(sym.M, u_q) + sym.h + friction
    inner = Draft(
        f"{prefix}_inner_loop", "inner_loop",
        state_inputs(sym) + [
            ("ddq_d", ddq_in, "q̈_d from the outer loop (rad/s²)"),
            ("dq_d0", dq_d0, "q̇ at the last outer sample (rad/s), Vuong eq. 30"),
            ("elapsed", elapsed, "time since the last outer sample (s), Vuong eq. 30"),
            ("z", z, "integral of q̇_d − q̇ (rad), Vuong eq. 29"),
            ("K", K, "inner velocity gain K (1/s), Vuong eq. 29"),
            ("K_I", K_I, "inner integral gain K_I (1/s²), Vuong eq. 29"),
            ("dt", dt, "inner-loop period (s), for the integral update"),
            ("fv_hat", f_v, "viscous friction estimate (N·m·s/rad), Vuong eq. 28"),
            ("fc_hat", f_c, "Coulomb friction estimate (N·m), Vuong eq. 28"),
        ],
        [("tau", tau, "joint torque command Γ (N·m), Vuong eq. 28"),
         ("z_next", z + dt * (dq_d - sym.dq), "updated integral of q̇_d − q̇ (rad)"),
         ("status", ca.SX(0), STATUS_DOC)],
        {"elapsed": [0.0], "z": np.zeros(nv), "K": np.full(nv, DEFAULT_K),
         "K_I": np.full(nv, DEFAULT_ALPHA * DEFAULT_K), "dt": [robot.control_dt],
         "fv_hat": np.zeros(nv), "fc_hat": np.zeros(nv)})
    return outer, inner
