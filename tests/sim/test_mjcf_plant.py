"""``symosc simulate FILE.xml`` runs on the file's own compiled MuJoCo model (issue 10).

Files: gymnasium's pusher.xml (third party, from the installed wheel: armature 0.04,
damping 1 and 0.1, gear-1 motors with ctrlrange ±2, gravity off, Euler, 10 ms step, two
slide-jointed objects) and tests/data/mjcf/motor_arm.xml (own: gear 10-80 motors with
ctrlranges, armature, damping, gravity, a free box). Oracles: MuJoCo's own compile of the
file (no symosc edits) replaying the recorded torques, MuJoCo's ``qfrc_actuator``,
Pinocchio (the damping disturbance bound), the rebuilt plant (the exact model: the
loop's discretisation error), and the state of the free box.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from conftest import DATA, random_state
from symosc.errors import InputError
from symosc.mjcf import compile_mjcf, mujoco_frames
from symosc.robot import load_robot
from symosc.sim.loop import StateMap
from symosc.sim.mjcf_plant import applied_torque, build_file_plant
from symosc.sim.plant import frame_site
from symosc.sim.run import simulate

GYM = Path(importlib.util.find_spec("gymnasium").submodule_search_locations[0]) / "envs" / "mujoco" / "assets"
OWN = DATA / "mjcf"
ARMS = {"pusher": (GYM / "pusher.xml", OWN / "pusher_tip.toml"),
        "motor_arm": (OWN / "motor_arm.xml", OWN / "motor_arm.toml")}
CONTACT = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
_RUNS: dict = {}


def arm(name: str):
    path, config = ARMS[name]
    return load_robot(path, config=config)


def run(name: str, scenario: str, plant: str = "auto", **options):
    """``simulate`` of an arm, once per (arm, scenario, plant) in this module."""
    key = (name, scenario, plant)
    if key not in _RUNS or options:
        result = simulate(arm(name), "osc", scenario, plant=plant, **options)
        if options:
            return result
        _RUNS[key] = result
    return _RUNS[key]


def motor_of(mj: mujoco.MjModel, robot) -> dict[int, int]:
    """Robot velocity index → the file's actuator on that joint (MuJoCo's own ids)."""
    return {int(robot.model.joints[robot.model.getJointId(mj.joint(int(mj.actuator_trnid[a, 0])).name)].idx_v): a
            for a in range(mj.nu)}


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_loop_runs_on_the_files_model(name):
    """The plant is the file's MjModel, and its recorded motion is MuJoCo's own of the file."""
    robot, path = arm(name), ARMS[name][0]
    result = run(name, "line")
    plant, record, file = result.plant, result.record, compile_mjcf(path)
    assert result.metrics["plant"] == "file" and plant.source == path
    for field in ("dof_damping", "dof_armature", "dof_frictionloss", "jnt_range", "jnt_limited", "body_mass",
                  "body_inertia", "actuator_gear", "actuator_ctrlrange", "actuator_ctrllimited"):
        np.testing.assert_array_equal(getattr(plant.model, field), getattr(file, field), err_msg=field)
    assert plant.model.opt.integrator == file.opt.integrator and plant.file_timestep == file.opt.timestep
    assert plant.model.opt.timestep == record.timestep == 1e-3 != file.opt.timestep
    assert plant.model.opt.disableflags & CONTACT and not file.opt.disableflags & CONTACT

    # Replay on MuJoCo's own compile of the file (1 ms step, contacts off as the plant):
    # ctrl = tau / gear on the file's motors reproduces the recorded states.
    file.opt.timestep = record.timestep
    file.opt.disableflags |= CONTACT
    data = mujoco.MjData(file)
    q_address = [int(file.joint(n).qposadr[0]) for n in robot.joint_names]
    data.qpos[q_address] = record.q[0]
    motors = motor_of(file, robot)
    worst = 0.0
    for k in range(300):
        for v, a in motors.items():
            data.ctrl[a] = record.tau[k, v] / file.actuator_gear[a, 0]
        mujoco.mj_step(file, data)
        worst = max(worst, float(np.max(np.abs(data.qpos[q_address] - record.q[k + 1]))))
    print(f"\n{name}: replay on the file's own model, worst |q - q_recorded| {worst:.1e} rad over 300 steps")
    assert worst <= 1e-12

    # The controller's torque reaches qfrc_actuator = gear * ctrl at recorded states.
    states, data = StateMap(robot.model, plant.model, plant.drive), mujoco.MjData(plant.model)
    for k in (0, 700, 1400):
        states.write(data, record.q[k], record.dq[k])
        states.set_ctrl(data, record.tau[k])
        mujoco.mj_forward(plant.model, data)
        for v, a in motors.items():
            assert data.ctrl[a] * plant.model.actuator_gear[a, 0] == pytest.approx(record.tau[k, v], rel=1e-14)
        np.testing.assert_allclose(data.qfrc_actuator[list(plant.robot_dofs)], record.tau[k], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("name, scenario", [("pusher", "line"), ("motor_arm", "line"), ("motor_arm", "hold")])
def test_tracking_error_is_the_damping_the_controller_does_not_model(name, scenario):
    """The task error on the file plant is the rebuilt plant's plus the response to the damping.

    With the exact M, h and J (``M_rel_diff`` ~1e-16), OSC leaves the task error e the
    linear dynamics ë + k_d ė + k_p e = a_d, a_d = J M⁻¹ (−D q̇) the acceleration of the
    file's damping D, which the controller does not model. Critically damped (k_d =
    2 √k_p) the impulse response t·exp(−√k_p t) is >= 0 with integral 1/k_p, so
    ‖e_file(t) − e_exact(t)‖ <= sup ‖a_d‖ / k_p, plus the loop's own discretisation
    error (measured: the rebuilt plant's max error on ``line``, same controller, no
    damping), and at least half of it here (a plant without the damping gives ~0).
    No torque saturates.
    """
    robot, file_run, exact_run = arm(name), run(name, scenario), run(name, scenario, "rebuilt")
    assert file_run.metrics["saturated_steps"] == 0 and not file_run.diverged
    plant, record = file_run.plant, file_run.record
    D = plant.model.dof_damping[list(plant.robot_dofs)]
    model, data = robot.model, robot.model.createData()
    frame = model.getFrameId(robot.tasks[0].frame)
    accelerations = []
    for q, dq in zip(record.q, record.dq):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        accelerations.append(np.linalg.norm(J @ np.linalg.solve(M, -D * dq)))
    bound = max(accelerations) / robot.tasks[0].kp[0]
    discretisation = np.linalg.norm(run(name, "line", "rebuilt").record.task_errors[0], axis=1).max()
    difference = np.linalg.norm(record.task_errors[0] - exact_run.record.task_errors[0], axis=1)
    print(f"\n{name} {scenario}: max |e_file - e_exact| {difference.max() * 1e3:.4g} mm, bound "
          f"{bound * 1e3:.4g} mm + {discretisation * 1e3:.3g} mm; file plant max "
          f"{file_run.metrics['tasks'][0]['max_pos_m'] * 1e3:.4g} mm, final "
          f"{file_run.metrics['tasks'][0]['final_pos_m'] * 1e3:.4g} mm")
    assert 0.5 * bound <= difference.max() <= bound + discretisation

    error = file_run.metrics["plant_model_error"]
    file_damping = compile_mjcf(ARMS[name][0]).dof_damping[list(plant.robot_dofs)]
    assert error["joint_damping"]["max"] == file_damping.max() > 0
    assert error["joint_damping"]["joints"] == np.count_nonzero(file_damping) == robot.nv
    assert error["M_rel_diff"] <= 1e-12 and error["bias_rel_diff"] <= 1e-12
    assert error["unactuated_joints"] == [] and error["actuator_limits"]["plant_clipped_steps"] == 0
    assert error["contacts"] is False and error["plant"] == "file"
    trees = {tree["root"]: (tree["dofs"], tree["free_joint"]) for tree in error["other_trees"]}
    assert trees == ({"object": (2, False), "goal": (2, False)} if name == "pusher" else {"box": (6, True)})
    assert "damping max 1 N·m·s/rad on" in file_run.summary()


def test_unactuated_joints_and_plant_clipping(tmp_path):
    """features_arm: gear 50, forcerange, actuatorfrcrange, an asymmetric ctrlrange, an
    unactuated wrist. The torque map equals MuJoCo's qfrc_actuator, clipping included;
    the report counts what MuJoCo clipped and the wrist torque it never applied."""
    robot = load_robot(OWN / "features_arm.xml")
    plant = build_file_plant(robot, 1e-3)
    assert plant.drive.unactuated == ("wrist",)
    states, data = StateMap(robot.model, plant.model, plant.drive), mujoco.MjData(plant.model)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, v = random_state(robot.model, rng)
        tau = rng.uniform(-80.0, 80.0, robot.nv)
        states.write(data, q, v)
        states.set_ctrl(data, tau)
        mujoco.mj_forward(plant.model, data)
        np.testing.assert_allclose(applied_torque(plant, tau)[0], data.qfrc_actuator[list(plant.robot_dofs)],
                                   rtol=1e-14, atol=1e-14)
        assert data.qfrc_actuator[plant.robot_dofs[robot.model.joints[robot.model.getJointId("wrist")].idx_v]] == 0

    config = tmp_path / "features.toml"
    config.write_text('[[tasks]]\nframe = "tool"\nkind = "position"\nkp = [100, 100, 100]\nkd = [20, 20, 20]\n')
    scenario = tmp_path / "short.toml"
    scenario.write_text('duration = 0.3\n[reference]\ntype = "hold"\nposition = [0.05, -0.05, 0.05]\n')
    result = simulate(load_robot(OWN / "features_arm.xml", config=config), "osc", scenario)
    error, record = result.metrics["plant_model_error"], result.record
    states = StateMap(result.robot.model, result.plant.model, result.plant.drive)
    clipped, data = 0, mujoco.MjData(result.plant.model)
    for k in range(record.tau.shape[0]):
        states.write(data, record.q[k], record.dq[k])
        states.set_ctrl(data, record.tau[k])
        mujoco.mj_forward(result.plant.model, data)
        got = data.qfrc_actuator[list(result.plant.robot_dofs)]
        actuated = np.arange(robot.nv) != robot.model.joints[robot.model.getJointId("wrist")].idx_v
        clipped += bool(np.any(np.abs(got - record.tau[k])[actuated] > 1e-12 * (1 + np.abs(record.tau[k, actuated]))))
    print(f"\nfeatures_arm: plant clipped {clipped} of {record.tau.shape[0]} steps; wrist torque not applied up to "
          f"{error['max_abs_unapplied_tau']:.3g} N·m")
    assert error["unactuated_joints"] == ["wrist"] and "unactuated joints: wrist" in result.summary()
    assert error["actuator_limits"]["plant_clipped_steps"] == clipped > 0
    wrist = robot.model.joints[robot.model.getJointId("wrist")].idx_v
    assert error["max_abs_unapplied_tau"] == np.max(np.abs(record.tau[:, wrist])) > 0


def test_frames_are_the_files_bodies_and_sites():
    """Every symosc frame's site in the plant has the pose of MuJoCo's body or site, also
    where a site and a body share a name (features_arm's ``target``)."""
    path = OWN / "features_arm.xml"
    robot, file = load_robot(path, frame="target_site"), compile_mjcf(path)
    plant = build_file_plant(robot, 1e-3)
    rng = np.random.default_rng(3)
    plant_data, file_data = mujoco.MjData(plant.model), mujoco.MjData(file)
    qpos = file.qpos0.copy()
    for j in range(file.njnt):
        if file.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            qpos[file.jnt_qposadr[j]] += rng.uniform(-0.5, 0.5)
    plant_data.qpos[:] = file_data.qpos[:] = qpos
    mujoco.mj_kinematics(plant.model, plant_data)
    mujoco.mj_kinematics(file, file_data)
    for name, (kind, index) in mujoco_frames(file).items():
        site = frame_site(plant.model, name)
        site_kind = kind == mujoco.mjtObj.mjOBJ_SITE
        pos = (file_data.site_xpos if site_kind else file_data.xpos)[index]
        rot = (file_data.site_xmat if site_kind else file_data.xmat)[index]
        np.testing.assert_allclose(plant_data.site_xpos[site], pos, atol=1e-15, err_msg=name)
        np.testing.assert_allclose(plant_data.site_xmat[site], rot, atol=1e-15, err_msg=name)
    assert frame_site(plant.model, "target") != frame_site(plant.model, "target_site")


def test_unnamed_joints_get_symoscs_names(tmp_path):
    """An unnamed joint (symosc: ``joint<i>``) is found in the plant by that name; its
    state maps to MuJoCo's own qpos, and without a motor it is unactuated."""
    text = (OWN / "motor_arm.xml").read_text().replace('joint name="wrist" ', "joint ")
    path = tmp_path / "unnamed.xml"
    path.write_text(text.replace('<motor name="wrist_motor" joint="wrist" gear="10" ctrlrange="-0.8 1.2"/>', ""))
    robot = load_robot(path, frame="tool")
    plant, file = build_file_plant(robot, 1e-3), compile_mjcf(path)
    assert robot.joint_names[-1] == "joint3" and plant.drive.unactuated == ("joint3",)
    assert plant.model.joint("joint3").id == 3 and file.joint(3).name == ""
    data = mujoco.MjData(plant.model)
    q = np.array([0.1, -0.2, 0.3, -0.4])
    StateMap(robot.model, plant.model, plant.drive).write(data, q, np.zeros(4))
    np.testing.assert_array_equal(data.qpos[file.jnt_qposadr[:4]], q)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "symosc.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_non_torque_actuators_are_refused_or_bypassed(tmp_path):
    """A position servo on a robot joint: exit 2 with one line naming it; ``direct``
    actuation disables it and applies the torque as qfrc_applied, which reproduces the
    run of the same arm with a torque motor there. A locked joint is refused by name."""
    servo = tmp_path / "servo_arm.xml"
    servo.write_text((OWN / "motor_arm.xml").read_text().replace(
        '<motor name="elbow_motor" joint="elbow" gear="40"/>',
        '<position name="elbow_servo" joint="elbow" kp="200" ctrlrange="-2 2"/>'))
    config = str(ARMS["motor_arm"][1])
    refused = _cli("simulate", str(servo), "--config", config, cwd=tmp_path)
    lines = refused.stderr.strip().splitlines()
    assert refused.returncode == 2 and len(lines) == 1, refused.stderr
    assert "servo_arm.xml" in lines[0] and "'elbow_servo'" in lines[0] and "--actuation direct" in lines[0]

    robot = load_robot(servo, config=config)
    direct = simulate(robot, "osc", "line", actuation="direct")
    motors = run("motor_arm", "line")
    plant = direct.plant
    servo_id = plant.model.actuator("elbow_servo").id
    assert plant.drive.direct and plant.drive.disabled == ("yaw_motor", "shoulder_motor", "elbow_servo", "wrist_motor")
    assert np.all(plant.model.actuator_gainprm[servo_id] == 0) and np.all(plant.model.actuator_biasprm[servo_id] == 0)
    states, data = StateMap(robot.model, plant.model, plant.drive), mujoco.MjData(plant.model)
    states.write(data, direct.record.q[10], direct.record.dq[10])
    states.set_ctrl(data, direct.record.tau[10])
    mujoco.mj_forward(plant.model, data)
    np.testing.assert_array_equal(data.qfrc_applied[list(plant.robot_dofs)], direct.record.tau[10])
    assert np.all(data.qfrc_actuator == 0)
    np.testing.assert_allclose(direct.record.q, motors.record.q, rtol=0, atol=1e-12)
    assert direct.metrics["plant_model_error"]["actuation"] == "direct"

    folder = tmp_path / "locked"
    folder.mkdir()
    (folder / "robot.toml").write_text(f'[robot]\nsource = "{OWN / "motor_arm.xml"}"\nlocked_joints = ["wrist"]\n'
                                       '[[tasks]]\nframe = "tool"\nkind = "position"\n')
    with pytest.raises(InputError, match="joint 'wrist' is locked.*--plant rebuilt"):
        simulate(load_robot(folder), "osc", "line")
    with pytest.raises(InputError, match="--contacts and --actuation"):
        simulate("panda", "osc", "line", contacts=True)
    with pytest.raises(InputError, match="needs an MJCF robot"):
        simulate("panda", "osc", "line", plant="file")


def test_contacts_option(tmp_path):
    """Default: contacts disabled (the free box falls through the floor); ``contacts``
    keeps the file's, and the box rests on the floor (half height 0.05 m)."""
    scenario = tmp_path / "short.toml"
    scenario.write_text('duration = 0.2\n[reference]\ntype = "hold"\nposition = [0.02, 0.0, 0.0]\n')
    heights = {}
    for contacts in (False, True):
        result = run("motor_arm", str(scenario), contacts=contacts)
        model = result.plant.model
        assert bool(model.opt.disableflags & CONTACT) is not contacts
        assert result.metrics["plant_model_error"]["contacts"] is contacts
        data = mujoco.MjData(model)
        mujoco.mj_step(model, data, 500)  # 0.5 s from the file's qpos0
        heights[contacts] = float(data.qpos[model.joint("box_free").qposadr[0] + 2])
    assert heights[True] == pytest.approx(0.05, abs=2e-3) and heights[False] < -0.5


def test_cli_simulate_file_plant(tmp_path):
    path, config = ARMS["motor_arm"]
    result = _cli("simulate", str(path), "--frame", "tool", "--config", str(config), "--json", "out.json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "plant: the file's model" in result.stdout and "not in the controller's model: damping" in result.stdout
    doc = json.loads((tmp_path / "out.json").read_text())
    assert doc["plant"] == "file" and doc["diverged"] is False
    error = doc["plant_model_error"]
    assert error["joint_damping"]["max"] == 1.0
    assert error["joint_damping"]["names"] == ["yaw", "shoulder", "elbow", "wrist"]
    assert error["file_dt"] == 0.004 and error["dt"] == doc["dt"] == 0.001 and error["integrator"] == "implicitfast"
