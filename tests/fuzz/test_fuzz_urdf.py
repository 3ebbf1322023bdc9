"""Fuzzing the URDF loader: generated robots and mutated real files.

Every input gives a one-line InputError naming the file, or a model whose mass matrix
is checked: symmetric positive definite at q_rest, equal to pin.crba of an independent
Pinocchio parse of the same file, and, for generated robots, equal to a numpy sum over
the links written here from the URDF semantics (M = Σ_links m Jvᵀ Jv + Jωᵀ R I Rᵀ Jω,
Jacobians at each link's centre of mass: the kinetic energy of the links, as in
Siciliano et al., Robotics: Modelling, Planning and Control, ch. 7). A generated robot
without defects must load.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import DATA
from oracles import folder  # noqa: F401 (the module's folder fixture)
from oracles import (assert_positive_definite, check_finite_model, load_or_refuse, relative,
                     symmetric_M)
from strategies import FUZZ, Digits, element, mutated_xml, mutations
from symosc._paths import example_robot_data_dir, robots_dir

GENERATED_EXAMPLES = 5000
MUTATED_EXAMPLES = 5000
TOLERANCE = 1e-9  # relative Frobenius error of M
ERD = example_robot_data_dir()
SEEDS = [robots_dir() / f"{n}/{n}.urdf" for n in ("arm1", "pantilt", "exo4", "pa10")] + [
    DATA / "branchy.urdf", DATA / "joint_types.urdf", DATA / "sensor_arm.urdf",
    ERD / "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    ERD / "asr_twodof_description/urdf/TwoDofs.urdf", ERD / "ur_description/urdf/ur5_robot.urdf",
    ERD / "finger_edu_description/robots/finger_edu.urdf", ERD / "so_arm_description/urdf/so100.urdf"]
SEED_TEXT = {path: path.read_text() for path in SEEDS}

#: Defects a generated robot may carry. BENIGN ones keep it valid (it must load and
#: match the numpy oracle); NUMPY ones keep the oracle applicable when it loads.
DEFECTS = ("bad_type", "bad_axis", "zero_axis", "bad_number", "nan_number", "no_limit", "inverted_limits",
           "zero_mass", "negative_mass", "huge_mass", "indefinite_inertia", "no_inertia_element",
           "no_inertial", "duplicate_link", "duplicate_joint", "empty_name", "unicode_name", "newline_name",
           "joint_named_like_link", "no_parent", "unknown_child", "loop", "second_root", "extras",
           "unnormalized_axis", "mimic")
BENIGN = {"extras", "unicode_name", "unnormalized_axis", "joint_named_like_link"}
NUMPY = BENIGN | {"zero_mass", "no_inertia_element", "no_inertial", "newline_name", "mimic", "huge_mass",
                  "inverted_limits"}
MOVING = ("revolute", "continuous", "prismatic")
ODD_NAMES = ("ä→😀", "名前", "a b", "x" * 300, "\u00e9\u0301", "tab\there")


@dataclass
class Spec:
    """A generated robot: links (name, inertial or None) and joints, in URDF terms."""

    links: list = field(default_factory=list)
    joints: list = field(default_factory=list)
    defects: frozenset = frozenset()
    floating_base: bool = False


def serialize(spec: Spec) -> str:
    parts = []
    for link in spec.links:
        inner = ""
        if link["inertial"] is not None:
            inertial = link["inertial"]
            inner = element("origin", {"xyz": inertial["xyz"], "rpy": inertial["rpy"]})
            if inertial["mass"] is not None:
                inner += element("mass", {"value": inertial["mass"]})
            if inertial["inertia"] is not None:
                inner += element("inertia", dict(zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), inertial["inertia"])))
            inner = element("inertial", {}, inner)
        inner += link.get("extra", "")
        parts.append(element("link", {"name": link["name"]}, inner))
    for joint in spec.joints:
        inner = element("origin", {"xyz": joint["xyz"], "rpy": joint["rpy"]})
        for tag in ("parent", "child"):
            if joint[tag] is not None:
                inner += element(tag, {"link": joint[tag]})
        if joint["axis"] is not None:
            inner += element("axis", {"xyz": joint["axis"]})
        if joint["limit"] is not None:
            inner += element("limit", dict(zip(("lower", "upper", "effort", "velocity"), joint["limit"])))
        inner += joint.get("extra", "")
        parts.append(element("joint", {"name": joint["name"], "type": joint["type"]}, inner))
    return element("robot", {"name": "fuzzed"}, "".join(parts))


_AXES = [tuple(float(x) for x in row) for row in np.vstack([np.eye(3), -np.eye(3)])]


def _numbers(rng: np.random.Generator, exact: bool, size: int, scale: float) -> tuple:
    """``size`` numbers in [-scale, scale], or exact zeros (which CasADi folds)."""
    return (0.0,) * size if exact else tuple(float(x) for x in rng.uniform(-scale, scale, size))


@st.composite
def urdf_robots(draw) -> Spec:
    """A random tree of up to 7 links with random joint types, axes, limits and
    inertials, carrying up to two defects of :data:`DEFECTS` at random places.

    Hypothesis draws the structure (size, then parents, joint types, exact zeros and
    coordinate axes as digits of one integer), the number of defects and a seed; the real
    numbers, which defects and where come from the seed. An example costs a few draws.
    """
    n = draw(st.integers(1, 6))
    digits = Digits(draw(st.integers(0, 2**120)))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    defects = frozenset(str(d) for d in rng.choice(DEFECTS, draw(st.integers(0, 2)), replace=False))
    spec = Spec(defects=defects, floating_base=draw(st.integers(0, 9)) == 9)
    for i in range(n + 1):
        moments = rng.uniform(1e-3, 0.5, 3)
        offdiag = _numbers(rng, digits.take(2) == 0, 3, 0.1 * moments.min())
        inertia = (moments[0], offdiag[0], offdiag[1], moments[1], offdiag[2], moments[2])
        inertial = {"mass": float(rng.uniform(0.05, 5.0)), "xyz": _numbers(rng, False, 3, 1.0),
                    "rpy": _numbers(rng, digits.take(2) == 0, 3, math.pi), "inertia": inertia}
        spec.links.append({"name": f"l{i}", "inertial": inertial})
    if not spec.floating_base and digits.take(2):  # a massless root (welded to the world)
        spec.links[0]["inertial"] = None
    for i in range(1, n + 1):
        kinds = MOVING + ("fixed",) + (("floating", "planar") if i == 1 else ())
        kind = kinds[digits.take(len(kinds))]
        axis = _AXES[digits.take(6)] if digits.take(2) == 0 else tuple(rng.standard_normal(3))
        axis = tuple(np.asarray(axis) / np.linalg.norm(axis))
        spec.joints.append({"name": f"j{i}", "type": kind, "parent": f"l{digits.take(i)}", "child": f"l{i}",
                            "xyz": _numbers(rng, False, 3, 1.0), "rpy": _numbers(rng, digits.take(2) == 0, 3, math.pi),
                            "axis": axis,
                            "limit": (float(rng.uniform(-3.0, -0.01)), float(rng.uniform(0.01, 3.0)), 10.0, 1.0)})
    if not any(j["type"] != "fixed" for j in spec.joints):
        spec.joints[-1]["type"] = "revolute"
    for defect in sorted(defects):
        _inject(rng, spec, defect)
    return spec


def _pick(rng: np.random.Generator, options):
    return options[int(rng.integers(len(options)))]


def _inject(rng: np.random.Generator, spec: Spec, defect: str) -> None:
    """Put one defect into the generated robot (at a random link or joint)."""
    link, joint = _pick(rng, spec.links[1:]), _pick(rng, spec.joints)
    inertial = link["inertial"]
    if defect == "bad_type":
        joint["type"] = _pick(rng, ["spherical", "", "REVOLUTE", "ball", None])
    elif defect == "bad_axis":
        joint["axis"] = _pick(rng, ["nan 0 1", "1 0", "1 0 0 0", "abc", "", "inf 0 0"])
    elif defect == "zero_axis":
        joint["axis"], joint["type"] = "0 0 0", _pick(rng, MOVING)
    elif defect in ("bad_number", "nan_number"):
        key = _pick(rng, ["xyz", "rpy"])
        joint[key] = "1 abc 0" if defect == "bad_number" else _pick(rng, ["nan 0 0", "0 inf 0", "0 0 -inf"])
    elif defect == "no_limit":
        joint["limit"] = None
    elif defect == "inverted_limits":
        joint["limit"] = (1.0, -1.0, 10.0, 1.0)
    elif defect == "unnormalized_axis" and isinstance(joint["axis"], tuple):
        joint["axis"] = tuple(_pick(rng, [0.2, 3.0, 1e3]) * np.asarray(joint["axis"]))
    elif defect in ("zero_mass", "negative_mass", "huge_mass") and inertial is not None:
        inertial["mass"] = {"zero_mass": 0.0, "negative_mass": -1.0, "huge_mass": 1e200}[defect]
    elif defect == "indefinite_inertia" and inertial is not None:
        inertial["inertia"] = (-0.1,) + inertial["inertia"][1:]
    elif defect == "no_inertia_element" and inertial is not None:
        inertial["inertia"] = None
    elif defect == "no_inertial":
        link["inertial"] = None
    elif defect == "duplicate_link":
        spec.links.append(dict(link))
    elif defect == "duplicate_joint" and len(spec.joints) > 1:
        spec.joints[1]["name"] = spec.joints[0]["name"]
    elif defect == "empty_name":
        _pick(rng, [link, joint])["name"] = _pick(rng, ["", None])
    elif defect in ("unicode_name", "newline_name"):
        name = _pick(rng, ODD_NAMES) if defect == "unicode_name" else "line\nbreak"
        _rename_link(spec, link["name"], name + (link["name"] or ""))
    elif defect == "joint_named_like_link":
        joint["name"] = _pick(rng, spec.links)["name"]
    elif defect == "no_parent":
        joint["parent"] = None
    elif defect == "unknown_child":
        joint["child"] = "nosuchlink"
    elif defect == "loop":
        spec.joints.append(dict(joint, name="closing", parent=spec.links[-1]["name"], child=spec.links[0]["name"]))
    elif defect == "second_root":
        spec.links.append({"name": "orphan", "inertial": link["inertial"]})
    elif defect == "extras":
        link["extra"] = ('<visual><geometry><mesh filename="package://nowhere/m.stl"/></geometry></visual>'
                         '<collision><geometry><box size="1 1 1"/></geometry></collision><bogus a="1"/>')
        joint["extra"] = '<dynamics damping="0.1" friction="0"/><safety_controller k_velocity="1"/>'
    elif defect == "mimic":
        joint["extra"] = f'<mimic joint="{spec.joints[0]["name"]}" multiplier="2"/>'


def _rename_link(spec: Spec, old: str, new: str) -> None:
    for link in spec.links:
        if link["name"] == old:
            link["name"] = new
    for joint in spec.joints:
        for key in ("parent", "child"):
            if joint[key] == old:
                joint[key] = new


# The numpy oracle (URDF semantics written out; no Pinocchio).

def _rpy(rpy) -> np.ndarray:
    """URDF rpy: fixed axes x, y, z, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` about the unit ``axis``."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def numpy_mass_matrix(spec: Spec, coordinates: dict) -> tuple[np.ndarray, list[str]]:
    """M of a fixed-base tree of revolute/continuous/prismatic/fixed joints at the joint
    ``coordinates`` (rad or m, by joint name); columns in the returned joint order."""
    children = {j["child"] for j in spec.joints}
    root = next(link["name"] for link in spec.links if link["name"] not in children)
    pose = {root: (np.eye(3), np.zeros(3))}
    chain = {root: []}  # link → moving joints above it: (name, kind, world axis, world point)
    pending, moving = list(spec.joints), []
    while pending:
        joint = next(j for j in pending if j["parent"] in pose)
        pending.remove(joint)
        R, p = pose[joint["parent"]]
        R_j, p_j = R @ _rpy(joint["rpy"]), p + R @ np.asarray(joint["xyz"])
        axis = np.asarray(joint["axis"] if joint["axis"] is not None else (1.0, 0.0, 0.0))
        axis = axis / np.linalg.norm(axis)
        above = chain[joint["parent"]]
        if joint["type"] in MOVING:
            x = coordinates[joint["name"]]
            moving.append(joint["name"])
            above = above + [(joint["name"], joint["type"], R_j @ axis, p_j)]
            if joint["type"] == "prismatic":
                p_j = p_j + R_j @ axis * x
            else:
                R_j = R_j @ _rotation(axis, x)
        pose[joint["child"]], chain[joint["child"]] = (R_j, p_j), above
    column = {name: k for k, name in enumerate(moving)}
    M = np.zeros((len(moving), len(moving)))
    for link in spec.links:
        inertial = link["inertial"]
        if inertial is None or link["name"] == root:
            continue
        R, p = pose[link["name"]]
        c = p + R @ np.asarray(inertial["xyz"])
        ixx, ixy, ixz, iyy, iyz, izz = inertial["inertia"] or (0.0,) * 6
        R_I = R @ _rpy(inertial["rpy"])
        I_world = R_I @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ R_I.T
        Jv, Jw = np.zeros((3, len(moving))), np.zeros((3, len(moving)))
        for name, kind, z, o in chain[link["name"]]:
            if kind == "prismatic":
                Jv[:, column[name]] = z
            else:
                Jv[:, column[name]], Jw[:, column[name]] = np.cross(z, c - o), z
        M += float(inertial["mass"] or 0.0) * Jv.T @ Jv + Jw.T @ I_world @ Jw
    return M, moving


def _numpy_applicable(spec: Spec) -> bool:
    return (spec.defects <= NUMPY and not spec.floating_base
            and all(j["type"] in MOVING + ("fixed",) for j in spec.joints))


def _valid(spec: Spec) -> bool:
    return spec.defects <= BENIGN


def _moving_frames(spec: Spec) -> set[str]:
    """Names of the links and joints that some joint moves (not welded to the world)."""
    moving, grown = set(), True
    while grown:
        grown = False
        for joint in spec.joints:
            if joint["child"] not in moving and (joint["type"] != "fixed" or joint["parent"] in moving):
                moving |= {joint["child"], joint["name"]}
                grown = True
    return moving


def _coordinates(robot, q: np.ndarray) -> dict:
    """Joint angle or displacement by name from a Pinocchio configuration."""
    model = robot.model
    out = {}
    for j in range(1, model.njoints):
        iq = model.idx_qs[j]
        out[model.names[j]] = math.atan2(q[iq + 1], q[iq]) if model.nqs[j] == 2 else q[iq]
    return out


def _reference_parse(path: Path, floating_base: bool) -> pin.Model:
    """Pinocchio's own parse of ``path``; a ``<robot>`` without the name urdfdom requires
    (symosc reads it under the file's stem) gets one here by plain text insertion."""
    root = [pin.JointModelFreeFlyer()] if floating_base else []
    text = path.read_text()
    match = re.search(r"<robot\b[^>]*>", text)
    if match and not re.search(r"\bname\s*=", match.group(0)):
        text = text[:match.start()] + '<robot name="reference"' + text[match.start() + len("<robot"):]
        return pin.buildModelFromXML(text, *root)
    return pin.buildModelFromUrdf(str(path), *root)


def check_urdf_model(robot, path: Path, floating_base: bool, spec: Spec | None = None) -> None:
    """The loaded model against an independent Pinocchio parse and, for a generated
    robot, the numpy oracle: at q_rest and at a seeded random configuration."""
    check_finite_model(robot)
    model = robot.model
    reference = _reference_parse(path, floating_base)
    rng = np.random.default_rng(0)
    q_random = pin.integrate(model, robot.q_rest, rng.uniform(-1.0, 1.0, model.nv))
    assert_positive_definite(symmetric_M(model, robot.q_rest))
    for q in (robot.q_rest, q_random):
        M = symmetric_M(model, q)
        if model.names[1:] == reference.names[1:]:  # no locked joints on a bare URDF
            assert relative(M, symmetric_M(reference, q)) <= TOLERANCE
        if spec is not None and _numpy_applicable(spec):
            M_np, names = numpy_mass_matrix(spec, _coordinates(robot, q))
            order = [model.idx_vs[model.getJointId(name)] for name in names]
            error = relative(M[np.ix_(order, order)], M_np)
            assert error <= TOLERANCE, error


@pytest.mark.slow
@settings(FUZZ, max_examples=GENERATED_EXAMPLES)
@given(spec=urdf_robots(), frame=st.sampled_from([None] * 6 + ["l1", "j1", "nosuchframe", ""]))
def test_generated_urdf_robots(folder, spec, frame):
    path = folder / "generated.urdf"
    path.write_text(serialize(spec))
    robot, message = load_or_refuse([path], path, frame=frame, floating_base=spec.floating_base)
    if robot is None:
        assert not _valid(spec) or (frame is not None and frame not in _moving_frames(spec)), message
        return
    check_urdf_model(robot, path, spec.floating_base, spec)
    assert frame is None or robot.tasks[0].frame == frame


@pytest.mark.slow
@settings(FUZZ, max_examples=MUTATED_EXAMPLES)
@given(seed=st.sampled_from(SEEDS), mutation=mutations, floating_base=st.integers(0, 9).map(lambda k: k == 0))
def test_mutated_urdf_files(folder, seed, mutation, floating_base):
    path = folder / "mutated.urdf"
    path.write_bytes(mutated_xml(SEED_TEXT[seed], mutation))
    robot, _ = load_or_refuse([path], path, floating_base=floating_base)
    if robot is not None:
        check_urdf_model(robot, path, floating_base)
