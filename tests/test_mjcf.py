"""MJCF files are MuJoCo's model: symosc.mjcf against MuJoCo's compiled model.

Third-party files nobody here wrote (gymnasium's MuJoCo assets, dm_control suite files in
tests/data/third_party) and symosc's own feature files (tests/data/mjcf): M, h, g, frame
Jacobians and frame poses of the symbolic model and of Pinocchio on the built model agree
with MuJoCo (mj_fullM, qfrc_bias, mj_jacBody/mj_jacSite, xpos/xmat) at 50 random states.
Before symosc.mjcf (Pinocchio's MJCF parser) pusher's M was 88 % off, reacher's 99.9 %,
acrobot's masses 8× too heavy, finger's gravity on where the file disables it, and a
body sharing a joint's name crashed the frame lookup.
"""

from __future__ import annotations

import importlib.util
import os
import json
import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from conftest import DATA, random_state
from mjcf_oracle import QUANTITIES, mujoco_errors, mujoco_state
from symosc.errors import InputError
from symosc.mjcf import compile_mjcf, mujoco_frames
from symosc.robot import load_robot
from symosc.sim.plant import build_plant, velocity_map

TOLERANCE = 1e-10  # relative (Frobenius), the acceptance bound of issue 10
STATES = 50
GYM = Path(importlib.util.find_spec("gymnasium").submodule_search_locations[0]) / "envs" / "mujoco" / "assets"
DM = DATA / "third_party" / "dm_control"
OWN = DATA / "mjcf"
FILES = {
    # armature, inertiafromgeom with a default-class density, gravity 0, slide-jointed objects
    "gym/pusher": GYM / "pusher.xml",
    "gym/reacher": GYM / "reacher.xml",  # armature 1, slide-jointed target
    "gym/inverted_double_pendulum": GYM / "inverted_double_pendulum.xml",  # gravity with an x part
    "gym/half_cheetah": GYM / "half_cheetah.xml",  # three joints in the root body, armature
    "gym/humanoid": GYM / "humanoid.xml",  # free joint, several joints per body, armature
    "dm/acrobot": DM / "acrobot.xml",  # masses from geom mass in a default class, <include>
    "dm/reacher": DM / "reacher.xml",
    "dm/finger": DM / "finger.xml",  # ref = -90°, gravity disabled by flag, a second tree
    "dm/manipulator": DM / "manipulator.xml",  # joints named like bodies, props with 3 joints
    "own/features_arm": OWN / "features_arm.xml",
    "own/floating": OWN / "floating.xml",  # free base, ball joint, free object
}


@pytest.mark.parametrize("name", sorted(FILES))
def test_mjcf_matches_mujoco(name):
    robot = load_robot(FILES[name])
    errors = mujoco_errors(robot, states=STATES, seed=7)
    print(f"\n{name}: nq={robot.nq} nv={robot.nv} " + " ".join(
        f"{source}:{key}={errors[source][key]:.1e}" for source in errors for key in QUANTITIES))
    for source in errors:
        for key in QUANTITIES:
            assert errors[source][key] <= TOLERANCE, (source, key, errors[source][key])


def test_the_robot_is_the_largest_articulated_tree():
    """Free objects and slide-jointed targets are dropped; the default frame is the robot's."""
    pusher = load_robot(GYM / "pusher.xml")
    assert pusher.joint_names == tuple(f"r_{j}_joint" for j in (
        "shoulder_pan", "shoulder_lift", "upper_arm_roll", "elbow_flex", "forearm_roll", "wrist_flex", "wrist_roll"))
    assert pusher.tasks[0].frame == "tips_arm"
    arm = load_robot(OWN / "features_arm.xml")
    assert arm.joint_names == ("shoulder", "elbow_pitch", "elbow_roll", "elbow_slide", "wrist")
    assert arm.tasks[0].frame == "tool" and not arm.floating_base
    assert not arm.model.existFrame("ball") and not arm.model.existFrame("target")
    floating = load_robot(OWN / "floating.xml")  # the free box has more dofs than nothing else
    assert floating.joint_names == ("root", "neck", "arm", "hand") and floating.floating_base
    assert (floating.nq, floating.nv) == (13, 11) and floating.tasks[0].frame == "palm"


def test_task_frames_choose_the_trees(tmp_path):
    target = load_robot(OWN / "features_arm.xml", frame="target_site")  # the site named like its body
    assert target.joint_names == ("target_x",)
    assert target.model.frames[target.model.getFrameId("target_site")].type == pin.FrameType.OP_FRAME
    config = tmp_path / "two_trees.toml"
    config.write_text('[[tasks]]\nname = "tool"\nframe = "tool"\n\n'
                      '[[tasks]]\nname = "ball"\nframe = "ball_marker"\nkind = "position"\n')
    both = load_robot(OWN / "features_arm.xml", config=config)
    assert both.joint_names == ("shoulder", "elbow_pitch", "elbow_roll", "elbow_slide", "wrist", "ball_free")
    errors = mujoco_errors(both, states=STATES, seed=3)
    assert max(max(e.values()) for e in errors.values()) <= TOLERANCE, errors


def test_locked_joints_of_a_robot_folder(tmp_path):
    """robot.toml locked_joints on an MJCF: welded at their qpos; MuJoCo's M restricted."""
    for name in ("features_arm.xml", "features_defaults.xml", "features_wrist.xml"):
        shutil.copy(OWN / name, tmp_path / name)
    (tmp_path / "robot.toml").write_text(
        '[robot]\nsource = "features_arm.xml"\nlocked_joints = ["elbow_roll", "elbow_slide", "ball_free"]\n'
        'locked_values = { elbow_roll = 0.3 }\n\n[[tasks]]\nname = "tool"\nframe = "tool"\n')
    robot = load_robot(tmp_path)
    assert robot.joint_names == ("shoulder", "elbow_pitch", "wrist") and robot.locked_joints[0] == "elbow_roll"
    errors = mujoco_errors(robot, states=STATES, seed=5, locked={"elbow_roll": 0.3, "elbow_slide": 0.0})
    assert max(max(e.values()) for e in errors.values()) <= TOLERANCE, errors
    (tmp_path / "robot.toml").write_text('[robot]\nsource = "features_arm.xml"\nlocked_joints = ["nosuch"]\n')
    with pytest.raises(InputError, match="cannot lock joint 'nosuch'"):
        load_robot(tmp_path)
    (tmp_path / "robot.toml").write_text('[robot]\nsource = "features_arm.xml"\nlocked_joints = ["wrist"]\n'
                                         'locked_values = { wrist = "up" }\n')
    with pytest.raises(InputError, match=r"field robot.locked_values: expected a table of numbers, got \{'wrist'"):
        load_robot(tmp_path)


def test_body_and_joint_of_one_name():
    """manipulator.xml names joints like their bodies: the frame is the body (MuJoCo's)."""
    robot = load_robot(DM / "manipulator.xml", frame="thumbtip")
    model = robot.model
    frame = model.frames[model.getFrameId("thumbtip")]
    assert frame.type == pin.FrameType.BODY and model.existJointName("thumbtip")
    mj = compile_mjcf(DM / "manipulator.xml")
    assert mujoco_frames(mj)["thumbtip"] == (mujoco.mjtObj.mjOBJ_BODY, mj.body("thumbtip").id)
    errors = mujoco_errors(robot, states=STATES, seed=1, frames=["thumbtip", "pinch", "pinch site"])
    assert max(max(e.values()) for e in errors.values()) <= TOLERANCE, errors


@pytest.mark.parametrize("path", [OWN / "features_arm.xml", DM / "finger.xml"])
def test_q_equals_qpos_with_ref_offsets(path):
    """At MuJoCo's qpos0 (the joints' ref) every frame is where MuJoCo puts it."""
    robot = load_robot(path)
    mj = compile_mjcf(path)
    data = mujoco.MjData(mj)
    mujoco.mj_forward(mj, data)  # data.qpos = qpos0
    q = np.array([mj.qpos0[mj.jnt_qposadr[mj.joint(name).id]] for name in robot.joint_names])
    assert np.any(q != 0.0)
    pdata = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pdata, q)
    for name, (kind, index) in mujoco_frames(mj).items():
        if robot.model.existFrame(name):
            site = kind == mujoco.mjtObj.mjOBJ_SITE
            position = (data.site_xpos if site else data.xpos)[index]
            rotation = (data.site_xmat if site else data.xmat)[index].reshape(3, 3)
            placement = pdata.oMf[robot.model.getFrameId(name)]
            assert np.abs(placement.translation - position).max() < 1e-14, name
            assert np.abs(placement.rotation - rotation).max() < 1e-14, name


def test_armature_gravity_and_effort_limits_come_from_the_compiled_model():
    arm = load_robot(OWN / "features_arm.xml")
    np.testing.assert_array_equal(arm.model.armature, [0.05, 0.02, 0.02, 0.02, 0.01])  # default class
    np.testing.assert_array_equal(arm.model.gravity.linear, [0.6, -1.2, -7.5])
    # motors: gear·|ctrlrange|, gear·|forcerange|, the joint's actuatorfrcrange; asymmetric: unknown
    np.testing.assert_array_equal(arm.effort_limits, [50.0, 10.0, 3.0, np.inf, np.inf])
    finger = load_robot(DM / "finger.xml")  # <flag gravity="disable"/>
    assert compile_mjcf(DM / "finger.xml").opt.gravity[2] == -9.81  # but MuJoCo applies none
    np.testing.assert_array_equal(finger.model.gravity.linear, [0.0, 0.0, 0.0])
    acrobot = load_robot(DM / "acrobot.xml")  # only the elbow has a motor (gear 2, ctrl ±1)
    np.testing.assert_array_equal(acrobot.effort_limits, [np.inf, 2.0])


def test_included_files_are_part_of_the_model_and_its_hash(tmp_path):
    for name in ("features_arm.xml", "features_defaults.xml", "features_wrist.xml"):
        shutil.copy(OWN / name, tmp_path / name)
    before = load_robot(tmp_path / "features_arm.xml")
    assert before.model.existFrame("tool")  # defined in the included wrist file
    defaults = tmp_path / "features_defaults.xml"
    defaults.write_text(defaults.read_text().replace('density="1200"', 'density="1500"'))
    after = load_robot(tmp_path / "features_arm.xml")
    assert after.source_sha256 != before.source_sha256
    assert after.model.inertias[1].mass == pytest.approx(before.model.inertias[1].mass * 1500 / 1200, rel=1e-12)


def test_free_joint_armature_is_refused(tmp_path):
    path = tmp_path / "free_armature.xml"
    path.write_text('<mujoco><worldbody><body name="b"><joint name="base" type="free" armature="0.1"/>'
                    '<geom size="0.1"/><body name="c" pos="0 0 0.2"><joint name="j" axis="0 1 0"/>'
                    '<geom size="0.05"/></body></body></worldbody></mujoco>')
    with pytest.raises(InputError) as error:
        load_robot(path)
    message = str(error.value)
    assert "\n" not in message and "free_armature.xml" in message and "joint 'base'" in message


def test_mujoco_errors_and_warnings(tmp_path, monkeypatch):
    refused = tmp_path / "refused.xml"
    refused.write_text('<mujoco><worldbody><body><joint type="hinge"/></body></worldbody></mujoco>')
    with pytest.raises(InputError) as error:
        load_robot(refused)
    assert "\n" not in str(error.value) and "refused.xml: MuJoCo refuses the model: mass and inertia" in str(error.value)
    monkeypatch.chdir(tmp_path)  # MuJoCo's own warning handler writes MUJOCO_LOG.TXT here
    warned = tmp_path / "warned.xml"
    warned.write_text('<mujoco><compiler settotalmass="3"/><worldbody><body><joint axis="0 1 0"/>'
                      '<geom size="0.1" fromto="0 0 0 0.3 0 0" type="capsule"/></body></worldbody></mujoco>')
    with pytest.warns(UserWarning, match="settotalmass"):
        robot = load_robot(warned)
    assert robot.model.inertias[1].mass == pytest.approx(3.0, rel=1e-12)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "symosc.cli", *map(str, args)], capture_output=True, text=True)


@pytest.mark.parametrize("path, frame", [(OWN / "features_arm.xml", "tool"), (DM / "manipulator.xml", "thumbtip"),
                                         (GYM / "pusher.xml", "tips_arm")])
def test_cli_generates_from_mjcf(path, frame, tmp_path):
    result = _cli("generate", path, "--frame", frame, "--no-build", "--out", tmp_path)
    assert result.returncode == 0, result.stderr
    meta = json.loads((tmp_path / path.stem / "osc" / "meta.json").read_text())
    robot = load_robot(path, frame=frame)
    assert meta["robot"]["joint_names"] == list(robot.joint_names) and meta["robot"]["task_frames"] == [frame]


@pytest.mark.parametrize("case", ["unknown frame", "malformed XML", "refused by MuJoCo", "missing include"])
def test_cli_bad_mjcf_exits_2_with_one_line(case, tmp_path):
    files = {"malformed XML": "<mujoco><worldbody><body></worldbody></mujoco>",
             "refused by MuJoCo": '<mujoco><worldbody><body><joint type="hinge"/></body></worldbody></mujoco>',
             "missing include": '<mujoco><include file="nowhere.xml"/><worldbody/></mujoco>'}
    path = OWN / "features_arm.xml"
    if case in files:
        path = tmp_path / "bad.xml"
        path.write_text(files[case])
    expected = {"unknown frame": "unknown frame 'nosuchframe'", "malformed XML": "bad.xml: malformed XML",
                "refused by MuJoCo": "bad.xml: MuJoCo refuses the model", "missing include": "nowhere.xml"}[case]
    out = tmp_path / "out"
    result = _cli("generate", path, "--frame", "nosuchframe", "--no-build", "--out", out)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and expected in lines[0], result.stderr
    assert not out.exists()


@pytest.mark.parametrize("path", [GYM / "pusher.xml", OWN / "features_arm.xml", OWN / "floating.xml"])
def test_rebuilt_plant_is_the_files_dynamics(path):
    """The plant rebuilt from the model (armature, gravity included) has the file's M and bias."""
    robot = load_robot(path)
    model, original = robot.model, compile_mjcf(path)
    plant = build_plant(model)
    np.testing.assert_array_equal(plant.opt.gravity, model.gravity.linear)
    rng = np.random.default_rng(2)
    worst = {"M": 0.0, "bias": 0.0}
    for _ in range(STATES):
        q, v = random_state(model, rng)
        quantities = []
        for mj in (original, plant):
            data = mujoco.MjData(mj)
            data.qpos[:], data.qvel[:] = mujoco_state(model, mj, q, v, rng)  # other trees random
            mujoco.mj_forward(mj, data)
            M = np.zeros((mj.nv, mj.nv))
            mujoco.mj_fullM(mj, data, M)
            T = velocity_map(model, mj, q)
            quantities.append((T.T @ M @ T, T.T @ data.qfrc_bias))
        (M_file, bias_file), (M_plant, bias_plant) = quantities
        worst["M"] = max(worst["M"], np.linalg.norm(M_plant - M_file) / np.linalg.norm(M_file))
        worst["bias"] = max(worst["bias"], np.linalg.norm(bias_plant - bias_file) / np.linalg.norm(bias_file))
    assert max(worst.values()) <= TOLERANCE, worst


# Found by fuzzing the loaders (tests/fuzz): MuJoCo compiles these without complaint and the
# model was built with NaN or infinite placements, axes, armature or gravity.

@pytest.mark.parametrize("body, joint, option, message", [
    ('pos="nan 0 0"', "", "", "joint 'j': its placement is not finite"),
    ('pos="inf 0 0"', "", "", "joint 'j': its placement is not finite"),
    ('quat="nan 0 0 1"', "", "", "joint 'j': its placement is not finite"),
    ("", 'axis="nan 0 1"', "", "joint 'j': its placement is not finite"),
    ("", 'ref="nan"', "", "joint 'j': its placement is not finite"),
    ("", 'armature="nan"', "", "joint 'j': its armature is not finite"),
    ("", 'armature="-1"', "", "joint 'j': armature must be non-negative, got [-1.0]"),  # was "moves no inertia"
    ("", "", '<option gravity="0 nan -9.81"/>', "gravity is not finite: [0.0, nan, -9.81]"),
])
def test_non_finite_numbers_that_mujoco_compiles_are_refused(tmp_path, body, joint, option, message):
    path = tmp_path / "bad.xml"
    joint = joint or 'axis="0 0 1"'
    path.write_text(f'<mujoco>{option}<worldbody><body name="b" {body}><joint name="j" {joint}/>'
                    '<geom size="0.1" pos="0.2 0 0"/></body></worldbody></mujoco>')
    with pytest.raises(InputError) as error:
        load_robot(path)
    assert str(error.value) == f"{path}: {message}"


def test_floating_base_is_refused_for_an_mjcf(tmp_path):
    """It was ignored: an MJCF robot floats on its own free joint."""
    shutil.copy(DATA / "arm.xml", tmp_path / "arm.xml")
    (tmp_path / "robot.toml").write_text('[robot]\nsource = "arm.xml"\nfloating_base = true\n')
    for call in (lambda: load_robot(tmp_path), lambda: load_robot(DATA / "arm.xml", floating_base=True)):
        with pytest.raises(InputError, match=r"arm.xml: floating_base applies to URDF files"):
            call()


def test_an_include_that_is_a_named_pipe_is_refused_not_waited_for(tmp_path):
    """MuJoCo's read of a named pipe never returned (found investigating hangs)."""
    os.mkfifo(tmp_path / "pipe.xml")
    path = tmp_path / "robot.xml"
    path.write_text('<mujoco><include file="pipe.xml"/><worldbody><body><joint/><geom size="0.1"/></body>'
                    '</worldbody></mujoco>')
    with pytest.raises(InputError, match=r"robot.xml: <include file='pipe.xml'>: not a regular file"):
        load_robot(path)
