"""The operator of admittance experiments (symosc.sim.operator, scenario table [operator]):
deterministic per seed, smooth, bounded, applied at the handle as J_handleᵀ w."""

from __future__ import annotations

import dataclasses
from pathlib import Path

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


# --- admittance closed loops ------------------------------------------------------------

#: The admittance paper's pan-tilt setup: M_a = 1, B_a = 140, K_a = 4000 (Section 4), the
#: inverse of model (9) as the force-to-joint map and (9) as the orientation model.
PANTILT_ADMITTANCE = Path(__file__).resolve().parents[1] / "data" / "pantilt_admittance.toml"


@pytest.fixture(scope="module")
def pantilt(tmp_path_factory):
    return load_robot("pantilt", config=PANTILT_ADMITTANCE)


def _zoh(M: float, B: float, K: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of x'' = (F − B x' − K x)/M: (A_d, b_d) from the augmented matrix exponential."""
    from scipy.linalg import expm

    augmented = np.zeros((3, 3))
    augmented[:2, :2] = [[0.0, 1.0], [-K / M, -B / M]]
    augmented[1, 2] = 1.0 / M
    E = expm(augmented * dt)
    return E[:2, :2], E[:2, 2]


def test_admittance_policy_threads_state_like_a_hand_rolled_loop(pantilt, tmp_path):
    """50 steps of AdmittancePolicy (adm_adaptive: filter state, q_ref, theta_hat) on seeded
    measurements against a loop written here: the filter in numpy (exact ZOH), the eq. (7)
    increments q_r = q_ref + S x_r, dq_r = S x_r / dt, ddq_r = S ẋ_r / dt, and the
    generated tau called with theta_hat_next fed back by hand."""
    from symosc.api import generate, load
    from symosc.sim.policies import AdmittancePolicy, make_policy

    controller = load(generate(pantilt, "adm_adaptive", out=tmp_path))
    policy = make_policy(controller, pantilt, 1e-3)
    assert isinstance(policy, AdmittancePolicy)
    dt, spec = 1e-3, pantilt.admittance
    S = np.asarray(spec.joint_map)
    Ad, bd = _zoh(1.0, 140.0, 4000.0, dt)
    axes = [SENSOR_AXES.index(a) for a in spec.axes]
    rng = np.random.default_rng(5)
    q0 = np.array([0.1, -0.2])
    x = np.zeros((2, 2))  # per axis (x_r, ẋ_r)
    q_ref = None  # the first measured q
    theta = np.asarray(next(e for e in controller.meta["functions"] if e["role"] == "regressor")["theta"])
    theta_start = theta.copy()
    worst = {"tau": 0.0, "q_r": 0.0, "dq_r": 0.0}
    for k in range(50):
        q, dq = q0 + 0.01 * rng.standard_normal(2), 0.1 * rng.standard_normal(2)
        wrench = rng.standard_normal(6) * [5, 5, 5, 2, 2, 2]
        out = policy(q=q, dq=dq, wrench=wrench, q_rest=pantilt.q_rest)
        q_ref = q.copy() if q_ref is None else q_ref
        x = np.array([Ad @ x[i] + bd * wrench[axes[i]] for i in range(2)])
        q_r, dq_r, ddq_r = q_ref + S @ x[:, 0], S @ x[:, 0] / dt, S @ x[:, 1] / dt
        mine = controller.tau(q=q, dq=dq, q_r=q_r, dq_r=dq_r, ddq_r=ddq_r, theta_hat=theta)
        theta, q_ref = mine["theta_hat_next"], q_r
        worst["tau"] = max(worst["tau"], np.max(np.abs(out["tau"] - mine["tau"])) / np.max(np.abs(mine["tau"])))
        worst["q_r"] = max(worst["q_r"], np.max(np.abs(out["signals"]["q_r"] - q_r)))
        worst["dq_r"] = max(worst["dq_r"], np.max(np.abs(out["signals"]["dq_r"] - dq_r)))
    assert worst["tau"] < 1e-9 and worst["q_r"] < 1e-12 and worst["dq_r"] < 1e-9, worst
    assert np.max(np.abs(policy.law_state["theta_hat"] - theta)) < 1e-9 * np.max(np.abs(theta))
    assert np.max(np.abs(theta - theta_start)) > 1e-4  # the estimate moved: the test is not vacuous
    assert np.max(np.abs(q_ref - q0)) > 1e-4


def test_adm_model_tracks_the_admittance_reference_with_known_dynamics(pantilt):
    """The admittance paper's best scenario (Fig. 7): known dynamics, no disturbance (the
    operator's wrench drives the sensor only). Model-based admittance control (16) on the
    pan-tilt with the Table 1 gains tracks q_r within 1e-5 rad (measured 2.8e-7 rad over
    8 s) while q_r moves by tenths of a rad."""
    from symosc.sim.run import simulate

    scenario = load_scenario("operator")
    scenario = dataclasses.replace(scenario, duration=4.0,
                                   operator=dataclasses.replace(scenario.operator, on_plant=False))
    result = simulate(pantilt, "adm_model", scenario)
    adm = result.metrics["admittance"]
    excursion = np.ptp(result.record.signals["q_r"], axis=0)
    assert not result.diverged and np.max(excursion) > 0.1
    assert adm["joints_rad"]["max"] < 1e-5 and adm["beta_rad"]["max"] < 1e-5
    assert result.record.wrench.shape == (4000, 6) and np.all(result.record.wrench[:, :4] == 0.0)
