"""Run record → metrics: per-task errors, posture error, torques, saturation, probes.

Per sample the task error is split into its position part (kept linear rows, Euclidean
norm, m) and its angle part (kept angular rows of log3(R_d Rᵀ), norm, rad); RMS is
sqrt(mean of the squared norms over all samples t_0..t_K), max the largest norm, final
the norm at the last sample. Joint tasks report the norm of q_d − q as ``*_pos_rad``.
The posture (null-space) error is ‖q ⊖ q_rest(t)‖ (rad) over all joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def summarize(robot: RobotModel, record: SimRecord, *, controller: str, scenario: str,
              duration: float) -> dict:
    """The JSON document of a run (DESIGN contract 4, plus extra fields).

    Contract fields: ``robot``, ``controller``, ``scenario``, ``dt`` (physics step, s),
    ``control_dt`` (s), ``duration`` (scenario duration, s), ``diverged``, ``max_abs_tau``
    (N·m or N, applied torque), ``tasks``. Extra: ``simulated_time``, ``steps``,
    ``diverged_reason``, ``saturation_count`` ((step, joint) pairs clipped),
    ``saturated_steps``, ``max_abs_tau_per_joint``, ``posture`` (rad), ``status_max``,
    ``wall_time_s``, and when recorded ``reference_agreement`` and ``null_space``.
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
                 f" ({doc['saturated_steps']} steps)")
    if "reference_agreement" in doc:
        lines.append(f"  generated vs numpy reference: max relative torque difference "
                     f"{doc['reference_agreement']['max_rel_tau_diff']:.3g}")
    if "null_space" in doc:
        ns = doc["null_space"]
        lines.append(f"  null-space task acceleration ratio: max {ns['max_ratio']} over "
                     f"{ns['resolved_steps']} resolved steps, run ratio {ns['run_ratio']:.3g}")
    lines.append(f"  diverged: {'yes (' + doc['diverged_reason'] + ')' if doc['diverged'] else 'no'}")
    return "\n".join(lines)
