"""Closed loop of the floating-base aiauv on the hydrodynamic MuJoCo plant (tpfl).

Oracles: Pinocchio's frame kinematics and ABA for the free-flyer state and force maps;
the closed-form solution of Basso eq. (100) for the closed loop.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

from symosc.api import load
from symosc.errors import InputError
from symosc.robot import load_robot
from symosc.sim.floating import floating_plant, tpfl_folder
from symosc.sim.floating_scenario import basso_setup, floating_scenarios_dir, load_floating_scenario
from symosc.sim.hydro_plant import acceleration
from symosc.sim.loop import LoopOptions, StateMap, run_loop
from symosc.sim.plant import build_plant
from symosc.sim.run import simulate
from symosc.sim.tpfl_policy import TpflPolicy


@pytest.fixture(scope="module")
def robot():
    return load_robot("aiauv")


@pytest.fixture(scope="module")
def controller(robot):
    return load(tpfl_folder(robot, load_floating_scenario("basso").rank_tolerance))


def _random_state(robot, rng):
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))  # unit quaternion (x, y, z, w)
    return q, rng.standard_normal(robot.nv)


def test_free_flyer_state_maps_match_pinocchio(robot):
    """q (quaternion x, y, z, w) and v ((v, ω) in base-link axes) written into MuJoCo's free
    joint (quaternion w, x, y, z; v in world, ω in body axes) give every site the pose and
    velocity of Pinocchio's frame, and read back to the same state."""
    mj_model = build_plant(robot.model)
    states, d = StateMap(robot.model, mj_model), mujoco.MjData(mj_model)
    data = robot.model.createData()
    rng = np.random.default_rng(20)
    for _ in range(10):
        q, v = _random_state(robot, rng)
        states.write(d, q, v)
        mujoco.mj_forward(mj_model, d)
        pin.forwardKinematics(robot.model, data, q, v)
        pin.updateFramePlacements(robot.model, data)
        for frame in ("base_link", "ee"):
            fid, site = robot.model.getFrameId(frame), mj_model.site(frame).id
            assert np.max(np.abs(d.site_xpos[site] - data.oMf[fid].translation)) < 1e-12
            assert np.max(np.abs(d.site_xmat[site].reshape(3, 3) - data.oMf[fid].rotation)) < 1e-12
            twist = np.zeros(6)  # MuJoCo: (ω, v) in world axes at the site
            mujoco.mj_objectVelocity(mj_model, d, mujoco.mjtObj.mjOBJ_SITE, site, twist, 0)
            expected = pin.getFrameVelocity(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            assert np.max(np.abs(twist[3:] - expected.linear)) < 1e-11
            assert np.max(np.abs(twist[:3] - expected.angular)) < 1e-11
        q_back, v_back = states.read(d)
        sign = np.sign(q_back[6] * q[6])  # q and -q are the same rotation
        assert np.max(np.abs(q_back[:3] - q[:3])) < 1e-14 and np.max(np.abs(sign * q_back[3:7] - q[3:7])) < 1e-14
        assert np.max(np.abs(q_back[7:] - q[7:])) < 1e-14 and np.max(np.abs(v_back - v)) < 1e-12


def test_generalized_force_enters_as_pinocchio_tau(robot):
    """τ (base wrench in base-link axes, joint torques) through StateMap.set_ctrl gives
    MuJoCo accelerations equal to Pinocchio's ABA of the rigid model (gravity on)."""
    mj_model = build_plant(robot.model)
    states, d = StateMap(robot.model, mj_model), mujoco.MjData(mj_model)
    rng = np.random.default_rng(21)
    plant = type("Plant", (), {"robot": robot, "mj_model": mj_model})  # acceleration() reads these two
    for _ in range(10):
        q, v = _random_state(robot, rng)
        tau = 50.0 * rng.standard_normal(robot.nv)
        states.write(d, q, v)
        states.set_ctrl(d, tau)
        mujoco.mj_forward(mj_model, d)
        expected = pin.aba(robot.model, robot.model.createData(), q, v, tau)
        assert np.max(np.abs(acceleration(plant, d) - expected)) < 1e-9 * max(1.0, np.max(np.abs(expected)))


def _loop(robot, controller, references, q_start, duration, control_dt):
    mj_model, plant_step = floating_plant(robot, control_dt)
    options = LoopOptions(duration=duration, control_dt=control_dt,
                          effort_limits=tuple(np.asarray(robot.effort_limits, float).tolist()))
    return run_loop(dataclasses.replace(robot, q_start=q_start), mj_model, TpflPolicy(controller), references,
                    options, states=StateMap(robot.model, mj_model), plant_step=plant_step)


def _deviation(record, kp=0.04, kd=0.4) -> tuple[float, float]:
    """(max |y − y_(100)| over the kept rows, max |y(0)|): y_(100)(t) = first row of
    expm(F t) (y(0), ẏ(0)), F = [[0, 1], [−K_p, −K_d]], the solution of Basso eq. (100)."""
    y, dy, E = record.signals["y"], record.signals["dy"], record.signals["E"]
    assert np.all(E == E[0]), "E changed during the run"
    F = np.array([[0.0, 1.0], [-kp, -kd]])
    t = record.t[: len(y)]
    predicted = np.array([(expm(F * s) @ np.vstack([y[0], dy[0]]))[0] for s in t])
    keep = E[0] == 1
    return float(np.max(np.abs(y - predicted)[:, keep])), float(np.max(np.abs(y[0, keep])))


def test_constant_reference_errors_follow_eq_100(robot, controller):
    """Hydro plant, constant reachable references (arm bent, base 0.22 m off its reference
    and rolled 0.1 rad), the paper's K_p = 0.04, K_d = 0.4 (critically damped,
    ω = 0.2 rad/s), 30 s: every kept error row follows the solution of Basso eq. (100) up
    to the zero-order hold.

    Tolerance: the torque is held over the control period T (and the plant integrates
    with h = T), so the sampled loop differs from (100) at first order in T; its poles
    move by ~K_d T / 2 = 2e-3 relative at T = 10 ms, the bound asserted. Measured: max
    deviation 3.1e-4, 6.2e-4, 1.25e-3 of the initial error (0.445) at T = 5, 10, 20 ms:
    exactly first order. Asserted also: the ratio between 20 and 10 ms in [1.8, 2.2] (a
    model error, e.g. a wrong hydrodynamic force, would not shrink with T)."""
    spec = dataclasses.replace(load_floating_scenario("basso"), base_rotation=(0.1, 0.0, 0.0))
    q_start, references = basso_setup(robot, spec)
    constant = dataclasses.replace(references, speed=0.0)
    deviations = []
    for control_dt in (0.01, 0.02):
        record = _loop(robot, controller, constant, q_start, 30.0, control_dt)
        assert not record.diverged
        worst, scale = _deviation(record)
        assert scale > 0.2  # the base starts 0.22 m from its reference: the errors move
        deviations.append(worst / scale)
    assert deviations[0] < 2e-3
    assert 1.8 < deviations[1] / deviations[0] < 2.2


def test_simulate_refuses_what_floating_robots_do_not_support(robot):
    with pytest.raises(InputError, match=r"^robot 'aiauv' has a floating base: simulate runs controller 'tpfl'"):
        simulate(robot, "osc", "basso")
    with pytest.raises(InputError, match=r"^robot 'aiauv' has a floating base: option model_error"):
        simulate(robot, "tpfl", "basso", model_error=0.1)
    with pytest.raises(InputError, match=r"^unknown floating-base scenario 'line'"):
        simulate(robot, "tpfl", "line")


def test_cli_simulate_basso_from_a_shorter_scenario_file(tmp_path):
    """symosc simulate aiauv --controller tpfl --scenario FILE.toml (the basso file with
    duration = 3 s): exit 0, the summary, contract-4 JSON and the start's m̌."""
    text = (floating_scenarios_dir() / "basso.toml").read_text().replace("duration = 600.0", "duration = 3.0")
    (tmp_path / "short.toml").write_text(text)
    result = subprocess.run([sys.executable, "-m", "symosc.cli", "simulate", "aiauv", "--controller", "tpfl",
                             "--scenario", str(tmp_path / "short.toml"), "--json", str(tmp_path / "r.json")],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "aiauv tpfl basso: 300 control steps" in result.stdout
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["duration"] == 3.0 and doc["control_dt"] == 0.01 and doc["dt"] == 0.01 and not doc["diverged"]
    assert [t["name"] for t in doc["tasks"]] == ["ee", "base", "joints"]
    assert doc["compatibility"]["m_check_start"] == [6, 3, 5] and doc["plant"] == "hydro"
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("speed = 0.0005", "sped = 0.0005"))
    result = subprocess.run([sys.executable, "-m", "symosc.cli", "simulate", "aiauv", "--controller", "tpfl",
                             "--scenario", str(bad)], capture_output=True, text=True, timeout=600)
    assert result.returncode == 2 and result.stderr.strip().count("\n") == 0
    assert "field reference.sped: unknown field" in result.stderr


def test_scenario_errors_name_the_field(robot):
    spec = dataclasses.replace(load_floating_scenario("basso"), bend=(1.0, 0.0))
    with pytest.raises(InputError, match=r"basso.toml: field start.bend: expected 8 values \(joint task 'joints'\)"):
        basso_setup(robot, spec)
    far = dataclasses.replace(load_floating_scenario("basso"), speed=0.01)  # start 3.5 m short of the reach
    with pytest.raises(InputError, match=r"the ee start distance 0.6 m .* is not reachable"):
        basso_setup(robot, far)
    with pytest.raises(InputError, match=r"^robot 'panda': the basso scenario needs a floating base"):
        basso_setup(load_robot("panda"), load_floating_scenario("basso"))
