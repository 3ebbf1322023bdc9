"""Numerical checks of the Q > 0 conditions (Vuong eqs. (40)-(41)).

Two checks: (1) on sampled robot states, the symmetric part of Q (eq. (40)) built from
A(q), Â(q), J(q) must be positive definite whenever a condition claims so; (2) on random
SPD A, Â and random J with exactly known constants, gains chosen just inside a condition's
boundary (the most adversarial choice) must give ``Q_s ≻ 0`` if the condition is
sufficient. (2) is where the printed eq. (41) fails for small k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symosc.gains.lyapunov import block_condition, q_matrix, q_sym_min_eigenvalue, schur_condition
from symosc.gains.sampling import Samples


def sampled_q(samples: Samples, kp: float, kv: float, k: float, alpha: float) -> dict:
    """Smallest scaled eigenvalue of Q_s (Vuong eq. (40), K_I = αK) over sampled states.

    Returns:
        ``min`` (scaled λ_min of Q_s), ``argq``, ``indefinite`` (count with λ_min ≤ 0),
        ``count``, and ``values`` (per-state array, for plots).
    """
    values = np.empty(len(samples.q))
    for start in range(0, len(values), 2000):
        sl = slice(start, start + 2000)
        Q = q_matrix(samples.A[sl], samples.Ahat[sl], samples.J[sl], kp, kv, k, alpha * k, alpha)
        values[sl] = q_sym_min_eigenvalue(Q)
    i = int(np.argmin(values))
    return {"min": float(values[i]), "argq": samples.q[i].tolist(), "indefinite": int(np.sum(values <= 0.0)),
            "count": int(len(values)), "values": values}


def _spd(rng: np.random.Generator, n: int, lo: float, hi: float) -> np.ndarray:
    u = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return (u * np.exp(rng.uniform(np.log(lo), np.log(hi), n))) @ u.T


@dataclass(frozen=True)
class RandomCheck:
    """Outcome of :func:`random_sufficiency_check`.

    Attributes:
        rule: ``paper``, ``corrected`` or ``exact``.
        tried: instances with gains satisfying the rule.
        violations: instances where Q_s was nevertheless not positive definite.
        worst: the instance with the smallest scaled λ_min(Q_s) (gains, constants, value).
    """

    rule: str
    tried: int
    violations: int
    worst: dict


def random_sufficiency_check(rule: str, count: int = 2000, seed: int = 0, inside: float = 1e-3,
                             k_range: tuple[float, float] = (1e-3, 1e2)) -> RandomCheck:
    """Is ``rule`` sufficient for Q_s ≻ 0? Random instances, gains just inside its boundary.

    Per instance: n ∈ [1, 4], m ∈ [1, n]; A, Â SPD with eigenvalues log-uniform in
    [0.05, 5]; J Gaussian. Constants exact for that instance (λ_min(Â), λ_max(Â),
    λ_max(A⁻¹), ‖J‖, σ). k log-uniform in ``k_range``, α ∈ (0.05, 0.95), k_v - 1 a
    random multiple (1.05-100×) of the smallest admissible value, and k_p at the lower end
    of the admissible interval times ``1 + inside`` (or, for ``inside < 0``, just outside).

    Args:
        rule: ``paper`` (Vuong eq. (41) as printed), ``corrected`` (block-norm form) or
            ``exact`` (Schur form).
        count: number of instances.
        seed: random seed.
        inside: relative distance of k_p inside the boundary (negative: outside).
        k_range: range of the inner-loop gain k.
    """
    rng = np.random.default_rng(seed)
    tried, violations, worst = 0, 0, {"value": np.inf}
    for _ in range(count):
        n = int(rng.integers(1, 5))
        m = int(rng.integers(1, n + 1))
        A, Ah = _spd(rng, n, 0.05, 5.0), _spd(rng, n, 0.05, 5.0)
        J = rng.standard_normal((m, n))
        eh = np.linalg.eigvalsh(Ah)
        lam_min, lam_max, ainv = eh[0], eh[-1], 1.0 / np.linalg.eigvalsh(A)[0]
        k_j = np.linalg.norm(J, 2)
        k_h = k_j * ainv * lam_max
        JAi = np.linalg.solve(A, J.T).T
        sigma = float(np.linalg.eigvalsh(JAi @ Ah @ JAi.T)[-1])
        k = float(np.exp(rng.uniform(*np.log(k_range))))
        alpha = float(rng.uniform(0.05, 0.95))
        scale = float(np.exp(rng.uniform(np.log(1.05), np.log(100.0))))
        if rule == "exact":
            beta = k * sigma / 4.0
            c = beta * scale
            interval = schur_condition(1.0, c + 1.0, k, sigma, alpha).details["kp_interval_for_kv"]
        else:
            probe = block_condition(1.0, 2.0, k, alpha, lam_min, k_h, paper=(rule == "paper"))
            r = probe.details["rhs"]
            c = 2.0 * r * scale
            interval = block_condition(1.0, c + 1.0, k, alpha, lam_min, k_h, rule == "paper").details["kp_interval_for_kv"]
        if interval is None:
            continue
        kp = interval[0] * (1.0 + inside)
        kv = c + 1.0
        verdict = (schur_condition(kp, kv, k, sigma, alpha) if rule == "exact"
                   else block_condition(kp, kv, k, alpha, lam_min, k_h, rule == "paper"))
        if inside > 0 and not verdict.holds:
            continue
        tried += 1
        value = float(q_sym_min_eigenvalue(q_matrix(A, Ah, J, kp, kv, k, alpha * k, alpha)))
        if value <= 0.0:
            violations += 1
        if value < worst["value"]:
            worst = {"value": value, "n": n, "m": m, "kp": kp, "kv": kv, "k": k, "alpha": alpha,
                     "lambda_min_Ahat": float(lam_min), "k_H": float(k_h), "sigma": sigma}
    return RandomCheck(rule, tried, violations, worst)
