"""Gravity regressor g(q) = Yg(q) θ (the admittance paper, eq. 17 at q̇ = q̈ = 0).

Oracles: Pinocchio's ``computeGeneralizedGravity`` and ``computeJointTorqueRegressor(q,
0, 0)`` (columns 0..3 of each joint's block of 10, its parameters from
``Inertia.toDynamicParameters()``), the symbolic model's own g, on every built-in robot
and on example-robot-data URDFs symosc did not write (revolute, continuous (cos, sin)
joints, a free-flyer base); and the generated ``regressor`` function against the
generated ``opspace`` function's g.
"""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc._paths import example_robot_data_dir
from symosc.codegen.render import render, write_folder
from symosc.controllers.spec import ControllerSpec, make_function, make_functions, opspace_draft
from symosc.opspace import opspace, task_scales
from symosc.robot import load_robot
from symosc.symbolic import symbolic_model
from symosc.symbolic.regressor import PARAMETERS, gravity_regressor, regressor_draft
from tests.conftest import BUILTIN, random_state

STATES = 5
#: (file under example-robot-data's robots/, floating base): arms, continuous joints, a free flyer.
THIRD_PARTY = [
    ("kinova_description/robots/kinova.urdf", False),
    ("ur_description/urdf/ur10_robot.urdf", False),
    ("xarm_description/urdf/xarm7.urdf", False),
    ("double_pendulum_description/urdf/double_pendulum_continuous.urdf", False),
    ("solo_description/robots/solo12.urdf", True),
]


def pinocchio_gravity_columns(model: pin.Model, q: np.ndarray):
    """g(q), the gravity columns (0..3 of every joint block) of Pinocchio's joint-torque
    regressor at q̇ = q̈ = 0, and their parameters from toDynamicParameters()."""
    data = model.createData()
    zero = np.zeros(model.nv)
    Y = np.reshape(pin.computeJointTorqueRegressor(model, data, q, zero, zero), (model.nv, -1))
    columns = [10 * (k - 1) + j for k in range(1, model.njoints) for j in range(len(PARAMETERS))]
    theta = np.concatenate([model.inertias[k].toDynamicParameters()[:4] for k in range(1, model.njoints)])
    return pin.computeGeneralizedGravity(model, data, q), Y[:, columns], theta, Y


def check_robot(robot, seed: int) -> None:
    sym = symbolic_model(robot)
    regressor = gravity_regressor(sym)
    model = robot.model
    p = 4 * (model.njoints - 1)
    assert regressor.Yg.shape == (model.nv, p) and len(regressor.theta) == len(regressor.theta_names) == p
    theta = np.array(regressor.theta)
    evaluate = ca.Function("f", [sym.q], [regressor.Yg, sym.g])
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        q, _ = random_state(model, rng)
        Yg, g_sym = (np.array(x).reshape(model.nv, -1) for x in evaluate(q))
        g_pin, Y_pin, theta_pin, Y_full = pinocchio_gravity_columns(model, q)
        scale = max(1.0, np.abs(g_pin).max())
        np.testing.assert_allclose(Yg @ theta, g_pin, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(Yg @ theta, g_sym[:, 0], rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(Yg, Y_pin, rtol=0, atol=1e-10 * max(1.0, np.abs(Y_pin).max()))
        np.testing.assert_allclose(theta, theta_pin, rtol=0, atol=1e-14)
        # The columns left out are those gravity does not reach (rotational inertia).
        rest = np.delete(Y_full, [10 * (k - 1) + j for k in range(1, model.njoints) for j in range(4)], axis=1)
        assert np.abs(rest).max(initial=0.0) < 1e-12


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_robots(name):
    check_robot(load_robot(name), seed=11)


@pytest.mark.parametrize("path,floating", THIRD_PARTY, ids=[p.split("/")[-1] for p, _ in THIRD_PARTY])
def test_third_party_urdfs(path, floating):
    robot = load_robot(example_robot_data_dir() / path, floating_base=floating)
    assert (robot.model.joints[1].shortname() == "JointModelFreeFlyer") == floating
    check_robot(robot, seed=12)


def test_names_follow_joints():
    robot = load_robot("exo4")
    regressor = gravity_regressor(symbolic_model(robot))
    expected = [f"{joint}.{suffix}" for joint in robot.joint_names for suffix in ("m", "mc_x", "mc_y", "mc_z")]
    assert list(regressor.theta_names) == expected
    masses = [robot.model.inertias[k].mass for k in range(1, robot.model.njoints)]
    assert regressor.theta[::4] == tuple(masses)


@pytest.fixture(scope="module")
def generated_exo4(tmp_path_factory):
    """exo4 with a regressor and an opspace function, generated, compiled and loaded."""
    robot = load_robot("exo4")
    scales = task_scales(robot)
    prefix = "exo4_regressor_test"

    def drafts(sym):
        return [regressor_draft(prefix, sym), opspace_draft(prefix, opspace(sym, scales=scales))]

    spec = ControllerSpec(robot=robot, controller="regressor_test", prefix=prefix,
                          functions=make_functions(robot, drafts), config={"law": "regressor_test"})
    folder = write_folder(render(spec), tmp_path_factory.mktemp("generated") / "exo4" / "regressor_test")
    return robot, folder, symosc.load(folder)


def test_generated_regressor(generated_exo4):
    robot, folder, controller = generated_exo4
    meta = json.loads((folder / "meta.json").read_text())
    entry = next(f for f in meta["functions"] if f["role"] == "regressor")
    p = 4 * robot.nv  # exo4: one body per joint
    assert len(entry["theta"]) == len(entry["theta_names"]) == p
    assert [o["name"] for o in entry["outputs"]] == ["Yg", "status"]
    assert [o["shape"] for o in entry["outputs"]][0] == [robot.nv, p]
    theta = np.array(entry["theta"])
    rng = np.random.default_rng(13)
    for _ in range(20):
        q, dq = random_state(robot.model, rng)
        out = controller.regressor(q=q, dq=dq)
        g = controller.opspace(q=q, dq=dq)["g"]
        assert out["status"] == 0
        np.testing.assert_allclose(out["Yg"] @ theta, g, rtol=0, atol=1e-9 * max(1.0, np.abs(g).max()))
        np.testing.assert_allclose(g, pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q),
                                   rtol=0, atol=1e-9 * max(1.0, np.abs(g).max()))


def test_function_meta_entries():
    """A function's meta goes after its ports; without meta the entry is unchanged."""
    x = ca.SX.sym("q", 2)
    plain = make_function("f", "opspace", [("q", x, "")], [("y", 2 * x, "")])
    extra = make_function("f", "regressor", [("q", x, "")], [("y", 2 * x, "")], meta={"theta": [1.0, 2.0]})
    from symosc.codegen.render import _function_meta

    assert list(_function_meta(plain)) == ["name", "role", "instructions", "inputs", "outputs"]
    assert list(_function_meta(extra)) == ["name", "role", "instructions", "inputs", "outputs", "theta"]
    assert _function_meta(extra)["theta"] == [1.0, 2.0]
    clash = make_function("f", "regressor", [("q", x, "")], [("y", 2 * x, "")], meta={"role": "x"})
    with pytest.raises(ValueError, match="role"):
        _function_meta(clash)
