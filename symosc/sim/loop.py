"""Closed loop: a controller (generated or numpy) drives the MuJoCo plant.

Timing. Control steps k = 0..K-1 at t_k = k·control_dt; each holds its torque (zero-order
hold) over ``substeps = control_dt / timestep`` physics steps (``mj_step``, integrator of
the plant). At every t_k (and at t_K = duration) the true state is recorded with the
task errors against the reference at t_k; then the controller is evaluated on the
measured state (true state + Gaussian noise, seeded), and with ``delay_steps = 1`` the
torque applied over [t_k, t_k+1) is the one computed at t_(k-1) (at k = 0 the one
computed at t_0). The applied torque is clipped at the effort limits (N·m or N); a
(step, joint) pair whose command exceeded its limit counts as one saturation.

Floating base: the free joint has no actuators; τ (base wrench in base-link axes, then
joint torques) enters ``qfrc_applied = T τ`` (:func:`symosc.sim.plant.velocity_map`), or a
``plant_step`` (the hydrodynamic plant, :mod:`symosc.sim.hydro_plant`) applies it with its
own forces at every physics step.

Divergence: the run stops early (``diverged = True``) when the state is not finite,
MuJoCo reports a bad acceleration, |q̇| exceeds 1e3, or a task error exceeds the
scenario's thresholds (m, rad).

Operator (optional, :mod:`symosc.sim.operator`): its wrench acts on the plant at every
physics step (``xfrc_applied``, with the scenario's [wrench] if both are given; not with
``on_plant = false``), and at
every control step its F/T sensor reading is the controller input ``wrench`` (6: N, N·m,
world axes at the handle), recorded in ``SimRecord.wrench``. A policy that reports
per-step ``signals`` (e.g. the admittance references ``q_r``) has them recorded by name.

Null-space probe (optional): at each step the controller is evaluated a second time with
K_np = K_nd = 0, giving τ_0 = τ − N_(k+1) τ_null. MuJoCo's accelerations
q̈ = ``mj_forward`` with ctrl τ and with ctrl τ_0 at the true state differ by Δq̈ =
M⁻¹ N τ_null; the recorded ratio ‖J Δq̈‖ / (σ_max(J) ‖Δq̈‖) (J: task 1's kept rows,
world axes; an Euler task's J_aω = T⁻¹ J_gω) is the fraction of the null-space
acceleration seen by the task: 0 for a dynamically consistent projector, O(1) for an
inconsistent one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from symosc.robot import RobotModel
from symosc.sim.plant import (frame_site, joint_mapping, mujoco_state_from_pinocchio, pinocchio_state_from_mujoco,
                              task_sites, velocity_map)
from symosc.sim.operator import OperatorWrench
from symosc.sim.scenario import DivergenceSpec, WrenchSpec
from symosc.sim.trajectory import References
from symosc.symbolic.euler import numeric_euler, wrap_angle

MAX_SPEED = 1e3  # rad/s or m/s: faster is divergence
PROBE_RESOLUTION = 1e-3  # see SimRecord.null_total_acc


@dataclass(frozen=True)
class LoopOptions:
    """Timing, sensing and safety options of one closed-loop run.

    Attributes:
        duration: simulated time (s).
        control_dt: control period (s), an integer multiple of the plant timestep.
        delay_steps: 0, or 1 for a one-control-step computation delay.
        q_std, dq_std: sensor noise standard deviations (rad, rad/s; or m, m/s).
        noise_seed: seed of the noise generator.
        effort_limits: |τ| limits per velocity index (inf: none), or None.
        wrench: external wrench, or None.
        operator: the operator's wrench and F/T sensor, or None.
        divergence: early-stop thresholds.
        probe_null_space: record the null-space probe (see module docstring).
    """

    duration: float
    control_dt: float
    delay_steps: int = 0
    q_std: float = 0.0
    dq_std: float = 0.0
    noise_seed: int = 0
    effort_limits: tuple[float, ...] | None = None
    wrench: WrenchSpec | None = None
    operator: OperatorWrench | None = None
    divergence: DivergenceSpec = DivergenceSpec()
    probe_null_space: bool = False


@dataclass(frozen=True, eq=False)
class SimRecord:
    """Time series of a run (K control steps recorded, K + 1 state samples).

    Attributes:
        t: sample times (K+1,), s.
        q, dq: true state (K+1, nq), (K+1, nv).
        tau_cmd: controller output (K, nv), N·m; tau: applied after delay and clipping.
        saturated: (K, nv) True where |tau_cmd| exceeded the effort limit.
        status: controller status output (K,).
        task_errors: per task (K+1, m_i): reference minus actual on the kept rows
            (position m, orientation log3(R_d Rᵀ) rad, world axes; joints rad or m;
            Euler angles wrap(O_d − O), rad).
        posture_error: q ⊖ q_rest(t) (K+1, nv), rad.
        shadow_tau: torque of the shadow controller at the same measurements (K, nv), or None.
        null_ratio, null_task_acc: null-space probe per step (K,): ratio (1) and
            ‖J Δq̈‖ (m/s² or rad/s²); None when not probed.
        null_acc: ‖Δq̈‖ per step (K,) (rad/s²), or None.
        null_total_acc: ‖q̈‖ with the full torque per step (K,) (rad/s²), or None.
            A step resolves the probe when ‖Δq̈‖ >= PROBE_RESOLUTION ‖q̈‖: below that the
            difference of two ``mj_forward`` accelerations is dominated by the rounding
            (~1e-16 ‖q̈‖) of the total acceleration rather than by Δq̈.
        null_torque_rel: ‖τ − τ_0‖ / ‖τ‖ per step (K,), or None; a resolved step also
            needs this >= PROBE_RESOLUTION (else torque rounding dominates).
        diverged: the run stopped early; reason says why.
        wall_time: wall-clock time of the loop (s).
        wrench: the operator's F/T sensor reading per control step (K, 6), N and N·m,
            world axes at the handle; None without an operator.
        signals: per-step outputs the policy reported, {name: (K, size)}.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    saturated: np.ndarray
    status: np.ndarray
    task_errors: tuple
    posture_error: np.ndarray
    shadow_tau: np.ndarray | None
    null_ratio: np.ndarray | None
    null_task_acc: np.ndarray | None
    null_acc: np.ndarray | None
    null_total_acc: np.ndarray | None
    null_torque_rel: np.ndarray | None
    diverged: bool
    reason: str
    timestep: float
    control_dt: float
    wall_time: float
    wrench: np.ndarray | None = None
    signals: dict = field(default_factory=dict)


class StateMap:
    """Fast Pinocchio ↔ MuJoCo state and torque maps for a fixed-base plant.

    The plant may hold other trees (a file plant's free objects): only the robot's
    qpos/qvel entries are read and written.

    Args:
        model: the robot's Pinocchio model.
        mj_model: the plant; its joints are named like the model's.
        drive: how the torque reaches a file plant (:class:`~symosc.sim.mjcf_plant.Drive`:
            ``ctrl = tau · ctrl_per_torque`` on its motors, or ``qfrc_applied``); None: the
            rebuilt plant's gear-1 motors, one per dof (``ctrl = tau``).
    """

    def __init__(self, model: pin.Model, mj_model: mujoco.MjModel, drive=None):
        self.model, self.mj_model, self.drive = model, mj_model, drive
        maps = joint_mapping(model, mj_model)
        self.simple = all(jm.kind in ("revolute", "prismatic") for jm in maps)
        self.qpos_index = np.array([jm.qposadr for jm in maps])  # q[idx_q] = qpos[qposadr]
        self.dof_index = np.array([jm.dofadr + k for jm in maps for k in range(jm.nv)])
        self.qpos_slots = np.array([jm.qposadr + k for jm in maps  # every qpos entry of the robot
                                    for k in range({"spherical": 4, "free_flyer": 7}.get(jm.kind, 1))])
        if drive is None:
            self.actuators = np.array([a for jm in maps for a in jm.actuator_ids])
            self.act_dofs = np.array([jm.idx_v + k for jm in maps for k in range(len(jm.actuator_ids))])
            self.ctrl_scale = 1.0
        else:
            self.actuators, self.act_dofs = np.array(drive.ctrl_index, int), np.array(drive.dofs, int)
            self.ctrl_scale = np.array(drive.ctrl_per_torque, float)
        # a floating base (free joint) has no actuators: τ enters qfrc_applied = T τ
        self.floating = any(jm.kind == "free_flyer" for jm in maps)
        if self.floating and drive is not None:
            raise NotImplementedError("closed loop: a floating-base robot runs on the rebuilt plant only")

    def read(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in Pinocchio conventions from MuJoCo's qpos, qvel."""
        if self.simple:
            return d.qpos[self.qpos_index].copy(), d.qvel[self.dof_index].copy()
        return pinocchio_state_from_mujoco(self.model, self.mj_model, d.qpos, d.qvel)

    def write(self, d: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
        """MuJoCo's qpos, qvel of the robot's joints from a Pinocchio state (q, v)."""
        if self.simple:
            d.qpos[self.qpos_index], d.qvel[self.dof_index] = q, v
            return
        qpos, qvel = mujoco_state_from_pinocchio(self.model, self.mj_model, q, v)
        d.qpos[self.qpos_slots], d.qvel[self.dof_index] = qpos[self.qpos_slots], qvel[self.dof_index]

    def set_ctrl(self, d: mujoco.MjData, tau: np.ndarray) -> None:
        """Actuator controls (or applied forces) from a Pinocchio-order torque (N·m or N)."""
        if self.drive is not None and self.drive.direct:
            d.qfrc_applied[self.dof_index] = tau
            return
        if self.floating:  # base wrench in base-link axes, joint torques: qfrc = T τ
            d.qfrc_applied[:] = velocity_map(self.model, self.mj_model, self.read(d)[0]) @ tau
            return
        d.ctrl[self.actuators] = tau[self.act_dofs] * self.ctrl_scale


def start_data(robot: RobotModel, mj_model: mujoco.MjModel, states: StateMap | None = None) -> mujoco.MjData:
    """New data of the plant at ``robot.q_start``, at rest (qpos, qvel only: no kinematics yet).

    Args:
        robot: the nominal robot.
        mj_model: its plant.
        states: the state map of the pair (default: a new one).
    """
    d = mujoco.MjData(mj_model)
    (states or StateMap(robot.model, mj_model)).write(d, np.asarray(robot.q_start, dtype=float), np.zeros(robot.nv))
    return d


def start_poses(robot: RobotModel, mj_model: mujoco.MjModel, states: StateMap | None = None) -> list:
    """Start poses of the task frames, the poses the references are relative to.

    Args:
        robot: the nominal robot.
        mj_model: its plant.
        states: the state map of the pair (default: a new one).

    Returns:
        Per task of ``robot``: (position (m), rotation world <- frame) of its site at
        ``robot.q_start`` (``mj_kinematics``), or None for a joint task.
    """
    d = start_data(robot, mj_model, states)
    mujoco.mj_kinematics(mj_model, d)
    return [None if s < 0 else (d.site_xpos[s].copy(), d.site_xmat[s].reshape(3, 3).copy())
            for s in task_sites(robot, mj_model)]


def task_errors(robot: RobotModel, d: mujoco.MjData, sites: list[int], targets: list[dict],
                q: np.ndarray) -> list[np.ndarray]:
    """Errors on the kept rows of every task (position m, orientation rad, world axes;
    Euler tasks: the kept angles of O_d − O wrapped to (−π, π], rad, as the laws wrap them)."""
    errors = []
    for task, site, target in zip(robot.tasks, sites, targets):
        if task.kind == "joints":
            actual = pin.difference(robot.model, pin.neutral(robot.model), q)[list(task.rows)]
            errors.append(target["q"] - actual)
            continue
        if task.kind == "euler":
            O = numeric_euler(d.site_xmat[site].reshape(3, 3), task.convention)[0]
            errors.append(wrap_angle(target["O"] - O)[list(task.rows)])
            continue
        full = np.zeros(6)
        full[:3] = target["p"] - d.site_xpos[site]
        full[3:] = pin.log3(target["R"] @ d.site_xmat[site].reshape(3, 3).T)
        errors.append(full[list(task.rows)])
    return errors


def _too_large(robot: RobotModel, errors: list[np.ndarray], limits: DivergenceSpec) -> str:
    for task, error in zip(robot.tasks, errors):
        if task.kind == "joints":
            continue
        rows = np.asarray(task.rows)
        if task.kind == "euler":  # every row an angle
            rows = rows + 3
        pos, ang = np.linalg.norm(error[rows < 3]), np.linalg.norm(error[rows >= 3])
        if pos > limits.position_m:
            return f"task '{task.name}' position error {pos:.3g} m > {limits.position_m} m"
        if ang > limits.angle_rad:
            return f"task '{task.name}' angle error {ang:.3g} rad > {limits.angle_rad} rad"
    return ""


def _site_body(robot: RobotModel, mj_model: mujoco.MjModel, frame: str, what: str) -> tuple[int, int]:
    """(site, body) of a frame where a wrench acts ("task": task 1's frame)."""
    frame = robot.tasks[0].frame if frame == "task" else frame
    site = frame_site(mj_model, frame)
    if site < 0:
        raise ValueError(f"{what} frame '{frame}' is not a site of the plant")
    return site, int(mj_model.site_bodyid[site])


def _wrench_at_body(d: mujoco.MjData, site: int, body: int, wrench: np.ndarray) -> np.ndarray:
    """The ``xfrc_applied`` row (force, torque about the body's COM) of ``wrench`` =
    (force N, torque N·m, world axes) acting at the site's origin."""
    lever = d.site_xpos[site] - d.xipos[body]  # m, world
    return np.r_[wrench[:3], wrench[3:] + np.cross(lever, wrench[:3])]


def run_loop(robot: RobotModel, mj_model: mujoco.MjModel, policy, references: References,
             options: LoopOptions, shadow=None, extra_inputs: dict | None = None,
             states: StateMap | None = None, plant_step=None) -> SimRecord:
    """Simulate ``policy`` on the plant from ``robot.q_start`` at rest.

    Args:
        robot: the nominal robot (tasks, q_start; the plant was built from its model).
        mj_model: the plant.
        policy: the controller, called ``policy(q=, dq=, **references)`` → {"tau", "status"}
            (a generated ``tau`` function or :class:`~symosc.sim.reference.ReferenceOSC`).
        references: reference trajectories (controller inputs by name).
        options: loop options.
        shadow: optional second controller evaluated on the same measurements; its torque
            is recorded, never applied.
        extra_inputs: constant controller inputs (e.g. gains ``kp_null``) passed to
            ``policy`` and ``shadow`` at every step, overriding their defaults.
        states: the state and torque map of the pair (a file plant's, with its
            :class:`~symosc.sim.mjcf_plant.Drive`); default: the rebuilt plant's.
        plant_step: ``plant_step(d, tau)`` advances the plant one physics step with τ held
            (e.g. :func:`symosc.sim.hydro_plant.step`, which adds the hydrodynamic forces);
            default: τ through :meth:`StateMap.set_ctrl`, then ``mj_step``.

    Returns:
        The :class:`SimRecord`.
    """
    timestep = float(mj_model.opt.timestep)
    substeps = int(round(options.control_dt / timestep))
    if substeps < 1 or abs(substeps * timestep - options.control_dt) > 1e-9 * options.control_dt:
        raise ValueError(f"control_dt {options.control_dt} s is not a multiple of the timestep {timestep} s")
    steps = int(round(options.duration / options.control_dt))
    nq, nv, ntask = robot.nq, robot.nv, len(robot.tasks)
    states = states or StateMap(robot.model, mj_model)
    sites = task_sites(robot, mj_model)
    d = start_data(robot, mj_model, states)
    mujoco.mj_forward(mj_model, d)
    rng = np.random.default_rng(options.noise_seed)
    limits = np.full(nv, np.inf) if options.effort_limits is None else np.asarray(options.effort_limits, float)

    t = np.arange(steps + 1) * options.control_dt
    q_log, dq_log = np.zeros((steps + 1, nq)), np.zeros((steps + 1, nv))
    tau_cmd, tau_log = np.zeros((steps, nv)), np.zeros((steps, nv))
    saturated, status = np.zeros((steps, nv), dtype=bool), np.zeros(steps)
    errors = [np.zeros((steps + 1, task.dim)) for task in robot.tasks]
    posture = np.zeros((steps + 1, nv))
    shadow_tau = np.zeros((steps, nv)) if shadow is not None else None
    probe = options.probe_null_space
    null_ratio, null_task, null_acc, null_total, null_torque = (np.zeros((5, steps)) if probe else (None,) * 5)
    scratch = mujoco.MjData(mj_model) if probe else None
    wrench, operator = options.wrench, options.operator
    if wrench is not None:
        wrench_site, wrench_body = _site_body(robot, mj_model, wrench.frame, "wrench")
        wrench_value = np.r_[wrench.force, wrench.torque]
    sensor, wrench_log, pushing = None, None, operator is not None and operator.on_plant
    if operator is not None:
        operator_site, operator_body = _site_body(robot, mj_model, operator.frame, "operator")
        sensor, wrench_log = operator.sensor(), np.zeros((steps, 6))
    signals = {}
    bad_qacc = int(mujoco.mjtWarning.mjWARN_BADQACC)

    fixed = {name: np.asarray(value, dtype=float) for name, value in (extra_inputs or {}).items()}
    previous, diverged, reason, k = None, False, "", 0
    start = time.perf_counter()
    for k in range(steps + 1):
        mujoco.mj_kinematics(mj_model, d)  # site poses of the current state
        q, dq = states.read(d)
        inputs, targets = references.at(t[k])
        inputs.update(fixed)
        q_log[k], dq_log[k] = q, dq
        errs = task_errors(robot, d, sites, targets, q)
        for i in range(ntask):
            errors[i][k] = errs[i]
        posture[k] = pin.difference(robot.model, inputs["q_rest"], q)
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            diverged, reason = True, "non-finite state"
        elif d.warning[bad_qacc].number > 0:
            diverged, reason = True, "MuJoCo reported a bad acceleration (state reset)"
        elif np.max(np.abs(dq)) > MAX_SPEED:
            diverged, reason = True, f"joint speed above {MAX_SPEED:g}"
        else:
            reason = _too_large(robot, errs, options.divergence)
            diverged = bool(reason)
        if diverged or k == steps:
            break
        q_m, dq_m = q, dq
        if options.q_std > 0.0 or options.dq_std > 0.0:
            dq_m = dq + options.dq_std * rng.standard_normal(nv)
            noise = options.q_std * rng.standard_normal(nv)
            q_m = pin.integrate(robot.model, q, noise) if not states.simple else q + noise
        if sensor is not None:
            inputs["wrench"] = wrench_log[k] = sensor.read(t[k])
        out = policy(q=q_m, dq=dq_m, **inputs)
        tau_cmd[k], status[k] = out["tau"], float(np.max(out["status"]))
        for name, value in out.get("signals", {}).items():
            value = np.asarray(value, dtype=float).reshape(-1)
            signals.setdefault(name, np.zeros((steps, value.size)))[k] = value
        if shadow is not None:
            shadow_tau[k] = shadow(q=q_m, dq=dq_m, **inputs)["tau"]
        if probe:
            tau_0 = policy(q=q_m, dq=dq_m, **{**inputs, "kp_null": np.zeros(nv), "kd_null": np.zeros(nv)})["tau"]
            null_ratio[k], null_task[k], null_acc[k], null_total[k] = _null_probe(mj_model, d, scratch, states,
                                                                   sites[0], robot.tasks[0], tau_cmd[k], tau_0)
            null_torque[k] = np.linalg.norm(tau_cmd[k] - tau_0) / max(np.linalg.norm(tau_cmd[k]), 1e-300)
        applied = tau_cmd[k] if options.delay_steps == 0 or previous is None else previous
        previous = tau_cmd[k]
        saturated[k] = np.abs(applied) > limits
        tau_log[k] = np.clip(applied, -limits, limits)
        if plant_step is None:
            states.set_ctrl(d, tau_log[k])
        for s in range(substeps):
            time_now = t[k] + s * timestep
            pushed = wrench is not None and wrench.start <= time_now < wrench.end
            if wrench is not None or pushing:
                d.xfrc_applied[:] = 0.0
                if s > 0 and (pushed or pushing):
                    mujoco.mj_kinematics(mj_model, d)
                if pushed:
                    d.xfrc_applied[wrench_body] += _wrench_at_body(d, wrench_site, wrench_body, wrench_value)
                if pushing:
                    d.xfrc_applied[operator_body] += _wrench_at_body(d, operator_site, operator_body,
                                                                     operator(time_now))
            if plant_step is None:
                mujoco.mj_step(mj_model, d)
            else:
                plant_step(d, tau_log[k])
    wall = time.perf_counter() - start
    n = k if diverged else steps  # control steps taken
    cut = slice(0, k + 1)
    return SimRecord(
        t=t[cut], q=q_log[cut], dq=dq_log[cut], tau_cmd=tau_cmd[:n], tau=tau_log[:n],
        saturated=saturated[:n], status=status[:n], task_errors=tuple(e[cut] for e in errors),
        posture_error=posture[cut], shadow_tau=None if shadow_tau is None else shadow_tau[:n],
        null_ratio=None if not probe else null_ratio[:n], null_task_acc=None if not probe else null_task[:n],
        null_acc=None if not probe else null_acc[:n], null_total_acc=None if not probe else null_total[:n],
        null_torque_rel=None if not probe else null_torque[:n],
        diverged=diverged, reason=reason,
        timestep=timestep, control_dt=options.control_dt, wall_time=wall,
        wrench=None if wrench_log is None else wrench_log[:n], signals={key: v[:n] for key, v in signals.items()})


def _null_probe(mj_model, d, scratch, states: StateMap, site: int, task, tau: np.ndarray,
                tau_0: np.ndarray) -> tuple[float, float, float, float]:
    """(ratio, ‖J Δq̈‖, ‖Δq̈‖, ‖q̈‖) from two ``mj_forward`` calls at the true state of ``d``."""
    scratch.qpos[:], scratch.qvel[:] = d.qpos, d.qvel
    scratch.xfrc_applied[:] = d.xfrc_applied
    accelerations = []
    for torque in (tau, tau_0):
        states.set_ctrl(scratch, torque)
        mujoco.mj_forward(mj_model, scratch)
        accelerations.append(scratch.qacc.copy())
    delta = accelerations[0] - accelerations[1]  # MuJoCo dof order
    if task.kind == "joints":
        J = np.zeros((task.dim, mj_model.nv))
        J[np.arange(task.dim), states.dof_index[list(task.rows)]] = 1.0
    else:
        jacp, jacr = np.zeros((3, mj_model.nv)), np.zeros((3, mj_model.nv))
        mujoco.mj_jacSite(mj_model, scratch, jacp, jacr, site)
        if task.kind == "euler":  # J_aω = T(O)⁻¹ J_gω of the kept angles
            jacr = numeric_euler(scratch.site_xmat[site].reshape(3, 3), task.convention)[1] @ jacr
            J = jacr[list(task.rows)]
        else:
            J = np.vstack([jacp, jacr])[list(task.rows)]
    task_acc = float(np.linalg.norm(J @ delta))
    joint_acc = float(np.linalg.norm(delta))
    scale = np.linalg.norm(J, 2) * joint_acc
    return (task_acc / scale if scale > 0.0 else 0.0), task_acc, joint_acc, float(np.linalg.norm(accelerations[0]))
