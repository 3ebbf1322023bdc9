"""What the outputs of a robot's ``osc`` ``opspace`` function cost: the function timed with groups left out.

Run:  python benchmarks/opspace_outputs.py [ROBOT]   (default g1_upper; ``talos`` is
      symosc.benchmarking.states.talos_robot)

The ``opspace`` role (``symosc.controllers.spec.opspace_draft``) returns M, h, g and per
task J, J̇q̇, Λ, μ, p, J̄ and N, plus the stacked Jacobian and its inverse. This script builds
the robot's ``osc`` controller as generated and with output groups removed from
``opspace`` (cumulatively: the projectors N; then Jstack and Jstack_inv; then J̄; then every
task quantity, leaving M, h and g), and times each ``opspace`` from the C loop of
``symosc.benchmarking.timing`` on the same states of ``bench_states``, in 4 interleaved
rounds (lowest and median round median), with the generated library's flags. The rows
tell what each group adds, and the last one what the dynamics alone cost.
"""

from __future__ import annotations

import dataclasses
import sys

import symosc.controllers.osc as osc
from symosc.benchmarking.states import bench_states, resolve_robot
from symosc.benchmarking.timing import time_variants, variant_table
from symosc.controllers import build_controller

GROUPS = {"as generated": (), "without N": ("N",), "without N, Jstack, Jstack_inv": ("N", "Jstack", "Jstack_inv"),
          "without N, Jstack, Jstack_inv, J̄": ("N", "Jstack", "Jstack_inv", "Jbar"),
          "M, h, g only": ("N", "Jstack", "Jstack_inv", "Jbar", "J", "dJdq", "Lambda", "mu", "p")}


def dropped(name: str, groups: tuple[str, ...]) -> bool:
    """True when output ``name`` is in one of ``groups`` (a group is a name, or a name
    followed by a task number)."""
    return any(name == g or (name.startswith(g) and name[len(g):].isdigit()) for g in groups)


def build(robot, groups: tuple[str, ...]):
    """The robot's ``osc`` controller with the ``opspace`` outputs of ``groups`` removed."""
    draft = osc.opspace_draft

    def reduced(prefix, ops):
        full = draft(prefix, ops)
        return dataclasses.replace(full, outputs=[o for o in full.outputs if not dropped(o[0], groups)])

    osc.opspace_draft = reduced
    try:
        return build_controller(robot, "osc")
    finally:
        osc.opspace_draft = draft


def main(name: str) -> None:
    robot = resolve_robot(name)
    specs = {label: build(robot, groups) for label, groups in GROUPS.items()}
    print(variant_table(f"{name} opspace", time_variants(specs, "opspace", lambda entry: bench_states(robot, entry))))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "g1_upper")
