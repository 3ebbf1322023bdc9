"""Fuzzing the MJCF loader: generated models and mutated real files.

Every input gives a one-line InputError naming the file, or a model whose mass matrix
and gravity torques equal MuJoCo's own (``mj_fullM`` and ``qfrc_bias`` at zero velocity,
on the robot's dofs) for the same file at q_rest and at a random configuration, with M
positive definite at q_rest. The map between Pinocchio's and MuJoCo's coordinates is
written here from the conventions of :mod:`symosc.mjcf` (hinge/slide: q = qpos; ball:
quaternion (x, y, z, w) vs (w, x, y, z); free: linear velocity in body vs world axes).
A generated model without defects must load.
"""

from __future__ import annotations

import importlib.util
import math
import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import DATA
from oracles import folder  # noqa: F401 (the module's folder fixture)
from oracles import (assert_positive_definite, check_finite_model, load_or_refuse,
                     mujoco_compile, relative, symmetric_M)
from strategies import ALLOCATING, FUZZ, Digits, element, mutate_bytes, mutate_tree, mutations

GENERATED_EXAMPLES = 5000
MUTATED_EXAMPLES = 5000
TOLERANCE = 1e-9
GYM = Path(importlib.util.find_spec("gymnasium").submodule_search_locations[0]) / "envs" / "mujoco" / "assets"
DM = DATA / "third_party" / "dm_control"
_DM_COMMON = ("common/materials.xml", "common/skybox.xml", "common/visual.xml")
#: Seed families: (folder, main file, the files it includes, paths relative to the folder).
FAMILIES = [(GYM, name, ()) for name in ("pusher.xml", "reacher.xml", "inverted_double_pendulum.xml",
                                          "inverted_pendulum.xml", "half_cheetah.xml", "hopper.xml", "swimmer.xml",
                                          "walker2d.xml", "ant.xml", "humanoid.xml")]
FAMILIES += [(DM, name, _DM_COMMON) for name in ("acrobot.xml", "reacher.xml", "finger.xml", "manipulator.xml")]
FAMILIES += [(DATA / "mjcf", "features_arm.xml", ("features_defaults.xml", "features_wrist.xml")),
             (DATA / "mjcf", "floating.xml", ()), (DATA, "arm.xml", ())]


def _pristine(folder: Path, name: str) -> str:
    """A seed file with its textures shrunk to 8 × 8 (they cost compile time, not
    parsing; the fuzzing targets the model)."""
    root = ElementTree.fromstring((folder / name).read_text())
    for texture in root.iter("texture"):
        for key in ("width", "height"):
            if key in texture.attrib:
                texture.set(key, "8")
    return ElementTree.tostring(root, encoding="unicode")


TEXTS = {(folder.name, name): _pristine(folder, name) for folder, main, included in FAMILIES
         for name in (main,) + included}

DEFECTS = ("nan_pos", "nan_axis", "nan_quat", "nan_mass", "nan_gravity", "nan_armature", "nan_ref",
           "inf_pos", "zero_mass", "negative_mass", "huge_mass", "zero_axis", "inverted_range",
           "duplicate_name", "unicode_name", "newline_name", "empty_names", "unknown_class",
           "unknown_actuator_joint", "nested_free", "free_armature", "missing_include", "latin1",
           "body_named_world", "site_named_like_body", "unknown_attribute", "unknown_element",
           "degree_angles", "gravity_off", "second_tree", "geom_inertia", "fullinertia")
BENIGN = {"unicode_name", "empty_names", "degree_angles", "gravity_off", "second_tree", "geom_inertia",
          "fullinertia", "site_named_like_body"}
JOINT_TYPES = ("hinge", "slide", "ball", "hinge")


@st.composite
def mjcf_models(draw) -> tuple[bytes, frozenset]:
    """A random MJCF robot of up to 5 bodies: hinge, slide and ball joints (several per
    body), anchors, refs, ranges, armature (also from the default class), explicit
    inertia, sites, a motor per joint, gravity; up to two defects of :data:`DEFECTS`
    (structure drawn as in :func:`test_fuzz_urdf.urdf_robots`).

    Returns:
        The file's bytes and its defects.
    """
    n = draw(st.integers(1, 5))
    digits = Digits(draw(st.integers(0, 2**120)))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    defects = frozenset(str(d) for d in rng.choice(DEFECTS, draw(st.integers(0, 2)), replace=False))
    degrees = "degree_angles" in defects
    unit = 180.0 / math.pi if degrees else 1.0
    bodies, joints = [], []
    for i in range(n):
        count = digits.take(3) if i else 1 + digits.take(2)  # the root body moves
        body_joints = []
        for k in range(count):
            kind = JOINT_TYPES[digits.take(4)] if k == 0 else ("hinge", "slide")[digits.take(2)]
            if k and body_joints[0]["type"] == "ball":  # MuJoCo: no rotation after a ball joint
                break
            axis = tuple(np.eye(3)[digits.take(3)]) if digits.take(2) else tuple(rng.standard_normal(3))
            joint = {"name": f"j{i}_{k}", "type": kind, "axis": axis, "pos": tuple(rng.uniform(-0.05, 0.05, 3)),
                     "ref": None, "range": None, "armature": None}
            if kind != "ball":
                joint["ref"] = (float(rng.uniform(-0.5, 0.5)) * unit,) if digits.take(2) else None
                low, high = float(rng.uniform(-2.0, -0.1)), float(rng.uniform(0.1, 2.0))
                joint["range"] = (low * unit, high * unit) if digits.take(2) else None
            joint["armature"] = (float(rng.uniform(0.0, 0.1)),) if digits.take(2) else None
            body_joints.append(joint)
            joints.append(joint)
        quat = tuple(rng.standard_normal(4)) if digits.take(2) else None
        mass, (x, y, z) = float(rng.uniform(0.1, 3.0)), rng.uniform(0.05, 0.4, 3) ** 2  # a box's moments
        inertial = {"pos": tuple(rng.uniform(-0.1, 0.1, 3)), "mass": (mass,),
                    "diaginertia": (mass * (y + z) / 12, mass * (x + z) / 12, mass * (x + y) / 12)}
        bodies.append({"name": f"b{i}", "parent": digits.take(i) if i else None,
                       "pos": tuple(rng.uniform(-0.3, 0.3, 3)), "quat": quat, "joints": body_joints,
                       "inertial": inertial, "sites": [f"s{i}"] if digits.take(2) else []})
    head = {"compiler": {"angle": "degree" if degrees else "radian", "autolimits": "true"},
            "option": {"gravity": tuple(rng.uniform(-10.0, 10.0, 3))}}
    default = {"armature": (float(rng.uniform(0.0, 0.05)),)}
    for defect in sorted(defects):
        _inject(rng, defect, bodies, joints, head, default)
    return _serialize(bodies, joints, head, default), defects


def _inject(rng, defect: str, bodies: list, joints: list, head: dict, default: dict) -> None:
    """Put one defect into the generated model (at a random body or joint)."""
    body, joint = bodies[int(rng.integers(len(bodies)))], joints[int(rng.integers(len(joints)))]
    inertial = body["inertial"] if body["inertial"] is not None else {}  # (geom inertia: nothing to spoil)
    if defect.startswith(("nan_", "inf_")):
        value, field = defect[:3], defect[4:]
        if field in ("pos", "quat"):
            body[field] = f"{value} 0 0" + (" 1" if field == "quat" else "")
        elif field == "mass":
            inertial["mass"] = value
        elif field == "gravity":
            head["option"]["gravity"] = f"0 {value} -9.81"
        elif field in ("axis", "armature", "ref"):
            joint[field] = {"axis": f"{value} 0 1", "armature": value, "ref": value}[field]
    elif defect in ("zero_mass", "negative_mass", "huge_mass"):
        inertial["mass"] = {"zero_mass": "0", "negative_mass": "-1", "huge_mass": "1e300"}[defect]
    elif defect == "zero_axis":
        joint["axis"] = "0 0 0"
    elif defect == "inverted_range" and joint["type"] != "ball":
        joint["range"] = "1 -1"
    elif defect == "duplicate_name" and len(bodies) > 1:
        bodies[-1]["name"] = bodies[0]["name"]
        joints[-1]["name"] = joints[0]["name"]
    elif defect in ("unicode_name", "newline_name"):
        joint["name"] = ("ä→😀 " if defect == "unicode_name" else "line\nbreak") + (joint["name"] or "")
        body["name"] = ("名前" if defect == "unicode_name" else "two\nlines") + (body["name"] or "")
    elif defect == "empty_names":
        body["name"], joint["name"] = None, None
        for site in range(len(body["sites"])):
            body["sites"][site] = None
    elif defect == "unknown_class":
        joint["class"] = "nosuchclass"
    elif defect == "nested_free" and body["parent"] is not None:
        body["joints"].insert(0, {"name": "nested_free", "type": "free"})
    elif defect == "free_armature":
        bodies[0]["joints"] = [{"name": "free_root", "type": "free", "armature": "0.1"}]
    elif defect == "body_named_world":
        body["name"] = "world"
    elif defect == "site_named_like_body":
        body["sites"].append(bodies[0]["name"])
    elif defect == "second_tree":
        bodies.append({"name": "object", "parent": None, "pos": (1.0, 0.0, 0.0), "quat": None,
                       "joints": [{"name": "object_free", "type": "free"}], "sites": ["object_site"],
                       "inertial": {"pos": (0.0, 0.0, 0.0), "mass": (0.5,), "diaginertia": (0.01, 0.01, 0.01)}})
    elif defect == "geom_inertia":
        body["inertial"] = None
        body["geom"] = {"type": "capsule", "fromto": (0.0, 0.0, 0.0, 0.2, 0.0, 0.0), "size": (0.03,),
                        "density": (500.0,)}
    elif defect == "fullinertia" and inertial:
        inertial.pop("diaginertia")
        inertial["fullinertia"] = (0.03, 0.02, 0.04, 0.001, -0.002, 0.0005)
    elif defect == "gravity_off":
        head["flag"] = True
    else:
        head.setdefault("defects", set()).add(defect)  # applied while serializing


def _serialize(bodies, joints, head, default) -> bytes:
    children = {}
    for i, body in enumerate(bodies):
        children.setdefault(body["parent"], []).append(i)

    def body_xml(i: int) -> str:
        body = bodies[i]
        inner = "".join(element("joint", joint) for joint in body["joints"])
        if body["inertial"] is not None:
            inner += element("inertial", body["inertial"])
        if body.get("geom"):
            inner += element("geom", body["geom"])
        inner += "".join(element("site", {"name": s, "pos": "0.05 0 0"}) for s in body["sites"])
        inner += "".join(body_xml(k) for k in children.get(i, []))
        return element("body", {"name": body["name"], "pos": body["pos"], "quat": body["quat"]}, inner)

    extra = head.get("defects", set())
    option = element("option", head["option"], element("flag", {"gravity": "disable"}) if head.get("flag") else "")
    text = (element("compiler", head["compiler"]) + option + element("default", {}, element("joint", default))
            + element("worldbody", {}, "".join(body_xml(i) for i in children[None])))
    motors = [element("motor", {"joint": j["name"], "gear": "2", "ctrlrange": "-1 1", "ctrllimited": "true"})
              for j in joints if j["type"] in ("hinge", "slide") and j["name"] is not None]
    if "unknown_actuator_joint" in extra:
        motors.append(element("motor", {"joint": "nosuchjoint"}))
    text += element("actuator", {}, "".join(motors))
    if "missing_include" in extra:
        text += element("include", {"file": "nowhere.xml"})
    if "unknown_attribute" in extra:
        text = text.replace("<site ", '<site bogus="1" ', 1).replace("<inertial ", '<inertial bogus="1" ', 1)
    if "unknown_element" in extra:
        text = text.replace("<worldbody >", "<worldbody ><bogus/>", 1)
    document = element("mujoco", {"model": "fuzzed"}, text)
    if "latin1" in extra:
        document = '<?xml version="1.0" encoding="latin-1"?>' + document.replace('name="b0"', 'name="b\xe90"')
        return document.encode("latin-1", errors="xmlcharrefreplace")
    return document.encode()


# The oracle: MuJoCo's M and gravity torques on the robot's dofs.

def _mujoco_joint(mj: mujoco.MjModel, name: str) -> int:
    """MuJoCo joint id of a Pinocchio joint name (symosc names an unnamed joint ``joint<i>``)."""
    j = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
    match = re.fullmatch(r"joint(\d+)", name)
    if j < 0 and match and int(match[1]) < mj.njnt and not mj.joint(int(match[1])).name:
        j = int(match[1])
    assert j >= 0, f"no MuJoCo joint for '{name}'"
    return j


def mujoco_maps(model: pin.Model, mj: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """qpos (MuJoCo's qpos0 off the robot) and T with qvel = T v on the robot's dofs."""
    qpos, T = mj.qpos0.copy(), np.zeros((mj.nv, model.nv))
    for j in range(1, model.njoints):
        jid = _mujoco_joint(mj, model.names[j])
        iq, iv, a, d = model.idx_qs[j], model.idx_vs[j], mj.jnt_qposadr[jid], mj.jnt_dofadr[jid]
        kind = int(mj.jnt_type[jid])
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            x, y, z, w = q[iq + 3:iq + 7] / np.linalg.norm(q[iq + 3:iq + 7])
            qpos[a:a + 7] = np.r_[q[iq:iq + 3], w, x, y, z]
            T[d:d + 3, iv:iv + 3] = pin.Quaternion(w, x, y, z).matrix()  # world ← body linear velocity
            T[d + 3:d + 6, iv + 3:iv + 6] = np.eye(3)
        elif kind == mujoco.mjtJoint.mjJNT_BALL:
            x, y, z, w = q[iq:iq + 4] / np.linalg.norm(q[iq:iq + 4])
            qpos[a:a + 4] = w, x, y, z
            T[d:d + 3, iv:iv + 3] = np.eye(3)
        else:
            qpos[a], T[d, iv] = q[iq], 1.0
    return qpos, T


def check_mjcf_model(robot, path: Path) -> None:
    """M and g of the loaded model against MuJoCo's compile of the same file."""
    check_finite_model(robot)
    model = robot.model
    mj = mujoco_compile(path)
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(0)
    q_random = pin.integrate(model, robot.q_rest, rng.uniform(-1.0, 1.0, model.nv))
    assert_positive_definite(symmetric_M(model, robot.q_rest))
    for q in (robot.q_rest, q_random):
        data.qpos[:], T = mujoco_maps(model, mj, q)
        data.qvel[:] = 0.0
        mujoco.mj_forward(mj, data)
        M = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, data, M)
        M_mujoco, g_mujoco = T.T @ M @ T, T.T @ data.qfrc_bias
        assert relative(symmetric_M(model, q), M_mujoco) <= TOLERANCE, relative(symmetric_M(model, q), M_mujoco)
        g = pin.computeGeneralizedGravity(model, model.createData(), q)
        # relative to g, with a floor for g ≈ 0 of 1e-12 of M's largest entry times |gravity| (1 m lever);
        # scaled by the largest entry, so that huge masses do not overflow the norms
        scale = max(np.abs(g).max(), np.abs(g_mujoco).max(), np.abs(M_mujoco).max())
        floor = 1e-12 * np.abs(M_mujoco).max() / scale * model.nv * max(np.linalg.norm(model.gravity.linear), 1.0)
        assert np.linalg.norm((g - g_mujoco) / scale) <= TOLERANCE * np.linalg.norm(g_mujoco / scale) + floor


@pytest.mark.slow
@settings(FUZZ, max_examples=GENERATED_EXAMPLES)
@given(model=mjcf_models())
def test_generated_mjcf_models(folder, model):
    data, defects = model
    path = folder / "generated.xml"
    path.write_bytes(data)
    robot, message = load_or_refuse([path], path)
    if robot is None:
        assert not defects <= BENIGN, message
        return
    check_mjcf_model(robot, path)


_written: dict[Path, str] = {}  # files of the fuzz folder that differ from their seed


@pytest.mark.slow
@settings(FUZZ, max_examples=MUTATED_EXAMPLES)
@given(seed=st.integers(0, len(FAMILIES) - 1), mutation=mutations, target=st.integers(0, 7))
def test_mutated_mjcf_files(folder, seed, mutation, target):
    source, main, included = FAMILIES[seed]
    family = folder / source.name
    name = included[target] if target < len(included) else main  # at times an included file
    for path, text in list(_written.items()):  # restore the files an earlier example mutated
        path.write_text(text)
        del _written[path]
    for other in (main,) + included:
        if not (family / other).is_file():
            (family / other).parent.mkdir(parents=True, exist_ok=True)
            (family / other).write_text(TEXTS[(source.name, other)])
    root = ElementTree.fromstring(TEXTS[(source.name, name)])
    tree_ops, byte_ops = mutation
    mutate_tree(root, tree_ops, skip=ALLOCATING)
    mutated = family / name
    mutated.write_bytes(mutate_bytes(ElementTree.tostring(root, encoding="utf-8"), byte_ops))
    _written[mutated] = TEXTS[(source.name, name)]
    robot, _ = load_or_refuse([family / main, mutated], family / main)
    if robot is not None:
        check_mjcf_model(robot, family / main)
