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
kinematic tree (:func:`symosc.linalg.tree_ldl`); Λ_i by a clamped dense LDLᵀ.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from symosc.linalg import DenseFactor, TreeFactor, dof_parents, spd_ldl, tree_ldl
from symosc.robot import Task
from symosc.symbolic import SymbolicModel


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
        Lambda_factor: clamped LDLᵀ of Λ_i⁻¹, to apply Λ_i without forming it.
        Lambda: Λ_i (m_i×m_i), kg or kg·m².
        Jbar: J̄_i (nv×m_i).
        mu: μ_i (m_i), task Coriolis/centrifugal force.
        p: p_i (m_i), task gravity force.
        projectors: N_1 … N_{k+1} (nv×nv), N_1 = I (Basso eq. 19).
        status: 1 if a task inertia was clamped near a singularity, else 0.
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
    status: ca.SX

    def apply_N(self, i: int, x: ca.SX) -> ca.SX:
        """N_i x for i = 1..k+1 without forming N_i (Basso eq. 19b, N_i idempotent)."""
        if i == 1:
            return x
        w = self.apply_N(i - 1, x)
        k = i - 2
        return w - self.apply_N(i - 1, ca.mtimes(self.J[k].T, ca.mtimes(self.Jbar[k].T, w)))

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


def task_jacobian(sym: SymbolicModel, task: Task) -> tuple[ca.SX, ca.SX]:
    """J_i and J̇_i q̇ of one task: kept rows of the frame quantities, or joint rows."""
    nv = sym.robot.nv
    if task.kind == "joints":
        J = ca.SX.zeros(task.dim, nv)
        for r, column in enumerate(task.rows):
            J[r, column] = 1
        return J, ca.SX.zeros(task.dim, 1)
    rows = list(task.rows)
    return sym.frame_jacobian(task.frame)[rows, :], sym.frame_dJdq(task.frame)[rows]


def opspace(sym: SymbolicModel, tasks: tuple[Task, ...] | None = None) -> OpspaceModel:
    """Operational-space quantities of ``tasks`` (default: the robot's tasks).

    Args:
        sym: symbolic model from :func:`symosc.symbolic.symbolic_model`.
        tasks: tasks in priority order.

    Returns:
        The :class:`OpspaceModel`.
    """
    tasks = tuple(tasks if tasks is not None else sym.robot.tasks)
    factor = tree_ldl(sym.M, dof_parents(sym.robot.model))
    b = sym.h - sym.g  # C(q, q̇) q̇, N·m
    Js, dJdqs, Ys, Minv_JTs, factors, Lambdas, Jbars, mus, ps = ([] for _ in range(9))
    status = ca.SX(0)
    projectors = [ca.SX.eye(sym.robot.nv)]  # N_1 = I
    for i, task in enumerate(tasks):
        J, dJdq = task_jacobian(sym, task)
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
        Lambda_factor = spd_ldl(Lambda_inv)
        Lambda = Lambda_factor.inverse()
        status = ca.fmax(status, Lambda_factor.clamped)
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
    return OpspaceModel(sym, tasks, factor, tuple(Js), tuple(dJdqs), tuple(Ys), tuple(Minv_JTs), tuple(factors),
                        tuple(Lambdas), tuple(Jbars), tuple(mus), tuple(ps), tuple(projectors), status)
