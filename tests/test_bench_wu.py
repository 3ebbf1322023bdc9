"""The Pinocchio C++ baseline of the Wu laws (``symosc bench g1_upper --controller osf|pdmt
--config robots/g1_upper/hierarchy.toml``): its torque against the generated ``tau`` and
the numpy laws of tests/wu_oracle.py, on g1_upper's four-level hierarchy.

Timings are measured, never asserted. The C++ program takes minutes to build header-only
(once: it is cached), so the torque checks are slow tests.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.benchmarking.pinocchio_cpp import BaselineUnavailable, render_baseline
from symosc.benchmarking.pinocchio_cpp_wu import (
    MAX_STACKED_COND, model_text, run_wu_baseline, stacked_jacobian, state_matrix, wu_states,
)
from symosc.benchmarking.states import relative_error
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller
from symosc.robot import load_robot

from wu_oracle import g1_hierarchy, numpy_law



@pytest.fixture(scope="module")
def robot():
    return g1_hierarchy()


def tau_entry(law: str) -> dict:
    """A meta.json-like entry of ``law``'s tau inputs (names, shapes, defaults)."""
    spec = build_controller(g1_hierarchy(), law)
    function = next(f for f in spec.functions if f.role == "tau")
    return {"inputs": [{"name": p.name, "shape": list(p.shape), **({"default": list(np.ravel(p.default, order="F"))}
                                                                   if p.default is not None else {})}
                       for p in function.inputs]}


def test_model_file_lists_the_levels(robot):
    lines = model_text(robot).splitlines()
    joints = int(lines[0])
    assert joints == robot.model.njoints - 1 == 17
    assert [float(x) for x in lines[joints + 1].split()] == list(robot.model.gravity.linear)
    assert int(lines[joints + 2]) == 4
    levels = lines[joints + 3:]
    assert [line.split()[0] for line in levels] == ["frame", "frame", "frame", "joints"]
    assert levels[2].split()[-4:] == ["3", "0", "1", "5"]  # torso: x, y and yaw rows
    columns = [robot.model.joints[robot.model.getJointId(name)].idx_v
               for name in ("left_shoulder_roll_joint", "right_shoulder_roll_joint")]
    assert levels[3].split() == ["joints", "2", *map(str, columns)]
    with pytest.raises(BaselineUnavailable):
        model_text(load_robot("tests/data/branchy.urdf", frame="left_tool"))  # continuous joints: nq != nv


def test_states_are_seeded_well_conditioned_and_laid_out(robot):
    entry = tau_entry("pdmt")
    a, b = wu_states(robot, entry, 6, seed=3), wu_states(robot, entry, 6, seed=3)
    np.testing.assert_array_equal(a["q"], b["q"])
    np.testing.assert_array_equal(a["tau_ext"], b["tau_ext"])
    assert np.all(np.abs(a["tau_ext"]) > 0) and np.max(np.abs(a["tau_ext"])) <= 5.0
    data = robot.model.createData()
    for q in a["q"][:, :, 0]:
        J = stacked_jacobian(robot, data, q)
        assert np.linalg.cond(J) < MAX_STACKED_COND
        pin.computeJointJacobians(robot.model, data, q)
        J1 = pin.getFrameJacobian(robot.model, data, robot.model.getFrameId(robot.tasks[0].frame),
                                  pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_array_equal(J[:6], J1)
    np.testing.assert_array_equal(a["K1"][0, :, 0], [900.0] * 3 + [150.0] * 3)  # Wu Table I defaults
    flat = state_matrix(robot, "pdmt", a)
    # q, dq, tau_ext; L1, L2: x, R, v, a, K, zeta, D; L3 (pose rows 0, 1, 5): x, R, 4 x 3 + 1; L4: x, 4 x 2 + 1
    assert flat.shape == (6, 3 * 17 + 2 * (3 + 9 + 4 * 6 + 1) + (3 + 9 + 4 * 3 + 1) + (2 + 4 * 2 + 1))
    np.testing.assert_array_equal(flat[:, 51:54], a["x1_d"][:, :, 0])
    np.testing.assert_array_equal(flat[:, 54:63], a["R1_d"].transpose(0, 2, 1).reshape(6, 9))  # column-major


def per_state(values: dict, k: int) -> dict:
    """State k as the numpy laws take it: vectors flat, rotations 3×3."""
    return {name: (value[k] if value.shape[1:] == (3, 3) else value[k][:, 0]) for name, value in values.items()}


def test_stage_build_only_adds_ordered_exits():
    # benchmarks/wu_cpp_stages.py times the baseline up to each stage: its build must be
    # the baseline plus the exits 1..9 in the law's order, and the timed build has none.
    plain, staged = render_baseline("pinocchio_wu"), render_baseline("pinocchio_wu", stages=True)
    assert "stop_after" not in plain
    assert re.findall(r"if \(stop_after == (\d+)\) return tau;", staged) == [str(k) for k in range(1, 10)]
    law = staged[staged.index("hierarchy_law(const State & s)"):]
    assert law.index("stop_after == 1") < law.index("computeCoriolisMatrix") < law.index("stop_after == 2")
    assert law.index("stop_after == 8") < law.index("damping_force(s, levels[i]") < law.index("stop_after == 9")
    without = [line for line in staged.splitlines() if "stop_after" not in line and "Stage build" not in line]
    assert [line for line in without if line.strip()] == [line for line in plain.splitlines() if line.strip()]


@pytest.mark.slow
@pytest.mark.parametrize("law", ["osf", "pdmt", "hpdplus_eff"])
def test_pinocchio_cpp_baseline_computes_the_wu_torque(robot, law, tmp_path):
    # The baseline's own route (osf: LU of J; pdmt, hpdplus_eff: block LDL^T of J M^-1 J^T,
    # the laws reassociated, Bdot dx~ as products, Eigen's generalised eigensolver) against
    # the generated tau and the numpy law with explicit inverses (Wu eqs. 10a-e, 12-14 as
    # printed: mu v, both Bdot terms, (I - B^-T) F).
    spec = build_controller(robot, law)
    tau_only = dataclasses.replace(spec, functions=tuple(f for f in spec.functions if f.role == "tau"))
    loaded = symosc.load(write_folder(render(tau_only), tmp_path / law))
    entry = next(f for f in loaded.meta["functions"] if f["role"] == "tau")
    values = wu_states(robot, entry, 8)
    _, _, tau_cpp = run_wu_baseline(robot, law, values, repeats=1, iterations=8)
    names = [p["name"] for p in entry["inputs"]]
    generated = np.array([loaded.tau(**{n: values[n][k] for n in names})["tau"].ravel() for k in range(8)])
    oracle = np.array([numpy_law(robot, law, values["q"][k, :, 0], values["dq"][k, :, 0], per_state(values, k))[0]
                       for k in range(8)])
    print(law, relative_error(tau_cpp, generated), relative_error(tau_cpp, oracle))
    assert np.max(np.abs(values["tau_ext"])) > 1.0  # the F_ext terms are exercised
    assert relative_error(tau_cpp, generated) < 1e-12
    # pdmt's numpy law has J̄̇ and Ḃ by 4th-order central differences (tests/wu_oracle.py);
    # on these 8 states its torque is within 3.0e-13 (osf, exact: 4.5e-14).
    assert relative_error(tau_cpp, oracle) < 1e-12
