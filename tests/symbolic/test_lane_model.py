"""Lock-step builds of mirrored subtrees (symosc.symbolic.lanes) against Pinocchio."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from conftest import DATA, frame_tasks, pinocchio_quantities, random_state
from symosc.benchmarking.states import talos_robot
from symosc.robot import load_robot
from symosc.symbolic import symbolic_model
from symosc.symbolic.lanes import lane_pairs
from test_model import load, relative


def _names(model, pairs):
    return [(model.names[a], model.names[b]) for a, b in pairs]


def test_g1_arms_pair_joint_by_joint():
    model = load_robot("g1_upper").model
    pairs = _names(model, lane_pairs(model))
    assert len(pairs) == 7
    assert all(a.startswith("left_") and b == "right_" + a.removeprefix("left_") for a, b in pairs)


def test_talos_pairs_legs_and_arms_and_serial_robots_nothing():
    model = talos_robot().model
    pairs = _names(model, lane_pairs(model))
    assert len(pairs) == 14  # 6 leg joints and 8 arm joints (7 + gripper)
    assert all(a.replace("left", "right") == b for a, b in pairs)
    assert lane_pairs(load_robot("panda").model) == ()
    # Two arms of different shapes (revolute-unaligned + prismatic vs RX + RZ) do not pair.
    assert lane_pairs(pin.buildModelFromUrdf(str(DATA / "branchy.urdf"))) == ()


def test_only_differing_constants_become_symbols_with_their_values():
    robot = load_robot("g1_upper")
    model = robot.model
    lanes = symbolic_model(robot, lanes=True).lanes
    values = dict((symbol.element_hash(), value) for symbol, value in lanes.parameters)
    assert len(lanes.parameters) == 2 * (len(lanes.seeds) - 2 * 7)  # the 7 q and 7 dq seeds aside
    constants = [(a, b) for a, b in lanes.seeds if a.element_hash() in values]
    for a, b in constants:
        assert values[a.element_hash()] != values[b.element_hash()]
    # The shoulders' placements differ only in y (mirrored): x and z stay numeric.
    left, right = model.jointPlacements[4].translation, model.jointPlacements[11].translation
    assert left[0] == right[0] and left[2] == right[2] and left[1] != right[1]
    lane_values = sorted(v for v in values.values())
    assert left[1] in lane_values and right[1] in lane_values


@pytest.mark.parametrize("name,options", [("g1_upper", {}), ("g1_full", {})])
def test_lock_step_model_matches_pinocchio(name, options):
    """M, h, g, J, J̇q̇ of the lock-step build, parameters set to their values."""
    robot = load(name, options)
    sym = symbolic_model(robot, lanes=True)
    assert sym.lanes is not None
    parameters = ca.vertcat(*[symbol for symbol, _ in sym.lanes.parameters])
    values = np.array([value for _, value in sym.lanes.parameters])
    frames = frame_tasks(robot)
    outputs = [sym.M, sym.h, sym.g]
    for frame in frames:
        outputs += [sym.frame_jacobian(frame), sym.frame_dJdq(frame)]
    function = ca.Function("lanes", [sym.q, sym.dq, parameters], outputs)
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(50):
        q, v = random_state(robot.model, rng)
        out = [np.array(x) for x in function(q, v, values)]
        ref = pinocchio_quantities(robot.model, q, v, frames)
        expected = [ref["M"], ref["h"], ref["g"]]
        for k, _ in enumerate(frames):
            expected += [ref["J"][k], ref["dJdq"][k]]
        for a, b in zip(out, expected):
            worst = max(worst, relative(a.reshape(np.shape(b)), b))
    assert worst < 1e-10
