"""Robot loading: built-ins, metadata, locked joints, paths, floating base, inertia validation,
joint types, errors."""

from __future__ import annotations

import json
import shutil

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import symosc
from conftest import DATA, pinocchio_quantities, random_state
from symosc._paths import example_robot_data_dir, robots_dir
from symosc.benchmarking.states import talos_robot
from symosc.errors import InputError
from symosc.inertia import _pivots
from symosc.robot import builtin_robots, load_robot
from symosc.sim.plant import build_plant
from symosc.symbolic.model import symbolic_model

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


# Inertia validation: accept every description whose M(q) is positive definite, refuse
# a joint that moves no inertia (naming it) and physically invalid link data (naming it).

def _worst_against_pinocchio(robot, states: int = 5) -> float:
    """Worst relative error of the symbolic M, h, g and task-frame J against Pinocchio
    at seeded random states (conftest.random_state), asserting M is positive definite."""
    model = robot.model
    sym = symbolic_model(robot)
    frame = robot.tasks[0].frame
    f = ca.Function("f", [sym.q, sym.dq], [sym.M, sym.h, sym.g, sym.frame_jacobian(frame)])
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(states):
        q, v = random_state(model, rng)
        ref = pinocchio_quantities(model, q, v, [frame])
        assert np.linalg.eigvalsh(ref["M"])[0] > 1e-9 * np.linalg.eigvalsh(ref["M"])[-1]
        for got, want in zip(f(q, v), (ref["M"], ref["h"], ref["g"], ref["J"][0])):
            got = np.asarray(got).reshape(np.shape(want))
            scale = np.linalg.norm(want) or np.linalg.norm(ref["M"])  # g = 0 about vertical axes
            worst = max(worst, np.linalg.norm(got - want) / scale)
    return worst


def _pinocchio_M(model, q):
    M = pin.crba(model, model.createData(), q)
    return np.triu(M) + np.triu(M, 1).T


def test_zero_and_semidefinite_inertia_that_keeps_M_definite_is_accepted():
    """Dummy base, fused optical frame, massless foot, rod, gimbal: matches Pinocchio."""
    robot = load_robot(DATA / "sensor_arm.urdf", frame="tool")
    assert robot.nv == 5
    assert _worst_against_pinocchio(robot) < 1e-13


def test_an_indefinite_link_welded_to_the_world_is_ignored_only_on_a_fixed_base(tmp_path):
    """The antenna (indefinite, like Tiago's) never moves on a fixed base; on a free
    flyer it moves with the base and is refused by name. Without it, the free flyer is
    refused too, rightly: the dummy base is a point mass on the shoulder axis, so base
    and shoulder turning against each other move no inertia (Pinocchio's M is singular)."""
    load_robot(DATA / "sensor_arm.urdf")
    with pytest.raises(InputError) as error:
        load_robot(DATA / "sensor_arm.urdf", floating_base=True)
    assert "link 'antenna': inertia tensor is not positive semi-definite" in str(error.value)
    text = (DATA / "sensor_arm.urdf").read_text()
    (tmp_path / "no_antenna.urdf").write_text("\n".join(line for line in text.splitlines() if 'name="antenna' not in line))
    with pytest.raises(InputError) as error:
        load_robot(tmp_path / "no_antenna.urdf", floating_base=True)
    assert "joint 'root_joint' (free-flyer) moves no inertia: the joints after it reproduce its motion" in str(error.value)
    model = pin.buildModelFromUrdf(str(tmp_path / "no_antenna.urdf"), pin.JointModelFreeFlyer())
    M = _pinocchio_M(model, random_state(model, np.random.default_rng(5))[0])
    assert np.linalg.eigvalsh(M)[0] <= 1e-15 * np.linalg.eigvalsh(M)[-1]


def _two_joint_urdf(second_link: str, second_origin: str = 'xyz="0.3 0 0"', second_axis: str = "0 0 1") -> str:
    return ('<robot name="r"><link name="base"/>'
            '<link name="first"><inertial><origin xyz="0.15 0 0"/><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
            f'{second_link}<link name="tip"/>'
            '<joint name="j1" type="revolute"><parent link="base"/><child link="first"/><axis xyz="0 0 1"/>'
            '<limit lower="-2" upper="2" effort="1" velocity="1"/></joint>'
            f'<joint name="j2" type="revolute"><parent link="first"/><child link="second"/><origin {second_origin}/>'
            f'<axis xyz="{second_axis}"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>'
            '<joint name="t" type="fixed"><parent link="second"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>'
            '</robot>')


SINGULAR = {
    # a massless, inertia-less subtree behind a revolute joint
    "massless subtree": (_two_joint_urdf('<link name="second"/>'), "j2", "massless or have their mass on its axis"),
    # a point mass on the joint's own axis: no inertia about it
    "mass on the axis": (_two_joint_urdf('<link name="second"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>'
                                         '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'),
                         "j2", "massless or have their mass on its axis"),
    # a rod along the joint axis (rank-2 inertia, zero about the rod)
    "rod on its axis": (_two_joint_urdf('<link name="second"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>'
                                        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0"/></inertial></link>'),
                        "j2", "massless or have their mass on its axis"),
}


@pytest.mark.parametrize("case", sorted(SINGULAR))
def test_a_joint_that_moves_no_inertia_is_refused_by_name(tmp_path, case):
    text, joint, why = SINGULAR[case]
    (tmp_path / "r.urdf").write_text(text)
    with pytest.raises(InputError) as error:
        load_robot(tmp_path / "r.urdf")
    message = str(error.value)
    assert f"joint '{joint}' (revolute) moves no inertia" in message and why in message
    assert "\n" not in message and str(tmp_path / "r.urdf") in message
    model = pin.buildModelFromUrdf(str(tmp_path / "r.urdf"))  # Pinocchio: M is singular
    rng = np.random.default_rng(3)
    for _ in range(3):
        M = _pinocchio_M(model, random_state(model, rng)[0])
        assert np.linalg.eigvalsh(M)[0] <= 1e-15 * np.linalg.eigvalsh(M)[-1]


def test_coincident_joints_through_a_massless_link_are_refused_by_name(tmp_path):
    """j0 and j1 turn about the same axis, the link between them is massless: every
    composite inertia is positive, but j0's motion is j1's, so M is singular."""
    text = _two_joint_urdf('<link name="second"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>'
                           '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>')
    text = text.replace('<link name="first"><inertial><origin xyz="0.15 0 0"/><mass value="1"/>'
                        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>',
                        '<link name="first"/>').replace('<origin xyz="0.3 0 0"/>', '<origin xyz="0 0 0.2"/>')
    (tmp_path / "r.urdf").write_text(text)
    with pytest.raises(InputError) as error:
        load_robot(tmp_path / "r.urdf")
    assert "joint 'j1' (revolute) moves no inertia: the joints after it reproduce its motion" in str(error.value)
    model = pin.buildModelFromUrdf(str(tmp_path / "r.urdf"))
    M = _pinocchio_M(model, np.array([0.3, -0.4]))
    assert np.all(np.diag(M) > 0.01) and np.linalg.eigvalsh(M)[0] <= 1e-15 * np.linalg.eigvalsh(M)[-1]


def test_a_massive_second_link_off_the_axis_is_accepted(tmp_path):
    """The same two-joint arm with the second link's mass off its axis: M is definite."""
    (tmp_path / "r.urdf").write_text(_two_joint_urdf('<link name="second"><inertial><origin xyz="0.1 0 0"/>'
                                                     '<mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
                                                     '</inertial></link>'))
    robot = load_robot(tmp_path / "r.urdf", frame="tip")
    assert _worst_against_pinocchio(robot) < 1e-13


@pytest.mark.parametrize("inertial,message", [
    ('<mass value="1"/><inertia ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
     "link 'arm': inertia tensor is not positive semi-definite (principal moment -0.4 kg·m²)"),
    ('<mass value="1"/><inertia ixx="-0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
     "link 'arm': inertia tensor is not positive semi-definite (principal moment -0.1 kg·m²)"),
    ('<mass value="-1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
     "link 'arm': mass must be non-negative (got -1 kg)"),
    ('<mass value="nan"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
     "link 'arm': <inertial> has a non-finite value"),
    ('<mass value="1"/><inertia ixx="inf" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
     "link 'arm': <inertial> has a non-finite value"),
    ('<origin xyz="0 nan 0"/><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
     "link 'arm': <inertial> has a non-finite value"),
    ('<mass value="heavy"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>',
     "link 'arm': <inertial> has a non-numeric value"),
])
def test_physically_invalid_link_data_is_refused_by_name(tmp_path, inertial, message):
    text = _one_link().replace('<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" '
                               'izz="0.1"/></inertial>', f"<inertial>{inertial}</inertial>")
    (tmp_path / "r.urdf").write_text(text)
    with pytest.raises(InputError) as error:
        load_robot(tmp_path / "r.urdf")
    assert message in str(error.value) and "\n" not in str(error.value)


def test_rounding_noise_around_zero_inertia_is_accepted(tmp_path):
    """iCub ships tensors like ixx = iyy = -5.4e-20 kg·m²: rounding of zero, not physics."""
    text = _one_link().replace('<link name="tip"/>', '<link name="tip"><inertial><mass value="0.5"/>'
                               '<inertia ixx="-5.4e-20" ixy="0" ixz="0" iyy="-5.4e-20" iyz="0" izz="0"/></inertial></link>')
    (tmp_path / "r.urdf").write_text(text)
    robot = load_robot(tmp_path / "r.urdf", frame="tip")
    assert _worst_against_pinocchio(robot) < 1e-13


def test_a_description_without_moving_joints_is_refused(tmp_path):
    (tmp_path / "r.urdf").write_text('<robot name="r"><link name="base"><inertial><mass value="1"/>'
                                     '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>')
    with pytest.raises(InputError, match="the model has no moving joint"):
        load_robot(tmp_path / "r.urdf")


@pytest.mark.parametrize("name", ["sensor_arm", "branchy", "talos"])
def test_articulated_pivots_factor_the_mass_matrix(name):
    """The pivots D_j the criterion tests factor M: Σ log det D_j = log det M (Pinocchio)."""
    robot = talos_robot() if name == "talos" else load_robot(DATA / f"{name}.urdf")
    model = robot.model
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = random_state(model, rng)[0]
        logdet = sum(np.linalg.slogdet(D)[1] for D, _, _ in _pivots(model, q).values())
        assert logdet == pytest.approx(np.linalg.slogdet(_pinocchio_M(model, q))[1], abs=1e-10)


def test_every_urdf_joint_type_matches_pinocchio():
    """planar, floating below the root, continuous, prismatic, unaligned revolute."""
    robot = load_robot(DATA / "joint_types.urdf", frame="tip")
    kinds = {robot.model.joints[j].shortname() for j in range(1, robot.model.njoints)}
    assert {"JointModelPlanar", "JointModelFreeFlyer", "JointModelRUBZ", "JointModelPrismaticUnaligned",
            "JointModelRevoluteUnaligned"} <= kinds
    assert _worst_against_pinocchio(robot) < 1e-13
    with pytest.raises(InputError, match="joint 'plane': a Planar joint cannot be simulated"):
        build_plant(robot.model)  # MuJoCo has no planar joint: one line, not a traceback


def test_default_task_is_the_last_moving_frame_and_its_independent_rows(tmp_path):
    """A welded last frame (a1's imu_link, Tiago's rgbd_laser_link) is skipped; a planar
    pendulum in the y-z plane keeps the y and z rows (x never moves)."""
    welded = _one_link().replace("</robot>", '<link name="imu"/><joint name="i" type="fixed"><parent link="base"/>'
                                             '<child link="imu"/></joint></robot>')
    pendulum = ('<robot name="p"><link name="base"/>'
                + "".join(f'<link name="l{k}"><inertial><origin xyz="0 0 -0.2"/><mass value="1"/><inertia ixx="0.01" '
                          f'ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>' for k in (1, 2))
                + '<link name="end"/>'
                + "".join(f'<joint name="j{k}" type="revolute"><parent link="{p}"/><child link="l{k}"/>'
                          f'<origin xyz="0 0 {o}"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/>'
                          '</joint>' for k, p, o in ((1, "base", 0), (2, "l1", -0.4)))
                + '<joint name="e" type="fixed"><parent link="l2"/><child link="end"/><origin xyz="0 0 -0.4"/></joint>'
                + '</robot>')
    for name, text, frame, rows in (("welded", welded, "tip", (0,)), ("pendulum", pendulum, "end", (1, 2))):
        (tmp_path / f"{name}.urdf").write_text(text)
        robot = load_robot(tmp_path / f"{name}.urdf")
        assert (robot.tasks[0].frame, robot.tasks[0].rows) == (frame, rows)
        model = robot.model  # Pinocchio: the kept rows are independent at random states
        rng = np.random.default_rng(2)
        for _ in range(3):
            q = random_state(model, rng)[0]
            J = pin.computeFrameJacobian(model, model.createData(), q, model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
            assert np.linalg.matrix_rank(np.reshape(J, (6, model.nv))[list(rows)]) == len(rows)


# Found by fuzzing the loaders (tests/fuzz): each was a traceback, a silently wrong model
# or an error of several lines before.

def test_urdf_parser_errors_are_one_line_with_urdfdoms_cause_and_nothing_on_stderr(tmp_path, capfd):
    """urdfdom printed "Error: ..." and "at line ... model.cpp" lines on the process's
    stderr, and the InputError said only "does not contain a valid URDF model"."""
    (tmp_path / "r.urdf").write_text(_one_link().replace('type="revolute"', 'type="spherical"'))
    with pytest.raises(InputError) as error:
        load_robot(tmp_path / "r.urdf")
    assert str(error.value) == f"{tmp_path / 'r.urdf'}: cannot be parsed: Joint [j] has no known type [spherical]"
    assert capfd.readouterr().err == ""


def test_an_inertial_without_inertia_that_urdfdom_refuses_is_refused(tmp_path):
    """urdfdom logs an error; Pinocchio went on and built the link as a point mass."""
    (tmp_path / "r.urdf").write_text(_one_link().replace(
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>', "", 1).replace(
        '<link name="tip"/>', '<link name="tip"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" '
                              'iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'))
    with pytest.raises(InputError, match="r.urdf: cannot be parsed: Inertial element must have inertia element"):
        load_robot(tmp_path / "r.urdf")


def test_a_line_break_in_a_name_gives_one_line(tmp_path):
    massless = _one_link().replace('name="j"', 'name="j&#10;k"').replace('<mass value="1"/>', '<mass value="0"/>')
    (tmp_path / "r.urdf").write_text(massless.replace('"0.1"', '"0"'))
    with pytest.raises(InputError) as error:
        load_robot(tmp_path / "r.urdf")
    assert "joint 'j\\nk' (revolute) moves no inertia" in str(error.value) and len(str(error.value).splitlines()) == 1


@pytest.mark.parametrize("suffix, text", [
    (".urdf", _one_link().replace('"arm"', '"arm\xe9"')),
    (".xml", '<mujoco><worldbody><body name="b\xe9"><joint/><geom size="0.1"/></body></worldbody></mujoco>')])
def test_a_description_that_is_not_utf8_is_refused(tmp_path, suffix, text):
    """A latin-1 file (its XML declaration says so): the parsers read UTF-8, and reading
    the names of the model raised UnicodeDecodeError."""
    path = tmp_path / f"r{suffix}"
    path.write_bytes(('<?xml version="1.0" encoding="latin-1"?>' + text).encode("latin-1"))
    with pytest.raises(InputError, match=r"r\.(urdf|xml): not UTF-8 text \(byte \d+\)"):
        load_robot(path)


def test_inverted_joint_limits_are_refused(tmp_path):
    (tmp_path / "r.urdf").write_text(_one_link().replace('lower="-1" upper="1"', 'lower="1" upper="-1"'))
    with pytest.raises(InputError, match=r"joint 'j': position limits \[1.0\] .. \[-1.0\] are not a range"):
        load_robot(tmp_path / "r.urdf")


def test_a_joint_named_like_a_link(tmp_path):
    """Pinocchio's getFrameId("arm") raised "Several frames match the filter" (the task
    frame lookup of the default task, opspace): the joint's frame is now arm_joint."""
    (tmp_path / "r.urdf").write_text(_one_link().replace('name="j"', 'name="arm"').replace('name="t"', 'name="tip"'))
    robot = load_robot(tmp_path / "r.urdf", frame="arm")
    model = robot.model
    assert {"arm", "arm_joint", "tip", "tip_joint"} <= {f.name for f in model.frames}
    assert model.frames[model.getFrameId("arm")].type == pin.FrameType.BODY and robot.tasks[0].frame == "arm"
    assert robot.joint_names == ("arm",) and _worst_against_pinocchio(robot) < 1e-13


def test_a_locked_continuous_joint_is_locked_at_its_angle(tmp_path):
    """locked_values wrote the angle into cos θ of a continuous joint's q = (cos θ, sin θ)
    with sin θ = 0, so the joint was locked at θ = 0 whatever the value."""
    shutil.copy(DATA / "branchy.urdf", tmp_path / "branchy.urdf")
    (tmp_path / "robot.toml").write_text('[robot]\nsource = "branchy.urdf"\nlocked_joints = ["yaw"]\n'
                                         'locked_values = { yaw = 0.5 }\n')
    robot = load_robot(tmp_path)
    full = pin.buildModelFromUrdf(str(DATA / "branchy.urdf"))
    q_full = np.r_[np.cos(0.5), np.sin(0.5), robot.q_rest]  # yaw is the first joint
    hands = []
    for model, q in ((robot.model, robot.q_rest), (full, q_full)):
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        hands.append(data.oMf[model.getFrameId("right_hand")].homogeneous)
    np.testing.assert_allclose(hands[0], hands[1], atol=1e-15)


@pytest.mark.parametrize("robot_fields, tables, message", [
    ('source = 5', "", "field robot.source: expected a string, got 5"),  # AttributeError
    ('control_dt = "abc"', "", "field robot.control_dt: expected a number, got 'abc'"),  # ValueError
    ('control_dt = [0.001]', "", "field robot.control_dt: expected a number"),  # TypeError
    ('control_dt = "0.001"', "", "field robot.control_dt: expected a number"),  # accepted as 1 ms
    ('q_rest = [[0.5]]', "", "field robot.q_rest: expected a number or a list of numbers"),  # TypeError
    ('q_rest = true', "", "field robot.q_rest: expected a number or a list of numbers, got True"),  # q = 1
    ('q_rest = ["0.5"]', "", "field robot.q_rest: expected a number or a list of numbers"),  # q = 0.5
    ('floating_base = "no"', "", "field robot.floating_base: expected true or false"),  # a free base
    ('locked_joints = [5]', "", "field robot.locked_joints: expected a list of names"),  # ArgumentError
    ('locked_joints = ["j", "j"]', "", "field robot.locked_joints: 'j' is listed twice"),  # ValueError
    ('locked_joints = ["t"]\nlocked_values = { t = "x" }', "", "field robot.locked_values: expected a table of numbers"),
    ('locked_joints = ["t"]\nlocked_values = { j = 0.1 }', "", "field robot.locked_values.j: 0.1 is not the finite"),
    ('name = "../../elsewhere"', "", "field robot.name: '../../elsewhere' is not a folder name"),  # written there
    ('name = ""', "", "field robot.name: '' is not a folder name"),
    ('effort_limits = [-1]', "", "field robot.effort_limits: must be positive, got [-1]"),
    ('q_rest = [' + ", ".join(["0.0"] * 100000) + ']', "", "expected 1 finite numbers, got [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, ...]"),
    ('bogus = 1', "", "unknown field robot.bogus"),
    ("", '[[tasks]]\nframe = "tip"\nkind = [1]\n', "field tasks[0].kind: expected a string, got [1]"),  # TypeError
    ("", '[[tasks]]\nframe = 5\nkind = "position"\n', "field tasks[0].frame: expected a string, got 5"),
    ("", '[[tasks]]\nframe = "tip"\nkind = "position"\ncomponents = [1.0]\n', "tasks[0].components: expected a list of integers"),
    ("", '[[tasks]]\nframe = "tip"\nkind = "position"\ncomponents = [true]\n', "tasks[0].components: expected a list of integers"),
    ("", '[[tasks]]\nkind = "joints"\njoints = ["j", "j"]\n', "field tasks[0].joints: expected distinct joint names"),
    ("", '[[tasks]]\nframe = "tip"\nkind = "position"\nkp = -1\n', "field tasks[0].kp: must be non-negative"),  # named kd
    ("", '[[tasks]]\nframe = "tip"\nkind = "position"\nkpp = [1, 1, 1]\n', "unknown field tasks[0].kpp"),  # ignored
    ("", '[[tasks]]\nkind = "joints"\njoints = ["j"]\nframe = "tip"\n', "unknown field tasks[0].frame"),
    ("", '[tasks]\nframe = "tip"\n', "field tasks: expected [[tasks]] tables"),  # AttributeError
    ("", 'POSTURE', "[posture] must be a table, got 5"),  # AttributeError
    ("", '[posture]\nkp = -5.0\n', "field posture.kp: must be non-negative, got -5.0"),
    ("", '[postur]\nkp = 5.0\n', "unknown table(s) ['postur']"),
])
def test_metadata_of_a_wrong_type_or_value_names_the_field(tmp_path, robot_fields, tables, message):
    (tmp_path / "r.urdf").write_text(_one_link())
    top, tables = ("posture = 5\n", "") if tables == "POSTURE" else ("", tables)  # a key before [robot]
    source = "" if robot_fields.startswith("source") else 'source = "r.urdf"\n'
    (tmp_path / "robot.toml").write_text(f"{top}[robot]\n{source}{robot_fields}\n{tables}")
    with pytest.raises(InputError) as error:
        load_robot(tmp_path)
    assert message in str(error.value) and len(str(error.value).splitlines()) == 1 and len(str(error.value)) < 300


def test_a_one_element_list_is_not_broadcast(tmp_path):
    """Only a number broadcasts (posture kp = 10.0): q_rest = [0.5] of a 5-DOF robot was."""
    shutil.copy(DATA / "branchy.urdf", tmp_path / "branchy.urdf")
    (tmp_path / "robot.toml").write_text('[robot]\nsource = "branchy.urdf"\neffort_limits = [5.0]\n')
    with pytest.raises(InputError, match=r"field robot.effort_limits: expected 5 finite numbers, got \[5.0\]"):
        load_robot(tmp_path)
    (tmp_path / "robot.toml").write_text('[robot]\nsource = "branchy.urdf"\neffort_limits = 5.0\n')
    np.testing.assert_array_equal(load_robot(tmp_path).effort_limits, np.full(5, 5.0))


def test_a_description_with_too_many_joints_is_refused_before_pinocchio_allocates(tmp_path):
    """Pinocchio's Data takes ~64 njoints nv² bytes: a 1000-link chain took 24 GB (the
    process was killed), 300 links 1.9 GB and 8 s."""
    inertial = '<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
    links = "".join(f'<link name="l{i}">{inertial}</link>' for i in range(1002))
    joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/><axis xyz="0 0 1"/>'
                     '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>' for i in range(1001))
    (tmp_path / "chain.urdf").write_text(f'<robot name="chain">{links}{joints}</robot>')
    with pytest.raises(InputError, match="chain.urdf: 1001 joints, 1001 degrees of freedom: symosc loads at most 200"):
        load_robot(tmp_path / "chain.urdf")


@pytest.mark.parametrize("name, prefix", [("名前", "osc"), ("two__underscores", "two_underscores_osc"),
                                          ("_leading", "leading_osc")])
def test_any_robot_name_gives_a_valid_function_prefix(tmp_path, name, prefix):
    """CasADi refused the function name '___osc_tau' (RuntimeError at generate) that a
    robot called 名前 got: a C identifier made of one letter, then letters, digits and
    single underscores, is what it accepts (found fuzzing symosc generate)."""
    shutil.copy(robots_dir() / "arm1/arm1.urdf", tmp_path / "arm1.urdf")
    (tmp_path / "robot.toml").write_text(f'[robot]\nname = "{name}"\nsource = "arm1.urdf"\n')
    folder = symosc.generate(load_robot(tmp_path), "osc", out=tmp_path / "out", build=False)
    assert folder == tmp_path / "out" / name / "osc"
    assert {f["name"] for f in json.loads((folder / "meta.json").read_text())["functions"]} >= {f"{prefix}_tau"}


def test_a_robot_element_without_name_is_read_with_the_file_stem(tmp_path):
    """urdfdom refuses a <robot> without name; symosc reads it as named by the file (ur3.urdf
    of example-robot-data has no name, and no link either: it still gets the true cause)."""
    text = (DATA / "branchy.urdf").read_text()
    start = text.index("<robot")
    end = text.index(">", start)
    unnamed = tmp_path / "nameless_arm.urdf"
    unnamed.write_text(text[:start] + "<robot" + text[end:])
    robot = load_robot(unnamed)
    reference = load_robot(DATA / "branchy.urdf")
    assert robot.name == "nameless_arm" and robot.nv == reference.nv
    q = reference.q_rest
    M = pin.crba(robot.model, robot.model.createData(), q)
    assert np.array_equal(M, pin.crba(reference.model, reference.model.createData(), q))
    empty = tmp_path / "empty.urdf"
    empty.write_text('<robot xmlns:xacro="http://wiki.ros.org/xacro">\n</robot>\n')
    with pytest.raises(InputError, match="No link elements found"):
        load_robot(empty)
