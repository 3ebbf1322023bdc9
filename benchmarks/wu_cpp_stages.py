"""Where the Pinocchio C++ baseline of a hierarchical Wu law spends its time, stage by stage.

Run:  python benchmarks/wu_cpp_stages.py [LAW]   (hpdplus, hpdplus_eff or pdmt; default pdmt;
      g1_upper, robots/g1_upper/hierarchy.toml)

``symosc bench --controller LAW`` compares the generated torque with the hand-written
Pinocchio C++ of the same law (``templates/pinocchio_wu.cpp.j2``). This script builds that
program a second time with exits after each stage (``build_baseline(stages=True)``; the
law returns after stage ``$SYMOSC_STOP_AFTER``) and times it up to every stage, on the
states of ``symosc bench`` (``symosc.benchmarking.pinocchio_cpp_wu.wu_states``), in 3
interleaved rounds of 15 repeats. A stage's time is the difference of the lowest repeats
up to it and up to the stage before, so on this shared machine a small stage can come out slightly
negative. The side-by-side table of the generated law is ``benchmarks/wu_stages.py``.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from symosc.api import generate
from symosc.benchmarking.pinocchio_cpp import build_baseline, run_program
from symosc.benchmarking.pinocchio_cpp_wu import model_text, run_wu_baseline, state_matrix, wu_states
from symosc.benchmarking.states import resolve_robot
from symosc.robot import robots_dir

#: The stages in the order of ``hierarchy_law`` in the template; the last one runs to the end.
STAGES = (
    "crba(Convention::WORLD): M, g",
    "computeCoriolisMatrix: C, Ṁ, J̇ of the joints",
    "task kinematics: J, J̇, errors",
    "U D Uᵀ of M, A = J M⁻¹ Jᵀ, G = M⁻¹ Jᵀ",
    "block LDLᵀ of A: Δ_i, Λ_i, P",
    "B = P⁻¹, J̄⁻¹ = G Bᵀ Λ",
    "C J̄⁻¹, J̇ J̄⁻¹",
    "μ_ii (Wu eq. 10b)",
    "dampings: GeneralizedSelfAdjointEigenSolver per level",
    "the rest: h, F_ext, Ḃ ẋ̃ (HPD+), the torque",
)
ROUNDS, REPEATS, ITERATIONS = 3, 15, 10000


def main(law: str = "pdmt") -> None:
    robot = resolve_robot("g1_upper", robots_dir() / "g1_upper" / "hierarchy.toml")
    with tempfile.TemporaryDirectory(prefix="symosc-wu-cpp-") as out:
        meta = json.loads(Path(generate(robot, law, out=out, build=False), "meta.json").read_text())
    entry = next(f for f in meta["functions"] if f["role"] == "tau")
    inputs = wu_states(robot, entry)
    binary = build_baseline(print, program="pinocchio_wu", stages=True)
    text, states = model_text(robot), state_matrix(robot, law, inputs)
    lowest = [np.inf] * len(STAGES)
    for _ in range(ROUNDS):
        for k in range(len(STAGES)):
            os.environ["SYMOSC_STOP_AFTER"] = str((k + 1) % len(STAGES))  # 0: the whole law
            _, best, tau = run_program(binary, [law], text, states, robot.nv, REPEATS, ITERATIONS)
            lowest[k] = min(lowest[k], best)
    os.environ.pop("SYMOSC_STOP_AFTER")
    _, _, tau_baseline = run_wu_baseline(robot, law, inputs, 3, 200)
    difference = np.max(np.abs(tau - tau_baseline)) / np.max(np.abs(tau_baseline))
    print(f"{law}: Pinocchio C++ baseline by stage, g1_upper, {len(states)} states, lowest of {ROUNDS} x {REPEATS} repeats")
    print(f"whole law from the stage build vs the baseline build: max relative torque difference {difference:.1e}")
    print("| stage | up to here, ns | stage, ns |")
    print("|---|---:|---:|")
    before = 0.0
    for name, total in zip(STAGES, lowest):
        print(f"| {name} | {total:.0f} | {total - before:.0f} |")
        before = total


if __name__ == "__main__":
    main(*sys.argv[1:])
