"""Scenarios (TOML → Scenario), reference trajectories, and model perturbation (no MuJoCo run)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.errors import InputError
from symosc.robot import Task
from symosc.sim.perturb import link_factors, perturb_robot
from symosc.sim.scenario import builtin_scenarios, load_scenario, parse_scenario
from symosc.sim.trajectory import build_references, min_jerk


def test_builtin_scenarios_load():
    assert {"line", "hold", "sine", "push", "nullspace"} <= set(builtin_scenarios())
    for name in builtin_scenarios():
        scenario = load_scenario(name)
        assert scenario.name == name and scenario.duration > 0
    line = load_scenario("line")
    assert line.reference.type == "line" and line.reference.position == (0.0, 0.2, 0.0)
    assert line.reference.move_time == 2.0 and line.duration == 2.5
    push = load_scenario("push")
    assert push.wrench is not None and push.wrench.force == (0.0, 10.0, 0.0)
    assert load_scenario("nullspace").posture is not None


@pytest.mark.parametrize("data, field", [
    ({"duration": 1.0}, "reference"),
    ({"duration": -1.0, "reference": {}}, "duration"),
    ({"reference": {"type": "zigzag"}}, "reference.type"),
    ({"reference": {"position": [0, 1]}}, "reference.position"),
    ({"reference": {"speed": 1}}, "reference.speed"),
    ({"reference": {}, "wrench": {"start": 1.0, "end": 0.5}}, "wrench.end"),
    ({"reference": {}, "noise": {"q_std": -1}}, "noise.q_std"),
    ({"reference": {}, "delay_steps": 2}, "delay_steps"),
    ({"reference": {}, "plant": {"integrator": "leapfrog"}}, "plant.integrator"),
])
def test_bad_scenario_fields_name_the_field(data, field):
    with pytest.raises(InputError, match=field.split(".")[-1]) as info:
        parse_scenario(data, "bad.toml", "bad")
    assert "bad.toml" in str(info.value) and "\n" not in str(info.value)


def test_unknown_scenario_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown scenario 'zigzag'"):
        load_scenario("zigzag")
    with pytest.raises(InputError, match="no such scenario file"):
        load_scenario(tmp_path / "none.toml")
    (tmp_path / "broken.toml").write_text("duration = [")
    with pytest.raises(InputError, match="malformed TOML"):
        load_scenario(tmp_path / "broken.toml")


def test_min_jerk_profile():
    assert min_jerk(0.0) == (0.0, 0.0, 0.0) and min_jerk(1.0) == (1.0, 0.0, 0.0)
    s, ds, dds = min_jerk(0.5)
    assert s == pytest.approx(0.5) and ds == pytest.approx(1.875) and dds == pytest.approx(0.0, abs=1e-12)


def _references(robot, scenario):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_start)
    poses = [None if t.kind == "joints" else (data.oMf[robot.model.getFrameId(t.frame)].translation.copy(),
                                               data.oMf[robot.model.getFrameId(t.frame)].rotation.copy())
             for t in robot.tasks]
    return build_references(robot, scenario, poses, np.asarray(robot.q_start, float)), poses


@pytest.mark.parametrize("name", ["line", "sine", "hold"])
def test_reference_derivatives_match_finite_differences(name):
    robot = symosc.load_robot("panda")
    refs, _ = _references(robot, load_scenario(name))
    h = 1e-5
    for t in (0.3, 0.9, 1.7):
        (now, full), (plus, fp), (minus, fm) = refs.at(t), refs.at(t + h), refs.at(t - h)
        v_fd = np.r_[(fp[0]["p"] - fm[0]["p"]) / (2 * h), pin.log3(fp[0]["R"] @ fm[0]["R"].T) / (2 * h)]
        np.testing.assert_allclose(now["v1_d"], v_fd, atol=1e-7)
        a_fd = (plus["v1_d"] - minus["v1_d"]) / (2 * h)
        np.testing.assert_allclose(now["a1_d"], a_fd, atol=1e-6)


def test_line_moves_0p2_m_along_y_with_orientation_held():
    robot = symosc.load_robot("panda")
    refs, poses = _references(robot, load_scenario("line"))
    p0, R0 = poses[0]
    for t, expected in ((0.0, 0.0), (1.0, 0.1), (2.0, 0.2), (2.5, 0.2)):
        inputs, full = refs.at(t)
        np.testing.assert_allclose(inputs["x1_d"] - p0, [0.0, expected, 0.0], atol=1e-12)
        np.testing.assert_allclose(inputs["R1_d"], R0, atol=1e-15)
    assert np.all(refs.at(0.0)[0]["v1_d"] == 0) and np.all(refs.at(2.0)[0]["a1_d"] == 0)


def test_row_mapping_for_position_and_orientation_tasks():
    arm1 = symosc.load_robot("arm1")  # position task, row y only
    refs, poses = _references(arm1, load_scenario("line"))
    np.testing.assert_allclose(refs.at(2.0)[0]["x1_d"] - poses[0][0], [0, 0.2, 0], atol=1e-12)
    assert refs.at(1.0)[0]["v1_d"].shape == (1,)
    pantilt = symosc.load_robot("pantilt")
    orientation = Task("ee_yz", "orientation", pantilt.tasks[0].frame, (4, 5), (1.0,) * 2, (1.0,) * 2)
    refs, poses = _references(dataclasses.replace(pantilt, tasks=(orientation,)), load_scenario("hold"))
    np.testing.assert_allclose(refs.tasks[0].rotation, [0.0, 0.1, 0.1])  # x dropped: not a kept row
    inputs, full = refs.at(0.5)
    assert set(inputs) == {"R1_d", "v1_d", "a1_d", "q_rest"}
    refs, poses = _references(pantilt, load_scenario("hold"))  # euler task, kept angles beta, gamma
    np.testing.assert_allclose(refs.tasks[0].rotation, [0.0, 0.1, 0.1])  # alpha dropped: not a kept row
    assert set(refs.at(0.5)[0]) == {"O1_d", "v1_d", "a1_d", "q_rest"}
    only_x = Task("ee_x", "position", pantilt.tasks[0].frame, (0,), (1.0,), (1.0,))
    robot = dataclasses.replace(pantilt, tasks=(only_x,))
    refs, _ = _references(robot, load_scenario("line"))
    np.testing.assert_allclose(refs.tasks[0].offset, [0.2, 0.0, 0.0])  # y-line moved onto the kept x row


def test_posture_reference_and_size_check():
    robot = symosc.load_robot("panda")
    refs, _ = _references(robot, load_scenario("nullspace"))
    np.testing.assert_allclose(refs.at(0.0)[0]["q_rest"], robot.q_rest)
    assert np.ptp(refs.at(1.5)[0]["q_rest"] - robot.q_rest) == pytest.approx(0.0, abs=1e-12)
    assert abs(refs.at(1.5)[0]["q_rest"][0] - robot.q_rest[0]) > 0.1
    scenario = parse_scenario({"reference": {}, "posture": {"delta": [0.1, 0.2]}}, "s.toml", "s")
    with pytest.raises(InputError, match="posture.delta"):
        _references(robot, scenario)


def test_perturb_scales_mass_and_inertia_per_link_and_keeps_nominal():
    robot = symosc.load_robot("panda")
    masses = [robot.model.inertias[j].mass for j in range(1, robot.model.njoints)]
    perturbed = perturb_robot(robot, scale=0.3, seed=4)
    factors = dict(link_factors(robot, scale=0.3, seed=4).factors)
    assert all(0.7 <= f <= 1.3 for f in factors.values()) and len(set(factors.values())) == robot.nv
    for j in range(1, robot.model.njoints):
        f = factors[robot.model.names[j]]
        nominal, changed = robot.model.inertias[j], perturbed.model.inertias[j]
        assert changed.mass == pytest.approx(f * nominal.mass, rel=1e-15)
        np.testing.assert_allclose(changed.inertia, f * nominal.inertia, rtol=1e-14)
        np.testing.assert_array_equal(changed.lever, nominal.lever)
    assert [robot.model.inertias[j].mass for j in range(1, robot.model.njoints)] == masses
    assert perturbed.source_sha256 != robot.source_sha256 and perturbed.name.startswith("panda_merr")
    assert perturb_robot(robot, scale=0.3, seed=4).source_sha256 == perturbed.source_sha256
    assert perturb_robot(robot, scale=0.3, seed=5).source_sha256 != perturbed.source_sha256
    assert perturb_robot(robot, factors={"panda_link3": 1.5}, suffix="_heavy3").name == "panda_heavy3"
    explicit = perturb_robot(robot, factors={"panda_link3": 1.5})
    assert explicit.model.inertias[3].mass == pytest.approx(1.5 * robot.model.inertias[3].mass)
    assert explicit.model.inertias[2].mass == robot.model.inertias[2].mass
    with pytest.raises(InputError, match="no joint or link 'nosuch'"):
        perturb_robot(robot, factors={"nosuch": 1.1})
    with pytest.raises(InputError, match="scale"):
        perturb_robot(robot, scale=1.5)
