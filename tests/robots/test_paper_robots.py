"""Checks of the robot descriptions taken from the papers (robots/arm1, pa10, pantilt, exo4).

The URDFs are loaded directly with Pinocchio (no dependency on the symosc package).
Conventions: SI units; Jacobians are Pinocchio frame Jacobians in LOCAL_WORLD_ALIGNED
(origin at the frame, axes of the world), rows 0:3 linear and 3:6 angular.
Papers: "Vuong" = Vuong et al., An Analysis of the Operational Space Control of Robots;
"admittance paper" = Simplified Stable Admittance Control Using End-Effector Orientations.
"""

from __future__ import annotations

import functools
import math
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

ROBOTS_DIR = Path(__file__).resolve().parents[2] / "robots"
NAMES = ("arm1", "pa10", "pantilt", "exo4")
N_SAMPLES = 200
TASK_ROWS = {"pose": 6, "position": 3, "orientation": 3, "euler": 3}

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@functools.lru_cache(maxsize=None)
def load(name: str) -> pin.Model:
    return pin.buildModelFromUrdf(str(ROBOTS_DIR / name / f"{name}.urdf"))


@functools.lru_cache(maxsize=None)
def toml(name: str) -> dict:
    with open(ROBOTS_DIR / name / "robot.toml", "rb") as f:
        return tomllib.load(f)


def random_configurations(model: pin.Model, seed: int, n: int = N_SAMPLES) -> np.ndarray:
    """n configurations drawn uniformly inside the URDF position limits."""
    rng = np.random.default_rng(seed)
    return rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, size=(n, model.nq))


def frame_jacobian(model: pin.Model, data: pin.Data, q: np.ndarray, frame: str) -> np.ndarray:
    jac = pin.computeFrameJacobian(model, data, q, model.getFrameId(frame), LWA)
    return np.asarray(jac).reshape(6, model.nv)  # the bindings return (6,) when nv == 1


def frame_pose(model: pin.Model, data: pin.Data, q: np.ndarray, frame: str) -> pin.SE3:
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)]


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


# --------------------------------------------------------------------------------------
# (a) admittance paper: angular-velocity Jacobians, eqs. (42) and (44)


def eq42(q: np.ndarray) -> np.ndarray:
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    return np.array([[0.0, s1], [0.0, -c1], [1.0, 0.0]])


def eq44(q: np.ndarray) -> np.ndarray:
    s1, s2, s3 = (math.sin(x) for x in q[:3])
    c1, c2, c3 = (math.cos(x) for x in q[:3])
    return np.array([
        [0.0, s1, -c1 * s2, c1 * c2 * s3 + c3 * s1],
        [0.0, -c1, -s1 * s2, c2 * s1 * s3 - c1 * c3],
        [1.0, 0.0, c2, s2 * s3],
    ])


def test_pantilt_angular_jacobian_is_eq42():
    model = load("pantilt")
    data = model.createData()
    assert model.nq == model.nv == 2
    for q in random_configurations(model, seed=42):
        jw = frame_jacobian(model, data, q, "ee")[3:6]
        np.testing.assert_allclose(jw, eq42(q), rtol=0, atol=1e-12)


def test_pantilt_orientation_is_eq9():
    """R_ee = Rz(gamma) Ry(beta) with gamma = q1, beta = -q2 (eq. (9) without alpha's pi/2)."""
    model = load("pantilt")
    data = model.createData()
    for q in random_configurations(model, seed=9):
        rot = frame_pose(model, data, q, "ee").rotation
        np.testing.assert_allclose(rot, rot_z(q[0]) @ rot_y(-q[1]), rtol=0, atol=1e-12)


def test_exo4_angular_jacobian_is_eq44():
    model = load("exo4")
    data = model.createData()
    assert model.nq == model.nv == 4
    for q in random_configurations(model, seed=44):
        jw = frame_jacobian(model, data, q, "ee")[3:6]
        np.testing.assert_allclose(jw, eq44(q), rtol=0, atol=1e-12)


def test_exo4_fourth_column_does_not_depend_on_q4():
    model = load("exo4")
    data = model.createData()
    lo, hi = model.lowerPositionLimit[3], model.upperPositionLimit[3]
    for q in random_configurations(model, seed=4, n=20):
        columns = []
        for q4 in np.linspace(lo, hi, 7):
            q[3] = q4
            columns.append(frame_jacobian(model, data, q, "ee")[3:6, 3].copy())
        np.testing.assert_allclose(columns, np.tile(columns[0], (7, 1)), rtol=0, atol=1e-12)


def test_exo4_orientation_at_q3_zero_is_eq10():
    """At q3 = 0: R_ee = Rz(q1) Ry(-q2 - q4), i.e. gamma = q1, beta = -q2 - q4 (eq. (10))."""
    model = load("exo4")
    data = model.createData()
    for q in random_configurations(model, seed=10):
        q[2] = 0.0
        rot = frame_pose(model, data, q, "ee").rotation
        np.testing.assert_allclose(rot, rot_z(q[0]) @ rot_y(-q[1] - q[3]), rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------
# (b) Vuong Fig. 1: the 1-DOF arm, y = l sin q

ARM1_L = 0.5  # m
ARM1_A = 0.258494  # kg m^2: rod 0.002084 + 0.1 * 0.25^2 + sphere 0.00016 + 1.0 * 0.5^2


def test_arm1_tip_y_is_l_sin_q():
    model = load("arm1")
    data = model.createData()
    assert model.nq == model.nv == 1
    for q in random_configurations(model, seed=1):
        p = frame_pose(model, data, q, "tip").translation
        np.testing.assert_allclose(
            p, [ARM1_L * math.cos(q[0]), ARM1_L * math.sin(q[0]), 0.0], rtol=0, atol=1e-12)
        jac = frame_jacobian(model, data, q, "tip")
        assert jac[1, 0] == pytest.approx(ARM1_L * math.cos(q[0]), abs=1e-12)


def test_arm1_is_horizontal_with_constant_inertia():
    """Rotation about world z: no gravity torque (Vuong's model (1)), constant A."""
    model = load("arm1")
    data = model.createData()
    for q in random_configurations(model, seed=2):
        assert pin.computeGeneralizedGravity(model, data, q)[0] == pytest.approx(0.0, abs=1e-12)
        assert pin.crba(model, data, q)[0, 0] == pytest.approx(ARM1_A, abs=1e-12)


# --------------------------------------------------------------------------------------
# (c) PA10-7C

PA10_JOINTS = ("S1", "S2", "S3", "E1", "E2", "W1", "W2")
PA10_LIMITS_DEG = (177.0, 94.0, 174.0, 137.0, 255.0, 165.0, 255.0)
PA10_EFFORT = (232.0, 232.0, 100.0, 100.0, 14.5, 14.5, 14.5)  # N m
PA10_VELOCITY = (1.0, 1.0, 2.0, 2.0, 2 * math.pi, 2 * math.pi, 2 * math.pi)  # rad/s
PA10_FLANGE_Z = 0.317 + 0.450 + 0.480 + 0.070  # m
PA10_MASSES = (9.78, 8.41, 3.52, 4.31, 3.45, 1.46, 0.24)  # kg, bodies moved by S1..W2


def test_pa10_structure_and_limits():
    model = load("pa10")
    assert model.nq == model.nv == 7
    assert tuple(model.names[1:]) == PA10_JOINTS
    limits = np.radians(PA10_LIMITS_DEG)
    np.testing.assert_allclose(model.upperPositionLimit, limits, rtol=0, atol=1e-15)
    np.testing.assert_allclose(model.lowerPositionLimit, -limits, rtol=0, atol=1e-15)
    np.testing.assert_allclose(model.effortLimit, PA10_EFFORT, rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.velocityLimit, PA10_VELOCITY, rtol=0, atol=1e-12)
    masses = [model.inertias[j].mass for j in range(1, 8)]
    np.testing.assert_allclose(masses, PA10_MASSES, rtol=0, atol=1e-12)


def test_pa10_zero_pose():
    model = load("pa10")
    data = model.createData()
    q = np.zeros(7)
    pose = frame_pose(model, data, q, "tool")
    np.testing.assert_allclose(pose.translation, [0.0, 0.0, PA10_FLANGE_Z], rtol=0, atol=1e-12)
    np.testing.assert_allclose(pose.rotation, np.eye(3), rtol=0, atol=1e-15)
    # joint axes in world axes at q = 0: Z, Y, Z, Y, Z, Y, Z
    z, y = [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]
    jw = frame_jacobian(model, data, q, "tool")[3:6]
    np.testing.assert_allclose(jw.T, [z, y, z, y, z, y, z], rtol=0, atol=1e-15)


# --------------------------------------------------------------------------------------
# (d) inertia: every moving body has mass, PD inertia; mass matrix PD


@pytest.mark.parametrize("name", NAMES)
def test_mass_matrix_positive_definite(name):
    model = load(name)
    data = model.createData()
    for q in random_configurations(model, seed=7):
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle
        assert np.linalg.eigvalsh(m).min() > 1e-9, q


@pytest.mark.parametrize("name", NAMES)
def test_every_moving_link_has_mass_and_inertia(name):
    model = load(name)
    for inertia in model.inertias[1:]:  # Pinocchio bodies (fixed links merged)
        assert inertia.mass > 0.0
        assert np.linalg.eigvalsh(inertia.inertia).min() > 0.0
    root = ET.parse(ROBOTS_DIR / name / f"{name}.urdf").getroot()
    children = {j.find("child").get("link") for j in root.iter("joint")}
    for link in root.iter("link"):
        assert link.find(".//mesh") is None, "no meshes"
        if link.get("name") not in children:
            continue  # the fixed base
        inertial = link.find("inertial")
        assert inertial is not None, link.get("name")
        assert float(inertial.find("mass").get("value")) > 0.0
        i = {k: float(v) for k, v in inertial.find("inertia").attrib.items()}
        tensor = np.array([[i["ixx"], i["ixy"], i["ixz"]],
                           [i["ixy"], i["iyy"], i["iyz"]],
                           [i["ixz"], i["iyz"], i["izz"]]])
        assert np.linalg.eigvalsh(tensor).min() > 0.0, link.get("name")
    for joint in root.iter("joint"):
        assert joint.get("type") in ("revolute", "fixed")
        if joint.get("type") == "revolute":
            lim = joint.find("limit")
            assert float(lim.get("lower")) < float(lim.get("upper"))
            assert float(lim.get("velocity")) > 0.0 and float(lim.get("effort")) > 0.0


# --------------------------------------------------------------------------------------
# (e) robot.toml


@pytest.mark.parametrize("name", NAMES)
def test_robot_toml(name):
    model = load(name)
    meta = toml(name)
    robot = meta["robot"]
    assert robot["name"] == name
    assert (ROBOTS_DIR / name / robot["source"]).is_file()
    assert robot["control_dt"] == 0.001
    assert robot["provenance"].strip()
    q_rest = np.asarray(robot["q_rest"], dtype=float)
    assert q_rest.shape == (model.nq,)
    assert np.all(q_rest >= model.lowerPositionLimit)
    assert np.all(q_rest <= model.upperPositionLimit)
    assert meta["tasks"], "at least one task"
    for task in meta["tasks"]:
        assert model.existFrame(task["frame"]), task["frame"]
        n_rows = TASK_ROWS[task["kind"]]
        rows = task.get("components", list(range(n_rows)))
        assert len(set(rows)) == len(rows) and all(0 <= r < n_rows for r in rows)
        assert len(task["kp"]) == len(rows) and len(task["kd"]) == len(rows)
        assert all(k > 0 for k in task["kp"] + task["kd"])
    for key in ("kp", "kd"):
        gain = meta["posture"][key]
        gains = [gain] if isinstance(gain, (int, float)) else gain
        assert len(gains) in (1, model.nv) and all(g > 0 for g in gains)


def kept_task_rows(name: str, q: np.ndarray) -> np.ndarray:
    model = load(name)
    task = toml(name)["tasks"][0]
    jac = frame_jacobian(model, model.createData(), q, task["frame"])
    offset = {"pose": 0, "position": 0, "orientation": 3, "euler": 3}[task["kind"]]  # euler: the world angular rows
    rows = task.get("components", list(range(TASK_ROWS[task["kind"]])))
    return jac[[offset + r for r in rows]]


@pytest.mark.parametrize("name", NAMES)
def test_task_regular_at_q_rest(name):
    """The first task's kept rows have full row rank at q_rest (not singular)."""
    jac = kept_task_rows(name, np.asarray(toml(name)["robot"]["q_rest"], dtype=float))
    assert np.linalg.svd(jac, compute_uv=False).min() > 0.1


def test_task_rows_match_the_papers():
    """arm1 keeps world y (Vuong: y = l sin q); pantilt keeps the beta, gamma rows of (42)."""
    q = np.array([0.3])
    np.testing.assert_allclose(kept_task_rows("arm1", q), [[ARM1_L * math.cos(0.3)]], atol=1e-12)
    q = np.array([0.7, -0.4])
    np.testing.assert_allclose(kept_task_rows("pantilt", q), eq42(q)[1:], rtol=0, atol=1e-12)
