"""Conditions of the admittance laws (``adm_*``): Theorems 1-3 and the discrete limits.

Per controller (the admittance paper):

* ``adm_adaptive``: Theorem 1, eq. (28) ``λ_m(K_s) > k̄``, k̄ ≥ ‖M q̈_s + C q̇_s − d‖;
* ``adm_sliding``: Theorem 2, eq. (34) ``K_s > 0``, ``K_m ≥ k̄``, k̄ ≥ ‖M q̈_s + C q̇_s + G‖;
* ``adm_twisting``: Theorem 3, P (55) ≻ 0, Q3 (58) ≻ 0 (exact, decides), eq. (54) as printed
  (informative: not sufficient, :mod:`.admittance_theorems`);
* ``adm_pd``: the gravity offset K_p⁻¹G of the PD law (6) (informative);
* every law: positive gains and the discrete-time limit of its PD part at the control period
  (Vuong Lemma 1 style, :func:`symosc.gains.verify._pd_condition`): modes λ of M⁻¹ for
  torque-level gains (adm_pd, and K_sΛ, K_s of the Ω laws), of Λ_x⁻¹ = Ĵ M⁻¹ Ĵᵀ in task
  space, λ = 1 for the model-based laws (16), (50) with an exact model.

k̄ is a bound on the tracking ball of :mod:`symosc.gains.admittance`, so every result is
semi-global: the conditions hold on that ball and say nothing outside it. The sampled
check (:func:`symosc.gains.admittance.sampled_uncertainty`) evaluates the bounded quantity at
seeded states of the ball and must never exceed the k̄ used.
"""

from __future__ import annotations

import math

import numpy as np

from symosc.errors import InputError
from symosc.gains import admittance as adm
from symosc.gains import admittance_theorems as thm
from symosc.gains.conditions import Condition

JOINT_OMEGA = ("adm_adaptive", "adm_sliding")
TASK_LAWS = ("adm_task_model", "adm_task_pid", "adm_twisting")


def task_map(robot, spec) -> np.ndarray:
    """Ĵ (m × nv): the kept rows of the linear orientation model's C (eqs. (8)-(10), (40)-(49)).

    Rows: those of the first ``euler`` task, else the rows of C that are not zero.
    """
    if spec.orientation_matrix is None:
        raise InputError(f"robot '{robot.name}': [admittance] orientation_matrix is needed by the task-space laws")
    C = np.asarray(spec.orientation_matrix, dtype=float)
    euler = [t for t in robot.tasks if t.kind == "euler"]
    rows = list(euler[0].rows) if euler else [i for i in range(3) if np.any(C[i] != 0)]
    return C[rows]


def _ball_options(robot, options: dict) -> tuple[float, float, float, object]:
    v_default = float(np.linalg.norm(robot.model.velocityLimit))
    return (float(options.get("e_max", adm.E_MAX)), float(options.get("v_max", v_default)),
            float(options.get("d_max", adm.D_MAX)), options.get("wrench_max", adm.WRENCH_MAX))


def _sampled(id_: str, source: str, values: np.ndarray, kbar: float, states: dict) -> Condition:
    worst = int(np.argmax(values))
    return Condition(id_, source, r"\max_{\text{sampled states of the ball}} \|Y\Theta\| \le \bar k",
                     bool(values[worst] <= kbar), kbar - float(values[worst]),
                     {"count": len(values), "max_sampled": float(values[worst]), "kbar": kbar,
                      "ratio_max_to_kbar": float(values[worst]) / kbar if kbar > 0 else None,
                      "argmax_q": states["q"][worst], "argmax_dq": states["dq"][worst],
                      "margin_units": "N·m (k̄ minus the largest sampled value)"}, required=False)


def _discrete(controller: str, g, consts: dict, dt: float, J: np.ndarray | None, samples) -> list[Condition]:
    from symosc.gains.verify import _pd_condition  # local: verify imports this module

    if controller in ("adm_model", "adm_task_model"):
        lams, space, what = (1.0, 1.0), "joint" if controller == "adm_model" else "task", "exact model: λ = 1"
    elif J is None:
        lams, space, what = (1.0 / consts["beta1"].value, 1.0 / consts["lambda_m"].value), "joint", "λ(M⁻¹)"
    else:
        inv = np.linalg.eigvalsh(J @ np.linalg.solve(samples.A, np.broadcast_to(J.T, samples.A.shape[:1] + J.T.shape)))
        lams, space, what = (float(inv.min()), float(inv.max())), "task", "λ(Ĵ M⁻¹ Ĵᵀ) over the samples"
    source = f"PD part of the admittance paper's {controller} law at period T, as Vuong Lemma 1 (modes {what})"
    return [_pd_condition("discrete_pd", space, lams, g.kp, g.kv, dt, False, source, True),
            _pd_condition("discrete_pd_delay", space, lams, g.kp, g.kv, dt, True, source, False)]


def admittance_conditions(robot, controller: str, g, dt: float, samples, options: dict, seed: int = 0,
                          optimise: bool = True, say=lambda m: None) -> tuple[dict, list[Condition], dict]:
    """Constants, conditions and the reference-bound section of an ``adm_*`` controller.

    Args:
        robot: the plant (with its ``[admittance]`` table).
        controller: one of :data:`symosc.gains.config.ADM_CONTROLLERS`.
        g: the :class:`~symosc.gains.config.Gains`.
        dt: control period T (s), also the step of eq. (7).
        samples: joint-limit-box states (Â = A).
        options: ``[verify]`` fields (wrench_max, e_max, v_max, d_max, samples).
        seed: seed of the directions and ball samples.
        optimise: refine the constants by local optimisation.

    Returns:
        ``(constants, conditions, section)``; ``section`` holds the reference bounds and the
        ball (JSON ``admittance``).
    """
    spec = getattr(robot, "admittance", None)
    if spec is None:
        raise InputError(f"robot '{robot.name}': no [admittance] table (needed by {controller}: reference bounds)")
    say("admittance constants β1 (20), β2 (21), β3 (23)")
    consts = adm.admittance_constants(robot, samples, seed=seed, optimise=optimise)
    e_max, v_max, d_max, wrench = _ball_options(robot, options)
    lam = g.lam if g.lam is not None else 0.0
    refs = adm.reference_bounds(spec.mass, spec.damping, spec.stiffness, spec.joint_map, wrench, dt, lam, e_max, v_max)
    positive = {k: v for k, v in g.as_dict().items() if k not in ("source", "w", "p") and v is not None}
    conds = [Condition("gains_positive", "the admittance paper, Tables 1-4 (diagonal gains > 0)",
                       r"\text{every diagonal gain} > 0", all(v > 0 for v in positive.values()),
                       min(positive.values()), {"gains": positive})]
    J = task_map(robot, spec) if controller in ("adm_task_pid", "adm_twisting") else None
    conds += _discrete(controller, g, consts, dt, J, samples)
    ball = {"set": f"‖q − q_r‖ ≤ {e_max:g} rad, ‖q̇‖ ≤ {v_max:g} rad/s, q in the joint-limit box, "
                   f"|F_i| ≤ F̄ = {list(refs.wrench_max)}", **refs.as_dict(), "d_max": d_max}
    count = max(int(options.get("samples", 10_000)), 1000)
    if controller == "adm_pd":
        offset = consts["beta3"].value / g.kp
        conds.append(Condition("pd_gravity_offset", "the admittance paper, eq. (6) (no gravity term) with (23)",
                               r"\sup_q \|K_p^{-1} G(q)\| = \beta_3 / k_p \le e_{\max}", offset <= e_max,
                               e_max - offset, {"offset_rad": offset, "e_max": e_max,
                                                "margin_units": "rad (e_max minus the static offset)"},
                               required=False))
    if controller in JOINT_OMEGA:
        gravity = controller == "adm_sliding"
        kbar = adm.uncertainty_bound(consts, refs, gravity, d_max)
        kbar_g = adm.uncertainty_bound(consts, refs, gravity, d_max, guaranteed=True)
        say(f"sampling {count} states of the tracking ball")
        states = adm.sample_ball(robot, refs, spec.joint_map, lam, count, seed)
        values = adm.sampled_uncertainty(robot, states, gravity) + (0.0 if gravity else d_max)
        conds.append(_theorem2(g, kbar, kbar_g, consts, refs) if gravity else _theorem1(g, kbar, kbar_g, refs))
        conds.append(_sampled("kbar_sampled", "k̄ of Theorem 2 (34) on sampled states" if gravity
                              else "k̄ of Theorem 1 (28) on sampled states", values, kbar, states))
    if controller == "adm_twisting":
        conds += _theorem3(g, consts, refs, J, d_max)
    return consts, conds, ball


def _theorem1(g, kbar: float, kbar_g: float, refs) -> Condition:
    mu = kbar / g.ks if g.ks > 0 else math.inf
    return Condition(
        "theorem1_28", "the admittance paper, Theorem 1, eq. (28) with (20), (21), (32)",
        r"\lambda_m(K_s) > \bar k,\ \bar k = \beta_1 \|\ddot q_s\| + \beta_2 v_{\max} \|\dot q_s\| + \bar d",
        g.ks > kbar, g.ks - kbar,
        {"kbar": kbar, "kbar_guaranteed_beta1": kbar_g, "ks": g.ks, "smallest_ks": kbar,
         "ultimate_bound_Omega": mu, "ultimate_bound_error": mu / g.lam if g.lam else None,
         "margin_units": "N·m·s/rad against N·m (SI numbers; (28) compares a gain with a torque)",
         "gap": ("(32) gives only ‖Ω‖ → ball of radius k̄/λ_m(K_s) (units rad/s), not asymptotic stability; "
                 "k̄ grows with ‖q̇‖ and Λ‖q − q_r‖, so (28) holds only on the ball; inside the ball V̇ may be "
                 "positive and Θ̃ can drift (no projection in (29))")})


def _theorem2(g, kbar: float, kbar_g: float, consts: dict, refs) -> Condition:
    b1, b2, b3 = (consts[n].value for n in ("beta1", "beta2", "beta3"))
    slope = b1 * refs.lam + b2 * refs.dq_s  # dk̄/dv_max
    v_crit = (g.km - b1 * (refs.ddq_r + refs.lam * refs.dq_r) - b3) / slope if slope > 0 else math.inf
    return Condition(
        "theorem2_34", "the admittance paper, Theorem 2, eq. (34) with (20)-(23), (36)",
        r"K_s > 0,\ \lambda_m(K_m) \ge \bar k,\ \bar k = \beta_1 \|\ddot q_s\| + \beta_2 v_{\max}\|\dot q_s\| + \beta_3",
        g.ks > 0 and g.km >= kbar, min(g.ks, g.km - kbar),
        {"kbar": kbar, "kbar_guaranteed_beta1_beta3": kbar_g, "km": g.km, "smallest_km": kbar,
         "v_max_for_table_km": v_crit,
         "margin_units": "N·m (K_m − k̄; K_s > 0 checked too)",
         "gap": ("'globally asymptotically stable' does not follow: k̄ grows linearly with ‖q̇‖ (β2‖q̇‖‖q̇_s‖ and "
                 "Λq̇ in q̈_s), so a fixed K_m satisfies (34) only for ‖q̇‖ ≤ v_max_for_table_km; Ωᵀsgn(Ω) = ‖Ω‖₁ "
                 "(not ‖Ω‖) ≥ ‖Ω‖₂ keeps (36); LaSalle needs an autonomous system, q_r(t) is not (Barbalat instead)")})


def _theorem3(g, consts: dict, refs, J: np.ndarray, d_max: float) -> list[Condition]:
    sigma = float(np.linalg.svd(J, compute_uv=False).min())
    kbar = adm.uncertainty_bound(consts, refs, True, d_max) / sigma
    p_holds = g.k2 > -g.k1 ** 2 / 8.0
    exact, lam_q3, details = thm.q3_condition(g.k1, g.k2, kbar)
    k2_paper = thm.k2_min_paper(g.k1, kbar, g.p)
    paper = g.k1 > kbar and k2_paper is not None and g.k2 > k2_paper
    common = {"kbar_x": kbar, "sigma_min_Jhat": sigma, "k1": g.k1, "k2": g.k2,
              "kbar_x_how": "k̄ of Theorem 2 on the joint ball divided by σ_min(Ĵ) (Y_xΘ_x = Ĵ⁺ᵀ Y_sΘ)"}
    return [
        Condition("theorem3_P_55", "the admittance paper, Theorem 3, P of (55) (V = ζᵀPζ)",
                  r"P = \tfrac12\begin{bmatrix}4k_2 + k_1^2 & -k_1\\ -k_1 & 2\end{bmatrix} \succ 0 \iff k_2 > -k_1^2/8",
                  p_holds, g.k2 + g.k1 ** 2 / 8.0, common | {"margin_units": "k2 + k1²/8"}),
        Condition("theorem3_Q3_exact", "the admittance paper, Theorem 3, Q3 of (58) > 0 (exact, sympy)",
                  r"Q_3 \succ 0 \iff k_1 > 2\bar k_x,\ k_2 > \frac{k_1 \bar k_x (5k_1 + 4\bar k_x)}{2(k_1 - 2\bar k_x)}",
                  exact, lam_q3, common | details | {
                      "gap": ("(56) drops a factor |Ω|^{-1/2} on the perturbation: Q3 covers |Y_xΘ_x| ≤ k̄_x|Ω|^{1/2}, "
                              "not a bounded Y_xΘ_x; with a bounded one V̇ > 0 near Ω = 0; the scalar P, ζ are "
                              "applied to a vector Ω_x (‖ζ‖² ≠ ‖Ω‖ + ‖ξ‖²)"),
                      "bounded_perturbation_vdot_at_Omega_1e-6": thm.bounded_perturbation_vdot(g.k1, g.k2, kbar, 1e-6)}),
        Condition("theorem3_54_paper", "the admittance paper, Theorem 3, eq. (54) as printed",
                  r"k_1 > \bar k_x,\ k_2 > \sqrt{\tfrac{2}{k_1 - \bar k_x}}\,\frac{(k_1 - \bar k_x)(1+p)}{1-p}",
                  paper, g.k1 - kbar if k2_paper is None else min(g.k1 - kbar, g.k2 - k2_paper),
                  common | {"p": g.p, "k2_min_eq54": k2_paper, "holds_but_Q3_not_positive": bool(paper and not exact),
                            "note": "not sufficient for Q3 ≻ 0 (counterexamples: symosc.gains.admittance_theorems)",
                            "margin_units": "min(k1 − k̄_x, k2 − k2_min)"}, required=False)]
