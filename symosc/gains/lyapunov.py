"""Lyapunov conditions of the multi-rate OSC (Vuong eqs. (34)-(41)), derived with sympy.

Setting (Vuong eqs. (34)-(40)): state ``X = (x̃, x̃̇, w̃, z)`` (task error, its rate, joint
velocity error ``w̃ = q̇ - q̇_d``, its integral z), ``V = XᵀPX`` with P of eq. (39) and
``V̇ = -XᵀQX`` with the non-symmetric Q of eq. (40); only ``Q_s = (Q + Qᵀ)/2`` matters.
Scalar gains ``K_p = k_p I``, ``K_v = k_v I``, ``K = k I``, ``K_I = α K`` (assumption,
below), ``H = J A⁻¹ Â``.

Results (sympy, :func:`derive`; matrix versions checked numerically in tests):

* P > 0 (eq. 39) ⟺ ``k_v > 1`` and ``αk > 0`` (leading minors ``k_v/2``, ``(k_v-1)/4``,
  ``a(k_v-1)/8``, ``aαk(k_v-1)/16``), as the paper states; needs A(q) ≻ 0 only.
* Q_s = [[M₁⊗I, C], [Cᵀ, kN(Â)]] with ``M₁ = [[k_p, k_p/2], [k_p/2, k_v-1]]``,
  ``N = [[I+Â, αÂ], [αÂ, α²Â]]``, ``C = (k/2)[1,1]ᵀ[1, α] ⊗ H``. Its Schur complement is
  ``M₁⊗I - (k/4) 11ᵀ ⊗ (J A⁻¹ Â A⁻¹ Jᵀ)`` (α drops out), hence the **exact** condition
  ``Q_s(q) ≻ 0 ∀q`` ⟺ ``k_p > β`` and ``(k_v - 1)(k_p - β) > k_p²/4``, ``β = kσ/4``,
  ``σ = sup_q λ_max(J A⁻¹ Â A⁻¹ Jᵀ) ≤ k_J² λ_max(A⁻¹)² λ_max(Â) = k_H²/λ_max(Â)``.
  Premises: ``k > 0`` and ``α ≠ 0`` (the Schur route needs the (w̃, z) block kN ≻ 0; with
  k = -1, k_p = 0.1, k_v = 2 both inequalities hold and Q_s is indefinite; with α = 0, N is
  singular), and σ a supremum that is attained (true on a compact joint-limit box with
  continuous A, Â, J; symosc's σ is a sampled, L-BFGS-B-refined estimate from below, and
  ``k_J² λ_max(A⁻¹)² λ_max(Â)`` a bound from above).
* Block-norm bound (the paper's route): ``λ_min(M₁) λ_min(kN) > ‖C‖²`` with
  ``λ_min(M₁) = ½(k_p + k_v - 1 - sqrt(k_p² + (k_p - k_v + 1)²))``,
  ``λ_min(N) = D/2``, ``D = 1 + (1+α²)λ̲ - sqrt((1 + (1+α²)λ̲)² - 4α²λ̲)``,
  ``‖C‖ ≤ (k/√2) sqrt(1+α²) k_H`` gives the *corrected (41)*:
  ``λ_min(M₁) > (1 + α²) k k_H² / D``. The printed (41) has ``(α + 1) k²`` instead of
  ``(1 + α²) k``: it implies the corrected form only when ``(α+1)k ≥ 1 + α²``; for small k
  it is not sufficient (counterexample in ``tests/gains``).
* Why ``K_I = αK``: P pairs w̃ with αz (s = w̃ + αz, eq. (39) blocks (3,4), (4,4)); with
  ``K_I = γK`` the (w̃, z) block of Q_s is ≻ 0 iff ``λ(γ - α)² < 4αγ`` for every eigenvalue
  λ of Â, which for realistic inertias forces γ = α. The paper's D is the γ = α case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def derive() -> dict:
    """Symbolic derivation (scalar reduction n = m = 1) of the P and Q conditions.

    Returns:
        Sympy objects: ``P`` (39), ``P_minors``, ``Q`` (40), ``Vdot_residual`` (V̇ + XᵀQX
        along the nominal system of eq. (35) with Ȧ = 2c; zero), ``Qs``, ``schur`` (Schur
        complement of the (w̃, z) block with K_I = αK), ``beta``, ``schur_det``,
        ``M1_eigenvalues``, ``N_eigenvalues`` (their minima are λ₁ and D/2 of eq. (41)),
        ``Q2_general_det`` (det of the (w̃, z) block over k² with K_I = γK).
    """
    import sympy as sp

    kp, kv, k, ki, al, lh, a, j, c, ad, g = sp.symbols(r"k_p k_v k k_I alpha \hat{\lambda} a j c \dot{a} gamma",
                                                        real=True)
    x, xd, w, z = sp.symbols(r"\tilde{x} \dot{\tilde{x}} \tilde{w} z", real=True)
    X = sp.Matrix([x, xd, w, z])
    h = j * lh / a
    P = sp.Matrix([[kv, 1, 0, 0], [1, 1, 0, 0], [0, 0, a, al * a], [0, 0, al * a, al * k + al**2 * a]]) / 2
    Q = sp.Matrix([[kp, 0, h * k, h * ki], [kp, kv - 1, h * k, h * ki],
                   [0, 0, lh * k + k, lh * ki], [0, 0, al * lh * k, al * lh * ki]])
    Om = sp.Matrix([[0, 1, 0, 0], [-kp, -kv, -h * k, -h * ki],
                    [0, 0, -lh * k / a - c / a - al - k / a, -lh * ki / a - al * c / a], [0, 0, 1, 0]])
    Pdot = sp.Matrix([[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, ad, al * ad], [0, 0, al * ad, al**2 * ad]]) / 2
    vdot = (2 * X.T * P * Om * X + X.T * Pdot * X)[0].subs(ad, 2 * c)
    residual = sp.simplify(sp.expand(vdot + (X.T * Q * X)[0]))
    Qs = ((Q + Q.T) / 2).subs(ki, al * k)
    Q1, C, Q2 = Qs[:2, :2], Qs[:2, 2:], Qs[2:, 2:]
    schur = sp.simplify(Q1 - C * Q2.inv() * C.T)
    beta = k * j**2 * lh / (4 * a**2)
    M1 = sp.Matrix([[kp, kp / 2], [kp / 2, kv - 1]])
    N = sp.Matrix([[1 + lh, al * lh], [al * lh, al**2 * lh]])
    Qg = ((Q + Q.T) / 2).subs(ki, g * k)[2:, 2:]
    return {
        "symbols": dict(kp=kp, kv=kv, k=k, ki=ki, alpha=al, lam=lh, a=a, j=j, gamma=g),
        "P": P, "P_minors": [sp.factor(P[:i, :i].det()) for i in range(1, 5)],
        "Q": Q, "Vdot_residual": residual, "Qs": Qs, "schur": schur, "beta": beta,
        "schur_minus_rank_one": sp.simplify(schur - (M1 - beta * sp.ones(2, 2))),
        "schur_det": sp.factor(sp.simplify((M1 - beta * sp.ones(2, 2)).det())),
        "M1_eigenvalues": list(M1.eigenvals()), "N_eigenvalues": list(N.eigenvals()),
        "Q2_general_det": sp.factor(Qg.det() / k**2),
    }


@dataclass(frozen=True)
class Verdict:
    """A closed-form condition evaluated for given gains and constants.

    Attributes:
        holds: the condition holds.
        margin: how far from failing (its units in ``details``), positive when it holds.
        details: sub-inequalities, intermediate values and the smallest/largest gains.
    """

    holds: bool
    margin: float
    details: dict


def lambda1(kp: float, kv: float) -> float:
    """``λ_min([[k_p, k_p/2], [k_p/2, k_v - 1]])``, the left side of Vuong eq. (41)."""
    return 0.5 * (kp + kv - 1.0 - math.sqrt(kp * kp + (kp - kv + 1.0) ** 2))


def d_term(alpha: float, lam: float) -> float:
    """``D = 1 + (1+α²)λ - sqrt((1 + (1+α²)λ)² - 4α²λ)`` of Vuong eq. (41) (= 2 λ_min(N))."""
    t = 1.0 + (1.0 + alpha * alpha) * lam
    return t - math.sqrt(max(t * t - 4.0 * alpha * alpha * lam, 0.0))


def p_condition(kv: float, k: float, alpha: float) -> Verdict:
    """P > 0, Vuong eq. (39): ``k_v > 1``, ``αk > 0`` (A ≻ 0 always)."""
    parts = {"kv > 1": kv - 1.0, "k > 0": k, "alpha > 0": alpha}
    return Verdict(all(v > 0 for v in parts.values()), min(parts.values()),
                   {"inequalities": parts, "min_kv": 1.0, "margin_units": "min(k_v - 1, k, α)"})


def _kp_interval(c: float, r: float, s: float) -> tuple[float, float] | None:
    """kp with ``(c - r)(kp - s) > kp²/4`` and kp > s: roots of ``kp² - 4(c-r)kp + 4(c-r)s``."""
    e = c - r
    disc = e * e - e * s
    if e <= 0 or disc <= 0:
        return None
    return 2.0 * (e - math.sqrt(disc)), 2.0 * (e + math.sqrt(disc))


def _w_interval(s: float, r: float) -> list[float] | None:
    """w on the Vuong eq. (24) curve (k_p = w², k_v = 2w) with ``(2w-1-r)(w²-s) > w⁴/4``.

    Roots of ``-w⁴/4 + 2w³ - (1+r)w² - 2sw + s(1+r)``; the admissible set is checked at the
    midpoints between consecutive positive roots (with ``w² > s``, ``2w - 1 - r > 0``).
    """
    roots = np.roots([-0.25, 2.0, -(1.0 + r), -2.0 * s, s * (1.0 + r)])
    cuts = sorted({0.0, *(float(x.real) for x in roots if abs(x.imag) < 1e-9 and x.real > 0)})
    cuts.append(2.0 * cuts[-1] + 1.0)
    ok = [(a, b) for a, b in zip(cuts, cuts[1:])
          if (lambda w: (2 * w - 1 - r) * (w * w - s) > w**4 / 4 and w * w > s and 2 * w - 1 - r > 0)(0.5 * (a + b))]
    return [ok[0][0], ok[-1][1]] if ok else None


def _schur_inequalities(kp: float, kv: float, k: float, sigma: float, alpha: float) -> tuple[float, float, bool]:
    """``(β, k_v - 1, k_p > β and (k_v-1)(k_p-β) > k_p²/4 and k > 0 and α ≠ 0)`` of
    :func:`schur_condition`."""
    beta = k * sigma / 4.0
    c = kv - 1.0
    return beta, c, kp > beta and c * (kp - beta) > kp * kp / 4.0 and k > 0 and alpha != 0


def _schur_margin(kp: float, c: float, beta: float) -> float:
    """``λ_min(M₁ - β11ᵀ)`` with ``c = k_v - 1``."""
    m = np.array([[kp - beta, kp / 2 - beta], [kp / 2 - beta, c - beta]])
    return float(np.linalg.eigvalsh(m)[0])


def schur_holds(kp: float, kv: float, k: float, sigma: float, alpha: float) -> bool:
    """``schur_condition(kp, kv, k, sigma, alpha).holds`` without building the details."""
    beta, c, holds = _schur_inequalities(kp, kv, k, sigma, alpha)
    return bool(holds and _schur_margin(kp, c, beta) > 0)


def schur_condition(kp: float, kv: float, k: float, sigma: float, alpha: float) -> Verdict:
    """Exact ``Q_s ≻ 0`` over the set (K_I = αK): ``k_p > β``, ``(k_v-1)(k_p-β) > k_p²/4``.

    Derived from Vuong eq. (40) by the Schur complement (:func:`derive`), ``β = kσ/4``,
    under the premises ``k > 0``, ``α ≠ 0`` and σ the attained supremum (module
    docstring); it fails when a premise fails. The margin is ``λ_min(M₁ - β11ᵀ)``,
    positive iff the inequalities hold.
    """
    beta, c, holds = _schur_inequalities(kp, kv, k, sigma, alpha)
    margin = _schur_margin(kp, c, beta)
    details = {"beta": beta, "inequalities": {"kp > beta": kp - beta, "(kv-1)(kp-beta) - kp^2/4": c * (kp - beta) - kp * kp / 4},
               "premises": {"k > 0": k, "alpha != 0": alpha},
               "premise_sigma": "σ must be the attained supremum (sampled + refined here: an estimate from below)",
               "margin_units": "λ_min(M1 - β 11ᵀ), 1/s² (SI)",
               "kp_interval_for_kv": _kp_interval(c, 0.0, beta),
               "min_kv_for_kp": 1.0 + kp * kp / (4.0 * (kp - beta)) if kp > beta else None,
               "min_kv_any_kp": 1.0 + beta, "kp_at_min_kv": 2.0 * beta,
               "max_k_for_kp_kv": 4.0 * (kp - kp * kp / (4.0 * c)) / sigma
               if c > 0 and sigma > 0 and kp < 4.0 * c else None,
               "w_interval_eq24": _w_interval(beta, 0.0)}
    return Verdict(bool(holds and margin > 0), margin, details)


def _block_rhs(k: float, alpha: float, lam_min: float, k_h: float, paper: bool) -> tuple[float, float, float]:
    """``(D, coefficient, rhs)`` of :func:`block_condition`: ``rhs = coefficient · k^p``
    (p = 2 for the paper's form, 1 for the corrected one); ∞ when D = 0 (α = 0 or λ̲ ≤ 0)."""
    d = d_term(alpha, lam_min) if alpha > 0 and lam_min > 0 else 0.0
    base = alpha + 1.0 if paper else 1.0 + alpha * alpha
    factor = base * k * k if paper else base * k
    rhs = factor * k_h * k_h / d if d > 0 else math.inf
    coefficient = base * k_h**2 / d if d > 0 else math.inf
    return d, coefficient, rhs


def _block_inequalities(kp: float, kv: float, k: float, alpha: float, l1: float, rhs: float,
                        paper: bool) -> dict:
    parts = {"kp > 0": kp, "kv - kp/4 - 1 > 0": kv - kp / 4.0 - 1.0, "alpha > 0": alpha, "k > 0": k,
             "lambda1 - rhs": l1 - rhs}
    if paper:
        parts["1 - alpha > 0"] = 1.0 - alpha
    return parts


def block_holds(kp: float, kv: float, k: float, alpha: float, lam_min: float, k_h: float, paper: bool) -> bool:
    """``block_condition(...).holds`` without building the details."""
    rhs = _block_rhs(k, alpha, lam_min, k_h, paper)[2]
    return all(v > 0 for v in _block_inequalities(kp, kv, k, alpha, lambda1(kp, kv), rhs, paper).values())


def block_condition(kp: float, kv: float, k: float, alpha: float, lam_min: float, k_h: float,
                    paper: bool) -> Verdict:
    """Vuong eq. (41) (``paper=True``) or its corrected block-norm form.

    Paper: ``k_p > 0``, ``k_v > k_p/4 + 1``, ``0 < α < 1``, ``λ₁ > (α+1) k² k_H² / D``.
    Corrected: ``k > 0``, ``α > 0``, ``λ₁ > (1+α²) k k_H² / D`` (sufficient, from
    ``λ_min(M₁)λ_min(kN) > ‖C‖²``). Margin ``λ₁ - rhs`` (1/s², SI); with α = 0 (D = 0)
    the right side is infinite and the condition fails.
    """
    d, coefficient, rhs = _block_rhs(k, alpha, lam_min, k_h, paper)
    l1 = lambda1(kp, kv)
    parts = _block_inequalities(kp, kv, k, alpha, l1, rhs, paper)
    c = kv - 1.0
    details = {"lambda1": l1, "rhs": rhs, "D": d, "inequalities": parts,
               "margin_units": "λ₁ - rhs, 1/s² (SI)",
               "kp_interval_for_kv": _kp_interval(c, rhs, rhs) if math.isfinite(rhs) else None,
               "min_kv_for_kp": 1.0 + rhs + kp * kp / (4.0 * (kp - rhs)) if kp > rhs else None,
               "max_k_for_kp_kv": (math.sqrt(l1 / coefficient) if paper else l1 / coefficient)
               if d > 0 and l1 > 0 else None,
               "w_interval_eq24": _w_interval(rhs, rhs) if math.isfinite(rhs) else None}
    return Verdict(all(v > 0 for v in parts.values()), l1 - rhs, details)


def q_matrix(A: np.ndarray, Ahat: np.ndarray, J: np.ndarray, kp: float, kv: float, k: float,
             ki: float, alpha: float) -> np.ndarray:
    """Q of Vuong eq. (40), batched over states (..., 2m + 2n square), scalar gains.

    Rows ``[K_p, 0, HK, HK_I]``, ``[K_p, K_v - I, HK, HK_I]``, ``[0, 0, ÂK + K, ÂK_I]``,
    ``[0, 0, αÂK, αÂK_I]`` with ``H = J A⁻¹ Â``.
    """
    m, n = J.shape[-2], J.shape[-1]
    batch = J.shape[:-2]
    H = np.swapaxes(np.linalg.solve(A, np.swapaxes(J, -1, -2)), -1, -2) @ Ahat
    Im, In = np.broadcast_to(np.eye(m), batch + (m, m)), np.broadcast_to(np.eye(n), batch + (n, n))
    zm, zmn = np.zeros(batch + (m, m)), np.zeros(batch + (n, m))
    rows = [[kp * Im, zm, k * H, ki * H], [kp * Im, (kv - 1) * Im, k * H, ki * H],
            [zmn, zmn, k * Ahat + k * In, ki * Ahat], [zmn, zmn, alpha * k * Ahat, alpha * ki * Ahat]]
    return np.concatenate([np.concatenate(r, axis=-1) for r in rows], axis=-2)


def q_sym_min_eigenvalue(Q: np.ndarray) -> np.ndarray:
    """Smallest eigenvalue of ``D Q_s D`` with ``D = diag(|Q_s|)^{-1/2}`` (batched).

    By Sylvester's law of inertia ``D Q_s D`` and ``Q_s`` have the same signature; the
    scaling makes the test independent of the units of the blocks (the PA10 wrist inertia
    is ~1e-4 kg·m² beside k_p ~ 10²).
    """
    Qs = 0.5 * (Q + np.swapaxes(Q, -1, -2))
    d = 1.0 / np.sqrt(np.maximum(np.abs(np.diagonal(Qs, axis1=-2, axis2=-1)), 1e-300))
    return np.linalg.eigvalsh(Qs * d[..., :, None] * d[..., None, :])[..., 0]


def p_min_eigenvalue(A: np.ndarray, kv: float, k: float, alpha: float) -> np.ndarray:
    """Smallest eigenvalue of P (Vuong eq. (39)) per state, joint block scaled as in Q."""
    n = A.shape[-1]
    top = np.linalg.eigvalsh(np.array([[kv, 1.0], [1.0, 1.0]]) / 2)[0]
    In = np.eye(n)
    block = np.concatenate([np.concatenate([A, alpha * A], -1),
                            np.concatenate([alpha * A, alpha * k * In + alpha**2 * A], -1)], -2) / 2
    diagonal = np.abs(np.diagonal(block, axis1=-2, axis2=-1))
    # rows with a zero diagonal (α = 0) stay unscaled: their eigenvalue 0 says P ≯ 0, not NaN
    d = 1.0 / np.sqrt(np.where(diagonal > 0, diagonal, 1.0))
    bottom = np.linalg.eigvalsh(block * d[..., :, None] * d[..., None, :])[..., 0]
    return np.minimum(top, bottom)
