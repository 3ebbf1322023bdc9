"""Generated C under -Wall -Wextra -Werror, AddressSanitizer + UBSan and ThreadSanitizer.

Every built-in robot's generated file compiles warning-free (single-call and batch
sections) and runs random, edge (joint limits, zeros, ±1e6) and non-finite inputs under
ASan + UBSan with no report, giving the loaded library's results bit for bit; the
functions called from pthreads with their own work arrays, and the batch driver, are
race-free under TSan and equal to sequential calls bit for bit.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from conftest import BUILTIN, random_state
from harness import build_sanitizer_runner, build_thread_runner, write_cases, write_states
from symosc.codegen.build import find_compiler
from symosc.robot import load_robot


def _inputs(function, robot, rng, kind: str) -> list[np.ndarray]:
    """Values of every input of ``function`` for one case of ``kind``."""
    values = []
    q, dq = random_state(robot.model, rng)
    for port in function.inputs:
        shape, name = tuple(port["shape"]), port["name"]
        if kind in ("zeros", "plus", "minus"):
            values.append(np.full(shape, {"zeros": 0.0, "plus": 1e6, "minus": -1e6}[kind]))
            continue
        if name == "q":
            value = q
            if kind in ("lower", "upper"):
                limit = robot.model.lowerPositionLimit if kind == "lower" else robot.model.upperPositionLimit
                value = np.clip(limit, -10.0, 10.0)
        elif name == "dq":
            value = dq
        elif "default" in port:
            value = np.reshape(port["default"], shape, order="F")
        elif shape == (3, 3):
            value = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        else:
            value = rng.uniform(-0.5, 0.5, shape)
        values.append(np.array(value, dtype=float).reshape(shape, order="F"))
    if kind in ("nan", "inf"):
        port = rng.integers(len(values))
        flat = values[port].reshape(-1, order="F")
        flat[rng.integers(flat.size)] = np.nan if kind == "nan" else -np.inf
        values[port] = flat.reshape(values[port].shape, order="F")
    return values


def _cases(function, robot, rng):
    kinds = ["random"] * 6 + ["lower", "upper", "zeros", "plus", "minus", "nan", "inf", "nan"]
    cases = [(0, _inputs(function, robot, rng, kind)) for kind in kinds]
    cases += [(1, _inputs(function, robot, rng, kind)) for kind in ("random", "nan")]
    return cases


def _expected(function, mode: int, values: list[np.ndarray]) -> list[np.ndarray]:
    names = [p["name"] for p in function.inputs]
    given = dict(zip(names, values))
    if mode == 1:  # the runner passes NULL for the last input: zeros
        given[names[-1]] = np.zeros(function.inputs[-1]["shape"])
    out = function(**given)
    result = []
    for j, port in enumerate(function.outputs):
        value = np.asarray(out[port["name"]], dtype=float).reshape(-1, order="F")
        if mode == 1 and j != 0 and port["name"] != "status":
            value = np.zeros_like(value)
        result.append(value)
    return result


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILTIN)
def test_warning_free_and_clean_under_asan_ubsan(generated, tmp_path, name):
    controller = generated(name)
    folder, prefix = controller.folder, controller.prefix
    source = folder / f"{prefix}.c"
    compiler = find_compiler()
    for flags in (["-std=c99"], ["-std=gnu99", "-DSYMOSC_BATCH", "-march=native"]):
        result = subprocess.run([compiler, "-c", "-O1", "-Wall", "-Wextra", "-Werror", *flags, "-o", str(tmp_path / "w.o"),
                                 str(source)], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr[:2000]
    functions = list(controller.functions.values())
    program = build_sanitizer_runner(folder, prefix, [f.name for f in functions], tmp_path)
    robot = load_robot(name)
    rng = np.random.default_rng(7)
    for index, function in enumerate(functions):
        cases = _cases(function, robot, rng)
        write_cases(tmp_path / "in.bin", cases)
        status = [p["name"] for p in function.outputs].index("status")
        run = subprocess.run([str(program), str(index), str(tmp_path / "in.bin"), str(tmp_path / "out.bin"), str(status)],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0 and "runtime error" not in run.stderr and "Sanitizer" not in run.stderr, run.stderr[:3000]
        results = np.fromfile(tmp_path / "out.bin")
        offset = 0
        for mode, values in cases:
            for expected in _expected(function, mode, values):
                got = results[offset:offset + expected.size]
                offset += expected.size
                assert np.array_equal(got.view(np.int64), expected.view(np.int64)), (function.name, mode)
                assert np.all(np.isfinite(got))
        assert offset == results.size
        statuses = [int(_expected(function, m, v)[status][0]) for m, v in cases]
        assert statuses[11:14] == [2, 2, 2]  # the non-finite cases
        assert all(s in (0, 1, 4, 8, 9) for s in statuses[:11])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda", "g1_upper"])
def test_pthreads_and_batch_driver_race_free_under_tsan(generated, tmp_path, name):
    """4 pthreads call tau and opspace with their own work arrays: TSan-clean, equal to serial."""
    controller = generated(name)
    robot = load_robot(name)
    rng = np.random.default_rng(11)
    for index, function in enumerate(controller.functions.values()):
        states = [_inputs(function, robot, rng, "random") for _ in range(400)]
        states[17] = _inputs(function, robot, rng, "nan")
        write_states(tmp_path / "states.bin", states)
        program = build_thread_runner(controller.folder, controller.prefix, function.name, index, tmp_path)
        run = subprocess.run([str(program), str(tmp_path / "states.bin"), "4"], capture_output=True, text=True,
                             timeout=600, env={"TSAN_OPTIONS": "halt_on_error=1 exitcode=66"})
        assert run.returncode == 0 and run.stdout.strip() == "ok", (run.stdout, run.stderr[:3000])
        assert "ThreadSanitizer" not in run.stderr
