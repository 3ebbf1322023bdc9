"""Gravity regressor: g(q) = Y_g(q) θ, linear in each body's mass and first moment.

The robot dynamics are linear in the inertial parameters (the admittance paper, eq. 17:
M q̈ + C q̇ + G = Y_s Θ). At q̇ = q̈ = 0 only gravity is left, and it depends on the
masses m_k and first moments (m c)_k alone. With g₀ the gravity vector (m/s², world
axes), p_k and R_k the world placement of joint k (Pinocchio joint k ≥ 1) and (m c)_k its
body's first moment in the joint frame (kg·m), the potential energy is

    U(q) = −Σ_k g₀ᵀ (m_k p_k + R_k (m c)_k)                                      (J)

and g(q) = ∂U/∂q, taken along the velocity coordinates (so also for free-flyer and
spherical joints): U̇ = −Σ_k g₀ᵀ (m_k ṗ_k + ω_k × R_k (m c)_k). A support joint i of
body k, with world linear and angular motion axes l = R_i S_lin and a = R_i S_ang,
moves p_k at l + a × (p_k − p_i) and turns R_k e_j at a × (R_k e_j) per unit velocity,
so the columns of body k are

    Y_m     = −lᵀ g₀ + aᵀ [g₀]× (p_k − p_i),
    Y_mc_j  = aᵀ [g₀]× R_k e_j,            j = x, y, z,

in rows of joint i (zero outside body k's support). θ holds, per body, the values
[m, m c_x, m c_y, m c_z] of ``model.inertias[k]``, the first four of Pinocchio's
``Inertia.toDynamicParameters()`` (the columns of ``computeJointTorqueRegressor`` that
gravity reaches).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from symosc.controllers.spec import STATUS_DOC, Draft, state_inputs
from symosc.symbolic.model import SymbolicModel
from symosc.symbolic.spatial import constant, skew

#: Per body, the parameter names' suffixes, in column order (kg, kg·m, kg·m, kg·m).
PARAMETERS = ("m", "mc_x", "mc_y", "mc_z")


@dataclass(frozen=True, eq=False)
class GravityRegressor:
    """g(q) = Yg(q) θ (the admittance paper, eq. 17 at q̇ = q̈ = 0).

    Attributes:
        Yg: nv × p regressor (N·m per kg or per kg·m; m/s² · m for prismatic rows).
        theta: p nominal parameters, per moving body (Pinocchio joint order) m (kg) and
            m c_x, m c_y, m c_z (kg·m, centre of mass in the joint frame).
        theta_names: p names ``"<joint>.m"``, ``"<joint>.mc_x"``, ….
    """

    Yg: ca.SX
    theta: tuple[float, ...]
    theta_names: tuple[str, ...]


def gravity_regressor(sym: SymbolicModel) -> GravityRegressor:
    """The gravity regressor of ``sym`` from its symbolic joint placements (eq. (J) above).

    Args:
        sym: the symbolic model (plain or lock-step build).

    Returns:
        Yg with 4 columns per moving body, and the nominal θ with its names.
    """
    model = sym.robot.model
    g0 = constant(model.gravity.linear)  # m/s², world axes
    G = skew(g0)
    columns, theta, names = [], [], []
    for k in range(1, model.njoints):
        R_k, p_k = sym.placements[k]
        block = ca.SX.zeros(model.nv, len(PARAMETERS))
        i = k
        while i > 0:  # the support of body k, leaf to root
            R_i, p_i = sym.placements[i]
            S_lin, S_ang = sym.subspaces[i]
            l, a = ca.mtimes(R_i, S_lin), ca.mtimes(R_i, S_ang)  # world motion axes, 3 × nv_i
            aG = ca.mtimes(a.T, G)
            rows = slice(model.idx_vs[i], model.idx_vs[i] + model.nvs[i])
            block[rows, 0] = -ca.mtimes(l.T, g0) + ca.mtimes(aG, p_k - p_i)
            block[rows, 1:4] = ca.mtimes(aG, R_k)
            i = model.parents[i]
        columns.append(block)
        inertia = model.inertias[k]
        mc = inertia.mass * inertia.lever
        theta += [float(inertia.mass), *(float(v) for v in mc)]
        names += [f"{model.names[k]}.{suffix}" for suffix in PARAMETERS]
    return GravityRegressor(Yg=ca.horzcat(*columns), theta=tuple(theta), theta_names=tuple(names))


def regressor_draft(prefix: str, sym: SymbolicModel) -> Draft:
    """The ``regressor`` role ``<prefix>_regressor``: q, dq → Yg, status.

    Its meta.json entry carries ``theta`` (nominal parameters in Yg's column order) and
    ``theta_names``, so that g(q) = Yg(q) θ.
    """
    regressor = gravity_regressor(sym)
    count = len(regressor.theta)
    outputs = [("Yg", regressor.Yg,
                f"gravity regressor ({sym.robot.nv}×{count}): g(q) = Yg θ with θ = meta.json theta, per body "
                "[m (kg), m c_x, m c_y, m c_z (kg·m, joint frame)]; the admittance paper, eq. 17 at dq = ddq = 0"),
               ("status", ca.SX(0), STATUS_DOC)]
    meta = {"theta": list(regressor.theta), "theta_names": list(regressor.theta_names)}
    return Draft(f"{prefix}_regressor", "regressor", state_inputs(sym), outputs, meta=meta)
