"""Theorem 3 of the admittance paper (super-twisting PD, eqs. (53)-(60)), checked with sympy.

Scalar reduction of the proof (M_x = 1, C_x = K_s = 0, as the proof's matrices imply):
``Ω̇ = −k1 |Ω|^{1/2} sgn Ω + ξ − ρ``, ``ξ̇ = −k2 sgn Ω`` (eq. (53) closed loop,
ρ = Y_xΘ_x), ``ζ = (|Ω|^{1/2} sgn Ω, ξ)``. Results (:func:`derive`):

* The expanded V of the proof, ``2k2|Ω| + ξ²/2 + ½(k1 ζ1 − ξ)²``, equals ``ζᵀPζ`` with P of
  eq. (55) as printed, ``P = ½[[4k2 + k1², −k1], [−k1, 2]]``; the proof's ``V = ½ζᵀPζ`` is
  half of it (a factor-2 slip that changes no sign). P ≻ 0 ⟺ k2 > −k1²/8 (minors
  ``(k1² + 4k2)/2`` and ``(k1² + 8k2)/4``): the proof's k1, k2 > 0 suffices.
* Along the scalar loop ``V̇ = −|Ω|^{-1/2}(ζᵀQ1ζ + ρ Q2ᵀζ)`` with Q1, Q2 exactly as in
  eq. (56). The proof's (56) has ``−|Ω|^{1/2} ρ Q2ᵀζ`` inside the bracket: it treats ρ as
  ``|Ω|^{1/2}`` times a bounded term, i.e. it needs ``|ρ| ≤ k̄_x |Ω|^{1/2}`` (a perturbation
  that vanishes with Ω), not the bounded ``‖Y_xΘ_x‖ ≤ k̄_x`` of the theorem.
* Q3 (58) ≻ 0 ⟺ ``k1 > 2k̄_x`` and ``k2 > k1 k̄_x (5k1 + 4k̄_x) / (2(k1 − 2k̄_x))``
  (:func:`q3_condition`; for k̄_x > 0; det Q3 = (k1/2)²(2k2(1 − 2k̄_x/k1) − 5k1k̄_x − 4k̄_x²)).
  Eq. (54) (``k1 > k̄_x``, ``k2 > sqrt(2/(k1 − k̄_x))(k1 − k̄_x)(1+p)/(1−p)``) is not
  sufficient: for k̄_x < k1 ≤ 2k̄_x no k2 makes Q3 ≻ 0, and for large k1 its bound grows as
  √k1 where the exact one grows as k1 (:func:`q3_counterexamples`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def derive() -> dict:
    """Sympy check of P (55), V, Q1, Q2 (56) and Q3 (58) in the scalar reduction.

    Returns:
        ``V_residual`` (ζᵀPζ minus the expanded V; 0), ``P_minors``, ``Vdot_residual``
        (V̇ + |Ω|^{-1/2}(ζᵀQ1ζ + ρQ2ᵀζ) along the loop, for Ω > 0; 0), ``Q3_det`` (factored),
        ``Q3_det_residual`` (det Q3 minus its closed form; 0), the symbols.
    """
    import sympy as sp

    k1, k2, kb, rho, xi = sp.symbols(r"k_1 k_2 \bar{k}_x rho xi", real=True)
    w = sp.symbols("Omega", positive=True)  # Ω > 0 (Ω < 0 is symmetric)
    z1 = sp.sqrt(w)
    zeta = sp.Matrix([z1, xi])
    P = sp.Matrix([[4 * k2 + k1**2, -k1], [-k1, 2]]) / 2
    V_expanded = 2 * k2 * w + xi**2 / 2 + (k1 * z1 - xi) ** 2 / 2
    V = (zeta.T * P * zeta)[0]
    dw = -k1 * z1 + xi - rho  # Ω̇
    dxi = -k2  # ξ̇ = −k2 sgn Ω, Ω > 0
    Vdot = sp.diff(V, w) * dw + sp.diff(V, xi) * dxi
    Q1 = k1 / 2 * sp.Matrix([[2 * k2 + k1**2, -k1], [-k1, 1]])
    Q2 = sp.Matrix([2 * k2 + k1**2 / 2, -k1 / 2])
    claimed = -((zeta.T * Q1 * zeta)[0] + rho * (Q2.T * zeta)[0]) / z1
    Q3 = k1 / 2 * sp.Matrix([[2 * k2 + k1**2 - (4 * k2 / k1 + k1) * kb, -(k1 + 2 * kb)], [-(k1 + 2 * kb), 1]])
    det_closed = (k1 / 2) ** 2 * (2 * k2 * (1 - 2 * kb / k1) - 5 * k1 * kb - 4 * kb**2)
    return {"symbols": dict(k1=k1, k2=k2, kbar=kb, rho=rho, xi=xi, Omega=w), "P": P, "Q1": Q1, "Q2": Q2, "Q3": Q3,
            "V_residual": sp.simplify(sp.expand(V - V_expanded)),
            "P_minors": [sp.factor(P[:i, :i].det()) for i in (1, 2)],
            "Vdot_residual": sp.simplify(sp.expand(Vdot - claimed)),
            "Q3_det": sp.factor(Q3.det()), "Q3_det_residual": sp.simplify(Q3.det() - det_closed)}


def q3_matrix(k1: float, k2: float, kbar: float) -> np.ndarray:
    """Q3 of eq. (58) (2×2, symmetric)."""
    off = -(k1 + 2.0 * kbar)
    return k1 / 2.0 * np.array([[2.0 * k2 + k1 * k1 - (4.0 * k2 / k1 + k1) * kbar, off], [off, 1.0]])


def k2_min_exact(k1: float, kbar: float) -> float | None:
    """Smallest k2 with Q3 ≻ 0 (strict: k2 must exceed it); None when no k2 works (k1 ≤ 2k̄_x)."""
    if k1 <= 2.0 * kbar or k1 <= 0:
        return None
    return k1 * kbar * (5.0 * k1 + 4.0 * kbar) / (2.0 * (k1 - 2.0 * kbar))


def smallest_scale(k1: float, k2: float, kbar: float) -> float | None:
    """Smallest s with Q3 ≻ 0 at (s k1, s k2) (infimum, exclusive); None if no s works.

    With r = k2/k1 and u = s k1 the exact condition reads u > 2k̄ and
    u(2r − 5k̄) > 4k̄(r + k̄): solvable iff 2r > 5k̄.
    """
    r = k2 / k1
    if k1 <= 0 or 2.0 * r <= 5.0 * kbar:
        return None
    return max(2.0 * kbar, 4.0 * kbar * (r + kbar) / (2.0 * r - 5.0 * kbar)) / k1


def k2_min_paper(k1: float, kbar: float, p: float) -> float | None:
    """The k2 bound of eq. (54): ``sqrt(2/(k1 − k̄_x)) (k1 − k̄_x)(1 + p)/(1 − p)``; None if k1 ≤ k̄_x."""
    if k1 <= kbar or not 0.0 < p < 1.0:
        return None
    return math.sqrt(2.0 / (k1 - kbar)) * (k1 - kbar) * (1.0 + p) / (1.0 - p)


def q3_condition(k1: float, k2: float, kbar: float) -> tuple[bool, float, dict]:
    """Exact Q3 ≻ 0 (module docstring): holds, margin (λ_min(Q3)), details."""
    k2_min = k2_min_exact(k1, kbar)
    holds = k1 > 0 and k2_min is not None and k2 > k2_min
    lam = float(np.linalg.eigvalsh(q3_matrix(k1, k2, kbar))[0]) if k1 > 0 else -math.inf
    k2_at = k2_min_exact(4.0 * kbar, kbar)
    return holds, lam, {"k1_min": 2.0 * kbar, "k2_min_for_k1": k2_min, "lambda_min_Q3": lam,
                        "k2_min_at_k1_4kbar": k2_at, "smallest_scale_of_k1_k2": smallest_scale(k1, k2, kbar),
                        "margin_units": "λ_min(Q3) (eq. (58) units)"}


def q3_counterexamples(kbar: float = 1.0, p: float = 0.5) -> list[dict]:
    """Gains that satisfy eq. (54) with Q3 (58) not ≻ 0: k1 in (k̄, 2k̄], and k1 = 100 k̄."""
    out = []
    for k1 in (1.5 * kbar, 100.0 * kbar):
        k2 = 1.2 * k2_min_paper(k1, kbar, p)
        out.append({"kbar_x": kbar, "p": p, "k1": k1, "k2": k2, "eq54_k2_min": k2_min_paper(k1, kbar, p),
                    "exact_k2_min": k2_min_exact(k1, kbar),
                    "lambda_min_Q3": float(np.linalg.eigvalsh(q3_matrix(k1, k2, kbar))[0])})
    return out


def bounded_perturbation_vdot(k1: float, k2: float, kbar: float, omega: float, xi: float = 0.0) -> float:
    """V̇ of the scalar loop at (Ω, ξ) under the worst constant ρ with |ρ| ≤ k̄_x (Ω > 0).

    The theorem's hypothesis is ‖Y_xΘ_x‖ ≤ k̄_x; at ξ = 0 and small Ω this V̇ is positive
    for any gains (order k̄_x k2/|Ω|^{1/2} against k1 k2): the proof's V cannot decrease there.
    """
    z1 = math.sqrt(omega)
    zeta = np.array([z1, xi])
    q1 = k1 / 2.0 * np.array([[2 * k2 + k1**2, -k1], [-k1, 1.0]])
    q2 = np.array([2 * k2 + k1**2 / 2.0, -k1 / 2.0])
    return max(-(zeta @ q1 @ zeta + rho * (q2 @ zeta)) / z1 for rho in (-kbar, kbar))


def vector_vdot(k1: float, k2: float, omega: np.ndarray, xi: np.ndarray) -> float:
    """V̇ of the proof's V applied to a vector Ω_x (no perturbation, M_x = I, K_s = 0).

    ``V = 2k2‖Ω‖ + ½‖ξ‖² + ½‖k1‖Ω‖^{1/2} sgn(Ω) − ξ‖²`` along ``Ω̇ = −k1‖Ω‖^{1/2}sgn(Ω) + ξ``,
    ``ξ̇ = −k2 sgn(Ω)`` (eq. (53) as printed, with the paper's vector ‖Ω_x‖^{1/2}); Ω with
    no zero component.
    """
    omega, xi = np.asarray(omega, float), np.asarray(xi, float)
    r = float(np.linalg.norm(omega))
    s = np.sign(omega)
    z = math.sqrt(r) * s
    dw = -k1 * z + xi
    dxi = -k2 * s
    dr = float(omega @ dw) / r
    dz = dr / (2.0 * math.sqrt(r)) * s
    return 2 * k2 * dr + float(xi @ dxi) + float((k1 * z - xi) @ (k1 * dz - dxi))


def vector_counterexample(k1: float, k2: float, dim: int = 2, count: int = 20000, seed: int = 0) -> dict:
    """Seeded search for a state with V̇ > 0 in :func:`vector_vdot` (largest V̇ found)."""
    rng = np.random.default_rng(seed)
    best = {"vdot": -math.inf}
    for _ in range(count):
        omega = rng.standard_normal(dim) * 10 ** rng.uniform(-3, 1)
        xi = rng.standard_normal(dim) * 10 ** rng.uniform(-3, 1)
        v = vector_vdot(k1, k2, omega, xi)
        if v > best["vdot"]:
            best = {"vdot": v, "Omega": omega.tolist(), "xi": xi.tolist(), "k1": k1, "k2": k2}
    return best
