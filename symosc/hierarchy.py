"""Stage 3b: :class:`OpspaceModel` of a square task hierarchy → Wu's stacked quantities.

For r tasks with Σ m_i = n (Wu, Ott, Dietrich, Sec. II-B), from the Sentis–Khatib
recursion of :func:`symosc.opspace.opspace` (J̄_i^{M+} = ``ops.Jbar[i]``, N_i =
``ops.N(i)``):

- J = [J_1; …; J_r] (n×n), the stacked task Jacobian                      (Wu eq. 3)
- F_ext = J⁻ᵀ τ_ext, the external forces collocated with ẋ = J q̇         (Wu eq. 4)
- J̄ = [J_i N_iᵀ] and J̄⁻¹ = [J̄_1^{M+} … J̄_r^{M+}]                        (Wu eqs. 5-6)
- Λ = J̄⁻ᵀ M J̄⁻¹ = diag{Λ_i}                                              (Wu eq. 7b)
- μ = (J̄⁻ᵀ C − Λ (d/dt)J̄) J̄⁻¹                                           (Wu eq. 7c)
  and μ̄, its block-diagonal part (Wu eq. 10b), so that Λ̇ − 2μ̄ is skew-symmetric
- B = J̄ J⁻¹ and Ḃ = (d/dt)B along q̇                                     (Wu eq. 10)

Derivation of (7c): with v = J̄ q̇, q̈ = J̄⁻¹ v̇ − J̄⁻¹ J̄̇ J̄⁻¹ v; putting it into
M q̈ + C q̇ + g = τ + τ_ext (Wu eq. 1) and multiplying by J̄⁻ᵀ gives Λ v̇ + μ v =
J̄⁻ᵀ(τ + τ_ext − g) with μ = J̄⁻ᵀ(C − M J̄⁻¹ J̄̇) J̄⁻¹ = (J̄⁻ᵀ C − Λ J̄̇) J̄⁻¹, since
J̄⁻ᵀ M J̄⁻¹ = Λ. C is the Christoffel form (:meth:`SymbolicModel.coriolis_matrix`,
Ṁ − 2C skew-symmetric, as Wu assume below eq. 1).

B without J⁻¹: transposing the projector recursion (Wu eq. 5c) gives N_iᵀ = I −
Σ_{j<i} J̄_j^{M+} J̄_j, so J_i = J̄_i + Σ_{j<i} (J_i J̄_j^{M+}) J̄_j, i.e. J = (I + L) J̄ with
L strictly lower block-triangular, L_ij = J_i J̄_j^{M+} (i > j). Hence B = (I + L)⁻¹ is
lower block-triangular with identity diagonal blocks (Wu, below eq. 11), computed by block
forward substitution: B_ii = I, B_ij = −Σ_{k=j}^{i−1} L_ik B_kj. This is an algebraic
identity of the recursion, so B is exact even where a Λ_i is damped; J⁻¹ = J̄⁻¹ B and
F_ext = Bᵀ J̄⁻ᵀ τ_ext hold where J̄ J̄⁻¹ = I, i.e. where no Λ_i is damped (``status`` bit 1
clear). No matrix larger than the Λ_i is inverted.

:class:`Hierarchy` forms these n×n matrices (the ``hierarchy`` role, a diagnostic).
:class:`StackedLaw` is the route of the controllers' ``tau``: Λ_i and B from the block LDLᵀ of
A = J M⁻¹ Jᵀ (no projector N_i), and μ v, μ̄ y, Ḃ y, J̄ᵀ f, J̄⁻ᵀ x as matrix-vector products
(no n×n μ, Ḃ or J̄̇), with the identities derived in its methods' docstrings.

Units: rows of J, J̄ in m/s or rad/s per joint rate; Λ blocks kg or kg·m² (mixed for a
pose task); F_ext N or N·m per row (N·m for joint-task rows).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.linalg import spd_ldl, symmetric_product
from symosc.opspace import OpspaceModel, damping_thresholds
from symosc.robot import RobotModel
from symosc.symbolic.euler import singular_status


@dataclass(frozen=True, eq=False)
class Hierarchy:
    """Wu's stacked quantities of a square task hierarchy (all SX, n = Σ m_i = nv).

    Attributes:
        ops: the operational-space model of the r tasks, in priority order.
        offsets: first row of each level in the stacked vectors (r + 1 entries, last n).
        J: stacked Jacobian [J_1; …; J_r] (n×n), Wu eq. 3.
        Jbar: stacked projected Jacobian [J_i N_iᵀ] (n×n), Wu eq. 5.
        Jbar_inv: [J̄_1^{M+} … J̄_r^{M+}] (n×n), Wu eq. 6.
        Lambda: diag{Λ_i} (n×n), Wu eq. 7b.
        mu: task-space Coriolis/centrifugal matrix (n×n), Wu eq. 7c.
        mu_bar: block-diagonal part of μ (n×n), Wu eq. 10b.
        B: J̄ J⁻¹ (n×n), lower block-triangular, identity diagonal blocks, Wu eq. 10.
        dB: Ḃ = ∂B/∂q q̇ (n×n), Wu eq. 10d.
        tau_ext: external joint torque symbol τ_ext (n), N·m.
        F_ext: J⁻ᵀ τ_ext (n), Wu eq. 4.
    """

    ops: OpspaceModel
    offsets: tuple[int, ...]
    J: ca.SX
    Jbar: ca.SX
    Jbar_inv: ca.SX
    Lambda: ca.SX
    mu: ca.SX
    mu_bar: ca.SX
    B: ca.SX
    dB: ca.SX
    tau_ext: ca.SX
    F_ext: ca.SX

    def block(self, X: ca.SX, i: int, j: int) -> ca.SX:
        """Block (i, j) of a stacked n×n matrix, levels i, j = 1..r."""
        o = self.offsets
        return X[o[i - 1]:o[i], o[j - 1]:o[j]]


def time_derivative(X: ca.SX, sym) -> ca.SX:
    """(d/dt) X(q) = ∂X/∂q q̇ of a matrix of q (forward mode, CasADi ``jtimes``)."""
    rows, cols = X.shape
    return ca.reshape(ca.jtimes(ca.vec(X), sym.q, sym.dq), rows, cols)


def block_diagonal(X: ca.SX, offsets: tuple[int, ...]) -> ca.SX:
    """The block-diagonal part of X for the levels of ``offsets`` (other entries 0)."""
    out = ca.SX.zeros(*X.shape)
    for start, stop in zip(offsets[:-1], offsets[1:]):
        out[start:stop, start:stop] = X[start:stop, start:stop]
    return out


def coupling_inverse(ops: OpspaceModel, offsets: tuple[int, ...]) -> ca.SX:
    """B = (I + L)⁻¹ with L_ij = J_i J̄_j^{M+} (i > j), by block forward substitution.

    B = J̄ J⁻¹ of Wu eq. 10, from J = (I + L) J̄ (the transposed recursion of Wu eq. 5c).
    """
    r = len(ops.J)
    return unit_lower_inverse({(i, j): ca.mtimes(ops.J[i], ops.Jbar[j]) for i in range(r) for j in range(i)},
                              offsets)


def unit_lower_inverse(L: dict, offsets: tuple[int, ...]) -> ca.SX:
    """(I + L)⁻¹ of a strictly lower block-triangular L ({(i, j): L_ij}, i > j, levels from 0)
    by block forward substitution: B_ii = I, B_ij = −Σ_{k=j}^{i−1} L_ik B_kj."""
    r, n = len(offsets) - 1, offsets[-1]
    B = ca.SX.eye(n)
    for j in range(r):
        cols = slice(offsets[j], offsets[j + 1])
        for i in range(j + 1, r):
            block = ca.SX.zeros(offsets[i + 1] - offsets[i], offsets[j + 1] - offsets[j])
            for k in range(j, i):
                block = block - ca.mtimes(L[i, k], B[offsets[k]:offsets[k + 1], cols])
            B[offsets[i]:offsets[i + 1], cols] = block
    return B


def level_offsets(ops: OpspaceModel) -> tuple[int, ...]:
    """First row of each level in the stacked vectors (r + 1 entries, the last nv), after
    checking the hierarchy is square: InputError unless the task dimensions sum to nv and
    nq = nv (:func:`hierarchy`, :func:`stacked_law`)."""
    robot = ops.sym.robot
    dims = [task.dim for task in ops.tasks]
    names = ", ".join(f"{task.name} ({task.dim})" for task in ops.tasks)
    if sum(dims) != robot.nv:
        raise InputError(f"robot '{robot.name}': field tasks: a hierarchy needs task dimensions summing to "
                         f"nv = {robot.nv} (square J, Wu eq. 3), got {sum(dims)}: {names}")
    if robot.nq != robot.nv:
        raise InputError(f"robot '{robot.name}': a hierarchy needs nq = nv (no free-flyer, ball or continuous "
                         f"joints), got nq = {robot.nq}, nv = {robot.nv}")
    return tuple(sum(dims[:i]) for i in range(len(dims) + 1))


def hierarchy(ops: OpspaceModel) -> Hierarchy:
    """Wu's stacked quantities (eqs. 3-7, 10) of the tasks of ``ops``.

    Args:
        ops: :func:`symosc.opspace.opspace` of r tasks whose dimensions sum to nv, on a
            model with nq = nv (C from Christoffel symbols, q̇ = dq/dt).

    Returns:
        The :class:`Hierarchy`.

    Raises:
        InputError: the task dimensions do not sum to nv, or the robot has nq ≠ nv.
    """
    sym = ops.sym
    robot = sym.robot
    offsets = level_offsets(ops)
    J = ca.vertcat(*ops.J)  # Wu eq. 3
    Jbar, Jbar_inv = ops.stacked_jacobian()  # Wu eqs. 5-6
    Lambda = ca.diagcat(*ops.Lambda)  # Wu eq. 7b
    C = sym.coriolis_matrix()
    mu = ca.mtimes(ca.mtimes(Jbar_inv.T, C) - ca.mtimes(Lambda, time_derivative(Jbar, sym)), Jbar_inv)  # Wu eq. 7c
    B = coupling_inverse(ops, offsets)  # Wu eq. 10
    tau_ext = ca.SX.sym("tau_ext", robot.nv)
    F_ext = ca.mtimes(B.T, ca.mtimes(Jbar_inv.T, tau_ext))  # J⁻ᵀ τ_ext = Bᵀ J̄⁻ᵀ τ_ext, Wu eq. 4
    return Hierarchy(ops, offsets, J, Jbar, Jbar_inv, Lambda, mu, block_diagonal(mu, offsets), B,
                     time_derivative(B, sym), tau_ext, F_ext)


@dataclass(frozen=True, eq=False)
class StackedLaw:
    """Wu's stacked quantities as matrix-vector products, for the ``tau`` role (all SX).

    From the block LDLᵀ of A = J M⁻¹ Jᵀ instead of the projectors N_i (the route of
    ``templates/pinocchio_wu.cpp.j2``): A = P Δ Pᵀ with P = I + L unit lower
    block-triangular and Δ_i = Λ_i⁻¹, the Sentis–Khatib projected inertias (Λ_i⁻¹ =
    J_i M⁻¹ N_i J_iᵀ is the Schur complement of the levels above i), so B = P⁻¹ (Wu eq. 10,
    the L of :func:`coupling_inverse`), J̄ = B J (5), J̄⁻¹ = M⁻¹ Jᵀ Bᵀ Λ (6: M⁻¹ J̄ᵀ Λ =
    M⁻¹ J̄ᵀ J̄⁻ᵀ M J̄⁻¹ by 7b). No n×n product but A is formed: the law's products with
    μ (7c), μ̄ (10b), Ḃ (10d) and J̄, J̄⁻¹ are applied to vectors (methods below).

    Attributes:
        ops: the operational-space model (its J_i, J̇_i q̇, the Lᵀ D L factor of M and
            Y_i = L⁻ᵀ J_iᵀ are used; not its projectors or Λ_i).
        offsets: first row of each level (r + 1 entries, last n).
        J: stacked Jacobian (n×n), Wu eq. 3.
        dJ: J̇ = ∂J/∂q q̇ (n×n).
        Mdot: Ṁ = ∂M/∂q q̇ (n×n), = C + Cᵀ (C Christoffel).
        Delta: Δ_i = Λ_i⁻¹ (m_i×m_i), undamped.
        Lambda: Λ_i (m_i×m_i), the inverse of Δ_i with the damping of
            :func:`symosc.linalg.spd_ldl` near a singular level (as in :func:`symosc.opspace.opspace`).
        B: J̄ J⁻¹ = P⁻¹ (n×n), Wu eq. 10.
        status: bit 1 if a Λ_i was damped, plus the Euler-angle bit 16 of the tasks.
    """

    ops: OpspaceModel
    offsets: tuple[int, ...]
    J: ca.SX
    dJ: ca.SX
    Mdot: ca.SX
    Delta: tuple
    Lambda: tuple
    B: ca.SX
    status: ca.SX

    def rows(self, i: int) -> slice:
        """Rows of level i = 0..r−1 in the stacked vectors."""
        return slice(self.offsets[i], self.offsets[i + 1])

    def apply_blocks(self, X: tuple, y: ca.SX) -> ca.SX:
        """diag{X_i} y (X = ``Lambda`` or ``Delta``)."""
        return ca.vertcat(*[ca.mtimes(X_i, y[self.rows(i)]) for i, X_i in enumerate(X)])

    def J_Minv(self, x: ca.SX) -> ca.SX:
        """J M⁻¹ x = Σ-stacked Y_iᵀ D⁻¹ L⁻ᵀ x (x is n×1)."""
        factor = self.ops.factor
        return ca.mtimes(ca.horzcat(*self.ops.Y).T, factor.scale(factor.solve_lt(x)))

    def Minv_JT(self, z: ca.SX) -> ca.SX:
        """M⁻¹ Jᵀ z (z is n×1)."""
        return self.ops.factor.solve(ca.mtimes(self.J.T, z))

    def Jbar_T(self, f: ca.SX) -> ca.SX:
        """J̄ᵀ f = Jᵀ (Bᵀ f) (J̄ = B J, Wu eq. 5)."""
        return ca.mtimes(self.J.T, ca.mtimes(self.B.T, f))

    def Jbar_inv_T(self, x: ca.SX) -> ca.SX:
        """J̄⁻ᵀ x = Λ B J M⁻¹ x (Wu eq. 6: J̄⁻¹ = M⁻¹ Jᵀ Bᵀ Λ)."""
        return self.apply_blocks(self.Lambda, ca.mtimes(self.B, self.J_Minv(x)))

    def F_ext(self, tau_ext: ca.SX) -> ca.SX:
        """F_ext = J⁻ᵀ τ_ext = Bᵀ J̄⁻ᵀ τ_ext (Wu eq. 4, J⁻¹ = J̄⁻¹ B)."""
        return ca.mtimes(self.B.T, self.Jbar_inv_T(tau_ext))

    def dB(self, y: ca.SX) -> ca.SX:
        """Ḃ y (Wu eq. 10d) = −lower(B Ȧ Bᵀ) Λ B y, matrix-vector products only.

        A = P Δ Pᵀ gives B Ȧ Bᵀ = B Ṗ Δ + Δ̇ + Δ Ṗᵀ Bᵀ, and B Ṗ = −Ḃ P is strictly lower
        block-triangular (Ḃ is: B's diagonal blocks are I), so its strictly lower part is
        −Ḃ P Δ, i.e. Ḃ = −lower(B Ȧ Bᵀ) Λ B. With Ȧ = J̇ G + Gᵀ J̇ᵀ − Gᵀ Ṁ G (G = M⁻¹ Jᵀ) and
        u = Λ B y, row block i is −B_i· Ȧ z_i with z_i = Σ_{j<i} B_j·ᵀ u_j.
        """
        u = self.apply_blocks(self.Lambda, ca.mtimes(self.B, y))
        out, z = [ca.SX.zeros(self.offsets[1], 1)], ca.SX.zeros(self.offsets[-1], 1)
        for i in range(1, len(self.Lambda)):
            z = z + ca.mtimes(self.B[self.rows(i - 1), :].T, u[self.rows(i - 1)])
            s = self.Minv_JT(z)
            Adot_z = ca.mtimes(self.dJ, s) + self.J_Minv(ca.mtimes(self.dJ.T, z) - ca.mtimes(self.Mdot, s))
            out.append(-ca.mtimes(self.B[self.rows(i), :], Adot_z))
        return ca.vertcat(*out)

    def mu_bar_directions(self, y: ca.SX) -> list:
        """u_i = M⁻¹ Jᵀ B_i·ᵀ Λ_i y_i (n×1 each, dense), the joint velocities :meth:`mu_bar`
        applies C to; every level's computation from there on has the same form (the lane
        seeds of :func:`symosc.controllers.wu.mu_bar_lane_seeds`)."""
        return [self.Minv_JT(ca.mtimes(self.B[self.rows(i), :].T, ca.mtimes(Lambda_i, y[self.rows(i)])))
                for i, Lambda_i in enumerate(self.Lambda)]

    def mu_bar(self, y: ca.SX) -> ca.SX:
        """μ̄ y (Wu eq. 10b), level by level: μ_ii y_i = Λ_i B_i· (J M⁻¹ C − J̇) u_i with
        u_i = J̄_i^{M+} y_i = M⁻¹ Jᵀ B_i·ᵀ Λ_i y_i.

        μ = J̄⁻ᵀ C J̄⁻¹ − Λ J̄̇ J̄⁻¹ (7c) with J̄⁻ᵀ = Λ B J M⁻¹ and J̄̇ = Ḃ J + B J̇; the Ḃ J J̄⁻¹ =
        Ḃ B⁻¹ part is strictly lower block-triangular, so no diagonal block holds Ḃ. C u_i is
        ½ ∂c/∂q̇ u_i, c = C q̇ = h − g (the RNEA's velocity terms): c = Γ(q̇, q̇) with Γ the
        symmetric bilinear Christoffel form (C(q̇) u = Γ(q̇, u)), so ∂c/∂q̇ = 2 C. One forward
        directional derivative of c per level; C itself is not formed. (A hand-written
        bilinear Newton–Euler pass for Γ(q̇, u_i), the same forward and backward recursions on
        the body velocities of q̇ and u_i, measured 14001 instructions for the four levels of
        g1_upper against 13961 for this derivative, so the derivative stays.)
        """
        sym = self.ops.sym
        B_rows = [self.B[self.rows(i), :] for i in range(len(self.Lambda))]
        u = self.mu_bar_directions(y)
        Cu = 0.5 * ca.jtimes(sym.c, sym.dq, ca.horzcat(*u))  # C u_i, N·m
        return ca.vertcat(*[ca.mtimes(Lambda_i, ca.mtimes(B_i, self.J_Minv(Cu[:, i]) - ca.mtimes(self.dJ, u[i])))
                            for i, (B_i, Lambda_i) in enumerate(zip(B_rows, self.Lambda))])


def stacked_law(ops: OpspaceModel) -> StackedLaw:
    """The :class:`StackedLaw` of the square hierarchy of ``ops`` (checked as in :func:`hierarchy`).

    Block LDLᵀ of A = J M⁻¹ Jᵀ (A_ij = Y_iᵀ D⁻¹ Y_j), levels j = 1..r in order:
    E_ij = A_ij − Σ_{k<j} E_ik P_jkᵀ, Δ_j = A_jj − Σ_{k<j} E_jk P_jkᵀ, P_ij = E_ij Λ_j (i > j),
    Λ_j = Δ_j⁻¹ by the damped :func:`symosc.linalg.spd_ldl` with the thresholds of
    :func:`symosc.opspace.opspace`.
    """
    sym = ops.sym
    offsets = level_offsets(ops)
    r, factor = len(offsets) - 1, ops.factor
    thresholds = damping_thresholds(ops.scales)
    scaled = [factor.scale(Y) for Y in ops.Y]
    E, P, Delta, Lambda, damped = {}, {}, [], [], ca.SX(0)
    for j in range(r):
        D_j = (symmetric_product(ops.Y[j], scaled[j])
               - sum((symmetric_product(E[j, k].T, P[j, k].T) for k in range(j)), ca.SX(0)))
        Lambda_factor = spd_ldl(D_j, thresholds[j])
        damped = ca.fmax(damped, Lambda_factor.damped)
        Delta.append(D_j)
        Lambda.append(Lambda_factor.inverse())
        for i in range(j + 1, r):
            E[i, j] = ca.mtimes(ops.Y[i].T, scaled[j]) - sum((ca.mtimes(E[i, k], P[j, k].T) for k in range(j)),
                                                              ca.SX(0))
            P[i, j] = ca.mtimes(E[i, j], Lambda[j])
    J = ca.vertcat(*ops.J)
    return StackedLaw(ops, offsets, J, time_derivative(J, sym), time_derivative(sym.M, sym),
                      tuple(Delta), tuple(Lambda), unit_lower_inverse(P, offsets),
                      damped + singular_status(ops.euler))


def hierarchy_draft(prefix: str, ops: OpspaceModel) -> Draft:
    """The ``hierarchy`` role ``<prefix>_hierarchy``: q, dq, τ_ext → Λ, μ, μ̄, B, Ḃ, F_ext,
    status (Wu eqs. 4, 7, 10), for controllers of a square task hierarchy."""
    from symosc.controllers.spec import STATUS_DOC, Draft, state_inputs  # not at the top: an import cycle
    h = hierarchy(ops)
    levels = "; ".join(f"L{i} '{task.name}' rows {h.offsets[i - 1]}-{h.offsets[i] - 1}"
                       for i, task in enumerate(ops.tasks, start=1))
    inputs = state_inputs(ops.sym) + [("tau_ext", h.tau_ext, "external joint torque τ_ext (N·m or N), Wu eq. 1")]
    outputs = [
        ("Lambda", h.Lambda, f"task-space inertia diag{{Λ_i}} (kg, kg·m²), Wu eq. 7b; {levels}"),
        ("mu", h.mu, "task-space Coriolis/centrifugal matrix μ (kg/s, kg·m²/s), Wu eq. 7c"),
        ("mu_bar", h.mu_bar, "block-diagonal part μ̄ of μ, Wu eq. 10b"),
        ("B", h.B, "B = J̄ J⁻¹, lower block-triangular with identity diagonal blocks, Wu eq. 10"),
        ("dB", h.dB, "dB/dt along dq (1/s), Wu eq. 10d"),
        ("F_ext", h.F_ext, "external forces J⁻ᵀ τ_ext collocated with ẋ = J dq (N, N·m per row), Wu eq. 4"),
        ("status", ops.status, STATUS_DOC),
    ]
    return Draft(f"{prefix}_hierarchy", "hierarchy", inputs, outputs)


def numeric_stacked_jacobian(robot: RobotModel, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
    """J = [J_1; …; J_r] (Wu eq. 3) at q in numpy, from Pinocchio: frame rows at the frame
    origin in world axes (``LOCAL_WORLD_ALIGNED``, the kept rows of each task), joint rows unit."""
    model = robot.model
    data = model.createData() if data is None else data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = []
    for task in robot.tasks:
        if task.kind == "joints":
            rows.append(np.eye(model.nv)[list(task.rows)])
        else:
            J = pin.getFrameJacobian(model, data, model.getFrameId(task.frame), pin.LOCAL_WORLD_ALIGNED)
            rows.append(J[list(task.rows)])
    return np.vstack(rows)

