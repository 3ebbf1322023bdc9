"""Controller ``tpfl``: task-priority feedback linearization (Basso & Pettersen, 002).

With the task errors y_i of the robot's tasks, Algorithm 1 and A, b, A⁻¹ of
:mod:`symosc.controllers.tpfl_form`:

    ǔ = Ǎ⁻¹ (μ̌ − b̌ + σ̈̌_d)                                  (Basso eqs. 71, 98)
    μ_i = −K_{p,i} y_i − K_{d,i} ẏ_i,  ẏ_i = J_i q̇ − σ̇_{d,i}    (Basso eqs. 77, 99)
    τ = Σ_i Ň_i Ĵ_iᵀ ǔ_i                                       (Basso eqs. 86, 92)

(a check mark is a kept-row mask E_i applied). τ is the generalized force: for a floating
base its first 6 rows are the base wrench (force, moment; the axes of the free flyer's
velocity, base-link axes), then the joint torques. With compatible tasks (all E_i = 1)
the law is the Sentis–Khatib law (20)-(25) (Basso Sec. 4.2, tested).

Task errors y_i = σ_i − σ_{d,i} and their Jacobians J_i = ∂y_i/∂q (nv columns):

- ``pose`` (Basso eq. 91): y = (R_dᵀ (p − p_d), log(R_dᵀ R)∨) with J = (R_dᵀ J_p,
  J_l(φ)⁻¹ R_dᵀ J_ω), φ = log(R_dᵀ R), since d/dt Exp(φ) = [J_l(φ) φ̇]× Exp(φ) with the
  left Jacobian J_l of SO(3); J̇q̇ adds (d/dt J_l⁻¹) R_dᵀ ω. J_l⁻¹ stays bounded up to
  ‖φ‖ = π, where y_1 itself jumps (the branch of log; the paper's exception
  tr(R_dᵀ R) = −1). ``orientation``: the angular rows.
- ``position``: y = p − p_d (m, world), J = J_p.
- ``joints``: y = θ − θ_d (q ⊖ neutral, :func:`~symosc.controllers.osc.configuration_error`
  with a free-flyer root), J = the selection rows, J̇q̇ = 0.

R_d, p_d, θ_d are inputs (held constant by the paper's analysis: ẏ = J q̇ exactly then);
``v<i>_d`` and ``a<i>_d`` are σ̇_{d,i} and σ̈_{d,i} in the coordinates of y_i.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from symosc.controllers.osc import NOT_ROTATION_BIT, configuration_error
from symosc.controllers.spec import (
    STATUS_DOC, ControllerSpec, Draft, identifier, make_functions, state_inputs,
)
from symosc.controllers.tpfl_form import RANK_TOLERANCE, feedback_form
from symosc.errors import InputError
from symosc.opspace import damping_config, damping_thresholds, task_scales
from symosc.robot import RobotModel, Task
from symosc.symbolic import SymbolicModel
from symosc.symbolic.rotation import log3, not_rotation

#: Below this ‖φ‖² (rad²) the coefficient of [φ]×² in J_l(φ)⁻¹ is its series
#: 1/12 + θ²/720 + θ⁴/30240 (truncation < 1e-18); above, the closed form loses at most
#: ~eps/θ² ≈ 2e-12 of it.
SERIES_ANGLE2 = 1e-4
#: Floor of sin‖φ‖ in J_l(φ)⁻¹: at ‖φ‖ = π (tr(R_dᵀ R) = −1) (1 + cos θ)/sin θ = cot(θ/2)
#: is 0/0 but tends to 0, so the coefficient tends to 1/π²; the floor keeps it finite there
#: (measured on aiauv at ‖φ‖ = π, π − 1e−9, π − 1e−5: |τ|max 462, 449, 456, finite).
SIN_FLOOR = 1e-12


def skew(x: ca.SX) -> ca.SX:
    """[x]× of a 3-vector."""
    return ca.vertcat(ca.horzcat(0, -x[2], x[1]), ca.horzcat(x[2], 0, -x[0]), ca.horzcat(-x[1], x[0], 0))


def left_jacobian_inverse(phi: ca.SX) -> ca.SX:
    """J_l(φ)⁻¹ = I − ½[φ]× + (1/θ² − (1 + cos θ)/(2θ sin θ)) [φ]×², θ = ‖φ‖ (SO(3))."""
    t2 = ca.sumsqr(phi)
    t = ca.sqrt(ca.fmax(t2, SERIES_ANGLE2))
    closed = 1 / (t * t) - (1 + ca.cos(t)) / (2 * t * ca.fmax(ca.sin(t), SIN_FLOOR))
    series = 1.0 / 12 + t2 / 720 + t2 * t2 / 30240
    K = skew(phi)
    return ca.SX.eye(3) - 0.5 * K + ca.if_else(t2 > SERIES_ANGLE2, closed, series) * ca.mtimes(K, K)


def _log_jacobian(phi: ca.SX, rate: ca.SX) -> tuple[ca.SX, ca.SX]:
    """J_l(φ)⁻¹ and its time derivative along φ̇ = J_l(φ)⁻¹ ``rate`` (``rate`` = R_dᵀ ω)."""
    s = ca.SX.sym("phi", 3)
    w = ca.SX.sym("rate", 3)
    J_inv = left_jacobian_inverse(s)
    derivative = ca.reshape(ca.jtimes(ca.vec(J_inv), s, ca.mtimes(J_inv, w)), 3, 3)
    derivative = ca.substitute(derivative, ca.vertcat(s, w), ca.vertcat(phi, rate))
    return ca.substitute(J_inv, s, phi), derivative


def task_error(sym: SymbolicModel, task: Task, i: int):
    """y_i, J_i, J̇_i q̇ of one task and its reference inputs (see the module docstring).

    Returns:
        ``(inputs, y, J, dJdq, not_rotation)``: (name, SX, doc) reference inputs, the SX
        error, Jacobian, J̇q̇, and 1 if a rotation input is not a rotation (else 0).

    Raises:
        InputError: an ``euler`` task (tpfl takes pose, position, orientation, joints).
    """
    rows = list(task.rows)
    if task.kind == "joints":
        neutral = ca.SX(ca.DM(pin.neutral(sym.robot.model)))
        theta = configuration_error(sym.robot, sym.q, neutral, free_flyer=True)[rows]
        x_d = ca.SX.sym(f"x{i}_d", task.dim)
        J = ca.SX.zeros(task.dim, sym.robot.nv)
        for r, column in enumerate(rows):
            J[r, column] = 1
        inputs = [(f"x{i}_d", x_d, f"task {i}: desired joint positions θ_d (rad or m)")]
        return inputs, theta - x_d, J, ca.SX.zeros(task.dim, 1), ca.SX(0)
    if task.kind == "euler":
        raise InputError(f"task '{task.name}': controller tpfl does not take euler tasks "
                         "(pose, position, orientation or joints)")
    R, p = sym.frame_placement(task.frame)
    Jg, dJg = sym.frame_jacobian(task.frame), sym.frame_dJdq(task.frame)
    y, J, dJdq = ca.SX.zeros(6, 1), ca.SX.zeros(6, sym.robot.nv), ca.SX.zeros(6, 1)
    inputs, flag = [], ca.SX(0)
    R_d = ca.SX.sym(f"R{i}_d", 3, 3) if task.has_orientation else ca.SX.eye(3)
    if task.has_position:
        x_d = ca.SX.sym(f"x{i}_d", 3)
        inputs.append((f"x{i}_d", x_d, f"task {i}: desired position p_d of frame '{task.frame}' (m, world)"))
        # Basso eq. (91): the position error in the desired frame (world axes without R_d)
        y[0:3] = ca.mtimes(R_d.T, p - x_d)
        J[0:3, :] = ca.mtimes(R_d.T, Jg[0:3, :])
        dJdq[0:3] = ca.mtimes(R_d.T, dJg[0:3])
    if task.has_orientation:
        inputs.append((f"R{i}_d", R_d, f"task {i}: desired rotation R_d of frame '{task.frame}' "
                       "(world, column-major)"))
        flag = not_rotation(R_d)
        phi = log3(ca.mtimes(R_d.T, R))  # Basso eq. (91), rad, desired-frame axes
        rate = ca.mtimes(R_d.T, ca.mtimes(Jg[3:6, :], sym.dq))  # R_dᵀ ω
        J_inv, dJ_inv = _log_jacobian(phi, rate)
        y[3:6] = phi
        J[3:6, :] = ca.mtimes(J_inv, ca.mtimes(R_d.T, Jg[3:6, :]))
        dJdq[3:6] = ca.mtimes(J_inv, ca.mtimes(R_d.T, dJg[3:6])) + ca.mtimes(dJ_inv, rate)
    return inputs, y[rows], J[rows, :], dJdq[rows], flag


def tpfl_defaults(tasks) -> dict:
    """Gains K_p, K_d of each task (robot.toml) and zero σ̇_d, σ̈_d."""
    defaults = {}
    for i, task in enumerate(tasks, start=1):
        defaults.update({f"Kp{i}": task.kp, f"Kd{i}": task.kd,
                         f"v{i}_d": np.zeros(task.dim), f"a{i}_d": np.zeros(task.dim)})
    return defaults


def build_tpfl(robot: RobotModel, tasks: tuple[Task, ...] | None = None,
               rank_tolerance: float = RANK_TOLERANCE) -> ControllerSpec:
    """Generate-ready ``tpfl`` controller (roles ``tau`` and ``opspace``).

    Args:
        robot: the robot (its symbolic model, with hydrodynamics if it has a hydro.toml).
        tasks: tasks in priority order (default: the robot's, e.g. aiauv's ee pose, base
            position and joint regulation of Basso Sec. 5).
        rank_tolerance: Algorithm 1's relative rank threshold (step 2; default
            :data:`~symosc.controllers.tpfl_form.RANK_TOLERANCE`).

    The ``opspace`` function takes the state and the references (the task errors and
    their Jacobians depend on R_d) and returns per task y<i>, J<i>, dJdq<i>, E<i>, and A,
    b, A_inv, status.
    """
    tasks = tuple(tasks if tasks is not None else robot.tasks)
    prefix = identifier(f"{robot.name}_tpfl")
    scales = task_scales(robot, tasks)
    thresholds = damping_thresholds(scales)

    def drafts(sym: SymbolicModel) -> list[Draft]:
        poses, references, gains, ys, Js, dJdqs, mus = [], [], [], [], [], [], []
        not_rotations = ca.SX(0)
        for i, task in enumerate(tasks, start=1):
            inputs, y, J, dJdq, flag = task_error(sym, task, i)
            m = task.dim
            v_d, a_d = ca.SX.sym(f"v{i}_d", m), ca.SX.sym(f"a{i}_d", m)
            Kp, Kd = ca.SX.sym(f"Kp{i}", m), ca.SX.sym(f"Kd{i}", m)
            poses += inputs
            references += inputs + [(f"v{i}_d", v_d, f"task {i}: σ̇_d, rate of the reference in y_{i}'s coordinates"),
                                    (f"a{i}_d", a_d, f"task {i}: σ̈_d, Basso eq. (71)")]
            gains += [(f"Kp{i}", Kp, f"task {i}: diagonal K_p (1/s²), Basso eq. (77)"),
                      (f"Kd{i}", Kd, f"task {i}: diagonal K_d (1/s), Basso eq. (77)")]
            dy = ca.mtimes(J, sym.dq) - v_d
            mus.append(-Kp * y - Kd * dy + a_d)  # μ_i + σ̈_{d,i}, eq. (77)
            not_rotations = ca.logic_or(not_rotations, flag)
            ys.append(y)
            Js.append(J)
            dJdqs.append(dJdq)
        form = feedback_form(sym, Js, dJdqs, thresholds, rank_tolerance)
        E = ca.vertcat(*form.E)
        u = ca.mtimes(form.A_inv, E * ca.vertcat(*mus) - form.b)  # eqs. (71), (98)
        status = form.damped + NOT_ROTATION_BIT * not_rotations
        tau = [("tau", form.torque(u), "generalized force τ (base wrench N, N·m; joint torques N·m), "
                "Basso eq. (86)"), ("status", status, STATUS_DOC)]
        outputs = []
        for i, task in enumerate(tasks, start=1):
            what = f"task {i} '{task.name}' ({task.kind}, rows {list(task.rows)})"
            outputs += [(f"y{i}", ys[i - 1], f"task error y_{i} of {what}, Basso eqs. (39), (91)"),
                        (f"J{i}", Js[i - 1], f"Jacobian ∂y_{i}/∂q of {what} (nv columns)"),
                        (f"dJdq{i}", dJdqs[i - 1], f"dJ_{i}/dt dq of {what}"),
                        (f"E{i}", form.E[i - 1], f"kept-row mask E_{i} (1 kept, 0 dropped), Algorithm 1")]
        outputs += [("A", form.A, "Ǎ (Σm_i square; identity at dropped rows), Basso eqs. (66), (97)"),
                    ("b", form.b, "b̌ (0 at dropped rows), Basso eqs. (65), (97)"),
                    ("A_inv", form.A_inv, "Ǎ⁻¹ in closed form, Basso eqs. (73)-(74)"),
                    ("status", status, STATUS_DOC)]
        state = state_inputs(sym)
        defaults = tpfl_defaults(tasks)
        return [Draft(f"{prefix}_tau", "tau", state + references + gains, tau, defaults),
                Draft(f"{prefix}_opspace", "opspace", state + poses, outputs)]

    functions = make_functions(robot, drafts)
    return ControllerSpec(robot=robot, controller="tpfl", prefix=prefix, functions=functions,
                          config={"law": "tpfl", "tasks": [task.__dict__ for task in tasks],
                                  "rank_tolerance": rank_tolerance, **damping_config(scales)})
