"""Stage 3: :class:`SymbolicModel` + tasks → :class:`OpspaceModel`.

For tasks i = 1..k in priority order (Basso & Pettersen, eqs. 11-19; Sentis & Khatib):

- Λ_i = (J_i M⁻¹ N_i J_iᵀ)⁻¹                      (Basso eq. 17)
- J̄_i = M⁻¹ N_i J_iᵀ Λ_i                           (Basso eq. 18 for the projected task;
  equal to eq. 16 for i = 1, and J_i J̄_i = I)
- N_1 = I, N_{i+1} = (I − N_i J_iᵀ J̄_iᵀ) N_i        (Basso eq. 19; torque-space projectors,
  J_j M⁻¹ N_i = 0 for j < i)
- μ_i = Λ_i (J_i M⁻¹ C q̇ − J̇_i q̇)                 (Basso eq. 24, "d_i")
- p_i = Λ_i J_i M⁻¹ g                              (Basso eq. 25)
- stacked projected Jacobian J̃ = [J_i N_iᵀ] and its inverse [J̄_1 … J̄_k]
  (Wu, Ott, Dietrich eqs. 5-6: J̃_i^{M+} equals J̄_i above).

For one task these are Khatib's Λ, μ, p, J̄ and N = I − Jᵀ J̄ᵀ. M is factored along the
kinematic tree (:func:`symosc.linalg.tree_ldl`); Λ_i by a dense LDLᵀ of Λ_i⁻¹ whose
pivots are damped near singularities (:func:`symosc.linalg.spd_ldl`), with the thresholds
t_j = ε s_j of :func:`damping_thresholds`: s_j = the largest (J_i M⁻¹ J_iᵀ)_jj over the
joint-limit box (:func:`task_scales`, a robot constant), ε = :data:`TASK_DAMPING`.

An ``euler`` task's J_i is the analytic Jacobian of its kept Euler angles, J_aω = T(O)⁻¹
J_gω (admittance paper eq. 39), and J̇_i q̇ = J̇_aω q̇ (:mod:`symosc.symbolic.euler`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.linalg import DenseFactor, TreeFactor, dof_parents, spd_ldl, tree_ldl
from symosc.robot import RobotModel, Task
from symosc.symbolic import SymbolicModel
from symosc.symbolic.euler import EulerRows, analytic_jacobian, euler_angles, inverse_rate_map, singular_status


#: ε = λ₀²: a pivot d_j of Λ_i⁻¹ below ε s_j is damped (:func:`symosc.linalg.spd_ldl`).
#: Measured (numpy on Pinocchio, the states of 20000 seeded draws with cond(J) < 50 per
#: robot, 2000 for arm1 and pantilt): min d_j / s_j = 1.0e-5 (PA10: its light wrist
#: makes s_j of the angular rows 5.2e3 /(kg·m²), while rotating about an axis that
#: needs the heavy arm gives a small d_j), 1.9e-4 (exo4), 4.0e-4 (UR5), 1.6e-3
#: (g1_upper), 1.9e-3 (Panda), 0.048 (arm1), 0.094 (pantilt). ε = 1e-6 leaves these
#: regular states untouched with a margin of 10; ε = 1e-4 would damp regular PA10 and
#: exo4 states.
TASK_DAMPING = 1e-6
#: Seeded samples of the joint-limit box for :func:`task_scales`.
SCALE_SAMPLES = 1000
SCALE_SEED = 0


def _box_configuration(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    """A configuration uniform in the joint-limit box (limits clipped to ±π rad or ±π m)."""
    lower = np.clip(model.lowerPositionLimit, -np.pi, np.pi)
    upper = np.clip(model.upperPositionLimit, -np.pi, np.pi)
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        iq, nq_j, nv_j = model.idx_qs[j], model.nqs[j], model.nvs[j]
        if nq_j == nv_j:  # revolute, prismatic, planar translations: uniform in the box
            q[iq:iq + nq_j] = rng.uniform(lower[iq:iq + nq_j], upper[iq:iq + nq_j])
        elif nq_j == 2:  # continuous joint (cos θ, sin θ), θ uniform
            angle = rng.uniform(-np.pi, np.pi)
            q[iq:iq + 2] = np.cos(angle), np.sin(angle)
        else:  # free flyer / spherical: translation in the box, uniform unit quaternion
            quaternion = rng.standard_normal(4)
            q[iq + nq_j - 4:iq + nq_j] = quaternion / np.linalg.norm(quaternion)
            q[iq:iq + nq_j - 4] = rng.uniform(lower[iq:iq + nq_j - 4], upper[iq:iq + nq_j - 4])
    return q


@lru_cache(maxsize=None)
def _scale_rate_map(convention: str) -> ca.Function:
    """R ↦ T(O(R))⁻¹ with its divisor (cos β or sin β, in [0, 1]) set to 1, for
    :func:`task_scales`."""
    R = ca.SX.sym("R", 3, 3)
    T_inv, _ = inverse_rate_map(euler_angles(R, convention), convention, floor=1.0)
    return ca.Function("scale_rate_map", [R], [T_inv])


def _numeric_jacobian(model: pin.Model, data: pin.Data, task: Task) -> np.ndarray:
    """The task's J at the configuration of ``data`` (frame origin, world axes; or joint
    rows); for an ``euler`` task T⁻¹ J_gω with the 1/cos β (1/sin β) factor of T⁻¹ set to 1."""
    if task.kind == "joints":
        return np.eye(model.nv)[list(task.rows)]
    frame = model.getFrameId(task.frame)
    J = np.reshape(pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED), (6, model.nv))
    if task.kind == "euler":
        J = np.asarray(_scale_rate_map(task.convention)(data.oMf[frame].rotation)) @ J[3:6]
    return J[list(task.rows)]


def task_scales(robot: RobotModel, tasks: tuple[Task, ...] | None = None) -> tuple[tuple[float, ...], ...]:
    """Per task i and row j, s_ij = max over the joint-limit box of (J_i M⁻¹ J_iᵀ)_jj.

    A robot constant, by seeded sampling: :data:`SCALE_SAMPLES` configurations uniform in
    the box (seed :data:`SCALE_SEED`), numpy on Pinocchio's M (CRBA, armature included)
    and frame Jacobians. Rounded up to 3 significant digits, so the generated code does
    not depend on the last bits of the sampling. The unprojected J_i M⁻¹ J_iᵀ is used for
    every priority level (the projected Λ_i⁻¹ = J_i M⁻¹ N_i J_iᵀ is smaller).
    Units: m²/kg for position rows, 1/(kg·m²) for angular rows.

    ``euler`` tasks: their rows are scaled with T⁻¹ whose 1/cos β (xyz) or 1/sin β (zyz)
    factor is set to 1, its smallest value. The true J_aω grows like 1/cos β near the
    representation singularity, and its sup over a box that reaches it would be ~1/tol²
    = 1e6 times the regular scale: the thresholds ε s_ij would then damp regular states.
    With the factor at 1, the pivots of Λ_i⁻¹ of J_aω are at least those of this scale,
    so damping still answers only to kinematic singularities of J_gω.

    Raises:
        InputError: a task row that no configuration in the box can move (s_ij = 0).
    """
    model = robot.model
    tasks = tuple(tasks if tasks is not None else robot.tasks)
    data = model.createData()
    rng = np.random.default_rng(SCALE_SEED)
    scales = [np.zeros(task.dim) for task in tasks]
    for _ in range(SCALE_SAMPLES):
        q = _box_configuration(model, rng)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for i, task in enumerate(tasks):
            J = _numeric_jacobian(model, data, task)
            scales[i] = np.maximum(scales[i], np.einsum("ij,ji->i", J, np.linalg.solve(M, J.T)))
    out = []
    for task, s in zip(tasks, scales):
        for j, value in enumerate(s):
            if not value > 0.0:
                raise InputError(f"task '{task.name}' row {task.rows[j]}: J M⁻¹ Jᵀ is 0 everywhere in the "
                                 "joint-limit box (no joint moves this row)")
        out.append(tuple(_round_up(float(value)) for value in s))
    return tuple(out)


def _round_up(value: float, digits: int = 3) -> float:
    """``value`` > 0 rounded up to ``digits`` significant digits."""
    exponent = int(np.floor(np.log10(value))) - digits + 1
    mantissa = int(np.ceil(value / 10.0 ** exponent))
    return float(f"{mantissa}e{exponent}")  # the double nearest to the decimal


def damping_thresholds(scales) -> tuple[tuple[float, ...], ...]:
    """t_ij = ε s_ij, the pivot thresholds of :func:`symosc.linalg.spd_ldl` per task."""
    return tuple(tuple(TASK_DAMPING * s for s in row) for row in scales)


def damping_config(scales) -> dict:
    """The damping's entries of a controller's ``config`` (spec hash, meta.json)."""
    return {"task_damping": TASK_DAMPING, "task_scales": [list(row) for row in scales],
            "task_scale_sampling": {"samples": SCALE_SAMPLES, "seed": SCALE_SEED}}


@dataclass(frozen=True, eq=False)
class OpspaceModel:
    """Operational-space quantities per task, in priority order (all SX).

    Attributes:
        sym: the symbolic model.
        tasks: the tasks.
        factor: Lᵀ D L factorisation of M.
        J: task Jacobians J_i (m_i×nv): kept rows of the frame Jacobian (world axes).
        dJdq: J̇_i q̇ (m_i).
        Y: L⁻ᵀ J_iᵀ (nv×m_i), so that J_i M⁻¹ v = Y_iᵀ D⁻¹ L⁻ᵀ v (:meth:`J_Minv`).
        Minv_JT: M⁻¹ J_iᵀ (nv×m_i).
        Lambda_factor: damped LDLᵀ of Λ_i⁻¹, to apply Λ_i without forming it.
        Lambda: Λ_i (m_i×m_i), kg or kg·m².
        Jbar: J̄_i (nv×m_i).
        mu: μ_i (m_i), task Coriolis/centrifugal force.
        p: p_i (m_i), task gravity force.
        projectors: N_1 … N_{k+1} (nv×nv), N_1 = I (Basso eq. 19).
        scales: s_ij of :func:`task_scales` per task.
        status: bit field: 1 if a task inertia was damped near a singularity, plus 16
            (:data:`~symosc.symbolic.euler.EULER_SINGULAR_BIT`) if an ``euler`` task's
            representation is singular.
        euler: per task its :class:`~symosc.symbolic.euler.EulerRows` (all three angles;
            ``euler`` tasks) or None.
    """

    sym: SymbolicModel
    tasks: tuple[Task, ...]
    factor: TreeFactor
    J: tuple
    dJdq: tuple
    Y: tuple
    Minv_JT: tuple
    Lambda_factor: tuple[DenseFactor, ...]
    Lambda: tuple
    Jbar: tuple
    mu: tuple
    p: tuple
    projectors: tuple
    scales: tuple
    status: ca.SX
    euler: tuple = ()

    def apply_N(self, i: int, x: ca.SX) -> ca.SX:
        """N_i x for i = 1..k+1 without forming N_i (Basso eq. 19b, N_i idempotent)."""
        if i == 1:
            return x
        w = self.apply_N(i - 1, x)
        k = i - 2
        return w - self.apply_N(i - 1, ca.mtimes(self.J[k].T, ca.mtimes(self.Jbar[k].T, w)))

    def task_velocity(self, i: int) -> ca.SX:
        """ẋ_i = J_i q̇ of task i = 1..k: a frame task's rows from the body velocity of the
        frame's joint (:meth:`SymbolicModel.frame_velocity`, no product with J_i), joint and
        Euler-angle rows as J_i q̇."""
        task = self.tasks[i - 1]
        if task.kind in ("joints", "euler"):
            return ca.mtimes(self.J[i - 1], self.sym.dq)
        return self.sym.frame_velocity(task.frame)[list(task.rows)]

    def N(self, i: int) -> ca.SX:
        """The n×n projector N_i, i = 1..k+1 (Basso eq. 19)."""
        return self.projectors[i - 1]

    def J_Minv(self, i: int, v: ca.SX) -> ca.SX:
        """J_i M⁻¹ v = Y_iᵀ D⁻¹ L⁻ᵀ v for i = 1..k, without forming M⁻¹ (v is nv×c)."""
        return ca.mtimes(self.Y[i - 1].T, self.factor.scale(self.factor.solve_lt(v)))

    def stacked_jacobian(self) -> tuple[ca.SX, ca.SX]:
        """Wu eqs. (5-6): J̃ = [J_i N_iᵀ] (Σm_i×nv) and J̃⁻¹ = [J̄_1 … J̄_k] (nv×Σm_i)."""
        rows = [self.J[0]] + [ca.mtimes(self.J[i], self.N(i + 1).T) for i in range(1, len(self.J))]
        return ca.vertcat(*rows), ca.horzcat(*self.Jbar)


def task_jacobian(sym: SymbolicModel, task: Task, euler: EulerRows | None = None) -> tuple[ca.SX, ca.SX]:
    """J_i and J̇_i q̇ of one task: kept rows of the frame quantities, joint rows, or for an
    ``euler`` task the kept rows of J_aω and J̇_aω q̇ (of ``euler``, computed if None)."""
    nv = sym.robot.nv
    if task.kind == "joints":
        J = ca.SX.zeros(task.dim, nv)
        for r, column in enumerate(task.rows):
            J[r, column] = 1
        return J, ca.SX.zeros(task.dim, 1)
    rows = list(task.rows)
    if task.kind == "euler":
        euler = euler or analytic_jacobian(sym, task.frame, task.convention)
        return euler.Ja[rows, :], euler.dJadq[rows]
    return sym.frame_jacobian(task.frame)[rows, :], sym.frame_dJdq(task.frame)[rows]


def opspace(sym: SymbolicModel, tasks: tuple[Task, ...] | None = None, scales=None) -> OpspaceModel:
    """Operational-space quantities of ``tasks`` (default: the robot's tasks).

    Args:
        sym: symbolic model from :func:`symosc.symbolic.symbolic_model`.
        tasks: tasks in priority order.
        scales: :func:`task_scales` of these tasks (computed if None).

    Returns:
        The :class:`OpspaceModel`.
    """
    tasks = tuple(tasks if tasks is not None else sym.robot.tasks)
    scales = task_scales(sym.robot, tasks) if scales is None else tuple(tuple(row) for row in scales)
    thresholds = damping_thresholds(scales)
    factor = tree_ldl(sym.M, dof_parents(sym.robot.model))
    b = sym.c  # C(q, q̇) q̇, N·m
    Js, dJdqs, Ys, Minv_JTs, factors, Lambdas, Jbars, mus, ps, eulers = ([] for _ in range(10))
    damped = ca.SX(0)
    projectors = [ca.SX.eye(sym.robot.nv)]  # N_1 = I
    for i, task in enumerate(tasks):
        euler = analytic_jacobian(sym, task.frame, task.convention) if task.kind == "euler" else None
        eulers.append(euler)
        J, dJdq = task_jacobian(sym, task, euler)
        Y = factor.solve_lt(J.T)  # L⁻ᵀ Jᵀ
        scaled = factor.scale(Y)  # D⁻¹ L⁻ᵀ Jᵀ
        Minv_JT = factor.solve_l(scaled)
        if i == 0:
            Lambda_inv = ca.mtimes(Y.T, scaled)  # J M⁻¹ Jᵀ, symmetric by construction
            Z = Minv_JT
        else:
            # M⁻¹ N_i J_iᵀ = N_iᵀ M⁻¹ J_iᵀ (dynamic consistency of N_i).
            Z = ca.mtimes(projectors[i].T, Minv_JT)
            Lambda_inv = ca.mtimes(J, Z)
            Lambda_inv = 0.5 * (Lambda_inv + Lambda_inv.T)
        Lambda_factor = spd_ldl(Lambda_inv, thresholds[i])
        Lambda = Lambda_factor.inverse()
        damped = ca.fmax(damped, Lambda_factor.damped)
        Jbar = ca.mtimes(Z, Lambda)
        Js.append(J)
        dJdqs.append(dJdq)
        Ys.append(Y)
        Minv_JTs.append(Minv_JT)
        factors.append(Lambda_factor)
        Lambdas.append(Lambda)
        Jbars.append(Jbar)
        mus.append(ca.mtimes(Lambda, ca.mtimes(Minv_JT.T, b) - dJdq))
        ps.append(ca.mtimes(Lambda, ca.mtimes(Minv_JT.T, sym.g)))
        N_i = projectors[i]
        projectors.append(N_i - ca.mtimes(ca.mtimes(N_i, J.T), Jbar.T))  # N_{i+1}, Basso eq. 19
    status = damped + singular_status(eulers)  # bits 1, 16
    return OpspaceModel(sym, tasks, factor, tuple(Js), tuple(dJdqs), tuple(Ys), tuple(Minv_JTs), tuple(factors),
                        tuple(Lambdas), tuple(Jbars), tuple(mus), tuple(ps), tuple(projectors), scales, status,
                        tuple(eulers))
