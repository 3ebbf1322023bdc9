"""The human operator of an admittance experiment: a seeded, smooth wrench on the handle.

The operator (scenario table ``[operator]``, :class:`OperatorSpec`) pushes and turns the
handle with a wrench w(t) = (f_x, f_y, f_z, τ_x, τ_y, τ_z) (N, N·m, world axes, at the
handle frame's origin), one signal per sensor axis a:

    w_a(t) = A_a e(t) (1/K) Σ_k sin(2π f_ak t + φ_ak),

K sinusoids with frequencies f_ak uniform in the band [f_lo, f_hi] (Hz) and phases φ_ak
uniform in [0, 2π), drawn from ``numpy.random.default_rng(seed)`` for all six axes (an
axis' signal does not depend on which other axes are driven); e(t) = s(t / T_ramp) is the
minimum-jerk ramp from 0 to 1 (:func:`~symosc.sim.trajectory.min_jerk`). So |w_a| ≤ A_a
and |ẇ_a| ≤ A_a (2π f_hi + 1.875 / T_ramp) (1.875 = max ds/dτ of the minimum-jerk
profile): :meth:`OperatorWrench.rate_bound`.

The admittance paper's operator applies "random movements" through a Schunk F/T sensor
between the handle and the robot (Section 4); here the force/torque sensor is ideal: its
reading at a control step is the operator wrench at that instant (the handle's own
inertia is part of the robot's last link, so nothing else loads the sensor), plus
optional Gaussian noise (``force_noise_std`` N, ``torque_noise_std`` N·m, seeded with
``[seed, 1]``). The plant receives the same wrench, without noise, through MuJoCo's
``xfrc_applied`` at every physics step (:mod:`symosc.sim.loop`), unless ``on_plant =
false``: then the operator is a pure input of the admittance model and no load on the
robot (the admittance paper's "best scenario" without disturbance, Section 4).

Which axes are driven: those with an amplitude in the scenario that the robot's
``[admittance] axes`` read (the operator handles the robot through its sensor interface),
so one scenario serves robots with different axes; a robot without ``[admittance]`` gets
every axis with an amplitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symosc.sim.scenario import SENSOR_AXES, OperatorSpec
from symosc.sim.trajectory import TWO_PI, min_jerk

#: max over τ ∈ [0, 1] of the minimum-jerk profile's ds/dτ (at τ = 1/2).
MIN_JERK_RATE = 1.875


@dataclass(frozen=True, eq=False)
class OperatorWrench:
    """The operator's wrench signal and its ideal (optionally noisy) F/T sensor.

    Attributes:
        frame: the frame (plant site) the wrench acts at.
        amplitude: (6,) A_a of the driven axes, 0 elsewhere (N, N·m).
        frequency: (6, K) f_ak (Hz).
        phase: (6, K) φ_ak (rad).
        ramp_time: T_ramp (s).
        noise_std: (6,) sensor noise standard deviations (N, N·m).
        seed: the spec's seed.
        on_plant: the wrench acts on the plant too.
    """

    frame: str
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    ramp_time: float
    noise_std: np.ndarray
    seed: int
    on_plant: bool = True

    def __call__(self, t: float) -> np.ndarray:
        """w(t) (6,): N, N·m, world axes at the frame origin."""
        envelope = min_jerk(t / self.ramp_time)[0]
        waves = np.sin(TWO_PI * self.frequency * t + self.phase).mean(axis=1)
        return self.amplitude * envelope * waves

    def rate_bound(self) -> np.ndarray:
        """Bound on |ẇ_a| per axis (N/s, N·m/s): A_a (2π max_k f_ak + 1.875 / T_ramp)."""
        return self.amplitude * (TWO_PI * self.frequency.max(axis=1) + MIN_JERK_RATE / self.ramp_time)

    def sensor(self) -> "WrenchSensor":
        """A new sensor of this wrench (its noise generator at the start)."""
        return WrenchSensor(self)


class WrenchSensor:
    """Ideal F/T sensor at the handle: reads w(t) plus seeded Gaussian noise."""

    def __init__(self, wrench: OperatorWrench):
        self.wrench = wrench
        self.rng = np.random.default_rng([wrench.seed, 1])

    def read(self, t: float) -> np.ndarray:
        """The measured wrench at t (6,), N and N·m, world axes at the handle origin."""
        value = self.wrench(t)
        if np.any(self.wrench.noise_std > 0.0):
            value = value + self.wrench.noise_std * self.rng.standard_normal(6)
        return value


def operator_wrench(spec: OperatorSpec, robot) -> OperatorWrench:
    """The operator of ``spec`` acting on ``robot`` (a :class:`~symosc.robot.RobotModel`).

    The handle frame and the driven axes follow the robot's ``admittance`` table when it
    has one (module docstring).
    """
    admittance = getattr(robot, "admittance", None)
    frame = spec.frame
    if frame == "handle":
        frame = admittance.handle if admittance is not None else robot.tasks[0].frame
    amplitude = np.asarray(spec.amplitude, dtype=float)
    if admittance is not None:
        amplitude = np.where([axis in admittance.axes for axis in SENSOR_AXES], amplitude, 0.0)
    rng = np.random.default_rng(spec.seed)
    low, high = spec.band
    frequency = rng.uniform(low, high, (6, spec.components))
    phase = rng.uniform(0.0, TWO_PI, (6, spec.components))
    noise = np.array([spec.force_noise_std] * 3 + [spec.torque_noise_std] * 3)
    return OperatorWrench(frame, amplitude, frequency, phase, spec.ramp_time, noise, spec.seed, spec.on_plant)

