"""Where the generated ``pdmt`` torque spends, and what directional derivatives would save.

Run:  python benchmarks/wu_structure.py [--config robots/g1_upper/hierarchy.toml]

Builds the ``pdmt`` torque of :mod:`symosc.controllers.wu` (Wu eqs. 12-14) on g1_upper's
four-level hierarchy twice and prints CasADi instruction counts (the ``instructions`` of
meta.json) of the SX functions (q, dq, references, τ_ext, gains → τ):

- ``current``: as generated, with the full n×n μ = (J̄⁻ᵀ C − Λ J̄̇) J̄⁻¹ (Wu eq. 7c,
  J̄̇ by ``jtimes`` of all n² entries) and the full n×n Ḃ (Wu eq. 10d) of
  :func:`symosc.hierarchy.hierarchy`, multiplied by v = J̄ q̇ and ẋ;
- ``directional``: the same law with the products the law uses formed directly:
  μ v = J̄⁻ᵀ C q̇ − Λ J̄̇ q̇ (J̄⁻¹ v = q̇, C q̇ = h − g, J̄̇ q̇ = ``jtimes``(J̄ q̇)),
  μ̄'s diagonal blocks only (J̄_iᵀ C J̄_i − Λ_i J̄̇_i J̄_i), and Ḃ ẋ = ``jtimes``(B y)
  at y = ẋ (y held constant while differentiating);
- ``algebraic``: no derivative of the Sentis–Khatib recursion at all, only J̇ of the
  stacked task Jacobian and Ṁ = C + Cᵀ (:func:`algebraic_torque`, the C++ baseline's
  route).

A cumulative breakdown of the current form's instructions by stage is printed too.

Both are evaluated on seeded states (cond(J) < 1e3) and compared (relative torque
difference), so the proposal is checked to be the same law.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from symosc.benchmarking.pinocchio_cpp_wu import wu_states
from symosc.controllers.spec import state_inputs
from symosc.controllers.wu import gain_inputs, pdmt_torque, references
from symosc.hierarchy import Hierarchy, hierarchy, time_derivative
from symosc.opspace import opspace, task_scales
from symosc.robot import load_robot, robots_dir
from symosc.symbolic import symbolic_model


def directional_torque(sym, h: Hierarchy, pd, dx_des, ddx_des) -> ca.SX:
    """pdmt (Wu eqs. 12-14) with μ v, μ̄ blocks and Ḃ ẋ as directional derivatives."""
    ops, n, o = h.ops, sym.robot.nv, h.offsets
    C = sym.coriolis_matrix()
    dx = ca.mtimes(h.J, sym.dq)
    v = ca.mtimes(h.Jbar, sym.dq)
    mu_v = ca.mtimes(h.Jbar_inv.T, sym.h - sym.g) - ca.mtimes(h.Lambda, ca.jtimes(v, sym.q, sym.dq))  # (7c) v
    blocks = ca.SX.zeros(n, n)
    for i in range(len(ops.J)):
        rows = slice(o[i], o[i + 1])
        Jbar_i = h.Jbar_inv[:, rows]
        dJbar_i = time_derivative(h.Jbar[rows, :], sym)
        blocks[rows, rows] = (ca.mtimes(Jbar_i.T, ca.mtimes(C, Jbar_i))
                              - ca.mtimes(h.Lambda[rows, rows], ca.mtimes(dJbar_i, Jbar_i)))
    y = ca.SX.sym("y", n)
    dB_dx = ca.substitute(ca.jtimes(ca.mtimes(h.B, y), sym.q, sym.dq), y, dx)  # Ḃ ẋ (10d)
    return pdmt_from_products(sym, h, mu_v, blocks, dB_dx, pd, dx_des, ddx_des)


def pdmt_from_products(sym, h: Hierarchy, mu_v, blocks, dB_dx, pd, dx_des, ddx_des) -> ca.SX:
    """Wu eqs. (12)-(14) from μ v, μ̄ (``blocks``, n×n block-diagonal) and Ḃ ẋ."""
    ops, n, o = h.ops, sym.robot.nv, h.offsets
    dx = ca.mtimes(h.J, sym.dq)
    v = ca.mtimes(h.Jbar, sym.dq)
    w = h.F_ext - ca.mtimes(blocks, dx - dx_des) + pd
    Lambda_inv_w = ca.vertcat(*[ops.J_Minv(i, ops.apply_N(i, ca.mtimes(ops.J[i - 1].T, w[o[i - 1]:o[i]])))
                                for i in range(1, len(ops.J) + 1)])
    ddx_ref = ddx_des + Lambda_inv_w  # (13)
    coupling = h.B - ca.SX.eye(n)
    force = (mu_v - ca.mtimes(blocks, v) + pd
             + ca.mtimes(h.Lambda, ddx_des + ca.mtimes(coupling, ddx_ref) + dB_dx)
             + ca.mtimes(blocks, dx_des + ca.mtimes(coupling, dx))
             + h.F_ext - ca.mtimes(h.Jbar_inv.T, h.tau_ext))
    return sym.g + ca.mtimes(h.Jbar.T, force)


def algebraic_torque(sym, h: Hierarchy, pd, dx_des, ddx_des) -> ca.SX:
    """pdmt (Wu eqs. 12-14) with no derivative of the recursion: only J̇ = ∂J/∂q q̇ of the
    stacked task Jacobian and Ṁ = C + Cᵀ (Christoffel C), from J M⁻¹ Jᵀ = B⁻¹ Λ⁻¹ B⁻ᵀ:

    Ȧ = J̇ G + Gᵀ J̇ᵀ − Gᵀ Ṁ G (G = M⁻¹ Jᵀ), Ḃ y = −lower(B Ȧ Bᵀ) Λ B y,
    μ v = Λ (B (Gᵀ C q̇ − J̇ q̇) − Ḃ ẋ), μ_ii = J̄_iᵀ C J̄_i − Λ_i B_i· J̇ J̄_i
    (the route of templates/pinocchio_wu.cpp.j2)."""
    ops, n, o = h.ops, sym.robot.nv, h.offsets
    r = len(ops.J)
    C = sym.coriolis_matrix()
    dJ = time_derivative(h.J, sym)
    G = ca.horzcat(*ops.Minv_JT)
    Mdot = C + C.T
    dx = ca.mtimes(h.J, sym.dq)

    def Bdot(x):
        u = ca.mtimes(h.Lambda, ca.mtimes(h.B, x))
        out, z = [ca.SX.zeros(o[1], 1)], ca.SX.zeros(n, 1)
        for i in range(1, r):
            z = z + ca.mtimes(h.B[o[i - 1]:o[i], :].T, u[o[i - 1]:o[i]])
            s = ca.mtimes(G, z)
            Az = ca.mtimes(dJ, s) + ca.mtimes(G.T, ca.mtimes(dJ.T, z) - ca.mtimes(Mdot, s))
            out.append(-ca.mtimes(h.B[o[i]:o[i + 1], :], Az))
        return ca.vertcat(*out)

    dB_dx = Bdot(dx)
    mu_v = ca.mtimes(h.Lambda, ca.mtimes(h.B, ca.mtimes(G.T, sym.h - sym.g) - ca.mtimes(dJ, sym.dq)) - dB_dx)
    blocks = ca.SX.zeros(n, n)
    for i in range(r):
        rows = slice(o[i], o[i + 1])
        Jbar_i = h.Jbar_inv[:, rows]
        blocks[rows, rows] = (ca.mtimes(Jbar_i.T, ca.mtimes(C, Jbar_i))
                              - ca.mtimes(h.Lambda[rows, rows], ca.mtimes(h.B[rows, :], ca.mtimes(dJ, Jbar_i))))
    return pdmt_from_products(sym, h, mu_v, blocks, dB_dx, pd, dx_des, ddx_des)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(robots_dir() / "g1_upper" / "hierarchy.toml"))
    parser.add_argument("--states", type=int, default=8)
    args = parser.parse_args()
    robot = load_robot("g1_upper", config=args.config)
    start = time.perf_counter()
    sym = symbolic_model(robot)
    ops = opspace(sym, scales=task_scales(robot))
    h = hierarchy(ops)
    refs, x_tilde, dx_des, ddx_des, _ = references(sym, ops)
    gains, K, D, _ = gain_inputs(ops, list(ops.Lambda), desired=False)
    dx_tilde = ca.mtimes(h.J, sym.dq) - dx_des
    pd = -ca.mtimes(D, dx_tilde) - K * x_tilde
    w = h.F_ext - ca.mtimes(h.mu_bar, dx_tilde) + pd
    inputs = [x for _, x, _ in state_inputs(sym) + refs] + [h.tau_ext] + [x for _, x, _ in gains]
    names = [name for name, _, _ in state_inputs(sym) + refs] + ["tau_ext"] + [name for name, _, _ in gains]
    variants = {"current": pdmt_torque(sym, h, w, pd, dx_des, ddx_des),
                "directional": directional_torque(sym, h, pd, dx_des, ddx_des),
                "algebraic": algebraic_torque(sym, h, pd, dx_des, ddx_des)}
    print(f"SX built in {time.perf_counter() - start:.1f} s")
    parameters = [s for s, _ in sym.lanes.parameters] if sym.lanes is not None else []
    values = [v for _, v in sym.lanes.parameters] if sym.lanes is not None else []
    functions = {}
    for label, tau in variants.items():
        functions[label] = ca.Function(label, [*inputs, ca.vertcat(ca.SX(0, 1), *parameters)], [tau],
                                       {"cse": True})  # as symosc.controllers.spec builds them
        print(f"{label:<12} {functions[label].n_instructions():>8} instructions")
    parts = [("M, h, frame kinematics (q, dq)", [sym.M, sym.h]),
             ("+ J, J̄ (5), J̄⁻¹ (6), Λ (7b)", [h.J, h.Jbar, h.Jbar_inv, h.Lambda]),
             ("+ B (10)", [h.B]),
             ("+ damping D_i (double diagonalisation)", [D]),
             ("+ μ (7c)", [h.mu]),
             ("+ Ḃ (10d)", [h.dB]),
             ("+ the rest of τ (12-14)", [variants["current"]])]
    outputs, previous = [], 0
    print("cumulative instructions (cse) of the current form:")
    for label, exprs in parts:
        outputs += exprs
        count = ca.Function("part", [*inputs, ca.vertcat(ca.SX(0, 1), *parameters)], outputs,
                            {"cse": True, "allow_free": True}).n_instructions()
        print(f"  {label:<42} {count:>8} (+{count - previous})")
        previous = count
    entry = {"inputs": [{"name": n, "shape": list(x.shape)} for n, x in zip(names, inputs)]}
    for port in entry["inputs"]:
        if port["name"].startswith("K"):
            port["default"] = [900.0] * port["shape"][0]
        elif port["name"].startswith("zeta"):
            port["default"] = [0.7]
        elif port["name"].startswith("D") and port["name"][1:].isdigit():
            port["default"] = [5.0] * port["shape"][0]
    states = wu_states(robot, entry, args.states)
    worst = {}
    for k in range(args.states):
        given = [states[n][k] for n in names] + [np.asarray(values, dtype=float)]
        a = np.asarray(functions["current"](*given)).ravel()
        for label in ("directional", "algebraic"):
            b = np.asarray(functions[label](*given)).ravel()
            worst[label] = max(worst.get(label, 0.0), float(np.linalg.norm(a - b) / max(np.linalg.norm(a), 1.0)))
    for label, error in worst.items():
        print(f"torque difference {label} vs current (relative, {args.states} states): {error:.1e}")


if __name__ == "__main__":
    main()
