"""PNG of a run: task errors, posture error and torques over time (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symosc.plotting import pyplot
from symosc.robot import RobotModel
from symosc.sim.loop import SimRecord
from symosc.sim.metrics import position_angle_norms


def plot_record(robot: RobotModel, record: SimRecord, path: str | Path, title: str = "") -> Path:
    """Write a PNG with task position (mm) and angle (mrad) errors, posture error (rad)
    and applied torques (N·m) against time (s); effort limits dashed."""
    plt = pyplot()
    path = Path(path)
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    ax_pos, ax_ang, ax_post, ax_tau = axes
    for i, task in enumerate(robot.tasks):
        pos, ang = position_angle_norms(robot, record, i)
        if pos is not None:
            label = f"{task.name} ({'joints, mrad' if task.kind == 'joints' else 'mm'})"
            ax_pos.plot(record.t, pos * 1e3, label=label)
        if ang is not None:
            ax_ang.plot(record.t, ang * 1e3, label=task.name)
    ax_pos.set_ylabel("position error [mm]")
    ax_ang.set_ylabel("angle error [mrad]")
    ax_post.plot(record.t, np.linalg.norm(record.posture_error, axis=1), color="tab:green")
    ax_post.set_ylabel("‖q ⊖ q_rest‖ [rad]")
    times = record.t[: record.tau.shape[0]]
    for j in range(record.tau.shape[1]):
        ax_tau.plot(times, record.tau[:, j], lw=0.8, label=robot.model.names[j + 1] if robot.nv <= 8 else None)
    limits = np.asarray(robot.effort_limits, dtype=float)
    finite = limits[np.isfinite(limits)]
    if finite.size and record.tau.size and np.max(np.abs(record.tau)) > 0.5 * finite.min():
        for value in np.unique(finite):
            ax_tau.axhline(value, ls="--", lw=0.5, color="gray")
            ax_tau.axhline(-value, ls="--", lw=0.5, color="gray")
    ax_tau.set_ylabel("τ [N·m]")
    ax_tau.set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, lw=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title + (" — DIVERGED" if record.diverged else ""))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
