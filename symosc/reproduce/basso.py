"""Basso & Pettersen's case study (Sec. 5, Figs. 2-4): task-priority feedback linearization
of the floating-base AIAUV with incompatible tasks, in MuJoCo.

Runs (:func:`symosc.sim.floating.simulate_floating`, hydrodynamic plant, control period
10 ms = physics step):

1. **basso**: the built-in scenario ``basso`` (600 s; quick: 80 s with the crossing at
   40 s, same speed): tasks y1 = ee pose (91), y2 = base position, y3 = θ, K_p,i = 0.04 I,
   K_d,i = 0.4 I; the ee reference leaves the workspace the base reference allows at
   t_c = 350 s. The tpfl law is generated with the scenario's rank tolerance (0.05).
2. **default tolerance**: the quick scenario with the law at the controller's default
   rank tolerance (1e-3), to show why the scenario does not use it.

Claims (:func:`claims`), each holds / fails with numbers:

(a) eq. (100): within every interval of constant E (at least :data:`MIN_SEGMENT` s), each
    kept error row follows the solution of ÿ + K_d ẏ + K_p y = 0 from the interval's first
    sample; max and RMS deviation per task, relative to the largest initial error of the
    run (holds: max ≤ :data:`EQ100_TOLERANCE`, the first-order bound K_d T / 2 of the held
    torque, tests/sim/test_floating_loop.py);
(b) the base task loses exactly the rows Algorithm 1 drops: after the last change, the
    rows of y2 whose error grows (|y| at the end > :data:`GROWTH_FLOOR` and more than at
    the change) are the rows E_2 drops;
(c) τ's discontinuity comes at the compatibility change: the step of the largest
    ‖τ_k − τ_(k−1)‖ is within one control step of an E change, and its jump exceeds
    :data:`JUMP_RATIO` × the median step change.

(d) The same law on a second floating robot, the free-flying G1 (hands and pelvis tasks
    plus its 29 joints, zero gravity): generation time and C size are measured when asked
    (``g1=True``; too heavy for the default run, see the report).

Run: ``python -m symosc.reproduce basso --out DIR`` (writes ``DIR/basso.md``, ``basso.json``
and the PNGs of :mod:`symosc.reproduce.basso_report`).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg import expm

from symosc.robot import RobotModel, load_robot
from symosc.sim.floating import compatibility, simulate_floating, tpfl_folder
from symosc.sim.floating_scenario import FloatingScenario, basso_setup, load_floating_scenario

QUICK = {"duration": 80.0, "crossing_time": 40.0}  # s: the quick path (tests)
MIN_SEGMENT = 5.0  # s: shorter constant-E intervals are not compared with (100)
EQ100_TOLERANCE = 2e-3  # relative: K_d T / 2 at T = 10 ms
GROWTH_FLOOR = 1e-3  # m: a base row "stops converging" when its final |y| exceeds this
JUMP_RATIO = 10.0
G1_CONTROL_DT = 0.01  # s
G1_DURATION = 30.0  # s: six time constants 1/ω = 5 s of K_p = 0.04
G1_HAND_OFFSET = np.array([0.05, 0.0, 0.05])  # m, world: both hand references from their start


def scenario(quick: bool = False) -> FloatingScenario:
    """The ``basso`` scenario (quick: :data:`QUICK` duration and crossing time)."""
    spec = load_floating_scenario("basso")
    return dataclasses.replace(spec, **QUICK) if quick else spec


def run(robot: RobotModel, spec: FloatingScenario) -> dict:
    """One closed loop: the time series the claims and plots need (numpy arrays)."""
    result = simulate_floating(robot, "tpfl", spec, folder=tpfl_folder(robot, spec.rank_tolerance))
    record = result.record
    n = record.tau.shape[0]
    model, data = robot.model, robot.model.createData()
    ee = model.getFrameId(robot.tasks[0].frame)
    ee_p, ee_rpy = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        pin.framesForwardKinematics(model, data, record.q[k])
        ee_p[k], ee_rpy[k] = data.oMf[ee].translation, pin.rpy.matrixToRpy(data.oMf[ee].rotation)
    _, refs = basso_setup(robot, spec)
    t = record.t[:n]
    return {"metrics": result.metrics, "t": t, "q": record.q[:n], "tau": record.tau_cmd, "E": record.signals["E"],
            "y": record.signals["y"], "dy": record.signals["dy"], "ee_p": ee_p, "ee_rpy": ee_rpy,
            "ee_ref": np.array([refs.ee_position(s) for s in t]), "base_ref": refs.p_base,
            "rpy_ref": pin.rpy.matrixToRpy(refs.R_d), "sizes": [task.dim for task in robot.tasks],
            "names": [task.name for task in robot.tasks], "control_dt": record.control_dt,
            "wall_time": record.wall_time}


def segments(E: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) step ranges of constant E."""
    cuts = [0] + [int(k) for k in np.flatnonzero(np.any(E[1:] != E[:-1], axis=1)) + 1] + [len(E)]
    return list(zip(cuts[:-1], cuts[1:]))


def eq100_deviation(trace: dict, kp: float = 0.04, kd: float = 0.4) -> dict:
    """Claim (a): per constant-E interval, the kept rows vs the solution of Basso eq. (100)."""
    F = np.array([[0.0, 1.0], [-kp, -kd]])
    t, y, dy, E = trace["t"], trace["y"], trace["dy"], trace["E"]
    bounds = np.cumsum([0] + trace["sizes"])
    scale = float(np.max(np.abs(y[0][E[0] == 1])))
    rows = []
    for a, b in segments(E):
        if t[b - 1] - t[a] < MIN_SEGMENT:
            continue
        span = t[a:b] - t[a]
        predicted = np.array([(expm(F * s) @ np.vstack([y[a], dy[a]]))[0] for s in span])
        deviation = np.where(E[a] == 1, np.abs(y[a:b] - predicted), 0.0)
        tasks = []
        for name, lo, hi in zip(trace["names"], bounds[:-1], bounds[1:]):
            d = deviation[:, lo:hi]
            tasks.append({"task": name, "max": float(d.max()), "rms": float(np.sqrt(np.mean(d ** 2))),
                          "m_check": int(E[a, lo:hi].sum())})
        rows.append({"t0": float(t[a]), "t1": float(t[b - 1]), "tasks": tasks,
                     "max_rel": float(deviation.max() / scale)})
    return {"scale": scale, "segments": rows,
            "holds": bool(rows) and all(r["max_rel"] <= EQ100_TOLERANCE for r in rows)}


def base_loss(trace: dict) -> dict:
    """Claim (b): the base rows that stop converging vs the rows E_2 drops after the last change."""
    E, y = trace["E"], trace["y"]
    lo = trace["sizes"][0]
    hi = lo + trace["sizes"][1]
    a = segments(E)[-1][0]
    dropped = [int(r) for r in np.flatnonzero(E[-1, lo:hi] == 0)]
    final, at_change = np.abs(y[-1, lo:hi]), np.abs(y[a, lo:hi])
    growing = [int(r) for r in np.flatnonzero((final > GROWTH_FLOOR) & (final > at_change))]
    return {"t_change": float(trace["t"][a]), "dropped": dropped, "growing": growing,
            "final_abs_m": final.tolist(), "at_change_abs_m": at_change.tolist(),
            "holds": a > 0 and bool(dropped) and dropped == growing}


def tau_jump(trace: dict) -> dict:
    """Claim (c): the largest ‖Δτ‖ vs the times of the E changes."""
    t, E = trace["t"], trace["E"]
    jumps = np.linalg.norm(np.diff(trace["tau"], axis=0), axis=1)
    k = int(np.argmax(jumps)) + 1
    changes = [int(c) for c in np.flatnonzero(np.any(E[1:] != E[:-1], axis=1)) + 1]
    nearest = min(changes, key=lambda c: abs(c - k)) if changes else None
    median = float(np.median(jumps))
    return {"t_max_jump": float(t[k]), "max_jump": float(jumps[k - 1]), "median_jump": median,
            "t_changes": [float(t[c]) for c in changes],
            "holds": bool(nearest is not None and abs(nearest - k) <= 1 and jumps[k - 1] > JUMP_RATIO * median)}


def g1_robot(config_dir: Path) -> RobotModel:
    """The free-flying G1 (29 joints on a free flyer, zero gravity) with :func:`g1_config`'s tasks."""
    from symosc._paths import example_robot_data_dir

    path = example_robot_data_dir() / "g1_description/urdf/g1_29dof_rev_1_0.urdf"
    config = Path(config_dir) / "g1_tpfl.toml"
    config.write_text(g1_config(load_robot(path, floating_base=True)))
    robot = load_robot(path, floating_base=True, config=config)
    robot.model.gravity.linear[:] = 0.0  # free flying
    return dataclasses.replace(robot, control_dt=G1_CONTROL_DT)


def generate_g1(out: Path) -> tuple[Path, dict]:
    """Generate tpfl for the free-flying G1 into ``out``; (folder, cost: seconds, file sizes)."""
    from symosc.codegen.render import render, write_folder
    from symosc.controllers.tpfl import build_tpfl

    robot = g1_robot(out)
    start = time.perf_counter()
    folder = write_folder(render(build_tpfl(robot)), Path(out) / robot.name / "tpfl")
    cost = {"seconds": time.perf_counter() - start, "files_bytes": {p.name: p.stat().st_size for p in folder.iterdir()}}
    return folder, cost


def g1_hold(folder: Path, duration: float = G1_DURATION) -> dict:
    """Claim (d): tpfl on the free-flying G1 (rigid MuJoCo plant, zero gravity, τ = 6 base
    wrench + 29 joint torques) from its start pose, references held at the start poses with
    the hands moved by :data:`G1_HAND_OFFSET`; the kept rows vs eq. (100)."""
    from symosc.api import load
    from symosc.sim.loop import LoopOptions, StateMap, run_loop
    from symosc.sim.plant import PlantOptions, build_plant
    from symosc.sim.tpfl_policy import TpflPolicy

    with tempfile.TemporaryDirectory() as scratch:
        robot = g1_robot(Path(scratch))
    controller = load(folder)
    model, data = robot.model, robot.model.createData()
    q0 = np.asarray(robot.q_start, dtype=float)
    pin.framesForwardKinematics(model, data, q0)
    inputs, targets = {"q_rest": np.asarray(robot.q_rest, dtype=float)}, []
    for i, task in enumerate(robot.tasks, start=1):
        if task.kind == "joints":
            inputs[f"x{i}_d"] = q0[7:].copy()  # θ_d = the start joints (revolute: q = θ)
            targets.append({"q": inputs[f"x{i}_d"]})
            continue
        pose = data.oMf[model.getFrameId(task.frame)]
        p = pose.translation + (G1_HAND_OFFSET if task.kind == "pose" else 0.0)
        inputs[f"x{i}_d"] = p
        if task.kind == "pose":
            inputs[f"R{i}_d"] = pose.rotation.copy()
        targets.append({"p": p, "R": pose.rotation.copy()})
    references = type("Hold", (), {"at": lambda self, t: (dict(inputs), targets)})()
    mj_model = build_plant(model, PlantOptions(timestep=robot.control_dt))
    record = run_loop(robot, mj_model, TpflPolicy(controller), references,
                      LoopOptions(duration=duration, control_dt=robot.control_dt),
                      states=StateMap(model, mj_model))
    n = record.tau.shape[0]
    trace = {"t": record.t[:n], "y": record.signals["y"], "dy": record.signals["dy"], "E": record.signals["E"],
             "sizes": [task.dim for task in robot.tasks], "names": [task.name for task in robot.tasks]}
    bounds = np.cumsum([0] + trace["sizes"])
    changes = compatibility(record, trace["sizes"])["changes"]
    return {"diverged": record.diverged, "changes": len(changes), "first_changes": changes[:5],
            "duration": duration, "control_dt": robot.control_dt,
            "wall_time_s": record.wall_time, "eq100": eq100_deviation(trace),
            "m_check_start": [int(record.signals["E"][0, a:b].sum()) for a, b in zip(bounds[:-1], bounds[1:])],
            "max_abs_tau": float(np.max(np.abs(record.tau)))}


def g1_config(robot: RobotModel) -> str:
    """TOML tasks of the free-flying G1: both hands' poses, the pelvis position, all joints."""
    text = ""
    for name, frame, kind in (("left_hand", "left_rubber_hand", "pose"), ("right_hand", "right_rubber_hand", "pose"),
                              ("pelvis", "pelvis", "position")):
        text += f'[[tasks]]\nname = "{name}"\nframe = "{frame}"\nkind = "{kind}"\nkp = 0.04\nkd = 0.4\n\n'
    joints = ", ".join(f'"{j}"' for j in robot.model.names[2:])
    return text + f'[[tasks]]\nname = "joints"\nkind = "joints"\njoints = [{joints}]\nkp = 0.04\nkd = 0.4\n'


def claims(traces: dict) -> dict:
    """Claims (a)-(c) on the basso run, and what the default-tolerance run did."""
    main = traces["basso"]
    doc = {"eq100": eq100_deviation(main), "base_loss": base_loss(main), "tau_jump": tau_jump(main)}
    if "default_tolerance" in traces:
        default = traces["default_tolerance"]["metrics"]
        doc["default_tolerance"] = {"diverged": default["diverged"], "reason": default["diverged_reason"],
                                    "simulated_time": default["simulated_time"], "max_abs_tau": default["max_abs_tau"],
                                    "changes": default["compatibility"]["changes"]}
    return doc


def reproduce(out: Path | None = None, quick: bool = False, g1: bool | str | Path = False,
              default_tolerance: bool = True) -> tuple[dict, Path | None]:
    """Run the case study and write the report.

    Args:
        out: report folder (None: no report).
        quick: the 80 s scenario (crossing at 40 s) instead of 600 s.
        g1: claim (d): True generates tpfl for the free-flying G1 (minutes, GBs of memory:
            the cost is reported) and runs it; a path runs an already generated folder
            (``<dir>/g1_29dof_rev_1_0/tpfl``); False skips it.
        default_tolerance: also run the quick scenario with the controller's default rank
            tolerance (run 2).

    Returns:
        (document, path of ``basso.md`` or None).
    """
    from symosc.reproduce import basso_report

    robot = load_robot("aiauv")
    spec = scenario(quick)
    traces = {"basso": run(robot, spec)}
    if default_tolerance:
        traces["default_tolerance"] = run(robot, dataclasses.replace(scenario(True), rank_tolerance=None))
    doc = {"scenario": dataclasses.asdict(spec), "quick": quick, "claims": claims(traces),
           "metrics": {key: trace["metrics"] for key, trace in traces.items()},
           "g1": _g1(g1, out)}
    if out is None:
        return doc, None
    return doc, basso_report.write(Path(out), doc, traces)


def _g1(g1: bool | str | Path, out: Path | None) -> dict | None:
    if g1 is False:
        return None
    cost = None
    if g1 is True:
        g1, cost = generate_g1(Path(out or ".") / "g1_controller")
    return {"generation": cost, "folder": str(g1), **g1_hold(Path(g1))}
