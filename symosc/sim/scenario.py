"""Scenarios as data: TOML files → frozen :class:`Scenario`.

Built-in scenarios live in ``symosc/sim/scenarios/<name>.toml`` (``line``, ``hold``,
``sine``, ``push``, ``nullspace``); any other TOML file with the same schema can be given
by path. Every reference is relative to the task's start pose (the pose of the task
frame at ``robot.q_start``); see :mod:`symosc.sim.trajectory` for how a reference maps
onto a task's kept rows. Schema (units SI, vectors in world = base axes)::

    name = "line"               # optional, default: file stem
    description = "..."
    duration = 2.5              # s, total simulated time
    delay_steps = 0             # 0 or 1: torque computed at t_k is applied at t_(k+delay)
    [reference]
    type = "line"               # line | hold | sine
    position = [0, 0.2, 0]      # m: line: total displacement; hold: constant offset;
                                #    sine: amplitude per axis
    rotation = [0, 0, 0]        # rad, rotation vector (axis·angle) for tasks WITH position rows
    rotation_orientation_task = [0, 0, 0.3]  # rad, used instead by tasks without position rows
    joints = 0.2                # rad (or m) for joint tasks, every kept joint
    move_time = 2.0             # s (line): duration of the minimum-jerk profile
    frequency = [0.5, 0.5, 0.5] # Hz (sine), per position axis
    rotation_frequency = 0.5    # Hz (sine), rotation and joint tasks
    ramp_time = 0.5             # s (sine): minimum-jerk envelope from 0 to 1
    [posture]                   # optional: posture reference q_rest(t) = q_rest ⊕ delta·φ(t)
    type = "sine"               # line | sine
    delta = [0.3, 0, 0.3, 0, 0.3, 0, 0]   # rad, scalar or one per velocity index
    start = 0.0                 # s (line)
    move_time = 1.0             # s (line)
    frequency = 0.5             # Hz (sine)
    ramp_time = 0.5             # s (sine)
    [wrench]                    # optional: external wrench through MuJoCo xfrc_applied
    frame = "task"              # "task" (task 1's frame) or a frame (= plant site) name
    force = [0, 20, 0]          # N, world axes, applied at the frame origin
    torque = [0, 0, 0]          # N·m, world axes
    start = 0.5                 # s
    end = 1.0                   # s (window [start, end))
    [operator]                  # optional: the operator of an admittance experiment
                                #   (symosc.sim.operator: seeded sums of sinusoids, ramped in)
    frame = "handle"            # "handle" (the robot's [admittance] handle, else task 1's
                                #   frame) or a frame (= plant site) name
    amplitude = { tau_y = 1.5, tau_z = 1.5 }  # N or N·m per sensor axis f_x f_y f_z tau_x
                                #   tau_y tau_z (world axes at the frame origin); only the
                                #   axes the robot's [admittance] reads are driven
    band = [0.1, 0.5]           # Hz, frequencies of the sinusoids
    components = 3              # sinusoids per axis
    ramp_time = 1.0             # s, minimum-jerk ramp-in
    seed = 0                    # frequencies, phases and sensor noise
    force_noise_std = 0.0       # N, F/T sensor noise (the plant gets the noise-free wrench)
    torque_noise_std = 0.0      # N·m
    on_plant = true             # false: the wrench drives the sensor only (no load on the
                                #   robot: the admittance paper's disturbance-free simulation)
    [noise]
    q_std = 0.0                 # rad (or m), Gaussian sensor noise on q
    dq_std = 0.0                # rad/s (or m/s), on dq
    seed = 0
    [plant]                     # plant only: the controller does not know these
    joint_damping = 0.0         # N·m·s/rad
    joint_frictionloss = 0.0    # N·m
    timestep = 0.001            # s, physics step dividing the control period (default: the
                                #    largest <= 1 ms)
    integrator = "implicitfast"
    [divergence]
    position_m = 0.5            # stop when a task position error exceeds this
    angle_rad = 1.5             # or an angle error exceeds this
"""

from __future__ import annotations

import importlib.resources
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from symosc.errors import InputError

#: Sensor axes in wrench order (N, N, N, N·m, N·m, N·m), world axes at the handle origin.
SENSOR_AXES = ("f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z")
REFERENCE_TYPES = ("line", "hold", "sine")
POSTURE_TYPES = ("line", "sine")


@dataclass(frozen=True)
class ReferenceSpec:
    """Task reference relative to the start pose (see module docstring for units)."""

    type: str = "hold"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation_orientation_task: tuple[float, float, float] = (0.0, 0.0, 0.0)
    joints: float = 0.0
    move_time: float = 1.0
    frequency: tuple[float, float, float] = (0.5, 0.5, 0.5)
    rotation_frequency: float = 0.5
    ramp_time: float = 0.5


@dataclass(frozen=True)
class PostureSpec:
    """Posture reference change q_rest(t) = q_rest ⊕ delta·φ(t)."""

    type: str = "sine"
    delta: tuple[float, ...] = (0.0,)
    start: float = 0.0
    move_time: float = 1.0
    frequency: float = 0.5
    ramp_time: float = 0.5


@dataclass(frozen=True)
class WrenchSpec:
    """External wrench at a frame origin over [start, end) (N, N·m, world axes)."""

    frame: str = "task"
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start: float = 0.0
    end: float = 0.0


@dataclass(frozen=True)
class OperatorSpec:
    """Scenario table ``[operator]`` (the signal: :mod:`symosc.sim.operator`).

    Attributes:
        frame: "handle" (the robot's ``[admittance] handle``, else task 1's frame) or a
            frame name.
        amplitude: A_a per sensor axis in :data:`SENSOR_AXES` order (N, N·m); 0: not driven.
        band: (f_lo, f_hi) of the sinusoids' frequencies (Hz), 0 < f_lo ≤ f_hi.
        components: K, sinusoids per axis.
        ramp_time: T_ramp of the minimum-jerk ramp-in (s).
        seed: seed of the frequencies and phases (and, with [seed, 1], of the sensor noise).
        force_noise_std, torque_noise_std: sensor noise standard deviations (N, N·m).
        on_plant: the wrench also acts on the plant (False: on the sensor only).
    """

    frame: str = "handle"
    amplitude: tuple[float, ...] = (0.0,) * 6
    band: tuple[float, float] = (0.1, 0.5)
    components: int = 3
    ramp_time: float = 1.0
    seed: int = 0
    force_noise_std: float = 0.0
    torque_noise_std: float = 0.0
    on_plant: bool = True


@dataclass(frozen=True)
class NoiseSpec:
    """Gaussian sensor noise (standard deviations) and its seed."""

    q_std: float = 0.0
    dq_std: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class PlantSpec:
    """Plant-only options: joint damping and dry friction, physics step, integrator."""

    joint_damping: float = 0.0
    joint_frictionloss: float = 0.0
    timestep: float | None = None  # None: the largest step <= 1 ms dividing control_dt
    integrator: str = "implicitfast"


@dataclass(frozen=True)
class DivergenceSpec:
    """Early-stop thresholds on the task errors."""

    position_m: float = 0.5
    angle_rad: float = 1.5


@dataclass(frozen=True)
class Scenario:
    """A closed-loop experiment, independent of the robot and the controller."""

    name: str
    description: str
    duration: float
    reference: ReferenceSpec
    posture: PostureSpec | None = None
    wrench: WrenchSpec | None = None
    operator: OperatorSpec | None = None
    noise: NoiseSpec = NoiseSpec()
    plant: PlantSpec = PlantSpec()
    divergence: DivergenceSpec = DivergenceSpec()
    delay_steps: int = 0
    source: str = ""


def scenarios_dir() -> Path:
    """Folder of the built-in scenario files."""
    return Path(str(importlib.resources.files("symosc.sim") / "scenarios"))


def builtin_scenarios() -> list[str]:
    """Names of the built-in scenarios."""
    return sorted(p.stem for p in scenarios_dir().glob("*.toml"))


class _Table:
    """Typed, validated access to one TOML table; unknown keys are errors."""

    def __init__(self, data, where: str, prefix: str):
        if not isinstance(data, dict):
            raise InputError(f"{where}: field {prefix.rstrip('.') or 'root'}: expected a table")
        self.data, self.where, self.prefix, self.used = data, where, prefix, set()

    def _fail(self, key: str, message: str):
        raise InputError(f"{self.where}: field {self.prefix}{key}: {message}")

    def number(self, key: str, default, minimum=None, strict=False, integer=False):
        """The number at ``key``, else ``default`` (None: an optional field, absent → None)."""
        self.used.add(key)
        if default is None and key not in self.data:
            return None
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self._fail(key, f"expected a finite number, got {value!r}")
        if integer and value != int(value):
            self._fail(key, f"expected an integer, got {value!r}")
        if minimum is not None and (value < minimum or (strict and value == minimum)):
            self._fail(key, f"must be {'>' if strict else '>='} {minimum}, got {value}")
        return int(value) if integer else float(value)

    def vector(self, key: str, default, size: int | None = 3):
        self.used.add(key)
        value = self.data.get(key, default)
        values = [value] if isinstance(value, (int, float)) and size is None else value
        if (not isinstance(values, list | tuple) or (size is not None and len(values) != size)
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                           for v in values)):
            self._fail(key, f"expected {size or 'one or more'} finite numbers, got {value!r}")
        return tuple(float(v) for v in values)

    def flag(self, key: str, default: bool) -> bool:
        self.used.add(key)
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            self._fail(key, f"expected true or false, got {value!r}")
        return value

    def choice(self, key: str, default: str, options: tuple[str, ...]) -> str:
        self.used.add(key)
        value = self.data.get(key, default)
        if value not in options:
            self._fail(key, f"expected one of {', '.join(options)}, got {value!r}")
        return value

    def text(self, key: str, default: str) -> str:
        self.used.add(key)
        value = self.data.get(key, default)
        if not isinstance(value, str):
            self._fail(key, f"expected a string, got {value!r}")
        return value

    def table(self, key: str):
        self.used.add(key)
        return None if key not in self.data else _Table(self.data[key], self.where, f"{self.prefix}{key}.")

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            self._fail(unknown[0], "unknown field")


def _reference(t: _Table) -> ReferenceSpec:
    d = ReferenceSpec()
    spec = ReferenceSpec(
        type=t.choice("type", d.type, REFERENCE_TYPES),
        position=t.vector("position", d.position),
        rotation=t.vector("rotation", d.rotation),
        rotation_orientation_task=t.vector("rotation_orientation_task", d.rotation_orientation_task),
        joints=t.number("joints", d.joints),
        move_time=t.number("move_time", d.move_time, 0.0, strict=True),
        frequency=t.vector("frequency", d.frequency),
        rotation_frequency=t.number("rotation_frequency", d.rotation_frequency, 0.0),
        ramp_time=t.number("ramp_time", d.ramp_time, 0.0, strict=True),
    )
    if any(f < 0 for f in spec.frequency):
        t._fail("frequency", "frequencies must be >= 0")
    t.done()
    return spec


def _posture(t: _Table) -> PostureSpec:
    d = PostureSpec()
    spec = PostureSpec(type=t.choice("type", d.type, POSTURE_TYPES), delta=t.vector("delta", d.delta, None),
                       start=t.number("start", d.start, 0.0),
                       move_time=t.number("move_time", d.move_time, 0.0, strict=True),
                       frequency=t.number("frequency", d.frequency, 0.0),
                       ramp_time=t.number("ramp_time", d.ramp_time, 0.0, strict=True))
    t.done()
    return spec


def _wrench(t: _Table) -> WrenchSpec:
    d = WrenchSpec()
    spec = WrenchSpec(frame=t.text("frame", d.frame), force=t.vector("force", d.force),
                      torque=t.vector("torque", d.torque), start=t.number("start", d.start, 0.0),
                      end=t.number("end", d.end, 0.0))
    if spec.end < spec.start:
        t._fail("end", f"must be >= start ({spec.start}), got {spec.end}")
    t.done()
    return spec


def _operator(t: _Table) -> OperatorSpec:
    d = OperatorSpec()
    amplitude = t.table("amplitude")
    values = dict.fromkeys(SENSOR_AXES, 0.0)
    if amplitude is not None:
        for axis in amplitude.data:
            if axis not in SENSOR_AXES:
                amplitude._fail(axis, f"unknown sensor axis (expected {', '.join(SENSOR_AXES)})")
            values[axis] = amplitude.number(axis, 0.0, 0.0)
        amplitude.done()
    band = t.vector("band", d.band, 2)
    if not 0.0 < band[0] <= band[1]:
        t._fail("band", f"expected 0 < low <= high (Hz), got {list(band)}")
    spec = OperatorSpec(frame=t.text("frame", d.frame), amplitude=tuple(values.values()), band=band,
                        components=t.number("components", d.components, 1, integer=True),
                        ramp_time=t.number("ramp_time", d.ramp_time, 0.0, strict=True),
                        seed=t.number("seed", d.seed, 0, integer=True),
                        force_noise_std=t.number("force_noise_std", d.force_noise_std, 0.0),
                        torque_noise_std=t.number("torque_noise_std", d.torque_noise_std, 0.0),
                        on_plant=t.flag("on_plant", d.on_plant))
    t.done()
    return spec


def _simple(t: _Table | None, cls, fields: dict):
    if t is None:
        return cls()
    default = cls()
    values = {}
    for key, kind in fields.items():
        if kind == "int":
            values[key] = t.number(key, getattr(default, key), 0, integer=True)
        elif isinstance(kind, tuple):
            values[key] = t.choice(key, getattr(default, key), kind)
        else:
            values[key] = t.number(key, getattr(default, key), 0.0, strict=(kind == "positive"))
    t.done()
    return cls(**values)


def parse_scenario(data: dict, where: str, name: str) -> Scenario:
    """Validate a parsed TOML document into a :class:`Scenario`.

    Raises:
        InputError: a missing, unknown or malformed field (named in the message).
    """
    root = _Table(data, where, "")
    reference = root.table("reference")
    if reference is None:
        raise InputError(f"{where}: missing [reference] table")
    posture, wrench, operator = root.table("posture"), root.table("wrench"), root.table("operator")
    scenario = Scenario(
        name=root.text("name", name),
        description=root.text("description", ""),
        duration=root.number("duration", 1.0, 0.0, strict=True),
        delay_steps=root.number("delay_steps", 0, 0, integer=True),
        reference=_reference(reference),
        posture=None if posture is None else _posture(posture),
        wrench=None if wrench is None else _wrench(wrench),
        operator=None if operator is None else _operator(operator),
        noise=_simple(root.table("noise"), NoiseSpec, {"q_std": "nonneg", "dq_std": "nonneg", "seed": "int"}),
        plant=_simple(root.table("plant"), PlantSpec, {
            "joint_damping": "nonneg", "joint_frictionloss": "nonneg", "timestep": "positive",
            "integrator": ("implicitfast", "euler", "rk4", "implicit")}),
        divergence=_simple(root.table("divergence"), DivergenceSpec,
                           {"position_m": "positive", "angle_rad": "positive"}),
        source=where,
    )
    if scenario.delay_steps > 1:
        raise InputError(f"{where}: field delay_steps: must be 0 or 1, got {scenario.delay_steps}")
    root.done()
    return scenario


def load_scenario(name_or_path: str | Path = "line") -> Scenario:
    """Load a built-in scenario by name, or a scenario TOML file by path.

    Raises:
        InputError: unknown name, missing or malformed file, bad field.
    """
    text = str(name_or_path)
    path = Path(text)
    if text in builtin_scenarios():
        path = scenarios_dir() / f"{text}.toml"
        where = f"scenario '{text}'"
    elif path.suffix == ".toml" or "/" in text:
        if not path.is_file():
            raise InputError(f"{path}: no such scenario file")
        where = str(path)
    else:
        raise InputError(f"unknown scenario '{text}' (built-in: {', '.join(builtin_scenarios())}; "
                         f"or give a .toml file)")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{where}: malformed TOML: {error}") from None
    return parse_scenario(data, where, path.stem)
