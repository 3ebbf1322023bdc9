"""The four Wu laws (osf eqs. 8-9, hpdplus/hpdplus_eff eqs. 10a-e, pdmt eqs. 12-14) on a
second humanoid: the Talos upper body (18 DOF) with the hierarchy of
tests/data/talos_upper/robot.toml (left and right gripper poses, gaze, four joints). The
compiled ``tau`` of each law equals the numpy law of tests/wu_oracle.py to 1e-9 relative on
seeded states, with the mixed-sign random references, gains and τ_ext of test_wu."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import symosc
from conftest import DATA
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller
from symosc.controllers.wu import EXTERNAL_FORCE_LAWS, LAWS
from symosc.robot import load_robot
from wu_oracle import oracle, torque_error


@pytest.fixture(scope="module")
def robot():
    return load_robot(DATA / "talos_upper")


def test_hierarchy_is_square_and_well_conditioned(robot):
    """6 + 6 + 2 + 4 = 18 = nv; σ_min(J) at q_rest from numpy's SVD of Pinocchio's Jacobians."""
    assert [t.dim for t in robot.tasks] == [6, 6, 2, 4] and robot.nv == 18
    sigma = np.linalg.svd(oracle(robot, np.asarray(robot.q_rest))["J"], compute_uv=False)
    print("sigma_min", sigma[-1], "cond", sigma[0] / sigma[-1])
    assert sigma[-1] > 0.05 and sigma[0] / sigma[-1] < 100  # measured 0.084, cond 31


@pytest.mark.slow
@pytest.mark.parametrize("law", LAWS)
def test_compiled_torque_matches_numpy_law_on_talos(robot, law, tmp_path_factory):
    """Generated τ = numpy law to 1e-9 relative, 4 seeded states near q_rest (cond(J) < 1e3)."""
    spec = build_controller(robot, law)
    tau_only = dataclasses.replace(spec, functions=tuple(f for f in spec.functions if f.role == "tau"))
    controller = symosc.load(write_folder(render(tau_only), tmp_path_factory.mktemp(law) / robot.name / law))
    worst = torque_error(robot, controller, law, 4, 15, np.random.default_rng(41), EXTERNAL_FORCE_LAWS)
    print(law, worst)
    assert worst < 1e-9
