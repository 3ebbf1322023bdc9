"""The hydrodynamic terms of :mod:`symosc.hydro` on a :class:`SymbolicModel` (CasADi SX).

Same formulas as the numeric :func:`symosc.hydro.hydro_forces`, on the symbolic model's
body velocities and accelerations at q̈ = 0 (``SymbolicModel.velocities`` and
``.accelerations``, joint frames) moved to each hydrodynamic frame. :func:`with_hydro`
folds them into M, h and g (Basso eq. 89b: M and C with added mass, D(θ, ζ) ζ, G(ξ)).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca

from symosc.hydro import HydroModel, Ops, added_mass_reaction, buoyancy_wrench, damping_wrench, hydro_model
from symosc.symbolic.spatial import constant

SX_OPS = Ops(abs=ca.fabs, cross=ca.cross, cat=ca.vertcat, const=constant,
             rotate_back=lambda R, x: ca.mtimes(R.T, x))


@dataclass(frozen=True, eq=False)
class HydroTerms:
    """Symbolic hydrodynamic terms (SX, left side of Basso eq. 89b), functions of (q, dq).

    Attributes:
        model: the :class:`~symosc.hydro.HydroModel` they come from.
        M_A: Σ J_kᵀ M_A J_k (nv×nv; zero without added mass), already in ``SymbolicModel.M``.
        h_A: added-mass Coriolis-centripetal force C_A ζ (nv), in ``h``.
        D: damping force D(θ, ζ) ζ (nv), in ``h``.
        G_B: buoyancy force (nv), in ``h`` and ``g`` (so ``g`` is G(ξ)).
    """

    model: HydroModel
    M_A: ca.SX
    h_A: ca.SX
    D: ca.SX
    G_B: ca.SX


def hydro_terms(sym, hydro: HydroModel) -> HydroTerms:
    """The terms of ``hydro`` on the symbolic model ``sym`` (rigid M, h, g untouched)."""
    nv = sym.robot.nv
    M_A, h_A, D, G_B = ca.SX.zeros(nv, nv), ca.SX.zeros(nv, 1), ca.SX.zeros(nv, 1), ca.SX.zeros(nv, 1)
    for link in hydro.links:
        R_jc, p_jc = constant(link.rotation), constant(link.center)
        v_lin, omega = sym.velocities[link.joint]
        a_lin, alpha = sym.accelerations[link.joint]
        # Motion vectors (joint origin, joint axes) → hydrodynamic frame c: Rᵀ(v + ω × p), Rᵀω.
        nu = ca.vertcat(ca.mtimes(R_jc.T, v_lin + ca.cross(omega, p_jc)), ca.mtimes(R_jc.T, omega))
        J = ca.jacobian(nu, sym.dq)  # body Jacobian of c (ν = J dq exactly: ν is linear in dq)
        R_wc = ca.mtimes(sym.placements[link.joint][0], R_jc)
        D = D - ca.mtimes(J.T, damping_wrench(SX_OPS, link, nu))
        G_B = G_B - ca.mtimes(J.T, buoyancy_wrench(SX_OPS, hydro, link, R_wc))
        if hydro.with_added_mass:
            a = ca.vertcat(ca.mtimes(R_jc.T, a_lin + ca.cross(alpha, p_jc)), ca.mtimes(R_jc.T, alpha))
            M_A = M_A + ca.mtimes(J.T, ca.mtimes(ca.diag(constant(link.added_mass)), J))
            h_A = h_A + ca.mtimes(J.T, added_mass_reaction(SX_OPS, link, nu, a))
    return HydroTerms(model=hydro, M_A=M_A, h_A=h_A, D=D, G_B=G_B)


def with_hydro(sym):
    """``sym`` with the hydrodynamic model of its robot (``hydro.toml`` next to the
    description) in M, h and g, and the terms in ``sym.hydro``; ``sym`` itself when the
    robot has none (every other robot's graph is untouched)."""
    hydro = hydro_model(sym.robot)
    if hydro is None:
        return sym
    terms = hydro_terms(sym, hydro)
    M, c = sym.M, sym.c + terms.D
    if hydro.with_added_mass:
        M, c = M + terms.M_A, c + terms.h_A
    return dataclasses.replace(sym, M=M, g=sym.g + terms.G_B, c=c, hydro=terms)
