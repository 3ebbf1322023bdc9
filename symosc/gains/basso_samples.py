"""Algorithm 1's rank analysis of a task list at sampled states, numpy on Pinocchio, for
:mod:`symosc.gains.basso`.

Per state x = (q, q̇) — the rank quantities depend on q only — with M the inertia the
``tpfl`` controller uses (Pinocchio's CRBA plus the hydrodynamic added mass
Σ J_kᵀ M_A J_k of :func:`symosc.hydro.hydro_forces` where the robot has a ``hydro.toml``
with ``added_mass = true``, Basso eq. 89b), in priority order i = 1, …, k:

- P_i = Ň_i J_iᵀ (n×m_i), the matrix of Basso eq. (69), with Ň_1 = I and Ň_{i+1} from
  eq. (19) with the reduced Ĵ_i (Algorithm 1 step 6). The projectors are the dynamically
  consistent (M⁻¹-weighted) ones of eqs. (15)-(19): N_{i+1} = (I − N_i Ĵ_iᵀ J̄_iᵀ) N_i,
  J̄_i = M⁻¹ Ĵ_iᵀ Λ_i (18), Λ_i = (Ĵ_i M⁻¹ N_i Ĵ_iᵀ)⁻¹ (17). While the higher-priority tasks
  are compatible, Ň_i is eq. (19)'s N_i.
- σ(P_i): its singular values (numpy SVD, descending).
- The rank decision of Algorithm 1 step 2 as the controller makes it
  (:mod:`symosc.controllers.tpfl_form`): scipy's column-pivoted QR of P_i (LAPACK xGEQP3),
  column j of P_i (row j of y_i) kept if it is among the pivots whose
  |R_kk| > :data:`~symosc.controllers.tpfl_form.RANK_TOLERANCE` · max_j ‖J_i[j, :]‖. The
  number kept is m̌_i, the controllable dimensions of task i.

Task Jacobians are those of the task errors y_i at zero error (σ_d = σ(q)), as the
controller sees them when its references sit at the state: ``pose`` J = diag(Rᵀ, Rᵀ) J_w,
the frame's own axes (Basso eq. 91 with R_d = R, so log(R_dᵀR) = 0 and J_l⁻¹ = I);
``position`` the world-axes rows of J_w (R_d = I); ``joints`` the selection rows. J_w is
Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian. σ(P_i) does not depend on these rotations
(orthogonal row transforms of J_i), the kept rows may.

Sampled configurations: the start state q_rest, then seeded joint positions uniform in the
joint limits and, for a free-flyer root, a uniformly random base orientation (normalised
Gaussian quaternion, Pinocchio's order x, y, z, w) at q_rest's base position (nothing here
depends on the base position).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from symosc.controllers.tpfl_form import RANK_TOLERANCE
from symosc.errors import InputError
from symosc.hydro import HydroModel, hydro_forces, hydro_model
from symosc.robot import RobotModel, Task


@dataclass(frozen=True, eq=False)
class TaskRanks:
    """Algorithm 1's rank analysis of every task at N states.

    Attributes:
        q: (N, nq) configurations; row 0 is the start state.
        sigma: per task (N, m_i) singular values of Ň_i J_iᵀ, descending (units of J_i:
            m/m, rad/rad, or 1 for joint and angular rows).
        R_abs: per task (N, m_i) |R_kk| of its column-pivoted QR, non-increasing.
        threshold: per task (N,) the rank threshold RANK_TOLERANCE · max_j ‖J_i[j, :]‖.
        kept: per task (N, m_i) True for a kept row of y_i (the mask E_i).
        sets: text of the sampled set.
    """

    q: np.ndarray
    sigma: tuple[np.ndarray, ...]
    R_abs: tuple[np.ndarray, ...]
    threshold: tuple[np.ndarray, ...]
    kept: tuple[np.ndarray, ...]
    sets: str

    @property
    def rank(self) -> np.ndarray:
        """(N, k) controllable dimensions m̌_i per state and task."""
        return np.stack([E.sum(axis=1) for E in self.kept], axis=1)


def inertia(robot: RobotModel, q: np.ndarray, hydro: HydroModel | None) -> np.ndarray:
    """M(q) of the controller: CRBA (symmetrised) + the added mass of ``hydro`` (Basso eq. 89b)."""
    model = robot.model
    M = pin.crba(model, model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    if hydro is not None and hydro.with_added_mass:
        M = M + hydro_forces(hydro, model, q, np.zeros(model.nv), coriolis=False).M_A
    return M


def task_jacobians(robot: RobotModel, tasks: tuple[Task, ...], q: np.ndarray) -> list[np.ndarray]:
    """J_i (m_i×nv) of the task errors at zero error (module docstring)."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out = []
    for task in tasks:
        if task.kind == "joints":
            out.append(np.eye(model.nv)[list(task.rows)])
            continue
        if task.kind == "euler":
            raise InputError(f"task '{task.name}': controller tpfl does not take euler tasks "
                             "(pose, position, orientation or joints)")
        frame = model.getFrameId(task.frame)
        J = np.array(pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)).reshape(6, model.nv)
        if task.has_orientation:
            Rt = data.oMf[frame].rotation.T
            J = np.vstack([Rt @ J[:3], Rt @ J[3:]])
        out.append(J[list(task.rows)])
    return out


def algorithm1(M: np.ndarray, Js: list[np.ndarray]):
    """σ(Ň_i J_iᵀ), |R_kk|, thresholds and kept masks per task (Basso Algorithm 1, eqs. 17-19).

    Returns:
        Per task a tuple ``(sigma, R_abs, threshold, kept)``.
    """
    n = M.shape[0]
    M_inv = np.linalg.inv(M)
    N = np.eye(n)
    out = []
    for J in Js:
        P = N @ J.T  # Basso eq. (69)
        sigma = np.linalg.svd(P, compute_uv=False)
        R, pivots = scipy.linalg.qr(P, pivoting=True, mode="r")
        threshold = RANK_TOLERANCE * float(np.max(np.linalg.norm(J, axis=1)))
        R_abs = np.abs(np.diag(R))
        kept = np.zeros(J.shape[0], dtype=bool)
        kept[pivots[:int(np.sum(R_abs > threshold))]] = True
        out.append((sigma, R_abs, threshold, kept))
        if kept.any():  # steps 5-6: Λ̌_i (17) and Ň_{i+1} (19) with Ĵ_i
            J_r = J[kept]
            Lambda = np.linalg.inv(J_r @ M_inv @ N @ J_r.T)
            N = (np.eye(n) - N @ J_r.T @ Lambda @ J_r @ M_inv) @ N
    return out


def sample_configurations(robot: RobotModel, count: int, seed: int = 0) -> tuple[np.ndarray, str]:
    """q_rest, then ``count`` seeded configurations (module docstring) and the set's text.

    Raises:
        InputError: a joint other than 1-DOF revolute/prismatic below an optional free-flyer root.
    """
    model = robot.model
    q_rest = np.asarray(robot.q_rest, dtype=float)
    start = 7 if robot.floating_base else 0
    first = 2 if robot.floating_base else 1
    if any(model.nqs[j] != 1 or model.nvs[j] != 1 for j in range(first, model.njoints)):
        raise InputError(f"robot '{robot.name}': verify --controller tpfl samples 1-DOF joints below an "
                         "optional free-flyer root only")
    lower = np.array(model.lowerPositionLimit[start:], dtype=float)
    upper = np.array(model.upperPositionLimit[start:], dtype=float)
    open_ = ~np.isfinite(lower) | ~np.isfinite(upper) | (np.abs(lower) > 1e10) | (np.abs(upper) > 1e10) \
        | (upper <= lower)
    lower[open_], upper[open_] = -np.pi, np.pi
    rng = np.random.default_rng(seed)
    qs = np.tile(q_rest, (count + 1, 1))
    qs[1:, start:] = rng.uniform(lower, upper, (count, lower.size))
    text = f"q_rest and {count} seeded states (seed {seed}): joints uniform in their limits"
    if open_.any():
        text += " ([-π, π] where unlimited)"
    if robot.floating_base:
        quaternions = rng.standard_normal((count, 4))
        qs[1:, 3:7] = quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)
        text += ", base orientation uniform on SO(3) at q_rest's base position"
    return qs, text


def task_ranks(robot: RobotModel, qs: np.ndarray, sets: str, tasks: tuple[Task, ...] | None = None) -> TaskRanks:
    """:class:`TaskRanks` of ``tasks`` (default the robot's) at the configurations ``qs``."""
    tasks = tuple(tasks if tasks is not None else robot.tasks)
    hydro = hydro_model(robot)
    rows = [algorithm1(inertia(robot, q, hydro), task_jacobians(robot, tasks, q)) for q in qs]
    field = [tuple(np.array([state[i][f] for state in rows]) for i in range(len(tasks))) for f in range(4)]
    return TaskRanks(np.asarray(qs, dtype=float), *field, sets)
