"""Closed-loop MuJoCo runs of generated controllers (issue 3 acceptance), fixed seeds.

Every controller folder is generated once per session into a temporary folder (the
compiled libraries are cached by symosc). Wall time is printed, never asserted
(benchmarks/simulate_line.py measures it).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.errors import InputError
from symosc.robot import Task
from symosc.sim.perturb import perturb_robot
from symosc.sim.run import simulate

CONTRACT_FIELDS = {"robot", "controller", "scenario", "dt", "control_dt", "duration", "diverged",
                   "max_abs_tau", "tasks"}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """``folder(robot)`` → generated ``osc`` folder of a RobotModel or built-in name, once per module."""
    out = tmp_path_factory.mktemp("sim_generated")
    cache = {}

    def get(robot):
        model = robot if not isinstance(robot, str) else symosc.load_robot(robot)
        key = (model.name, model.source_sha256, tuple(t.name for t in model.tasks))
        if key not in cache:
            cache[key] = symosc.generate(model, "osc", out=out)
        return cache[key]

    return get


def task(result, index=0):
    return result.metrics["tasks"][index]


def test_panda_line_exact_model(folder, tmp_path):
    result = simulate("panda", "osc", "line", folder=folder("panda"), json_path=tmp_path / "line.json",
                      plot_path=tmp_path / "line.png")
    print("\n" + result.summary())
    ee = task(result)
    assert not result.diverged
    assert ee["rms_pos_m"] < 0.5e-3 and ee["final_pos_m"] < 0.1e-3
    assert ee["rms_ang_rad"] < 1e-3
    assert result.metrics["saturation_count"] == 0
    assert result.metrics["steps"] == 2500 and result.metrics["simulated_time"] == pytest.approx(2.5)
    # the end effector really moved 0.2 m along base y
    assert (tmp_path / "line.png").stat().st_size > 10_000
    doc = json.loads((tmp_path / "line.json").read_text())
    assert CONTRACT_FIELDS <= set(doc)
    assert set(doc["tasks"][0]) == {"name", "rms_pos_m", "max_pos_m", "final_pos_m",
                                    "rms_ang_rad", "max_ang_rad", "final_ang_rad"}


def test_dynamic_consistency_in_closed_loop(folder):
    """Task reference fixed, posture reference oscillating: the null-space torque's task
    acceleration, ‖J Δq̈‖ / (σ_max(J) ‖Δq̈‖) from MuJoCo's qacc, stays below 1e-8."""
    result = simulate("panda", "osc", "nullspace", folder=folder("panda"), probe_null_space=True)
    ns = result.metrics["null_space"]
    print("\n" + result.summary(), "\n", {k: v for k, v in ns.items() if k != "definition"})
    assert ns["resolved_steps"] > 0.8 * result.metrics["steps"]
    assert ns["max_ratio"] < 1e-8
    assert ns["max_joint_acc"] > 0.5  # the null-space torque really accelerates the joints
    assert result.metrics["posture"]["max_rad"] > 0.3  # and the posture reference really moved
    assert task(result)["max_pos_m"] < 1e-5 and task(result)["max_ang_rad"] < 1e-5


def test_null_space_probe_detects_an_inconsistent_projector(folder):
    """Negative control: adding the posture torque unprojected must show up in the probe."""
    robot = symosc.load_robot("panda")
    generated = symosc.load(folder("panda")).tau
    def leaky(**inputs):
        out = generated(**inputs)
        if np.any(inputs.get("kp_null", 1.0)):  # the probe's τ_0 call zeroes kp_null
            error = pin.difference(robot.model, inputs["q_rest"], inputs["q"])
            out["tau"] = out["tau"] - 0.1 * robot.posture_kp * error
        return out

    from symosc.sim.loop import LoopOptions, run_loop
    from symosc.sim.metrics import summarize
    from symosc.sim.plant import build_plant
    from symosc.sim.scenario import load_scenario
    from symosc.sim.trajectory import build_references

    scenario = load_scenario("nullspace")
    plant = build_plant(robot.model)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_start)
    placement = data.oMf[robot.model.getFrameId(robot.tasks[0].frame)]
    refs = build_references(robot, scenario, [(placement.translation, placement.rotation)], robot.q_start)
    record = run_loop(robot, plant, leaky, refs, LoopOptions(duration=1.0, control_dt=1e-3, probe_null_space=True))
    doc = summarize(robot, record, controller="leaky", scenario="nullspace", duration=1.0)
    assert doc["null_space"]["max_ratio"] > 1e-3


@pytest.mark.parametrize("robot, scenario", [("panda", "line"), ("panda", "sine"), ("panda", "push"),
                                             ("ur5", "hold"), ("pantilt", "sine"), ("exo4", "hold"),
                                             ("orient5", "sine"), ("arm1", "line")])
def test_generated_torque_equals_numpy_reference(folder, robot, scenario):
    """Generated C vs numpy on MuJoCo's M, bias, Jacobians, J̇q̇, every step of a run."""
    result = simulate(robot, "osc", scenario, folder=folder(robot), compare_reference=True)
    agreement = result.metrics["reference_agreement"]
    print(f"\n{robot} {scenario}: max relative torque difference {agreement['max_rel_tau_diff']:.3g}")
    assert not result.diverged
    assert agreement["max_rel_tau_diff"] < 1e-8


@pytest.mark.slow
def test_generated_torque_equals_numpy_reference_three_priorities(folder):
    """g1_upper with three tasks (pose, position, joints): the task-priority recursion."""
    g1 = symosc.load_robot("g1_upper")
    waist = tuple(g1.model.idx_vs[g1.model.getJointId(n)] for n in ("waist_yaw_joint", "waist_roll_joint"))
    tasks = (g1.tasks[0], Task("right_hand", "position", "right_rubber_hand", (0, 1, 2), (100.0,) * 3, (20.0,) * 3),
             Task("waist", "joints", "", waist, (50.0, 50.0), (14.0, 14.0)))
    robot = dataclasses.replace(g1, name="g1_three", tasks=tasks)
    result = simulate(robot, "osc", "sine", folder=folder(robot), compare_reference=True)
    agreement = result.metrics["reference_agreement"]
    print(f"\ng1 three tasks: max relative torque difference {agreement['max_rel_tau_diff']:.3g}")
    assert agreement["max_rel_tau_diff"] < 1e-8


@pytest.mark.parametrize("robot", ["ur5", "pa10", "g1_upper"])
def test_other_robots_converge(folder, robot):
    """With their robot.toml gains (g1_upper: posture gains scaled by each joint's inertia,
    since uniform kd = 2 N·m·s/rad is unstable at 1 kHz on its 4e-4 kg·m² wrists)."""
    model = symosc.load_robot(robot)
    for scenario in ("line", "hold"):
        result = simulate(model, "osc", scenario, folder=folder(robot))
        print("\n" + result.summary())
        ee = task(result)
        assert not result.diverged
        assert ee["final_pos_m"] < 1e-4 and ee["final_ang_rad"] < 1e-3
        assert result.metrics["saturation_count"] == 0


def test_panda_with_30_percent_mass_error_converges_degraded_but_bounded(folder, tmp_path):
    nominal = symosc.load_robot("panda")
    exact = simulate(nominal, "osc", "line", folder=folder(nominal))
    path = tmp_path / "merr.json"
    results = []
    for seed in (0, 1, 2):
        perturbed = perturb_robot(nominal, scale=0.3, seed=seed)
        result = simulate(nominal, "osc", "line", model_error=0.3, seed=seed, folder=folder(perturbed),
                          json_path=path)
        print("\n" + result.summary())
        ee = task(result)
        assert not result.diverged and result.metrics["saturation_count"] == 0
        assert ee["rms_pos_m"] > 10 * task(exact)["rms_pos_m"]  # degraded ...
        assert ee["max_pos_m"] < 0.01 and ee["final_pos_m"] < 0.01  # ... but bounded (no integral action)
        assert ee["max_ang_rad"] < 0.05
        results.append(result)
    doc = json.loads(path.read_text())
    assert doc["model_error"]["scale"] == 0.3 and doc["model_error"]["seed"] == 2
    assert all(0.7 <= f <= 1.3 for f in doc["model_error"]["factors"].values())
    with pytest.raises(InputError, match="generated for robot"):  # a nominal folder is refused
        simulate(nominal, "osc", "line", model_error=0.3, folder=folder(nominal))


def test_push_deflection_matches_task_compliance(folder):
    """During the push the exact-model OSC is a task-space spring: x − x_d = Λ⁻¹ F / kp."""
    robot = symosc.load_robot("panda")
    result = simulate(robot, "osc", "push", folder=folder(robot))
    record = result.record
    k = int(round(0.999 / robot.control_dt))  # end of the [0.5, 1.0) s window, settled
    opspace = symosc.load(folder(robot)).opspace(q=record.q[k], dq=np.zeros(robot.nv))
    expected = -np.linalg.solve(opspace["Lambda1"], np.r_[0.0, 10.0, 0.0, 0.0, 0.0, 0.0]) / 400.0
    np.testing.assert_allclose(record.task_errors[0][k], expected, rtol=0, atol=2e-3 * np.abs(expected).max())
    assert task(result)["final_pos_m"] < 1e-5  # recovers after the push


def test_noise_delay_friction_and_reproducibility(folder, tmp_path):
    robot = symosc.load_robot("panda")
    scenario = tmp_path / "rough.toml"
    scenario.write_text("""
duration = 2.5
delay_steps = 1
[reference]
type = "line"
position = [0.0, 0.2, 0.0]
move_time = 2.0
[noise]
q_std = 1e-5
dq_std = 1e-4
seed = 7
[plant]
joint_damping = 0.1
joint_frictionloss = 0.05
""")
    first = simulate(robot, "osc", scenario, folder=folder(robot))
    second = simulate(robot, "osc", scenario, folder=folder(robot))
    print("\n" + first.summary())
    np.testing.assert_array_equal(first.record.tau, second.record.tau)  # seeded
    np.testing.assert_array_equal(first.record.tau[1:], first.record.tau_cmd[:-1])  # one-step delay
    assert not first.diverged
    assert task(first)["rms_pos_m"] > 1e-5 and task(first)["final_pos_m"] < 5e-3


def test_saturation_is_counted_and_applied(folder):
    robot = symosc.load_robot("panda")
    weak = dataclasses.replace(robot, effort_limits=np.full(robot.nv, 15.0))
    result = simulate(weak, "osc", "hold", folder=folder(robot))
    print("\n" + result.summary())
    assert result.metrics["saturation_count"] > 0 and result.metrics["max_abs_tau"] <= 15.0
    assert np.max(np.abs(result.record.tau_cmd)) > 15.0


def test_divergence_stops_early(folder):
    # kd·control_dt = 4 > 2: the discrete-time task loop is unstable.
    result = simulate("panda", "osc", "hold", folder=folder("panda"), gains={"kp1": 4e6, "kd1": 4e3})
    print("\n" + result.summary())
    assert result.diverged and result.metrics["simulated_time"] < 2.0  # stopped before the end
    assert result.metrics["diverged_reason"]


def test_bad_inputs_are_input_errors(folder):
    with pytest.raises(InputError, match="unknown scenario"):
        simulate("panda", scenario="zigzag", folder=folder("panda"))
    with pytest.raises(InputError, match="unknown gain"):
        simulate("panda", folder=folder("panda"), gains={"kp9": 1.0})
    with pytest.raises(InputError, match="implementation"):
        simulate("panda", implementation="fortran")


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "symosc.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_simulate(tmp_path):
    result = _cli("simulate", "panda", "--controller", "osc", "--json", "out.json", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "task ee" in result.stdout and "diverged: no" in result.stdout
    doc = json.loads((tmp_path / "out.json").read_text())
    assert CONTRACT_FIELDS <= set(doc) and doc["scenario"] == "line" and doc["diverged"] is False
    assert doc["tasks"][0]["final_pos_m"] < 1e-4
    bad = _cli("simulate", "panda", "--scenario", "zigzag", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "zigzag" in bad.stderr
    shove = tmp_path / "shove.toml"
    shove.write_text('[reference]\ntype = "hold"\n[wrench]\nforce = [0, 5000, 0]\nstart = 0.0\nend = 1.0\n')
    diverged = _cli("simulate", "panda", "--scenario", str(shove), "--mass-error", "0.2", "--seed", "3",
                    "--plot", "shove.png", cwd=tmp_path)
    assert diverged.returncode == 1, diverged.stderr
    assert "diverged: yes" in diverged.stdout and (tmp_path / "shove.png").is_file()
