"""Stage 1 (metadata): the schema of ``robot.toml`` and ``--config`` files.

The tables and fields of ``robots/README.md``, checked before any value is used: an
unknown table or field (a misspelt gain would silently keep its default), a value of the
wrong type (a string, boolean, date or table where numbers are expected, a table where a
list of tasks is) are one-line :class:`~symosc.errors.InputError`\\ s naming the file and
the field. Values that depend on the model (vector lengths, frame and joint names) are
checked by :mod:`symosc.robot` with :func:`vector_field` and :func:`matrix_field`. A robot's ``name`` must be a folder name (the generated
code is written to ``<out>/<name>/``), and ``locked_values`` name joints of
``locked_joints``, listed once. ``convention`` is a field of ``kind = "euler"`` tasks only.
The ``[admittance]`` table (the admittance paper's filter and joint map, eqs. (1)-(3),
(7), (11)-(15)) becomes an :class:`AdmittanceSpec` (:func:`parse_admittance`, called by
:mod:`symosc.robot` once robot.toml and --config are merged, with the model).
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symosc.errors import InputError


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


#: What a field holds → the test of its value.
_KINDS = {
    "a string": lambda v: isinstance(v, str),
    "true or false": lambda v: isinstance(v, bool),
    "a number": _number,
    "a number or a list of numbers": lambda v: _number(v) or (isinstance(v, list) and all(_number(x) for x in v)),
    "a list of names": lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
    "a list of integers": lambda v: isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool) for x in v),
    "a table of numbers": lambda v: isinstance(v, dict) and all(_number(x) for x in v.values()),
    "a matrix (a list of lists of numbers)": lambda v: isinstance(v, list) and all(
        isinstance(row, list) and all(_number(x) for x in row) for row in v),
}
_VECTOR = "a number or a list of numbers"
ROBOT_FIELDS = {"name": "a string", "description": "a string", "source": "a string", "floating_base": "true or false",
                "locked_joints": "a list of names", "locked_values": "a table of numbers", "q_rest": _VECTOR,
                "q_start": _VECTOR, "control_dt": "a number", "effort_limits": _VECTOR, "armature": _VECTOR,
                "provenance": "a string"}
#: The ``[robot]`` fields a --config file may override.
CONFIG_ROBOT_FIELDS = ("q_rest", "q_start", "control_dt", "effort_limits", "armature")
_FRAME_TASK = {"name": "a string", "kind": "a string", "frame": "a string", "components": "a list of integers",
               "convention": "a string", "kp": _VECTOR, "kd": _VECTOR}
_JOINT_TASK = {"name": "a string", "kind": "a string", "joints": "a list of names", "kp": _VECTOR, "kd": _VECTOR}
_POSTURE = {"kp": _VECTOR, "kd": _VECTOR}
_MATRIX = "a matrix (a list of lists of numbers)"
#: ``[admittance]``: M_a, B_a, K_a per axis, the F/T axes, the handle frame, S, C and d.
ADMITTANCE_FIELDS = {"mass": _VECTOR, "damping": _VECTOR, "stiffness": _VECTOR, "axes": "a list of names",
                     "handle": "a string", "joint_map": _MATRIX, "orientation_matrix": _MATRIX,
                     "orientation_offset": _VECTOR, "task_model": "a string"}
#: The top-level tables of robot.toml and --config files.
TABLES = ("robot", "tasks", "posture", "admittance")


def check_robot_toml(document: dict, path: Path) -> None:
    """A robot folder's ``robot.toml``: tables, fields and their types.

    Raises:
        InputError: naming ``path`` and the table or field.
    """
    _check(document, path, ROBOT_FIELDS)
    robot = document.get("robot", {})
    if "source" not in robot:
        raise InputError(f"{path}: missing [robot] table with field 'source'")
    name = robot.get("name", "robot")
    if name in ("", ".", "..") or len(name.encode()) > 255 or any(c in name for c in "/\\") \
            or any(ord(c) < 0x20 or ord(c) == 0x7F for c in name):
        raise InputError(f"{path}: field robot.name: {name!r} is not a folder name (the code goes to <out>/<name>/)")
    locked, values = robot.get("locked_joints", []), robot.get("locked_values", {})
    twice = sorted(j for j in set(locked) if locked.count(j) > 1)
    if twice:
        raise InputError(f"{path}: field robot.locked_joints: '{twice[0]}' is listed twice")
    for joint, value in values.items():
        if joint not in locked or not math.isfinite(value):
            raise InputError(f"{path}: field robot.locked_values.{joint}: {value!r} is not the finite value of a "
                             "joint of locked_joints")


def check_config(document: dict, path: Path) -> None:
    """A ``--config`` file: the same schema, ``[robot]`` limited to :data:`CONFIG_ROBOT_FIELDS`.

    Raises:
        InputError: naming ``path`` and the table or field.
    """
    _check(document, path, {key: ROBOT_FIELDS[key] for key in CONFIG_ROBOT_FIELDS}, fixed=set(ROBOT_FIELDS))


def _check(document: dict, path: Path, robot_fields: dict, fixed: set = frozenset()) -> None:
    unknown = sorted(set(document) - set(TABLES))
    if unknown:
        raise InputError(f"{path}: unknown table(s) {unknown} (allowed: {', '.join(TABLES)})")
    robot = _table(document, "robot", path)
    for key in robot:
        if key in fixed and key not in robot_fields:
            raise InputError(f"{path}: field robot.{key} cannot be overridden (allowed: {', '.join(robot_fields)})")
    _fields(robot, robot_fields, "robot", path)
    tasks = document.get("tasks", [])
    if not isinstance(tasks, list) or not all(isinstance(task, dict) for task in tasks):
        raise InputError(f"{path}: field tasks: expected [[tasks]] tables, got {reprlib.repr(tasks)}")
    for i, task in enumerate(tasks):
        _fields(task, _JOINT_TASK if task.get("kind") == "joints" else _FRAME_TASK, f"tasks[{i}]", path)
    _fields(_table(document, "posture", path), _POSTURE, "posture", path)
    _fields(_table(document, "admittance", path), ADMITTANCE_FIELDS, "admittance", path)


def _table(document: dict, name: str, path: Path) -> dict:
    table = document.get(name, {})
    if not isinstance(table, dict):
        raise InputError(f"{path}: [{name}] must be a table, got {reprlib.repr(table)}")
    return table


def _fields(table: dict, fields: dict, prefix: str, path: Path) -> None:
    for key, value in table.items():
        if key not in fields:
            raise InputError(f"{path}: unknown field {prefix}.{key} (allowed: {', '.join(sorted(fields))})")
        if not _KINDS[fields[key]](value):
            raise InputError(f"{path}: field {prefix}.{key}: expected {fields[key]}, got {reprlib.repr(value)}")


def vector_field(value, size: int, field: str, where: Path | str, default=None, lower: float = -np.inf,
                 strict: bool = False) -> np.ndarray:
    """A number (broadcast to ``size``) or ``size`` numbers, finite, ≥ ``lower`` (> if strict)."""
    if value is None:
        value = default
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: field {field}: expected {size} finite numbers, got {reprlib.repr(value)}") from None
    if array.ndim == 0:
        array = np.full(size, float(array))
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise InputError(f"{where}: field {field}: expected {size} finite numbers, got {reprlib.repr(value)}")
    if np.any(array < lower) or (strict and np.any(array <= lower)):
        raise InputError(f"{where}: field {field}: must be {'positive' if strict else 'non-negative'}, "
                         f"got {reprlib.repr(value)}")
    return array


def matrix_field(value, shape: tuple[int, int], field: str, where: Path | str) -> tuple[tuple[float, ...], ...]:
    """A rows × cols matrix given as a list of rows, every entry finite."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # ragged rows
        array = np.zeros(0)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise InputError(f"{where}: field {field}: expected a {shape[0]}×{shape[1]} matrix ({shape[0]} rows of "
                         f"{shape[1]} finite numbers), got {reprlib.repr(value)}")
    return tuple(tuple(row) for row in array.tolist())


#: Names of the F/T sensor's wrench components (N, N·m; world axes at the handle frame).
WRENCH_AXES = ("f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z")


@dataclass(frozen=True)
class AdmittanceSpec:
    """The ``[admittance]`` table: per-axis admittance filters M_a ẍ + B_a ẋ + K_a x = F
    (admittance paper eqs. (1)-(3)) and the maps of their outputs to the robot.

    Attributes:
        mass: M_a per axis (kg or kg·m²), > 0.
        damping: B_a per axis (N·s/m or N·m·s/rad), > 0.
        stiffness: K_a per axis (N/m or N·m/rad), > 0.
        axes: the F/T components fed to the filters, in order (names of
            :data:`WRENCH_AXES`, world axes at the handle frame).
        handle: frame of the F/T sensor and handle.
        joint_map: S (nv × len(axes)), Δq_r = S x_r (eqs. (7), (11), (13), (15)).
        orientation_matrix: C (3 × nv) of the linear orientation model O = C q + d
            (eqs. (8)-(10), (12), (14)), or None.
        orientation_offset: d (3, rad) of that model (zeros if not given), None without C.
        task_model: the orientation model of the task-space admittance laws, ``"euler"``
            or ``"linear"`` (:mod:`symosc.controllers.admittance_task`), or None for each
            law's default.
    """

    mass: tuple[float, ...]
    damping: tuple[float, ...]
    stiffness: tuple[float, ...]
    axes: tuple[str, ...]
    handle: str
    joint_map: tuple[tuple[float, ...], ...]
    orientation_matrix: tuple[tuple[float, ...], ...] | None = None
    orientation_offset: tuple[float, ...] | None = None
    task_model: str | None = None

    @property
    def dim(self) -> int:
        """Number of filtered axes m."""
        return len(self.axes)

    @property
    def axis_indices(self) -> tuple[int, ...]:
        """Index of each axis in the wrench (f_x f_y f_z tau_x tau_y tau_z)."""
        return tuple(WRENCH_AXES.index(axis) for axis in self.axes)


def parse_admittance(table: dict, model, tasks: tuple, where: Path | str) -> AdmittanceSpec:
    """The ``[admittance]`` table (schema: ``robots/README.md``) checked against the model.

    Raises:
        InputError: a missing field, an unknown or repeated axis, a length, shape or
            sign that does not fit, an unknown handle frame; naming the field.
    """
    for key in ("mass", "damping", "stiffness", "axes", "joint_map"):
        if key not in table:
            raise InputError(f"{where}: field admittance.{key}: missing (required: mass, damping, stiffness, axes, "
                             "joint_map)")
    axes = table["axes"]
    if not axes or len(set(axes)) != len(axes) or any(axis not in WRENCH_AXES for axis in axes):
        raise InputError(f"{where}: field admittance.axes: expected distinct names of {', '.join(WRENCH_AXES)}, "
                         f"got {reprlib.repr(axes)}")
    m = len(axes)
    gains = {key: tuple(vector_field(table[key], m, f"admittance.{key}", where, lower=0.0, strict=True).tolist())
             for key in ("mass", "damping", "stiffness")}
    handle = table.get("handle", tasks[0].frame)
    if not model.existFrame(handle) or not handle:
        raise InputError(f"{where}: field admittance.handle: unknown frame '{handle}'")
    C, d = None, None
    if "orientation_matrix" in table:
        C = matrix_field(table["orientation_matrix"], (3, model.nv), "admittance.orientation_matrix", where)
        d = tuple(vector_field(table.get("orientation_offset"), 3, "admittance.orientation_offset", where,
                               default=0.0).tolist())
    elif "orientation_offset" in table:
        raise InputError(f"{where}: field admittance.orientation_offset: needs admittance.orientation_matrix")
    task_model = table.get("task_model")
    if task_model not in (None, "euler", "linear"):
        raise InputError(f"{where}: field admittance.task_model: expected \"euler\" or \"linear\", got {task_model!r}")
    return AdmittanceSpec(**gains, axes=tuple(axes), handle=handle,
                          joint_map=matrix_field(table["joint_map"], (model.nv, m), "admittance.joint_map", where),
                          orientation_matrix=C, orientation_offset=d, task_model=task_model)
