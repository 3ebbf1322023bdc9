"""Controllers ``osf``, ``hpdplus``, ``hpdplus_eff`` and ``pdmt`` of Wu, Ott, Dietrich on a
square task hierarchy.

For r levels with Σ m_i = n (the hierarchy of :mod:`symosc.hierarchy`: J (3), F_ext =
J⁻ᵀ τ_ext (4), J̄, J̄⁻¹ (5-6), Λ = diag{Λ_i} (7b), μ, μ̄ (7c, 10b), B = J̄ J⁻¹, Ḃ (10)),
task coordinates x with ẋ = J q̇, errors x̃ = x − x_des, ẋ̃ = ẋ − ẋ_des:

``osf``, the operational space formulation with impedance (Wu eqs. 8-9):

    τ = g + C q̇ − τ_ext + M J⁻¹ (ẍ_ref − J̇ q̇)                             (Wu eq. 8)
    ẍ_ref = ẍ_des + Λ_des⁻¹ (F_ext − D ẋ̃ − K x̃)                            (Wu eq. 9)

computed without Λ_i, J̄ or B: τ = RNEA(q, q̇, y) − τ_ext = M y + h − τ_ext (one Newton–Euler
pass, M not formed) with J y = ẍ_ref − J̇ q̇ and F_ext = J⁻ᵀ τ_ext (Wu eq. 4), both solves
with one factorisation of the square J (3) in the generated code (:mod:`symosc.square_solve`:
static block-triangular permutation, Householder QR per diagonal block, no branch). On the plant M q̈ + C q̇ + g =
τ + τ_ext (Wu eq. 1) the closed loop is ẍ = ẍ_ref: Λ_des ẍ̃ + D ẋ̃ + K x̃ = F_ext per level.
Near a singular J, ``status`` bit 1 is set and J⁻¹ is bounded (:data:`OSF_STATUS_DOC`).

``hpdplus`` (HPD+ w/o eff) and ``hpdplus_eff`` (HPD+ w/ eff), the hierarchical PD+ tracking
controller (Wu eqs. 10a-e):

    τ = g + τ_μ + τ_pd + τ_ff [+ τ_comp^ext]                                 (Wu eq. 10a)
    τ_ff = J̄ᵀ (Λ (B ẍ_des + Ḃ ẋ_des) + μ̄ B ẋ_des)                           (Wu eq. 10d)

with τ_μ, τ_pd, τ_comp^ext as below; ``hpdplus`` omits (10e) and has no ``tau_ext`` input.
With (7a) the closed loop is Wu eq. (11): Λ ẍ̃ + (μ̄ + D) ẋ̃ + K x̃ = F_ext − μ̄ (B − I) ẋ̃
− Λ ((B − I) ẍ̃ + Ḃ ẋ̃) (``hpdplus_eff``), and the same with B⁻ᵀ F_ext in place of F_ext
(``hpdplus``: the bottom-up coupling of external forces).

``pdmt``, the passive decoupled multi-task controller (Wu eqs. 10b-c, 10e, 12-14):

    τ = g + τ_μ + τ_pd + τ_ff,pdmt + τ_comp^ext                              (Wu eq. 14)
    τ_μ = J̄ᵀ (μ − μ̄) v,  v = J̄ q̇                                           (Wu eq. 10b)
    τ_pd = J̄ᵀ (−D ẋ̃ − K x̃)                                                 (Wu eq. 10c)
    τ_ff,pdmt = J̄ᵀ Λ (ẍ_des + (B − I) ẍ_ref + Ḃ ẋ) + J̄ᵀ μ̄ (ẋ_des + (B − I) ẋ)  (Wu eq. 12)
    ẍ_ref = ẍ_des + Λ⁻¹ (F_ext − (μ̄ + D) ẋ̃ − K x̃)                          (Wu eq. 13)
    τ_comp^ext = J̄ᵀ (I − B⁻ᵀ) F_ext = J̄ᵀ F_ext − J̄ᵀ J̄⁻ᵀ τ_ext              (Wu eq. 10e)

(B⁻ᵀ F_ext = B⁻ᵀ Bᵀ J̄⁻ᵀ τ_ext = J̄⁻ᵀ τ_ext, :func:`symosc.hierarchy.hierarchy`). With
(7a) the closed loop is Λ B (ẍ − ẍ_ref) = 0, i.e. Wu eq. (15):
Λ ẍ̃ + (μ̄ + D) ẋ̃ + K x̃ = F_ext, exactly decoupled. Λ_i⁻¹ w_i in (13) is Δ_i w_i,
Δ_i = J_i M⁻¹ N_i J_iᵀ (the undamped Λ_i⁻¹; no matrix is inverted).

``hpdplus``, ``hpdplus_eff`` and ``pdmt`` are generated from matrix-vector products
(:class:`symosc.hierarchy.StackedLaw`: no n×n μ, Ḃ or projector), ``pdmt`` in the form of
eq. (8) with (13)'s ẍ_ref (:func:`pdmt_torque`).

**Coordinates.** x̃ is the negative of the tracking error of ``osc`` (its x_d ⊖ x,
:func:`symosc.controllers.osc.task_inputs`): position p − x_d (m, world), orientation
−log3(R_d Rᵀ) (rad, world axes), joint q − q_d (rad); ẋ = J q̇ (angular velocity rows for
orientation). The references are the inputs of ``osc``: ``x<i>_d``/``R<i>_d`` (or
``O<i>_d``), ``v<i>_d``, ``a<i>_d``.

**Gains** per level (diagonal K_i; Wu Table I gives diagonal stiffness and either a damping
ratio or a diagonal damping): D_i = D_ζ(Λ̂_i, K_i, ζ_i) + diag(``D<i>``), where D_ζ is the
double diagonalisation of :func:`symosc.damping.double_diagonalization_damping`, computed in
the generated code each tick, with Λ̂_i = diag(Λ_i,des) for ``osf`` (its closed loop's inertia)
and the natural Λ_i(q) for ``hpdplus``, ``hpdplus_eff`` and ``pdmt``. Table I (Experiments #1) is the default:
ζ_i = 0.7 and ``D<i>`` = 0 on Cartesian levels, ζ = 0 and ``D<i>`` = 20 on the joint level.

**External forces.** ``tau_ext`` is the external joint torque: the ``observer`` function's
``tau_ext`` (De Luca's momentum observer, :mod:`symosc.observer`) or ground truth. F_ext =
J⁻ᵀ τ_ext (Wu eq. 4) is formed inside. In the J̄-based laws, near a singular level (bit 1, damped Λ_i)
the identities J⁻¹ = J̄⁻¹ B, J̄ J̄⁻¹ = I and J̄ᵀ Λ J̄ = M used above are approximate.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.controllers.osc import task_inputs
from symosc.controllers.spec import (
    STATUS_DOC, ControllerSpec, Draft, identifier, make_functions, opspace_draft, state_inputs,
)
from symosc.damping import double_diagonalization_damping
from symosc.errors import InputError
from symosc.hierarchy import Hierarchy, StackedLaw, hierarchy, hierarchy_draft, stacked_law
from symosc.observer import observer_draft
from symosc.opspace import OpspaceModel, damping_config, opspace, task_scales
from symosc.robot import RobotModel, Task
from symosc.square_solve import SINGULAR_TOLERANCE, SquareFactor, square_factor
from symosc.symbolic import SymbolicModel
from symosc.symbolic.euler import singular_status

#: Wu Table I, Experiments #1 (free-motion tracking), stiffness per Cartesian level: (position
#: rows N/m, angle rows N·m/rad). L1, L2: diag((900, 900, 900) N/m, (150, 150, 150) N·m/rad);
#: L3: diag((1200, 1200) N/m, 150 N·m/rad). Cartesian levels below L3 take L3's values (a
#: symosc choice; the paper has none).
TABLE_I_STIFFNESS = ((900.0, 150.0), (900.0, 150.0), (1200.0, 150.0))
#: Wu Table I damping ratio of levels 1-3 (double diagonalisation, footnote *).
TABLE_I_ZETA = 0.7
#: Wu Table I, level 4 (joint task): K_4 = diag(150, 150) N·m/rad and D_4 = diag(20, 20),
#: printed "Nm/rad", read as N·m·s/rad (a damping). Used for every joint-task level.
TABLE_I_JOINT = (150.0, 20.0)

#: The laws of this module.
LAWS = ("osf", "hpdplus", "hpdplus_eff", "pdmt")
#: The laws that feed back the external force F_ext = J⁻ᵀ τ_ext (input ``tau_ext``).
EXTERNAL_FORCE_LAWS = ("osf", "hpdplus_eff", "pdmt")
#: What bit 1 of ``osf``'s status means (it forms no Λ_i: :func:`osf_status`).
OSF_STATUS_DOC = (f"; osf: bit 1 is the stacked J (Wu eq. 3) near-singular (a |R_kk| of its QR below "
                  f"{SINGULAR_TOLERANCE:g} max |R_jj|, so cond(J) > {1 / SINGULAR_TOLERANCE:g}; "
                  "raised: J⁻¹ bounded)")
#: Equations of each law, for docs and output descriptions.
EQUATIONS = {"osf": "Wu eqs. 8-9", "hpdplus": "Wu eqs. 10a-d", "hpdplus_eff": "Wu eqs. 10a-e",
             "pdmt": "Wu eqs. 12-14"}


def table_i_defaults(tasks: tuple[Task, ...]) -> dict:
    """Default ``K<i>``, ``zeta<i>``, ``D<i>`` of every level from Wu Table I (Experiments #1)."""
    defaults = {}
    for i, task in enumerate(tasks, start=1):
        if task.kind == "joints":
            K, zeta, D = np.full(task.dim, TABLE_I_JOINT[0]), 0.0, np.full(task.dim, TABLE_I_JOINT[1])
        else:
            linear, angular = TABLE_I_STIFFNESS[min(i, len(TABLE_I_STIFFNESS)) - 1]
            angle_rows = task.kind == "euler"
            K = np.array([angular if angle_rows or row >= 3 else linear for row in task.rows])
            zeta, D = TABLE_I_ZETA, np.zeros(task.dim)
        defaults.update({f"K{i}": K, f"zeta{i}": [zeta], f"D{i}": D})
    return defaults


def references(sym: SymbolicModel, ops: OpspaceModel):
    """Reference inputs of every level and the stacked x̃, ẋ_des, ẍ_des (n×1 each).

    The references are those of :func:`symosc.controllers.osc.task_inputs`; its
    commanded acceleration u_i = ẍ_d + K_v(ẋ_d − ẋ) + K_p (x_d ⊖ x) (Vuong eq. 26) gives
    x̃_i = −(x_d ⊖ x) as −u_i at K_p = 1, K_v = 0, ẍ_d = 0 (exact substitution), and its
    gain inputs ``kp<i>``, ``kd<i>`` are dropped.

    Returns:
        ``(inputs, x_tilde, dx_des, ddx_des, status)``: (name, SX, doc) triples in level
        order, the three stacked vectors, and the rotation-input status bit.
    """
    inputs, commands, status = task_inputs(sym, ops)
    by_name = {name: x for name, x, _ in inputs}
    errors, dx_des, ddx_des = [], [], []
    for i, u in enumerate(commands, start=1):
        kp, kd, a_d = by_name[f"kp{i}"], by_name[f"kd{i}"], by_name[f"a{i}_d"]
        m = kp.numel()
        error = ca.substitute(u, ca.vertcat(kp, kd, a_d), ca.vertcat(ca.DM.ones(m), ca.DM.zeros(2 * m)))
        errors.append(-error)
        dx_des.append(by_name[f"v{i}_d"])
        ddx_des.append(a_d)
    kept = [(name, x, doc) for name, x, doc in inputs if not (name.startswith(("kp", "kd")) and name[2:].isdigit())]
    stacked = ca.vertcat(*errors)
    gains = ca.vertcat(*[by_name[f"{k}{i}"] for i in range(1, len(commands) + 1) for k in ("kp", "kd")])
    if ca.depends_on(stacked, gains):
        raise RuntimeError("wu.references: the tracking error still depends on kp/kd (task_inputs changed form)")
    return kept, stacked, ca.vertcat(*dx_des), ca.vertcat(*ddx_des), status


def gain_inputs(ops: OpspaceModel, inertias, desired: bool):
    """Per level K_i, ζ_i, D<i> inputs and the damping D = diag{D_i} (n×n).

    Args:
        ops: the levels.
        inertias: per level the inertia the damping ratio refers to (m_i×m_i SX), or None
            when ``desired``.
        desired: build ``Lambda<i>_des`` inputs (diagonal Λ_i,des, ``osf``) and use them.

    Returns:
        ``(inputs, K, D, Lambda_des)``: (name, SX, doc) triples, the stacked diagonal K
        (n×1), D (n×n), and the stacked diagonal of Λ_des (n×1) or None.
    """
    inputs, K, D, Lambda_des = [], [], [], []
    for i, task in enumerate(ops.tasks, start=1):
        m = task.dim
        K_i, zeta_i, D_i = ca.SX.sym(f"K{i}", m), ca.SX.sym(f"zeta{i}"), ca.SX.sym(f"D{i}", m)
        if desired:
            L_i = ca.SX.sym(f"Lambda{i}_des", m)
            inputs.append((f"Lambda{i}_des", L_i, f"level {i}: diagonal of the desired task inertia Λ_{i},des "
                           "(kg, kg·m², task units), Wu eq. 9; default the diagonal of the natural Λ_"
                           f"{i} at q_rest (Wu Sec. IV)"))
            Lambda_des.append(L_i)
        inputs += [
            (f"K{i}", K_i, f"level {i}: diagonal stiffness K_{i} (N/m, N·m/rad), Wu eqs. 9-10, Table I"),
            (f"zeta{i}", zeta_i, f"level {i}: damping ratio ζ of the double-diagonalisation damping "
                                 "(Wu Table I: 0.7 on levels 1-3)"),
            (f"D{i}", D_i, f"level {i}: constant diagonal damping added to the ζ damping (N·s/m, N·m·s/rad; "
                           "Wu Table I: D_4 = diag(20, 20))"),
        ]
        K.append(K_i)
        if desired:  # diagonal Λ_i,des and K_i: the double diagonalisation is D_ζ = diag(2 ζ √(λ_j k_j))
            D.append(ca.diag(2 * zeta_i * ca.sqrt(ca.fmax(L_i * K_i, 0)) + D_i))
        else:
            D.append(double_diagonalization_damping(inertias[i - 1], K_i, zeta_i) + ca.diag(D_i))
    return inputs, ca.vertcat(*K), ca.diagcat(*D), (ca.vertcat(*Lambda_des) if desired else None)


def damping_lane_seeds(ops: OpspaceModel, inertias, gains: list) -> tuple:
    """Lane seeds (:attr:`~symosc.controllers.spec.Draft.lane_seeds`) that run the
    dampings of consecutive levels of the same size as one 2-lane computation.

    The double diagonalisation is a chain of dependent square roots and divisions
    (:mod:`symosc.damping`); two levels' chains computed as one 2-lane stream take about
    the time of one. Levels pair greedily from the top (g1_upper: the two hands).

    Args:
        ops: the levels.
        inertias: per level the inertia the damping ratio refers to (m_i×m_i SX).
        gains: the (name, SX, doc) triples of :func:`gain_inputs`.

    Returns:
        (lane-0 SX, lane-1 SX) pairs: the inertias and the ``K<i>``, ``zeta<i>``, ``D<i>``
        inputs of each paired level.
    """
    by_name = {name: x for name, x, _ in gains}
    seeds, i, levels = [], 0, len(ops.tasks)
    while i + 1 < levels:
        if ops.tasks[i].dim == ops.tasks[i + 1].dim:
            a, b = i + 1, i + 2
            seeds += [(inertias[i], inertias[i + 1])] + [(by_name[f"{k}{a}"], by_name[f"{k}{b}"])
                                                         for k in ("K", "zeta", "D")]
            i += 2
        else:
            i += 1
    return tuple(seeds)


def mu_bar_lane_seeds(s: StackedLaw, y: ca.SX) -> tuple:
    """Lane seeds that compute μ̄ y (Wu eq. 10b) for levels 1 and 2, and 3 and 4, as 2-lane
    code: from the joint velocities u_i on, each level's C u_i (a forward derivative of the
    Newton–Euler pass) and J M⁻¹ C u_i have the same form (:meth:`StackedLaw.mu_bar`)."""
    u = s.mu_bar_directions(y)
    return tuple((u[i], u[i + 1]) for i in range(0, len(u) - 1, 2))


def osf_torque(sym: SymbolicModel, h: Hierarchy, factor: SquareFactor, ddx_ref: ca.SX) -> ca.SX:
    """Wu eq. (8) by a solve with the square J (3): τ = M y + h − τ_ext, J y = ẍ_ref − J̇ q̇.

    ``factor`` is :func:`symosc.square_solve.square_factor` of ``h.J`` (block-triangular
    form, Householder QR per diagonal block): no Λ_i, J̄ or B is formed. M y + h is one
    recursive Newton–Euler pass at q̈ = y (``sym.inverse_dynamics``), without forming M
    (M and h themselves on a model with hydrodynamic terms).
    """
    dJdq = ca.vertcat(*h.ops.dJdq)
    y = factor.solve(ddx_ref - dJdq)
    if sym.hydro is not None:
        return sym.h - h.tau_ext + ca.mtimes(sym.M, y)
    return ca.substitute(sym.inverse_dynamics, sym.ddq, y) - h.tau_ext


def osf_task_velocity(ops: OpspaceModel) -> ca.SX:
    """ẋ = J q̇ (n×1) of ``osf``, level by level (:meth:`OpspaceModel.task_velocity`: frame rows
    from the body velocities of the Newton–Euler pass)."""
    return ca.vertcat(*[ops.task_velocity(i) for i in range(1, len(ops.tasks) + 1)])


def osf_status(ops: OpspaceModel, factor: SquareFactor) -> ca.SX:
    """Status bits 1 and 16 of ``osf``: J (3) near-singular (``factor.singular``, J⁻¹ bounded)
    in place of the damped-Λ_i bit of :attr:`OpspaceModel.status` (``osf`` forms no Λ_i),
    and the Euler-angle representation bit of its tasks."""
    return factor.singular + singular_status(ops.euler)


def pdmt_torque(sym: SymbolicModel, s: StackedLaw, tau_ext: ca.SX, pd: ca.SX, dx_tilde, ddx_des) -> ca.SX:
    """Wu eq. (14) as τ = h − τ_ext + J̄ᵀ Λ B (ẍ_ref − J̇ q̇), ẍ_ref of eq. (13).

    ``pd`` = −D ẋ̃ − K x̃ (10c). In (14)'s J̄ᵀ-space force f, v = J̄ q̇ = B ẋ turns the μ̄ terms
    (10b, 12) into −μ̄ ẋ̃; μ v = Λ B (J M⁻¹ C q̇ − J̇ q̇) − Λ Ḃ ẋ (7c with J̄⁻¹ v = q̇, J̄̇ =
    Ḃ J + B J̇, J̄⁻ᵀ = Λ B J M⁻¹) cancels (12)'s Λ Ḃ ẋ; Λ (ẍ_des − ẍ_ref) = −w by (13), which
    cancels F_ext − μ̄ ẋ̃ + τ_pd; so f = Λ B (J M⁻¹ (C q̇ − τ_ext) − J̇ q̇ + ẍ_ref), and
    J̄ᵀ Λ B J M⁻¹ = J̄ᵀ Λ J̄ M⁻¹ = I (7b). This is Wu eq. (8) with (13)'s ẍ_ref (M J⁻¹ =
    J̄ᵀ Λ B), hence the closed loop ẍ = ẍ_ref, Wu eq. (15). Λ_i⁻¹ w_i in (13) is Δ_i w_i.
    """
    w = s.F_ext(tau_ext) - s.mu_bar(dx_tilde) + pd  # F_ext − (μ̄ + D) ẋ̃ − K x̃
    ddx_ref = ddx_des + s.apply_blocks(s.Delta, w)  # Wu eq. 13
    dJdq = ca.vertcat(*s.ops.dJdq)
    return sym.h - tau_ext + s.Jbar_T(s.apply_blocks(s.Lambda, ca.mtimes(s.B, ddx_ref - dJdq)))


def hpdplus_torque(sym: SymbolicModel, s: StackedLaw, tau_ext: ca.SX | None, pd: ca.SX, dx_tilde, ddx_des) -> ca.SX:
    """Wu eq. (10a) as τ = h + J̄ᵀ (Λ (B (ẍ_des − J̇ q̇) − Ḃ ẋ̃) − μ̄ B ẋ̃ + τ_pd) [+ J̄ᵀ F_ext − τ_ext].

    ``pd`` = −D ẋ̃ − K x̃ (10c); the bracket is (10e), with ``tau_ext`` (None: ``hpdplus``).
    With v = B ẋ, (μ − μ̄) v + μ̄ B ẋ_des = μ v − μ̄ B ẋ̃; μ v = Λ B (J M⁻¹ C q̇ − J̇ q̇) − Λ Ḃ ẋ
    (7c, as in :func:`pdmt_torque`) and (10d)'s Λ Ḃ ẋ_des leave −Λ Ḃ ẋ̃; J̄ᵀ Λ B J M⁻¹ C q̇ =
    C q̇ (7b) and J̄ᵀ (I − B⁻ᵀ) F_ext = J̄ᵀ F_ext − J̄ᵀ J̄⁻ᵀ τ_ext = J̄ᵀ F_ext − τ_ext (10e).
    """
    dJdq = ca.vertcat(*s.ops.dJdq)
    B_dx_tilde = ca.mtimes(s.B, dx_tilde)
    force = (s.apply_blocks(s.Lambda, ca.mtimes(s.B, ddx_des - dJdq) - s.dB(dx_tilde))  # (7c) v, (10d)
             - s.mu_bar(B_dx_tilde) + pd)  # (10b-d)
    if tau_ext is None:
        return sym.h + s.Jbar_T(force)
    return sym.h - tau_ext + s.Jbar_T(force + s.F_ext(tau_ext))  # τ_comp^ext (10e)


def natural_inertia_diagonal(sym: SymbolicModel, ops: OpspaceModel, q) -> dict:
    """``Lambda<i>_des`` defaults: the diagonal of each natural Λ_i at ``q`` (Wu Sec. IV)."""
    parameters = [symbol for symbol, _ in sym.lanes.parameters] if sym.lanes is not None else []
    values = [value for _, value in sym.lanes.parameters] if sym.lanes is not None else []
    f = ca.Function("natural_inertia", [sym.q, ca.vertcat(ca.SX(0, 1), *parameters)],
                    [ca.diag(L) for L in ops.Lambda])
    out = f(np.asarray(q, dtype=float), np.asarray(values, dtype=float))
    out = out if isinstance(out, (list, tuple)) else [out]
    return {f"Lambda{i}_des": np.asarray(L).ravel() for i, L in enumerate(out, start=1)}


def wu_tau_draft(prefix: str, law: str, sym: SymbolicModel, ops: OpspaceModel) -> Draft:
    """The ``tau`` role of ``osf`` (Wu eqs. 8-9), ``hpdplus`` (10a-d), ``hpdplus_eff`` (10a-e) or
    ``pdmt`` (12-14)."""
    robot = sym.robot
    h = hierarchy(ops)
    refs, x_tilde, dx_des, ddx_des, rotation_status = references(sym, ops)
    stacked = None if law == "osf" else stacked_law(ops)  # Wu eqs. 3-7, 10 as products, no projector
    natural = None if law == "osf" else list(stacked.Lambda)
    gains, K, D, Lambda_des = gain_inputs(ops, natural, desired=law == "osf")
    dx_tilde = (osf_task_velocity(ops) if law == "osf" else ca.mtimes(h.J, sym.dq)) - dx_des
    pd = -ca.mtimes(D, dx_tilde) - K * x_tilde
    status = ops.status
    if law == "osf":
        factor = square_factor(h.J)  # Wu eq. 3
        F_ext = factor.solve_transpose(h.tau_ext)  # J⁻ᵀ τ_ext, Wu eq. 4
        ddx_ref = ddx_des + (F_ext + pd) / Lambda_des  # Wu eq. 9, diagonal Λ_des
        tau = osf_torque(sym, h, factor, ddx_ref)
        status = osf_status(ops, factor)
    elif law == "pdmt":
        tau, status = pdmt_torque(sym, stacked, h.tau_ext, pd, dx_tilde, ddx_des), stacked.status
    else:
        tau_ext = h.tau_ext if law == "hpdplus_eff" else None
        tau, status = hpdplus_torque(sym, stacked, tau_ext, pd, dx_tilde, ddx_des), stacked.status
    equations = EQUATIONS[law]
    external = law in EXTERNAL_FORCE_LAWS
    inputs = (state_inputs(sym) + refs
              + ([("tau_ext", h.tau_ext, "external joint torque τ_ext (N·m): the observer's tau_ext or ground "
                                         "truth; F_ext = J⁻ᵀ τ_ext, Wu eq. 4")] if external else [])
              + gains)
    defaults = {**{f"{k}{i}_d": np.zeros(t.dim) for i, t in enumerate(ops.tasks, start=1) for k in ("v", "a")},
                **table_i_defaults(ops.tasks), **({"tau_ext": np.zeros(robot.nv)} if external else {})}
    if law == "osf":
        defaults.update(natural_inertia_diagonal(sym, ops, robot.q_rest))
    outputs = [("tau", tau, f"joint torque command (N·m), {equations}"),
               ("status", status + rotation_status, STATUS_DOC + (OSF_STATUS_DOC if law == "osf" else ""))]
    seeds = () if law == "osf" else (damping_lane_seeds(ops, natural, gains)
                                     + mu_bar_lane_seeds(stacked, dx_tilde if law == "pdmt"
                                                         else ca.mtimes(stacked.B, dx_tilde)))
    return Draft(f"{prefix}_tau", "tau", inputs, outputs, defaults, lane_seeds=seeds)


def build_wu(robot: RobotModel, controller: str) -> ControllerSpec:
    """Generate-ready ``osf``, ``hpdplus``, ``hpdplus_eff`` or ``pdmt`` (roles ``tau``, ``opspace``, ``hierarchy``,
    ``observer``) for the square task hierarchy of ``robot.tasks``.

    Raises:
        InputError: unknown law, or the tasks do not form a square hierarchy
            (:func:`symosc.hierarchy.hierarchy`).
    """
    if controller not in LAWS:
        raise InputError(f"unknown Wu law '{controller}' (available: {', '.join(LAWS)})")
    prefix = identifier(f"{robot.name}_{controller}")
    scales = task_scales(robot)

    def drafts(sym: SymbolicModel) -> list[Draft]:
        ops = opspace(sym, scales=scales)
        return [wu_tau_draft(prefix, controller, sym, ops), opspace_draft(prefix, ops),
                hierarchy_draft(prefix, ops), observer_draft(prefix, sym)]

    config = {"law": controller, "tasks": [task.__dict__ for task in robot.tasks], **damping_config(scales)}
    return ControllerSpec(robot=robot, controller=controller, prefix=prefix,
                          functions=make_functions(robot, drafts), config=config)
