"""The Wu laws' stacked quantities as functions of their own: how fast each runs per instruction.

Run:  python benchmarks/wu_pieces.py   (g1_upper, robots/g1_upper/hierarchy.toml)

Functions of (q, q̇, y) on g1_upper's four-level hierarchy (``symosc.hierarchy.StackedLaw``),
each generated like a controller's (CSE, 2-lane code for the mirrored arms, and, in the
rows marked *plain*, without the 2-lane code), timed from the C loop in interleaved
rounds (``symosc.benchmarking.timing.time_variants``):

- **Λ_i, B**: M and its factor, the kinematics, J, Y = L⁻ᵀ Jᵀ and the block LDLᵀ of
  J M⁻¹ Jᵀ (every Λ_i and B);
- **+ C q̇**: the same and c = C q̇;
- **+ four ∂c/∂q̇ u**: the same and four forward derivatives of c (u = y, 2y, y², y³ entry
  by entry), the products behind μ̄ y;
- **+ μ̄ y**: Λ_i, B and μ̄ y (Wu eq. 10b) as the laws compute it.

ns per CasADi instruction tells code bound by floating-point throughput (about 0.1 on this
machine, the ``osc`` torque) from code bound by dependency chains or instruction fetch.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.benchmarking.states import bench_states
from symosc.benchmarking.timing import time_variants, variant_table
from symosc.controllers.spec import ControllerSpec, lane_function, make_function, state_inputs
from symosc.hierarchy import stacked_law
from symosc.opspace import opspace, task_scales
from symosc.robot import load_robot, robots_dir
from symosc.symbolic import symbolic_model

PIECES = ("Λ_i, B", "+ C q̇", "+ four ∂c/∂q̇ u", "+ μ̄ y")


def piece(robot, sym, label: str) -> tuple[list, list]:
    """(inputs, outputs) of one piece on the model ``sym``."""
    s = stacked_law(opspace(sym, scales=task_scales(robot)))
    y = ca.SX.sym("y", sym.robot.nv)
    base = ca.vertcat(*[ca.vec(Lambda) for Lambda in s.Lambda], ca.vec(s.B))
    extra = {"Λ_i, B": [], "+ C q̇": [sym.c],
             "+ four ∂c/∂q̇ u": [ca.vec(ca.jtimes(sym.c, sym.dq, ca.horzcat(y, 2 * y, y * y, y * y * y)))],
             "+ μ̄ y": [s.mu_bar(y)]}[label]
    return (state_inputs(sym) + [("y", y, "task-space vector")],
            [("out", ca.vertcat(base, *extra), ""), ("status", ca.SX(0), "")])


def main() -> None:
    robot = load_robot("g1_upper", config=robots_dir() / "g1_upper" / "hierarchy.toml")
    sym, lock_step = symbolic_model(robot), symbolic_model(robot, lanes=True)
    specs = {}
    for k, label in enumerate(PIECES):
        inputs, outputs = piece(robot, sym, label)
        lane_inputs, lane_outputs = piece(robot, lock_step, label)
        for plain in (False, True):
            name = f"wu_piece{k}" + ("_plain" if plain else "")
            lanes = None if plain else lane_function(lock_step, name, lane_inputs, lane_outputs)
            function = make_function(name, "tau", inputs, outputs, {}, lanes)
            specs[label + (", plain" if plain else "")] = ControllerSpec(robot=robot, controller="pieces",
                                                                          prefix=f"g1_upper_{name}",
                                                                          functions=(function,))

    def states(entry):
        values = bench_states(robot, {"inputs": [p for p in entry["inputs"] if p["name"] in ("q", "dq")]})
        values["y"] = np.random.default_rng(0).uniform(-1.0, 1.0, (len(values["q"]), robot.nv, 1))
        return values

    print(variant_table("g1_upper piece", time_variants(specs, "tau", states), per_instruction=True))


if __name__ == "__main__":
    main()
