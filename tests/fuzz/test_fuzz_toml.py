"""Fuzzing the robot.toml and --config loaders: generated documents of the schema of
robots/README.md with wrong types, lengths, unknown keys, NaN/inf, negative and huge
values; and byte/line/token mutations of the built-in robot.toml files and of config files.

The verdict comes from :mod:`toml_spec` (the README's schema as an oracle): a refused
document gives a one-line InputError naming the file and one of the refused fields; an
accepted one loads, and every field lands where it should (names, q_rest, q_start,
control_dt, effort limits, armature, locked joints, posture gains, tasks with their
frames, rows and gains).
"""

from __future__ import annotations

import datetime
import math
import re
import shutil
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import DATA
from oracles import folder  # noqa: F401 (the module's folder fixture)
from oracles import check_finite_model, load_or_refuse, mujoco_compile
from strategies import FUZZ, decode, mutate_bytes, toml_document
from symosc._paths import example_robot_data_dir, robots_dir
from toml_spec import Base, config, robot_toml

EXAMPLES = 5000  # per test: 10 000 robot folders and 10 000 config files
ERD = example_robot_data_dir()
UR5 = "example-robot-data:ur_description/urdf/ur5_robot.urdf"


def _urdf_base(source: str, path: Path, floating: bool = False) -> Base:
    model = pin.buildModelFromUrdf(str(path), *([pin.JointModelFreeFlyer()] if floating else []))
    joints = {model.names[j]: (model.nqs[j], model.nvs[j]) for j in range(1, model.njoints)}
    base = Base(source, path.name, joints, frozenset(f.name for f in model.frames), mjcf=False)
    if floating:  # accepted when M is positive definite (at a random configuration)
        q = pin.integrate(model, pin.neutral(model), np.random.default_rng(0).uniform(-1, 1, model.nv))
        eigenvalues = np.linalg.eigvalsh(pin.crba(model, model.createData(), q))
        return base if eigenvalues[0] > 1e-9 * eigenvalues[-1] else None
    return Base(**{**base.__dict__, "floating": _urdf_base(source, path, floating=True)})


def _mjcf_base(source: str, path: Path) -> Base:
    mj = mujoco_compile(path)
    sizes = {int(mujoco.mjtJoint.mjJNT_FREE): (7, 6), int(mujoco.mjtJoint.mjJNT_BALL): (4, 3)}
    joints = {mj.joint(j).name: sizes.get(int(mj.jnt_type[j]), (1, 1)) for j in range(mj.njnt)}
    frames = {"world"} | {mj.body(b).name for b in range(1, mj.nbody)} | {mj.site(s).name for s in range(mj.nsite)}
    return Base(source, path.name, joints, frozenset(frames), mjcf=True)


#: Robot folders: name → (the files copied into it, its description's Base).
FOLDERS = {
    "arm1": ([robots_dir() / "arm1/arm1.urdf"], _urdf_base("arm1.urdf", robots_dir() / "arm1/arm1.urdf")),
    "exo4": ([robots_dir() / "exo4/exo4.urdf"], _urdf_base("exo4.urdf", robots_dir() / "exo4/exo4.urdf")),
    "branchy": ([DATA / "branchy.urdf"], _urdf_base("branchy.urdf", DATA / "branchy.urdf")),
    "arm_xml": ([DATA / "arm.xml"], _mjcf_base("arm.xml", DATA / "arm.xml")),
    "ur5": ([], _urdf_base(UR5, ERD / "ur_description/urdf/ur5_robot.urdf")),
}
BUILTIN = ("arm1", "pantilt", "exo4", "pa10", "ur5", "panda")
BUILTIN_TEXT = {name: (robots_dir() / name / "robot.toml").read_text() for name in BUILTIN}
BUILTIN_DOCUMENT = {name: tomllib.loads(text) for name, text in BUILTIN_TEXT.items()}


def _builtin_base(name: str) -> Base:
    source = BUILTIN_DOCUMENT[name]["robot"]["source"]
    path = ERD / source.split(":", 1)[1] if source.startswith("example-robot-data:") else robots_dir() / name / source
    return _urdf_base(source, path)


BUILTIN_BASE = {name: _builtin_base(name) for name in BUILTIN}
#: --config targets: a built-in robot (its robot.toml under the config) or a bare file.
TARGETS = [(name, BUILTIN_DOCUMENT[name], BUILTIN_BASE[name]) for name in ("arm1", "pantilt", "exo4", "panda")]
TARGETS += [(str(DATA / "branchy.urdf"), None, _urdf_base(str(DATA / "branchy.urdf"), DATA / "branchy.urdf")),
            (str(DATA / "arm.xml"), None, _mjcf_base(str(DATA / "arm.xml"), DATA / "arm.xml"))]
CONFIG_SEEDS = [("panda", (DATA / "panda_split_tasks.toml").read_text()),
                (str(DATA / "branchy.urdf"), (DATA / "branchy_tasks.toml").read_text())]

# Values that break a field: wrong types, non-finite, negative, out of range, huge.
BAD_VALUES = [True, False, "x", "1.5", "", [], [[1.0]], ["a"], {"a": 1}, {}, datetime.date(1979, 5, 27),
              datetime.time(7, 32), [True], [1.0, "a"], math.nan, math.inf, -math.inf, -1.0, 0, 0.0, 1, 2.5,
              [math.nan], [-1.0], [1.0] * 100, [0.5] * 2000, 2**63 - 1, "joint1", ["tip", "tip"], [0, 0], [1.0, 2.0]]
BAD_NAMES = ["", ".", "..", "a/b", "/tmp/absolute", "a\0b", "x" * 300, "a\nb", "tab\t", 5]
GOOD_NAMES = ["r", "my robot", "ä→😀", "robot_2", "名前"]
ROBOT_FIELDS = ["name", "description", "source", "floating_base", "locked_joints", "locked_values", "q_rest",
                "q_start", "control_dt", "effort_limits", "armature", "provenance", "bogus"]
TASK_FIELDS = ["name", "kind", "frame", "components", "joints", "kp", "kd", "bogus"]


def _vector(rng, size: int, low: float, high: float):
    """A valid vector field: a list of numbers (floats or integers) or a scalar."""
    r = rng.random()
    if r < 0.15:
        return float(rng.uniform(low, high))
    if r < 0.25:
        return [int(x) for x in rng.integers(math.ceil(low), math.floor(high) + 1, size)]
    return [float(x) for x in rng.uniform(low, high, size)]


def _pick(rng, options):
    return options[int(rng.integers(len(options)))]


def generate(rng, base: Base, corrupt: int, is_config: bool, folder_locked=()) -> dict:
    """A document of the schema (mostly valid values), then ``corrupt`` fields broken;
    ``folder_locked``: the joints a config's robot folder locks."""
    robot = {} if is_config else {"source": base.source}
    if not is_config and base.floating is not None and rng.random() < 0.15:
        robot["floating_base"] = True
        base = base.floating
    lockable = [j for j in base.joints if j != "root_joint"]
    if not is_config and rng.random() < 0.3 and len(lockable) > 1:
        locked = [str(j) for j in rng.choice(lockable, int(rng.integers(1, len(lockable))), replace=False)]
        robot["locked_joints"] = locked
        if rng.random() < 0.5:
            robot["locked_values"] = {j: float(rng.uniform(-1.0, 1.0)) for j in locked if rng.random() < 0.7}
    locked = set(robot.get("locked_joints", [])) | set(folder_locked)
    joints = {j: s for j, s in base.joints.items() if j not in locked}
    nq, nv = sum(s[0] for s in joints.values()), sum(s[1] for s in joints.values())
    for key, size, low, high in (("q_rest", nq, -1.0, 1.0), ("q_start", nq, -1.0, 1.0), ("control_dt", 0, 1e-4, 0.05),
                                 ("effort_limits", nv, 1.0, 100.0), ("armature", nv, 0.0, 0.1)):
        if rng.random() < 0.4:
            robot[key] = float(rng.uniform(low, high)) if key == "control_dt" else _vector(rng, size, low, high)
    if not is_config:
        for key in ("name", "description", "provenance"):
            if rng.random() < 0.3:
                robot[key] = _pick(rng, GOOD_NAMES)
    document = {"robot": robot}
    if rng.random() < 0.7:
        document["tasks"] = [_task(rng, base, joints) for _ in range(int(rng.integers(0, 4)))]
    if rng.random() < 0.5:
        document["posture"] = {key: _vector(rng, nv, 0.0, 20.0) for key in ("kp", "kd") if rng.random() < 0.7}
    if rng.random() < 0.3:
        document["admittance"] = _admittance(rng, base, nv)
    for _ in range(corrupt):
        _corrupt(rng, document)
    return document


WRENCH_AXES = ("f_x", "f_y", "f_z", "tau_x", "tau_y", "tau_z")
ADMITTANCE_FIELDS = ("mass", "damping", "stiffness", "axes", "handle", "joint_map", "orientation_matrix",
                     "orientation_offset", "task_model", "bogus")


def _admittance(rng, base: Base, nv: int) -> dict:
    """An [admittance] table of the README's shapes (a field left out now and then)."""
    axes = [str(a) for a in rng.choice(WRENCH_AXES, int(rng.integers(1, 4)), replace=False)]
    table = {"mass": 1.0, "damping": _vector(rng, len(axes), 10.0, 200.0), "stiffness": 4000.0, "axes": axes,
             "joint_map": [[float(x) for x in row] for row in rng.uniform(-1.0, 1.0, (nv, len(axes)))]}
    if rng.random() < 0.5:
        table["handle"] = _pick(rng, sorted(base.frames))
    if rng.random() < 0.5:
        table["orientation_matrix"] = [[float(x) for x in row] for row in rng.uniform(-1.0, 1.0, (3, nv))]
        if rng.random() < 0.5:
            table["orientation_offset"] = _vector(rng, 3, -1.0, 1.0)
    if rng.random() < 0.3:
        table["task_model"] = _pick(rng, ["euler", "linear"])
    if rng.random() < 0.1:
        del table[_pick(rng, list(table))]
    return table


def _task(rng, base: Base, joints: dict) -> dict:
    kind = _pick(rng, ["pose", "position", "orientation", "euler", "joints"])
    task = {"kind": kind} if rng.random() < 0.8 or kind == "joints" else {}
    if rng.random() < 0.5:
        task["name"] = _pick(rng, GOOD_NAMES)
    if kind == "joints":
        chosen = [str(j) for j in rng.choice(list(joints), int(rng.integers(1, len(joints) + 1)), replace=False)]
        task["joints"] = chosen
        dim = sum(joints[j][1] for j in chosen)
    else:
        task["frame"] = _pick(rng, sorted(base.frames))
        rows = 6 if task.get("kind", "pose") == "pose" else 3
        dim = rows
        if kind == "euler" and rng.random() < 0.5:
            task["convention"] = _pick(rng, ["xyz", "zyz", "zyx"])
        if rng.random() < 0.5:
            components = [int(c) for c in rng.choice(rows, int(rng.integers(1, rows + 1)), replace=False)]
            task["components"], dim = components, len(components)
    for key in ("kp", "kd"):
        if rng.random() < 0.6:
            task[key] = _vector(rng, dim, 0.0, 500.0)
    return task


def _corrupt(rng, document: dict) -> None:
    """Break one field: a bad value, a bad name, an unknown key, or a wrong table type."""
    where = _pick(rng, ["robot"] * 4 + ["tasks"] * 3 + ["posture", "top"] + ["admittance"] * ("admittance" in document))
    value = _pick(rng, BAD_VALUES)
    if where == "robot":
        key = _pick(rng, ROBOT_FIELDS)
        document["robot"][key] = _pick(rng, BAD_NAMES) if key == "name" else value
    elif where == "tasks":
        tasks = document.get("tasks")
        entries = [t for t in tasks if isinstance(t, dict)] if isinstance(tasks, list) else []
        if not entries or rng.random() < 0.1:
            document["tasks"] = _pick(rng, [{"frame": "x"}, "x", [1], [{}], 5])
        else:
            _pick(rng, entries)[_pick(rng, TASK_FIELDS)] = value
    elif where == "posture":
        if not isinstance(document.get("posture"), dict) or rng.random() < 0.2:
            document["posture"] = _pick(rng, [5, [1.0], "x", {}])
        if isinstance(document["posture"], dict):
            document["posture"][_pick(rng, ["kp", "kd", "bogus"])] = value
    elif where == "admittance":
        if not isinstance(document["admittance"], dict) or rng.random() < 0.1:
            document["admittance"] = _pick(rng, [5, [1.0], "x"])
        else:
            key = _pick(rng, ADMITTANCE_FIELDS)
            document["admittance"][key] = _pick(rng, BAD_NAMES) if key in ("handle", "task_model") else value
    else:
        document[_pick(rng, ["bogus", "gains", "Robot"])] = {"a": 1}


# Text mutations of TOML files: lines and tokens, then bytes.

TOML_OPS = ("delete_line", "duplicate_line", "swap_lines", "token", "token")
_TOKEN = re.compile(r'-?\d+(\.\d+)?([eE][-+]?\d+)?|"[^"\n]*"|true|false')
TOKENS = ("nan", "inf", "-inf", "-1", "0", "1e400", '"x"', "true", "[]", "[[1.0]]", "{}", "1979-05-27", '"a\\nb"',
          "0x10", "1_000", '""', "[1, 2, 3, 4, 5, 6, 7, 8, 9]", '"bogus"', "-0.0", "1e-320")
toml_ops = st.lists(st.integers(0, 2**64 - 1), min_size=1, max_size=4)


def mutate_toml(text: str, ops) -> str:
    """Delete, duplicate or swap lines, or replace a number, string or boolean token."""
    lines = text.splitlines()
    for kind, a, b, c in (decode(op, TOML_OPS) for op in ops):
        if not lines:
            break
        i, j = a % len(lines), b % len(lines)
        if kind == "delete_line":
            del lines[i]
        elif kind == "duplicate_line":
            lines.insert(i, lines[i])
        elif kind == "swap_lines":
            lines[i], lines[j] = lines[j], lines[i]
        else:
            tokens = [(k, m) for k, line in enumerate(lines) for m in _TOKEN.finditer(line)]
            if tokens:
                k, match = tokens[c % len(tokens)]
                lines[k] = lines[k][:match.start()] + TOKENS[b % len(TOKENS)] + lines[k][match.end():]
    return "\n".join(lines) + "\n"


# Checking a loaded robot against the verdict.

def check_expected(robot, expected: dict) -> None:
    check_finite_model(robot)
    model = robot.model
    for key in ("name", "provenance", "nq", "nv", "control_dt"):
        if key in expected:
            assert getattr(robot, key) == expected[key], (key, getattr(robot, key), expected[key])
    assert robot.joint_names == expected["joints"] and robot.locked_joints == expected["locked"]
    for key, value in (("q_rest", robot.q_rest), ("q_start", robot.q_start), ("effort_limits", robot.effort_limits),
                       ("armature", model.armature), ("posture_kp", robot.posture_kp), ("posture_kd", robot.posture_kd)):
        if expected.get(key) is not None:
            np.testing.assert_array_equal(value, expected[key], err_msg=key)
    if expected["tasks"] is not None:
        assert len(robot.tasks) == len(expected["tasks"])
        for task, want in zip(robot.tasks, expected["tasks"]):
            assert (task.name, task.kind, task.frame) == (want["name"], want["kind"], want["frame"])
            rows = want.get("rows")
            if rows is None:  # a joint task: the joints' velocity indices, in the given order
                ids = [model.getJointId(j) for j in want["joints"]]
                rows = tuple(i for j in ids for i in range(model.idx_vs[j], model.idx_vs[j] + model.nvs[j]))
            assert task.rows == rows
            np.testing.assert_array_equal(task.kp, want["kp"])
            np.testing.assert_array_equal(task.kd, want["kd"])


def judge(verdict, robot, message) -> None:
    """The outcome of a load against the oracle's verdict."""
    if verdict.either:
        if robot is not None:
            check_finite_model(robot)
    elif verdict.refuse:
        assert robot is None, f"accepted, but the schema refuses {verdict.refuse}"
        assert any(name in message for name in verdict.refuse), f"{message!r} names none of {verdict.refuse}"
    else:
        assert robot is not None, f"refused a valid document: {message}"
        check_expected(robot, verdict.expected)


def prepare(path: Path) -> None:
    """The robot folders (their descriptions copied; robot.toml written per example)."""
    for name, (files, _) in FOLDERS.items():
        (path / name).mkdir()
        for file in files:
            shutil.copy(file, path / name / file.name)
    for name in BUILTIN:
        (path / f"builtin_{name}").mkdir()
        for file in (robots_dir() / name).iterdir():
            if file.name != "robot.toml":
                shutil.copy(file, path / f"builtin_{name}" / file.name)


#: Called by the module's ``folder`` fixture (tests/fuzz/conftest.py) on its new folder.
prepare_folder = prepare


@pytest.mark.slow
@settings(FUZZ, max_examples=EXAMPLES)
@given(name=st.sampled_from(sorted(FOLDERS)), seed=st.integers(0, 2**32 - 1), corrupt=st.integers(0, 2))
def test_generated_robot_folders(folder, name, seed, corrupt):
    files, base = FOLDERS[name]
    document = generate(np.random.default_rng(seed), base, corrupt, is_config=False)
    toml = folder / name / "robot.toml"
    toml.write_text(toml_document(document), encoding="utf-8")
    robot, message = load_or_refuse([toml] + [folder / name / f.name for f in files] + [base.file], folder / name)
    judge(robot_toml(tomllib.loads(toml.read_text()), base, name), robot, message)


@pytest.mark.slow
@settings(FUZZ, max_examples=EXAMPLES)
@given(name=st.sampled_from(BUILTIN), ops=toml_ops, raw=st.one_of(st.just([]), st.lists(st.integers(0, 2**64 - 1),
                                                                                          min_size=1, max_size=2)))
def test_mutated_robot_toml_files(folder, name, ops, raw):
    toml = folder / f"builtin_{name}" / "robot.toml"
    toml.write_bytes(mutate_bytes(mutate_toml(BUILTIN_TEXT[name], ops).encode(), raw))
    base = BUILTIN_BASE[name]
    robot, message = load_or_refuse([toml, base.file], toml.parent)
    try:
        document = tomllib.loads(toml.read_bytes().decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        assert robot is None and "malformed TOML" in message, message
        return
    judge(robot_toml(document, base, toml.parent.name), robot, message)


@pytest.mark.slow
@settings(FUZZ, max_examples=EXAMPLES)
@given(target=st.integers(0, len(TARGETS) - 1), seed=st.integers(0, 2**32 - 1), corrupt=st.integers(0, 2))
def test_generated_config_files(folder, target, seed, corrupt):
    name, folder_document, base = TARGETS[target]
    locked = (folder_document or {}).get("robot", {}).get("locked_joints", ())
    document = generate(np.random.default_rng(seed), base, corrupt, is_config=True, folder_locked=locked)
    path = folder / "config.toml"
    path.write_text(toml_document(document), encoding="utf-8")
    robot, message = load_or_refuse([path, base.file], name, config=path)
    judge(config(tomllib.loads(path.read_text()), folder_document, base), robot, message)


@pytest.mark.slow
@settings(FUZZ, max_examples=EXAMPLES)
@given(seed=st.integers(0, len(CONFIG_SEEDS) - 1), ops=toml_ops,
       raw=st.one_of(st.just([]), st.lists(st.integers(0, 2**64 - 1), min_size=1, max_size=2)))
def test_mutated_config_files(folder, seed, ops, raw):
    name, text = CONFIG_SEEDS[seed]
    target = next(t for t in TARGETS if t[0] == name)
    path = folder / "mutated_config.toml"
    path.write_bytes(mutate_bytes(mutate_toml(text, ops).encode(), raw))
    robot, message = load_or_refuse([path, target[2].file], name, config=path)
    try:
        document = tomllib.loads(path.read_bytes().decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError):
        assert robot is None and "malformed TOML" in message, message
        return
    judge(config(document, target[1], target[2]), robot, message)
