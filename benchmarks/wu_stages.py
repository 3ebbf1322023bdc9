"""Where a Wu law's generated ``tau`` spends its time: the law timed with stages left out.

Run:  python benchmarks/wu_stages.py [LAW]   (default pdmt; g1_upper, robots/g1_upper/hierarchy.toml)

Instruction counts (``benchmarks/wu_structure.py``) do not tell the time of code bound by
the latency of its square roots and divisions. This script builds the law's ``tau`` as
generated and in variants with a stage replaced by something that costs nothing (so the
variants are not the law; they only measure what the stage costs in place):

- **no damping**: D_i = ζ_i K_i instead of the double diagonalisation;
- **no μ̄ y**: μ̄ y = 10⁻³ y instead of the four C u_i products (Wu eq. 10b);
- **no Ḃ y**: Ḃ y = 10⁻³ y (Wu eq. 10d; pdmt does not use it);
- **none of the three**.

Each is timed from the C loop of ``symosc.benchmarking.timing`` on the same 64 states of
``symosc.benchmarking.pinocchio_cpp_wu.wu_states``, in 4 interleaved rounds (lowest and
median round median), with the generated library's flags.
"""

from __future__ import annotations

import sys

import casadi as ca

import symosc.controllers.wu as wu
import symosc.hierarchy as hierarchy
from symosc.benchmarking.pinocchio_cpp_wu import wu_states
from symosc.benchmarking.timing import time_variants, variant_table
from symosc.controllers import build_controller
from symosc.robot import load_robot, robots_dir


def no_damping(Lambda, K, zeta):
    return ca.diag(ca.SX(K) * zeta)


def small(self, y):
    return 1e-3 * y


VARIANTS = {"as generated": {}, "no damping": {"damping": no_damping}, "no μ̄ y": {"mu_bar": small},
            "no Ḃ y": {"dB": small}, "none of the three": {"damping": no_damping, "mu_bar": small, "dB": small}}


def build(robot, law: str, stubs: dict):
    """The law's controller with the stages in ``stubs`` replaced (restored afterwards)."""
    saved = wu.double_diagonalization_damping, hierarchy.StackedLaw.mu_bar, hierarchy.StackedLaw.dB
    try:
        wu.double_diagonalization_damping = stubs.get("damping", saved[0])
        hierarchy.StackedLaw.mu_bar = stubs.get("mu_bar", saved[1])
        hierarchy.StackedLaw.dB = stubs.get("dB", saved[2])
        return build_controller(robot, law)
    finally:
        wu.double_diagonalization_damping, hierarchy.StackedLaw.mu_bar, hierarchy.StackedLaw.dB = saved


def main(law: str) -> None:
    robot = load_robot("g1_upper", config=robots_dir() / "g1_upper" / "hierarchy.toml")
    specs = {name: build(robot, law, stubs) for name, stubs in VARIANTS.items()}
    timings = time_variants(specs, "tau", lambda entry: wu_states(robot, entry, 64))
    print(variant_table(f"{law} tau", timings, per_instruction=True))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "pdmt")
