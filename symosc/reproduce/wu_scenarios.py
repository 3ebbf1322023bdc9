"""References and interactions of Wu, Ott, Dietrich's Experiments #1 and #2 on ``g1_upper``.

Profiles are (value, first, second time derivative) triples built from the minimum-jerk
step s(τ) of :func:`symosc.sim.trajectory.min_jerk`, so every reference starts at the
start pose (q_rest) at rest and is twice differentiable:

- :class:`Sine`: A e(t) sin(2π t / T), envelope e = s(t / 1 s);
- :class:`Pulse`: A (s((t − t_on)/r) − s((t − t_off)/r)): 0 → A from t_on, A → 0 from
  t_off, each transition r long;
- :class:`PulseTrain`: the trapezoid wave 0 → A (r), hold h, A → 0 (r), hold h, repeated
  with period 2 (r + h) from ``delay`` on.

The references of a level are the image of a joint path q_d(t) = q_start + profiles
(:func:`tabulate`): x_d = p(q_d), R_d = R(q_d), ẋ_d = J q̇_d, ẍ_d = J q̈_d + J̇ q̇_d per pose level,
the joints themselves on the joint level, so the references of the square hierarchy are
consistent and the path's conditioning is known beforehand (the paper's Fig. 2 prints no
amplitudes; a task-space design of sines on each hand drove g1_upper's arms into their
straight-arm singularity within 1 s, σ_min(J) 7e-5).

Experiment #1 (:func:`experiment1_path`, fast, asynchronous): the elbows bend first
(:data:`ELBOW_BEND`), then every joint moves on its own sine (periods 1.7-3.3 s) and the
shoulder rolls (L4) on trapezoids (±0.15 rad, 0.6 s ramps). Peak TCP reference speeds: :func:`peak_speeds`.

Experiment #2 (:func:`experiment2_path`, :class:`Interaction`): slow references and the
paper's four interactions (Sec. IV-B), all on the plant only:

- a compliant block in front of the left TCP: a unilateral spring-damper on the TCP along
  world +x, F_x = −max(0, k δ + d δ̇) for penetration δ = x − x_wall > 0 (k = 2000 N/m,
  d = 20 N·s/m; the face :data:`BLOCK_DEPTH` behind the left TCP's reference where it
  rests in the block, 5-24 s);
- −20 N·m on the first waist joint (8-13 s), :data:`SHOULDER_TORQUE` on the second joint of
  the right arm (22-26 s) and of the left arm (28-33 s), the shoulder rolls (L4);
- a push on the right TCP between 17 and 20 s, (−20, 0, 0) N (world, toward the torso: a
  downward push straightens g1's arm into its singularity, σ_min(J) 2.4e-3, and OSF diverged).

Each switches on and off by a 0.3 s minimum-jerk ramp. The torque and forces are turned
into the external joint torque τ_ext = Σ τ_joint + J_pᵀ F (Pinocchio frame Jacobians of the
plant's nominal model at the tick's state, world axes) and held over the control period,
which is also the plant's physics step (1 ms), so the spring acts on the TCP as a force
updated every physics step would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from symosc.robot import RobotModel
from symosc.sim.trajectory import TWO_PI, min_jerk

#: Torque on each shoulder roll in Experiment #2 (N·m). The paper's +35 N·m holds L4 K_4⁻¹ τ =
#: 0.35 rad off its reference, which with the hands held drove g1_upper's right arm into its
#: singularity (σ_min(J) 1.2e-4, PDMT with the observer diverged); 10 N·m (0.1 rad) is also
#: below the G1's 25 N·m shoulder-roll effort limit.
SHOULDER_TORQUE = 10.0
#: Penetration of the left TCP's reference into the block at rest (m).
BLOCK_DEPTH = 0.04
#: Envelope of the sines (s): their amplitude grows from 0 by a minimum-jerk ramp.
SINE_RAMP = 1.0


def _step(t: float, start: float, ramp: float) -> np.ndarray:
    s, ds, dds = min_jerk((t - start) / ramp)
    return np.array([s, ds / ramp, dds / ramp**2])


@dataclass(frozen=True)
class Sine:
    """A e(t) sin(2π t / T) (amplitude in m or rad, period s)."""

    amplitude: float
    period: float

    def __call__(self, t: float) -> np.ndarray:
        e, de, dde = _step(t, 0.0, SINE_RAMP)
        w = TWO_PI / self.period
        sn, cs = math.sin(w * t), math.cos(w * t)
        return self.amplitude * np.array([e * sn, de * sn + e * w * cs, dde * sn + 2 * de * w * cs - e * w * w * sn])


@dataclass(frozen=True)
class Pulse:
    """0 → ``amplitude`` from ``on``, back to 0 from ``off`` (s), minimum-jerk ramps of ``ramp`` s."""

    amplitude: float
    on: float
    off: float
    ramp: float = 0.3

    def __call__(self, t: float) -> np.ndarray:
        return self.amplitude * (_step(t, self.on, self.ramp) - _step(t, self.off, self.ramp))


@dataclass(frozen=True)
class PulseTrain:
    """Trapezoid wave: 0 → A in ``ramp`` s, hold ``hold`` s, back to 0, hold, repeated from ``delay``."""

    amplitude: float
    ramp: float
    hold: float
    delay: float = 0.0

    def __call__(self, t: float) -> np.ndarray:
        if t < self.delay:
            return np.zeros(3)
        tau = (t - self.delay) % (2.0 * (self.ramp + self.hold))
        return Pulse(self.amplitude, 0.0, self.ramp + self.hold, self.ramp)(tau)


def _sum(profiles, t: float) -> np.ndarray:
    return sum((p(t) for p in profiles), np.zeros(3))


#: A joint path: (joint name, profiles summed on top of its q_start value (rad)) pairs.
JointPath = tuple


def joint_state(robot: RobotModel, path: JointPath, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, q̇, q̈) of ``path`` at time t (s): q_start plus the summed profiles per joint."""
    q, dq, ddq = (np.asarray(robot.q_start, float).copy(), np.zeros(robot.nv), np.zeros(robot.nv))
    for name, profiles in path:
        index = robot.model.joints[robot.model.getJointId(name)].idx_v
        phi = _sum(profiles, t)
        q[index] += phi[0]
        dq[index] += phi[1]
        ddq[index] += phi[2]
    return q, dq, ddq


@dataclass(frozen=True, eq=False)
class TabulatedReferences:
    """Every level's reference on the control grid (:class:`symosc.sim.trajectory.References`'s
    ``at`` interface): the laws' inputs ``x<i>_d``, ``R<i>_d``, ``v<i>_d``, ``a<i>_d`` and
    ``q_rest``, and the loop's targets, at t = k Δt (the nearest grid point).

    Attributes:
        robot: the robot whose tasks are the levels.
        dt: grid step (s).
        inputs: {name: (K, ...) array}.
        targets: per level {"p": (K, 3), "R": (K, 3, 3)} or {"q": (K, m)}.
        q: (K, nq) the joint path the references are the image of.
    """

    robot: RobotModel
    dt: float
    inputs: dict
    targets: tuple
    q: np.ndarray

    def at(self, t: float) -> tuple[dict, list[dict]]:
        k = min(int(round(t / self.dt)), len(self.q) - 1)
        inputs = {name: value[k] for name, value in self.inputs.items()}
        inputs["q_rest"] = np.asarray(self.robot.q_rest, float)
        return inputs, [{key: value[k] for key, value in target.items()} for target in self.targets]


def tabulate(robot: RobotModel, path: JointPath, duration: float, dt: float) -> TabulatedReferences:
    """The task references that ``path`` realises (Pinocchio, the nominal model): per pose
    level x_d = p(q), R_d = R(q), v_d = J q̇, a_d = J q̈ + J̇ q̇ (frame origin, world axes; the
    kept rows), per joint level its joints' q, q̇, q̈ (rad)."""
    model, data = robot.model, robot.model.createData()
    steps = int(round(duration / dt)) + 1
    frames = [None if task.kind == "joints" else model.getFrameId(task.frame) for task in robot.tasks]
    inputs = {}
    targets = [{"q": np.zeros((steps, t.dim))} if f is None else {"p": np.zeros((steps, 3)), "R": np.zeros((steps, 3, 3))}
               for t, f in zip(robot.tasks, frames)]
    for i, task in enumerate(robot.tasks, start=1):
        keys = ("x", "v", "a") if task.kind == "joints" else ("x", "R", "v", "a")
        sizes = {"x": task.dim if task.kind == "joints" else 3, "R": (3, 3), "v": task.dim, "a": task.dim}
        inputs.update({f"{key}{i}_d": np.zeros((steps, *np.atleast_1d(sizes[key]))) for key in keys})
    qs = np.zeros((steps, robot.nq))
    for k in range(steps):
        q, dq, ddq = joint_state(robot, path, k * dt)
        qs[k] = q
        pin.forwardKinematics(model, data, q, dq, ddq)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for i, (task, frame, target) in enumerate(zip(robot.tasks, frames, targets), start=1):
            rows = list(task.rows)
            if frame is None:
                target["q"][k] = q[rows]
                for key, value in (("x", q), ("v", dq), ("a", ddq)):
                    inputs[f"{key}{i}_d"][k] = value[rows]
                continue
            placement = data.oMf[frame]
            J = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            acc = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED).vector
            target["p"][k], target["R"][k] = placement.translation, placement.rotation
            inputs[f"x{i}_d"][k], inputs[f"R{i}_d"][k] = placement.translation, placement.rotation
            inputs[f"v{i}_d"][k], inputs[f"a{i}_d"][k] = (J @ dq)[rows], acc[rows]
    return TabulatedReferences(robot, dt, inputs, tuple(targets), qs)


def _arm(side: str, **profiles) -> JointPath:
    return tuple((f"{side}_{name}_joint", value) for name, value in profiles.items())


#: Bend of both elbows that Experiments #1 and #2 start with (rad): at q_rest (elbow 1.2 rad)
#: each arm is 0.25-0.3 rad from its straight-arm singularity (shoulder yaw and wrist roll
#: axes aligned; σ_min of the hand's 6 × 6 arm Jacobian 0.014 at q_rest, 0.002 at +0.25,
#: 0.046 at −0.5 rad).
ELBOW_BEND = -0.5


def experiment1_path() -> JointPath:
    """Experiment #1: fast asynchronous joint sines (periods 1.7-3.3 s) and trapezoids (the
    shoulder rolls, L4), after bending the elbows by :data:`ELBOW_BEND` in 2 s."""
    bend = Pulse(ELBOW_BEND, 0.0, math.inf, 2.0)
    waist = (("waist_yaw_joint", (Sine(0.12, 3.3),)), ("waist_roll_joint", (Sine(0.04, 2.6),)),
             ("waist_pitch_joint", (Sine(0.06, 2.9),)))
    left = _arm("left", shoulder_pitch=(Sine(0.09, 2.3),), shoulder_roll=(PulseTrain(0.15, 0.6, 1.2, 2.0),),
                shoulder_yaw=(Sine(0.04, 3.1),), elbow=(bend, Sine(0.07, 2.7)), wrist_roll=(Sine(0.09, 1.9),),
                wrist_pitch=(Sine(0.09, 2.2),), wrist_yaw=(Sine(0.09, 2.5),))
    right = _arm("right", shoulder_pitch=(Sine(0.12, 1.9),), shoulder_roll=(PulseTrain(-0.15, 0.6, 1.2, 2.9),),
                 shoulder_yaw=(Sine(0.05, 2.6),), elbow=(bend, Sine(0.1, 2.1)), wrist_roll=(Sine(0.12, 1.7),),
                 wrist_pitch=(Sine(0.12, 2.4),), wrist_yaw=(Sine(0.12, 2.8),))
    return waist + left + right


def experiment2_path(scale: float = 1.0) -> JointPath:
    """Experiment #2: slow references. Both elbows bend by :data:`ELBOW_BEND` at 1-5 s (the
    left TCP moves ≈ 10 cm forward, into the block); the left shoulder pitch lifts the arm back
    out of it (+0.35 rad) at 24-28 s; slow sines on the right shoulder pitch (10 s) and the
    waist yaw (12 s). ``scale`` multiplies every time."""
    s = scale
    return (("waist_yaw_joint", (Sine(0.05, 12.0 * s),)),
            ("left_elbow_joint", (Pulse(ELBOW_BEND, 1.0 * s, math.inf, 4.0 * s),)),
            ("left_shoulder_pitch_joint", (Pulse(0.35, 24.0 * s, math.inf, 4.0 * s),)),
            ("right_elbow_joint", (Pulse(ELBOW_BEND, 1.0 * s, math.inf, 4.0 * s),)),
            ("right_shoulder_pitch_joint", (Sine(0.1, 10.0 * s),)))


@dataclass(frozen=True)
class Interaction:
    """The plant-side interactions of Experiment #2 (times s, torques N·m, forces N).

    Attributes:
        joint_torques: (joint name, :class:`Pulse`) pairs.
        contact_frame: frame of the compliant block's contact (the left TCP).
        wall_x: world x of the block's face (m); inf: no block.
        stiffness, damping: the block (N/m, N·s/m).
        push_frame, push: the frame pushed and the force pulse per world axis.
    """

    joint_torques: tuple
    contact_frame: str = "left_rubber_hand"
    wall_x: float = math.inf
    stiffness: float = 2000.0
    damping: float = 20.0
    push_frame: str = "right_rubber_hand"
    push: tuple = ((), (), ())

    @staticmethod
    def paper(wall_x: float, scale: float = 1.0, joint_torques: bool = True, push: bool = True) -> "Interaction":
        """Wu Sec. IV-B's interactions (see the module docstring), the block's face at
        ``wall_x`` (m, world x; inf: no block); ``scale`` multiplies every time."""
        s = scale
        torques = (("waist_yaw_joint", Pulse(-20.0, 8.0 * s, 13.0 * s)),
                   ("right_shoulder_roll_joint", Pulse(SHOULDER_TORQUE, 22.0 * s, 26.0 * s)),
                   ("left_shoulder_roll_joint", Pulse(SHOULDER_TORQUE, 28.0 * s, 33.0 * s))) if joint_torques else ()
        return Interaction(joint_torques=torques, wall_x=wall_x,
                           push=((Pulse(-20.0, 17.0 * s, 20.0 * s),), (), ()) if push else ((), (), ()))


class InteractionTorque:
    """τ_ext(t, q, q̇) of an :class:`Interaction` on ``robot`` (the plant's model), N·m."""

    def __init__(self, robot: RobotModel, interaction: Interaction):
        self.model, self.interaction = robot.model, interaction
        self.data = robot.model.createData()
        self.joints = [(robot.model.joints[robot.model.getJointId(name)].idx_v, pulse)
                       for name, pulse in interaction.joint_torques]
        self.contact = robot.model.getFrameId(interaction.contact_frame)
        self.pushed = robot.model.getFrameId(interaction.push_frame)

    def contact_force(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F (3,) N world, J_p (3, nv)) of the block on the contact frame at (q, q̇)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.contact, pin.LOCAL_WORLD_ALIGNED)[:3]
        depth = self.data.oMf[self.contact].translation[0] - self.interaction.wall_x
        force = np.zeros(3)
        if depth > 0.0:
            force[0] = -max(0.0, self.interaction.stiffness * depth + self.interaction.damping * (J[0] @ dq))
        return force, J

    def __call__(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        tau = np.zeros(self.model.nv)
        for index, pulse in self.joints:
            tau[index] += pulse(t)[0]
        force, J = self.contact_force(q, dq)  # also the kinematics of the push below
        tau += J.T @ force
        push = np.array([_sum(axis, t)[0] for axis in self.interaction.push])
        if np.any(push):
            J_push = pin.getFrameJacobian(self.model, self.data, self.pushed, pin.LOCAL_WORLD_ALIGNED)[:3]
            tau += J_push.T @ push
        return tau


def peak_speeds(references: TabulatedReferences) -> list[float]:
    """Peak reference speed per level: ‖v_d,lin‖ (m/s) of pose levels, ‖q̇_d‖ (rad/s) of joint levels."""
    peaks = []
    for i, task in enumerate(references.robot.tasks, start=1):
        v = references.inputs[f"v{i}_d"]
        v = v if task.kind == "joints" else v[:, np.asarray(task.rows) < 3]
        peaks.append(float(np.linalg.norm(v, axis=1).max()))
    return peaks


def wall_position(references: TabulatedReferences, t: float, depth: float = 0.0) -> float:
    """World x of a block face ``depth`` m behind level 1's reference position at time t (s)."""
    return float(references.targets[0]["p"][min(int(round(t / references.dt)), len(references.q) - 1), 0]) - depth
