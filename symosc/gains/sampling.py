"""States of the joint-limit box and the dynamics quantities evaluated on them.

The gain conditions need ``A(q)`` (plant inertia), ``Â(q)`` (the controller's model,
Vuong eqs. (6), (28)) and the task Jacobian ``J(q)`` on many states. An *evaluator* is any
callable ``q ↦ (M, J)``; the default one is Pinocchio (``crba`` with the upper triangle
symmetrised, ``computeFrameJacobian`` in LOCAL_WORLD_ALIGNED, rows of ``tasks[0]``; an
``euler`` task's J is J_aω = T(O)⁻¹ J_gω, admittance paper eq. (39)). An
evaluator may also carry a ``batch`` attribute ``Q (N, nq) ↦ (M (N,n,n), J (N,m,n))``
(e.g. a compiled evaluator), which is then used instead of the per-state loop.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import Callable

import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.gains.discrete import omega_eigenvalues
from symosc.robot import RobotModel
from symosc.symbolic.euler import numeric_euler

Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def joint_box(robot: RobotModel) -> tuple[np.ndarray, np.ndarray, str]:
    """The set over which constants are bounded: the joint-limit box.

    Returns:
        ``lower, upper`` (nq) and a description; infinite or absent limits of a revolute
        joint are replaced by ``[-π, π]`` (said in the description).

    Raises:
        InputError: floating-base or multi-DOF joints (not supported by the sampler).
    """
    model = robot.model
    if robot.floating_base or any(model.nqs[j] != 1 for j in range(1, model.njoints)):
        raise InputError(f"robot '{robot.name}': verify samples 1-DOF joints only "
                         "(floating base, spherical or continuous joints are not supported)")
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    open_ = ~np.isfinite(lower) | ~np.isfinite(upper) | (np.abs(lower) > 1e10) | (np.abs(upper) > 1e10) \
        | (upper <= lower)
    lower[open_], upper[open_] = -np.pi, np.pi
    text = "joint-limit box lowerPositionLimit ≤ q ≤ upperPositionLimit"
    if open_.any():
        text += f" ([-π, π] for the unlimited joints {[model.names[i + 1] for i in np.flatnonzero(open_)]})"
    return lower, upper, text


def sample_box(robot: RobotModel, count: int, seed: int = 0) -> np.ndarray:
    """``count`` configurations uniform in :func:`joint_box`, plus its centre, q_rest and corners.

    The first rows are deterministic (centre, ``q_rest`` clipped to the box, and up to 64
    vertices of the box) so that sup/inf at a vertex are seen.
    """
    lower, upper, _ = joint_box(robot)
    rng = np.random.default_rng(seed)
    n = lower.size
    fixed = [0.5 * (lower + upper), np.clip(robot.q_rest, lower, upper)]
    vertices = min(64, 2**n)
    bits = rng.integers(0, 2, (vertices, n)) if 2**n > 64 else \
        ((np.arange(vertices)[:, None] >> np.arange(n)) & 1)
    fixed.extend(np.where(bits, upper, lower))
    random = rng.uniform(lower, upper, (max(count - len(fixed), 0), n))
    return np.vstack([np.array(fixed), random])[: max(count, len(fixed))]


def pinocchio_evaluator(robot: RobotModel, task: int = 0) -> Evaluator:
    """``q ↦ (M(q), J(q))`` with Pinocchio for ``robot.tasks[task]``.

    M: ``crba`` (upper triangle symmetrised); J: ``computeFrameJacobian`` at the task frame,
    LOCAL_WORLD_ALIGNED, rows ``tasks[task].rows`` (joint tasks: selector rows; ``euler``
    tasks: the kept rows of J_aω = T(O)⁻¹ J_gω, the admittance paper's eq. (39), with T⁻¹
    bounded at the representation singularity as in the generated opspace function,
    :func:`symosc.symbolic.euler.numeric_euler`).
    """
    model = robot.model
    data = model.createData()
    spec = robot.tasks[task]
    if spec.kind == "joints":
        selector = np.eye(model.nv)[list(spec.rows)]
    else:
        frame_id = model.getFrameId(spec.frame)
        rows = list(spec.rows)

    def evaluate(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M = pin.crba(model, data, np.asarray(q, dtype=float))
        M = np.triu(M) + np.triu(M, 1).T
        if spec.kind == "joints":
            return M, selector.copy()
        J = np.asarray(pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED),
                       dtype=float).reshape(6, model.nv)
        if spec.kind == "euler":
            rotation = pin.updateFramePlacement(model, data, frame_id).rotation  # at q
            return M, (numeric_euler(rotation, spec.convention)[1] @ J[3:])[rows]
        return M, J[rows]

    return evaluate


def compiled_evaluator(controller, threads: int | None = None) -> Evaluator:
    """``q ↦ (M, J1)`` from a generated controller's ``opspace`` function, batched.

    Args:
        controller: ``symosc.load(folder)`` of any controller with an ``opspace`` role
            (its M and J1 are the same quantities as :func:`pinocchio_evaluator`'s).
        threads: threads of the batched call (default: all cores).

    Returns:
        An evaluator whose ``batch`` attribute runs ``symosc.batch.BatchEvaluator`` over all
        states at once (dq = 0; M and J do not depend on it).
    """
    from symosc.batch import BatchEvaluator

    batch_eval = BatchEvaluator(controller, "opspace", threads)

    def batch(qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qs = np.ascontiguousarray(qs, dtype=float)
        out = batch_eval(q=qs, dq=np.zeros((len(qs), qs.shape[1])))
        M, J = out["M"], out["J1"]
        return M.reshape(len(qs), qs.shape[1], -1), J.reshape(len(qs), -1, qs.shape[1])

    def evaluate(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M, J = batch(np.asarray(q, dtype=float)[None])
        return M[0], J[0]

    evaluate.batch = batch
    return evaluate


def evaluate_many(evaluator: Evaluator, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply an evaluator to every row of ``qs``; uses ``evaluator.batch`` when present."""
    batch = getattr(evaluator, "batch", None)
    if batch is not None:
        M, J = batch(qs)
        return np.asarray(M, dtype=float), np.asarray(J, dtype=float)
    pairs = [evaluator(q) for q in qs]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


def model_robot(robot: RobotModel, model: RobotModel | None = None, mass_error: float | None = None,
                seed: int = 0, factors: dict | None = None) -> tuple[RobotModel, str]:
    """The controller's model Â (Vuong eqs. (6)-(7), (28)): nominal, given, or perturbed.

    Args:
        robot: the plant (A).
        model: an explicit second RobotModel for Â (same joints).
        mass_error: random per-link mass/inertia factors in ``[1 - e, 1 + e]``
            (``symosc.sim.perturb.perturb_robot``).
        seed: seed of those factors.
        factors: explicit {link or joint: factor}, or ``{"*": f}`` for a uniform factor.

    Returns:
        The model robot and a label for reports.
    """
    if model is not None:
        if model.nv != robot.nv:
            raise InputError(f"model robot '{model.name}' has nv = {model.nv}, plant '{robot.name}' has {robot.nv}")
        return model, f"model robot '{model.name}'"
    if mass_error is None and not factors:
        return robot, "nominal (Â = A)"
    from symosc.sim.perturb import perturb_robot

    if factors and "*" in factors:
        f = float(factors["*"])
        names = {robot.model.names[j]: f for j in range(1, robot.model.njoints)}
        return perturb_robot(robot, factors=names), f"uniform mass/inertia factor {f:g}"
    perturbed = perturb_robot(robot, scale=mass_error, factors=factors, seed=seed)
    label = f"random per-link factors in [{1 - (mass_error or 0):g}, {1 + (mass_error or 0):g}], seed {seed}" \
        if mass_error is not None else f"factors {factors}"
    return perturbed, label


@dataclass(frozen=True, eq=False)
class Samples:
    """Sampled states with plant/model inertia and Jacobian.

    Attributes:
        q: (N, nq) configurations.
        A: (N, n, n) plant inertia (Vuong eq. (1)).
        Ahat: (N, n, n) model inertia Â.
        J: (N, m, n) task Jacobian.
        box: description of the sampled set.
        model_label: which Â.
    """

    q: np.ndarray
    A: np.ndarray
    Ahat: np.ndarray
    J: np.ndarray
    box: str
    model_label: str

    @cached_property
    def omega(self) -> tuple[np.ndarray, np.ndarray]:
        """``(eig_q (N, n), eig_x (N, m))``: eigenvalues of Ω_q = A⁻¹Â and Ω_x = Λ⁻¹Λ̂ per
        state (:func:`~symosc.gains.discrete.omega_eigenvalues`), computed on first use."""
        return omega_eigenvalues(self.A, self.Ahat, self.J)


def sample_states(robot: RobotModel, count: int = 10_000, seed: int = 0, model: RobotModel | None = None,
                  model_label: str = "nominal (Â = A)", evaluator: Evaluator | None = None,
                  model_evaluator: Evaluator | None = None) -> Samples:
    """Evaluate A, Â, J on :func:`sample_box` states.

    Args:
        robot: the plant.
        count: number of states (≥ 10⁴ for the reported constants).
        seed: random seed.
        model: robot giving Â (default: the plant, Â = A).
        model_label: description of Â.
        evaluator, model_evaluator: ``q ↦ (M, J)`` for the plant and the model; default
            :func:`pinocchio_evaluator`.
    """
    qs = sample_box(robot, count, seed)
    evaluator = evaluator or pinocchio_evaluator(robot)
    A, J = evaluate_many(evaluator, qs)
    if model is None and model_evaluator is None:
        Ahat = A
    else:
        Ahat, _ = evaluate_many(model_evaluator or pinocchio_evaluator(model), qs)
    return Samples(q=qs, A=A, Ahat=Ahat, J=J, box=joint_box(robot)[2], model_label=model_label)


def with_model(samples: Samples, model: RobotModel, model_label: str) -> Samples:
    """Samples of another controller model on the same states.

    Args:
        samples: states with the plant's A and J.
        model: robot giving Â (Pinocchio, :func:`pinocchio_evaluator`).
        model_label: description of Â.

    Returns:
        ``samples`` with Â from ``model``: what :func:`sample_states` with ``model`` gives
        for the same robot, count and seed, without re-evaluating A and J.
    """
    Ahat, _ = evaluate_many(pinocchio_evaluator(model), samples.q)
    return replace(samples, Ahat=Ahat, model_label=model_label)
