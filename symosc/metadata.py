"""Stage 1 (metadata): the schema of ``robot.toml`` and ``--config`` files.

The tables and fields of ``robots/README.md``, checked before any value is used: an
unknown table or field (a misspelt gain would silently keep its default), a value of the
wrong type (a string, boolean, date or table where numbers are expected, a table where a
list of tasks is) are one-line :class:`~symosc.errors.InputError`\\ s naming the file and
the field. Values that depend on the model (vector lengths, frame and joint names) are
checked by :mod:`symosc.robot`. A robot's ``name`` must be a folder name (the generated
code is written to ``<out>/<name>/``), and ``locked_values`` name joints of
``locked_joints``, listed once.
"""

from __future__ import annotations

import math
import reprlib
from pathlib import Path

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
}
_VECTOR = "a number or a list of numbers"
ROBOT_FIELDS = {"name": "a string", "description": "a string", "source": "a string", "floating_base": "true or false",
                "locked_joints": "a list of names", "locked_values": "a table of numbers", "q_rest": _VECTOR,
                "q_start": _VECTOR, "control_dt": "a number", "effort_limits": _VECTOR, "armature": _VECTOR,
                "provenance": "a string"}
#: The ``[robot]`` fields a --config file may override.
CONFIG_ROBOT_FIELDS = ("q_rest", "q_start", "control_dt", "effort_limits", "armature")
_FRAME_TASK = {"name": "a string", "kind": "a string", "frame": "a string", "components": "a list of integers",
               "kp": _VECTOR, "kd": _VECTOR}
_JOINT_TASK = {"name": "a string", "kind": "a string", "joints": "a list of names", "kp": _VECTOR, "kd": _VECTOR}
_POSTURE = {"kp": _VECTOR, "kd": _VECTOR}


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
    unknown = sorted(set(document) - {"robot", "tasks", "posture"})
    if unknown:
        raise InputError(f"{path}: unknown table(s) {unknown} (allowed: robot, tasks, posture)")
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
