"""A closed-loop run for programs without Python: the plant as MJB, the loop as plain text.

:func:`export_closed_loop` writes what ``examples/c`` (a C program linking MuJoCo and a
generated controller) needs to run :func:`symosc.sim.run.simulate`'s loop bit for bit:

* ``plant.mjb``: the MuJoCo plant that ``simulate`` builds in memory from the Pinocchio
  model (:func:`symosc.sim.run.rebuilt_plant`, the one simulate uses), saved with
  ``mujoco.mj_saveModel``. Binary MJB keeps every number exact; an MJCF would round them to
  6 digits.
* ``closed_loop.txt``: one ``key values…`` line per parameter (``#`` starts a comment;
  numbers as Python's ``repr``, so they read back exactly with ``strtod``):

  ``symosc_closed_loop 1`` (format version, first line); ``robot``, ``controller``,
  ``scenario``, ``spec_sha256`` (of the generated controller, checked against the compiled
  one); ``product fused|plain|other`` (how numpy rounds 3×3 products here, see
  :func:`numpy_product_rounding`; the C loop rounds its own alike, ``other`` as ``plain``);
  ``reference line|hold`` and ``move_time`` (s; line: minimum-jerk profile of
  :func:`symosc.sim.trajectory.min_jerk`); ``duration`` (s), ``control_dt`` (s), ``steps``
  (control steps), ``substeps`` (physics steps per control step), ``delay_steps`` (0 or 1);
  ``max_speed`` (rad/s), ``max_position_m``, ``max_angle_rad`` (divergence thresholds);
  ``nv``; per Pinocchio velocity index ``qpos_adr``, ``dof_adr``, ``actuator`` (MuJoCo
  indices), ``q_start`` (rad or m) and ``effort_limit`` (N·m or N, ``inf``: none); per task
  in priority order ``task NAME SITE rows R… offset X Y Z axis X Y Z angle A`` (kept rows of
  the 6-row frame Jacobian; the reference's displacement in m and rotation as unit axis and
  angle in rad, world axes, after symosc's row mapping; angle 0: orientation held); per
  constant input of the ``tau`` function ``input NAME V…`` (column-major: the posture
  reference q_rest and every gain, with the values ``simulate`` passes).

Supported: fixed-base robots with revolute/prismatic joints, frame tasks, single-rate
``tau`` laws (``osc``, ``ct_task``), scenarios ``line`` and ``hold`` without sensor noise,
external wrench or posture motion, with any delay, plant damping, friction and timestep.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.robot import DEFAULT_ROBOT, RobotModel, load_robot
from symosc.sim.loop import MAX_SPEED, StateMap, start_poses
from symosc.sim.run import controller_folder, default_timestep, rebuilt_plant
from symosc.sim.scenario import Scenario, load_scenario
from symosc.sim.trajectory import build_references

FORMAT_VERSION = 1
MODEL_FILE, PARAMS_FILE = "plant.mjb", "closed_loop.txt"


@dataclass(frozen=True)
class ClosedLoopExport:
    """Files written by :func:`export_closed_loop`.

    Attributes:
        model: the plant (MJB).
        params: the loop parameters (text).
        folder: the generated controller folder whose ``<prefix>.c`` the program compiles.
    """

    model: Path
    params: Path
    folder: Path


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(values, dtype=float).reshape(-1, order="F"))


def _integers(values) -> str:
    return " ".join(str(int(v)) for v in values)


def _chain(a, b, fused: bool) -> float:
    """Σ_k a_k b_k, k = 0, 1, 2, rounded per fused multiply-add or per operation (exact arithmetic)."""
    total = float(Fraction(a[0]) * Fraction(b[0]))
    for k in (1, 2):
        product = Fraction(a[k]) * Fraction(b[k])
        total = float(product + Fraction(total)) if fused else float(product) + total
    return total


def numpy_product_rounding() -> str:
    """How numpy rounds the loop's 3×3 products (R_d Rᵀ, exp3(r) R_0).

    Returns:
        ``fused`` when every entry is one fused multiply-add chain over k = 0, 1, 2
        (OpenBLAS kernels on CPUs with FMA), ``plain`` when products and sums round
        separately, ``other`` for neither; probed on fixed random matrices in both layouts.
        Near the identity the entries of R_d Rᵀ are the angle error itself, so the C loop
        rounds them the same way to print the same final angles.
    """
    rng = np.random.default_rng(0)
    modes = ["fused", "plain"]
    for _ in range(16):
        A, B = rng.standard_normal((3, 3)), rng.standard_normal((3, 3))
        for product, rows in ((A @ B.T, B), (A @ B, B.T)):
            modes = [mode for mode in modes if all(product[i, j] == _chain(A[i], rows[j], mode == "fused")
                                                   for i in range(3) for j in range(3))]
    return modes[0] if len(modes) == 1 else "other"


def _supported(robot: RobotModel, spec: Scenario) -> None:
    where = f"scenario '{spec.name}'"
    if spec.reference.type not in ("line", "hold"):
        raise InputError(f"{where}: reference type '{spec.reference.type}' is not in the C loop (line, hold)")
    for field, present in (("posture", spec.posture is not None), ("wrench", spec.wrench is not None),
                           ("noise", spec.noise.q_std > 0.0 or spec.noise.dq_std > 0.0)):
        if present:
            raise InputError(f"{where}: field {field} is not in the C loop")
    if robot.floating_base:
        raise InputError(f"robot '{robot.name}': the C loop supports fixed-base robots only")
    for task in robot.tasks:
        if task.kind in ("joints", "euler"):
            raise InputError(f"robot '{robot.name}': {task.kind} task '{task.name}' is not in the C loop "
                             "(position, orientation and pose tasks only)")


def _tau_inputs(folder: Path) -> tuple[dict, list[dict]]:
    """(meta.json, the inputs of its ``tau`` function) of a generated folder."""
    meta = json.loads((folder / "meta.json").read_text())
    for function in meta["functions"]:
        if function["role"] == "tau":
            return meta, function["inputs"]
    raise InputError(f"{folder / 'meta.json'}: controller '{meta['controller']}' has no 'tau' function "
                     f"(the C loop runs single-rate laws)")


def _write(path: Path, data: bytes) -> None:
    """Write ``path`` whole or not at all (temporary file, then rename)."""
    partial = path.with_name(path.name + ".partial")
    partial.write_bytes(data)
    os.replace(partial, path)


def export_closed_loop(out: str | Path, robot: str | Path | RobotModel = DEFAULT_ROBOT, controller: str = "osc",
                       scenario: str | Path | Scenario = "line", *, folder: str | Path | None = None,
                       timestep: float | None = None, control_dt: float | None = None) -> ClosedLoopExport:
    """Write the plant and loop parameters of ``simulate(robot, controller, scenario)``.

    Args:
        out: output folder (created); receives ``plant.mjb`` and ``closed_loop.txt``.
        robot, controller, scenario, folder, timestep, control_dt: as in
            :func:`symosc.sim.run.simulate` (exact model; gains are the robot's defaults,
            written as ``input`` lines that can be edited).

    Returns:
        The :class:`ClosedLoopExport` (paths and the generated controller folder).

    Raises:
        InputError: an unknown robot, controller or scenario, or one the C loop does not run.
    """
    nominal = robot if isinstance(robot, RobotModel) else load_robot(robot)
    spec = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    _supported(nominal, spec)
    control_dt = control_dt or nominal.control_dt
    step = timestep or spec.plant.timestep or default_timestep(control_dt)
    mj_model = rebuilt_plant(nominal, spec, step)
    try:
        states = StateMap(nominal.model, mj_model)
    except (ValueError, NotImplementedError) as error:
        raise InputError(f"plant of robot '{nominal.name}': {error}") from None
    if not states.simple or sorted(states.act_dofs) != list(range(nominal.nv)):
        raise InputError(f"robot '{nominal.name}': the C loop supports revolute and prismatic joints only")
    substeps = int(round(control_dt / step))
    if substeps < 1 or abs(substeps * step - control_dt) > 1e-9 * control_dt:
        raise InputError(f"control_dt {control_dt} s is not a multiple of the timestep {step} s")

    generated = controller_folder(nominal, controller, folder)
    meta, inputs = _tau_inputs(generated)
    q0 = pin.difference(nominal.model, pin.neutral(nominal.model), np.asarray(nominal.q_start, float))
    references = build_references(nominal, spec, start_poses(nominal, mj_model), q0)
    computed = {"q", "dq", *references.at(0.0)[0]} - {"q_rest"}
    constants = {p["name"]: np.reshape(p["default"], p["shape"], order="F") for p in inputs if "default" in p}
    constants["q_rest"] = np.asarray(nominal.q_rest, dtype=float)
    missing = [p["name"] for p in inputs if p["name"] not in computed and p["name"] not in constants]
    if missing:
        raise InputError(f"controller '{controller}' needs input(s) {', '.join(missing)} that the C loop does "
                         f"not compute (it gives q, dq, task references x/R/v/a_d and q_rest)")

    lines = [f"symosc_closed_loop {FORMAT_VERSION}",
             f"# written by symosc.sim.export for {nominal.name} {controller} {spec.name}",
             f"robot {nominal.name}", f"controller {controller}", f"scenario {spec.name}",
             f"spec_sha256 {meta['spec_sha256']}", f"product {numpy_product_rounding()}",
             f"reference {spec.reference.type}",
             f"move_time {spec.reference.move_time!r}", f"duration {float(spec.duration)!r}",
             f"control_dt {float(control_dt)!r}", f"steps {int(round(spec.duration / control_dt))}",
             f"substeps {substeps}", f"delay_steps {spec.delay_steps}", f"max_speed {MAX_SPEED!r}",
             f"max_position_m {spec.divergence.position_m!r}", f"max_angle_rad {spec.divergence.angle_rad!r}",
             f"nv {nominal.nv}",
             f"qpos_adr {_integers(states.qpos_index)}",
             f"dof_adr {_integers(states.dof_index)}",
             f"actuator {_integers(states.actuators[np.argsort(states.act_dofs)])}",
             f"q_start {_numbers(nominal.q_start)}", f"effort_limit {_numbers(nominal.effort_limits)}"]
    for task, reference in zip(nominal.tasks, references.tasks):
        angle = np.linalg.norm(reference.rotation)  # as TaskReference.at computes them
        axis = reference.rotation / angle if angle > 0.0 else np.zeros(3)
        lines.append(f"task {task.name} {task.frame} rows {_integers(task.rows)} offset {_numbers(reference.offset)} "
                     f"axis {_numbers(axis)} angle {float(angle)!r}")
    lines += [f"input {p['name']} {_numbers(constants[p['name']])}" for p in inputs if p["name"] not in computed]

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model_path, params_path = out / MODEL_FILE, out / PARAMS_FILE
    buffer = np.zeros(mujoco.mj_sizeModel(mj_model), dtype=np.uint8)
    mujoco.mj_saveModel(mj_model, None, buffer)
    _write(model_path, buffer.tobytes())
    _write(params_path, ("\n".join(lines) + "\n").encode())
    return ClosedLoopExport(model_path, params_path, generated)
