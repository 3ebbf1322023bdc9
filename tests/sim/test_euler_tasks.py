"""Euler-angle tasks in the closed-loop harness: angle-space references, recorded angle
errors, the inverse kinematics of ``ct_joint``, and every task-space law converging.

Oracles: Pinocchio's roll-pitch-yaw maps (``pin.rpy``, the xyz convention) and the numpy
Euler oracle of ``tests/euler_oracle.py`` (zyz), finite differences in time.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from euler_oracle import divisor, numpy_euler

import symosc
from symosc.sim.loop import StateMap, start_data, task_errors
from symosc.sim.plant import build_plant, task_sites
from symosc.sim.policies import JointReferencePolicy
from symosc.sim.run import simulate
from symosc.sim.scenario import load_scenario
from symosc.sim.trajectory import build_references, profile
from symosc.symbolic.euler import numeric_euler


def _wrap(angle):
    return np.mod(np.asarray(angle) + np.pi, 2 * np.pi) - np.pi


def _zyz(robot):
    task = dataclasses.replace(robot.tasks[0], convention="zyz", rows=(1, 2), kp=(400.0,) * 2, kd=(40.0,) * 2)
    return dataclasses.replace(robot, tasks=(task,))


def _placement(robot, q):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, float))
    return data.oMf[robot.model.getFrameId(robot.tasks[0].frame)]


def _references(robot, scenario):
    placement = _placement(robot, robot.q_start)
    return build_references(robot, load_scenario(scenario), [(placement.translation, placement.rotation)],
                            np.asarray(robot.q_start, float))


def _angles(robot, R):
    """Independent O of a rotation: Pinocchio's rpy (xyz), the oracle's formula (zyz)."""
    if robot.tasks[0].convention == "xyz":
        return pin.rpy.matrixToRpy(R)
    return np.array([np.arctan2(R[1, 2], R[0, 2]), np.arctan2(np.hypot(R[0, 2], R[1, 2]), R[2, 2]),
                     np.arctan2(R[2, 1], -R[2, 0])])


@pytest.mark.parametrize("name, scenario", [("pantilt", "line"), ("pantilt", "hold"), ("orient5", "sine"),
                                            ("exo4", "sine"), ("exo4-zyz", "line")])
def test_reference_is_the_start_angles_plus_the_rotation_offsets(name, scenario):
    """O_d(t) = O(start) + r φ(t) on the kept angles; v_d, a_d = its time derivatives."""
    robot = symosc.load_robot(name.split("-")[0])
    robot = _zyz(robot) if name.endswith("zyz") else robot
    refs = _references(robot, scenario)
    spec, rows = load_scenario(scenario).reference, list(robot.tasks[0].rows)
    O0 = _angles(robot, _placement(robot, robot.q_start).rotation)
    r = np.array(spec.rotation_orientation_task)
    expected_offset = np.zeros(3)
    expected_offset[rows] = r[rows]
    assert np.any(expected_offset)  # the scenario moves a kept angle
    h = 1e-5
    for t in (0.0, 0.4, 1.1, 1.9, 2.4):
        inputs, full = refs.at(t)
        phi = profile(spec, t, spec.rotation_frequency)
        np.testing.assert_allclose(inputs["O1_d"], (O0 + expected_offset * phi[0])[rows], atol=1e-12)
        np.testing.assert_allclose(full[0]["O"][rows], inputs["O1_d"], atol=0)
        if t > 0.0:
            (plus, _), (minus, _) = refs.at(t + h), refs.at(t - h)
            np.testing.assert_allclose(inputs["v1_d"], (plus["O1_d"] - minus["O1_d"]) / (2 * h), atol=1e-7)
            np.testing.assert_allclose(inputs["a1_d"], (plus["v1_d"] - minus["v1_d"]) / (2 * h), atol=1e-6)


@pytest.mark.parametrize("convention", ["xyz", "zyz"])
def test_numeric_euler_maps_equal_the_oracle(convention):
    """numeric_euler (sim errors, ReferenceOSC, ct_joint IK, verify) vs Pinocchio / numpy:
    O, J_aω = T⁻¹ J_gω and J̇_aω q̇ on 200 seeded exo4 states away from the gimbal lock."""
    robot = symosc.load_robot("exo4")
    model, data = robot.model, robot.model.createData()
    frame = model.getFrameId(robot.tasks[0].frame)
    rng, checked = np.random.default_rng(11), 0
    while checked < 200:
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        v = rng.standard_normal(model.nv)
        O, Ja, dJadq, R = numpy_euler(model, q, v, robot.tasks[0].frame, convention)
        if abs(divisor(O, convention)) < 0.1:
            continue
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        J_w = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[3:]
        alpha = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED).angular
        O_s, T_inv, dJadq_s, singular = numeric_euler(R, convention, J_w @ v, alpha)
        assert not singular
        np.testing.assert_allclose(_wrap(O_s - O), 0.0, atol=1e-12)
        np.testing.assert_allclose(T_inv @ J_w, Ja, atol=1e-11 * np.abs(Ja).max())
        np.testing.assert_allclose(dJadq_s, dJadq, atol=1e-10 * max(1.0, np.abs(dJadq).max()))
        checked += 1


def test_recorded_errors_are_wrapped_angle_errors():
    """task_errors of an euler task = wrap(O_d − O)[rows] with O from Pinocchio's rpy of the
    plant's site; a reference 2π away gives the same error."""
    robot = symosc.load_robot("exo4")
    plant = build_plant(robot.model)
    states = StateMap(robot.model, plant)
    d = start_data(robot, plant, states)
    rng = np.random.default_rng(3)
    sites = task_sites(robot, plant)
    for _ in range(20):
        q = rng.uniform(robot.model.lowerPositionLimit, robot.model.upperPositionLimit) * 0.8
        states.write(d, q, np.zeros(robot.nv))
        mujoco.mj_kinematics(plant, d)
        O = pin.rpy.matrixToRpy(_placement(robot, q).rotation)
        O_d = O + rng.uniform(-0.5, 0.5, 3)
        for shift in (0.0, 2 * np.pi, -4 * np.pi):
            error = task_errors(robot, d, sites, [{"O": O_d + shift}], q)[0]
            np.testing.assert_allclose(error, (O_d - O)[list(robot.tasks[0].rows)], atol=1e-9)


def test_pantilt_line_turns_the_pan_joint_by_the_angle_offset():
    """pantilt: γ = q1 (eq. 9), the line scenario moves γ by 0.3 rad: q1 ends 0.3 rad further,
    and the recorded errors equal wrap(O_d(t) − O(q(t))) recomputed with Pinocchio."""
    robot = symosc.load_robot("pantilt")
    result = simulate(robot, "osc", "line")
    record, refs = result.record, _references(robot, "line")
    assert not result.diverged
    np.testing.assert_allclose(record.q[-1] - robot.q_start, [0.3, 0.0], atol=1e-6)
    for k in range(0, len(record.t), 97):
        O = pin.rpy.matrixToRpy(_placement(robot, record.q[k]).rotation)
        expected = _wrap(refs.at(record.t[k])[1][0]["O"] - O)[[1, 2]]
        np.testing.assert_allclose(record.task_errors[0][k], expected, atol=1e-9)
    ee = result.metrics["tasks"][0]
    assert set(ee) == {"name", "rms_ang_rad", "max_ang_rad", "final_ang_rad"}
    assert ee["rms_ang_rad"] < 1e-4 and ee["final_ang_rad"] < 1e-7


def test_joint_references_realise_the_euler_reference():
    """ct_joint's inverse kinematics on exo4 (3 angles, 4 joints): O(q_d) = O_d,
    J_a q̇_d = Ȯ_d, J_a q̈_d + J̇_a q̇_d = Ö_d, checked with Pinocchio's rpy maps."""
    robot = symosc.load_robot("exo4")
    refs = _references(robot, "sine")

    class Port:  # the inputs a ct_joint tau function has
        inputs = [{"name": n} for n in ("q", "dq", "q_d", "dq_d", "ddq_d")]

    policy = JointReferencePolicy(Port(), robot)
    q = np.asarray(robot.q_start, float)
    for t in (0.6, 1.3, 2.2):
        values = refs.at(t)[0]
        for _ in range(8):  # warm-started like consecutive control steps: the null-space
            q_d, dq_d, ddq_d = policy.joint_references(values, q)  # pull (0.1 per Newton step) settles
        O, Ja, dJadq, _ = numpy_euler(robot.model, q_d, dq_d, robot.tasks[0].frame, "xyz")
        np.testing.assert_allclose(_wrap(O - values["O1_d"]), 0.0, atol=1e-10)
        np.testing.assert_allclose(Ja @ dq_d, values["v1_d"], atol=1e-10)
        np.testing.assert_allclose(Ja @ ddq_d + dJadq, values["a1_d"], atol=1e-9)
        assert np.linalg.norm(values["v1_d"]) > 1e-3  # a moving reference


@pytest.mark.parametrize("controller", ["ct_task", "ct_joint", "mrosc"])
def test_task_space_laws_regulate_an_euler_task(controller):
    """exo4 hold (a 0.17 rad step in (α, β, γ)): every law reaches the reference."""
    result = simulate("exo4", controller, "hold")
    ee = result.metrics["tasks"][0]
    print(f"\nexo4 {controller} hold: angle rms {ee['rms_ang_rad']:.4g} rad, final {ee['final_ang_rad']:.3g} rad")
    assert not result.diverged
    assert ee["max_ang_rad"] == pytest.approx(np.linalg.norm([0.1, 0.1, 0.1]), rel=1e-6)  # the step at t = 0
    assert ee["final_ang_rad"] < 1e-6


def test_null_space_probe_of_a_redundant_euler_task():
    """exo4 (3 angles, 4 joints), posture reference moving: the posture torque's acceleration
    seen through J_aω stays ~1e-13 of the joint acceleration (J_g's linear rows, the rows
    0-2 a position task would keep, see ~0.3 of it: they are not the task)."""
    result = simulate("exo4", "osc", "nullspace", probe_null_space=True)
    ns = result.metrics["null_space"]
    assert ns["resolved_steps"] > 0.8 * result.metrics["steps"]
    assert ns["max_ratio"] < 1e-8 and ns["max_joint_acc"] > 0.5
    assert result.metrics["posture"]["max_rad"] > 0.3
