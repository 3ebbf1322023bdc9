"""Robot loading: built-ins, metadata, locked joints, paths, floating base, errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import DATA
from symosc._paths import example_robot_data_dir
from symosc.errors import InputError
from symosc.robot import builtin_robots, load_robot

EXPECTED_DOF = {"panda": 7, "ur5": 6, "pa10": 7, "arm1": 1, "pantilt": 2, "exo4": 4, "g1_upper": 17}


def test_builtin_robots_and_dof():
    assert set(EXPECTED_DOF) <= set(builtin_robots())
    for name, dof in EXPECTED_DOF.items():
        robot = load_robot(name)
        assert robot.nv == dof and robot.nq == dof
        assert robot.q_rest.shape == (robot.nq,)
        assert robot.tasks and all(len(t.kp) == t.dim for t in robot.tasks)
        assert robot.provenance.strip(), f"{name}: robot.toml must say where its numbers come from"


def test_panda_fingers_locked_keeps_inertia_of_the_hand():
    """Locking the fingers (at 0) gives the full model's M on the arm joints."""
    robot = load_robot("panda")
    full = pin.buildModelFromUrdf(str(example_robot_data_dir() / "panda_description/urdf/panda.urdf"))
    assert robot.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    q = robot.q_rest
    M_reduced = pin.crba(robot.model, robot.model.createData(), q)
    M_full = pin.crba(full, full.createData(), np.concatenate([q, [0.0, 0.0]]))
    assert np.allclose(np.triu(M_reduced), np.triu(M_full[:7, :7]), atol=1e-14)


def test_g1_upper_is_waist_plus_two_arms():
    robot = load_robot("g1_upper")
    names = robot.joint_names
    assert names[:3] == ("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint")
    assert sum("left_" in n for n in names) == 7 and sum("right_" in n for n in names) == 7
    assert not any("hip" in n or "knee" in n or "ankle" in n for n in names)


def test_bare_urdf_gets_a_default_task_and_frame_option():
    robot = load_robot(DATA / "branchy.urdf")
    assert robot.nq == 6 and robot.nv == 5  # continuous joint: (cos, sin)
    assert robot.tasks[0].kind == "position"  # 5 DOF: no 6-D pose
    robot = load_robot(DATA / "branchy.urdf", frame="left_tool")
    assert robot.tasks[0].frame == "left_tool"


def test_floating_base_has_nq_different_from_nv():
    robot = load_robot(DATA / "branchy.urdf", frame="right_hand", floating_base=True)
    assert robot.nq == 13 and robot.nv == 11 and robot.floating_base


def test_source_hash_is_content_based():
    a, b = load_robot("panda"), load_robot("panda")
    assert a.source_sha256 == b.source_sha256 and len(a.source_sha256) == 64
    assert load_robot("ur5").source_sha256 != a.source_sha256


@pytest.mark.parametrize("toml,message", [
    ('[robot]\nsource = "missing.urdf"\n', "no such file"),
    ('[robot]\n', "missing [robot] table with field 'source'"),
    ('[robot\n', "malformed TOML"),
    ('[robot]\nsource = "r.urdf"\nq_rest = [1, 2]\n', "field robot.q_rest: expected 1 finite numbers"),
    ('[robot]\nsource = "r.urdf"\n[[tasks]]\nframe = "nope"\nkind = "position"\n', "tasks[0].frame: unknown frame 'nope'"),
    ('[robot]\nsource = "r.urdf"\n[[tasks]]\nframe = "tip"\nkind = "spin"\n', "unknown task kind 'spin'"),
    ('[robot]\nsource = "r.urdf"\n[[tasks]]\nframe = "tip"\nkind = "position"\ncomponents = [5]\n', "components"),
    ('[robot]\nsource = "r.urdf"\n[[tasks]]\nframe = "tip"\nkind = "position"\nkp = [1, 2]\n', "tasks[0].kp"),
    ('[robot]\nsource = "r.urdf"\nlocked_joints = ["nope"]\n', "no joint 'nope'"),
])
def test_bad_metadata_names_the_field(tmp_path, toml, message):
    (tmp_path / "r.urdf").write_text(_one_link())
    (tmp_path / "robot.toml").write_text(toml)
    with pytest.raises(InputError) as error:
        load_robot(tmp_path)
    assert message in str(error.value) and "\n" not in str(error.value)


def _one_link() -> str:
    return ('<robot name="r"><link name="base"/><link name="arm"><inertial><mass value="1"/>'
            '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
            '<link name="tip"/><joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            '<joint name="t" type="fixed"><parent link="arm"/><child link="tip"/>'
            '<origin xyz="0.5 0 0"/></joint></robot>')
