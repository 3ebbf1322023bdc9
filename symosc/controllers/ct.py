"""Controller ``ct_joint``: joint-space PD computed torque with gravity (Vuong eq. 6).

    Γ = Â(q̈_d + K_v(q̇_d − q̇) + K_p(q_d ⊖ q)) + Ĉ + ĝ          (Vuong eq. 6)

with Â, Ĉ q̇ + ĝ = ĥ the controller's model (the robot it is generated from, which may be
a perturbed copy of the plant, Vuong eqs. 22-23), tracking references q_d(t), q̇_d, q̈_d.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.controllers.osc import configuration_error
from symosc.controllers.spec import (
    STATUS_DOC, ControllerSpec, Draft, identifier, make_functions, opspace_draft, state_inputs,
)
from symosc.opspace import damping_config, opspace, task_scales
from symosc.robot import RobotModel
from symosc.symbolic import SymbolicModel


def build_ct_joint(robot: RobotModel) -> ControllerSpec:
    """Generate-ready ``ct_joint`` controller (roles ``tau`` and ``opspace``)."""
    prefix = identifier(f"{robot.name}_ct_joint")
    nq, nv = robot.nq, robot.nv
    # Default gains: the first task's bandwidth w (kp = w², kd = 2w) on every joint.
    w = float(np.sqrt(np.mean(robot.tasks[0].kp)))
    defaults = {"dq_d": np.zeros(nv), "ddq_d": np.zeros(nv), "kp": np.full(nv, w * w), "kd": np.full(nv, 2 * w)}

    scales = task_scales(robot)

    def drafts(sym: SymbolicModel) -> list[Draft]:
        q_d, dq_d, ddq_d = ca.SX.sym("q_d", nq), ca.SX.sym("dq_d", nv), ca.SX.sym("ddq_d", nv)
        kp, kd = ca.SX.sym("kp", nv), ca.SX.sym("kd", nv)
        u = ddq_d + kd * (dq_d - sym.dq) - kp * configuration_error(robot, sym.q, q_d)
        tau = ca.mtimes(sym.M, u) + sym.h
        inputs = state_inputs(sym) + [
            ("q_d", q_d, "desired joint configuration (rad or m)"),
            ("dq_d", dq_d, "desired joint velocity (rad/s or m/s)"),
            ("ddq_d", ddq_d, "desired joint acceleration (rad/s² or m/s²)"),
            ("kp", kp, "diagonal stiffness k_pq (1/s²), Vuong eq. 6"),
            ("kd", kd, "diagonal damping k_vq (1/s), Vuong eq. 6"),
        ]
        return [Draft(f"{prefix}_tau", "tau", inputs, [("tau", tau, "joint torque command (N·m or N)"),
                                                           ("status", ca.SX(0), STATUS_DOC)], defaults),
                opspace_draft(prefix, opspace(sym, scales=scales))]

    return ControllerSpec(robot=robot, controller="ct_joint", prefix=prefix, functions=make_functions(robot, drafts),
                          config={"law": "ct_joint", "default_w": w, **damping_config(scales)})
