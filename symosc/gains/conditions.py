"""Condition records and the Lyapunov conditions of ``mrosc`` (Vuong eqs. (38)-(41)).

See :mod:`symosc.gains.lyapunov` for the derivations; this module evaluates them with the
robot constants and packages each as a :class:`Condition` (contract 5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from symosc.gains import lyapunov as lya
from symosc.gains.lyapunov_check import sampled_q

LAMBDA1 = r"\lambda_1 = \tfrac12\big(k_p + k_v - 1 - \sqrt{k_p^2 + (k_p - k_v + 1)^2}\big)"
D_TERM = (r"D = 1 + (1+\alpha^2)\underline\lambda - "
          r"\sqrt{(1 + (1+\alpha^2)\underline\lambda)^2 - 4\alpha^2\underline\lambda}")


@dataclass(frozen=True)
class Condition:
    """One gain condition (contract 5: id, source, latex, holds, margin, details).

    ``required = False`` marks a condition that is reported but does not decide
    ``all_hold`` (a sensitivity, or a form that is not the deciding one).
    """

    id: str
    source: str
    latex: str
    holds: bool
    margin: float
    details: dict
    required: bool = True


def lyapunov_conditions(g, constants: dict, states) -> tuple[list[Condition], dict]:
    """P > 0 (39) and the Q > 0 forms (40)-(41) for ``mrosc`` gains ``g`` (K_I = αK).

    Args:
        g: :class:`~symosc.gains.config.Gains` with k, alpha.
        constants: robot constants (``lambda_min_Ahat``, ``k_H``, ``sigma``, ...).
        states: :class:`~symosc.gains.sampling.Samples` for the sampled Q check.

    Returns:
        The conditions and plot arrays (``q_min_eigenvalue`` per sampled state).
    """
    kp, kv, k, alpha = g.kp, g.kv, g.k, g.alpha
    lam_min, k_h, sigma = (constants[n].value for n in ("lambda_min_Ahat", "k_H", "sigma"))
    sigma_scalar = constants["k_J"].value ** 2 * constants["lambda_max_Ainv"].value ** 2 \
        * constants["lambda_max_Ahat"].value
    used = {"lambda_min_Ahat": lam_min, "k_H": k_h, "sigma": sigma}

    p = lya.p_condition(kv, k, alpha)
    p_min = float(np.min(lya.p_min_eigenvalue(states.A, kv, k, alpha)))
    out = [Condition(
        "lyapunov_P", "Vuong eq. (39) (V = XᵀPX, eq. (38))",
        r"P = \tfrac12\begin{bmatrix}K_v & I & 0 & 0\\ I & I & 0 & 0\\ 0 & 0 & A & \alpha A\\ "
        r"0 & 0 & \alpha A & \alpha K + \alpha^2 A\end{bmatrix} \succ 0 \iff k_v > 1,\ \alpha k > 0",
        p.holds, p.margin, p.details | {"sampled_min_scaled_eigenvalue_P": p_min,
                                        "note": "leading minors k_v/2, (k_v-1)/4, a(k_v-1)/8, aαk(k_v-1)/16 (sympy)"})]

    paper = lya.block_condition(kp, kv, k, alpha, lam_min, k_h, paper=True)
    corrected = lya.block_condition(kp, kv, k, alpha, lam_min, k_h, paper=False)
    exact = lya.schur_condition(kp, kv, k, sigma, alpha)
    exact_scalar = lya.schur_condition(kp, kv, k, sigma_scalar, alpha)
    implies = (alpha + 1.0) * k >= 1.0 + alpha * alpha
    out.append(Condition(
        "lyapunov_Q_paper_41", "Vuong eq. (41) as printed (Q of eq. (40))",
        r"k_p > 0,\ k_v > \tfrac14 k_p + 1,\ 0 < \alpha < 1,\ " + LAMBDA1 +
        r" > \frac{(\alpha + 1) k^2 k_H^2}{D},\ " + D_TERM + r",\ k_H = k_J\lambda_{\max}(A^{-1})\lambda_{\max}(\hat A)",
        paper.holds, paper.margin,
        paper.details | {"constants": used, "implies_corrected_form": implies,
                         "note": ("(41) implies the corrected form only when (α+1)k ≥ 1+α²; otherwise it is not "
                                  "sufficient (counterexample: tests/gains/test_lyapunov.py)"),
                         "holds_but_Q_not_positive": bool(paper.holds and not exact.holds)},
        required=False))
    out.append(Condition(
        "lyapunov_Q_corrected", "corrected Vuong eq. (41): block-norm bound λ_min(M₁)λ_min(kN) > ‖C‖² on eq. (40)",
        r"k > 0,\ \alpha > 0,\ " + LAMBDA1 + r" > \frac{(1 + \alpha^2)\, k\, k_H^2}{D},\ " + D_TERM,
        corrected.holds, corrected.margin, corrected.details | {"constants": used,
                                                                 "note": "sufficient; more conservative than the exact form"},
        required=False))
    out.append(Condition(
        "lyapunov_Q_exact", "Vuong eq. (40): Schur complement of Q_s (K_I = αK), exact on the set",
        r"k_p > \beta,\ (k_v - 1)(k_p - \beta) > \tfrac14 k_p^2,\ \beta = \tfrac14 k\sigma,\ "
        r"\sigma = \sup_q \lambda_{\max}(J A^{-1}\hat A A^{-1} J^T) \le k_J^2\lambda_{\max}(A^{-1})^2\lambda_{\max}(\hat A)",
        exact.holds, exact.margin,
        exact.details | {"constants": used, "sigma_from_paper_constants": sigma_scalar,
                         "holds_with_paper_constants": exact_scalar.holds,
                         "margin_with_paper_constants": exact_scalar.margin,
                         "assumption": ("scalar gains K_p = k_p I, K_v = k_v I, K = kI, K_I = αK; premises k > 0, "
                                        "α ≠ 0, σ the attained supremum (here sampled and refined: an estimate "
                                        "from below; sigma_from_paper_constants bounds it from above)"),
                         "max_k_with_discrete_outer_loop": _k_compatible(g, sigma),
                         "note": ("needs k_v > 1 + kσ/4 while the discrete outer loop needs k_v < 2/T_out "
                                  "(Lemma 1, λ = 1): both hold only for k < 4(2/T_out - 1)/σ")}))
    check = sampled_q(states, kp, kv, k, alpha)
    out.append(Condition(
        "lyapunov_Q_sampled", "Vuong eq. (40) on the sampled states (Q_s from A(q), Â(q), J(q))",
        r"\lambda_{\min}\big(D_s \tfrac12 (Q + Q^T) D_s\big) > 0 \text{ at every sampled } q,\ "
        r"D_s = \mathrm{diag}(Q_s)^{-1/2}",
        check["indefinite"] == 0, check["min"],
        {"count": check["count"], "indefinite": check["indefinite"], "argmin_q": check["argq"],
         "set": states.box, "margin_units": "scaled eigenvalue (dimensionless)"}, required=False))
    return out, {"q_min_eigenvalue": check["values"]}


def _k_compatible(g, sigma: float) -> float | None:
    """Largest k for which the exact Q > 0 form and the discrete outer limit can both hold.

    Exact form (Schur, eq. (40)): ``k_v - 1 > β = kσ/4``; discrete outer loop (Vuong
    Lemma 1 with λ = 1): ``k_v < 2/T_out``. Hence ``k < 4(2/T_out - 1)/σ`` (necessary).
    """
    if not g.outer_dt or sigma <= 0:
        return None
    return 4.0 * (2.0 / g.outer_dt - 1.0) / sigma


def condition_dict(c: Condition, jsonable) -> dict:
    """Contract-5 dictionary of a condition."""
    margin = None if not math.isfinite(c.margin) else float(c.margin)
    return {"id": c.id, "source": c.source, "latex": c.latex, "holds": bool(c.holds), "margin": margin,
            "details": jsonable(c.details), "required": c.required}
