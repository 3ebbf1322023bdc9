"""``symosc verify --controller tpfl``: Basso & Pettersen's linearizability conditions on aiauv.

Oracles: σ of N_i J_iᵀ from the stacked-task projector N = I − Jᵀ J̄ᵀ, J̄ = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹
(Basso eqs. 15-16 with J the higher-priority Jacobians stacked; equal to the recursion (19)
for compatible tasks) with numpy's explicit inverse of M = CRBA + added mass and Pinocchio's
world-axes frame Jacobians (σ is invariant to the row rotations of the task errors); the
kinematics of the straight chain (every joint axis ⟂ the body axis x: no joint moves the tip
along x relative to the base, so with the end effector held the base cannot move in x);
the rank–nullity count n − m_1 − m_2 of the joint task; Vuong's closed form w_max T = 1 of the
λ = 1 mode; the quadratic formula for eq. (100); the CLI's exit codes and JSON.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from symosc.errors import InputError
from symosc.gains.basso import tpfl_gains, verify_tpfl
from symosc.gains.basso_samples import task_ranks
from symosc.gains.verify import verify
from symosc.hydro import hydro_forces, hydro_model
from symosc.robot import load_robot

DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def robot():
    return load_robot("aiauv")


def cli(*args):
    return subprocess.run([sys.executable, "-m", "symosc.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def random_states(robot, count, seed, straight=False):
    """Seeded free-flyer states: base position in a 2 m cube, uniform quaternion, joints in ±1.2 rad
    (0 if ``straight``)."""
    rng = np.random.default_rng(seed)
    qs = np.zeros((count, robot.nq))
    qs[:, :3] = rng.uniform(-1.0, 1.0, (count, 3))
    quaternion = rng.standard_normal((count, 4))
    qs[:, 3:7] = quaternion / np.linalg.norm(quaternion, axis=1, keepdims=True)
    qs[:, 7:] = 0.0 if straight else rng.uniform(-1.2, 1.2, (count, robot.nv - 6))
    return qs


def oracle_sigmas(robot, q):
    """σ(N_i J_iᵀ) of aiauv's three tasks from the stacked projectors (module docstring)."""
    model, nv = robot.model, robot.nv
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T + hydro_forces(hydro_model(robot), model, q, np.zeros(nv)).M_A
    M_inv = np.linalg.inv(M)
    J_ee = pin.computeFrameJacobian(model, data, q, model.getFrameId("ee"), pin.LOCAL_WORLD_ALIGNED)
    J_base = pin.computeFrameJacobian(model, data, q, model.getFrameId("base_link"), pin.LOCAL_WORLD_ALIGNED)[:3]
    J_joints = np.eye(nv)[6:]

    def projector(J):
        Jbar = M_inv @ J.T @ np.linalg.inv(J @ M_inv @ J.T)
        return np.eye(nv) - J.T @ Jbar.T

    P = [J_ee.T, projector(J_ee) @ J_base.T, projector(np.vstack([J_ee, J_base])) @ J_joints.T]
    return [np.linalg.svd(p, compute_uv=False) for p in P]


def test_aiauv_default_holds_at_start(robot):
    result = verify_tpfl(robot, samples=30, seed=3)
    assert result.all_hold
    start = result.condition("input_to_state_start")
    assert start.holds and start.details["m_check"] == robot.nv == 14  # Corollary 2: m̌ = n
    assert result.condition("controllable_start").holds
    # m = 6 + 3 + 8 = 17 > n = 14: Theorem 1's (69) cannot hold for all tasks, Theorem 2 not at all
    compatible = result.condition("compatible_start")
    assert not compatible.holds and not compatible.required
    assert not result.condition("input_to_state_full").holds
    # q_rest is the straight chain: the base loses x (module docstring), the joint task takes it
    table = {row["task"]: row for row in compatible.details["tasks"]}
    assert table["ee"]["m_check"] == 6 and table["base"]["m_check"] == 2 and table["joints"]["m_check"] == 6
    assert table["base"]["kept_rows"] == [1, 2]
    assert table["base"]["sigma"][-1] < 1e-12 < 0.1 < table["base"]["sigma"][-2]
    # every kept |R_kk| is far above the rank threshold and every dropped one far below
    for row in table.values():
        assert row["kept_over_threshold"] > 100
        assert row["dropped_over_threshold"] is None or row["dropped_over_threshold"] < 1e-9


def test_sigma_matches_explicit_inverse(robot):
    qs = random_states(robot, 4, seed=11)
    ranks = task_ranks(robot, qs, "test states")
    for s, q in enumerate(qs):
        expected = oracle_sigmas(robot, q)
        for i in range(3):
            np.testing.assert_allclose(ranks.sigma[i][s], expected[i], rtol=0, atol=1e-10 * expected[i][0])
        # generic bent states: tasks 1, 2 compatible, the joint task keeps n − m_1 − m_2 = 5 (rank–nullity)
        assert list(ranks.rank[s]) == [6, 3, 5]
        assert np.sum(expected[2] > 1e-8 * expected[2][0]) == 5


def test_constructed_losing_state_is_counted(robot):
    bent = random_states(robot, 3, seed=5)
    straight = random_states(robot, 1, seed=6, straight=True)
    qs = np.vstack([bent[:1], straight, bent[1:]])  # start bent, state 1 straight
    result = verify_tpfl(robot, ranks=task_ranks(robot, qs, "constructed"))
    sampled = result.condition("rank_sampled")
    assert not sampled.holds and sampled.margin == -1
    per_task = {row["task"]: row for row in sampled.details["per_task"]}
    assert per_task["base"]["states_losing_a_dimension"] == 1 and per_task["base"]["first_losing_states"] == [1]
    assert per_task["base"]["m_check_counts"] == {2: 1, 3: 3}
    assert per_task["ee"]["states_losing_a_dimension"] == per_task["joints"]["states_losing_a_dimension"] == 0
    assert per_task["base"]["sigma_min_state"] == 1 and per_task["base"]["sigma_min"] < 1e-12
    assert result.condition("input_to_state_sampled").holds  # the joint task takes the lost direction
    assert result.constants["sigma_min_base"].value == per_task["base"]["sigma_min"]
    assert result.all_hold


def test_discrete_limit_and_error_dynamics(robot):
    result = verify_tpfl(robot, samples=5)
    T = result.dt
    # K_p = 0.04 = w², K_d = 0.4 = 2w with w = 0.2: Vuong's λ = 1 limit w_max T = 1
    for name in ("ee", "base", "joints"):
        c = result.condition(f"discrete_{name}")
        assert c.holds and c.required
        assert c.details["bandwidth_scale_max"] == pytest.approx(1.0 / (0.2 * T), rel=1e-6)
    assert result.discrete["w_max"] == pytest.approx(1.0 / T, rel=1e-6)
    # s² + 0.4 s + 0.04 = (s + 0.2)²
    assert result.condition("error_dynamics_stable").details["max_real_part"] == pytest.approx(-0.2, rel=1e-6)
    bad = verify_tpfl(robot, gains={"Kp2": [0.04, -0.01, 0.04]}, samples=5)
    root = (-0.4 + np.sqrt(0.16 + 0.04)) / 2  # the unstable root of s² + 0.4 s − 0.01
    assert bad.condition("error_dynamics_stable").details["max_real_part"] == pytest.approx(root, rel=1e-9)
    assert not bad.condition("gains_positive").holds and not bad.all_hold
    fast = verify_tpfl(robot, gains={"Kp1": (1.2 / T) ** 2, "Kd1": 2 * 1.2 / T}, samples=5)
    assert not fast.condition("discrete_ee").holds and fast.condition("discrete_base").holds


@pytest.mark.parametrize("config, condition, named", [
    ("aiauv_tpfl_same_frame.toml", "controllable_start", "'ee_again'"),
    ("aiauv_tpfl_no_joint_task.toml", "input_to_state_start", "m̌ = 8 < n = 14"),
])
def test_incompatible_task_sets_exit_1(config, condition, named):
    run = cli("verify", "aiauv", "--controller", "tpfl", "--config", DATA / config)
    assert run.returncode == 1, run.stderr
    assert f"FAILS  {condition}" in run.stdout and named in run.stdout
    assert f"some required condition FAILS: {condition}" in run.stdout


def test_cli_json_contract(tmp_path):
    config = tmp_path / "tpfl.toml"
    config.write_text("[verify]\nsamples = 100\nseed = 2\n[gains]\nKd3 = 0.5\n")
    out, report = tmp_path / "v.json", tmp_path / "v.md"
    run = cli("verify", "aiauv", "--controller", "tpfl", "--config", config, "--json", out, "--report", report)
    assert run.returncode == 0, run.stderr
    data = json.loads(out.read_text())
    assert data["all_hold"] is True and data["controller"] == "tpfl"
    assert data["gains"]["Kd3"] == [0.5] * 8 and data["gains"]["Kp3"] == [0.04] * 8
    for constant in data["constants"].values():
        assert {"value", "how", "over", "samples"} <= set(constant) and constant["samples"] == 101
    ids = {c["id"] for c in data["conditions"]}
    assert {"compatible_start", "controllable_start", "input_to_state_start", "rank_sampled",
            "input_to_state_sampled", "gains_positive", "error_dynamics_stable", "discrete_ee"} <= ids
    for c in data["conditions"]:
        assert set(c) >= {"id", "source", "latex", "holds", "margin", "details"}
        assert "Basso" in c["source"]
    assert data["discrete"]["dt"] == 0.01 and data["discrete"]["w_max"] == pytest.approx(100.0, rel=1e-6)
    # the report's table carries the JSON's numbers
    text = report.read_text()
    assert "MIMO Feedback Linearization" in text and "Controllable dimensions" in text
    for row in next(c for c in data["conditions"] if c["id"] == "compatible_start")["details"]["tasks"]:
        assert f"| {row['task']} | {row['m']} | {row['m_check']} | {row['kept_rows']} |" in text


def test_bad_input_is_one_line(tmp_path, robot):
    config = tmp_path / "bad.toml"
    config.write_text("[gains]\nK1 = 1.0\n")
    run = cli("verify", "aiauv", "--controller", "tpfl", "--config", config)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "K1" in run.stderr and "bad.toml" in run.stderr
    with pytest.raises(InputError, match="field Kp1"):
        tpfl_gains(robot, {"Kp1": [1.0, 2.0]}, "x.toml")
    with pytest.raises(InputError, match="--mass-error"):
        verify(robot, "tpfl", mass_error=0.1, samples=5)
