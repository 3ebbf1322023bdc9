"""Floating-base scenarios as data: TOML files → frozen :class:`FloatingScenario` → references.

Built-in files live in ``symosc/sim/scenarios/floating/<name>.toml`` (``basso``); any
other TOML file with the same schema can be given by path. The scenario is Basso &
Pettersen's case study (Sec. 5, Figs. 2-4) for a robot whose tasks are, in priority
order, a pose task (y1 of Basso eq. (91)), a position task on the floating base (y2)
and a joint task (y3 = θ − θ_d)::

    name = "basso"
    description = "..."
    duration = 600.0            # s
    [reference]
    crossing_time = 350.0       # s: the ee reference reaches the straight-arm reach
    speed = 0.002               # m/s along the straight arm's axis
    joints = 0.0                # rad: θ_d of the joint task
    [start]
    base_offset = [0, 0.2, -0.1]  # m, world: start base position minus its reference
    base_rotation = [0.1, 0, 0]   # rad, rotation vector (world) of the start base orientation
    bend = [1, 0, -1, 0, -1, 0, 1, 0]  # start joint pattern (times a, see below)
    [controller]
    rank_tolerance = 0.05       # Algorithm 1's relative rank threshold the tpfl law is
                                #   generated with (absent: the controller's default)
    [divergence]
    position_m = 2.0
    angle_rad = 1.5

References (world axes; q_rest is the straight chain): the base reference p_{d,b} is the
base task frame's position at q_rest; the end-effector reference is held at R_d = R_e(q_rest)
and moves along the unit axis â from the base frame to the ee at q_rest, reach ℓ:

    p_{d,e}(t) = p_{d,b} + â (ℓ − s (t_c − t)),  ṗ_{d,e} = s â,  p̈_{d,e} = 0,

so for t > t_c it lies beyond the reach of an arm whose base is at p_{d,b}. In y1's
coordinates (eq. 91) σ̇_d = (R_dᵀ ṗ_{d,e}, 0) and σ̈_d = 0.

Start state (at rest): base at p_{d,b} + base_offset with orientation exp(base_rotation),
joints a·bend, with a ∈ (0, π/2] found by bisection (at the base pose of q_rest) so that
the ee's distance along â from the base is ℓ − s t_c (the x of p_{d,e}(0)): the arm
starts bent, inside its workspace.
"""

from __future__ import annotations

import importlib.resources
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.robot import RobotModel
from symosc.sim.scenario import DivergenceSpec, _Table

BISECTION_STEPS = 60  # a to ~1e-18 rad


@dataclass(frozen=True)
class FloatingScenario:
    """A floating-base experiment (module docstring: fields and units)."""

    name: str
    description: str
    duration: float
    crossing_time: float
    speed: float
    joints: float
    base_offset: tuple[float, float, float]
    base_rotation: tuple[float, float, float]
    bend: tuple[float, ...]
    rank_tolerance: float | None = None
    divergence: DivergenceSpec = DivergenceSpec()
    source: str = ""


def floating_scenarios_dir() -> Path:
    """Folder of the built-in floating-base scenario files."""
    return Path(str(importlib.resources.files("symosc.sim") / "scenarios" / "floating"))


def builtin_floating_scenarios() -> list[str]:
    """Names of the built-in floating-base scenarios."""
    return sorted(p.stem for p in floating_scenarios_dir().glob("*.toml"))


def load_floating_scenario(name_or_path: str | Path = "basso") -> FloatingScenario:
    """A built-in floating-base scenario by name, or a scenario TOML file by path.

    Raises:
        InputError: unknown name, missing or malformed file, bad field (named).
    """
    text = str(name_or_path)
    if text in builtin_floating_scenarios():
        path = floating_scenarios_dir() / f"{text}.toml"
    elif text.endswith(".toml") or Path(text).is_file():
        path = Path(text)
        if not path.is_file():
            raise InputError(f"{path}: no such scenario file")
    else:
        raise InputError(f"unknown floating-base scenario '{text}' (built-in: "
                         f"{', '.join(builtin_floating_scenarios())}; or a TOML file path)")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: malformed TOML: {error}".splitlines()[0]) from None
    return parse_floating_scenario(data, str(path), path.stem)


def parse_floating_scenario(data: dict, where: str, name: str) -> FloatingScenario:
    """Validate a parsed TOML document (``where`` names it in errors)."""
    root = _Table(data, where, "")
    reference, start, limits, law = (root.table(key) for key in ("reference", "start", "divergence", "controller"))
    if reference is None:
        raise InputError(f"{where}: missing [reference] table")
    start = start if start is not None else _Table({}, where, "start.")
    d = DivergenceSpec()
    divergence = d if limits is None else DivergenceSpec(
        position_m=limits.number("position_m", d.position_m, 0.0, strict=True),
        angle_rad=limits.number("angle_rad", d.angle_rad, 0.0, strict=True))
    spec = FloatingScenario(
        name=root.text("name", name), description=root.text("description", ""),
        duration=root.number("duration", 600.0, 0.0, strict=True),
        crossing_time=reference.number("crossing_time", 350.0, 0.0),
        speed=reference.number("speed", 0.002, 0.0),
        joints=reference.number("joints", 0.0),
        base_offset=start.vector("base_offset", (0.0, 0.0, 0.0)),
        base_rotation=start.vector("base_rotation", (0.0, 0.0, 0.0)),
        bend=start.vector("bend", (1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0, 0.0), None),
        rank_tolerance=None if law is None else law.number("rank_tolerance", None, 0.0, strict=True),
        divergence=divergence, source=where)
    for table in (root, reference, start) + tuple(t for t in (limits, law) if t is not None):
        table.done()
    return spec


@dataclass(frozen=True, eq=False)
class BassoReferences:
    """References of the three tasks at time t (module docstring); the loop's ``at``."""

    p_base: np.ndarray  # m, world: p_{d,b}
    axis: np.ndarray  # â, world
    start_distance: float  # m along â at t = 0: ℓ − s t_c
    speed: float  # s, m/s (0: a constant reference)
    R_d: np.ndarray  # world <- desired ee frame
    theta_d: np.ndarray  # rad, joint-task reference
    rows: tuple  # kept rows of the pose task
    q_rest: np.ndarray

    def ee_position(self, t: float) -> np.ndarray:
        """p_{d,e}(t), m, world."""
        return self.p_base + self.axis * (self.start_distance + self.speed * t)

    def at(self, t: float) -> tuple[dict, list[dict]]:
        """(controller inputs incl. ``q_rest``, per-task references for the loop's errors)."""
        rows = list(self.rows)
        p_d = self.ee_position(t)
        v1 = np.r_[self.R_d.T @ (self.speed * self.axis), np.zeros(3)][rows]  # σ̇_d of y1 (91)
        m3 = self.theta_d.size
        inputs = {"x1_d": p_d, "R1_d": self.R_d, "v1_d": v1, "a1_d": np.zeros(len(rows)),
                  "x2_d": self.p_base, "v2_d": np.zeros(3), "a2_d": np.zeros(3),
                  "x3_d": self.theta_d, "v3_d": np.zeros(m3), "a3_d": np.zeros(m3), "q_rest": self.q_rest}
        return inputs, [{"p": p_d, "R": self.R_d}, {"p": self.p_base, "R": np.eye(3)}, {"q": self.theta_d}]


def _check_tasks(robot: RobotModel) -> None:
    kinds = tuple(task.kind for task in robot.tasks)
    if kinds != ("pose", "position", "joints") or not robot.floating_base:
        raise InputError(f"robot '{robot.name}': the basso scenario needs a floating base and the tasks "
                         f"(pose, position, joints) in priority order, got ({', '.join(kinds)})")
    if len(robot.tasks[0].rows) != 6:
        raise InputError(f"task '{robot.tasks[0].name}': the basso scenario needs all 6 rows of the pose task")


def basso_setup(robot: RobotModel, spec: FloatingScenario) -> tuple[np.ndarray, BassoReferences]:
    """Start configuration (nq, Pinocchio order) and references of ``spec`` on ``robot``.

    Raises:
        InputError: the robot's tasks are not (pose, position on the base, joints); the
            ``bend`` pattern's size differs from the joint task's; no a ∈ (0, π/2]
            bends the arm to the start distance.
    """
    _check_tasks(robot)
    ee, base, joints = robot.tasks
    model, data = robot.model, robot.model.createData()
    if len(spec.bend) != joints.dim:
        raise InputError(f"{spec.source}: field start.bend: expected {joints.dim} values "
                         f"(joint task '{joints.name}'), got {len(spec.bend)}")
    ee_id, base_id = model.getFrameId(ee.frame), model.getFrameId(base.frame)

    def frames(q):
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[ee_id].copy(), data.oMf[base_id].translation.copy()

    q_rest = np.asarray(robot.q_rest, dtype=float)
    ee_rest, p_base = frames(q_rest)
    offset = ee_rest.translation - p_base
    reach = float(np.linalg.norm(offset))
    axis = offset / reach
    target = reach - spec.speed * spec.crossing_time  # m along â at t = 0
    rows = np.asarray(joints.rows)

    def bent(a: float) -> np.ndarray:
        v = np.zeros(robot.nv)
        v[rows] = a * np.asarray(spec.bend)
        return pin.integrate(model, q_rest, v)

    def distance(a: float) -> float:
        pose, p = frames(bent(a))
        return float(axis @ (pose.translation - p))

    lo, hi = 0.0, math.pi / 2
    if not distance(hi) <= target <= reach:
        raise InputError(f"{spec.source}: the ee start distance {target:.3g} m (reach {reach:.3g} m − speed × "
                         f"crossing_time) is not reachable by bending the arm with start.bend up to π/2")
    for _ in range(BISECTION_STEPS):  # distance(a) decreases from the reach as the arm bends
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if distance(mid) > target else (lo, mid)
    q_start = bent(0.5 * (lo + hi))
    q_start[0:3] += np.asarray(spec.base_offset)  # free-flyer translation (root placement: identity)
    rotation = pin.exp3(np.asarray(spec.base_rotation)) @ pin.Quaternion(q_start[6], *q_start[3:6]).toRotationMatrix()
    q_start[3:7] = pin.Quaternion(rotation).coeffs()  # (x, y, z, w)
    theta_d = np.full(joints.dim, spec.joints)
    references = BassoReferences(p_base=p_base, axis=axis, start_distance=target, speed=spec.speed,
                                 R_d=ee_rest.rotation.copy(), theta_d=theta_d, rows=tuple(ee.rows), q_rest=q_rest)
    return q_start, references
