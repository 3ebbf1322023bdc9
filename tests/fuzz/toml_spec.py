"""The robot.toml / --config schema of robots/README.md written as an oracle: for a parsed
document, either the fields it must refuse (the error must name one of them) or what
the loaded robot must hold. Written from the README, not from symosc.robot.

Rules (SI units): a vector field is a number (broadcast) or a list of exactly n numbers,
all finite (booleans are not numbers); gains and armature are ≥ 0, effort limits > 0;
``control_dt`` is in (0, 1) s; names are strings; a robot name is a folder name;
unknown tables and keys are refused; a frame task has ``frame`` and optional
``components`` (distinct integers indexing the kind's rows), a joint task a non-empty
list of distinct joints, an ``euler`` task also an optional ``convention`` (xyz, zyz);
``locked_values`` only for ``locked_joints``; the optional ``[admittance]`` table as
:func:`_admittance` says (a --config's table updates the folder's field by field); defaults:
kind ``pose``, kp 100, kd 2√kp, posture kp 10 and kd 2, control_dt 1 ms, q_start = q_rest.
Every refused field is collected (symosc may report any one of them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

KIND_ROWS = {"pose": (0, 1, 2, 3, 4, 5), "position": (0, 1, 2), "orientation": (3, 4, 5), "euler": (0, 1, 2)}
CONVENTIONS = ("xyz", "zyz")
WRENCH_AXES = ("f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z")
ADMITTANCE_KEYS = {"mass", "damping", "stiffness", "axes", "handle", "joint_map", "orientation_matrix",
                   "orientation_offset", "task_model"}
TABLES = {"robot", "tasks", "posture", "admittance"}
ROBOT_KEYS = {"name", "description", "source", "floating_base", "locked_joints", "locked_values", "q_rest",
              "q_start", "control_dt", "effort_limits", "armature", "provenance"}
CONFIG_ROBOT_KEYS = {"q_rest", "q_start", "control_dt", "effort_limits", "armature"}
FRAME_TASK_KEYS = {"name", "kind", "frame", "components", "kp", "kd"}
EULER_TASK_KEYS = FRAME_TASK_KEYS | {"convention"}
JOINT_TASK_KEYS = {"name", "kind", "joints", "kp", "kd"}


@dataclass(frozen=True)
class Base:
    """What the oracle knows of a robot description, independent of any metadata.

    Attributes:
        source: the robot.toml ``source`` that names it.
        file: the description's file name (errors about the description name it).
        joints: joint name → (nq, nv) of the unlocked model, in model order.
        frames: frame names (unchanged by locking).
        mjcf: an MJCF description (no ``floating_base``).
        floating: the same for the model with a free-flyer root (None if it is refused).
    """

    source: str
    file: str
    joints: dict
    frames: frozenset
    mjcf: bool
    floating: "Base | None" = None


@dataclass
class Verdict:
    """``refuse``: names of which the message must contain one (empty: the robot loads
    and holds ``expected``); ``either``: the README does not say."""

    refuse: list = field(default_factory=list)
    either: bool = False
    expected: dict = field(default_factory=dict)


class _Ambiguous(Exception):
    pass


class _Check:
    """Collects the refused fields of one document."""

    def __init__(self):
        self.refused: list[str] = []

    def refuse(self, name: str) -> None:
        self.refused.append(name)

    def table(self, value, name: str) -> dict:
        if isinstance(value, dict):
            return value
        self.refuse(name)
        return {}

    def known(self, table: dict, allowed: set, prefix: str) -> None:
        for key in table:
            if key not in allowed:
                self.refuse(f"{prefix}{key}")

    def vector(self, value, size: int, name: str, lower: float = -math.inf, strict: bool = False):
        """A number or ``size`` numbers, finite, ≥ lower (> if strict); None if refused."""
        if _number(value):
            array = np.full(size, float(value))
        elif isinstance(value, list) and len(value) == size and all(_number(v) for v in value):
            array = np.array([float(v) for v in value])
        else:
            array = None
        if array is None or not np.all(np.isfinite(array)) or np.any(array < lower) or (strict and np.any(array <= lower)):
            self.refuse(name)
            return None
        return array


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _string(value) -> bool:
    return isinstance(value, str)


def _numbers(value) -> bool:
    return _number(value) or (isinstance(value, list) and all(_number(v) for v in value))


def _strings(value) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


#: The README's type of every field (checked on every field, whatever else is wrong).
TYPES = {"name": _string, "description": _string, "source": _string, "provenance": _string, "kind": _string,
         "frame": _string, "floating_base": lambda v: isinstance(v, bool), "locked_joints": _strings,
         "joints": _strings, "locked_values": lambda v: isinstance(v, dict) and all(_number(x) for x in v.values()),
         "control_dt": _number, "components": lambda v: isinstance(v, list) and all(
             isinstance(c, int) and not isinstance(c, bool) for c in v),
         "convention": _string, "handle": _string, "task_model": _string, "axes": _strings,
         "joint_map": lambda v: _matrix(v), "orientation_matrix": lambda v: _matrix(v),
         **dict.fromkeys(("mass", "damping", "stiffness", "orientation_offset"), _numbers),
         **dict.fromkeys(("q_rest", "q_start", "effort_limits", "armature", "kp", "kd"), _numbers)}


def _matrix(value) -> bool:
    return isinstance(value, list) and all(isinstance(row, list) and all(_number(x) for x in row) for row in value)


def _types(check: "_Check", table, prefix: str) -> None:
    if isinstance(table, dict):
        for key, value in table.items():
            if key in TYPES and not TYPES[key](value):
                check.refuse(f"{prefix}{key}")


def _folder_name(value) -> bool:
    return (isinstance(value, str) and value not in ("", ".", "..") and len(value.encode()) <= 255
            and not any(c in value for c in "/\\") and all(ord(c) >= 0x20 and ord(c) != 0x7F for c in value))


def robot_toml(document: dict, base: Base, folder_name: str) -> Verdict:
    """The verdict on a robot folder's parsed robot.toml."""
    return _verdict(lambda check: _document(check, document, base, folder_name))


def config(document: dict, folder: dict | None, base: Base) -> Verdict:
    """The verdict on a --config document applied to a robot folder's (valid) document,
    or (``folder`` None) to a bare description file."""

    def run(check: _Check) -> dict:
        check.known(document, TABLES, "")
        robot = check.table(document.get("robot", {}), "robot")
        check.known(robot, CONFIG_ROBOT_KEYS, "robot.")
        merged = dict(folder or {"robot": {"source": base.source}})
        merged["robot"] = {**merged["robot"], **{k: v for k, v in robot.items() if k in CONFIG_ROBOT_KEYS}}
        if "tasks" in document:
            merged["tasks"] = document["tasks"]
        merged["posture"] = {**merged.get("posture", {}), **check.table(document.get("posture", {}), "posture")}
        if "admittance" in document:  # updates the folder's table field by field
            merged["admittance"] = {**merged.get("admittance", {}),
                                    **check.table(document["admittance"], "admittance")}
        return _document(check, merged, base, None)

    return _verdict(run)


def _verdict(run) -> Verdict:
    check = _Check()
    try:
        expected = run(check)
    except _Ambiguous:
        return Verdict(either=True)
    return Verdict(refuse=check.refused) if check.refused else Verdict(expected=expected)


def _document(check: _Check, document: dict, base: Base, folder_name: str | None) -> dict:
    check.known(document, TABLES, "")  # the structure of every table first
    for table, keys, prefix in ((document.get("robot"), ROBOT_KEYS, "robot."),
                                (document.get("posture"), {"kp", "kd"}, "posture."),
                                (document.get("admittance"), ADMITTANCE_KEYS, "admittance.")):
        _types(check, table, prefix)
        if isinstance(table, dict):
            check.known(table, keys, prefix)
    tasks = document.get("tasks", [])
    if not isinstance(tasks, list) or not all(isinstance(entry, dict) for entry in tasks):
        check.refuse("tasks")
    if not isinstance(document.get("posture", {}), dict):
        check.refuse("posture")
    for i, entry in enumerate(tasks if isinstance(tasks, list) else []):
        _types(check, entry, f"tasks[{i}].")
        if isinstance(entry, dict):
            check.known(entry, _task_keys(entry.get("kind")), f"tasks[{i}].")
    robot = document.get("robot")
    expected = {}
    if folder_name is not None and isinstance(robot, dict):  # checked before the source, as the loader does
        expected["name"] = robot.get("name", folder_name)
        if not _folder_name(expected["name"]):
            check.refuse("robot.name")
    if not isinstance(robot, dict) or "source" not in robot:
        check.refuse("[robot]")
        return {}
    if robot["source"] != base.source:
        check.refuse("robot.source")
        return {}
    for key in ("description", "provenance"):
        if key in robot and not isinstance(robot[key], str):
            check.refuse(f"robot.{key}")
    expected["provenance"] = robot.get("provenance", "")
    floating = robot.get("floating_base", False)
    if not isinstance(floating, bool) or (floating and base.mjcf):
        check.refuse("floating_base")
    elif floating:
        if base.floating is None:
            check.refuse(base.file)  # the description has no positive definite M on a free base
            return expected
        base = base.floating
    locked = robot.get("locked_joints", [])
    if (not isinstance(locked, list) or not all(isinstance(j, str) for j in locked)
            or len(set(locked)) != len(locked) or any(j not in base.joints for j in locked)):
        check.refuse("robot.locked_joints")
        locked = []
    if "root_joint" in locked:
        raise _Ambiguous()
    values = check.table(robot.get("locked_values", {}), "robot.locked_values")
    if any(j not in locked or not _number(v) or not math.isfinite(v) for j, v in values.items()):
        check.refuse("robot.locked_values")
    joints = {j: sizes for j, sizes in base.joints.items() if j not in locked}
    nq, nv = sum(s[0] for s in joints.values()), sum(s[1] for s in joints.values())
    if nv == 0:
        check.refuse(base.file)  # no moving joint left
        return expected
    expected.update(nq=nq, nv=nv, joints=tuple(joints), locked=tuple(locked))
    for key, size, lower, strict in (("q_rest", nq, -math.inf, False), ("q_start", nq, -math.inf, False),
                                     ("effort_limits", nv, 0.0, True), ("armature", nv, 0.0, False)):
        if key in robot:
            expected[key] = check.vector(robot[key], size, f"robot.{key}", lower, strict)
    if "q_start" not in robot:
        expected["q_start"] = expected.get("q_rest")
    control_dt = robot.get("control_dt", 1e-3)
    if not _number(control_dt) or not 0.0 < control_dt < 1.0:
        check.refuse("robot.control_dt")
    else:
        expected["control_dt"] = float(control_dt)
    posture = check.table(document.get("posture", {}), "posture")
    check.known(posture, {"kp", "kd"}, "posture.")
    expected["posture_kp"] = check.vector(posture.get("kp", 10.0), nv, "posture.kp", 0.0)
    expected["posture_kd"] = check.vector(posture.get("kd", 2.0), nv, "posture.kd", 0.0)
    tasks = document.get("tasks", [])
    if not isinstance(tasks, list):
        check.refuse("tasks")
        tasks = []
    expected["tasks"] = [_task(check, entry, i, joints, base.frames) for i, entry in enumerate(tasks)] or None
    if "admittance" in document:
        _admittance(check, document["admittance"], nv, expected["tasks"], base.frames)
    return expected


def _task_keys(kind) -> set:
    return JOINT_TASK_KEYS if kind == "joints" else EULER_TASK_KEYS if kind == "euler" else FRAME_TASK_KEYS


def _admittance(check: _Check, table, nv: int, tasks, frames: frozenset) -> None:
    """The README's [admittance] rules: required mass, damping, stiffness, axes, joint_map;
    distinct axis names; M_a, B_a, K_a > 0 per axis; S nv × m, C 3 × nv, d 3 (needs C),
    all finite; handle a frame (default: the first task's frame); task_model euler|linear."""
    if not isinstance(table, dict):
        check.refuse("admittance")
        return
    for key in ("mass", "damping", "stiffness", "axes", "joint_map"):
        if key not in table:
            check.refuse(f"admittance.{key}")
    axes = table.get("axes")
    if "axes" in table and (not isinstance(axes, list) or not axes or len(set(map(str, axes))) != len(axes)
                            or any(axis not in WRENCH_AXES for axis in axes)):
        check.refuse("admittance.axes")
        return
    if axes is None:
        return
    m = len(axes)
    for key in ("mass", "damping", "stiffness"):
        if key in table:
            check.vector(table[key], m, f"admittance.{key}", 0.0, strict=True)
    if "handle" in table:
        if not isinstance(table["handle"], str) or table["handle"] not in frames:
            check.refuse("admittance.handle")
    elif tasks is None:
        raise _Ambiguous()  # the default task's frame: not in the README
    elif not tasks[0].get("frame"):
        check.refuse("admittance.handle")  # a joint task has no frame
    for key, shape in (("joint_map", (nv, m)), ("orientation_matrix", (3, nv))):
        if key in table and not _finite_matrix(table[key], shape):
            check.refuse(f"admittance.{key}")
    if "orientation_offset" in table:
        if "orientation_matrix" not in table:
            check.refuse("admittance.orientation_offset")
        else:
            check.vector(table["orientation_offset"], 3, "admittance.orientation_offset")
    if table.get("task_model", "euler") not in ("euler", "linear"):
        check.refuse("admittance.task_model")


def _finite_matrix(value, shape: tuple[int, int]) -> bool:
    return (_matrix(value) and len(value) == shape[0] and all(len(row) == shape[1] for row in value)
            and all(math.isfinite(x) for row in value for x in row))


def _task(check: _Check, entry, i: int, joints: dict, frames: frozenset) -> dict:
    where = f"tasks[{i}]"
    if not isinstance(entry, dict):
        check.refuse("tasks")
        return {}
    kind = entry.get("kind", "pose")
    if not isinstance(kind, str) or kind not in (*KIND_ROWS, "joints"):
        check.refuse(f"{where}.kind")
        return {}
    check.known(entry, _task_keys(kind), f"{where}.")
    if kind == "euler" and entry.get("convention", "xyz") not in CONVENTIONS:
        check.refuse(f"{where}.convention")
    name = entry.get("name", f"task{i + 1}")
    if not isinstance(name, str):
        check.refuse(f"{where}.name")
    if kind == "joints":
        chosen = entry.get("joints")
        if (not isinstance(chosen, list) or not chosen or not all(isinstance(j, str) for j in chosen)
                or len(set(chosen)) != len(chosen) or any(j not in joints for j in chosen)):
            check.refuse(f"{where}.joints")
            return {}
        task = {"name": name, "kind": kind, "frame": "", "joints": tuple(chosen)}
        dim = sum(joints[j][1] for j in chosen)
    else:
        frame = entry.get("frame")
        if not isinstance(frame, str) or frame not in frames:
            check.refuse(f"{where}.frame")
        rows = KIND_ROWS[kind]
        components = entry.get("components", list(range(len(rows))))
        if (not isinstance(components, list) or not components
                or not all(isinstance(c, int) and not isinstance(c, bool) for c in components)
                or len(set(components)) != len(components) or any(not 0 <= c < len(rows) for c in components)):
            check.refuse(f"{where}.components")
            return {}
        task = {"name": name, "kind": kind, "frame": frame, "rows": tuple(rows[c] for c in sorted(components))}
        dim = len(components)
    task["kp"] = check.vector(entry.get("kp", 100.0), dim, f"{where}.kp", 0.0)
    if "kd" in entry:
        task["kd"] = check.vector(entry["kd"], dim, f"{where}.kd", 0.0)
    elif task["kp"] is not None:
        task["kd"] = 2.0 * np.sqrt(task["kp"])
    return task
