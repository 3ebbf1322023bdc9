"""Closed-loop policies of the Vuong controllers: ct_joint through inverse kinematics,
mrosc with its outer loop at a lower rate than its inner loop."""

from __future__ import annotations

import numpy as np
import pytest

import symosc
from symosc.errors import InputError
from symosc.sim.policies import MultiRatePolicy, make_policy
from symosc.sim.run import simulate


@pytest.mark.parametrize("controller", ["ct_joint", "ct_task", "mrosc"])
def test_vuong_controllers_track_the_line_on_pa10(controller):
    result = simulate("pa10", controller, "line")
    task = result.metrics["tasks"][0]
    assert not result.diverged and result.metrics["saturation_count"] == 0
    assert task["rms_pos_m"] < 5e-5 and task["final_pos_m"] < 1e-5 and task["rms_ang_rad"] < 1e-4


def test_mrosc_outer_loop_runs_every_nth_step(tmp_path):
    robot = symosc.load_robot("pa10")
    controller = symosc.load(symosc.generate(robot, "mrosc", out=tmp_path))
    calls = {"outer": 0, "inner": 0}

    def counting(function, key):
        def call(**values):
            calls[key] += 1
            return function(**values)
        call.inputs = function.inputs
        return call

    policy = MultiRatePolicy(counting(controller.outer_loop, "outer"), counting(controller.inner_loop, "inner"),
                             dt=1e-3, outer_every=4)
    q, dq = robot.q_rest, np.zeros(robot.nv)
    data = robot.model.createData()
    import pinocchio as pin

    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.model.getFrameId("tool")]
    for _ in range(12):
        out = policy(q=q, dq=dq, x1_d=placement.translation, R1_d=placement.rotation)
    assert calls == {"outer": 3, "inner": 12}
    # At rest on the reference: q̈_d = 0 and the torque is the gravity compensation.
    g = pin.computeGeneralizedGravity(robot.model, data, q)
    assert np.abs(out["tau"] - g).max() < 1e-9 * np.abs(g).max()


def test_mrosc_outer_rate_is_configurable_and_checked():
    slow = simulate("pa10", "mrosc", "line", outer_dt=0.004)
    assert not slow.diverged and slow.metrics["tasks"][0]["final_pos_m"] < 1e-4
    with pytest.raises(InputError, match="not a multiple"):
        simulate("pa10", "mrosc", "line", outer_dt=0.0025)


def test_stateful_policy_refuses_the_null_space_probe():
    with pytest.raises(InputError, match="stateless"):
        simulate("pa10", "mrosc", "nullspace", probe_null_space=True)


def test_make_policy_picks_the_role(tmp_path):
    robot = symosc.load_robot("arm1")
    for controller, kind in (("osc", "SingleRatePolicy"), ("ct_joint", "JointReferencePolicy"),
                             ("mrosc", "MultiRatePolicy")):
        loaded = symosc.load(symosc.generate(robot, controller, out=tmp_path))
        assert type(make_policy(loaded, robot, 1e-3)).__name__ == kind
