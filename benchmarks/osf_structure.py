"""Where the generated ``osf`` torque spends: cumulative CasADi instructions by stage.

Run:  python benchmarks/osf_structure.py [--config robots/g1_upper/hierarchy.toml]

Builds the ``tau`` of ``osf`` (Wu eqs. 8-9: τ = RNEA(q, q̇, y) − τ_ext, J y = ẍ_ref − J̇ q̇,
F_ext = J⁻ᵀ τ_ext) on g1_upper's four-level hierarchy from the same symbols as
:func:`symosc.controllers.wu.wu_tau_draft`, and prints the compute instructions (cse; input
and output instructions not counted, so a stage's intermediate outputs do not inflate it)
of the stages added one after the other, then the ``instructions`` of meta.json (tau and
status with their input/output instructions).
"""

from __future__ import annotations

import argparse

import casadi as ca

import symosc.controllers  # noqa: F401  (import order: controllers before hierarchy)
from symosc.controllers import wu
from symosc.controllers.spec import make_function, state_inputs
from symosc.hierarchy import hierarchy
from symosc.opspace import opspace, task_scales
from symosc.robot import load_robot, robots_dir
from symosc.square_solve import square_factor
from symosc.symbolic import symbolic_model


def compute_instructions(inputs, outputs) -> int:
    """Instructions of the CSE'd SX function other than OP_INPUT and OP_OUTPUT."""
    f = ca.Function("stages", inputs, outputs, {"cse": True, "allow_free": True})
    return sum(f.instruction_id(k) not in (ca.OP_INPUT, ca.OP_OUTPUT) for k in range(f.n_instructions()))


def stages(sym, ops) -> tuple[list, list[tuple[str, list]]]:
    """The inputs and the (label, SX outputs) stages of the osf torque, in evaluation order."""
    h = hierarchy(ops)
    refs, x_tilde, dx_des, ddx_des, rotation_status = wu.references(sym, ops)
    gains, K, D, Lambda_des = wu.gain_inputs(ops, None, desired=True)
    pd = -ca.mtimes(D, wu.osf_task_velocity(ops) - dx_des) - K * x_tilde
    factor = square_factor(h.J)
    F_ext = factor.solve_transpose(h.tau_ext)
    ddx_ref = ddx_des + (F_ext + pd) / Lambda_des
    y = factor.solve(ddx_ref - ca.vertcat(*ops.dJdq))
    parameters = [s for s, _ in sym.lanes.parameters] if sym.lanes is not None else []
    inputs = [x for _, x, _ in state_inputs(sym) + refs + gains] + [h.tau_ext, ca.vertcat(ca.SX(0, 1), *parameters)]
    frames = [t.frame for t in ops.tasks if t.kind not in ("joints", "euler")]
    return inputs, [
        ("body velocities v_i", [ca.vertcat(*v) for v in sym.velocities[1:]]),
        ("+ accelerations a_i(0) (velocity products)", [ca.vertcat(*a) for a in sym.accelerations[1:]]),
        ("+ world placements (joints, task frames)", [ca.vertcat(ca.vec(R), p) for R, p in sym.placements[1:]]
         + [ca.vertcat(*[ca.vec(x) for x in sym.frame_placement(f)]) for f in frames]),
        ("+ stacked J (Wu eq. 3)", [h.J]),
        ("+ J̇ q̇ of the task frames", list(ops.dJdq)),
        ("+ x̃ (p − x_d, −log3(R_d Rᵀ), q − q_d)", [x_tilde]),
        ("+ QR of J's diagonal blocks, raised 1/R_kk", [ca.vertcat(*[x for block in factor.R_inv for x in block])]),
        ("+ F_ext = J⁻ᵀ τ_ext (Wu eq. 4)", [F_ext]),
        ("+ D_ζ, −D ẋ̃ − K x̃, ẍ_ref (Wu eq. 9)", [ddx_ref]),
        ("+ y = J⁻¹ (ẍ_ref − J̇ q̇)", [y]),
        ("+ τ = RNEA(q, q̇, y) − τ_ext (Wu eq. 8)", [wu.osf_torque(sym, h, factor, ddx_ref)]),
        ("+ status (J near-singular, R_d not a rotation)", [wu.osf_status(ops, factor) + rotation_status]),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(robots_dir() / "g1_upper" / "hierarchy.toml"))
    args = parser.parse_args()
    robot = load_robot("g1_upper", config=args.config)
    sym = symbolic_model(robot)
    ops = opspace(sym, scales=task_scales(robot))
    inputs, parts = stages(sym, ops)
    outputs, previous = [], 0
    for label, exprs in parts:
        outputs += exprs
        count = compute_instructions(inputs, outputs)
        print(f"  {label:<48} {count:>6} (+{count - previous})")
        previous = count
    draft = wu.wu_tau_draft(f"{robot.name}_osf", "osf", sym, ops)
    function = make_function(draft.name, draft.role, draft.inputs, draft.outputs).function
    print(f"meta.json instructions of the osf tau (tau, status): {function.n_instructions()}")


if __name__ == "__main__":
    main()
