"""``verify``: the gain conditions of a controller on a robot (``symosc verify``).

One public entry, :func:`verify`, returning a frozen :class:`VerificationResult` whose
:meth:`~VerificationResult.to_json` follows contract 5 of DESIGN.md. Conditions:

* all controllers: gains positive; Â ≻ 0 so that Ω = A⁻¹Â has positive eigenvalues
  (Vuong Sec. II.A after eq. (14));
* ``osc``, ``ct_task``: discrete-time limit of the task-space loop (modes of
  Ω_x = Λ⁻¹Λ̂, Vuong Lemma 1, eqs. (17), (19)-(21)); ``ct_joint``: of the joint loop
  (Ω_q = A⁻¹Â, eqs. (16), (18));
* ``osf``, ``hpdplus``, ``hpdplus_eff``, ``pdmt`` (Wu, Ott, Dietrich): :mod:`symosc.gains.wu`;
* ``tpfl`` (Basso & Pettersen, linearizability of the task list): :mod:`symosc.gains.basso`;
* ``mrosc``: discrete limits of the outer task loop (ideal inner loop: λ = 1, at
  ``outer_dt``) and of the inner PI velocity loop (modes of Ω_q, at ``inner_dt``); P > 0
  (eq. (39)); Q > 0 as printed (eq. (41)), in the corrected block-norm form, in the exact
  Schur form, and on the sampled states.

Conditions with ``required = False`` (one-step delay, the printed eq. (41), the
conservative corrected form, the sampling check) are reported but do not decide
``all_hold``: the exact Schur form is necessary and sufficient for ``Q_s ≻ 0`` on the set.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from symosc.errors import InputError
from symosc.gains import discrete as dsc
from symosc.gains.conditions import Condition, condition_dict, lyapunov_conditions
from symosc.gains.config import ADM_CONTROLLERS, Gains, default_gains, with_overrides
from symosc.gains.constants import Constant, robot_constants
from symosc.gains.sampling import Evaluator, model_robot, sample_states, with_model
from symosc.controllers.wu import LAWS as WU_LAWS
from symosc.robot import RobotModel

#: Vuong eq. (24): "the upper limit of the control gains is w < 200".
PAPER_W_LIMIT = 200.0


@dataclass(frozen=True, eq=False)
class VerificationResult:
    """Outcome of :func:`verify`.

    Attributes:
        robot, controller: names.
        gains: the verified gains.
        dt: control period (s) of the discrete conditions.
        model_label: which Â (controller model) was used.
        constants: robot constants (:class:`~symosc.gains.constants.Constant`).
        conditions: the conditions, in report order.
        discrete: contract-5 ``discrete`` section.
        plots: arrays for the HTML report (not serialised).
    """

    robot: str
    controller: str
    gains: Gains
    dt: float
    model_label: str
    constants: Mapping[str, Constant]
    conditions: tuple[Condition, ...]
    discrete: dict
    plots: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def all_hold(self) -> bool:
        """All required conditions hold."""
        return all(c.holds for c in self.conditions if c.required)

    def condition(self, id_: str) -> Condition:
        return next(c for c in self.conditions if c.id == id_)

    def to_json(self) -> dict:
        """Contract 5 dictionary (plus robot, controller, gains, model)."""
        return {"robot": self.robot, "controller": self.controller, "all_hold": self.all_hold,
                "gains": self.gains.as_dict(), "dt": self.dt, "model": self.model_label,
                "constants": {k: _jsonable(c.as_dict()) for k, c in self.constants.items()},
                "conditions": [condition_dict(c, _jsonable) for c in self.conditions], "discrete": _jsonable(self.discrete)}

    def summary(self) -> str:
        """One line per condition and a verdict."""
        lines = [f"{self.robot} / {self.controller}: kp={self.gains.kp:g} kv={self.gains.kv:g}"
                 + (f" k={self.gains.k:g} alpha={self.gains.alpha:g}" if self.gains.k is not None else "")
                 + f", dt={self.dt:g} s, Â: {self.model_label}"]
        for c in self.conditions:
            flag = "holds" if c.holds else "FAILS"
            lines.append(f"  {flag:5}  {c.id:28} margin {c.margin:+.4g}{'' if c.required else '  (informative)'}")
        lines.append("all required conditions hold" if self.all_hold else "some required condition FAILS")
        return "\n".join(lines)


def _finite(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return _finite(float(value))
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    return value


def _pd_condition(id_: str, space: str, lams: tuple[float, float], kp: float, kv: float, T: float,
                  delay: bool, source: str, required: bool) -> Condition:
    """Discrete PD loop of Vuong Lemma 1 for gains (kp, kv) over the modes λ ∈ lams."""
    rho = dsc.pd_radius(lams, kp, kv, T, delay)
    w_max = dsc.w_max_bisect(lams, T, delay)
    s_max = dsc.first_unstable(lambda s: dsc.pd_radius(lams, s * s * kp, s * kv, T, delay), 8.0 / (T * lams[0] * kv))
    omega = r"\Lambda^{-1}\hat\Lambda" if space == "task" else r"A^{-1}\hat A"
    latex = (rf"\rho\big(\Phi(\lambda_i, k_p, k_v, T{', d=1' if delay else ''})\big) < 1\ \ "
             rf"\forall \lambda_i \in \sigma({omega});\ "
             + (r"\text{eq. (24): } w T\lambda_{\max} < 0.4262 \text{ (root of } \lambda x^3-8\lambda x^2+(16\lambda+6)x-8)"
                if delay else r"\text{closed form: } k_v < \tfrac{2}{\lambda_{\max} T},\ k_p < \tfrac{2 k_v}{T}"
                r"\ \Leftrightarrow\ w T \lambda_{\max} < 1,\ wT < 4 \text{ for eq. (24)}"))
    details = {"space": space, "T": T, "delay_steps": int(delay), "lambda_range": list(lams),
               "spectral_radius": rho, "w": math.sqrt(kp), "w_max": w_max,
               "largest_gains_eq24": {"w": w_max, "kp": w_max**2, "kv": 2 * w_max},
               "bandwidth_scale_max": s_max,
               "margin_units": "s_max - 1: gains (s² k_p, s k_v) stay stable for s < s_max"}
    if not delay:
        details["largest_gains"] = {"kv_max": 2.0 / (lams[1] * T), "kp_max_for_kv": 2.0 * kv / T}
    return Condition(id_, source, latex, rho < 1.0, s_max - 1.0, details, required)


def _pi_condition(id_: str, lams: tuple[float, float], k: float, alpha: float, T: float, delay: bool,
                  required: bool) -> Condition:
    """Inner PI velocity loop (Vuong eqs. (28)-(29), (34)) at period T."""
    rho = max(dsc.spectral_radius(dsc.pi_velocity_matrix(lam, k, alpha * k, T, delay)) for lam in lams)
    k_max = dsc.pi_k_max(lams, alpha, T, delay)
    latex = (r"\rho\big(\Phi_{PI}(\lambda_i, k, \alpha k, T_{in}" + (", d=1" if delay else "") +
             r")\big) < 1\ \forall\lambda_i\in\sigma(A^{-1}\hat A)"
             + ("" if delay else r";\ \text{closed form: } k < \tfrac{4}{\lambda_{\max} T_{in}(2-\alpha T_{in})},\ \alpha T_{in} < 1"))
    details = {"T_inner": T, "delay_steps": int(delay), "lambda_range": list(lams), "spectral_radius": rho,
               "k": k, "k_max": k_max, "margin_units": "k_max/k - 1 (K_I = αK scaled with K)"}
    return Condition(id_, "Vuong eqs. (28)-(29), (34) (inner loop), discrete as Lemma 1", latex, rho < 1.0,
                     k_max / k - 1.0 if k > 0 else -1.0, details, required)


def _limits_from_samples(samples, label: str, dt: float) -> tuple[dsc.DiscreteLimits, dict]:
    """Discrete limits and Lemma 1 checks from the samples' Ω eigenvalues (:attr:`Samples.omega`)."""
    eig_q, eig_x = samples.omega
    limits = dsc.discrete_limits(label, dt, eig_q, eig_x)
    square = samples.J.shape[-2] == samples.J.shape[-1]
    tol = 1e-9 * np.max(np.abs(eig_q), axis=-1, keepdims=True)
    lemma = {"square_jacobian": square,
             "interlacing_violations": int(np.sum((eig_x < eig_q[..., :1] - tol) | (eig_x > eig_q[..., -1:] + tol)))}
    if square:
        lemma["max_eigenvalue_difference"] = float(np.max(np.abs(eig_q - eig_x)))
    lemma["max_lambda_max_difference"] = float(np.max(eig_q[..., -1] - eig_x[..., -1]))
    return limits, lemma


def verify(robot: RobotModel, controller: str, gains: Gains | dict | None = None, dt: float | None = None,
           model: RobotModel | None = None, mass_error: float | None = None, seed: int = 0,
           samples: int = 10_000, evaluator: Evaluator | None = None, model_evaluator: Evaluator | None = None,
           optimise: bool = True, sensitivity: bool = True, options: dict | None = None,
           progress: Callable[[str], None] | None = None) -> VerificationResult:
    """Verify the gain conditions of ``controller`` on ``robot``.

    Args:
        robot: the plant (A, J).
        controller: ``osc``, ``ct_task``, ``ct_joint``, ``mrosc``, an ``adm_*`` law, a Wu law
            (:mod:`symosc.gains.wu`) or ``tpfl`` (:mod:`symosc.gains.basso`; ``gains`` its
            ``Kp<i>``, ``Kd<i>`` overrides, ``samples`` the states beyond q_rest).
        gains: a :class:`Gains`, a dict of overrides (``kp, kv, k, alpha, inner_dt,
            outer_dt``), or None for the defaults (:func:`~symosc.gains.config.default_gains`).
        dt: control period T (s); default ``robot.control_dt``. For mrosc the inner period
            (default ``inner_dt`` = dt, ``outer_dt`` = 4 dt).
        model: robot giving the controller's model Â (default Â = A).
        mass_error, seed: instead of ``model``, random per-link factors in [1 ± mass_error].
        samples: states of the joint-limit box (≥ 10⁴ for the constants).
        evaluator, model_evaluator: ``q ↦ (M, J)`` for A and Â (default Pinocchio).
        optimise: refine sampled sup/inf by local optimisation.
        sensitivity: add the ±20 % model-error cases to ``discrete``.
        options: ``[verify]`` fields of the admittance laws (wrench_max, e_max, v_max, d_max).
        progress: callback for progress messages.

    Returns:
        The :class:`VerificationResult`.

    Raises:
        InputError: unknown controller, bad gains or period.
    """
    say = progress or (lambda message: None)
    dt = _period(robot, dt)
    if controller in WU_LAWS:
        return _verify_wu(robot, controller, gains, dt, model or mass_error, seed, samples, "gains", say)
    if controller == "tpfl":
        return _verify_tpfl(robot, gains, dt, model or mass_error, seed, samples, "gains", say)
    base = default_gains(robot, controller, dt)
    if isinstance(gains, Gains):
        base = gains
    elif gains:
        base = with_overrides(base, dict(gains), "gains")
    g = base
    if controller in ADM_CONTROLLERS:
        return _verify_admittance(robot, controller, g, dt, samples, seed, dict(options or {}), optimise, say)
    model_rob, label = model_robot(robot, model, mass_error, seed)
    say(f"sampling {samples} states of {robot.name}")
    states = sample_states(robot, samples, seed, model=None if model_rob is robot else model_rob,
                           model_label=label, evaluator=evaluator, model_evaluator=model_evaluator)
    say("bounding the robot constants (sampling + local optimisation)")
    constants = robot_constants(robot, states, None if model_rob is robot else model_rob, optimise=optimise,
                                evaluator=evaluator, model_evaluator=model_evaluator)
    lam_q = (constants["omega_q_min"].value, constants["omega_q_max"].value)
    lam_x = (constants["omega_x_min"].value, constants["omega_x_max"].value)
    positive = {"kp": g.kp, "kv": g.kv} | ({"k": g.k, "alpha": g.alpha} if g.k is not None else {})
    conditions = [
        Condition("gains_positive", "Vuong eq. (24); eq. (39) for k, α",
                  r"k_p > 0,\ k_v > 0" + (r",\ k > 0,\ \alpha > 0" if g.k is not None else ""),
                  all(v > 0 for v in positive.values()), min(positive.values()), {"gains": positive}),
        Condition("model_inertia_positive", "Vuong Sec. II.A, after eq. (14) (Â ≻ 0 ⇒ σ(Ω) > 0)",
                  r"\inf_q \lambda_{\min}(\hat A(q)) > 0", constants["lambda_min_Ahat"].value > 0,
                  constants["lambda_min_Ahat"].value,
                  {"lambda_min_Ahat": constants["lambda_min_Ahat"].value, "omega_q_range": list(lam_q),
                   "margin_units": "kg·m² (SI)"}),
    ]
    say("discrete-time limits")
    lemma_source = "Vuong Lemma 1, eqs. (16)-(21), (24)"
    if controller in ("osc", "ct_task"):
        conditions += [_pd_condition("discrete_task", "task", lam_x, g.kp, g.kv, dt, False, lemma_source, True),
                       _pd_condition("discrete_task_delay", "task", lam_x, g.kp, g.kv, dt, True, lemma_source, False)]
    elif controller == "ct_joint":
        conditions += [_pd_condition("discrete_joint", "joint", lam_q, g.kp, g.kv, dt, False, lemma_source, True),
                       _pd_condition("discrete_joint_delay", "joint", lam_q, g.kp, g.kv, dt, True, lemma_source, False)]
    else:
        outer_source = "Vuong eqs. (25)-(27), (30) with an ideal inner loop (ẍ = u_x, λ = 1), as Lemma 1"
        conditions += [
            _pd_condition("discrete_outer", "task", (1.0, 1.0), g.kp, g.kv, g.outer_dt, False, outer_source, True),
            _pd_condition("discrete_outer_delay", "task", (1.0, 1.0), g.kp, g.kv, g.outer_dt, True, outer_source, False),
            _pi_condition("discrete_inner", lam_q, g.k, g.alpha, g.inner_dt, False, True),
            _pi_condition("discrete_inner_delay", lam_q, g.k, g.alpha, g.inner_dt, True, False)]
    plots: dict = {}
    if controller == "mrosc":
        say("Lyapunov conditions (Vuong eqs. (39)-(41)) and Q on the sampled states")
        extra, plots = lyapunov_conditions(g, constants, states)
        conditions += extra
    limits, lemma = _limits_from_samples(states, label, dt)
    discrete = {"dt": dt, **{k: v for k, v in limits.as_dict().items() if k not in ("label", "dt")},
                "model": label, "lemma1": lemma,
                "T_for_paper_w_limit": {"w_limit": PAPER_W_LIMIT,
                                        "no_delay": dsc.period_for_limit(PAPER_W_LIMIT, lam_x[1]),
                                        "delay": dsc.period_for_limit(PAPER_W_LIMIT, lam_x[1], True)},
                "paper_eq18_literal_wT": dsc.first_unstable(
                    lambda w: dsc.spectral_radius(dsc.paper_eq18_matrix(lam_x[1], w, 1.0)), 8.0)}
    if controller == "mrosc":
        found = {c.id: c.details for c in conditions}  # w_max of the outer loop (λ = 1), k_max of the inner
        discrete |= {"outer_dt": g.outer_dt, "w_max_outer": found["discrete_outer"]["w_max"],
                     "w_max_outer_delay": found["discrete_outer_delay"]["w_max"], "inner_dt": g.inner_dt,
                     "k_max_inner": found["discrete_inner"]["k_max"],
                     "k_max_inner_delay": found["discrete_inner_delay"]["k_max"]}
    if sensitivity:
        say("model-error sensitivity of the discrete limits (±20 %)")
        cases = [limits.as_dict() | {"lemma1": lemma}]
        if controller == "mrosc":
            cases[0] |= {"k_max_inner": discrete["k_max_inner"], "k_max_inner_delay": discrete["k_max_inner_delay"]}
        # The cases keep the states and Pinocchio's plant A, J (those of ``states`` unless a
        # custom evaluator gave them); only Â changes.
        plant = states if evaluator is None else sample_states(robot, samples, seed)
        for title, kwargs in (("uniform ×1.2", {"factors": {"*": 1.2}}), ("uniform ×0.8", {"factors": {"*": 0.8}}),
                              (f"random per-link ±20 %, seed {seed}", {"mass_error": 0.2, "seed": seed})):
            perturbed, text = model_robot(robot, **kwargs)
            case_label = f"{title}: {text}"
            case, case_lemma = _limits_from_samples(with_model(plant, perturbed, case_label), case_label, dt)
            cases.append(case.as_dict() | {"lemma1": case_lemma})
            if controller == "mrosc":
                cases[-1] |= {"k_max_inner": dsc.pi_k_max(case.lam_q, g.alpha, g.inner_dt),
                              "k_max_inner_delay": dsc.pi_k_max(case.lam_q, g.alpha, g.inner_dt, True)}
        discrete["cases"] = cases
    return VerificationResult(robot.name, controller, g, dt, label, constants, tuple(conditions), discrete, plots)


def _verify_admittance(robot: RobotModel, controller: str, g: Gains, dt: float, samples: int, seed: int,
                       options: dict, optimise: bool, say: Callable[[str], None]) -> VerificationResult:
    """The admittance paper's conditions (:mod:`symosc.gains.admittance_conditions`), Â = A."""
    from symosc.gains.admittance_conditions import admittance_conditions

    say(f"sampling {samples} states of {robot.name}")
    states = sample_states(robot, samples, seed)
    constants, conditions, section = admittance_conditions(robot, controller, g, dt, states,
                                                           options | {"samples": samples}, seed, optimise, say)
    pd = next(c for c in conditions if c.id == "discrete_pd").details
    discrete = {"dt": dt, "w_max": pd["w_max"], "w_max_delay": next(
        c for c in conditions if c.id == "discrete_pd_delay").details["w_max"], "space": pd["space"],
        "lambda_range": pd["lambda_range"], "model": "nominal (Â = A)", "admittance": section}
    return VerificationResult(robot.name, controller, g, dt, "nominal (Â = A)", constants, tuple(conditions), discrete)


def _period(robot: RobotModel, dt: float | None) -> float:
    """The control period T (s): ``dt`` or ``robot.control_dt``, checked."""
    dt = float(robot.control_dt if dt is None else dt)
    if not (0.0 < dt < 1.0) or not math.isfinite(dt):
        raise InputError(f"--dt: the sampling period must be in (0, 1) s, got {dt}")
    return dt


def _verify_wu(robot: RobotModel, controller: str, gains, dt: float | None, model_error, seed: int, samples: int,
               where: str, say: Callable[[str], None] | None) -> VerificationResult:
    """The Wu laws' conditions (:mod:`symosc.gains.wu`): ``samples`` joint-box states, Â = A."""
    from symosc.gains.wu import verify_wu

    if model_error:
        raise InputError(f"--mass-error: the {controller} conditions use the nominal model only (Â = A)")
    return verify_wu(robot, controller, gains, _period(robot, dt), seed, box=samples, where=where,
                     say=say or (lambda message: None))


def _verify_tpfl(robot: RobotModel, gains, dt: float, model_error, seed: int, samples: int | None, where: str,
                 say: Callable[[str], None] | None) -> VerificationResult:
    """The tpfl conditions (:mod:`symosc.gains.basso`): the start state and ``samples`` states, Â = A."""
    from symosc.gains.basso import SAMPLES, verify_tpfl

    if model_error:
        raise InputError("--mass-error: the tpfl conditions use the nominal model only (Â = A)")
    return verify_tpfl(robot, gains, dt, seed, SAMPLES if samples is None else samples, where,
                       say=say or (lambda message: None))


def run_verify(robot: str | Path, controller: str, config: str | Path | None = None, dt: float | None = None,
               frame: str | None = None, mass_error: float | None = None, seed: int | None = None,
               report: str | Path | None = None, json_path: str | Path | None = None,
               progress: Callable[[str], None] | None = None) -> VerificationResult:
    """``symosc verify``: read the config, load the robot, verify, write JSON and report."""
    from symosc.gains.config import load_configured_robot, read_config

    if report is not None and Path(report).suffix.lower() not in (".md", ".html", ".htm"):
        raise InputError(f"--report {report}: expected a .md or .html file")
    parsed = read_config(config) if config is not None else None
    robot_model = load_configured_robot(robot, parsed, frame)
    options = parsed.options if parsed else {}
    if controller in WU_LAWS:
        result = _verify_wu(robot_model, controller, parsed.gains if parsed else None, dt,
                            mass_error if mass_error is not None else options.get("mass_error"),
                            int(seed if seed is not None else options.get("seed", 0)),
                            int(options.get("samples", 10_000)), str(parsed.path) if parsed else "gains", progress)
    elif controller == "tpfl":
        result = _verify_tpfl(robot_model, parsed.gains if parsed else None, _period(robot_model, dt),
                              mass_error if mass_error is not None else options.get("mass_error"),
                              int(seed if seed is not None else options.get("seed", 0)),
                              int(options["samples"]) if "samples" in options else None,
                              str(parsed.path) if parsed else "gains", progress)
    elif parsed and parsed.gains:
        base = default_gains(robot_model, controller, float(robot_model.control_dt if dt is None else dt))
        gains = with_overrides(base, parsed.gains, str(parsed.path))
    else:
        gains = None
    if controller not in WU_LAWS and controller != "tpfl":
        result = verify(robot_model, controller, gains=gains, dt=dt,
                        mass_error=mass_error if mass_error is not None else options.get("mass_error"),
                        seed=int(seed if seed is not None else options.get("seed", 0)),
                        samples=int(options.get("samples", 10_000)), options=options, progress=progress)
    if json_path is not None:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps(result.to_json(), indent=2) + "\n")
    if report is not None:
        from symosc.report import write_report

        write_report(result, report)
    return result
