"""The operator of admittance experiments (symosc.sim.operator, scenario table [operator]):
deterministic per seed, smooth, bounded, applied at the handle as J_handleᵀ w."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from symosc.errors import InputError
from symosc.robot import load_robot
from symosc.sim.loop import _wrench_at_body
from symosc.sim.operator import operator_wrench
from symosc.sim.plant import PlantOptions, build_plant, frame_site
from symosc.sim.scenario import SENSOR_AXES, OperatorSpec, load_scenario, parse_scenario

SPEC = OperatorSpec(amplitude=(4.0, 0.0, 2.0, 1.0, 3.0, 0.5), band=(0.2, 0.9), components=4, ramp_time=0.5, seed=7)


def test_wrench_is_deterministic_per_seed_and_axes_are_independent():
    robot = load_robot("panda")  # no [admittance]: every axis with an amplitude is driven
    times = np.linspace(0.0, 5.0, 501)
    first = np.array([operator_wrench(SPEC, robot)(t) for t in times])
    again = np.array([operator_wrench(SPEC, robot)(t) for t in times])
    other = np.array([operator_wrench(dataclasses.replace(SPEC, seed=8), robot)(t) for t in times])
    assert np.array_equal(first, again)
    assert np.max(np.abs(first - other)) > 0.1
    assert np.all(first[:, 1] == 0.0)  # f_y has no amplitude
    # Dropping one axis leaves the others' signals bit-identical (all six axes are drawn).
    fewer = dataclasses.replace(SPEC, amplitude=(0.0,) + SPEC.amplitude[1:])
    reduced = np.array([operator_wrench(fewer, robot)(t) for t in times])
    assert np.array_equal(reduced[:, 1:], first[:, 1:]) and np.all(reduced[:, 0] == 0.0)


def test_wrench_is_bounded_smooth_and_ramped_in():
    """|w_a| ≤ A_a, w(0) = 0, and every finite-difference slope is below the documented
    derivative bound (mean value theorem: |Δw/Δt| = |ẇ(ξ)|)."""
    wrench = operator_wrench(SPEC, load_robot("panda"))
    times = np.linspace(0.0, 6.0, 60_001)
    values = np.array([wrench(t) for t in times])
    amplitude = np.asarray(SPEC.amplitude)
    assert np.all(values[0] == 0.0)
    assert np.all(np.abs(values) <= amplitude + 1e-12)
    slopes = np.abs(np.diff(values, axis=0)) / np.diff(times)[:, None]
    bound = wrench.rate_bound()
    assert np.all(slopes.max(axis=0) <= bound)
    driven = amplitude > 0
    assert np.all(slopes.max(axis=0)[driven] > 0.2 * bound[driven])  # the bound is not vacuous
    assert np.all(np.abs(values[times >= 1.0]).max(axis=0)[driven] > 0.3 * amplitude[driven])
    assert np.all(wrench.frequency >= 0.2) and np.all(wrench.frequency <= 0.9)


def test_sensor_reads_the_wrench_with_seeded_noise():
    noisy = operator_wrench(dataclasses.replace(SPEC, force_noise_std=0.5, torque_noise_std=0.05),
                            load_robot("panda"))
    ideal = operator_wrench(SPEC, load_robot("panda"))
    times = np.arange(2000) * 1e-3
    a, b = noisy.sensor(), noisy.sensor()
    readings = np.array([a.read(t) for t in times])
    assert np.array_equal(readings, np.array([b.read(t) for t in times]))
    noise = readings - np.array([ideal(t) for t in times])
    assert np.std(noise[:, :3]) == pytest.approx(0.5, rel=0.05)
    assert np.std(noise[:, 3:]) == pytest.approx(0.05, rel=0.05)
    assert np.array_equal(np.array([ideal.sensor().read(t) for t in times[:50]]),
                          np.array([ideal(t) for t in times[:50]]))


@pytest.mark.parametrize("name", ["pantilt", "exo4", "panda"])
def test_wrench_at_the_handle_is_J_transpose_w(name):
    """The loop's xfrc_applied row of a wrench at the handle site changes MuJoCo's smooth
    generalised force (mj_forward's qfrc_smooth) by J(q)ᵀ w, J Pinocchio's frame Jacobian at
    the frame origin in world axes."""
    robot = load_robot(name)
    frame = getattr(robot, "admittance", None)
    frame = frame.handle if frame is not None else robot.tasks[0].frame
    plant = build_plant(robot.model, PlantOptions())
    site = frame_site(plant, frame)
    body = int(plant.site_bodyid[site])
    data, rng = mujoco.MjData(plant), np.random.default_rng(3)
    pdata = robot.model.createData()
    low, high = np.maximum(robot.model.lowerPositionLimit, -3), np.minimum(robot.model.upperPositionLimit, 3)
    worst = 0.0
    for _ in range(10):
        q, w = rng.uniform(low, high), rng.standard_normal(6) * [5, 5, 5, 1, 1, 1]
        data.qpos[:], data.qvel[:] = q, rng.standard_normal(plant.nv)  # revolute joints: qpos = q
        data.xfrc_applied[:] = 0.0
        mujoco.mj_forward(plant, data)
        free = data.qfrc_smooth.copy()
        data.xfrc_applied[body] = _wrench_at_body(data, site, body, w)
        mujoco.mj_forward(plant, data)
        J = pin.computeFrameJacobian(robot.model, pdata, q, robot.model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
        expected = J.T @ w
        worst = max(worst, np.linalg.norm(data.qfrc_smooth - free - expected) / np.linalg.norm(expected))
    assert worst < 1e-12


def test_operator_table_is_parsed_and_checked():
    scenario = load_scenario("operator")
    assert scenario.operator is not None and scenario.operator.seed == 11
    assert dict(zip(SENSOR_AXES, scenario.operator.amplitude))["tau_y"] == 3.0
    base = {"reference": {"type": "hold"}, "operator": {"amplitude": {"tau_y": 1.0}}}
    for table, message in [({"amplitude": {"tau_w": 1.0}}, "field operator.amplitude.tau_w: unknown sensor axis"),
                           ({"amplitude": {"tau_y": -1.0}}, "field operator.amplitude.tau_y: must be >= 0"),
                           ({"band": [0.5, 0.1]}, "field operator.band: expected 0 < low <= high"),
                           ({"components": 0}, "field operator.components: must be >= 1"),
                           ({"ramp": 1.0}, "field operator.ramp: unknown field")]:
        with pytest.raises(InputError) as error:
            parse_scenario({**base, "operator": {**base["operator"], **table}}, "s.toml", "s")
        assert message in str(error.value) and "\n" not in str(error.value)
