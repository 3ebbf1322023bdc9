"""Gain-condition report of ``symosc verify``: Markdown, or HTML with embedded plots.

The report is built once as a list of blocks (headings, paragraphs, tables, formulas,
lists, images) and rendered to Markdown (``.md``) or to standalone HTML (``.html``:
the same content, plots as base64 PNG, formulas typeset by MathJax when online).
Numbers are printed with :func:`fmt` (6 significant digits) so tests can find them.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np

from symosc.gains import discrete as dsc
from symosc.gains import lyapunov as lya
from symosc.plotting import pyplot

IMPLICIT = [
    "K_I = αK: the paper's D term is the minimum eigenvalue of [[1+λ, αλ], [αλ, α²λ]], which is the "
    "(w̃, z) block of Q_s only when K_I = αK; P (39) is built on s = w̃ + αz, the error the PI law "
    "acts on exactly when K_I = αK. With K_I = γK that block is ≻ 0 iff λ(γ−α)² < 4αγ for every "
    "eigenvalue λ of Â (sympy), so γ must equal α unless Â is tiny.",
    "Scalar gains K_p = k_p I, K_v = k_v I, K = kI (the scalar reduction of (41)).",
    "Q (40) is not symmetric; only Q_s = (Q + Qᵀ)/2 matters (V̇ = −XᵀQX = −XᵀQ_sX).",
    "The reduction uses λ_min(Â) for the (w̃, z) block, and k_H = k_J λ_max(A⁻¹) λ_max(Â) ≥ ‖J A⁻¹ Â‖ "
    "for the coupling; A, Â, J depend on q, so the constants must bound them over the whole set visited "
    "(here: the joint-limit box).",
    "The nominal system (35) adds −A⁻¹C − αI − A⁻¹K on w̃ and −αA⁻¹C on z; for (36) to equal (34) B's "
    "third entry must be (A⁻¹C + αI + A⁻¹K)w̃ + αA⁻¹C z + …: the printed B lacks A⁻¹K w̃ and has the "
    "opposite sign on αA⁻¹C z. B is linear in X, so ζ₂ in (43) contains K, α and ‖A⁻¹C‖.",
    "Signs: with x̃ = x_d − x and w̃ = q̇ − q̇_d, (25)-(29) give x̃̈ + K_v x̃̇ + K_p x̃ = −J ẇ̃ (the paper "
    "writes +J ẇ̃) and A ẇ̃ = Ã q̈_d − ÂK w̃ − ÂK_I z − H̃ with Ã = Â − A. Flipping the sign of the coupling "
    "blocks leaves Q_s's definiteness unchanged (congruence with diag(I, −I)), so the conditions stand.",
    "Eq. (30) restarts q̇_d at the measured q̇ at every outer sample (w̃ = 0 then); the continuous "
    "analysis treats q̇_d as the integral of q̈_d without restarts.",
    "(41) as printed has (α+1)k² where the block-norm bound gives (1+α²)k: it implies the corrected "
    "form only when (α+1)k ≥ 1+α²; for small k it is not sufficient (counterexample in the tests). "
    "The restriction α < 1 is not needed: with K_I = αK the exact Schur form does not depend on α.",
    "With the critically damped gains of eq. (24) (k_p = w², k_v = 2w), k_v > k_p/4 + 1 holds only for "
    "w ∈ (4 − 2√3, 4 + 2√3) ≈ (0.54, 7.46) 1/s in SI units: the Lyapunov function (39) with identity "
    "weights is a sufficient, unit-dependent certificate, far more restrictive than stability itself.",
    "The analysis is continuous-time; the discrete limits are a separate condition (Sec. II.B).",
]


def fmt(x) -> str:
    """Number format of the report (6 significant digits; '—' for None; strings as they are)."""
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in x) + "]"
    if isinstance(x, float) and not np.isfinite(x):
        return str(x)
    return f"{float(x):.6g}"


WU_PAPER = ("Equation and table numbers refer to Wu, Ott, Dietrich, *A Comparative Experimental Study of "
            "Multi-Tasking Tracking and Interaction Control on a Torque-Controlled Humanoid Robot*; 'Vuong' to *An "
            "Analysis of the Operational Space Control of Robots*.")


BASSO_PAPER = ("Equation, theorem and corollary numbers refer to Basso & Pettersen, *MIMO Feedback Linearization "
               "of Redundant Robotic Systems using Task-Priority Operational Space Control*; 'Vuong' to *An Analysis "
               "of the Operational Space Control of Robots*.")


def _blocks(result, images: bool) -> list[tuple]:
    from symosc.controllers.wu import LAWS as WU_LAWS  # local: imports casadi

    d = result.to_json()
    g = result.gains
    wu = result.controller in WU_LAWS
    basso = result.controller == "tpfl"
    b: list[tuple] = [("h", 1, f"Gain conditions: {result.robot} / {result.controller}"),
                      ("p", ("**All required conditions hold.**" if result.all_hold
                             else "**Some required condition fails** (exit code 1).")),
                      ("p", f"Sampling period T = {fmt(result.dt)} s; controller model Â: {result.model_label}. "
                            + ("Equation, theorem and table numbers refer to the admittance paper, *Simplified Stable "
                               "Admittance Control Using End-Effector Orientations*; 'Vuong' to *An Analysis of the "
                               "Operational Space Control of Robots*." if result.controller.startswith("adm_") else
                               WU_PAPER if wu else BASSO_PAPER if basso else
                               "Equation numbers refer to Vuong, Ang, Lim, Lim, *An Analysis of the Operational "
                               "Space Control of Robots*."))]
    b += [("h", 2, "Gains"), ("table", ["gain", "value"], [[k, fmt(v)] for k, v in g.as_dict().items() if k != "source"]),
          ("p", f"Source: {g.source}.")]
    rows = []
    for name, c in result.constants.items():
        rows.append([name, f"${c.symbol}$", fmt(c.value), c.how,
                     f"{fmt(c.guaranteed)} ({c.guaranteed_how})" if c.guaranteed is not None else "none"])
    first = next(iter(result.constants.values()))
    b += [("h", 2, "Robot constants"),
          ("table", ["constant", "definition", "value", "how obtained", "guaranteed bound"], rows),
          ("p", "Sets: " + "; ".join(sorted({c.over for c in result.constants.values()})) + ". Minima over the "
                "sampled states, not refined: upper bounds of the true infimum." if wu or basso else
                f"Set: {first.over}. Sampled estimates of a sup (inf) are from inside: lower (upper) bounds "
                "of the true value, refined by local optimisation; only the 'guaranteed' column is a bound "
                "valid for every state."),
          ("h", 2, "Conditions"),
          ("table", ["id", "source", "holds", "margin", "decides exit code"],
           [[c["id"], c["source"], "holds" if c["holds"] else "**fails**", fmt(c["margin"]),
             "yes" if c["required"] else "no (informative)"] for c in d["conditions"]])]
    for c in d["conditions"]:
        det = c["details"]
        b += [("h", 3, f"{c['id']} — {'holds' if c['holds'] else 'FAILS'}"),
              ("p", f"Source: {c['source']}. Margin {fmt(c['margin'])} ({det.get('margin_units', 'see details')})."),
              ("math", c["latex"])]
        items = [f"{k}: {fmt(v) if not isinstance(v, dict) else ', '.join(f'{a} = {fmt(x)}' for a, x in v.items())}"
                 for k, v in det.items() if k not in ("margin_units",) and not isinstance(v, str)
                 and not (isinstance(v, list) and v and isinstance(v[0], dict))]  # tables: family sections
        items += [f"{k}: {v}" for k, v in det.items() if isinstance(v, str) and k != "margin_units"]
        b.append(("list", items))
        b.append(("p", _smallest(c["id"], det, g)))
    b += (_admittance_blocks(d["discrete"]) if result.controller.startswith("adm_") else
          _wu_blocks(d["discrete"]) if wu else _basso_blocks(d) if basso else _discrete_blocks(d["discrete"]))
    if result.controller == "mrosc":
        b += [("h", 2, "Assumptions the paper's sketch (Sec. IV) leaves implicit"), ("list", IMPLICIT)]
    if images and not result.controller.startswith("adm_") and not wu and not basso:
        b += [("h", 2, "Plots"), ("img", _plot_radius(result), "Spectral radius of the discrete loop against w "
                                  "(eq. (24) gains) for the extreme eigenvalues of Ω of each model-error case.")]
        if "q_min_eigenvalue" in result.plots:
            b += [("img", _plot_q(result), "Left: smallest scaled eigenvalue of Q_s over the sampled states. "
                                           "Right: (k_p, k_v) region of each Q condition, given k, α.")]
    return b


def _smallest(cid: str, det: dict, g) -> str:
    """Sentence with the smallest (or largest) gains satisfying a condition."""
    if cid.startswith("discrete_L"):  # the Wu level loops
        return (f"Largest gains at this period: K_i → s²K_i, D_i → s D_i stay stable for s < "
                f"{fmt(det['bandwidth_scale_max'])} (ω_max T = {fmt(det['omega_max_T'])} now)."
                if "bandwidth_scale_max" in det else "")
    if cid.startswith("discrete") and "task" in det:  # the tpfl error loops
        return (f"Largest gains at this period: K_p,i → s²K_p,i, K_d,i → s K_d,i stay stable for s < "
                f"{fmt(det['bandwidth_scale_max'])}.")
    if cid.startswith("discrete_inner"):
        return f"Largest inner gain: k < {fmt(det['k_max'])} 1/s (α = {fmt(g.alpha)})."
    if cid.startswith("discrete"):
        eq = det["largest_gains_eq24"]
        text = f"Largest gains on eq. (24): w < {fmt(eq['w'])} (k_p < {fmt(eq['kp'])}, k_v < {fmt(eq['kv'])})."
        if "largest_gains" in det:
            text += (f" General PD: k_v < {fmt(det['largest_gains']['kv_max'])}, and for k_v = {fmt(g.kv)}: "
                     f"k_p < {fmt(det['largest_gains']['kp_max_for_kv'])}.")
        return text
    smallest = {"theorem1_28": ("smallest_ks", "K_s"), "theorem2_34": ("smallest_km", "K_m")}
    if cid in smallest:
        key, name = smallest[cid]
        return (f"Smallest gain (closed form, k̄ does not depend on it): λ_m({name}) > {fmt(det[key])} "
                f"(the table's diagonal × {fmt(det[key] / (g.ks if name == 'K_s' else g.km))}).")
    if cid == "theorem3_Q3_exact":
        k2 = det["k2_min_for_k1"]
        return (f"Smallest gains: k1 > 2k̄_x = {fmt(det['k1_min'])}; for k1 = {fmt(g.k1)}: "
                + (f"k2 > {fmt(k2)}" if k2 is not None else "no k2 works (k1 ≤ 2k̄_x)")
                + f"; at k1 = 4k̄_x: k2 > {fmt(det['k2_min_at_k1_4kbar'])}; scaling the given (k1, k2) by s: "
                + (f"s > {fmt(det['smallest_scale_of_k1_k2'])}." if det["smallest_scale_of_k1_k2"] is not None
                   else "no s works (needs k2/k1 > 2.5 k̄_x)."))
    if cid == "lyapunov_P":
        return "Smallest gains: any k_v > 1 with k > 0, α > 0."
    if "kp_interval_for_kv" in det:
        parts = [f"for k_v = {fmt(g.kv)}: k_p ∈ {fmt(det['kp_interval_for_kv'])}" if det["kp_interval_for_kv"]
                 else f"no k_p works with k_v = {fmt(g.kv)}",
                 f"for k_p = {fmt(g.kp)}: k_v > {fmt(det['min_kv_for_kp'])}" if det.get("min_kv_for_kp")
                 else f"no k_v works with k_p = {fmt(g.kp)}"]
        if det.get("min_kv_any_kp") is not None:
            parts.append(f"smallest k_v overall {fmt(det['min_kv_any_kp'])} (at k_p = {fmt(det['kp_at_min_kv'])})")
        if det.get("max_k_for_kp_kv") is not None:
            parts.append(f"for these k_p, k_v: k < {fmt(det['max_k_for_kp_kv'])}")
        parts.append(f"on eq. (24) (k_p = w², k_v = 2w): w ∈ {fmt(det['w_interval_eq24'])}"
                     if det.get("w_interval_eq24") else "no w on eq. (24) satisfies it")
        return "Smallest gains (k, α fixed): " + "; ".join(parts) + "."
    return ""


def _discrete_blocks(disc: dict) -> list[tuple]:
    if not disc:
        return []
    rows = [[c["label"], fmt(c["lambda_omega_q"]), fmt(c["lambda_omega_x"]), fmt(c["w_max_joint"]),
             fmt(c["w_max_task"]), fmt(c["w_max_joint_delay"]), fmt(c["w_max_task_delay"]),
             fmt(c["lemma1"]["interlacing_violations"]), fmt(c["lemma1"]["max_lambda_max_difference"])]
            + ([fmt(c.get("k_max_inner"))] if "k_max_inner" in c else []) for c in disc.get("cases", [])]
    header = ["Â", "λ(Ω_q)", "λ(Ω_x)", "w_max joint", "w_max task", "joint, delay", "task, delay",
              "interlacing violations", "max_q (λ_max(Ω_q) − λ_max(Ω_x))"]
    if rows and len(rows[0]) > len(header):
        header.append("k_max inner")
    t = disc["T_for_paper_w_limit"]
    out = [("h", 2, "Discrete-time limits (Lemma 1, eqs. (16)-(21), (24))"),
           ("p", f"T = {fmt(disc['dt'])} s, Â: {disc['model']}: w_max = {fmt(disc['w_max'])} 1/s "
                 f"(joint {fmt(disc['w_max_joint'])}, task {fmt(disc['w_max_task'])}; with a one-step delay "
                 f"joint {fmt(disc['w_max_joint_delay'])}, task {fmt(disc['w_max_task_delay'])}). Closed forms: "
                 f"joint {fmt(disc['w_max_closed_form_joint'])}, task {fmt(disc['w_max_closed_form_task'])}."),
           ("math", r"\Phi = \begin{bmatrix}1 - \lambda k_p T^2/2 & T - \lambda k_v T^2/2\\ -\lambda k_p T & "
                    r"1 - \lambda k_v T\end{bmatrix},\quad w_{\max} T = \min(1/\lambda_{\max}, 4)\ \text{(no delay)}"),
           ("p", f"The paper's limit w < {fmt(t['w_limit'])} (eq. (24)) is reached at T = {fmt(t['no_delay'])} s "
                 f"without delay and T = {fmt(t['delay'])} s with a one-step delay. Vuong's printed eq. (18), "
                 f"taken literally, would give w_max T = {fmt(disc['paper_eq18_literal_wT'])}; it is not the "
                 "transition matrix of (16) and is not used."),
           ("table", header, rows),
           ("p", "Lemma 1 says the joint- and task-space limits coincide; that holds state by state for a square "
                 "J (Ω_x = JΩ_qJ⁻¹). For a redundant robot Ω_x = Λ⁻¹Λ̂ has eigenvalues interlaced inside those "
                 "of Ω_q, so the task-space limit is never lower; over the box the extreme eigenvalues, and "
                 "hence the limits, may still nearly coincide (last table column).")]
    if "w_max_outer" in disc:
        out.append(("p", f"mrosc: outer loop (T_out = {fmt(disc['outer_dt'])} s, λ = 1) w_max = "
                         f"{fmt(disc['w_max_outer'])} (delay {fmt(disc['w_max_outer_delay'])}); inner PI loop "
                         f"(T_in = {fmt(disc['inner_dt'])} s) k_max = {fmt(disc['k_max_inner'])} "
                         f"(delay {fmt(disc['k_max_inner_delay'])})."))
    return out


ADMITTANCE_GAPS = [
    "Theorem 1 concludes 'semi-globally asymptotically stable', but (32), V̇ ≤ −λ_m(K_s)‖Ω‖² + k̄‖Ω‖, only makes "
    "V decrease outside ‖Ω‖ = k̄/λ_m(K_s): uniform ultimate boundedness of Ω, not convergence; inside that ball "
    "V̇ can be positive and Θ̃ (in V, absent from V̇) can drift without a projection in (29).",
    "(28) compares λ_m(K_s) (N·m·s/rad) with k̄ (N·m): the condition depends on the units; its meaningful "
    "content is the ultimate bound k̄/λ_m(K_s) (rad/s) on Ω, and ‖q − q_r‖ ≤ that bound divided by λ_m(Λ).",
    "k̄ = f(q̈_s, q̇_s, q̇, β_i) grows with ‖q̇‖ (β2‖q̇‖‖q̇_s‖, Λq̇ inside q̈_s): 'λ_m(K_s) > k̄' and "
    "'K_m ≥ k̄' hold on a ball ‖q̇‖ ≤ v_max, ‖q − q_r‖ ≤ e_max only. Theorem 2's 'globally asymptotically "
    "stable' does not follow; the speed up to which the table's K_m suffices is v_max_for_table_km.",
    "Theorem 2's proof writes sgn(Ω)ᵀΩ = ‖Ω‖; it is ‖Ω‖₁ ≥ ‖Ω‖₂, so (36) still follows for K_m = k_m I. "
    "LaSalle's lemma needs an autonomous system; with q_r(t) time-varying, Barbalat's lemma is the tool.",
    "Theorem 3: the expanded V equals ζᵀPζ with P of (55); the proof's V = ½ζᵀPζ is half of it (sympy). "
    "P ≻ 0 ⟺ k2 > −k1²/8. Q1, Q2 of (56) are exact for the perturbation-free part, but (56) drops a factor "
    "|Ω|^{-1/2} on the perturbation: Q3 (58) covers |Y_xΘ_x| ≤ k̄_x|Ω|^{1/2} (vanishing), not the bounded "
    "Y_xΘ_x of the theorem, for which V̇ > 0 near Ω = 0.",
    "Q3 ≻ 0 ⟺ k1 > 2k̄_x and k2 > k1k̄_x(5k1 + 4k̄_x)/(2(k1 − 2k̄_x)). (54) is not sufficient: k̄_x = 1, "
    "p = 0.5, k1 = 1.5, k2 = 3.6 satisfy (54) and λ_min(Q3) = −3.05; k1 = 100, k2 = 50.7 satisfy (54) and "
    "λ_min(Q3) = −2.02 (the exact bound is 257).",
    "The proof is scalar; with the vector Ω_x of (53), ζ = (‖Ω‖^{1/2}sgn(Ω), ξ) has ‖ζ‖² = m‖Ω‖ + ‖ξ‖² for m "
    "non-zero components, and V̇ of the same V is positive at some states even without perturbation "
    "(symosc.gains.admittance_theorems.vector_counterexample).",
    "Every bound is a triangle-inequality bound over the tracking ball; sampled states (condition "
    "kbar_sampled) show how far the largest actual value stays below k̄.",
]


def _wu_blocks(disc: dict) -> list[tuple]:
    """The level loops' discrete limits of the Wu laws (:mod:`symosc.gains.wu`)."""
    rows = [[f"L{lv['level']}", fmt(lv["omega_max"]), fmt(lv["omega_max_T"]), fmt(lv["spectral_radius"]),
             fmt(lv["bandwidth_scale_max"])] for lv in disc["levels"]]
    return [("h", 2, "Discrete-time limits of the level loops (Wu eqs. 8-9, 11, 15; as Vuong Lemma 1)"),
            ("p", f"T = {fmt(disc['dt'])} s, force held over T (no delay); μ̄: {disc['mu_bar']}. With modes λ = 1, "
                  f"Vuong eq. (24)'s w_max = {fmt(disc['w_max'])} 1/s (one-step delay {fmt(disc['w_max_delay'])})."),
            ("table", ["level", "ω_max (rad/s)", "ω_max T", "ρ(Φ) worst", "s_max"], rows),
            ("list", [f"{name}: {text}" for name, text in disc["sets"].items()])]


def _basso_blocks(d: dict) -> list[tuple]:
    """Controllable dimensions at the start and over the samples, and the discrete loops (tpfl)."""
    details = {c["id"]: c["details"] for c in d["conditions"]}
    start = [[t["task"], fmt(t["m"]), fmt(t["m_check"]), fmt(t["kept_rows"]), fmt(t["sigma"][-1]),
              fmt(t["kept_over_threshold"]), fmt(t["dropped_over_threshold"])]
             for t in details["compatible_start"]["tasks"]]
    sampled = details["rank_sampled"]
    rows = [[t["task"], fmt(t["m_check_generic"]), ", ".join(f"{k}: {v}" for k, v in t["m_check_counts"].items()),
             fmt(t["states_losing_a_dimension"]), fmt(t["sigma_min"]), fmt(t["smallest_kept_sigma"])]
            for t in sampled["per_task"]]
    disc = d["discrete"]
    return [("h", 2, "Controllable dimensions m̌_i (Algorithm 1)"),
            ("p", f"At the start state: m = {details['compatible_start']['m']}, m̌ = "
                  f"{details['compatible_start']['m_check']}, n = {details['compatible_start']['n']}. Rank rule: "
                  f"{details['compatible_start']['rank_rule']}."),
            ("table", ["task", "m_i", "m̌_i", "kept rows", "σ_min(Ň_i J_iᵀ)", "smallest kept |R_kk| / threshold",
                       "largest dropped |R_kk| / threshold"], start),
            ("p", f"Over {fmt(sampled['states'])} states ({sampled['set']}): {fmt(sampled['states_losing_a_dimension'])} "
                  f"lose a dimension of some task, {fmt(details['input_to_state_sampled']['states_below_n'])} have "
                  "m̌ < n."),
            ("table", ["task", "generic m̌_i", "m̌_i: states", "states losing a dimension", "min σ_min",
                       "min σ of a kept dimension"], rows),
            ("h", 2, "Discrete-time limits of the error loops (eq. 100, as Vuong Lemma 1, λ = 1)"),
            ("p", f"T = {fmt(disc['dt'])} s: w_max = {fmt(disc['w_max'])} 1/s (one-step delay "
                  f"{fmt(disc['w_max_delay'])})."),
            ("table", ["task", "ρ(Φ) worst row", "s_max"],
             [[t["task"], fmt(t["spectral_radius"]), fmt(t["bandwidth_scale_max"])] for t in disc["tasks"]])]


def _admittance_blocks(disc: dict) -> list[tuple]:
    """Reference bounds, the ball, the discrete limit and the proof gaps of the admittance laws."""
    a = disc["admittance"]
    rows = [["F̄ per axis (N, N·m)", fmt(a["wrench_max"])], ["G_x, G_dx, G_ddx per axis", fmt(a["gains"])],
            ["sup |x_r,i| (rad per step)", fmt(a["x_r"])], ["sup |ẋ_r,i| (rad/s per step)", fmt(a["dx_r"])],
            ["sup ‖q̇_r‖ = sup‖S x_r‖/T (rad/s)", fmt(a["dq_r"])], ["sup ‖q̈_r‖ = sup‖S ẋ_r‖/T (rad/s²)", fmt(a["ddq_r"])],
            ["λ_max(Λ) (1/s)", fmt(a["lam"])], ["sup ‖q̇_s‖ (rad/s)", fmt(a["dq_s"])],
            ["sup ‖q̈_s‖ (rad/s²)", fmt(a["ddq_s"])], ["d̄ (N·m)", fmt(a["d_max"])]]
    return [("h", 2, "Reference bounds and the tracking ball"),
            ("p", f"Set: {a['set']}. The filter 1/(M_a s² + B_a s + K_a) of eqs. (1)-(3) gives |x_r,i| ≤ G_x F̄_i "
                  f"(L1 norms of its impulse responses); eq. (7) read per control step T = {fmt(a['dt'])} s gives "
                  "q̇_r = S x_r/T, q̈_r = S ẋ_r/T; q̇_s = q̇_r − Λ(q − q_r), q̈_s = q̈_r − Λ(q̇ − q̇_r)."),
            ("table", ["quantity", "bound"], rows),
            ("p", f"Discrete PD limit ({disc['space']} modes λ ∈ {fmt(disc['lambda_range'])}): w_max = "
                  f"{fmt(disc['w_max'])} 1/s, with a one-step delay {fmt(disc['w_max_delay'])} 1/s."),
            ("h", 2, "Where the proofs are exact, approximate or wrong"), ("list", ADMITTANCE_GAPS)]


def _figure_png(fig) -> str:
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=100)
    pyplot().close(fig)
    return base64.b64encode(buffer.getvalue()).decode()


def _plot_radius(result) -> str:
    plt = pyplot()
    disc = result.discrete
    fig, ax = plt.subplots(figsize=(7, 4))
    T = disc["dt"]
    ws = np.linspace(1e-3, 1.6 / T, 400)
    names = ["given Â", "uniform ×1.2", "uniform ×0.8", "random ±20 %"]
    for i, (name, case) in enumerate(zip(names, disc.get("cases", []))):
        lam = case["lambda_omega_x"][1]
        for delay, style in ((False, "-"), (True, "--")):
            build = dsc.delayed_pd_matrix if delay else dsc.zoh_pd_matrix
            ax.plot(ws, [dsc.spectral_radius(build(lam, w * w, 2 * w, T)) for w in ws], style, lw=1, color=f"C{i}",
                    label=f"{name}: λ_max(Ω_x) = {lam:.4g}{', one-step delay' if delay else ''}")
    ax.axhline(1.0, color="k", lw=0.6)
    ax.axvline(result.gains.w, color="tab:red", lw=0.8, ls=":", label=f"w = {result.gains.w:.3g}")
    ax.set_xlabel("w (1/s), k_p = w², k_v = 2w")
    ax.set_ylabel("spectral radius")
    ax.set_ylim(0.5, 1.6)
    ax.legend(fontsize=6)
    return _figure_png(fig)


def _plot_q(result) -> str:
    plt = pyplot()
    g = result.gains
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    values = result.plots["q_min_eigenvalue"]
    left.hist(values, bins=60)
    left.axvline(0.0, color="k", lw=0.8)
    left.set_xlabel("scaled λ_min(Q_s) per sampled state")
    left.set_title(f"{int(np.sum(values <= 0))} of {values.size} states indefinite", fontsize=9)
    c = result.constants
    beta = g.k * c["sigma"].value / 4.0
    kps = np.geomspace(max(min(g.kp, beta), 1e-6) * 1e-2, max(g.kp, 4 * beta, 1.0) * 1e2, 120)
    kvs = np.geomspace(1.0 + 1e-3, max(g.kv, 2 * beta, 2.0) * 1e2, 120)
    for name, test, color in (
            ("exact", lambda kp, kv: lya.schur_holds(kp, kv, g.k, c["sigma"].value, g.alpha), "tab:green"),
            ("corrected", lambda kp, kv: lya.block_holds(kp, kv, g.k, g.alpha, c["lambda_min_Ahat"].value,
                                                         c["k_H"].value, False), "tab:blue"),
            ("paper (41)", lambda kp, kv: lya.block_holds(kp, kv, g.k, g.alpha, c["lambda_min_Ahat"].value,
                                                          c["k_H"].value, True), "tab:orange")):
        grid = np.array([[test(kp, kv) for kp in kps] for kv in kvs], dtype=float)
        if grid.any():
            right.contour(kps, kvs, grid, levels=[0.5], colors=[color])
        right.plot([], [], color=color, label=name + ("" if grid.any() else " (empty here)"))
    right.plot(kps, 2 * np.sqrt(kps), "k:", lw=0.8, label="eq. (24): k_v = 2√k_p")
    right.plot([g.kp], [g.kv], "r*", ms=10, label="given gains")
    right.set_xscale("log"), right.set_yscale("log")
    right.set_xlabel("k_p"), right.set_ylabel("k_v")
    right.set_title(f"Q > 0 regions (inside the curves), k = {g.k:g}, α = {g.alpha:g}", fontsize=9)
    right.legend(fontsize=7)
    return _figure_png(fig)


def render_markdown(blocks: list[tuple]) -> str:
    """Markdown of :func:`_blocks` (images are skipped)."""
    out = []
    for block in blocks:
        kind = block[0]
        if kind == "h":
            out.append("#" * block[1] + " " + block[2])
        elif kind == "p":
            out.append(block[1])
        elif kind == "math":
            out.append("$$\n" + block[1] + "\n$$")
        elif kind == "list":
            out.append("\n".join(f"- {item}" for item in block[1]))
        elif kind == "table":
            header, rows = block[1], block[2]
            cell = lambda s: str(s).replace("|", r"\|")
            out.append("\n".join(["| " + " | ".join(map(cell, header)) + " |",
                                  "|" + "---|" * len(header)] + ["| " + " | ".join(map(cell, r)) + " |" for r in rows]))
    return "\n\n".join(out) + "\n"


def render_html(blocks: list[tuple], title: str) -> str:
    """Standalone HTML of :func:`_blocks` with embedded PNG plots."""
    body = []
    for block in blocks:
        kind = block[0]
        if kind == "h":
            body.append(f"<h{block[1]}>{html.escape(block[2])}</h{block[1]}>")
        elif kind == "p":
            text = html.escape(block[1])
            while "**" in text:
                text = text.replace("**", "<b>", 1).replace("**", "</b>", 1)
            body.append(f"<p>{text}</p>")
        elif kind == "math":
            body.append(f"<div class='math'>\\[{html.escape(block[1])}\\]</div>")
        elif kind == "list":
            body.append("<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in block[1]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{html.escape(str(h))}</th>" for h in block[1])
            rows = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in block[2])
            body.append(f"<table><tr>{head}</tr>{rows}</table>")
        elif kind == "img":
            body.append(f"<figure><img src='data:image/png;base64,{block[1]}'/>"
                        f"<figcaption>{html.escape(block[2])}</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}img{max-width:100%}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style><script async src='https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js'>"
            f"</script></head><body>{''.join(body)}</body></html>\n")


def write_report(result, path: str | Path) -> Path:
    """Write the report of a :class:`~symosc.gains.verify.VerificationResult`.

    ``.html``/``.htm`` → HTML with plots; anything else → Markdown.
    """
    path = Path(path)
    is_html = path.suffix.lower() in (".html", ".htm")
    blocks = _blocks(result, images=is_html)
    text = render_html(blocks, f"{result.robot} / {result.controller}") if is_html else render_markdown(blocks)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
