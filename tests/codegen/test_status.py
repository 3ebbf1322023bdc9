"""The status bit field: non-finite inputs and outputs, rotation inputs (symosc.codegen.guard)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import symosc
from symosc.batch import BatchEvaluator
from symosc.codegen.guard import STATUS_BITS

NONFINITE = (np.nan, np.inf, -np.inf)


def _panda_inputs(robot):
    """A regular state and references near the current pose (status 0)."""
    return {"q": robot.q_rest.copy(), "dq": np.full(7, 0.1), "x1_d": np.array([0.35, 0.05, 0.5]),
            "R1_d": np.eye(3)}


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def test_status_bits_documented_in_meta_and_header(generated):
    controller = generated("panda")
    meta = controller.meta
    assert meta["status_bits"] == {str(v): text for v, text in STATUS_BITS.values()}
    header = (controller.folder / "panda_osc.h").read_text()
    for name, (value, _) in STATUS_BITS.items():
        assert f"#define SYMOSC_STATUS_{name} {value}" in header
    for function in meta["functions"]:
        assert "status" in [port["name"] for port in function["outputs"]], function["name"]


def test_non_finite_input_gives_zero_outputs_and_bit_1(generated):
    """NaN or ±inf in any entry of any input: every output 0, status = 2 (never a silent NaN)."""
    controller = generated("panda")
    robot = symosc.load_robot("panda")
    rng = np.random.default_rng(0)
    base = _panda_inputs(robot)
    regular = controller.tau(**base)
    assert regular["status"][0] == 0 and np.all(np.isfinite(regular["tau"])) and np.any(regular["tau"] != 0)
    ports = [p for p in controller.tau.inputs]
    for port in ports:
        for bad in NONFINITE:
            given = base[port["name"]] if port["name"] in base else np.reshape(port["default"], port["shape"], order="F")
            value = np.array(given, dtype=float)
            flat = value.reshape(-1)
            flat[rng.integers(flat.size)] = bad
            out = controller.tau(**{**base, port["name"]: value})
            assert out["status"][0] == 2, (port["name"], bad)
            assert np.all(out["tau"] == 0.0), (port["name"], bad)
    for bad in NONFINITE:
        q = robot.q_rest.copy()
        q[3] = bad
        ops = controller.opspace(q=q, dq=np.zeros(7))
        assert ops["status"][0] == 2
        assert all(np.all(value == 0.0) for name, value in ops.items() if name != "status")


def test_non_finite_output_from_finite_inputs_gives_bit_2(generated):
    """Gains of 1e308 overflow the torque to ±inf: outputs 0 and status = 4."""
    controller = generated("panda")
    robot = symosc.load_robot("panda")
    out = controller.tau(**_panda_inputs(robot), kp1=np.full(6, 1e308))
    assert out["status"][0] == 4 and np.all(out["tau"] == 0.0)
    huge = controller.tau(**{**_panda_inputs(robot), "dq": np.full(7, 1e6)})  # large but finite
    assert huge["status"][0] == 0 and np.all(np.isfinite(huge["tau"]))


def test_rotation_input_that_is_not_a_rotation_sets_bit_3(generated):
    controller = generated("panda")
    robot = symosc.load_robot("panda")
    base = _panda_inputs(robot)
    R = _rotation([1, 2, 3], 0.4)
    assert controller.tau(**{**base, "R1_d": R})["status"][0] == 0
    noisy = R + 1e-8 * np.random.default_rng(1).standard_normal((3, 3))  # float32-grade noise: accepted
    assert controller.tau(**{**base, "R1_d": noisy})["status"][0] == 0
    for bad in (1.01 * R, R @ np.diag([1.0, 1.0, -1.0]), np.zeros((3, 3)), R + 1e-4):
        out = controller.tau(**{**base, "R1_d": bad})
        assert out["status"][0] == 8
        assert np.all(np.isfinite(out["tau"]))  # computed from R_d as given


def test_batch_applies_the_same_guard_bit_for_bit(generated):
    """Batches of regular, non-finite, overflowing and non-rotation states equal single calls."""
    controller = generated("panda")
    robot = symosc.load_robot("panda")
    rng = np.random.default_rng(2)
    count = 37  # not a multiple of the lane count
    Q = robot.q_rest + rng.uniform(-0.3, 0.3, (count, 7))
    DQ = rng.uniform(-1, 1, (count, 7))
    X = np.array([0.35, 0.05, 0.5]) + rng.uniform(-0.05, 0.05, (count, 3))
    R = np.stack([np.eye(3)] * count)
    KP = np.full((count, 6), 400.0)
    Q[3, 2], DQ[8, 0], X[20, 1], R[11, 0, 0] = np.nan, np.inf, -np.inf, np.nan
    KP[5] = 1e308
    R[30] = 1.1 * np.eye(3)
    batch = BatchEvaluator(controller, "tau")(q=Q, dq=DQ, x1_d=X, R1_d=R, kp1=KP)
    statuses = []
    for k in range(count):
        single = controller.tau(q=Q[k], dq=DQ[k], x1_d=X[k], R1_d=R[k], kp1=KP[k])
        assert np.array_equal(single["tau"].view(np.int64), batch["tau"][k].view(np.int64)), k
        assert single["status"][0] == batch["status"][k, 0], k
        statuses.append(int(single["status"][0]))
    assert statuses[3] == statuses[8] == statuses[20] == statuses[11] == 2
    assert statuses[5] == 4 and statuses[30] == 8
    assert sum(s == 0 for s in statuses) == count - 6


@pytest.mark.parametrize("controller_name", ["ct_joint", "mrosc", "ct_task"])
def test_every_controller_function_is_guarded(tmp_path, controller_name):
    """Every function of every controller flags a non-finite q and zeroes its outputs."""
    folder = symosc.generate("arm1", controller_name, out=tmp_path)
    controller = symosc.load(folder)
    meta = json.loads((folder / "meta.json").read_text())
    for function in controller.functions.values():
        inputs = {p["name"]: np.ones(p["shape"]) * 0.3 for p in function.inputs if "default" not in p}
        regular = function(**inputs)
        assert regular["status"][0] in (0, 1)
        out = function(**{**inputs, "q": np.array([np.nan])})
        assert out["status"][0] == 2, function.name
        assert all(np.all(v == 0.0) for k, v in out.items() if k != "status"), function.name
    assert all("status" in [p["name"] for p in f["outputs"]] for f in meta["functions"])
