"""Run record → metrics: per-task errors, posture error, torques, saturation, probes.

Per sample the task error is split into its position part (kept linear rows, Euclidean
norm, m) and its angle part (kept angular rows of log3(R_d Rᵀ), norm, rad); RMS is
sqrt(mean of the squared norms over all samples t_0..t_K), max the largest norm, final
the norm at the last sample. Joint tasks report the norm of q_d − q as ``*_pos_rad``;
Euler tasks the norm of their kept wrapped angle errors wrap(O_d − O) as ``*_ang_rad``.
The posture (null-space) error is ‖q ⊖ q_rest(t)‖ (rad) over all joints.

Chattering index (every run): the RMS of the applied torque's step-to-step change,
sqrt(mean over steps k and joints j of (τ_j,k+1 − τ_j,k)²) (N·m), and per joint; a smooth
law moves its torque by little per control step, a sign-switching one (the first-order
sliding mode of the admittance paper, eq. 33) by about twice its switching gain.

Admittance runs (a policy reporting the references ``q_r``, and ``O_r`` with an orientation
model): the joint tracking error q_k − q_r,k against the reference the law tracks at step
k (norm over joints and per joint; RMS and peak over steps, rad) and the orientation error
β_k − β_r,k, β the Euler angle of the robot's euler task (convention ``xyz`` of the
admittance paper, R = Rz(γ) Ry(β) Rx(α), unless the task says ``zyz``; frame of that task,
else of task 1) computed from the plant state by Pinocchio's forward kinematics, β_r the
β row of ``O_r`` (rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import pinocchio as pin

from symosc.robot import RobotModel
from symosc.sim.loop import PROBE_RESOLUTION, SimRecord


@dataclass(frozen=True)
class TaskMetrics:
    """Error statistics of one task (None where the task has no such rows)."""

    name: str
    kind: str
    rms_pos: float | None
    max_pos: float | None
    final_pos: float | None
    rms_ang: float | None
    max_ang: float | None
    final_ang: float | None

    def as_json(self) -> dict:
        """Contract 4 fields: ``*_pos_m`` / ``*_ang_rad``; joint tasks ``*_pos_rad``."""
        out = {"name": self.name}
        unit = "rad" if self.kind == "joints" else "m"
        if self.rms_pos is not None:
            out.update({f"rms_pos_{unit}": self.rms_pos, f"max_pos_{unit}": self.max_pos,
                        f"final_pos_{unit}": self.final_pos})
        if self.rms_ang is not None:
            out.update({"rms_ang_rad": self.rms_ang, "max_ang_rad": self.max_ang, "final_ang_rad": self.final_ang})
        return out


def _stats(norms: np.ndarray) -> tuple[float, float, float]:
    if norms.size == 0:
        return float("nan"), float("nan"), float("nan")
    return float(np.sqrt(np.mean(norms**2))), float(np.max(norms)), float(norms[-1])


def position_angle_norms(robot: RobotModel, record: SimRecord, index: int) -> tuple:
    """(position norms or None, angle norms or None) per sample of task ``index`` (0-based)."""
    task, error = robot.tasks[index], record.task_errors[index]
    if task.kind == "joints":
        return np.linalg.norm(error, axis=1), None
    if task.kind == "euler":  # angles (α, β, γ) of the kept rows, rad
        return None, np.linalg.norm(error, axis=1)
    rows = np.asarray(task.rows)
    pos = np.linalg.norm(error[:, rows < 3], axis=1) if task.has_position else None
    ang = np.linalg.norm(error[:, rows >= 3], axis=1) if task.has_orientation else None
    return pos, ang


def task_metrics(robot: RobotModel, record: SimRecord) -> list[TaskMetrics]:
    """Metrics of every task of ``robot`` (priority order)."""
    out = []
    for i, task in enumerate(robot.tasks):
        pos, ang = position_angle_norms(robot, record, i)
        p = _stats(pos) if pos is not None else (None,) * 3
        a = _stats(ang) if ang is not None else (None,) * 3
        out.append(TaskMetrics(task.name, task.kind, *p, *a))
    return out


#: Per-step relative torque differences are floored at this fraction of the run's largest
#: ‖τ‖, so steps where τ ≈ 0 (e.g. a gravity-free arm at rest) do not divide by ~0.
TORQUE_FLOOR = 1e-3


def relative_difference(a: np.ndarray, b: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """Per step ‖a − b‖ / max(‖b‖, floor · max_k ‖b_k‖) (rows are steps)."""
    norms = np.linalg.norm(b, axis=1)
    scale = np.maximum(norms, max(floor * float(np.max(norms, initial=0.0)), np.finfo(float).tiny))
    return np.linalg.norm(a - b, axis=1) / scale


def chattering(tau: np.ndarray) -> tuple[float, list[float]]:
    """Chattering index of a torque series (steps × nv): RMS of Δτ over steps and joints, and
    per joint (N·m); 0 for fewer than two steps."""
    if tau.shape[0] < 2:
        return 0.0, [0.0] * tau.shape[1]
    delta = np.diff(tau, axis=0)
    return float(np.sqrt(np.mean(delta**2))), np.sqrt(np.mean(delta**2, axis=0)).tolist()


def euler_beta(R: np.ndarray, convention: str = "xyz") -> float:
    """β of a rotation: xyz (R = Rz(γ) Ry(β) Rx(α)) β = atan2(−R20, √(R00² + R10²)) ∈ [−π/2, π/2];
    zyz (R = Rz(α) Ry(β) Rz(γ)) β = atan2(√(R02² + R12²), R22) ∈ [0, π]."""
    if convention == "zyz":
        return float(np.arctan2(np.hypot(R[0, 2], R[1, 2]), R[2, 2]))
    return float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])))


def orientation_task(robot: RobotModel) -> tuple[str, str]:
    """(frame, convention) of β in the admittance metrics: the first euler task, else task 1."""
    for task in robot.tasks:
        if task.kind == "euler":
            return task.frame, getattr(task, "convention", "xyz")
    return robot.tasks[0].frame, "xyz"


def _error_stats(error: np.ndarray) -> dict:
    """RMS and peak of per-sample norms (rows), and per column."""
    norms = np.linalg.norm(error, axis=1)
    return {"rms": float(np.sqrt(np.mean(norms**2))), "max": float(np.max(norms)),
            "rms_per_row": np.sqrt(np.mean(error**2, axis=0)).tolist(), "max_per_row": np.abs(error).max(0).tolist()}


def admittance_metrics(robot: RobotModel, record: SimRecord) -> dict | None:
    """Tracking of the admittance references (module docstring), or None without ``q_r``."""
    if "q_r" not in record.signals or not record.signals["q_r"].size:
        return None
    n = record.signals["q_r"].shape[0]
    q = record.q[:n]
    doc = {"joints_rad": _error_stats(np.array([pin.difference(robot.model, q_r, q_k)
                                                for q_k, q_r in zip(q, record.signals["q_r"])]))}
    if "O_r" in record.signals:
        frame, convention = orientation_task(robot)
        model, data = robot.model, robot.model.createData()
        fid = model.getFrameId(frame)
        beta = np.zeros(n)
        for k in range(n):
            pin.framesForwardKinematics(model, data, q[k])
            beta[k] = euler_beta(data.oMf[fid].rotation, convention)
        error = beta - record.signals["O_r"][:, 1]
        doc["beta_rad"] = {"rms": float(np.sqrt(np.mean(error**2))), "max": float(np.max(np.abs(error))),
                           "frame": frame, "convention": convention}
    return doc


def summarize(robot: RobotModel, record: SimRecord, *, controller: str, scenario: str,
              duration: float) -> dict:
    """The JSON document of a run (DESIGN contract 4, plus extra fields).

    Contract fields: ``robot``, ``controller``, ``scenario``, ``dt`` (physics step, s),
    ``control_dt`` (s), ``duration`` (scenario duration, s), ``diverged``, ``max_abs_tau``
    (N·m or N, applied torque), ``tasks``. Extra: ``simulated_time``, ``steps``,
    ``diverged_reason``, ``saturation_count`` ((step, joint) pairs clipped),
    ``saturated_steps``, ``max_abs_tau_per_joint``, ``posture`` (rad), ``status_max``,
    ``wall_time_s``, ``chattering_index_Nm`` and ``chattering_per_joint_Nm``, and when
    recorded ``reference_agreement``, ``null_space`` and ``admittance`` (module docstring).
    """
    posture_norms = np.linalg.norm(record.posture_error, axis=1)
    rms, mx, final = _stats(posture_norms)
    tau = record.tau
    doc = {
        "robot": robot.name,
        "controller": controller,
        "scenario": scenario,
        "dt": record.timestep,
        "control_dt": record.control_dt,
        "duration": duration,
        "diverged": bool(record.diverged),
        "max_abs_tau": float(np.max(np.abs(tau))) if tau.size else 0.0,
        "tasks": [m.as_json() for m in task_metrics(robot, record)],
        "simulated_time": float(record.t[-1]),
        "steps": int(tau.shape[0]),
        "diverged_reason": record.reason,
        "saturation_count": int(np.count_nonzero(record.saturated)),
        "saturated_steps": int(np.count_nonzero(record.saturated.any(axis=1))) if tau.size else 0,
        "max_abs_tau_per_joint": np.max(np.abs(tau), axis=0).tolist() if tau.size else [],
        "posture": {"rms_rad": rms, "max_rad": mx, "final_rad": final},
        "status_max": float(np.max(record.status)) if record.status.size else 0.0,
        "wall_time_s": record.wall_time,
    }
    doc["chattering_index_Nm"], doc["chattering_per_joint_Nm"] = chattering(tau)
    admittance = admittance_metrics(robot, record)
    if admittance is not None:
        doc["admittance"] = admittance
    if record.shadow_tau is not None and tau.size:
        rel = relative_difference(record.tau_cmd, record.shadow_tau, TORQUE_FLOOR)
        raw = relative_difference(record.tau_cmd, record.shadow_tau)
        diff = np.linalg.norm(record.tau_cmd - record.shadow_tau, axis=1)
        doc["reference_agreement"] = {
            "max_rel_tau_diff": float(np.max(rel)),
            "median_rel_tau_diff": float(np.median(rel)),
            "max_rel_tau_diff_unfloored": float(np.max(raw)),
            "max_rel_tau_diff_run": float(np.max(diff) / max(np.max(np.linalg.norm(record.shadow_tau, axis=1)),
                                                           np.finfo(float).tiny)),
            "max_abs_tau_diff": float(np.max(np.abs(record.tau_cmd - record.shadow_tau))),
            "definition": "per control step ||tau_generated - tau_numpy|| / max(||tau_numpy||, "
                          f"{TORQUE_FLOOR:g} max_k ||tau_numpy_k||); _unfloored: without the floor; "
                          "_run: max_k ||diff_k|| / max_k ||tau_numpy_k||",
        }
    if record.null_ratio is not None and record.null_ratio.size:
        resolved = ((record.null_acc >= PROBE_RESOLUTION * record.null_total_acc)
                    & (record.null_torque_rel >= PROBE_RESOLUTION))
        doc["null_space"] = {
            "max_ratio": float(np.max(record.null_ratio[resolved])) if resolved.any() else None,
            "median_ratio": float(np.median(record.null_ratio[resolved])) if resolved.any() else None,
            "resolved_steps": int(np.count_nonzero(resolved)),
            "max_ratio_all_steps": float(np.max(record.null_ratio)),
            "run_ratio": float(np.max(record.null_task_acc) / max(np.max(record.null_acc), np.finfo(float).tiny)),
            "max_task_acc": float(np.max(record.null_task_acc)),
            "max_joint_acc": float(np.max(record.null_acc)),
            "definition": "ratio = ||J dqacc|| / (sigma_max(J) ||dqacc||), dqacc = qacc(tau) - qacc(tau with "
                          "kp_null = kd_null = 0) from two mj_forward calls, J = task 1 kept rows; max/median "
                          f"over steps with ||dqacc|| >= {PROBE_RESOLUTION:g} ||qacc|| and ||tau - tau_0|| >= "
                          f"{PROBE_RESOLUTION:g} ||tau||; run_ratio = "
                          "max ||J dqacc|| / max ||dqacc|| (sigma_max(J) not applied)",
        }
    return doc


def _spread(values: np.ndarray, names: list[str]) -> dict:
    """{max, joints (count of nonzero), names} of one per-joint coefficient."""
    nonzero = values != 0.0
    return {"max": float(np.max(values, initial=0.0)), "joints": int(np.count_nonzero(nonzero)),
            "names": [n for n, flag in zip(names, nonzero) if flag]}


def plant_model_error(robot: RobotModel, plant, record: SimRecord, applied: np.ndarray,
                      dynamics: tuple[float, float]) -> dict:
    """What a file plant (:class:`~symosc.sim.mjcf_plant.FilePlant`) has that the controller
    does not model, and how much of it the run met (``plant_model_error`` in the JSON).

    Args:
        robot: the nominal robot (joint names, q layout).
        plant: the file plant.
        record: the run.
        applied: the generalised force the plant applied per step (steps × nv, N·m or N),
            :func:`~symosc.sim.mjcf_plant.applied_torque` of ``record.tau``.
        dynamics: relative differences (M, bias) of the plant from the controller's model
            at the start state (:func:`~symosc.sim.mjcf_plant.dynamics_difference`).

    Returns:
        Per joint coefficient ``{max, joints, names}`` (``joint_damping`` N·m·s/rad or
        N·s/m, ``frictionloss`` N·m or N, ``stiffness`` N·m/rad or N/m; the dofs of a
        motor also carry its ``gear² · damping``), ``unactuated_joints`` with the largest
        torque they were sent and not given, ``actuator_limits`` (limited motors, steps
        the loop clipped at the file's symmetric effort limits, steps the plant clipped
        further), ``joint_limits`` (limited joints, samples within the limit margin),
        ``contacts``, ``other_trees`` (world children not in the robot that move),
        ``passive_extras`` (polynomial damping terms on robot dofs, tendons with
        stiffness, damping or friction, gravity compensation on robot bodies, equality
        constraints, fluid forces), the
        step, integrator and file step, and ``M_rel_diff`` / ``bias_rel_diff``.
    """
    mj, drive = plant.model, plant.drive
    joints, dofs = list(plant.robot_joints), list(plant.robot_dofs)
    names = list(robot.joint_names)
    dof_joint = [names[joints.index(int(mj.dof_jntid[d]))] for d in dofs]
    damping = np.array(mj.dof_damping[dofs], dtype=float)
    if not drive.direct:
        for a, v in zip(drive.actuators, drive.dofs):
            damping[v] += mj.actuator_gear[a, 0] ** 2 * mj.actuator_damping[a]
    steps = record.tau.shape[0]
    actuated = np.zeros(robot.nv, dtype=bool)
    actuated[list(drive.dofs)] = True
    actuated |= drive.direct
    clipped = np.abs(applied - record.tau) > 1e-12 * (1.0 + np.abs(record.tau))
    clipped &= actuated
    unapplied = record.tau[:, ~actuated]
    limited = [(i, j) for i, j in enumerate(joints) if mj.jnt_limited[j]]
    beyond = np.zeros(record.q.shape[0], dtype=bool)
    for i, j in limited:
        q = record.q[:, robot.model.idx_qs[i + 1]]
        low, high = mj.jnt_range[j]
        beyond |= (q - low < mj.jnt_margin[j]) | (high - q < mj.jnt_margin[j])
    robot_roots = {int(mj.body_rootid[mj.jnt_bodyid[j]]) for j in joints}
    trees = {}
    for j in range(mj.njnt):
        root = int(mj.body_rootid[mj.jnt_bodyid[j]])
        if root not in robot_roots:
            tree = trees.setdefault(root, {"root": mj.body(root).name or f"body{root}", "dofs": 0, "free_joint": False})
            tree["dofs"] += (6, 3, 1, 1)[int(mj.jnt_type[j])]  # mjtJoint: free, ball, slide, hinge
            tree["free_joint"] |= int(mj.jnt_type[j]) == 0
    robot_bodies = [b for b in range(1, mj.nbody) if int(mj.body_rootid[b]) in robot_roots]
    return {
        "plant": "file", "source": str(plant.source), "actuation": "direct" if drive.direct else "motors",
        "dt": float(mj.opt.timestep), "file_dt": plant.file_timestep,
        "integrator": plant.integrator,
        "joint_damping": _spread(damping, dof_joint),
        "frictionloss": _spread(np.array(mj.dof_frictionloss[dofs], dtype=float), dof_joint),
        "stiffness": _spread(np.array(mj.jnt_stiffness[joints], dtype=float), names),
        "unactuated_joints": list(drive.unactuated),
        "max_abs_unapplied_tau": float(np.max(np.abs(unapplied), initial=0.0)),
        "disabled_actuators": list(drive.disabled),
        "actuator_limits": {
            "limited_motors": int(sum(bool(mj.actuator_ctrllimited[a] or mj.actuator_forcelimited[a]
                                           or mj.jnt_actfrclimited[mj.actuator_trnid[a, 0]]) for a in drive.actuators)),
            "loop_clipped_steps": int(np.count_nonzero(record.saturated.any(axis=1))) if steps else 0,
            "plant_clipped_steps": int(np.count_nonzero(clipped.any(axis=1))) if steps else 0,
            "max_abs_plant_clip": float(np.max(np.abs(applied - record.tau)[clipped], initial=0.0)),
        },
        "joint_limits": {"limited_joints": len(limited), "samples_at_limit": int(np.count_nonzero(beyond))},
        "contacts": bool(plant.contacts),
        "other_trees": list(trees.values()),
        "passive_extras": {
            "polynomial_damping_dofs": int(np.count_nonzero(np.any(mj.dof_dampingpoly[dofs] != 0, axis=1))),
            "passive_tendons": int(np.count_nonzero((mj.tendon_stiffness != 0) | (mj.tendon_damping != 0)
                                                    | (mj.tendon_frictionloss != 0))),
            "gravcomp_bodies": int(np.count_nonzero(mj.body_gravcomp[robot_bodies])),
            "equality_constraints": int(mj.neq),
            "fluid": bool(mj.opt.density > 0.0 or mj.opt.viscosity > 0.0),
        },
        "M_rel_diff": dynamics[0],
        "bias_rel_diff": dynamics[1],
        "definition": "what the plant (the MJCF file's compiled model) has that the controller does not model; "
                      "M_rel_diff = ||M_plant - M|| / ||M||, bias_rel_diff the same for the bias at the start q and "
                      "a seeded v ~ N(0, 1), M and bias of the controller's model (Frobenius norms, robot dofs)",
    }


def _model_error_lines(err: dict) -> list[str]:
    """Summary lines of ``plant_model_error``."""
    def coefficient(key: str, label: str, unit: str) -> str:
        c = err[key]
        return f"{label} max {c['max']:.3g} {unit} on {c['joints']} joint(s)" if c["joints"] else f"no {label}"

    limits, trees = err["actuator_limits"], err["other_trees"]
    disabled = f" ({len(err['disabled_actuators'])} file actuators disabled)" if err["disabled_actuators"] else ""
    lines = [f"  plant: the file's model ({err['source']}): {err['integrator']}, dt {err['dt']:g} s (file "
             f"{err['file_dt']:g} s), contacts {'on' if err['contacts'] else 'off'}, actuation {err['actuation']}"
             + disabled,
             "  not in the controller's model: " + "; ".join([
                 coefficient("joint_damping", "damping", "N·m·s/rad"),
                 coefficient("frictionloss", "frictionloss", "N·m"),
                 coefficient("stiffness", "stiffness", "N·m/rad")]),
             f"  unactuated joints: {', '.join(err['unactuated_joints']) or 'none'}"
             + (f" (max |tau| not applied {err['max_abs_unapplied_tau']:.3g} N·m)" if err["unactuated_joints"] else "")
             + f"; plant clipped the torque on {limits['plant_clipped_steps']} steps"
             + f"; joint limits reached on {err['joint_limits']['samples_at_limit']} samples",
             "  other trees: " + (", ".join(f"{t['root']} ({t['dofs']} dofs{', free' if t['free_joint'] else ''})"
                                           for t in trees) or "none")
             + f"; M, bias differ from the controller's by {err['M_rel_diff']:.2g}, "
               f"{err['bias_rel_diff']:.2g} (relative)"]
    extras = [f"{key.replace('_', ' ')}: {value}" for key, value in err["passive_extras"].items() if value]
    if extras:
        lines.append("  also in the plant: " + ", ".join(extras))
    return lines


def summary_text(doc: dict) -> str:
    """Human-readable summary of a run document (printed by ``symosc simulate``)."""
    lines = [f"{doc['robot']} {doc['controller']} {doc['scenario']}: {doc['steps']} control steps, "
             f"dt {doc['dt']:g} s, control_dt {doc['control_dt']:g} s, {doc['simulated_time']:.3f} s "
             f"simulated in {doc['wall_time_s']:.2f} s"]
    for task in doc["tasks"]:
        parts = []
        for key, label, scale, unit in (("pos_m", "position", 1e3, "mm"), ("pos_rad", "joints", 1e3, "mrad"),
                                        ("ang_rad", "angle", 1e3, "mrad")):
            if f"rms_{key}" in task:
                parts.append(f"{label} rms {task[f'rms_{key}'] * scale:.4g} {unit}, max "
                             f"{task[f'max_{key}'] * scale:.4g} {unit}, final {task[f'final_{key}'] * scale:.4g} {unit}")
        lines.append(f"  task {task['name']}: " + "; ".join(parts))
    posture = doc["posture"]
    lines.append(f"  posture error rms {posture['rms_rad']:.4g} rad, final {posture['final_rad']:.4g} rad")
    lines.append(f"  max |tau| {doc['max_abs_tau']:.4g} N·m, saturations {doc['saturation_count']}"
                 f" ({doc['saturated_steps']} steps), chattering index {doc['chattering_index_Nm']:.4g} N·m")
    if "admittance" in doc:
        adm = doc["admittance"]
        line = (f"  admittance: q - q_r rms {1e3 * adm['joints_rad']['rms']:.4g} mrad, peak "
                f"{1e3 * adm['joints_rad']['max']:.4g} mrad")
        if "beta_rad" in adm:
            line += (f"; beta - beta_r rms {1e3 * adm['beta_rad']['rms']:.4g} mrad, peak "
                     f"{1e3 * adm['beta_rad']['max']:.4g} mrad")
        lines.append(line)
    if "reference_agreement" in doc:
        lines.append(f"  generated vs numpy reference: max relative torque difference "
                     f"{doc['reference_agreement']['max_rel_tau_diff']:.3g}")
    if "null_space" in doc:
        ns = doc["null_space"]
        lines.append(f"  null-space task acceleration ratio: max {ns['max_ratio']} over "
                     f"{ns['resolved_steps']} resolved steps, run ratio {ns['run_ratio']:.3g}")
    if doc.get("plant_model_error"):
        lines.extend(_model_error_lines(doc["plant_model_error"]))
    lines.append(f"  diverged: {'yes (' + doc['diverged_reason'] + ')' if doc['diverged'] else 'no'}")
    return "\n".join(lines)
