"""Robot constants of the gain conditions, bounded over the joint-limit box.

Vuong eq. (41) uses ``λ̲ = λ_min(Â)``, ``λ_max(Â)``, ``λ_max(A⁻¹)`` and ``k_J > ‖J‖``
(``k_H = k_J λ_max(A⁻¹) λ_max(Â)``); the exact Schur form of ``Q > 0`` (see
:mod:`symosc.gains.lyapunov`) uses ``σ = sup λ_max(J A⁻¹ Â A⁻¹ Jᵀ)``, and the discrete
limits (Lemma 1) the eigenvalues of Ω_q = A⁻¹Â and Ω_x = Λ⁻¹Λ̂ (eqs. (14), (20)).

Each sup/inf is estimated by sampling the box (≥ 10⁴ states, :mod:`.sampling`) followed
by a local optimisation (``scipy.optimize.minimize``, L-BFGS-B within the box) started
from the best samples. That is an estimate from inside (a lower bound of a sup), not a
guarantee. Guaranteed bounds are given where a simple argument exists:

* ``‖J‖₂ ≤ ‖J‖_F ≤ sqrt(Σ_i c_i²)`` with ``c_i`` = 1 (prismatic) or ``sqrt(r_i² + 1)``
  (revolute, r_i = the summed joint-placement lengths from joint i to the task frame);
  for an ``euler`` task (J = J_aω = T(O)⁻¹ J_gω, admittance paper eq. (39), evaluated as in
  :func:`symosc.gains.sampling.pinocchio_evaluator`) times the bound of its T⁻¹ rows;
* ``λ_max(Â) ≤ tr Â(q) = Σ_i Â_ii(q) ≤ Σ_i Σ_{b ⪰ i} (m_b d_ib² + λ_max(I_b))`` (+ armature),
  d_ib = summed lengths from joint i to the COM of body b.
No guaranteed bound is given for λ_min(Â), λ_max(A⁻¹) (a lower eigenvalue bound would
need a Lipschitz covering of the box).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from symosc.gains.discrete import omega_eigenvalues
from symosc.gains.sampling import Evaluator, Samples, joint_box, pinocchio_evaluator
from symosc.robot import RobotModel


@dataclass(frozen=True)
class Constant:
    """One robot constant and how it was bounded.

    Attributes:
        name: identifier (JSON key).
        symbol: LaTeX symbol.
        value: value used in the conditions (best of sampling and optimisation).
        sampled: best value over the samples.
        argq: configuration attaining ``value``.
        how: how it was obtained.
        over: the set (joint-limit box, model error).
        samples: number of sampled states.
        guaranteed: a guaranteed bound on the same side, or None.
        guaranteed_how: how the guaranteed bound was obtained.
    """

    name: str
    symbol: str
    value: float
    sampled: float
    argq: tuple[float, ...]
    how: str
    over: str
    samples: int
    guaranteed: float | None = None
    guaranteed_how: str = ""

    def as_dict(self) -> dict:
        return {"value": self.value, "symbol": self.symbol, "how": self.how, "over": self.over,
                "sampled": self.sampled, "samples": self.samples, "argq": list(self.argq),
                "guaranteed_bound": self.guaranteed, "guaranteed_how": self.guaranteed_how}


def _eig(X: np.ndarray) -> np.ndarray:
    return np.linalg.eigvalsh(0.5 * (X + np.swapaxes(X, -1, -2)))


def _sigma(A: np.ndarray, Ahat: np.ndarray, J: np.ndarray) -> np.ndarray:
    """λ_max(J A⁻¹ Â A⁻¹ Jᵀ), batched (the coupling of Q (40) after the Schur reduction)."""
    H = np.swapaxes(np.linalg.solve(A, np.swapaxes(J, -1, -2)), -1, -2)  # J A⁻¹ (A symmetric)
    return _eig(H @ Ahat @ np.swapaxes(H, -1, -2))[..., -1]


#: The Ω constants: name → (index in omega_eigenvalues / :attr:`Samples.omega`, eigenvalue
#: index); on the samples the eigenvalues are computed once, the optimiser uses DEFINITIONS.
_FROM_OMEGA = {"omega_q_max": (0, -1), "omega_q_min": (0, 0), "omega_x_max": (1, -1), "omega_x_min": (1, 0)}


def _omega(name: str) -> Callable:
    """f(A, Â, J) of the Ω constant ``name`` (J used only for the task-space Ω_x)."""
    which, end = _FROM_OMEGA[name]
    return lambda A, Ah, J: omega_eigenvalues(A, Ah, J if which else None)[which][..., end]


#: name → (LaTeX, sense, f(A, Â, J) batched → (N,)); sense +1 = sup, -1 = inf.
DEFINITIONS: dict[str, tuple[str, int, Callable]] = {
    "lambda_min_Ahat": (r"\underline{\lambda} = \inf_q \lambda_{\min}(\hat A)", -1, lambda A, Ah, J: _eig(Ah)[..., 0]),
    "lambda_max_Ahat": (r"\sup_q \lambda_{\max}(\hat A)", +1, lambda A, Ah, J: _eig(Ah)[..., -1]),
    "lambda_max_Ainv": (r"\sup_q \lambda_{\max}(A^{-1})", +1, lambda A, Ah, J: 1.0 / _eig(A)[..., 0]),
    "k_J": (r"k_J = \sup_q \|J\|_2", +1, lambda A, Ah, J: np.linalg.norm(J, ord=2, axis=(-2, -1))),
    "sigma": (r"\sigma = \sup_q \lambda_{\max}(J A^{-1} \hat A A^{-1} J^T)", +1, _sigma),
    "omega_q_max": (r"\sup_q \lambda_{\max}(A^{-1}\hat A)", +1, _omega("omega_q_max")),
    "omega_q_min": (r"\inf_q \lambda_{\min}(A^{-1}\hat A)", -1, _omega("omega_q_min")),
    "omega_x_max": (r"\sup_q \lambda_{\max}(\Lambda^{-1}\hat\Lambda)", +1, _omega("omega_x_max")),
    "omega_x_min": (r"\inf_q \lambda_{\min}(\Lambda^{-1}\hat\Lambda)", -1, _omega("omega_x_min")),
}


def robot_constants(robot: RobotModel, samples: Samples, model: RobotModel | None = None,
                    names: tuple[str, ...] = tuple(DEFINITIONS), starts: int = 3, optimise: bool = True,
                    evaluator: Evaluator | None = None, model_evaluator: Evaluator | None = None,
                    ) -> dict[str, Constant]:
    """Estimate each constant by sampling plus local optimisation; add guaranteed bounds.

    Args:
        robot: the plant (A).
        samples: states from :func:`symosc.gains.sampling.sample_states`.
        model: robot of Â (None: Â = A).
        names: which constants (keys of :data:`DEFINITIONS`).
        starts: local optimisations per constant, from the best distinct samples.
        optimise: run the local optimisation (else sampling only).
        evaluator, model_evaluator: ``q ↦ (M, J)`` used by the optimiser.

    Returns:
        name → :class:`Constant`, plus the derived ``k_H`` (Vuong eq. (41)).
    """
    evaluator = evaluator or pinocchio_evaluator(robot)
    same = model is None and model_evaluator is None
    model_evaluator = model_evaluator or (pinocchio_evaluator(model) if model is not None else None)
    lower, upper, _ = joint_box(robot)
    over = f"{samples.box}; Â: {samples.model_label}"

    def at(q: np.ndarray):
        A, J = evaluator(q)
        Ah = A if same else model_evaluator(q)[0]
        return A[None], Ah[None], J[None]

    out: dict[str, Constant] = {}
    for name in names:
        symbol, sense, fn = DEFINITIONS[name]
        if same and name.startswith("omega_"):
            out[name] = Constant(name, symbol, 1.0, 1.0, tuple(float(v) for v in samples.q[0]),
                                 "exact: Â = A ⇒ Ω_q = A⁻¹Â = I and Ω_x = Λ⁻¹Λ̂ = I", over, len(samples.q))
            continue
        if name in _FROM_OMEGA:
            which, end = _FROM_OMEGA[name]
            values = np.asarray(samples.omega[which][..., end], dtype=float)
        else:
            values = np.asarray(fn(samples.A, samples.Ahat, samples.J), dtype=float)
        order = np.argsort(-sense * values)
        best_i = int(order[0])
        best, best_q = float(values[best_i]), samples.q[best_i]
        how = f"max over {len(values)} sampled states" if sense > 0 else f"min over {len(values)} sampled states"
        spread = float(np.ptp(values))
        if optimise and spread > 1e-12 * max(1.0, abs(best)):
            improved = best
            for i in order[:starts]:
                result = minimize(lambda q: -sense * float(fn(*at(q))[0]), samples.q[i], method="L-BFGS-B",
                                  bounds=list(zip(lower, upper)), options={"maxiter": 200})
                value = -sense * float(result.fun)
                if sense * (value - improved) > 0:
                    improved, best_q = value, np.clip(result.x, lower, upper)
            how += f", then L-BFGS-B from the best {starts} (sampled best {best:.6g})"
            best = improved
        elif spread <= 1e-12 * max(1.0, abs(best)):
            how += " (constant over the set: sampled spread 0)"
        out[name] = Constant(name=name, symbol=symbol, value=best, sampled=float(values[best_i]),
                             argq=tuple(float(v) for v in best_q), how=how, over=over, samples=len(values))
    if "k_J" in out:
        bound, text = jacobian_norm_bound(robot)
        out["k_J"] = _with_bound(out["k_J"], bound, text)
    if "lambda_max_Ahat" in out:
        bound, text = inertia_trace_bound(model if model is not None else robot)
        out["lambda_max_Ahat"] = _with_bound(out["lambda_max_Ahat"], bound, text)
    if {"k_J", "lambda_max_Ainv", "lambda_max_Ahat"} <= set(out):
        kj, ai, ah = out["k_J"], out["lambda_max_Ainv"], out["lambda_max_Ahat"]
        value = kj.value * ai.value * ah.value
        out["k_H"] = Constant("k_H", r"k_H = k_J \lambda_{\max}(A^{-1}) \lambda_{\max}(\hat A)", value, value,
                              kj.argq, "product of the three constants (Vuong eq. (41))", over, kj.samples)
    return out


def _with_bound(constant: Constant, bound: float | None, text: str) -> Constant:
    from dataclasses import replace

    return replace(constant, guaranteed=bound, guaranteed_how=text)


def _kind(model: pin.Model, j: int) -> str:
    name = model.joints[j].shortname()
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"):
        return "revolute"
    if name in ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"):
        return "prismatic"
    return "other"


def _path_length(model: pin.Model, start: int, end: int) -> float:
    """Summed joint-placement lengths from joint ``start`` down to joint ``end`` (a descendant)."""
    chain = list(model.supports[end])
    return float(sum(np.linalg.norm(model.jointPlacements[j].translation) for j in chain[chain.index(start) + 1:]))


def jacobian_norm_bound(robot: RobotModel) -> tuple[float | None, str]:
    """Guaranteed ``sup ‖J‖₂`` over all q (not only the box) from link lengths.

    Column i of the frame Jacobian is ``(z_i × (p - p_i), z_i)`` (revolute) or ``(z_i, 0)``
    (prismatic); ``|p - p_i| ≤ r_i``, the summed placement lengths, so with the kept rows
    ``‖J‖₂ ≤ ‖J‖_F ≤ sqrt(Σ c_i²)``.

    ``euler`` tasks: J = the kept rows of T⁻¹ J_gω (eq. (39)), so ‖J‖₂ ≤ ‖T⁻¹_kept‖_F ‖J_gω‖_F.
    Row β of T⁻¹ has norm 1, rows α and γ at most sqrt(r² + 1) with r = 1/max(|cos β|, tol)
    (xyz; sin β for zyz) ≤ 1/tol, the bound of the generated T⁻¹
    (:data:`~symosc.symbolic.euler.SINGULARITY_TOLERANCE`): valid, and large wherever the
    set reaches the representation singularity.
    """
    from symosc.symbolic.euler import SINGULARITY_TOLERANCE

    model, task = robot.model, robot.tasks[0]
    if task.kind == "joints":
        return 1.0, "selector Jacobian of a joint task: ‖J‖ = 1"
    frame = model.frames[model.getFrameId(task.frame)]
    euler = task.kind == "euler"
    linear = not euler and any(r < 3 for r in task.rows)
    angular = euler or any(r >= 3 for r in task.rows)
    total = 0.0
    tip = float(np.linalg.norm(frame.placement.translation))
    for j in list(model.supports[frame.parentJoint])[1:]:
        kind = _kind(model, j)
        if kind == "other":
            return None, "no bound (multi-DOF joint in the chain)"
        if kind == "prismatic":
            total += 1.0 if linear else 0.0
        else:
            r = _path_length(model, j, frame.parentJoint) + tip
            total += (r * r if linear else 0.0) + (1.0 if angular else 0.0)
    if euler:
        r = 1.0 / SINGULARITY_TOLERANCE
        rate_rows = sum(1.0 if row == 1 else r * r + 1.0 for row in task.rows)
        return float(np.sqrt(total * rate_rows)), (f"‖T⁻¹ (kept rows)‖_F ‖J_gω‖_F with |1/cos β| ≤ 1/{SINGULARITY_TOLERANCE:g} "
                                                   "(the generated T⁻¹'s bound) and ‖J_gω‖_F² ≤ number of revolute joints")
    return float(np.sqrt(total)), "‖J‖_F from summed link lengths (valid for every q)"


def inertia_trace_bound(robot: RobotModel) -> tuple[float | None, str]:
    """Guaranteed ``sup λ_max(A)`` over all q via ``λ_max ≤ tr A`` and link lengths."""
    model = robot.model
    total = 0.0
    for i in range(1, model.njoints):
        kind = _kind(model, i)
        if kind == "other":
            return None, "no bound (multi-DOF joint)"
        for b in model.subtrees[i]:
            inertia = model.inertias[b]
            if kind == "prismatic":
                total += inertia.mass
                continue
            d = _path_length(model, i, b) + float(np.linalg.norm(inertia.lever))
            total += inertia.mass * d * d + float(np.linalg.eigvalsh(np.asarray(inertia.inertia))[-1])
        total += float(model.armature[model.idx_vs[i]])
    return total, "tr A ≤ Σ_i Σ_{b⪰i} (m_b d_ib² + λ_max(I_b)) + armature, d_ib from link lengths (every q)"
