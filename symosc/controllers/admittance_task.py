"""Controllers ``adm_task_model``, ``adm_task_pid``, ``adm_twisting``: task-space admittance
control on end-effector orientations (the admittance paper, Section 3).

x is the kept angles of an Euler task of the handle frame (rad), x_r, ẋ_r, ẍ_r its
reference from the ``admittance`` function (inputs ``O_r``, ``dO_r``, ``ddO_r``, the kept
rows of its O_r = C q_r + d), e = x − x_r:

    adm_task_model  u_x = ẍ_r − K_v(ẋ − ẋ_r) − K_p e                                   (50)
                    f = M_x u_x + C_x ẋ + G_x = Λ u_x + μ + p                          (37), (50)
                    τ = J_aᵀ f + N(g + τ_null)                                         (38)
    adm_task_pid    Ω_x = (ẋ − ẋ_r) + Λ e − ξ,   f = −K_s Ω_x,   ξ̇ = K_i e,   τ = Ĵᵀ f   (51)-(52)
    adm_twisting    Ω_x = (ẋ − ẋ_r) + Λ e
                    f = −K_s Ω_x − k_1 |Ω_x|^{1/2} sgn(Ω_x) + ξ,   ξ̇ = −k_2 sgn(Ω_x)   (53)

**Orientation models** (x, its Jacobian Ĵ and ẋ = Ĵ q̇):

- ``"euler"``: x = O(q), the Euler angles of the handle frame from forward kinematics,
  Ĵ = J_aω = T(O)⁻¹ J_gω (eq. (39), :func:`symosc.symbolic.euler.analytic_jacobian`);
  e is wrapped to (−π, π]; the ``tau`` status carries bit 16 where T(O) is singular.
- ``"linear"``: the paper's simplified model x = C q + d with the constant Ĵ = C (eqs.
  (8)-(10), (40)-(49)); C and d are the kept rows of ``[admittance] orientation_matrix``
  and ``orientation_offset`` (d = 0 if not given); the status has no Euler bit.

``adm_task_model`` is the model-based baseline and always uses ``"euler"``: Λ, μ, p are
those of the Euler task (:mod:`symosc.opspace`), with the posture torque τ_null of Vuong
eqs. (31)-(32) in the null space of redundant robots (exo4: 3 rows, 4 joints) through
:func:`symosc.controllers.osc.single_task_torque`. ``adm_task_pid`` and ``adm_twisting``
default to ``"linear"`` (the paper's method); a robot.toml or ``--config`` file selects
``"euler"`` with ``[admittance] task_model = "euler"`` (``"linear"`` with adm_task_model
is refused).

**The Euler task**: the robot's first task of kind ``euler``; else one built on the
``[admittance]`` handle frame, convention ``xyz`` (the paper's α, β, γ), with the
components of the robot's orientation task on that frame (pantilt: β, γ; exo4: α, β,
γ); else an InputError.

**Readings of the paper.**

- (53) writes ‖Ω_x‖^{1/2} sgn(Ω_x); Tables 3-4 give diagonal k_1, k_2 and Theorem 3's
  proof is scalar (ζ = [|Ω|^{1/2} sgn(Ω), ξ], P and Q are 2×2). Implemented per component:
  f_j = −K_s,j Ω_j − k_1,j |Ω_j|^{1/2} sgn(Ω_j) + ξ_j, ξ̇_j = −k_2,j sgn(Ω_j), the
  super-twisting algorithm whose scalar analysis Theorem 3 is; the norm form would couple
  the rows and is not what the proof covers. sgn(0) = 0.
- (51) as printed subtracts ξ from Ω_x with ξ̇ = K_i e, so f = −K_s(ė + Λe) + K_s K_i ∫e:
  positive feedback of the integral. For a row with inertia m the linearised loop is
  m s³ + K_s s² + K_s Λ s − K_s K_i, whose constant term is negative: one real unstable
  root, ≈ K_i/Λ for small K_i (Table 3's K_i = 0.15, Λ = 90: 1.7e-3 1/s, a 600 s time
  constant, invisible in a short run). Implemented as printed with the paper's gains as
  defaults; a negative ``Ki`` input gives the conventional, stabilising integral.

State: input ``xi`` (m) → output ``xi_next`` = ξ + dt ξ̇ (explicit Euler over the control
period ``dt``). Folders: roles ``tau``, ``admittance`` and ``opspace`` (of the Euler
task: ``O1``, ``Ja1``, ``dJadq1``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.controllers.admittance import admittance_controller, gain_inputs, require_admittance
from symosc.controllers.osc import posture_torque, single_task_torque
from symosc.controllers.spec import STATUS_DOC, Draft, state_inputs
from symosc.errors import InputError
from symosc.robot import RobotModel, Task
from symosc.symbolic import SymbolicModel
from symosc.symbolic.euler import EULER_SINGULAR_BIT

TASK_LAWS = ("adm_task_model", "adm_task_pid", "adm_twisting")
#: Each law's orientation model when ``[admittance] task_model`` is not given.
DEFAULT_TASK_MODEL = {"adm_task_model": "euler", "adm_task_pid": "linear", "adm_twisting": "linear"}
#: Units and meaning of every diagonal gain input, by name.
GAIN_DOCS = {
    "adm_task_model": {"Kp": "stiffness K_p of u_x (1/s²), eq. (50)", "Kv": "damping K_v of u_x (1/s), eq. (50)"},
    "adm_task_pid": {"Lambda": "Λ of Ω_x (1/s), eq. (51)",
                     "Ks": "gain K_s of f = −K_s Ω_x (N·m·s/rad), eq. (51)",
                     "Ki": "integral gain K_i of ξ̇ = K_i e (1/s), eq. (51)"},
    "adm_twisting": {"Lambda": "Λ of Ω_x (1/s), eq. (53)", "Ks": "gain K_s of −K_s Ω_x (N·m·s/rad), eq. (53)",
                     "k1": "super-twisting gain k_1 (N·m/(rad/s)^½), eq. (53)",
                     "k2": "super-twisting gain k_2 of ξ̇ = −k_2 sgn(Ω_x) (N·m/s), eq. (53)"},
}


def task_model(robot: RobotModel, controller: str) -> str:
    """The orientation model of ``controller``: ``[admittance] task_model`` or the law's default.

    Raises:
        InputError: ``"linear"`` asked of adm_task_model, or ``"linear"`` without
            ``[admittance] orientation_matrix``.
    """
    chosen = robot.admittance.task_model or DEFAULT_TASK_MODEL[controller]
    if controller == "adm_task_model" and chosen != "euler":
        raise InputError(f"robot '{robot.name}': field admittance.task_model: adm_task_model is model-based "
                         f"and uses the 'euler' model, got '{chosen}'")
    if chosen == "linear" and robot.admittance.orientation_matrix is None:
        raise InputError(f"robot '{robot.name}': controller '{controller}' with the 'linear' orientation model "
                         "needs [admittance] orientation_matrix (or task_model = \"euler\")")
    return chosen


def euler_task(robot: RobotModel, controller: str) -> Task:
    """The Euler task of the task-space laws (see the module docstring).

    Raises:
        InputError: no euler task and no orientation task on the handle frame.
    """
    for task in robot.tasks:
        if task.kind == "euler":
            return task
    handle = robot.admittance.handle
    for task in robot.tasks:
        if task.kind != "joints" and task.frame == handle and task.has_orientation:
            keep = [k for k, row in enumerate(task.rows) if row >= 3]
            return Task(name=f"{handle}_euler", kind="euler", frame=handle,
                        rows=tuple(task.rows[k] - 3 for k in keep), kp=tuple(task.kp[k] for k in keep),
                        kd=tuple(task.kd[k] for k in keep), convention="xyz")
    raise InputError(f"robot '{robot.name}': controller '{controller}' needs a task of kind 'euler' or an "
                     f"orientation task on the [admittance] handle frame '{handle}'")


def _orientation(robot: RobotModel, sym: SymbolicModel, ops, task: Task, model: str):
    """x, Ĵ, the error map and the singular flag (0/1) of the orientation ``model``."""
    rows = list(task.rows)
    if model == "euler":
        euler = ops.euler[0]  # the Euler rows of the opspace task, eq. (39)
        return euler.O[rows], euler.Ja[rows, :], _wrapped, euler.singular
    spec = robot.admittance
    C = ca.DM(np.asarray(spec.orientation_matrix, dtype=float)[rows, :])
    x = ca.mtimes(C, sym.q) + ca.DM(np.asarray(spec.orientation_offset, dtype=float)[rows])
    return x, ca.SX(C), _plain, ca.SX(0)


def _wrapped(e: ca.SX) -> ca.SX:
    """An angle difference wrapped to (−π, π] (rad)."""
    return ca.atan2(ca.sin(e), ca.cos(e))


def _plain(e: ca.SX) -> ca.SX:
    """The difference of the linear model's coordinates, unwrapped (rad)."""
    return e


def task_tau_draft(prefix: str, robot: RobotModel, sym: SymbolicModel, ops, task: Task, law: str,
                   model: str) -> Draft:
    """The ``tau`` draft of a task-space law (eqs. (38), (50), (51)-(53))."""
    m = task.dim
    O_r, dO_r, ddO_r = ca.SX.sym("O_r", m), ca.SX.sym("dO_r", m), ca.SX.sym("ddO_r", m)
    what = f"kept rows {list(task.rows)} of (α, β, γ) of frame '{task.frame}' ({task.convention})"
    references = [("O_r", O_r, f"orientation reference x_r (rad), {what}, from the admittance function"),
                  ("dO_r", dO_r, f"reference rate ẋ_r (rad/s), {what}"),
                  ("ddO_r", ddO_r, f"reference acceleration ẍ_r (rad/s²), {what}")]
    x, J, wrap, singular = _orientation(robot, sym, ops, task, model)
    e, de = wrap(x - O_r), ca.mtimes(J, sym.dq) - dO_r  # rad, rad/s
    K, inputs, defaults = gain_inputs(robot, law, GAIN_DOCS[law], {name: m for name in GAIN_DOCS[law]})
    outputs = []
    if law == "adm_task_model":
        tau_null, posture, posture_defaults = posture_torque(robot, sym)
        u = ddO_r - K["Kv"] * de - K["Kp"] * e  # eq. (50), rad/s²
        tau = single_task_torque(sym, ops, u, tau_null)  # J_aᵀ(Λu + μ + p) + N_2(g + τ_null)
        inputs += posture
        defaults.update(posture_defaults)
        status = ops.status  # bit 1 damped Λ, bit 16 singular Euler rows
    else:
        xi, dt = ca.SX.sym("xi", m), ca.SX.sym("dt")
        if law == "adm_task_pid":
            Omega = de + K["Lambda"] * e - xi  # eq. (51)
            force = -K["Ks"] * Omega
            xi_next = xi + dt * K["Ki"] * e
            xi_doc = "integral state ξ (rad/s), eq. (51)"
        else:
            Omega = de + K["Lambda"] * e  # eq. (53)
            sgn = ca.sign(Omega)
            force = -K["Ks"] * Omega - K["k1"] * ca.sqrt(ca.fabs(Omega)) * sgn + xi
            xi_next = xi - dt * K["k2"] * sgn
            xi_doc = "super-twisting state ξ (N·m), eq. (53)"
        tau = ca.mtimes(J.T, force)  # eq. (38) with Ĵ
        inputs += [("xi", xi, xi_doc), ("dt", dt, "control period (s), the Euler step of ξ")]
        defaults.update(xi=np.zeros(m), dt=[robot.control_dt])
        outputs.append(("xi_next", xi_next, "ξ after one control period (explicit Euler)"))
        status = EULER_SINGULAR_BIT * singular
    outputs = ([("tau", tau, f"joint torque command (N·m), {law}, '{model}' orientation model")] + outputs
               + [("status", status, STATUS_DOC)])
    return Draft(f"{prefix}_tau", "tau", state_inputs(sym) + references + inputs, outputs, defaults)


def build_admittance_task(robot: RobotModel, controller: str):
    """Generate-ready task-space admittance controller ``controller`` (:data:`TASK_LAWS`).

    Raises:
        InputError: no ``[admittance]`` table, nq ≠ nv, no Euler task, or an orientation
            model the robot cannot give (see :func:`task_model`).
    """
    require_admittance(robot, controller)
    model = task_model(robot, controller)
    task = euler_task(robot, controller)

    def tau_drafts(prefix, sym, ops):
        return [task_tau_draft(prefix, robot, sym, ops, task, controller, model)]

    return admittance_controller(robot, controller, tau_drafts, tasks=(task,), config={"task_model": model})
