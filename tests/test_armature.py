"""Armature (rotor inertia on diag(M)) from robot.toml and --config, for URDF robots.

Oracles: pinocchio.crba (which adds ``model.armature``), crba of the same model without
armature plus diag(armature), and the MuJoCo plant rebuilt from the model (mj_fullM).
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from symosc.errors import InputError
from symosc.robot import load_robot
from symosc.sim.plant import build_plant, mujoco_state_from_pinocchio, velocity_map
from symosc.symbolic.model import symbolic_model

UR5_ARMATURE = [0.4, 0.4, 0.3, 0.1, 0.1, 0.05]  # kg·m²
PANDA_ARMATURE = [0.1, 0.1, 0.1, 0.1, 0.05, 0.05, 0.05]


def _ur5_folder(tmp_path, armature):
    (tmp_path / "robot.toml").write_text(
        '[robot]\nname = "ur5_rotors"\nsource = "example-robot-data:ur_description/urdf/ur5_robot.urdf"\n'
        f"armature = {armature}\n\n[[tasks]]\nname = \"ee\"\nframe = \"tool0\"\n")
    return tmp_path


def _robots(tmp_path):
    config = tmp_path / "rotors.toml"
    config.write_text(f"[robot]\narmature = {PANDA_ARMATURE}\n")
    return {"robot.toml": (load_robot(_ur5_folder(tmp_path, UR5_ARMATURE)), UR5_ARMATURE),
            "--config": (load_robot("panda", config=config), PANDA_ARMATURE)}


@pytest.mark.parametrize("where", ["robot.toml", "--config"])
def test_armature_enters_symbolic_M_and_the_plant(where, tmp_path):
    robot, armature = _robots(tmp_path)[where]
    model = robot.model
    np.testing.assert_array_equal(model.armature, armature)
    rigid = pin.Model(model)
    rigid.armature = np.zeros(model.nv)
    sym = symbolic_model(robot)
    evaluate = ca.Function("M", [sym.q], [sym.M])
    plant = build_plant(model)
    plant_data = mujoco.MjData(plant)
    M_plant = np.zeros((plant.nv, plant.nv))
    data, rigid_data = model.createData(), rigid.createData()
    rng = np.random.default_rng(11)
    worst = {"crba": 0.0, "rigid + diag": 0.0, "plant": 0.0}
    for _ in range(50):
        q, v = random_state(model, rng)
        M = np.array(evaluate(q))
        M_crba = pin.crba(model, data, q)
        M_crba = np.triu(M_crba) + np.triu(M_crba, 1).T
        M_rigid = pin.crba(rigid, rigid_data, q)
        M_rigid = np.triu(M_rigid) + np.triu(M_rigid, 1).T + np.diag(armature)
        plant_data.qpos[:], plant_data.qvel[:] = mujoco_state_from_pinocchio(model, plant, q, v)
        mujoco.mj_forward(plant, plant_data)
        mujoco.mj_fullM(plant, plant_data, M_plant)
        T = velocity_map(model, plant, q)
        for key, reference in (("crba", M_crba), ("rigid + diag", M_rigid), ("plant", T.T @ M_plant @ T)):
            worst[key] = max(worst[key], np.linalg.norm(M - reference) / np.linalg.norm(reference))
    assert max(worst.values()) <= 1e-12, worst
    # without armature the same robot differs by the rotor inertia: the field is not ignored
    assert np.linalg.norm(M - (M_rigid - np.diag(armature))) >= 0.5 * np.linalg.norm(armature)


def test_zero_armature_keeps_the_symbolic_graph(tmp_path):
    """Only nonzero terms are added: built-in robots' generated code stays byte-identical."""
    plain = symbolic_model(load_robot("ur5"))
    zero = symbolic_model(load_robot(_ur5_folder(tmp_path, [0.0] * 6)))
    assert str(plain.M) == str(zero.M)


@pytest.mark.parametrize("value, message", [([0.1, 0.2], "expected 6 finite numbers"),
                                            ([0.1, -0.2, 0, 0, 0, 0], "must be non-negative"),
                                            ('"heavy"', "robot.armature")])
def test_bad_armature_is_one_line(value, message, tmp_path):
    with pytest.raises(InputError) as error:
        load_robot(_ur5_folder(tmp_path, value))
    assert "\n" not in str(error.value) and "robot.armature" in str(error.value) and message in str(error.value)
