"""Benchmark inputs: reproducible random states, their flat C layout, the error measure,
and the ``talos`` benchmark robot.

Every contender of ``symosc bench`` (:mod:`symosc.benchmarking.bench`) runs on the same
states from :func:`bench_states`; the C harnesses read them as :func:`flat_column_major`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from symosc.robot import RobotModel, load_robot

#: Task kinds the baselines implement: frame tasks with world-axes rows (no Euler angles).
BASELINE_TASK_KINDS = ("pose", "position", "orientation")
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


def baseline_applies(robot: RobotModel) -> bool:
    """Whether the hand-written baselines implement ``robot``'s tasks: one frame task whose
    angular rows are log3 errors in world axes (:data:`BASELINE_TASK_KINDS`)."""
    return len(robot.tasks) == 1 and robot.tasks[0].kind in BASELINE_TASK_KINDS


def flat_column_major(values: dict[str, np.ndarray], ports: list[dict]) -> np.ndarray:
    """(N, Σ sizes) array: per state, each port's value flattened column-major, in order."""
    count = len(values[ports[0]["name"]])
    blocks = [np.asarray(values[p["name"]]).reshape(count, *p["shape"]).transpose(0, 2, 1).reshape(count, -1)
              for p in ports]
    return np.ascontiguousarray(np.hstack(blocks))


def split_column_major(flat: np.ndarray, ports: list[dict]) -> dict[str, np.ndarray]:
    """The inverse of :func:`flat_column_major`: {port name: (N, rows, cols)} from the (N,
    Σ sizes) array ``flat`` of ports with fixed shapes ``[rows, cols]``."""
    outputs, start = {}, 0
    for port in ports:
        rows, cols = port["shape"]
        outputs[port["name"]] = flat[:, start:start + rows * cols].reshape(len(flat), cols, rows).transpose(0, 2, 1)
        start += rows * cols
    return outputs


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    """max_i ‖a_i − b_i‖ / max(‖b_i‖, 1) over states i."""
    a, b = np.reshape(a, (len(a), -1)), np.reshape(b, (len(b), -1))
    return float(np.max(np.linalg.norm(a - b, axis=1) / np.maximum(np.linalg.norm(b, axis=1), 1.0)))


def talos_robot(config=None) -> RobotModel:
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
        'provenance = "example-robot-data talos_full_v2.urdf, passive gripper joints locked (symosc.benchmarking.states.talos_robot)"',
        "", "[[tasks]]", 'name = "left_gripper"', 'frame = "gripper_left_base_link"', 'kind = "pose"',
        "kp = [400.0, 400.0, 400.0, 400.0, 400.0, 400.0]", "kd = [40.0, 40.0, 40.0, 40.0, 40.0, 40.0]",
        "", "[posture]", "kp = 10.0", "kd = 2.0", ""])
    if not (folder / "robot.toml").is_file() or (folder / "robot.toml").read_text() != toml:
        (folder / "robot.toml").write_text(toml)
    return load_robot(folder, config=config)


def resolve_robot(name: str | RobotModel, config=None) -> RobotModel:
    """A built-in robot, a path, or ``talos`` (see :func:`talos_robot`), with the
    ``--config`` TOML ``config`` (a path, or None) applied."""
    if isinstance(name, RobotModel):
        return name
    return talos_robot(config) if name == "talos" else load_robot(name, config=config)
