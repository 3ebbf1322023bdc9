"""Controllers ``adm_pd``, ``adm_model``, ``adm_adaptive``, ``adm_sliding``: joint-space
admittance control on the orientation model (the admittance paper, Section 2).

The ``admittance`` function (:func:`symosc.admittance.admittance_draft`, eqs. (1)-(3),
(7), (11), (13), (15)) turns the operator's wrench into the joint reference q_r, q̇_r,
q̈_r; these laws make the joints follow it (q, q_r in rad, torques in N·m):

    adm_pd        τ = −K_p(q − q_r) − K_v(q̇ − q̇_r)                                 (6)
    adm_model     τ = M(q)(q̈_r − K_v(q̇ − q̇_r) − K_p(q − q_r)) + C(q, q̇)q̇ + G(q)    (16)
    adm_adaptive  Ω = (q̇ − q̇_r) + Λ(q − q_r)                                        (24)
                  τ = −K_s Ω + Y_g(q) Θ̂                                              (27)
                  dΘ̂/dt = −K_Θ⁻¹ Y_gᵀ Ω                                              (29)
    adm_sliding   τ = −K_s Ω − K_m sgn(Ω)                                            (33)

(16) is the paper's model-based law with the joint-space orientation model x = q, so
J = I and J̇ = 0. ``adm_pd`` has no gravity term: that is the paper's point (Section
4.1, the classical PD loses precision where the links carry gravity). In (27) the
adaptive term Y_{s1} Θ̂_{s1} is the gravity regressor Y_g(q) Θ̂ (eq. (17) at q̇ = q̈ = 0,
:func:`symosc.symbolic.regressor.gravity_regressor`), Θ̂ the per-body (m, m·c) estimate.

All gains are diagonal inputs with defaults from the paper's Tables 1-2
(:mod:`symosc.controllers.admittance_gains`). State is an input and the next state an
output, so the C stays stateless:

- ``adm_adaptive``: input ``theta_hat`` (p, default the nominal θ of the controller's
  model) → output ``theta_hat_next`` = Θ̂ − dt K_Θ⁻¹ Y_gᵀ Ω, the explicit Euler step of
  (29) over one control period ``dt`` (Θ̂ held constant during the period, as the torque
  is). Lyapunov's V̇ of (30) with the continuous update is −ΩᵀK_sΩ − ΩᵀY_{s2}Θ_{s2}; the
  Euler step changes V by that times dt plus ½ dt² ‖K_Θ⁻¹Y_gᵀΩ‖²_{K_Θ}, second order in dt.
- ``adm_sliding``: input ``phi`` (rad/s, default 0). φ = 0 is the paper's sgn(Ω_j)
  (sgn(0) = 0); φ > 0 replaces sgn(Ω_j) by the boundary layer sat(Ω_j / φ). The trade-off:
  inside |Ω_j| < φ the switching term is the linear gain K_m/φ, so the torque no longer
  chatters at the control rate, but Theorem 2's convergence Ω → 0 weakens to an ultimate
  band |Ω_j| ≲ φ (the disturbance k̄ is rejected only up to K_m|Ω_j|/φ there), and K_m/φ
  acts as extra damping whose discrete-time stability needs dt K_m/(φ M_jj) ≲ 2. φ ≤ 0 is
  read as 0.

The folders have roles ``tau``, ``admittance``, ``opspace`` (the robot's tasks), and for
``adm_adaptive`` and ``adm_model`` also ``regressor`` (Y_g, θ and their names in
meta.json). The robot needs an ``[admittance]`` table and nq = nv (no continuous or
floating joints: q_r = q_ref + S x_r is a vector of nv joint coordinates).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.controllers.admittance_gains import gains_config, paper_gains
from symosc.controllers.spec import (
    STATUS_DOC, ControllerSpec, Draft, identifier, make_functions, opspace_draft, state_inputs,
)
from symosc.errors import InputError
from symosc.opspace import damping_config, opspace, task_scales
from symosc.robot import RobotModel
from symosc.symbolic import SymbolicModel

JOINT_LAWS = ("adm_pd", "adm_model", "adm_adaptive", "adm_sliding")
#: Laws whose folder also has the gravity regressor (role ``regressor``).
REGRESSOR_LAWS = ("adm_model", "adm_adaptive")
#: Units and meaning of every diagonal gain input, by name.
GAIN_DOCS = {
    "adm_pd": {"Kp": "stiffness K_p (N·m/rad), eq. (6)", "Kv": "damping K_v (N·m·s/rad), eq. (6)"},
    "adm_model": {"Kp": "acceleration stiffness K_p of u_i (1/s²), eq. (16)",
                  "Kv": "acceleration damping K_v of u_i (1/s), eq. (16)"},
    "adm_adaptive": {"Lambda": "Λ of Ω = (q̇ − q̇_r) + Λ(q − q_r) (1/s), eq. (24)",
                     "Ks": "gain K_s of −K_s Ω (N·m·s/rad), eq. (27)",
                     "K_theta": "adaptation gain K_Θ per parameter (its inverse scales the update), eq. (29)"},
    "adm_sliding": {"Lambda": "Λ of Ω = (q̇ − q̇_r) + Λ(q − q_r) (1/s), eq. (24)",
                    "Ks": "gain K_s of −K_s Ω (N·m·s/rad), eq. (33)",
                    "Km": "sliding gain K_m (N·m), eq. (33)"},
}


def require_admittance(robot: RobotModel, controller: str):
    """The robot's :class:`~symosc.robot.AdmittanceSpec`.

    Raises:
        InputError: the robot has no ``[admittance]`` table, or nq ≠ nv.
    """
    if robot.admittance is None:
        raise InputError(f"robot '{robot.name}': controller '{controller}' needs an [admittance] table in its "
                         "robot.toml (mass, damping, stiffness, axes, joint_map)")
    if robot.nq != robot.nv:
        raise InputError(f"robot '{robot.name}': controller '{controller}' needs nq = nv (no continuous, "
                         f"ball or floating joints), got nq = {robot.nq}, nv = {robot.nv}")
    return robot.admittance


def gain_inputs(robot: RobotModel, law: str, docs: dict, sizes: dict) -> tuple[dict, list, dict]:
    """The diagonal gain inputs of ``law``: SX by name, (name, SX, doc) triples, defaults.

    ``sizes``: input name → its length (n joints, m rows or p parameters).
    """
    cells = paper_gains(robot.name, law)
    symbols = {name: ca.SX.sym(name, sizes[name]) for name in docs}
    inputs = [(name, symbols[name], f"diagonal {docs[name]}; default {cells[name].source}") for name in docs]
    defaults = {name: np.full(sizes[name], cells[name].value) for name in docs}
    return symbols, inputs, defaults


def switching(s: ca.SX, phi: ca.SX) -> ca.SX:
    """sgn(s) per component (sgn(0) = 0) for φ ≤ 0; the boundary layer sat(s/φ) for φ > 0."""
    layer = ca.fmin(ca.fmax(s / ca.if_else(phi > 0, phi, 1), -1), 1)
    return ca.if_else(phi > 0, layer, ca.sign(s))


def joint_reference_inputs(sym: SymbolicModel) -> tuple[list, ca.SX, ca.SX, ca.SX]:
    """Inputs ``q_r``, ``dq_r``, ``ddq_r`` (the admittance function's outputs) and their SX."""
    nv = sym.robot.nv
    q_r, dq_r, ddq_r = ca.SX.sym("q_r", nv), ca.SX.sym("dq_r", nv), ca.SX.sym("ddq_r", nv)
    inputs = [("q_r", q_r, "joint reference q_r (rad), from the admittance function, eq. (7)"),
              ("dq_r", dq_r, "joint reference velocity q̇_r (rad/s), from the admittance function"),
              ("ddq_r", ddq_r, "joint reference acceleration q̈_r (rad/s²), from the admittance function")]
    return inputs, q_r, dq_r, ddq_r


def joint_tau_draft(prefix: str, robot: RobotModel, sym: SymbolicModel, law: str) -> Draft:
    """The ``tau`` draft of a joint-space law (eqs. (6), (16), (24), (27), (29), (33))."""
    from symosc.symbolic.regressor import gravity_regressor  # it imports symosc.controllers.spec

    nv = robot.nv
    references, q_r, dq_r, ddq_r = joint_reference_inputs(sym)
    e, de = sym.q - q_r, sym.dq - dq_r  # rad, rad/s
    regressor = gravity_regressor(sym) if law == "adm_adaptive" else None
    p = len(regressor.theta) if regressor is not None else 0
    sizes = {"Kp": nv, "Kv": nv, "Lambda": nv, "Ks": nv, "Km": nv, "K_theta": p}
    K, inputs, defaults = gain_inputs(robot, law, GAIN_DOCS[law], sizes)
    outputs = []
    if law == "adm_pd":
        tau = -K["Kp"] * e - K["Kv"] * de
    elif law == "adm_model":
        tau = ca.mtimes(sym.M, ddq_r - K["Kv"] * de - K["Kp"] * e) + sym.h
    else:
        Omega = de + K["Lambda"] * e  # eq. (24), rad/s
        if law == "adm_adaptive":
            theta_hat, dt = ca.SX.sym("theta_hat", p), ca.SX.sym("dt")
            tau = -K["Ks"] * Omega + ca.mtimes(regressor.Yg, theta_hat)  # eq. (27)
            theta_next = theta_hat - dt * ca.mtimes(regressor.Yg.T, Omega) / K["K_theta"]  # eq. (29), Euler
            inputs += [("theta_hat", theta_hat, "gravity parameter estimate Θ̂ (per body m, m·c: kg, kg·m), "
                                                "in the order of meta.json theta_names, eq. (27)"),
                       ("dt", dt, "control period (s), the Euler step of eq. (29)")]
            defaults.update(theta_hat=np.asarray(regressor.theta, dtype=float), dt=[robot.control_dt])
            outputs.append(("theta_hat_next", theta_next, "Θ̂ after one control period, eq. (29) (explicit Euler)"))
        else:
            phi = ca.SX.sym("phi")
            tau = -K["Ks"] * Omega - K["Km"] * switching(Omega, phi)  # eq. (33)
            inputs.append(("phi", phi, "boundary layer φ (rad/s): 0 = the paper's sgn(Ω), > 0 = sat(Ω/φ)"))
            defaults["phi"] = [0.0]
    outputs = [("tau", tau, f"joint torque command (N·m), {law}")] + outputs + [("status", ca.SX(0), STATUS_DOC)]
    return Draft(f"{prefix}_tau", "tau", state_inputs(sym) + references + inputs, outputs, defaults)


def admittance_controller(robot: RobotModel, controller: str, tau_drafts, tasks=None,
                          config: dict | None = None) -> ControllerSpec:
    """A folder of roles ``tau`` (from ``tau_drafts(prefix, sym, ops)``), ``admittance``,
    ``opspace`` (of ``tasks``, default the robot's) and, for :data:`REGRESSOR_LAWS`,
    ``regressor``."""
    from symosc.admittance import admittance_draft  # both import symosc.controllers.spec
    from symosc.symbolic.regressor import regressor_draft

    prefix = identifier(f"{robot.name}_{controller}")
    tasks = tuple(robot.tasks if tasks is None else tasks)
    scales = task_scales(robot, tasks)

    def drafts(sym: SymbolicModel) -> list[Draft]:
        ops = opspace(sym, tasks=tasks, scales=scales)
        made = [*tau_drafts(prefix, sym, ops), admittance_draft(prefix, robot, robot.control_dt),
                opspace_draft(prefix, ops)]
        if controller in REGRESSOR_LAWS:
            made.append(regressor_draft(prefix, sym))
        return made

    settings = {"law": controller, "tasks": [task.__dict__ for task in tasks],
                "admittance": robot.admittance.__dict__, "control_dt": robot.control_dt,
                "gains": gains_config(robot.name, controller), **(config or {}), **damping_config(scales)}
    return ControllerSpec(robot=robot, controller=controller, prefix=prefix,
                          functions=make_functions(robot, drafts), config=settings)


def build_admittance_joint(robot: RobotModel, controller: str) -> ControllerSpec:
    """Generate-ready joint-space admittance controller ``controller`` (:data:`JOINT_LAWS`).

    Raises:
        InputError: no ``[admittance]`` table, or nq ≠ nv.
    """
    require_admittance(robot, controller)
    return admittance_controller(
        robot, controller, lambda prefix, sym, ops: [joint_tau_draft(prefix, robot, sym, controller)])
