"""Gains under verification and the ``--config`` TOML of ``symosc verify``.

Defaults come from the robot metadata and the controllers: the task PD gains of
``tasks[0]`` (``kp = w²``, ``kd = 2w``, Vuong eq. (24)); for ``mrosc`` the inner-loop
``K = k I`` and ``K_I = αK`` and the two rates of :mod:`symosc.controllers.mrosc`.

Config file (all optional; other tables are the robot overrides of ``robots/README.md``)::

    [gains]            # or [mrosc]: scalars
    kp = 400.0         # task stiffness K_P = kp I (1/s²)
    kv = 40.0          # task damping K_V = kv I (1/s)
    k = 100.0          # mrosc inner velocity gain K = k I (1/s)
    alpha = 0.5        # mrosc K_I = α K (1/s²), Vuong eq. (39)
    inner_dt = 0.001   # mrosc inner-loop period (s); default: the control period
    outer_dt = 0.004   # mrosc outer-loop period (s); default: 4 × the control period
    [verify]
    samples = 10000    # sampled states of the joint-limit box
    seed = 0
    mass_error = 0.2   # controller model Â with random per-link factors in [0.8, 1.2]
"""

from __future__ import annotations

import math
import tempfile
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from symosc.errors import InputError
from symosc.robot import RobotModel

CONTROLLERS = ("osc", "ct_task", "ct_joint", "mrosc")
GAIN_FIELDS = ("kp", "kv", "k", "alpha", "inner_dt", "outer_dt")
VERIFY_FIELDS = ("samples", "seed", "mass_error")
ROBOT_TABLES = ("robot", "tasks", "posture", "admittance")


@dataclass(frozen=True)
class Gains:
    """Scalar gains of the conditions.

    Attributes:
        kp, kv: PD gains of the task (osc, ct_task, mrosc outer loop) or of every joint
            (ct_joint), 1/s² and 1/s.
        k, alpha: mrosc inner loop, ``K = kI``, ``K_I = αK`` (None otherwise).
        inner_dt, outer_dt: mrosc periods (s), None otherwise.
        source: where the values come from.
    """

    kp: float
    kv: float
    k: float | None = None
    alpha: float | None = None
    inner_dt: float | None = None
    outer_dt: float | None = None
    source: str = ""

    @property
    def w(self) -> float:
        """``w = sqrt(k_p)`` of Vuong eq. (24) (``k_v = 2w`` when critically damped)."""
        return math.sqrt(self.kp) if self.kp > 0 else float("nan")

    def as_dict(self) -> dict:
        out = {"kp": self.kp, "kv": self.kv, "w": self.w, "source": self.source}
        if self.k is not None:
            out.update(k=self.k, alpha=self.alpha, ki=self.alpha * self.k, inner_dt=self.inner_dt,
                       outer_dt=self.outer_dt)
        return out


def default_gains(robot: RobotModel, controller: str, dt: float) -> Gains:
    """Gains of ``controller`` on ``robot`` when nothing overrides them.

    Task rows with different gains are reduced to their maximum (said in ``source``): the
    discrete limits grow with the gains, so that is the conservative choice.
    """
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller '{controller}' for verify (available: {', '.join(CONTROLLERS)})")
    task = robot.tasks[0]
    kp, kv = max(task.kp), max(task.kd)
    source = f"robot metadata tasks[0] ('{task.name}') kp, kd"
    if len(set(task.kp)) > 1 or len(set(task.kd)) > 1:
        source += " (rows differ: maximum used)"
    if controller != "mrosc":
        return Gains(kp, kv, source=source)
    from symosc.controllers.mrosc import DEFAULT_ALPHA, DEFAULT_K, DEFAULT_OUTER_MULTIPLE  # local: imports casadi

    k, alpha, multiple = float(DEFAULT_K), float(DEFAULT_ALPHA), int(DEFAULT_OUTER_MULTIPLE)
    return Gains(kp, kv, k, alpha, inner_dt=dt, outer_dt=multiple * dt,
                 source=source + f"; k, alpha, outer_dt = {multiple} dt: symosc.controllers.mrosc defaults")


def with_overrides(gains: Gains, values: dict, where: str) -> Gains:
    """Apply ``values`` (subset of :data:`GAIN_FIELDS`) to ``gains``, validated."""
    changes = {}
    for key, value in values.items():
        if key not in GAIN_FIELDS:
            raise InputError(f"{where}: unknown gain '{key}' (allowed: {', '.join(GAIN_FIELDS)})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"{where}: field {key}: expected a finite number, got {value!r}")
        if key.endswith("_dt") and not 0.0 < value < 1.0:
            raise InputError(f"{where}: field {key}: must be in (0, 1) s, got {value}")
        changes[key] = float(value)
    if not changes:
        return gains
    if gains.k is None and ({"k", "alpha", "inner_dt", "outer_dt"} & set(changes)):
        raise InputError(f"{where}: fields k, alpha, inner_dt, outer_dt apply to --controller mrosc only")
    return replace(gains, **changes, source=f"{gains.source}; overridden by {where}: {', '.join(sorted(changes))}")


@dataclass(frozen=True)
class VerifyConfig:
    """A parsed ``--config`` file.

    Attributes:
        path: the file.
        gains: gain overrides (``[gains]`` then ``[mrosc]``).
        options: ``[verify]`` fields.
        robot_tables: robot/tasks/posture/admittance tables for :func:`symosc.load_robot`, or None.
    """

    path: Path
    gains: dict
    options: dict
    robot_tables: dict | None


def read_config(path: str | Path) -> VerifyConfig:
    """Parse and validate a verify ``--config`` TOML (one-line errors naming file and field)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: malformed TOML: {error}") from None
    unknown = set(data) - {"gains", "mrosc", "verify", *ROBOT_TABLES}
    if unknown:
        raise InputError(f"{path}: unknown table(s) {sorted(unknown)} "
                         f"(allowed: gains, mrosc, verify, {', '.join(ROBOT_TABLES)})")
    gains = {}
    for table in ("gains", "mrosc"):
        section = data.get(table, {})
        if not isinstance(section, dict):
            raise InputError(f"{path}: [{table}] must be a table")
        gains.update({k: v for k, v in section.items()})
    options = data.get("verify", {})
    bad = set(options) - set(VERIFY_FIELDS)
    if bad:
        raise InputError(f"{path}: field verify.{sorted(bad)[0]} unknown (allowed: {', '.join(VERIFY_FIELDS)})")
    for key, value in options.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{path}: field verify.{key}: expected a number, got {value!r}")
    if "samples" in options and not (100 <= options["samples"] <= 10**7):
        raise InputError(f"{path}: field verify.samples: must be in [100, 1e7], got {options['samples']}")
    robot_tables = {k: data[k] for k in ROBOT_TABLES if k in data} or None
    return VerifyConfig(path, gains, dict(options), robot_tables)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f'"{k}" = {_toml_value(v)}' for k, v in value.items()) + "}"
    raise InputError(f"config value {value!r} cannot be passed on to the robot loader")


def load_configured_robot(name_or_path: str | Path, config: VerifyConfig | None, frame: str | None = None):
    """:func:`symosc.load_robot` with the robot tables of a verify config applied.

    ``load_robot``'s ``--config`` accepts only robot/tasks/posture/admittance; those tables are
    written to a temporary TOML (errors name the original file).
    """
    from symosc.robot import load_robot

    if config is None or config.robot_tables is None:
        return load_robot(name_or_path, frame=frame)
    lines = []
    for table, content in config.robot_tables.items():
        entries = content if table == "tasks" else [content]
        for entry in entries:
            lines.append(f"[[{table}]]" if table == "tasks" else f"[{table}]")
            lines.extend(f'"{k}" = {_toml_value(v)}' for k, v in entry.items())
    with tempfile.TemporaryDirectory() as folder:
        temporary = Path(folder) / config.path.name
        temporary.write_text("\n".join(lines) + "\n")
        try:
            return load_robot(name_or_path, frame=frame, config=temporary)
        except InputError as error:
            raise InputError(str(error).replace(str(temporary), str(config.path))) from None
