"""Where the generated Wu ``tau`` spends: each law's torque before and after the product form.

Run:  python benchmarks/wu_structure.py [--config robots/g1_upper/hierarchy.toml]

Builds the ``tau`` of ``hpdplus``, ``hpdplus_eff`` and ``pdmt`` (Wu eqs. 10a-e, 12-14) on
g1_upper's four-level hierarchy in two forms and prints CasADi instruction counts (the
``instructions`` of meta.json; SX functions with ``cse`` as :mod:`symosc.controllers.spec`
builds them):

- ``full``: the form generated before, from the n×n matrices of
  :func:`symosc.hierarchy.hierarchy`: μ = (J̄⁻ᵀ C − Λ J̄̇) J̄⁻¹ (Wu eq. 7c, J̄̇ by ``jtimes``
  of all n² entries of the projected J̄), μ̄, Ḃ (10d, n² entries), Λ_i and J̄ from the
  projectors N_i, each multiplied by its vector (:func:`full_torque`);
- ``products``: the production form of :mod:`symosc.controllers.wu` on
  :class:`symosc.hierarchy.StackedLaw` (block LDLᵀ of J M⁻¹ Jᵀ, μ̄ y and Ḃ y as
  matrix-vector products, pdmt as Wu eq. 8 with eq. 13's ẍ_ref).

Both are evaluated on seeded states (cond(J) < 1e3) and compared (relative torque
difference), so the product form is checked to be the same law; a cumulative breakdown of
the product form's instructions by stage follows.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from symosc.benchmarking.pinocchio_cpp_wu import wu_states
from symosc.controllers.spec import state_inputs
from symosc.controllers.wu import gain_inputs, references, wu_tau_draft
from symosc.damping import double_diagonalization_damping
from symosc.hierarchy import Hierarchy, hierarchy, stacked_law
from symosc.opspace import opspace, task_scales
from symosc.robot import load_robot, robots_dir
from symosc.symbolic import symbolic_model

LAWS = ("hpdplus", "hpdplus_eff", "pdmt")


def full_torque(sym, h: Hierarchy, law: str, pd, dx_tilde, dx_des, ddx_des) -> ca.SX:
    """The law from the full matrices μ, μ̄, Ḃ, J̄, J̄⁻¹ (Wu eqs. 10a-e for ``hpdplus``/``hpdplus_eff``,
    12-14 for ``pdmt``), as generated before the product form."""
    ops, n, o = h.ops, sym.robot.nv, h.offsets
    v = ca.mtimes(h.Jbar, sym.dq)
    dx = ca.mtimes(h.J, sym.dq)
    compensation = h.F_ext - ca.mtimes(h.Jbar_inv.T, h.tau_ext)  # (I − B⁻ᵀ) F_ext, (10e)
    force = ca.mtimes(h.mu - h.mu_bar, v) + pd  # (10b-c)
    if law == "pdmt":
        w = h.F_ext - ca.mtimes(h.mu_bar, dx_tilde) + pd
        Lambda_inv_w = ca.vertcat(*[ops.J_Minv(i, ops.apply_N(i, ca.mtimes(ops.J[i - 1].T, w[o[i - 1]:o[i]])))
                                    for i in range(1, len(ops.J) + 1)])
        ddx_ref = ddx_des + Lambda_inv_w  # (13)
        coupling = h.B - ca.SX.eye(n)
        force += (ca.mtimes(h.Lambda, ddx_des + ca.mtimes(coupling, ddx_ref) + ca.mtimes(h.dB, dx))
                  + ca.mtimes(h.mu_bar, dx_des + ca.mtimes(coupling, dx)) + compensation)  # (12), (10e)
    else:
        force += (ca.mtimes(h.Lambda, ca.mtimes(h.B, ddx_des) + ca.mtimes(h.dB, dx_des))
                  + ca.mtimes(h.mu_bar, ca.mtimes(h.B, dx_des)))  # (10d)
        if law == "hpdplus_eff":
            force += compensation
    return sym.g + ca.mtimes(h.Jbar.T, force)


def full_function(sym, ops, law: str, parameters) -> ca.Function:
    """``full_torque`` as a Function with the inputs of the ``tau`` role, by name."""
    h = hierarchy(ops)
    refs, x_tilde, dx_des, ddx_des, _ = references(sym, ops)
    gains, K, D, _ = gain_inputs(ops, list(ops.Lambda), desired=False)
    dx_tilde = ca.mtimes(h.J, sym.dq) - dx_des
    pd = -ca.mtimes(D, dx_tilde) - K * x_tilde
    ports = state_inputs(sym) + refs + [("tau_ext", h.tau_ext, "")] + gains + [("parameters", parameters, "")]
    tau = full_torque(sym, h, law, pd, dx_tilde, dx_des, ddx_des)
    return ca.Function(f"full_{law}", [x for _, x, _ in ports], [tau], [p for p, _, _ in ports], ["tau"],
                       {"cse": True, "allow_free": law == "hpdplus"})


def product_function(sym, ops, law: str, parameters) -> ca.Function:
    """The production ``tau`` of ``law`` (:func:`symosc.controllers.wu.wu_tau_draft`) as a Function."""
    draft = wu_tau_draft("bench", law, sym, ops)
    ports = list(draft.inputs) + [("parameters", parameters, "")]
    return ca.Function(f"products_{law}", [x for _, x, _ in ports], [draft.outputs[0][1]],
                       [p for p, _, _ in ports], ["tau"], {"cse": True})


def breakdown(sym, ops, parameters) -> list[tuple[str, int]]:
    """Cumulative instructions (cse) of the product form's stages (q, dq → ...)."""
    s = stacked_law(ops)
    zeta, K = ca.SX.sym("zeta"), [ca.SX.sym(f"K{i}", t.dim) for i, t in enumerate(ops.tasks)]
    damping = [double_diagonalization_damping(L, k, zeta) for L, k in zip(s.Lambda, K)]
    parts = [("M, h, frame kinematics (q, dq)", [sym.M, sym.h]),
             ("+ J, J̇ q̇, Y = L⁻ᵀ Jᵀ", [s.J, *ops.dJdq, *ops.Y]),
             ("+ Δ_i, Λ_i, B (block LDLᵀ of J M⁻¹ Jᵀ)", [*s.Lambda, *s.Delta, s.B]),
             ("+ damping D_i (double diagonalisation)", damping),
             ("+ J̇, Ṁ", [s.dJ, s.Mdot]),
             ("+ μ̄ y (C u_i = ½ ∂c/∂q̇ u_i)", [s.mu_bar(ca.SX.sym("y", sym.robot.nv))])]
    outputs, rows = [], []
    for label, exprs in parts:
        outputs += exprs
        rows.append((label, ca.Function("part", [sym.q, sym.dq, zeta, *K, parameters], outputs,
                                        {"cse": True, "allow_free": True}).n_instructions()))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(robots_dir() / "g1_upper" / "hierarchy.toml"))
    parser.add_argument("--states", type=int, default=8)
    args = parser.parse_args()
    robot = load_robot("g1_upper", config=args.config)
    start = time.perf_counter()
    sym = symbolic_model(robot)
    ops = opspace(sym, scales=task_scales(robot))
    parameters = ca.vertcat(ca.SX(0, 1), *[s for s, _ in sym.lanes.parameters] if sym.lanes is not None else [])
    values = np.asarray([v for _, v in sym.lanes.parameters] if sym.lanes is not None else [], dtype=float)
    functions = {law: (full_function(sym, ops, law, parameters), product_function(sym, ops, law, parameters))
                 for law in LAWS}
    print(f"SX built in {time.perf_counter() - start:.1f} s")
    print(f"{'law':<12} {'full':>8} {'products':>9}  change   torque difference (relative, {args.states} states)")
    for law, (full, products) in functions.items():
        names = products.name_in()
        entry = {"inputs": [{"name": name, "shape": list(products.size_in(k))} for k, name in enumerate(names)
                            if name != "parameters"]}
        for port in entry["inputs"]:
            if port["name"].startswith("K"):
                port["default"] = [900.0] * port["shape"][0]
            elif port["name"].startswith("zeta"):
                port["default"] = [0.7]
            elif port["name"].startswith("D") and port["name"][1:].isdigit():
                port["default"] = [5.0] * port["shape"][0]
        states = wu_states(robot, entry, args.states)
        worst = 0.0
        for k in range(args.states):
            given = {name: states[name][k] for name in names if name != "parameters"} | {"parameters": values}
            a = np.asarray(full(**{n: x for n, x in given.items() if n in full.name_in()})["tau"]).ravel()
            b = np.asarray(products(**given)["tau"]).ravel()
            worst = max(worst, float(np.linalg.norm(a - b) / max(np.linalg.norm(a), 1.0)))
        n_full, n_products = full.n_instructions(), products.n_instructions()
        print(f"{law:<12} {n_full:>8} {n_products:>9}  {100 * (n_products / n_full - 1):+.1f} %  {worst:.1e}")
    print("cumulative instructions (cse) of the product form's stages:")
    previous = 0
    for label, count in breakdown(sym, ops, parameters):
        print(f"  {label:<44} {count:>8} (+{count - previous})")
        previous = count


if __name__ == "__main__":
    main()
