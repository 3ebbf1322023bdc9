"""The admittance paper's experiments (Section 4, Figs. 7-12) in MuJoCo.

Robots ``pantilt`` and ``exo4`` under the seeded operator of the built-in scenario
``operator`` (:mod:`symosc.sim.operator`), admittance model M_a = 1, B_a = 140, K_a = 4000
per axis (Section 4), every admittance law with its default gains (the paper's Tables 1-4,
:mod:`symosc.controllers.admittance_gains`), in two cases:

- **best scenario** (Figs. 7, 9): the controller's model is the plant's, no disturbance:
  the operator's wrench drives the F/T sensor only (``on_plant = false``);
- **worst case** (Figs. 8, 10-12): the wrench also loads the robot at the handle, the
  plant has dry and viscous joint friction (:data:`FRICTION`) that no law models, and the
  controller's link masses and inertias are scaled by U[0.7, 1.3] (seeded; ±30 %).

Per controller: RMS and peak of q − q_r and of β − β_r, the chattering index (RMS of the
torque's step-to-step change, N·m; :mod:`symosc.sim.metrics`), and the paper's claims
(Section 4.1) each marked holds / fails with the numbers. A robot without an
``[admittance]`` table in its robot.toml gets :data:`PAPER_TABLES` (the paper's
force-to-joint map and orientation model), written to ``DIR/config/``.

Run: ``python -m symosc.reproduce admittance --out DIR`` (writes ``DIR/admittance.md``,
``admittance.json`` and one PNG per robot and case).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from symosc.admittance import PAPER_JOINT_MAPS
from symosc.errors import InputError
from symosc.plotting import pyplot
from symosc.robot import RobotModel, load_robot
from symosc.sim.metrics import euler_beta, orientation_task
from symosc.sim.run import simulate
from symosc.sim.scenario import Scenario, load_scenario

ROBOTS = ("pantilt", "exo4")
JOINT_LAWS = ("adm_pd", "adm_model", "adm_adaptive", "adm_sliding")
TASK_LAWS = ("adm_task_model", "adm_task_pid", "adm_twisting")
#: Worst case: plant-only joint friction (viscous N·m·s/rad, dry N·m) and the controller's
#: link mass/inertia error (fraction, seed).
FRICTION = {"joint_damping": 0.5, "joint_frictionloss": 0.3}
MASS_ERROR, MASS_SEED = 0.3, 0
#: The joint the paper plots: pan-tilt q2 (Fig. 8), exoskeleton q4 (Figs. 9-10), 0-based.
PLOTTED_JOINT = {"pantilt": 1, "exo4": 3}
#: Orientation models O = C q + d: pan-tilt (9) β = −q2, γ = q1; exoskeleton (10) α = −q3
#: (the robot leaves out the paper's constant π/2 roll offset), β = −q2 − q4, γ = q1. The
#: offsets d are taken at the start pose, d = O(q_start) − C q_start (the paper's "offsets of
#: the orientation that depend on the robot configuration", eq. 8), so the model is exact
#: there; away from it (10) is a small-motion model (exact only at q3 = 0).
ORIENTATION = {"pantilt": [[0, 0], [0, -1], [1, 0]],
               "exo4": [[0, 0, -1, 0], [0, -1, 0, -1], [1, 0, 0, 0]]}


def paper_table(name: str) -> str:
    """The ``[admittance]`` TOML table of the paper for ``name`` (M_a, B_a, K_a of Section 4,
    S of eqs. (9)/(11), C of (9)/(10), d at the start pose)."""
    import pinocchio as pin

    axes, S = PAPER_JOINT_MAPS[name]
    robot = load_robot(name)
    frame, convention = orientation_task(robot)
    data = robot.model.createData()
    q0 = np.asarray(robot.q_start, dtype=float)
    pin.framesForwardKinematics(robot.model, data, q0)
    O = pin.rpy.matrixToRpy(data.oMf[robot.model.getFrameId(frame)].rotation)  # xyz: (α, β, γ)
    d = O - np.asarray(ORIENTATION[name], dtype=float) @ q0
    rows = lambda matrix: "[" + ", ".join("[" + ", ".join(f"{float(v)}" for v in row) + "]" for row in matrix) + "]"  # noqa: E731
    return (f"[admittance]\nmass = 1.0\ndamping = 140.0\nstiffness = 4000.0\n"
            f"axes = [{', '.join(repr(a).replace(chr(39), chr(34)) for a in axes)}]\nhandle = \"ee\"\n"
            f"joint_map = {rows(S)}\norientation_matrix = {rows(ORIENTATION[name])}\n"
            f"orientation_offset = [{', '.join(repr(float(v)) for v in d)}]\n")


def _robot(name: str, out: Path) -> tuple[RobotModel, str]:
    robot = load_robot(name)
    if robot.admittance is not None and robot.admittance.orientation_matrix is not None:
        return robot, "robot.toml"
    config = out / "config" / f"{name}_admittance.toml"
    config.parent.mkdir(parents=True, exist_ok=True)
    config.write_text(paper_table(name))
    return load_robot(name, config=config), str(config.relative_to(out))


def cases(duration: float | None = None) -> dict[str, tuple[Scenario, float | None]]:
    """{case: (scenario, model error)} of the best scenario and the worst case."""
    base = load_scenario("operator")
    if duration is not None:
        base = dataclasses.replace(base, duration=duration)
    best = dataclasses.replace(base, name="operator (best)",
                               operator=dataclasses.replace(base.operator, on_plant=False))
    worst = dataclasses.replace(base, name="operator (worst)", plant=dataclasses.replace(base.plant, **FRICTION))
    return {"best": (best, None), "worst": (worst, MASS_ERROR)}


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


def _row(result) -> dict:
    m = result.metrics
    adm = m.get("admittance", {})
    return {"diverged": m["diverged"], "reason": m["diverged_reason"], "simulated_s": m["simulated_time"],
            "rms_q_rad": adm.get("joints_rad", {}).get("rms"), "peak_q_rad": adm.get("joints_rad", {}).get("max"),
            "rms_beta_rad": adm.get("beta_rad", {}).get("rms"), "peak_beta_rad": adm.get("beta_rad", {}).get("max"),
            "chattering_Nm": m["chattering_index_Nm"], "max_abs_tau": m["max_abs_tau"],
            "saturations": m["saturation_count"]}


def reproduce(out: Path | None = None, duration: float | None = None,
              robots: tuple[str, ...] = ROBOTS) -> tuple[dict, Path | None]:
    """Run every admittance law on ``robots`` in both cases; write the report.

    Args:
        out: report folder (None: a temporary one for the configs, no report).
        duration: scenario duration (s); default the ``operator`` scenario's (8 s).
        robots: robots to run.

    Returns:
        ({robot: {case: {controller: row}}}, the report path or None). A row holds the
        metrics, or ``error`` when the law could not be generated or run.
    """
    import tempfile

    folder = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="symosc-admittance-"))
    folder.mkdir(parents=True, exist_ok=True)
    results, traces, sources = {}, {}, {}
    for name in robots:
        robot, sources[name] = _robot(name, folder)
        for case, (scenario, error) in cases(duration).items():
            for law in JOINT_LAWS + TASK_LAWS:
                try:
                    result = simulate(robot, law, scenario, model_error=error, seed=MASS_SEED)
                except (InputError, AttributeError, KeyError, ValueError) as failure:
                    results.setdefault(name, {}).setdefault(case, {})[law] = {"error": f"{type(failure).__name__}: {failure}"}
                    continue
                results.setdefault(name, {}).setdefault(case, {})[law] = _row(result)
                record = result.record
                n = len(record.tau)
                traces[name, case, law] = (record.t[:n], record.q[:n], record.signals.get("q_r"),
                                           _beta(robot, record.q[:n]), record.signals.get("O_r"))
    if out is None:
        return results, None
    return results, _report(folder, results, traces, sources, claims(results))


def _value(results, robot, case, law, key):
    row = results.get(robot, {}).get(case, {}).get(law, {})
    return None if "error" in row else row.get(key)


def claims(results: dict) -> list[dict]:
    """The paper's claims (Section 4.1), per robot, each {claim, robot, holds, numbers}.

    - classical PD loses precision under gravity and model error: adm_pd's RMS q − q_r in
      the worst case is above 2× its best-scenario value and above adm_adaptive's;
    - adaptive PD is smooth: adm_adaptive's chattering index is below adm_sliding's and
      adm_pd's in both cases (and it does not diverge);
    - first-order sliding chatters: adm_sliding's chattering index is above 10× that of
      the model-based law adm_model in the same case;
    - super-twisting removes most of it: adm_twisting's index is below half of adm_sliding's.
    A claim whose runs are missing or diverged is marked "not decided" (holds = None).
    """
    out = []
    for robot in results:
        def get(case, law, key):
            return _value(results, robot, case, law, key)

        def diverged(case, law):
            row = results[robot].get(case, {}).get(law, {})
            return "error" in row or row.get("diverged", True)

        def add(claim, holds, numbers):
            out.append({"claim": claim, "robot": robot, "holds": holds, "numbers": numbers})

        pd_best, pd_worst, ad_worst = get("best", "adm_pd", "rms_q_rad"), get("worst", "adm_pd", "rms_q_rad"), \
            get("worst", "adm_adaptive", "rms_q_rad")
        if None in (pd_best, pd_worst, ad_worst):
            add("classical PD loses precision under gravity and model error", None, "runs missing")
        else:
            add("classical PD loses precision under gravity and model error",
                pd_worst > 2 * pd_best and pd_worst > ad_worst and not diverged("worst", "adm_pd"),
                f"adm_pd RMS q-q_r best {pd_best:.3g} rad, worst {pd_worst:.3g} rad; adm_adaptive worst {ad_worst:.3g} rad")
        for case in ("best", "worst"):
            c = {law: get(case, law, "chattering_Nm") for law in JOINT_LAWS + TASK_LAWS}
            if None in (c["adm_adaptive"], c["adm_sliding"], c["adm_pd"]):
                add(f"adaptive PD is smooth ({case})", None, "runs missing")
            else:
                add(f"adaptive PD is smooth ({case})",
                    c["adm_adaptive"] < min(c["adm_sliding"], c["adm_pd"]) and not diverged(case, "adm_adaptive"),
                    f"chattering adm_adaptive {c['adm_adaptive']:.3g}, adm_sliding {c['adm_sliding']:.3g}, "
                    f"adm_pd {c['adm_pd']:.3g} N·m" + (" (adm_adaptive diverged)" if diverged(case, "adm_adaptive") else ""))
            if None in (c["adm_sliding"], c["adm_model"]):
                add(f"first-order sliding chatters ({case})", None, "runs missing")
            else:
                add(f"first-order sliding chatters ({case})", c["adm_sliding"] > 10 * c["adm_model"],
                    f"chattering adm_sliding {c['adm_sliding']:.3g} vs adm_model {c['adm_model']:.3g} N·m")
            if None in (c["adm_twisting"], c["adm_sliding"]):
                add(f"super-twisting removes most of the chattering ({case})", None,
                    "runs missing" + ("" if c["adm_twisting"] is not None else ": adm_twisting did not run"))
            else:
                add(f"super-twisting removes most of the chattering ({case})", c["adm_twisting"] < 0.5 * c["adm_sliding"],
                    f"chattering adm_twisting {c['adm_twisting']:.3g} vs adm_sliding {c['adm_sliding']:.3g} N·m")
    return out


def _plots(out: Path, traces: dict, robots, case: str) -> list[str]:
    plt = pyplot()
    names = []
    for robot in robots:
        figure, axes = plt.subplots(1, 2, figsize=(12, 4))
        j = PLOTTED_JOINT[robot]
        for (name, c, law), (t, q, q_r, beta, O_r) in traces.items():
            if name != robot or c != case:
                continue
            if law in JOINT_LAWS and q_r is not None:
                axes[0].plot(t, q[:, j], label=law)
            if O_r is not None and law in TASK_LAWS:
                axes[1].plot(t, beta, label=law)
        reference = next(((law, v) for (name, c, law), v in traces.items()
                          if name == robot and c == case and law in JOINT_LAWS and v[2] is not None), None)
        if reference is not None:
            law, (t, _, q_r, _, _) = reference
            axes[0].plot(t, q_r[:, j], "k--", label=f"q_r ({law} run)")
        task_reference = next((v for (name, c, law), v in traces.items()
                               if name == robot and c == case and law in TASK_LAWS and v[4] is not None), None)
        if task_reference is not None:
            axes[1].plot(task_reference[0], task_reference[4][:, 1], "k--", label="β_r")
        axes[0].set(xlabel="t (s)", ylabel=f"q{j + 1} (rad)", title=f"{robot}, {case}: q{j + 1} vs q_r (joint space)")
        axes[1].set(xlabel="t (s)", ylabel="β (rad)", title=f"{robot}, {case}: β vs β_r (task space)")
        for axis in axes:
            axis.grid(True)
            if axis.get_legend_handles_labels()[0]:
                axis.legend(fontsize=7)
        figure.tight_layout()
        path = f"admittance_{robot}_{case}.png"
        figure.savefig(out / path, dpi=100)
        plt.close(figure)
        names.append(path)
    return names


def _fmt(value, scale=1e3):
    return "—" if value is None else f"{scale * value:.4g}"


def _report(out: Path, results: dict, traces: dict, sources: dict, verdicts: list[dict]) -> Path:
    (out / "admittance.json").write_text(json.dumps({"results": results, "claims": verdicts, "friction": FRICTION,
                                                      "mass_error": MASS_ERROR, "mass_seed": MASS_SEED,
                                                      "admittance_tables": sources}, indent=2) + "\n")
    plots = [p for case in ("best", "worst") for p in _plots(out, traces, list(results), case)]
    lines = []
    for robot, per_case in results.items():
        for case, rows in per_case.items():
            for law, row in rows.items():
                if "error" in row:
                    lines.append(f"| {robot} | {case} | {law} | not run: {row['error'][:120]} | | | | | |")
                    continue
                state = "diverged at {:.2f} s".format(row["simulated_s"]) if row["diverged"] else "ok"
                lines.append(f"| {robot} | {case} | {law} | {state} | {_fmt(row['rms_q_rad'])} | {_fmt(row['peak_q_rad'])} | "
                             f"{_fmt(row['rms_beta_rad'])} | {_fmt(row['peak_beta_rad'])} | {row['chattering_Nm']:.4g} |")
    claim_lines = "\n".join(f"- {v['robot']}: *{v['claim']}*: **{'holds' if v['holds'] else 'fails' if v['holds'] is False else 'not decided'}** "
                            f"({v['numbers']})" for v in verdicts)
    images = "\n".join(f"![{p}]({p})" for p in plots)
    tables = ", ".join(f"{r}: {s}" for r, s in sources.items())
    text = f"""# The admittance paper, Section 4: admittance control of the pan-tilt and the exoskeleton

Operator: built-in scenario `operator` (seeded sum of 3 sinusoids per F/T axis, 0.15-0.5 Hz,
ramped in over 1 s; only the axes the robot's `[admittance]` reads), ideal F/T sensor at
the handle. Admittance model M_a = 1, B_a = 140, K_a = 4000 per axis, eq. (7) as a per-step
increment at 1 kHz. Gains: each law's defaults, the paper's Tables 1-4. `[admittance]`
tables: {tables}.

- **best scenario** (Figs. 7, 9): exact model, the wrench drives the sensor only;
- **worst case** (Figs. 8, 10-12): the wrench also loads the handle, plant joint friction
  {FRICTION['joint_damping']} N·m·s/rad viscous + {FRICTION['joint_frictionloss']} N·m dry
  (not modelled by any law), controller link masses and inertias × U[{1 - MASS_ERROR:.1f},
  {1 + MASS_ERROR:.1f}] (seed {MASS_SEED}).

Errors in mrad: q − q_r (norm over joints; q_r the reference the law tracks at that step)
and β − β_r (β of the handle from the plant state, xyz convention, β_r the β row of
O_r = C q_r + d). Chattering index: RMS of the torque's step-to-step change (N·m).

| robot | case | controller | run | RMS q−q_r | peak q−q_r | RMS β−β_r | peak β−β_r | chattering (N·m) |
|---|---|---|---|---:|---:|---:|---:|---:|
{chr(10).join(lines)}

## The paper's claims (Section 4.1)

{claim_lines}

{images}

Reproduce: `python -m symosc.reproduce admittance --out DIR`.
"""
    path = out / "admittance.md"
    path.write_text(text)
    return path
