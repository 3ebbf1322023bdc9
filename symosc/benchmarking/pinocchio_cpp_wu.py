"""The Pinocchio C++ baseline of the Wu, Ott, Dietrich laws (``osf``, ``hpdplus``,
``hpdplus_eff``, ``pdmt`` of :mod:`symosc.controllers.wu`) for ``symosc bench``.

``templates/pinocchio_wu.cpp.j2`` computes the same torque as the generated ``tau`` of
each law, as a Pinocchio expert would (its header lists the passes and identities):
``osf`` (Wu eqs. 8-9) from ``forwardKinematics(q, q̇, 0)``, the joint Jacobians of its
placements, one LU of the square stacked J (Wu eq. 3), needing neither Λ_i nor J̄, and
τ = M y + h − τ_ext as one ``rnea(q, q̇, y)``; the hierarchical laws (Wu eqs. 10a-e, 12-14)
from ``crba(Convention::WORLD)`` and one ``computeCoriolisMatrix`` (C and J̇), the
tree-sparse U D Uᵀ of M, the block LDLᵀ J M⁻¹ Jᵀ = B⁻¹ diag{Λ_i⁻¹} B⁻ᵀ (Sentis–Khatib's Λ_i
and B = J̄ J⁻¹ at once), the laws reassociated as :mod:`symosc.controllers.wu` computes them
(pdmt without Ḃ and μ v, which cancel; HPD+ with one Ḃ ẋ̃ as matrix-vector products), only
μ̄'s diagonal blocks as matrices, and the double-diagonalisation damping by Eigen's
``GeneralizedSelfAdjointEigenSolver`` on the m_i×m_i blocks.

The states are those of :func:`symosc.benchmarking.states.bench_states` (Table I gains,
the natural Λ_i,des of ``osf`` at q_rest: the inputs' defaults), kept where the stacked J
is well conditioned, with a seeded external torque τ_ext so that the F_ext terms are
exercised.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from symosc.benchmarking.pinocchio_cpp import (
    BaselineUnavailable, _numbers, build_baseline, frame_text, joints_text, run_program,
)
from symosc.benchmarking.states import bench_states
from symosc.robot import RobotModel

#: States are kept where the stacked J (Wu eq. 3) has cond(J) below this (the relative
#: torque check; tests/test_hierarchy.py uses the same bound).
MAX_STACKED_COND = 1e3
#: Seeded external joint torque of the states: τ_ext = U(±TAU_EXT) N·m per joint.
TAU_EXT = 5.0


def wu_law(controller: str) -> bool:
    """Whether ``controller`` is one of the Wu laws this baseline implements."""
    from symosc.controllers.wu import LAWS

    return controller in LAWS


def baseline_name(law: str) -> str:
    """The baseline's row in ``symosc bench``: the law and the passes the template makes."""
    passes = "FK+joint Jacobians, LU of J, rnea" if law == "osf" else "crba WORLD+Coriolis, UDU^T, block LDL^T"
    return f"Pinocchio C++ {law} ({passes})"


def stacked_jacobian(robot: RobotModel, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """J = [J_1; …; J_r] (Wu eq. 3) at q: :func:`symosc.hierarchy.numeric_stacked_jacobian`."""
    from symosc.hierarchy import numeric_stacked_jacobian  # via symosc.controllers: no import cycle

    return numeric_stacked_jacobian(robot, q, data)


def wu_states(robot: RobotModel, entry: dict, count: int = 64, seed: int = 0) -> dict[str, np.ndarray]:
    """Inputs of the ``tau`` function ``entry`` (meta.json) for ``count`` seeded states.

    Those of :func:`~symosc.benchmarking.states.bench_states` whose stacked J has cond(J)
    < :data:`MAX_STACKED_COND`, and τ_ext = U(±:data:`TAU_EXT`) N·m (seeded) where the
    law has a ``tau_ext`` input.
    """
    data = robot.model.createData()
    draw = bench_states(robot, entry, 4 * count, seed=seed)
    keep = [i for i, q in enumerate(draw["q"][:, :, 0])
            if np.linalg.cond(stacked_jacobian(robot, data, q)) < MAX_STACKED_COND][:count]
    if len(keep) < count:
        raise BaselineUnavailable(f"only {len(keep)} of {4 * count} states have cond(J) < {MAX_STACKED_COND:g}")
    values = {name: np.ascontiguousarray(value[keep]) for name, value in draw.items()}
    if "tau_ext" in values:
        rng = np.random.default_rng(seed + 1)
        values["tau_ext"] = rng.uniform(-TAU_EXT, TAU_EXT, values["tau_ext"].shape)
    return values


def model_text(robot: RobotModel) -> str:
    """The Wu baseline's model file: joints, gravity, then per level ``frame`` (parent joint,
    placement, row count, frame rows) or ``joints`` (count, joint velocity indices).

    Raises:
        BaselineUnavailable: a joint kind, an ``euler`` level or a robot with nq ≠ nv.
    """
    if robot.model.nq != robot.model.nv:
        raise BaselineUnavailable("the Wu C++ baseline needs nq = nv (a square hierarchy)")
    lines = joints_text(robot) + [_numbers(robot.model.gravity.linear), str(len(robot.tasks))]
    for task in robot.tasks:
        rows = [str(len(task.rows)), *[str(r) for r in task.rows]]
        if task.kind == "joints":
            lines.append(" ".join(["joints", *rows]))
        elif task.kind in ("pose", "position", "orientation"):
            lines.append(" ".join(["frame", frame_text(robot, task.frame), *rows]))
        else:
            raise BaselineUnavailable(f"task '{task.name}': {task.kind} levels are not in the Wu C++ baseline")
    return "\n".join(lines) + "\n"


def state_matrix(robot: RobotModel, law: str, inputs: dict[str, np.ndarray]) -> np.ndarray:
    """The states file: per state q, dq, τ_ext (zeros if the law has none), then per level
    [x_d], [R_d column-major], v_d, a_d, K, ζ, D, [Λ_des (``osf``)]."""
    count = len(inputs["q"])

    def flat(name: str) -> np.ndarray:
        return np.asarray(inputs[name], dtype=float).transpose(0, 2, 1).reshape(count, -1)

    blocks = [flat("q"), flat("dq"), flat("tau_ext") if "tau_ext" in inputs else np.zeros((count, robot.nv))]
    for i, task in enumerate(robot.tasks, start=1):
        names = [f"x{i}_d"] if task.kind == "joints" or task.has_position else []
        names += [f"R{i}_d"] if task.kind != "joints" and task.has_orientation else []
        names += [f"v{i}_d", f"a{i}_d", f"K{i}", f"zeta{i}", f"D{i}"] + ([f"Lambda{i}_des"] if law == "osf" else [])
        blocks += [flat(name) for name in names]
    return np.hstack(blocks)


def run_wu_baseline(robot: RobotModel, law: str, inputs: dict[str, np.ndarray], repeats: int, iterations: int,
                    progress=None, keep: Path | None = None):
    """Time the baseline of ``law`` on the states ``inputs`` ({name: (N, rows, cols)}).

    Returns:
        (median ns/call, best ns/call, tau (N, nv) of the first pass[, rerun] with ``keep``).
    """
    binary = build_baseline(progress, program="pinocchio_wu")
    return run_program(binary, [law], model_text(robot), state_matrix(robot, law, inputs), robot.nv, repeats,
                       iterations, keep)
