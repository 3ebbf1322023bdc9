"""Wu's stacked hierarchy quantities at seeded states, numpy on Pinocchio, for
:mod:`symosc.gains.wu`.

M by ``crba``, frame Jacobians and their time variation LOCAL_WORLD_ALIGNED, C by
``computeCoriolisMatrix``; J (Wu eq. 3), J̄ and J̄⁻¹ (5-6), Λ_i (7b), μ (7c) and μ̄ (10b);
Λ̇ and J̄̇ by forward-mode differentiation of the recursion (Ṁ by a central difference). Two sets: the *path* set, q_rest and
q_rest + U(−0.3, 0.3) rad per joint (clipped to the joint-limit box; symosc has no g1_upper
hierarchy scenario whose path could be sampled instead), and a seeded sample of the
joint-limit box (:func:`symosc.gains.sampling.sample_box`). Velocities are seeded unit
vectors (Λ̇ and μ̄ are linear in q̇).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.gains.sampling import joint_box, sample_box
from symosc.robot import RobotModel

#: Pass threshold of the J conditions: cond(J) = σ_max/σ_min < 1e6, so that F_ext = J⁻ᵀ τ_ext
#: (Wu eq. 4) and B = J̄ J⁻¹ (Wu eq. 10) keep ≥ 10 significant digits in double precision.
MAX_CONDITION = 1e6
#: Skew-symmetry tolerance: ‖sym(Λ̇ − 2μ̄)‖_F / ‖Λ̇‖_F, above the central differences' error.
SKEW_TOLERANCE = 1e-6
#: Step (rad) of the central difference of M along unit q̇ (M does not depend on the task
#: conditioning; J̄̇, Λ̇ are propagated exactly from Ṁ and J̇_i).
STEP = 1e-4
#: Half-width (rad) of the path set around q_rest.
SPREAD = 0.3
NEAR_SAMPLES = 200
BOX_SAMPLES = 1000


@dataclass(frozen=True, eq=False)
class HierarchySamples:
    """Wu's stacked quantities at sampled states (numpy on Pinocchio), N states.

    Attributes:
        q, dq: (N, n) configurations (rad) and unit velocities (rad/s).
        path: (N,) True for the path set (q_rest and around it), False for the box.
        J: (N, n, n) stacked Jacobian (Wu eq. 3).
        Lambda: per level (N, m_i, m_i) natural task inertia Λ_i (Wu eq. 7b).
        dLambda: (N, n, n) Λ̇ along dq; mu_bar: (N, n, n) μ̄ (Wu eqs. 7c, 10b).
        offsets: row offsets of the levels.
        sets: text of the two sets.
    """

    q: np.ndarray
    dq: np.ndarray
    path: np.ndarray
    J: np.ndarray
    Lambda: tuple[np.ndarray, ...]
    dLambda: np.ndarray
    mu_bar: np.ndarray
    offsets: tuple[int, ...]
    sets: dict

    @property
    def sigma(self) -> np.ndarray:
        """(N, n) singular values of J, descending (numpy SVD)."""
        return np.linalg.svd(self.J, compute_uv=False)

    @property
    def regular(self) -> np.ndarray:
        """Indices of the states with cond(J) < :data:`MAX_CONDITION`."""
        sigma = self.sigma
        return np.flatnonzero(sigma[:, 0] / sigma[:, -1] < MAX_CONDITION)


def _inertia(model, data, q: np.ndarray) -> np.ndarray:
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T


def _kinematics(robot: RobotModel, data, q: np.ndarray, dq: np.ndarray):
    """M, Ṁ, C and each level's J_i, J̇_i at (q, q̇): frame origin, world axes (Pinocchio's
    ``getFrameJacobianTimeVariation``); Ṁ by a 4th-order central difference of ``crba`` along
    q̇ (step :data:`STEP`; independent of C, so the skew check also checks C)."""
    euler = [t.name for t in robot.tasks if t.kind == "euler"]
    if euler:
        raise InputError(f"robot '{robot.name}': field tasks: the Wu conditions take pose, position and joint "
                         f"levels, not euler (task '{euler[0]}')")
    model = robot.model
    h = STEP
    dM = (8 * (_inertia(model, data, q + h * dq) - _inertia(model, data, q - h * dq))
          - (_inertia(model, data, q + 2 * h * dq) - _inertia(model, data, q - 2 * h * dq))) / (12 * h)
    M = _inertia(model, data, q)
    C = pin.computeCoriolisMatrix(model, data, q, dq)
    pin.computeJointJacobiansTimeVariation(model, data, q, dq)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    Js, dJs = [], []
    for task in robot.tasks:
        if task.kind == "joints":
            Js.append(np.eye(model.nv)[list(task.rows)])
            dJs.append(np.zeros((task.dim, model.nv)))
            continue
        frame = model.getFrameId(task.frame)
        J = np.reshape(pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED), (6, model.nv))
        dJ = np.reshape(pin.getFrameJacobianTimeVariation(model, data, frame, pin.LOCAL_WORLD_ALIGNED),
                        (6, model.nv))
        Js.append(J[list(task.rows)])
        dJs.append(dJ[list(task.rows)])
    return M, dM, C, Js, dJs


def _projected(M, dM, Js, dJs):
    """J̄ = [J_i N_iᵀ] (Wu eq. 5), J̄⁻¹ = [J̄_i^{M+}] (Wu eq. 6), Λ_i = (J̄_i M⁻¹ J̄_iᵀ)⁻¹ (7b),
    N_1 = I, N_{k+1} = (I − N_k J_kᵀ J̄_k^{M+ᵀ}) N_k (Basso eq. 19), each with its time
    derivative (forward-mode, exact given Ṁ and J̇_i).

    Returns:
        ``(J̄, J̄̇, J̄⁻¹, [Λ_i], [Λ̇_i])``.
    """
    n = M.shape[0]
    M_inv = np.linalg.inv(M)
    dM_inv = -M_inv @ dM @ M_inv
    N, dN = np.eye(n), np.zeros((n, n))
    rows, drows, cols, Lambdas, dLambdas = [], [], [], [], []
    for J, dJ in zip(Js, dJs):
        Jb, dJb = J @ N.T, dJ @ N.T + J @ dN.T
        Lam = np.linalg.inv(Jb @ M_inv @ Jb.T)
        Lam = 0.5 * (Lam + Lam.T)
        dS = dJb @ M_inv @ Jb.T + Jb @ dM_inv @ Jb.T + Jb @ M_inv @ dJb.T
        dLam = -Lam @ dS @ Lam
        Jinv = M_inv @ Jb.T @ Lam
        dJinv = dM_inv @ Jb.T @ Lam + M_inv @ dJb.T @ Lam + M_inv @ Jb.T @ dLam
        P = N @ J.T @ Jinv.T
        dP = dN @ J.T @ Jinv.T + N @ dJ.T @ Jinv.T + N @ J.T @ dJinv.T
        N, dN = N - P @ N, dN - dP @ N - P @ dN
        rows.append(Jb)
        drows.append(dJb)
        cols.append(Jinv)
        Lambdas.append(Lam)
        dLambdas.append(0.5 * (dLam + dLam.T))
    return np.vstack(rows), np.vstack(drows), np.hstack(cols), Lambdas, dLambdas


def _blockdiag(blocks: list[np.ndarray]) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    out, k = np.zeros((n, n)), 0
    for b in blocks:
        out[k:k + b.shape[0], k:k + b.shape[0]] = b
        k += b.shape[0]
    return out


def natural_inertias(robot: RobotModel, q: np.ndarray) -> list[np.ndarray]:
    """The natural Λ_i (Wu eq. 7b) of every level at q (kg, kg·m²)."""
    q = np.asarray(q, dtype=float)
    M, dM, _, Js, dJs = _kinematics(robot, robot.model.createData(), q, np.zeros_like(q))
    return _projected(M, dM, Js, dJs)[3]


def hierarchy_samples(robot: RobotModel, seed: int = 0, near: int = NEAR_SAMPLES,
                      box: int = BOX_SAMPLES) -> HierarchySamples:
    """Evaluate J, Λ_i, Λ̇ and μ̄ at the path set (q_rest + ``near``) and ``box`` box states."""
    data = robot.model.createData()
    lower, upper, box_text = joint_box(robot)
    rng = np.random.default_rng(seed)
    q_rest = np.asarray(robot.q_rest, dtype=float)
    path_q = np.vstack([q_rest, np.clip(q_rest + rng.uniform(-SPREAD, SPREAD, (near, robot.nv)), lower, upper)])
    qs = np.vstack([path_q, sample_box(robot, box, seed)])
    dqs = rng.standard_normal(qs.shape)
    dqs /= np.linalg.norm(dqs, axis=1, keepdims=True)
    offsets = tuple(int(x) for x in np.cumsum([0] + [t.dim for t in robot.tasks]))

    J, Lam, dLam, mu_bar = [], [], [], []
    for q, dq in zip(qs, dqs):
        M, dM, C, Js, dJs = _kinematics(robot, data, q, dq)
        _, dJbar, Jbar_inv, Lambdas, dLambdas = _projected(M, dM, Js, dJs)
        mu = (Jbar_inv.T @ C - _blockdiag(Lambdas) @ dJbar) @ Jbar_inv  # Wu eq. 7c
        J.append(np.vstack(Js))
        Lam.append(Lambdas)
        dLam.append(_blockdiag(dLambdas))
        mu_bar.append(_blockdiag([mu[a:b, a:b] for a, b in zip(offsets[:-1], offsets[1:])]))  # Wu eq. 10b
    sets = {"path": f"q_rest and {near} seeded q_rest + U(−{SPREAD}, {SPREAD}) rad per joint, clipped to the "
                    f"box (seed {seed}; no g1_upper hierarchy scenario path exists)",
            "box": f"{box} states of the {box_text} (sample_box, seed {seed})"}
    return HierarchySamples(qs, dqs, np.arange(len(qs)) < len(path_q), np.array(J),
                            tuple(np.array([L[i] for L in Lam]) for i in range(len(robot.tasks))),
                            np.array(dLam), np.array(mu_bar), offsets, sets)
