"""Two 6×6 double-diagonalisation dampings as scalar code and as one 2-lane stream.

Run:  python benchmarks/paired_dampings.py

The damping (``symosc.damping``) is bound by the latency of its square roots and
divisions. Two of them on independent inputs (the Wu laws' levels 1 and 2 on g1_upper)
can run side by side: paired by seeds (Λ_1 ↔ Λ_2, K_1 ↔ K_2), the generated code computes
both as 2-lane vector operations (``symosc.codegen.lanes``), with the scalar code's bits.
Both variants are generated like a controller's function and timed from the C loop in
interleaved rounds (``symosc.benchmarking.timing.time_variants``) on 64 random SPD
inertias (A Aᵀ + I/2, A standard normal) and diagonal stiffnesses U(100, 1200), ζ = 0.7.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from symosc.benchmarking.timing import time_variants, variant_table
from symosc.controllers.spec import ControllerSpec, LaneFunction, _cse_function, make_function
from symosc.damping import double_diagonalization_damping
from symosc.robot import load_robot

M = 6


def ports() -> tuple[list, list]:
    """(inputs, outputs): two dampings of symmetric Λ inputs (the first named ``q``, which
    the benchmark harness expects) and diagonal K inputs, one ζ."""
    Lambda_1, Lambda_2 = ca.SX.sym("Lambda1", M, M), ca.SX.sym("Lambda2", M, M)
    K_1, K_2, zeta = ca.SX.sym("K1", M), ca.SX.sym("K2", M), ca.SX.sym("zeta")
    D_1 = double_diagonalization_damping((Lambda_1 + Lambda_1.T) / 2, K_1, zeta)
    D_2 = double_diagonalization_damping((Lambda_2 + Lambda_2.T) / 2, K_2, zeta)
    inputs = [("q", Lambda_1, "Λ_1"), ("K1", K_1, ""), ("zeta", zeta, ""), ("Lambda2", Lambda_2, ""), ("K2", K_2, "")]
    return inputs, [("D", ca.vertcat(ca.vec(D_1), ca.vec(D_2)), "D_1, D_2"), ("status", ca.SX(0), "")]


def main() -> None:
    robot = load_robot("panda")  # only for the spec's metadata
    inputs, outputs = ports()
    lane = _cse_function("dampings_lanes", inputs + [("lane_parameters", ca.SX(0, 1), "")], outputs)
    seeds = tuple(((0, k), (3, k)) for k in range(M * M)) + tuple(((1, k), (4, k)) for k in range(M))
    functions = {"scalar": make_function("dampings", "tau", inputs, outputs),
                 "2-lane": make_function("dampings", "tau", inputs, outputs, {},
                                         LaneFunction(function=lane, seeds=seeds, values=()))}
    specs = {label: ControllerSpec(robot=robot, controller="dampings", prefix=f"dampings_{k}", functions=(f,))
             for k, (label, f) in enumerate(functions.items())}
    rng = np.random.default_rng(0)

    def states(entry):
        count = 64
        spd = [a @ a.transpose(0, 2, 1) + 0.5 * np.eye(M) for a in rng.normal(size=(2, count, M, M))]
        return {"q": spd[0], "Lambda2": spd[1], "K1": rng.uniform(100, 1200, (count, M, 1)),
                "K2": rng.uniform(100, 1200, (count, M, 1)), "zeta": np.full((count, 1, 1), 0.7)}

    print(variant_table("two 6×6 dampings", time_variants(specs, "tau", states, rounds=5)))


if __name__ == "__main__":
    main()
