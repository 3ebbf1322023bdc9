"""ct_joint (Vuong eq. 6), ct_task (eq. 7) and mrosc (eqs. 25-32) against numpy on Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import symosc
from conftest import frame_tasks, pinocchio_quantities, random_state, task_matrices
from controllers.test_osc import random_inputs, reference_torque
from symosc.errors import InputError
from symosc.robot import load_robot


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("vuong")


@pytest.mark.parametrize("name", ["pa10", "arm1", "panda"])
def test_ct_joint_matches_eq6(name, out_dir):
    robot = load_robot(name)
    controller = symosc.load(symosc.generate(robot, "ct_joint", out=out_dir))
    rng = np.random.default_rng(21)
    for _ in range(100):
        q, v = random_state(robot.model, rng)
        q_d, dq_d, ddq_d = q + 0.1 * rng.standard_normal(robot.nq), rng.standard_normal(robot.nv), rng.standard_normal(robot.nv)
        kp, kd = rng.uniform(10, 1000, robot.nv), rng.uniform(1, 60, robot.nv)
        tau = controller.tau(q=q, dq=v, q_d=q_d, dq_d=dq_d, ddq_d=ddq_d, kp=kp, kd=kd)["tau"]
        ref = pinocchio_quantities(robot.model, q, v, [])
        expected = ref["M"] @ (ddq_d + kd * (dq_d - v) + kp * (q_d - q)) + ref["h"]
        assert np.abs(tau - expected).max() <= 1e-9 * max(1.0, np.abs(expected).max())


@pytest.mark.parametrize("name", ["arm1", "pa10", "ur5"])
def test_ct_task_matches_eq7_with_damped_null_space(name, out_dir):
    robot = load_robot(name)
    controller = symosc.load(symosc.generate(robot, "ct_task", out=out_dir))
    rng = np.random.default_rng(22)
    checked = 0
    for _ in range(100):
        q, v = random_state(robot.model, rng)
        inputs = random_inputs(robot, q, rng)
        inputs.update(kp_null=np.zeros(robot.nv), q_rest=np.zeros(robot.nq))
        expected, condition = reference_torque(robot, q, v, inputs)
        kwargs = {k: x for k, x in inputs.items() if k not in ("kp_null", "q_rest")}
        tau = controller.tau(q=q, dq=v, **kwargs)["tau"]
        if condition < 50:
            checked += 1
            assert np.abs(tau - expected).max() <= 1e-9 * max(1.0, np.abs(expected).max())
    assert checked >= 50


def test_mrosc_outer_and_inner_loops_match_eqs_25_to_30(out_dir):
    robot = load_robot("pa10")
    controller = symosc.load(symosc.generate(robot, "mrosc", out=out_dir))
    assert set(controller.roles) == {"outer_loop", "inner_loop", "opspace"}
    rng = np.random.default_rng(23)
    checked = 0
    for _ in range(100):
        q, v = random_state(robot.model, rng)
        inputs = random_inputs(robot, q, rng)
        outer = controller.outer_loop(q=q, dq=v, **inputs)
        ref = pinocchio_quantities(robot.model, q, v, frame_tasks(robot))
        (J,), (dJdq,) = task_matrices(robot, ref)
        M, Minv = ref["M"], np.linalg.inv(ref["M"])
        if np.linalg.cond(J) > 50:
            continue
        checked += 1
        placement = ref["placement"][0]
        error = np.concatenate([inputs["x1_d"] - placement.translation,
                                pin.log3(inputs["R1_d"] @ placement.rotation.T)])
        u = inputs["a1_d"] + inputs["kd1"] * (inputs["v1_d"] - J @ v) + inputs["kp1"] * error
        Jhat = Minv @ J.T @ np.linalg.inv(J @ Minv @ J.T)  # eq. (27)
        tau_null = -inputs["kd_null"] * v - inputs["kp_null"] * (q - inputs["q_rest"])
        ddq_d = Jhat @ (u - dJdq) + (np.eye(robot.nv) - Jhat @ J) @ Minv @ tau_null  # eq. (25)
        assert np.abs(outer["ddq_d"] - ddq_d).max() <= 1e-9 * max(1.0, np.abs(ddq_d).max())
        # The commanded joint acceleration realises the task command exactly: J q̈_d + J̇q̇ = u.
        assert np.abs(J @ outer["ddq_d"] + dJdq - u).max() <= 1e-8 * max(1.0, np.abs(u).max())
        elapsed, z = 0.002, rng.standard_normal(robot.nv)
        K, K_I, fv, fc = (rng.uniform(1, 100, robot.nv) for _ in range(4))
        inner = controller.inner_loop(q=q, dq=v, ddq_d=outer["ddq_d"], dq_d0=outer["dq_d0"], elapsed=elapsed,
                                      z=z, K=K, K_I=K_I, dt=1e-3, fv_hat=fv, fc_hat=fc)
        dq_d = v + elapsed * ddq_d  # eq. (30)
        expected = M @ (ddq_d + K * (dq_d - v) + K_I * z) + ref["h"] + fv * v + fc * np.tanh(v / 0.01)  # (28-29)
        assert np.abs(inner["tau"] - expected).max() <= 1e-9 * max(1.0, np.abs(expected).max())
        assert np.abs(inner["z_next"] - (z + 1e-3 * (dq_d - v))).max() < 1e-12
    assert checked >= 50


def test_mrosc_refuses_several_tasks():
    from conftest import DATA

    with pytest.raises(InputError, match="exactly one task"):
        symosc.generate(load_robot("panda", config=DATA / "panda_split_tasks.toml"), "mrosc", build=False)
