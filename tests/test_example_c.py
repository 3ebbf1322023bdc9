"""examples/c: the closed loop in C (CMake, MuJoCo's C library, the generated controller's C)
against ``symosc.sim.run.simulate`` on the same plant, controller and scenario.

The C program is built once per module from a controller generated into a temporary folder;
simulate and the export use that same folder. Every error field must agree to 1e-9 relative
(the loop and metrics are the same operations; only the RMS sums are ordered differently).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
from pathlib import Path

import ctypes

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from symosc.api import generate
from symosc.codegen.build import find_compiler
from symosc.errors import InputError
from symosc.sim.export import export_closed_loop, numpy_product_rounding
from symosc.sim.run import simulate
from symosc.sim.scenario import PlantSpec, load_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "c"
FIELDS = ("rms_pos_m", "max_pos_m", "final_pos_m", "rms_ang_rad", "max_ang_rad", "final_ang_rad")
RELATIVE = 1e-9


def _run(command: list, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in command], cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def build(tmp_path_factory) -> tuple[Path, Path]:
    """(the built program, the generated controller folder it compiles)."""
    root = tmp_path_factory.mktemp("example_c")
    folder = generate("panda", "osc", out=root / "generated")
    cmake = shutil.which("cmake")
    assert cmake, "cmake is needed to build examples/c"
    configure = _run([cmake, "-S", EXAMPLE, "-B", root / "build", f"-DMUJOCO_DIR={os.path.dirname(mujoco.__file__)}",
                      f"-DSYMOSC_CONTROLLER_DIR={folder}"])
    assert configure.returncode == 0, configure.stdout + configure.stderr
    compiled = _run([cmake, "--build", root / "build"])
    assert compiled.returncode == 0, compiled.stdout + compiled.stderr
    return root / "build" / "symosc_closed_loop", folder


def _scenario(name: str):
    if name == "variant":  # rotating reference, one-step delay, plant-only damping and dry friction (in the MJB)
        line = load_scenario("line")
        return dataclasses.replace(line, name=name, delay_steps=1,
                                   reference=dataclasses.replace(line.reference, rotation=(0.0, 0.1, 0.3)),
                                   plant=PlantSpec(joint_damping=0.5, joint_frictionloss=0.2))
    return name


#: line (Vuong's experiment), hold (0.12 rad initial angle error: log3 off its Taylor branch),
#: step (RK4 plant, two physics steps per control step) and the variant above.
@pytest.mark.parametrize("scenario", ["line", "hold", "step", "variant"])
def test_c_loop_prints_simulate_errors(build, tmp_path, scenario):
    program, folder = build
    spec = _scenario(scenario)
    python = simulate("panda", "osc", spec, folder=folder).metrics
    export = export_closed_loop(tmp_path, "panda", "osc", spec, folder=folder)
    assert export.folder == folder
    run = _run([program, export.model, export.params])
    assert run.returncode == 0, run.stderr
    c = json.loads(run.stdout)

    assert (c["steps"], c["diverged"], c["saturation_count"]) == (python["steps"], False, python["saturation_count"])
    assert (c["dt"], c["control_dt"], c["duration"]) == (python["dt"], python["control_dt"], python["duration"])
    assert c["max_abs_tau"] == pytest.approx(python["max_abs_tau"], rel=RELATIVE, abs=0.0)
    assert c["status_max"] == python["status_max"]
    [task], [reference] = c["tasks"], python["tasks"]
    assert task["name"] == reference["name"]
    for field in FIELDS:
        assert task[field] == pytest.approx(reference[field], rel=RELATIVE, abs=0.0), field
    assert reference["rms_ang_rad"] > 1e-7 and reference["max_pos_m"] > 1e-6  # a loop with errors to compare


def test_c_loop_bad_input_is_one_line(build, tmp_path):
    program, folder = build
    export = export_closed_loop(tmp_path / "good", "panda", "osc", "line", folder=folder)
    text = export.params.read_text()
    cases = {
        "unknown": text.replace("max_speed", "max_sped"),
        "short": text.replace("q_start 0.0 ", "q_start "),
        "nan": text.replace("control_dt 0.001", "control_dt nan"),
        "spec": text.replace("spec_sha256 ", "spec_sha256 0"),
        "site": text.replace("panda_hand_tcp", "no_such_site"),
        "gain": "\n".join(line for line in text.splitlines() if not line.startswith("input kp1")) + "\n",
    }
    for name, content in cases.items():
        params = tmp_path / f"{name}.txt"
        params.write_text(content)
        run = _run([program, export.model, params])
        assert run.returncode == 2 and run.stdout == "" and len(run.stderr.strip().splitlines()) == 1, (name, run)
    run = _run([program, export.params, export.params])  # a text file as the model
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1 and "Traceback" not in run.stderr, run


def test_export_refuses_what_the_c_loop_does_not_run(tmp_path):
    for scenario, words in (("sine", "reference type 'sine'"), ("push", "wrench"), ("nullspace", "posture")):
        with pytest.raises(InputError, match=words):
            export_closed_loop(tmp_path, "panda", "osc", scenario)
    with pytest.raises(InputError, match="euler task 'ee_orientation' is not in the C loop"):
        export_closed_loop(tmp_path, "pantilt", "osc", "line")  # the C loop has no Euler angles
    assert not any(tmp_path.iterdir())  # nothing written


def test_so3_is_pinocchio_and_numpy_bit_for_bit(tmp_path):
    """examples/c/so3.c: exp3, log3 (both branches, across ±π) and 3×3 products equal
    Pinocchio's exp3/log3 and numpy's product exactly: the premise of equal final errors."""
    library = tmp_path / "libso3.so"
    built = _run([find_compiler(), "-O2", "-std=c99", "-ffp-contract=off", "-shared", "-fPIC", EXAMPLE / "so3.c",
                  "-o", library, "-lm"])
    assert built.returncode == 0, built.stderr
    so3 = ctypes.CDLL(str(library))
    fused = int(numpy_product_rounding() == "fused")

    def call(function, *arguments, out_shape):
        """function(arguments..., out): arrays as double pointers, ints as int."""
        arrays = [np.ascontiguousarray(a, dtype=float) if not isinstance(a, int) else a for a in arguments]
        out = np.zeros(out_shape)
        pointer = ctypes.POINTER(ctypes.c_double)
        function(*[ctypes.c_int(a) if isinstance(a, int) else a.ctypes.data_as(pointer) for a in arrays],
                 out.ctypes.data_as(pointer))
        return out

    rng = np.random.default_rng(7)
    for angle in (0.0, 1e-12, 1e-6, 1e-3, 0.3, 3.0, np.pi - 1e-7, np.pi):
        for _ in range(200):
            axis = rng.standard_normal(3)
            v = angle * axis / np.linalg.norm(axis)
            R0 = pin.exp3(rng.standard_normal(3))
            assert np.array_equal(call(so3.so3_exp3, v, out_shape=(3, 3)), pin.exp3(v)), v
            R_d = pin.exp3(v) @ R0
            assert np.array_equal(call(so3.so3_compose, pin.exp3(v), R0, fused, out_shape=(3, 3)), R_d)
            R = R0 + 1e-15 * rng.standard_normal((3, 3))  # not quite orthonormal, as measured poses
            assert np.array_equal(call(so3.so3_log3, R_d @ R.T, out_shape=3), pin.log3(R_d @ R.T)), v
            assert np.array_equal(call(so3.so3_rotation_error, R_d, R, fused, out_shape=3), pin.log3(R_d @ R.T)), v
