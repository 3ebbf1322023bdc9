"""The admittance paper's experiments (Section 4, Figs. 7-12) in MuJoCo.

Robots ``pantilt`` and ``exo4`` (their robot.toml ``[admittance]`` tables: M_a = 1,
B_a = 140, K_a = 4000 per axis, S of eqs. (9)/(11), C and d of (9)/(10); armature of the
Harmonic Drive modules) under the seeded operator of the built-in scenario ``operator``
(:mod:`symosc.sim.operator`), every admittance law, in two cases:

- **best scenario** (Figs. 7, 9): the controller's model is the plant's, no disturbance:
  the operator's wrench drives the F/T sensor only (``on_plant = false``);
- **worst case** (Figs. 8, 10-12): the wrench also loads the robot at the handle, the
  plant has dry and viscous joint friction (:data:`FRICTION`) that no law models, and the
  controller's link masses and inertias are scaled by U[0.7, 1.3] (seeded; ±30 %).

Runs (each in both cases):

1. every law with its default gains (the paper's Tables 1-4,
   :mod:`symosc.controllers.admittance_gains`);
2. **theorem gains** (:func:`theorem_gains`): for adm_adaptive (Theorem 1, eq. (28)),
   adm_sliding (Theorem 2, (34)) and adm_twisting (Theorem 3, exact Q3 (58) ≻ 0) the
   smallest gains ``symosc verify`` reports, times :data:`THEOREM_MARGIN`;
3. **K_i scan** (worst case) of adm_task_pid (:data:`KI_FACTORS` × the table's K_i, both signs: eq. (51)
   as printed is positive integral feedback, a negative K_i the conventional integral);
4. **K_Θ scan** (worst case) of adm_adaptive (:data:`K_THETA_VALUES`; eq. (29) adapts at rate K_Θ⁻¹).

Per run: RMS and peak of q − q_r, of β − β_r, of the task error in the law's own
orientation model (task laws), the chattering index (RMS of the torque's step-to-step
change, N·m; :mod:`symosc.sim.metrics`), saturations. The verdicts and the report are
:mod:`symosc.reproduce.admittance_report`.

Run: ``python -m symosc.reproduce admittance --out DIR`` (writes ``DIR/admittance.md``,
``admittance.json`` and one PNG per robot and case).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from symosc.controllers.admittance_gains import paper_gains
from symosc.errors import InputError
from symosc.gains import admittance_theorems as thm
from symosc.gains.admittance_conditions import TASK_LAWS
from symosc.gains.verify import verify
from symosc.robot import RobotModel, load_robot
from symosc.sim.metrics import euler_beta, orientation_task
from symosc.sim.run import simulate
from symosc.sim.scenario import DivergenceSpec, Scenario, load_scenario

ROBOTS = ("pantilt", "exo4")
JOINT_LAWS = ("adm_pd", "adm_model", "adm_adaptive", "adm_sliding")
#: Worst case: plant-only joint friction (viscous N·m·s/rad, dry N·m) and the controller's
#: link mass/inertia error (fraction, seed).
FRICTION = {"joint_damping": 0.5, "joint_frictionloss": 0.3}
MASS_ERROR, MASS_SEED = 0.3, 0
#: The joint the paper plots: pan-tilt q2 (Fig. 8), exoskeleton q4 (Figs. 9-10), 0-based.
PLOTTED_JOINT = {"pantilt": 1, "exo4": 3}
#: Stop a run only on a real blow-up (non-finite state, speed above the loop's MAX_SPEED):
#: the scenario's task reference is a hold that the admittance laws leave by design (the
#: operator turns exo4's handle by more than 1.5 rad), so its error is no divergence test.
NO_TASK_STOP = DivergenceSpec(position_m=1e9, angle_rad=1e9)
#: Factor on the smallest theorem gains (20 % above the bound; k1 of Theorem 3 is set to
#: 4 k̄_x, twice its bound, and the margin applies to k2).
THEOREM_MARGIN = 1.2
THEOREM = {"adm_adaptive": "Theorem 1, eq. (28)", "adm_sliding": "Theorem 2, eq. (34)",
           "adm_twisting": "Theorem 3, exact Q3 (58) ≻ 0"}
#: adm_task_pid K_i as multiples of the table's (Table 3: 0.15, Table 4: 1.5).
KI_FACTORS = (-100.0, -10.0, -1.0, 0.0, 1.0, 10.0, 100.0)
#: adm_adaptive K_Θ values scanned (the tables: 1e-3 pan-tilt, 0.1 exoskeleton).
K_THETA_VALUES = (1e-3, 0.1, 1.0, 10.0, 100.0)
#: The K_Θ of the theorem runs of adm_adaptive (the scan's: tracks on both robots).
K_THETA_WORKING = 10.0


def load_admittance_robot(name: str) -> RobotModel:
    """The robot with its own ``[admittance]`` table (orientation model included)."""
    robot = load_robot(name)
    spec = robot.admittance
    if spec is None or spec.orientation_matrix is None:
        raise InputError(f"robot '{name}': robot.toml needs an [admittance] table with orientation_matrix")
    return robot


def cases(duration: float | None = None) -> dict[str, tuple[Scenario, float | None]]:
    """{case: (scenario, model error)} of the best scenario and the worst case."""
    base = dataclasses.replace(load_scenario("operator"), divergence=NO_TASK_STOP)
    if duration is not None:
        base = dataclasses.replace(base, duration=duration)
    best = dataclasses.replace(base, name="operator (best)",
                               operator=dataclasses.replace(base.operator, on_plant=False))
    worst = dataclasses.replace(base, name="operator (worst)", plant=dataclasses.replace(base.plant, **FRICTION))
    return {"best": (best, None), "worst": (worst, MASS_ERROR)}


def friction_bound(robot: RobotModel, v_max: float) -> float:
    """‖d‖ of the worst case's plant friction on ‖q̇‖ ≤ v_max (N·m): dry √n·F_c + viscous b·v_max."""
    return math.sqrt(robot.nv) * FRICTION["joint_frictionloss"] + FRICTION["joint_damping"] * v_max


def theorem_gains(robot: RobotModel, law: str, samples: int = 10_000) -> dict:
    """Smallest gains of the law's theorem from :func:`~symosc.gains.verify.verify`, × margin.

    The [verify] ball is the default one with d̄ = :func:`friction_bound` (the worst case's
    friction; the handle load and the ±30 % mass error are not in d̄). Theorem 1: K_s =
    margin · k̄ (Λ, K_Θ = :data:`K_THETA_WORKING`); Theorem 2: K_m = margin · k̄ (Λ, K_s of
    the table); Theorem 3: k1 = 4 k̄_x, k2 = margin · k2_min(k1) (the tables' k1 = k2 admit
    no scalar multiple with Q3 ≻ 0).

    Returns:
        {"gains": tau inputs, "kbar", "smallest", "all_hold", "discrete_pd_holds",
        "w", "w_max", "failing"} (the re-verified gains: ``failing`` the required conditions
        that fail).
    """
    v_max = float(np.linalg.norm(robot.model.velocityLimit))
    options = {"d_max": friction_bound(robot, v_max)}
    first = verify(robot, law, samples=samples, options=options)
    if law == "adm_adaptive":
        kbar = first.condition("theorem1_28").details["kbar"]
        gains, smallest = {"Ks": THEOREM_MARGIN * kbar, "K_theta": K_THETA_WORKING}, {"Ks": kbar}
    elif law == "adm_sliding":
        kbar = first.condition("theorem2_34").details["kbar"]
        gains, smallest = {"Km": THEOREM_MARGIN * kbar}, {"Km": kbar}
    else:
        kbar = first.condition("theorem3_Q3_exact").details["kbar_x"]
        k1 = 4.0 * kbar
        k2 = thm.k2_min_exact(k1, kbar)
        gains, smallest = {"k1": k1, "k2": THEOREM_MARGIN * k2}, {"k1": 2.0 * kbar, "k2_at_k1": k2}
    checked = verify(robot, law, gains=gains, samples=samples, options=options)
    pd = checked.condition("discrete_pd")
    return {"gains": gains, "kbar": kbar, "smallest": smallest, "d_max": options["d_max"], "v_max": v_max,
            "all_hold": checked.all_hold, "discrete_pd_holds": pd.holds, "w": pd.details.get("w"),
            "w_max": pd.details.get("w_max"),
            "failing": [c.id for c in checked.conditions if c.required and not c.holds]}


def _task_rows(robot: RobotModel) -> list[int]:
    return list(next(t for t in robot.tasks if t.kind == "euler").rows)


def _task_error(robot: RobotModel, law: str, q: np.ndarray, q_r, O_r) -> np.ndarray | None:
    """x − x_r per sample in the law's orientation model (rad), kept rows; None off task laws.

    ``linear`` (adm_task_pid, adm_twisting default): x = C q + d, so x − x_r = C (q − q_r);
    ``euler`` (adm_task_model, or task_model = "euler"): O(q) − O_r wrapped to (−π, π],
    O(q) = Pinocchio's rpy of the handle (the xyz convention of both robots' tasks).
    """
    if law not in TASK_LAWS or O_r is None or q_r is None:
        return None
    import pinocchio as pin

    rows, spec = _task_rows(robot), robot.admittance
    if law != "adm_task_model" and (spec.task_model or "linear") == "linear":
        C = np.asarray(spec.orientation_matrix, float)[rows]
        return (q - q_r) @ C.T
    frame, convention = orientation_task(robot)
    if convention != "xyz":
        raise InputError(f"robot '{robot.name}': the reproduction's Euler error needs the xyz convention")
    data, fid = robot.model.createData(), robot.model.getFrameId(frame)
    out = []
    for qk, Ok in zip(q, O_r):
        pin.framesForwardKinematics(robot.model, data, qk)
        e = pin.rpy.matrixToRpy(data.oMf[fid].rotation) - Ok
        out.append(np.arctan2(np.sin(e), np.cos(e))[rows])
    return np.array(out)


def _beta(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """β of the handle's orientation per sample (rad), Pinocchio forward kinematics."""
    import pinocchio as pin

    frame, convention = orientation_task(robot)
    data, fid = robot.model.createData(), robot.model.getFrameId(frame)
    out = []
    for qk in q:
        pin.framesForwardKinematics(robot.model, data, qk)
        out.append(euler_beta(data.oMf[fid].rotation, convention))
    return np.array(out)


def run(robot: RobotModel, law: str, scenario: Scenario, error, gains: dict | None = None) -> tuple[dict, tuple]:
    """One closed loop: (row, trace). The row holds the metrics or ``error``."""
    try:
        result = simulate(robot, law, scenario, model_error=error, seed=MASS_SEED, gains=gains)
    except (InputError, AttributeError, KeyError, ValueError) as failure:
        return {"error": f"{type(failure).__name__}: {failure}"}, ()
    m, record = result.metrics, result.record
    adm = m.get("admittance", {})
    n = len(record.tau)
    q, q_r, O_r = record.q[:n], record.signals.get("q_r"), record.signals.get("O_r")
    row = {"diverged": m["diverged"], "reason": m["diverged_reason"], "simulated_s": m["simulated_time"],
           "rms_q_rad": adm.get("joints_rad", {}).get("rms"), "peak_q_rad": adm.get("joints_rad", {}).get("max"),
           "rms_beta_rad": adm.get("beta_rad", {}).get("rms"), "peak_beta_rad": adm.get("beta_rad", {}).get("max"),
           "chattering_Nm": m["chattering_index_Nm"], "max_abs_tau": m["max_abs_tau"],
           "saturations": m["saturation_count"], "gains": gains or {}}
    e = _task_error(robot, law, q, None if q_r is None else q_r[:n], None if O_r is None else O_r[:n])
    if e is not None:
        norms = np.linalg.norm(e, axis=1)
        row |= {"rms_task_rad": float(np.sqrt(np.mean(norms**2))), "peak_task_rad": float(norms.max())}
    return row, (record.t[:n], q, q_r, _beta(robot, q), O_r)


def reproduce(out: Path | None = None, duration: float | None = None, robots: tuple[str, ...] = ROBOTS,
              studies: tuple[str, ...] = ("theorem", "ki", "k_theta"),
              scan_cases: tuple[str, ...] = ("worst",), samples: int = 10_000) -> tuple[dict, Path | None]:
    """Run every admittance law on ``robots`` in both cases, and the gain studies.

    Args:
        out: report folder (None: no report).
        duration: scenario duration (s); default the ``operator`` scenario's (8 s).
        robots: robots to run.
        studies: gain studies to run (``theorem``, ``ki``, ``k_theta``).
        scan_cases: cases of the K_i and K_Θ scans (default the worst case, where friction
            and the mass error give the integral and the adaptation something to do).
        samples: joint-box samples of the verify calls of the theorem gains.

    Returns:
        (document, the report path or None). The document holds ``results``
        ({robot: {case: {law: row}}}), ``theorem`` ({robot: {law: {"gains": ..., case: row}}}),
        ``ki`` and ``k_theta`` ({robot: {case: {value: row}}}) and the verdicts.
    """
    from symosc.reproduce import admittance_report as report

    doc: dict = {"results": {}, "theorem": {}, "ki": {}, "k_theta": {}}
    traces = {}
    all_cases = cases(duration)
    for name in robots:
        robot = load_admittance_robot(name)
        for case, (scenario, error) in all_cases.items():
            for law in JOINT_LAWS + TASK_LAWS:
                row, trace = run(robot, law, scenario, error)
                doc["results"].setdefault(name, {}).setdefault(case, {})[law] = row
                if trace:
                    traces[name, case, law] = trace
        if "theorem" in studies:
            for law in THEOREM:
                entry = theorem_gains(robot, law, samples)
                for case, (scenario, error) in all_cases.items():
                    entry[case] = run(robot, law, scenario, error, entry["gains"])[0]
                doc["theorem"].setdefault(name, {})[law] = entry
        for study, law, key, values in (("ki", "adm_task_pid", "Ki", [f * paper_gains(name, "adm_task_pid")["Ki"].value
                                                                        for f in KI_FACTORS]),
                                        ("k_theta", "adm_adaptive", "K_theta", K_THETA_VALUES)):
            if study not in studies:
                continue
            for case in scan_cases:
                scenario, error = all_cases[case]
                doc[study].setdefault(name, {})[case] = {
                    f"{v:g}": run(robot, law, scenario, error, {key: v})[0] for v in values}
    doc["claims"] = report.claims(doc)
    if out is None:
        return doc, None
    return doc, report.write(Path(out), doc, traces)
