"""``symosc bench``: the generated controller against what users would otherwise write.

One run, the same states for every contender, medians of repeats, ns per call and the
ratio to the Pinocchio C++ baseline:

- ``symosc <fn> (C loop)``: every generated function called from a C loop
  (:mod:`symosc.codegen.timing`), compiled with the library's flags;
- ``symosc batch``: :mod:`symosc.batch` over all states at once (both cores, SIMD), per
  state;
- ``Pinocchio C++``: the same torque hand-written with Pinocchio + Eigen
  (:mod:`symosc.codegen.pinocchio_cpp`), checked against symosc's torque;
- ``Pinocchio Python + numpy`` and ``MuJoCo + numpy`` (robosuite style), checked too
  (:mod:`symosc.bench_python`);
- ``symosc Python call``: a loaded function called from Python with preallocated
  arrays (``call_into``), and its overhead over the C loop.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from symosc.robot import DEFAULT_ROBOT, RobotModel, load_robot

#: Random states: q = q_rest ⊕ U(±Q_SPREAD), dq = U(±DQ_SPREAD); references near the pose.
Q_SPREAD, DQ_SPREAD = 0.4, 1.0
#: Only states whose task Jacobian has cond(J) below this are kept (relative checks).
MAX_COND = 100.0


def bench_states(robot: RobotModel, function: dict, count: int = 64, seed: int = 0) -> dict[str, np.ndarray]:
    """Inputs of a generated function for ``count`` reproducible random states.

    Args:
        robot: the robot.
        function: the function's meta.json entry.
        count: number of states.
        seed: random seed.

    Returns:
        {input name: array (count, rows, cols)}: q, dq random around q_rest; task
        references near the current pose; gains and posture at their defaults.
    """
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(seed)
    tasks = robot.tasks
    task_frames = [t.frame for t in tasks if t.frame]
    frames = [model.getFrameId(frame) for frame in task_frames]
    qs, dqs, placements = [], [], []
    while len(qs) < count:
        q = pin.integrate(model, robot.q_rest, rng.uniform(-Q_SPREAD, Q_SPREAD, model.nv))
        pin.framesForwardKinematics(model, data, q)
        if frames:
            J = np.reshape(pin.computeFrameJacobian(model, data, q, frames[0], pin.LOCAL_WORLD_ALIGNED),
                           (6, model.nv))[list(tasks[0].rows)]
            if np.linalg.cond(J) > MAX_COND:
                continue
        qs.append(q)
        dqs.append(rng.uniform(-DQ_SPREAD, DQ_SPREAD, model.nv))
        placements.append([data.oMf[f].copy() for f in frames])
    values: dict[str, np.ndarray] = {}
    for port in function["inputs"]:
        name, shape = port["name"], tuple(port["shape"])
        if name == "q":
            value = np.array(qs)
        elif name == "dq":
            value = np.array(dqs)
        elif name[0] in "xR" and name[1:].removesuffix("_d").isdigit() and tasks[int(name[1:-2]) - 1].frame:
            index = task_frames.index(tasks[int(name[1:-2]) - 1].frame)
            if name[0] == "x":
                value = np.array([p[index].translation + rng.uniform(-0.05, 0.05, 3) for p in placements])
            else:
                value = np.array([p[index].rotation @ pin.exp3(rng.uniform(-0.2, 0.2, 3)) for p in placements])
        elif name[0] in "va" and name.endswith("_d"):
            value = rng.uniform(-0.1, 0.1, (count, *shape))
        elif "default" in port:
            value = np.broadcast_to(np.reshape(port["default"], shape, order="F"), (count, *shape))
        else:
            value = rng.uniform(-0.1, 0.1, (count, *shape))
        values[name] = np.ascontiguousarray(np.reshape(value, (count, *shape)))
    return values


def flat_column_major(values: dict[str, np.ndarray], ports: list[dict]) -> np.ndarray:
    """(N, Σ sizes) array: per state, each port's value flattened column-major, in order."""
    count = len(values[ports[0]["name"]])
    blocks = [np.asarray(values[p["name"]]).reshape(count, *p["shape"]).transpose(0, 2, 1).reshape(count, -1)
              for p in ports]
    return np.ascontiguousarray(np.hstack(blocks))


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """max_i ‖a_i − b_i‖ / max(‖b_i‖, 1) over states i."""
    a, b = np.reshape(a, (len(a), -1)), np.reshape(b, (len(b), -1))
    return float(np.max(np.linalg.norm(a - b, axis=1) / np.maximum(np.linalg.norm(b, axis=1), 1.0)))


def talos_robot() -> RobotModel:
    """example-robot-data's full Talos, fixed base, 32 DOF, task: pose of the left gripper.

    ``talos_full_v2.urdf`` has 44 revolute joints; the 12 passive (mimic) gripper joints
    are locked, leaving legs 2×6, torso 2, arms 2×7, grippers 2, head 2 = 32 DOF. The
    URDF is used as shipped; the robot folder (``robot.toml`` only) is written to the
    symosc cache.
    """
    from symosc.codegen.build import cache_dir

    folder = cache_dir() / "robots" / "talos"
    folder.mkdir(parents=True, exist_ok=True)
    passive = [f"gripper_{side}_{name}_joint" for side in ("left", "right")
               for name in ("inner_double", "fingertip_1", "fingertip_2", "inner_single", "fingertip_3", "motor_single")]
    arm = [0.0, 0.2, 0.0, -1.0, 0.0, 0.0, 0.1]
    q_rest = [0.0] * 12 + [0.0, 0.0] + arm + [0.0] + [-a if i in (1, 2) else a for i, a in enumerate(arm)] + [0.0] + [0.0, 0.0]
    toml = "\n".join([
        "[robot]", 'name = "talos"', 'source = "example-robot-data:talos_data/robots/talos_full_v2.urdf"',
        "locked_joints = [" + ", ".join(f'"{j}"' for j in passive) + "]",
        "q_rest = [" + ", ".join(repr(v) for v in q_rest) + "]",
        "control_dt = 0.001",
        'provenance = "example-robot-data talos_full_v2.urdf, passive gripper joints locked (symosc.bench.talos_robot)"',
        "", "[[tasks]]", 'name = "left_gripper"', 'frame = "gripper_left_base_link"', 'kind = "pose"',
        "kp = [400.0, 400.0, 400.0, 400.0, 400.0, 400.0]", "kd = [40.0, 40.0, 40.0, 40.0, 40.0, 40.0]",
        "", "[posture]", "kp = 10.0", "kd = 2.0", ""])
    if not (folder / "robot.toml").is_file() or (folder / "robot.toml").read_text() != toml:
        (folder / "robot.toml").write_text(toml)
    return load_robot(folder)


def resolve_robot(name: str | RobotModel) -> RobotModel:
    """A built-in robot, a path, or ``talos`` (see :func:`talos_robot`)."""
    if isinstance(name, RobotModel):
        return name
    return talos_robot() if name == "talos" else load_robot(name)


def bench(robot: str | RobotModel = DEFAULT_ROBOT, controller: str = "osc", states: int = 64, repeats: int = 15,
          pinocchio_cpp: bool = True, python: bool = True, batch: bool = True, progress=None,
          rounds: int = 3) -> dict:
    """Run every contender on the same states; returns the result (see :func:`format_table`).

    Args:
        robot: robot name (built-in, path, or ``talos``) or a loaded robot.
        controller: controller name.
        states: number of random states.
        repeats: timing repeats (the median is reported).
        pinocchio_cpp: include the Pinocchio C++ baseline (skipped, with the reason, when
            headers or a C++ compiler are missing).
        python: include the Python contenders (Pinocchio, MuJoCo, symosc calls).
        batch: include the batched evaluation.
        progress: callable(str) for progress lines, or None.
        rounds: the C loops, the C++ baseline and the batches are timed in this many interleaved
            rounds (each a median of ``repeats``); the lowest round median is reported,
            so a burst of load from other processes does not hit one contender only.
    """
    from symosc.api import generate, load
    from symosc.codegen import timing

    say = progress or (lambda message: None)
    model = resolve_robot(robot)
    rows: list[dict] = []
    checks: dict = {}
    notes: list[str] = []
    reruns: list = []  # (row, callable) of the C contenders, for the interleaved rounds
    with tempfile.TemporaryDirectory(prefix="symosc-bench-") as out:
        say(f"generating {controller} for {model.name} ({model.nv} DOF)")
        start = time.perf_counter()
        folder = generate(model, controller, out=out, build=False)
        generation = time.perf_counter() - start
        start = time.perf_counter()
        loaded = load(folder)
        compile_seconds = time.perf_counter() - start
        meta = loaded.meta
        tau_entry = next((f for f in meta["functions"] if f["role"] == "tau"), meta["functions"][0])
        values = {}
        for entry in meta["functions"]:  # every function's inputs, the same states
            if any(p["name"] not in values for p in entry["inputs"]):
                values.update({k: v for k, v in bench_states(model, entry, states).items() if k not in values})
        if controller != "osc" or tau_entry["role"] != "tau":
            if pinocchio_cpp or python:
                notes.append(f"baselines skipped: they implement the osc law, not '{controller}'")
            pinocchio_cpp = python = False
        reference = None
        for entry in meta["functions"]:
            say(f"timing {entry['name']} in a C loop")
            inputs = {p["name"]: values[p["name"]] for p in entry["inputs"]}
            result = timing.time_c_loop(folder, meta, entry, inputs, repeats, keep=Path(out))
            rows.append({"name": f"symosc {entry['role']} (C loop)", "function": entry["name"],
                         "ns": result["median_ns"], "best_ns": result["best_ns"],
                         "instructions": entry["instructions"]})
            reruns.append((rows[-1], result["rerun"]))
            if entry["role"] == "tau":
                reference = result["outputs"]["tau"]
        if batch:
            say("timing the batched evaluation")
            for row in timing.time_batch(loaded, values, repeats=7):
                reruns.append((row, row.pop("rerun")))
                rows.append(row)
        if pinocchio_cpp:
            from symosc.codegen.pinocchio_cpp import BaselineUnavailable, run_baseline

            try:
                say("timing the Pinocchio C++ baseline")
                iterations = max(2000, int(2e8 / (50 * model.nv ** 2 + 1000)))
                baseline = Path(out, "pinocchio")
                baseline.mkdir()
                median, best, tau, rerun = run_baseline(model, values, repeats, iterations, progress=say, keep=baseline)
                rows.append({"name": "Pinocchio C++ (crba+nle+g+J+LLT)", "ns": median, "best_ns": best})
                reruns.append((rows[-1], rerun))
                checks["pinocchio_cpp_tau_max_rel_err"] = _relative(tau, reference)
            except BaselineUnavailable as error:
                notes.append(f"Pinocchio C++ baseline skipped: {error}")
        for _ in range(rounds - 1):
            say("another round of the C timings")
            for row, rerun in reruns:
                median, best = rerun()
                row["ns"], row["best_ns"] = min(row["ns"], median), min(row["best_ns"], best)
        if python:
            from symosc import bench_python

            say("timing the Python contenders")
            rows += bench_python.time_python(model, loaded, values, reference, checks, notes)
            c_loop = next(r["ns"] for r in rows if r.get("function") == tau_entry["name"])
            bound = next(r["ns"] for r in rows if r["name"].endswith("(bound call only)"))
            rows.append({"name": "symosc Python call overhead (bound − C loop)", "ns": bound - c_loop})
    base = next((r["ns"] for r in rows if r["name"].startswith("Pinocchio C++")), None)
    for row in rows:
        row["ratio_to_pinocchio_cpp"] = row["ns"] / base if base else None
        if "states" in row:  # batched: throughput
            row["states_per_s"] = 1e9 / row["ns"]
    return {"robot": model.name, "controller": controller, "nv": model.nv, "states": states, "repeats": repeats,
            "rounds": rounds,
            "generation_s": generation, "compile_s": compile_seconds,
            "rows": rows, "checks": checks, "notes": notes,
            "ratios": {r["name"]: r["ratio_to_pinocchio_cpp"] for r in rows}}


def format_table(result: dict) -> str:
    """The result as a text table: contender, ns/call, ratio to Pinocchio C++."""
    lines = [f"symosc bench {result['robot']} --controller {result['controller']}: {result['nv']} DOF, "
             f"{result['states']} states, median of {result['repeats']} repeats (C, C++ and batch: lowest of "
             f"{result.get('rounds', 1)} interleaved rounds)",
             f"{'contender':<44} {'ns/call':>10} {'× Pinocchio C++':>16}"]
    for row in result["rows"]:
        ratio = "" if row["ratio_to_pinocchio_cpp"] is None else f"{row['ratio_to_pinocchio_cpp']:.3f}"
        extra = f"  ({row['states_per_s'] / 1e6:.1f} M states/s)" if "states_per_s" in row else ""
        lines.append(f"{row['name']:<44} {row['ns']:>10.1f} {ratio:>16}{extra}")
    for key, value in result["checks"].items():
        lines.append(f"check {key}: {value:.2e}")
    lines += result["notes"]
    return "\n".join(lines)


def write_json(result: dict, path: str | Path) -> None:
    Path(path).write_text(json.dumps(result, indent=2) + "\n")
