"""Conditions of the ``tpfl`` law (Basso & Pettersen): linearizability and the error loops.

The rank quantities come from :mod:`symosc.gains.basso_samples` (numpy on Pinocchio, M with
the hydrodynamic added mass as the controller uses it; Algorithm 1's rank decision as the
controller makes it). With m̌_i the controllable dimensions of task i at a state and
m = Σ m_i, m̌ = Σ m̌_i, n = nv:

* ``compatible_start`` (informative): Basso Theorem 1, eqs. (68)-(69), at the start state:
  rank(N_i J_iᵀ) = m_i for every task (all tasks compatible, no kinematic singularity,
  eq. 67). ``tpfl`` runs Algorithm 1, which removes the dependent rows, so it does not need
  this; a task list with m > n (aiauv: 6 + 3 + 8 = 17 > 14) cannot satisfy it.
* ``input_to_state_full`` (informative): Theorem 2, m = n together with (69).
* ``controllable_start`` (required): every task keeps m̌_i ≥ 1 dimension at the start state
  (Sec. 4.4: the m̌_j ≥ 1 controllable dimensions of an incompatible task stay input-output
  linearizable, Corollary 1; a task with m̌_i = 0 is not controlled at all).
* ``input_to_state_start`` (required): Corollary 2, m̌ = n at the start state. The paper's
  stability argument for the law (Sec. 5, Remark 3: "thereby ensuring that m̌ = n") rests
  on it; with m̌ < n the n − m̌ remaining directions form zero dynamics that symosc does not
  analyse (Remark 1), so nothing is guaranteed.
* ``rank_sampled``, ``input_to_state_sampled`` (informative): over the sampled states (the
  start state included), how many lose a controllable dimension of some task — m̌_i below
  the task's generic value, its most frequent one over the sample (eq. 85; E_i changes
  there, and Corollaries 1-2 hold in a neighbourhood where the E_i are constant, Remark 3)
  — and how many have m̌ < n.
* ``gains_positive``: K_p,i, K_d,i ≻ 0 (diagonal, Basso eqs. 77, 99), which makes
  ``error_dynamics_stable``: each row of ÿ̌_i + K_d,i ẏ̌_i + K_p,i y̌_i = 0 (eq. 100) Hurwitz
  (largest real part of s² + k_d s + k_p reported).
* ``discrete_<task>``: eq. (100) with μ̌ computed at t_k and held over T: each row is the
  double integrator ÿ = μ of eq. (72) under a held PD, the λ = 1 mode of Vuong Lemma 1
  (:mod:`symosc.gains.discrete`, exact ZOH); ρ < 1 required, with one sample of delay
  reported beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from symosc.errors import InputError
from symosc.gains import discrete as dsc
from symosc.gains.basso_samples import TaskRanks, sample_configurations, task_ranks
from symosc.gains.conditions import Condition
from symosc.gains.constants import Constant
from symosc.gains.verify import VerificationResult
from symosc.robot import RobotModel

#: Default number of sampled states beyond the start state (``[verify] samples``).
SAMPLES = 1000
THEOREMS = "Basso & Pettersen"


@dataclass(frozen=True)
class TpflGains:
    """Per task the diagonal K_p,i (1/s²) and K_d,i (1/s) of Basso eqs. (77), (99).

    Attributes:
        Kp, Kd: per task a tuple of m_i values.
        names: the task names.
        source: where the values come from.
    """

    Kp: tuple[tuple[float, ...], ...]
    Kd: tuple[tuple[float, ...], ...]
    names: tuple[str, ...]
    source: str

    def as_dict(self) -> dict:
        out = {"source": self.source}
        for i, name in enumerate(self.names):
            out[f"Kp{i + 1}"], out[f"Kd{i + 1}"] = list(self.Kp[i]), list(self.Kd[i])
        return out


def tpfl_gains(robot: RobotModel, overrides: dict | None = None, where: str = "gains") -> TpflGains:
    """The tasks' kp, kd (robot.toml) with ``[gains]`` overrides ``Kp<i>``, ``Kd<i>`` (a number
    or a list of m_i numbers; the names of the generated inputs).

    Raises:
        InputError: an unknown key or a value that is not finite numbers of the right length.
    """
    tasks = robot.tasks
    Kp, Kd = [list(t.kp) for t in tasks], [list(t.kd) for t in tasks]
    allowed = [f"{k}{i}" for i in range(1, len(tasks) + 1) for k in ("Kp", "Kd")]
    for key, value in (overrides or {}).items():
        if key not in allowed:
            raise InputError(f"{where}: unknown gain '{key}' for tpfl (allowed: {', '.join(allowed)})")
        i = int(key[2:]) - 1
        values = value if isinstance(value, list) else [value] * tasks[i].dim
        if len(values) != tasks[i].dim or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in values):
            raise InputError(f"{where}: field {key}: expected a finite number or {tasks[i].dim} of them, "
                             f"got {value!r}")
        (Kp if key.startswith("Kp") else Kd)[i] = [float(v) for v in values]
    source = "robot tasks kp, kd" + (f"; overridden by {where}: {', '.join(sorted(overrides))}" if overrides else "")
    return TpflGains(tuple(map(tuple, Kp)), tuple(map(tuple, Kd)), tuple(t.name for t in tasks), source)


def _task_table(robot: RobotModel, ranks: TaskRanks, index: int) -> list[dict]:
    """Per task at state ``index``: m_i, m̌_i, σ(Ň_i J_iᵀ), |R_kk|, threshold, kept rows."""
    out = []
    for i, task in enumerate(robot.tasks):
        kept, R = ranks.kept[i][index], ranks.R_abs[i][index]
        threshold = float(ranks.threshold[i][index])
        r = int(kept.sum())
        out.append({"task": task.name, "m": task.dim, "m_check": r, "kept_rows": np.flatnonzero(kept).tolist(),
                    "sigma": ranks.sigma[i][index].tolist(), "R_abs": R.tolist(), "threshold": threshold,
                    "kept_over_threshold": float(R[r - 1] / threshold) if r else None,
                    "dropped_over_threshold": float(R[r] / threshold) if r < task.dim else None})
    return out


def start_conditions(robot: RobotModel, ranks: TaskRanks) -> list[Condition]:
    """Theorems 1-2 and Corollaries 1-2 at the start state (row 0 of ``ranks``)."""
    n, dims = robot.nv, [t.dim for t in robot.tasks]
    table = _task_table(robot, ranks, 0)
    m_check = [row["m_check"] for row in table]
    at = {"state": "start (q_rest)", "q": ranks.q[0].tolist(), "tasks": table, "m": sum(dims), "m_check": sum(m_check),
          "n": n, "rank_rule": "Algorithm 1 step 2 as the tpfl controller: |R_kk| of the pivoted QR of Ň_i J_iᵀ "
                               "above RANK_TOLERANCE · max row norm of J_i (symosc.controllers.tpfl_form)"}
    short = [f"'{row['task']}' {row['m_check']}/{row['m']}" for row in table if row["m_check"] < row["m"]]
    empty = [row["task"] for row in table if row["m_check"] == 0]
    compatible = not short
    return [
        Condition("compatible_start", f"{THEOREMS} Theorem 1, eqs. (68)-(69), at the start state",
                  r"\mathrm{rank}(N_i J_i^T) = m_i,\ i = 1, \dots, k", compatible,
                  float(min(c - m for c, m in zip(m_check, dims))),
                  at | {"incompatible_tasks": short, "margin_units": "min_i (m̌_i − m_i), dimensions",
                        "note": "tpfl applies Algorithm 1 (Corollaries 1-2) and does not need this"}, False),
        Condition("input_to_state_full", f"{THEOREMS} Theorem 2 (m = n with eq. (69))",
                  r"m = \sum_i m_i = n \text{ and } \mathrm{rank}(N_i J_i^T) = m_i", compatible and sum(dims) == n,
                  -float(abs(sum(dims) - n) + sum(dims) - sum(m_check)),
                  {"m": sum(dims), "n": n, "margin_units": "−(|m − n| + Σ_i (m_i − m̌_i)), dimensions"}, False),
        Condition("controllable_start", f"{THEOREMS} Sec. 4.4 and Corollary 1 (eqs. 85-87), at the start state",
                  r"\check m_i = \mathrm{rank}(\check N_i J_i^T) \ge 1,\ i = 1, \dots, k", not empty,
                  float(min(m_check) - 1),
                  at | {"tasks_without_controllable_dimension": empty, "margin_units": "min_i m̌_i − 1, dimensions"}
                  | ({"reason": f"task(s) {', '.join(repr(e) for e in empty)} keep no controllable dimension at "
                                f"the start state: rank(Ň_i J_iᵀ) = 0 (incompatible with the higher-priority tasks)"}
                     if empty else {})),
        Condition("input_to_state_start", f"{THEOREMS} Corollary 2 and Remark 3, at the start state",
                  r"\check m = \sum_i \check m_i = n", sum(m_check) == n, float(sum(m_check) - n),
                  {"m_check": sum(m_check), "n": n, "m_check_per_task": {row["task"]: row["m_check"] for row in table},
                   "uncontrolled_dimensions": n - sum(m_check), "margin_units": "m̌ − n, dimensions",
                   "note": "m̌ < n leaves zero dynamics of dimension n − m̌ (Remark 1), not analysed"}
                  | ({"reason": f"m̌ = {sum(m_check)} < n = {n} at the start state ("
                                + ", ".join(f"'{row['task']}' {row['m_check']}" for row in table)
                                + f"): {n - sum(m_check)} direction(s) without a task"} if sum(m_check) != n else {})),
    ]


def generic_ranks(rank: np.ndarray) -> np.ndarray:
    """Per task its most frequent m̌_i over the states (the smallest on a tie): the rank the
    task has away from the special configurations where it loses a dimension."""
    out = []
    for column in rank.T:
        values, counts = np.unique(column, return_counts=True)
        out.append(int(values[np.argmax(counts)]))
    return np.array(out)


def sampled_conditions(robot: RobotModel, ranks: TaskRanks) -> tuple[list[Condition], dict]:
    """Over the sampled states: states losing a dimension (m̌_i below its generic value) and
    m̌ < n; the smallest singular values as constants."""
    rank = ranks.rank
    generic = generic_ranks(rank)
    lost = rank < generic
    per_task, constants = [], {}
    for i, task in enumerate(robot.tasks):
        values, counts = np.unique(rank[:, i], return_counts=True)
        smallest = ranks.sigma[i][:, -1]
        kept_sigma = np.array([s[r - 1] if r else 0.0 for s, r in zip(ranks.sigma[i], rank[:, i])])
        at, at_kept = int(np.argmin(smallest)), int(np.argmin(kept_sigma))
        lost_at = np.flatnonzero(lost[:, i])
        per_task.append({"task": task.name, "m": task.dim, "m_check_at_start": int(rank[0, i]),
                         "m_check_generic": int(generic[i]),
                         "m_check_counts": {int(v): int(c) for v, c in zip(values, counts)},
                         "states_below_m": int(np.sum(rank[:, i] < task.dim)),
                         "states_losing_a_dimension": int(lost_at.size), "first_losing_states": lost_at[:5].tolist(),
                         "sigma_min": float(smallest[at]), "sigma_min_state": at,
                         "smallest_kept_sigma": float(kept_sigma[at_kept]), "smallest_kept_sigma_state": at_kept})
        how = "numpy SVD of Ň_i J_iᵀ (Algorithm 1 projectors, M with added mass) at every sampled state"
        constants[f"sigma_min_{task.name}"] = Constant(
            f"sigma_min_{task.name}", rf"\min_q \sigma_{{\min}}(\check N_{i + 1} J_{i + 1}^T)", float(smallest[at]),
            float(smallest[at]), tuple(ranks.q[at].tolist()), how, ranks.sets, len(ranks.q))
        constants[f"sigma_kept_min_{task.name}"] = Constant(
            f"sigma_kept_min_{task.name}", rf"\min_q \sigma_{{\check m_{i + 1}}}(\check N_{i + 1} J_{i + 1}^T)",
            float(kept_sigma[at_kept]), float(kept_sigma[at_kept]), tuple(ranks.q[at_kept].tolist()),
            how + " (smallest singular value among the kept dimensions)", ranks.sets, len(ranks.q))
    losing = int(np.sum(lost.any(axis=1)))
    deficient = rank.sum(axis=1) < robot.nv
    source = f"{THEOREMS} eq. (85) and Corollaries 1-2 (E_i constant, Remark 3), over the sampled states"
    return [
        Condition("rank_sampled", source,
                  r"\check m_i(x) = \check m_i^{\text{generic}}\ \forall i \text{ at every sampled } x", losing == 0,
                  float(-losing),
                  {"set": ranks.sets, "states": len(rank), "states_losing_a_dimension": losing,
                   "start_state_loses": bool(lost[0].any()), "per_task": per_task,
                   "generic": "per task its most frequent m̌_i over the sampled states",
                   "margin_units": "−(states where some task has fewer controllable dimensions than generically)"},
                  False),
        Condition("input_to_state_sampled", f"{THEOREMS} Corollary 2, over the sampled states",
                  r"\check m(x) = n \text{ at every sampled } x", not deficient.any(), float(-int(deficient.sum())),
                  {"set": ranks.sets, "states": len(rank), "states_below_n": int(deficient.sum()),
                   "first_states_below_n": np.flatnonzero(deficient)[:5].tolist(),
                   "margin_units": "−(states with m̌ < n)"}, False),
    ], constants


def _radius(kp: tuple[float, ...], kd: tuple[float, ...], T: float, delay: bool, scale: float = 1.0) -> float:
    """Worst ρ over a task's rows of the held PD on ÿ = μ (λ = 1) at gains (s² k_p, s k_d)."""
    return max(dsc.pd_radius((1.0,), scale * scale * p, scale * d, T, delay) for p, d in zip(kp, kd))


def gain_conditions(g: TpflGains, T: float) -> list[Condition]:
    """K ≻ 0, eq. (100) Hurwitz, and the held-PD loops of eq. (100) at period T."""
    flat = [v for row in g.Kp + g.Kd for v in row]
    roots = [np.roots([1.0, d, p]) for kp, kd in zip(g.Kp, g.Kd) for p, d in zip(kp, kd)]
    abscissa = max(float(np.max(r.real)) for r in roots)
    out = [Condition("gains_positive", f"{THEOREMS} eqs. (77), (99): K_p,i, K_d,i diagonal positive",
                     r"K_{p,i} \succ 0,\ K_{d,i} \succ 0\ \forall i", min(flat) > 0, min(flat),
                     {"gains": g.as_dict(), "margin_units": "smallest gain (1/s² or 1/s)"}),
           Condition("error_dynamics_stable", f"{THEOREMS} eq. (100)",
                     r"\max \mathrm{Re}\, s:\ s^2 + k_{d} s + k_{p} = 0 \text{ for every row } < 0", abscissa < 0,
                     -abscissa, {"max_real_part": abscissa,
                                 "slowest_time_constant_s": -1.0 / abscissa if abscissa < 0 else None,
                                 "margin_units": "−max Re s (1/s)"})]
    for i, name in enumerate(g.names):
        kp, kd = g.Kp[i], g.Kd[i]
        for delay in (False, True):
            rho = _radius(kp, kd, T, delay)
            s_max = dsc.first_unstable(lambda s: _radius(kp, kd, T, delay, s), 8.0 / (T * max(max(kd), 1e-12)))
            out.append(Condition(
                f"discrete_{name}" + ("_delay" if delay else ""),
                f"{THEOREMS} eq. (100) with μ̌ held over T" + (", one sample late" if delay else "")
                + ", as Vuong Lemma 1 (λ = 1)",
                r"\rho\big(\Phi(1, k_{p}, k_{d}, T" + (", d=1" if delay else "") + r")\big) < 1 \text{ for every row}",
                bool(rho < 1.0), s_max - 1.0,
                {"task": name, "T": T, "delay_steps": int(delay), "spectral_radius": rho,
                 "bandwidth_scale_max": s_max,
                 "margin_units": "s_max − 1: gains (s² K_p, s K_d) stay stable for s < s_max"}, not delay))
    return out


@dataclass(frozen=True, eq=False)
class BassoVerificationResult(VerificationResult):
    """:class:`~symosc.gains.verify.VerificationResult` of ``tpfl`` (``gains`` a :class:`TpflGains`)."""

    def summary(self) -> str:
        """Controllable dimensions at the start, one line per condition and a verdict."""
        start = self.condition("input_to_state_start").details["m_check_per_task"]
        lines = [f"{self.robot} / {self.controller}: dt={self.dt:g} s, m̌_i at the start: "
                 + ", ".join(f"{k} {v}" for k, v in start.items())]
        for c in self.conditions:
            flag = "holds" if c.holds else "FAILS"
            lines.append(f"  {flag:5}  {c.id:28} margin {c.margin:+.4g}{'' if c.required else '  (informative)'}")
            if c.required and not c.holds and "reason" in c.details:
                lines.append(f"         {c.details['reason']}")
        failing = [c.id for c in self.conditions if c.required and not c.holds]
        lines.append("all required conditions hold" if self.all_hold
                     else f"some required condition FAILS: {', '.join(failing)}")
        return "\n".join(lines)


def verify_tpfl(robot: RobotModel, gains: TpflGains | dict | None = None, dt: float = 0.01, seed: int = 0,
                samples: int = SAMPLES, where: str = "gains", ranks: TaskRanks | None = None,
                say: Callable[[str], None] = lambda message: None) -> BassoVerificationResult:
    """The ``tpfl`` conditions (module docstring) of ``robot``'s tasks.

    Args:
        robot: the plant and its tasks in priority order.
        gains: a :class:`TpflGains`, ``[gains]`` overrides ``Kp<i>``, ``Kd<i>``, or None.
        dt: control period T (s).
        seed, samples: the sampled states beyond the start state.
        where: the config file, for error messages.
        ranks: precomputed :class:`TaskRanks` (row 0 the start state) instead of sampling.
        say: progress callback.

    Raises:
        InputError: bad gain fields, euler tasks, unsupported joints.
    """
    if not isinstance(gains, TpflGains):
        gains = tpfl_gains(robot, gains, where)
    if ranks is None:
        qs, text = sample_configurations(robot, samples, seed)
        say(f"Algorithm 1 rank analysis at {len(qs)} states of {robot.name} (numpy on Pinocchio)")
        ranks = task_ranks(robot, qs, text)
    conditions = gain_conditions(gains, dt) + start_conditions(robot, ranks)
    sampled, constants = sampled_conditions(robot, ranks)
    conditions += sampled
    section = {"dt": dt, "w_max": dsc.w_max_bisect((1.0,), dt), "w_max_delay": dsc.w_max_bisect((1.0,), dt, True),
               "w_max_note": "the linearised rows ÿ = μ (Basso eq. 72) are Vuong's λ = 1 mode",
               "tasks": [{"task": name, **{k: next(c for c in conditions if c.id == f"discrete_{name}").details[k]
                                           for k in ("spectral_radius", "bandwidth_scale_max")}}
                         for name in gains.names],
               "set": ranks.sets}
    label = "nominal: M of the controller (CRBA + hydrodynamic added mass, Basso eq. 89b)"
    return BassoVerificationResult(robot.name, "tpfl", gains, dt, label, constants, tuple(conditions), section)
