"""symosc bench: structure of the results and the numerical agreement of the contenders.

Timings are measured, never asserted. The Pinocchio C++ baseline takes about a minute
and a half to build header-only (once: it is cached), so one slow test runs it on a pose
task (6 rows) and a position task (3 rows), for the torque and for every output of the
``opspace`` function.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from symosc.benchmarking.bench import OPSPACE_BASELINE, bench, format_table
from symosc.benchmarking.states import bench_states, flat_column_major, split_column_major
from symosc.benchmarking.pinocchio_cpp import BaselineUnavailable, model_text
from symosc.robot import load_robot


def test_bench_python_contenders_agree_with_symosc():
    result = bench("ur5", states=8, repeats=2, pinocchio_cpp=False)
    names = [row["name"] for row in result["rows"]]
    assert "symosc tau (C loop)" in names and "Pinocchio Python + numpy" in names
    assert any(name.startswith("symosc tau batch") for name in names)
    assert all(row["ns"] > 0 for row in result["rows"] if "overhead" not in row["name"])
    for key in ("pinocchio_python_tau_max_rel_err", "mujoco_numpy_tau_max_rel_err"):
        assert result["checks"][key] < 1e-10, key
    assert result["checks"]["symosc_python_tau_max_rel_err"] == 0.0
    assert not any(name.startswith("Pinocchio C++") for name in names) and format_table(result)


def test_bench_cli_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    command = [sys.executable, "-m", "symosc.cli", "bench", "arm1", "--controller", "osc", "--no-cpp",
               "--no-python", "--states", "4", "--repeats", "2", "--json", str(out)]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "arm1_osc" not in result.stderr
    assert "symosc tau (C loop)" in result.stdout
    data = json.loads(out.read_text())
    assert data["robot"] == "arm1" and data["nv"] == 1
    assert set(data["ratios"]) == {row["name"] for row in data["rows"]}


def test_bench_states_are_reproducible_and_well_conditioned():
    robot = load_robot("panda")
    entry = {"inputs": [{"name": "q", "shape": [7, 1]}, {"name": "R1_d", "shape": [3, 3]},
                        {"name": "kp1", "shape": [6, 1], "default": [1.0] * 6}]}
    a, b = bench_states(robot, entry, 6, seed=4), bench_states(robot, entry, 6, seed=4)
    np.testing.assert_array_equal(a["q"], b["q"])
    assert a["R1_d"].shape == (6, 3, 3)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", a["R1_d"], a["R1_d"]), np.broadcast_to(np.eye(3), (6, 3, 3)),
                               atol=1e-12)
    np.testing.assert_array_equal(a["kp1"][:, :, 0], np.ones((6, 6)))


def test_split_column_major_inverts_flat_column_major():
    rng = np.random.default_rng(3)
    ports = [{"name": "A", "shape": [3, 2]}, {"name": "v", "shape": [4, 1]}, {"name": "B", "shape": [2, 5]}]
    values = {p["name"]: rng.standard_normal((5, *p["shape"])) for p in ports}
    flat = flat_column_major(values, ports)
    assert flat.shape == (5, 6 + 4 + 10)
    np.testing.assert_array_equal(flat[:, :6], values["A"].transpose(0, 2, 1).reshape(5, 6))  # column-major
    back = split_column_major(flat, ports)
    for name, value in values.items():
        np.testing.assert_array_equal(back[name], value)


def test_baseline_model_file_describes_the_reduced_model():
    robot = load_robot("panda")
    lines = model_text(robot).splitlines()
    assert int(lines[0]) == robot.model.njoints - 1 == 7
    assert lines[-1].split()[0] == "6"  # pose task: six rows
    with pytest.raises(BaselineUnavailable):
        model_text(load_robot("tests/data/branchy.urdf", frame="left_tool"))  # continuous joints
    with pytest.raises(BaselineUnavailable):
        model_text(load_robot("pantilt"))  # Euler-angle task: not a log3 error


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda", "arm1"])
def test_pinocchio_cpp_baselines_compute_the_osc_torque_and_opspace(name):
    # The baseline's own passes (gravity from crba's data.Ag, dJ dq from nonLinearEffects'
    # a_gf, the tree-sparse U D U^T of M) against symosc's generated torque.
    # The opspace program: each of M, h, g, J, dJdq, Lambda, mu, p, Jbar, N1, N2, Jstack and
    # Jstack_inv against the generated opspace function.
    result = bench(name, states=16, repeats=2, python=False, batch=False, rounds=1)
    assert not result["notes"], result["notes"]
    assert result["checks"]["pinocchio_cpp_tau_max_rel_err"] < 1e-12
    assert result["checks"]["pinocchio_cpp_opspace_max_rel_err"] < 1e-12
    assert any(row["name"].startswith("Pinocchio C++") and row["ns"] > 0 for row in result["rows"])
    assert set(result["same_work_ratios"]) == {"symosc opspace (C loop)"}
    assert OPSPACE_BASELINE in format_table(result)
