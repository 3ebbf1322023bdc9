"""Scenario + start pose → reference trajectories in numpy (x_d, R_d, v_d, a_d, q_rest(t)).

Each task reference is the start pose of the task frame moved by an offset scaled by a
time profile φ(t):

* ``line``: φ(t) = s(t / T), the minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ for
  τ ∈ [0, 1] (s = 1 after T), so velocity and acceleration are zero at both ends;
* ``hold``: φ = 1 (a constant reference, i.e. a step at t = 0);
* ``sine``: φ_i(t) = e(t) sin(2π f_i t) per axis, e(t) = s(t / ramp_time).

Position: p_d = p_0 + o ⊙ φ(t) (m, world axes); v_d = o ⊙ φ̇, a_d = o ⊙ φ̈.
Orientation: R_d = exp(θ(t) â) R_0 with a fixed world axis â, θ = |r| φ_r(t), so
ω_d = θ̇ â and α_d = θ̈ â exactly (rad, rad/s, rad/s², world axes).
Joint tasks: q_d = q_0 + joints·φ_r(t) per kept joint.
Euler tasks (``kind = "euler"``, angles O = (α, β, γ) of :mod:`symosc.symbolic.euler`):
the rotation vector r is read in angle space, component k as the offset of angle k,
O_d = O_0 + r φ_r(t) with O_0 the angles of the start pose, Ȯ_d = r φ̇_r, Ö_d = r φ̈_r
(rad, rad/s, rad/s², Euler-angle rates, not world angular velocities). For ``xyz``
(R = Rz(γ) Ry(β) Rx(α)) near O_0 = 0 this is the rotation exp(θ â) R_0 to first order;
elsewhere, and for ``zyz``, it is a straight line in angle space. O_d is not wrapped:
the laws and the recorded errors wrap O_d − O to (−π, π].

Mapping onto a task's kept rows: the offset (position) or rotation vector is projected
onto the kept rows (angle indices 0-2 for Euler tasks; other components set to 0); if a non-zero offset has no component
on a kept row, its whole magnitude goes to the first kept row (e.g. the y-line of a task
that keeps only x moves along x). Tasks without position rows use
``rotation_orientation_task`` instead of ``rotation``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from symosc.robot import RobotModel, Task
from symosc.sim.scenario import PostureSpec, ReferenceSpec, Scenario

TWO_PI = 2.0 * math.pi


def min_jerk(tau: float) -> tuple[float, float, float]:
    """s(τ), ds/dτ, d²s/dτ² of the minimum-jerk profile, clamped to [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    return (t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
            30.0 * t2 * (1.0 - 2.0 * tau + t2),
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2))


def _timed_min_jerk(t: float, start: float, duration: float) -> np.ndarray:
    s, ds, dds = min_jerk((t - start) / duration)
    return np.array([s, ds / duration, dds / duration**2])


def _enveloped_sine(t: float, frequency: float, ramp: float) -> np.ndarray:
    """e(t) sin(ωt) with its first two time derivatives."""
    e, de, dde = _timed_min_jerk(t, 0.0, ramp)
    w = TWO_PI * frequency
    sn, cs = math.sin(w * t), math.cos(w * t)
    return np.array([e * sn, de * sn + e * w * cs, dde * sn + 2.0 * de * w * cs - e * w * w * sn])


def profile(spec: ReferenceSpec, t: float, frequency: float) -> np.ndarray:
    """(φ, φ̇, φ̈) at time t (s) of the reference type, for one axis of ``frequency`` Hz."""
    if spec.type == "line":
        return _timed_min_jerk(t, 0.0, spec.move_time)
    if spec.type == "sine":
        return _enveloped_sine(t, frequency, spec.ramp_time)
    return np.array([1.0, 0.0, 0.0])


def _on_rows(vector, kept: list[int]) -> np.ndarray:
    """Project a 3-vector onto the kept axes; fall back to the first kept axis."""
    vector = np.asarray(vector, dtype=float)
    out = np.zeros(3)
    out[kept] = vector[kept]
    if kept and np.linalg.norm(vector) > 0.0 and not np.any(out):
        out[kept[0]] = np.linalg.norm(vector)
    return out


@dataclass(frozen=True, eq=False)
class TaskReference:
    """Reference of task ``index`` (1-based), relative to its start pose."""

    index: int
    task: Task
    spec: ReferenceSpec
    p0: np.ndarray  # m, world: start position of the frame origin
    R0: np.ndarray  # world <- frame at the start
    offset: np.ndarray  # m per world axis (position), after row mapping
    rotation: np.ndarray  # rad, rotation vector (world), after row mapping
    q0: np.ndarray  # joint tasks: start values of the kept joints (rad or m)
    O0: np.ndarray = field(default_factory=lambda: np.zeros(3))  # euler tasks: angles (α, β, γ) of R0 (rad)

    def at(self, t: float) -> tuple[dict, dict]:
        """Controller inputs at time t, and the full reference for metrics.

        Returns:
            ({``x<i>_d`` or ``O<i>_d``, ``R<i>_d``, ``v<i>_d``, ``a<i>_d``} as the controller
            expects them, {``p``: (3,), ``R``: (3, 3)}, {``q``: (m,)} or {``O``: (3,)} for
            error computation).
        """
        i, task, spec = self.index, self.task, self.spec
        if task.kind == "joints":
            phi = profile(spec, t, spec.rotation_frequency)
            return ({f"x{i}_d": self.q0 + spec.joints * phi[0],
                     f"v{i}_d": np.full(task.dim, spec.joints * phi[1]),
                     f"a{i}_d": np.full(task.dim, spec.joints * phi[2])},
                    {"q": self.q0 + spec.joints * phi[0]})
        if task.kind == "euler":
            phi = profile(spec, t, spec.rotation_frequency)
            O, rows = self.O0 + self.rotation * phi[0], list(task.rows)
            return ({f"O{i}_d": O[rows], f"v{i}_d": (self.rotation * phi[1])[rows],
                     f"a{i}_d": (self.rotation * phi[2])[rows]}, {"O": O})
        phis = np.array([profile(spec, t, f) for f in spec.frequency])  # (3 axes, 3 orders)
        p = self.p0 + self.offset * phis[:, 0]
        v6 = np.concatenate([self.offset * phis[:, 1], np.zeros(3)])
        a6 = np.concatenate([self.offset * phis[:, 2], np.zeros(3)])
        R = self.R0
        angle = np.linalg.norm(self.rotation)
        if angle > 0.0:
            axis = self.rotation / angle
            theta = angle * profile(spec, t, spec.rotation_frequency)
            R = pin.exp3(axis * theta[0]) @ self.R0
            v6[3:], a6[3:] = axis * theta[1], axis * theta[2]
        rows = list(task.rows)
        inputs = {f"v{i}_d": v6[rows], f"a{i}_d": a6[rows]}
        if task.has_position:
            inputs[f"x{i}_d"] = p
        if task.has_orientation:
            inputs[f"R{i}_d"] = R
        return inputs, {"p": p, "R": R}


@dataclass(frozen=True, eq=False)
class PostureReference:
    """q_rest(t) = integrate(q_rest, delta ⊙ φ(t)) (rad), or constant q_rest."""

    model: pin.Model
    q_rest: np.ndarray
    spec: PostureSpec | None
    delta: np.ndarray  # nv

    def at(self, t: float) -> np.ndarray:
        spec = self.spec
        if spec is None:
            return self.q_rest
        if spec.type == "line":
            phi = _timed_min_jerk(t, spec.start, spec.move_time)[0]
        else:
            phi = _enveloped_sine(t, spec.frequency, spec.ramp_time)[0]
        return pin.integrate(self.model, self.q_rest, self.delta * phi)


@dataclass(frozen=True, eq=False)
class References:
    """All references of a run: tasks in priority order and the posture."""

    tasks: tuple[TaskReference, ...]
    posture: PostureReference

    def at(self, t: float) -> tuple[dict, list[dict]]:
        """(controller inputs incl. ``q_rest``, per-task full references) at time t (s)."""
        inputs, full = {}, []
        for reference in self.tasks:
            values, target = reference.at(t)
            inputs.update(values)
            full.append(target)
        inputs["q_rest"] = self.posture.at(t)
        return inputs, full


def build_references(robot: RobotModel, scenario: Scenario, start_poses: list[tuple],
                     q_start_tangent: np.ndarray) -> References:
    """References of every task of ``robot`` for ``scenario``.

    Args:
        robot: the robot whose tasks are referenced (the nominal one).
        scenario: the scenario.
        start_poses: per task, (p0 (3,), R0 (3, 3)) of its frame at ``q_start`` (world);
            ignored for joint tasks.
        q_start_tangent: pin.difference(neutral, q_start) (nv): joint values of q_start.
    """
    from symosc.errors import InputError

    from symosc.symbolic.euler import numeric_euler

    spec = scenario.reference
    tasks = []
    for i, (task, pose) in enumerate(zip(robot.tasks, start_poses), start=1):
        euler = task.kind == "euler"
        linear = [r for r in task.rows if r < 3] if task.kind not in ("joints", "euler") else []
        angular = list(task.rows) if euler else [r - 3 for r in task.rows if r >= 3] if task.kind != "joints" else []
        rotation = spec.rotation if task.has_position else spec.rotation_orientation_task
        p0, R0 = pose if pose is not None else (np.zeros(3), np.eye(3))
        tasks.append(TaskReference(
            index=i, task=task, spec=spec, p0=np.array(p0, dtype=float), R0=np.array(R0, dtype=float),
            offset=_on_rows(spec.position, linear), rotation=_on_rows(rotation, angular),
            q0=np.asarray(q_start_tangent, dtype=float)[list(task.rows)] if task.kind == "joints" else np.zeros(0),
            O0=numeric_euler(R0, task.convention)[0] if euler else np.zeros(3)))
    delta = np.zeros(robot.nv)
    if scenario.posture is not None:
        values = np.asarray(scenario.posture.delta, dtype=float)
        if values.size not in (1, robot.nv):
            raise InputError(f"{scenario.source}: field posture.delta: expected 1 or {robot.nv} "
                             f"values for robot '{robot.name}', got {values.size}")
        delta = np.broadcast_to(values, (robot.nv,)).copy()
    posture = PostureReference(robot.model, np.asarray(robot.q_rest, dtype=float), scenario.posture, delta)
    return References(tuple(tasks), posture)
