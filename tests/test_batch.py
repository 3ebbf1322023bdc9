"""Batched evaluation (symosc.batch) against single calls: bit-for-bit, any layout."""

from __future__ import annotations

import numpy as np
import pytest

from symosc.batch import BatchEvaluator, evaluate
from symosc.benchmarking.states import bench_states
from symosc.errors import InputError

COUNT = 37  # not a multiple of the SIMD width: the last block is partly filled


def _entry(controller, role):
    return next(f for f in controller.meta["functions"] if f["role"] == role)


def _single(function, values: dict, i: int) -> dict:
    return function(**{name: value[i] for name, value in values.items()})


def _assert_equal_to_single(function, values, outputs):
    for i in range(len(values["q"])):
        expected = _single(function, values, i)
        for name, value in expected.items():
            np.testing.assert_array_equal(outputs[name][i], np.reshape(value, outputs[name][i].shape),
                                          err_msg=f"{function.name} output {name}, state {i}")


@pytest.mark.parametrize("name", ["panda", "pantilt", "exo4", "arm1", "g1_upper"])
@pytest.mark.parametrize("role", ["tau", "opspace"])
def test_batch_equals_single_calls_bit_for_bit(generated, name, role):
    controller = generated(name)
    from symosc.robot import load_robot

    values = bench_states(load_robot(name), _entry(controller, role), COUNT, seed=3)
    outputs = BatchEvaluator(controller, role)(**values)
    for port in _entry(controller, role)["outputs"]:
        rows, cols = port["shape"]
        assert outputs[port["name"]].shape == ((COUNT, rows) if cols == 1 else (COUNT, rows, cols))
    _assert_equal_to_single(getattr(controller, role), values, outputs)


def test_batch_layouts_broadcasting_threads_and_outputs(generated):
    """Shared (unbatched) inputs, defaults, strided and Fortran-ordered inputs, given outputs."""
    from symosc.robot import load_robot

    controller = generated("panda")
    values = bench_states(load_robot("panda"), _entry(controller, "tau"), COUNT, seed=5)
    reference = BatchEvaluator(controller, "tau", threads=1)(**values)
    evaluator = BatchEvaluator(controller, "tau", threads=2)
    # Gains and posture omitted (defaults) or given once for all states.
    shared = {k: v for k, v in values.items() if k in ("q", "dq", "x1_d", "R1_d", "v1_d", "a1_d")}
    shared["kp1"] = values["kp1"][0, :, 0]
    out = evaluator(**shared)
    np.testing.assert_array_equal(out["tau"], reference["tau"])
    # Strided views and Fortran-ordered matrices, results written into given arrays.
    wide = np.zeros((COUNT, 3, 7))
    wide[:, 1, :] = values["q"][:, :, 0]
    rotations = np.asfortranarray(values["R1_d"])
    given = {"tau": np.full((COUNT, 7), np.nan), "status": np.full((COUNT, 1), np.nan)}
    result = evaluator(outputs=given, **dict(values, q=wide[:, 1, :], R1_d=rotations))
    assert result is given
    np.testing.assert_array_equal(given["tau"], reference["tau"])
    # Column vectors given as (N, n, 1) work too; the one-shot helper agrees.
    np.testing.assert_array_equal(evaluate(controller, "panda_osc_tau", **values)["tau"], reference["tau"])
    # Many states (several blocks per thread).
    many = {k: np.resize(v, (1001, *v.shape[1:])) for k, v in values.items()}
    out = evaluator(**many)
    np.testing.assert_array_equal(out["tau"][:COUNT], reference["tau"])
    np.testing.assert_array_equal(out["tau"][COUNT:2 * COUNT], reference["tau"])


def test_batch_large_angles_take_the_libm_path_in_both(generated):
    """Angles beyond the sin/cos kernel's range (1e5 rad) use libm in single and batch code."""
    from symosc.robot import load_robot

    controller = generated("panda")
    values = bench_states(load_robot("panda"), _entry(controller, "opspace"), 16, seed=7)
    values["q"] = values["q"].copy()
    values["q"][::3, 2, 0] += 2e5 * np.pi  # same angle modulo 2π, in the fallback range
    outputs = BatchEvaluator(controller, "opspace")(**values)
    _assert_equal_to_single(controller.opspace, values, outputs)


def test_batch_rejects_bad_inputs(generated):
    controller = generated("arm1")
    evaluator = BatchEvaluator(controller, "tau")
    with pytest.raises(InputError, match="no batched input"):
        evaluator(q=[0.1], dq=[0.0], x1_d=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="missing input 'x1_d'"):
        evaluator(q=np.zeros((4, 1)), dq=np.zeros((4, 1)))
    with pytest.raises(InputError, match="'dq' has shape"):
        evaluator(q=np.zeros((4, 1)), dq=np.zeros((4, 2)), x1_d=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="states, others"):
        evaluator(q=np.zeros((4, 1)), dq=np.zeros((5, 1)), x1_d=[0.0, 0.0, 0.0])
    with pytest.raises(InputError, match="unknown input"):
        evaluator(q=np.zeros((4, 1)), bogus=1.0)
    with pytest.raises(InputError, match="no function or role"):
        BatchEvaluator(controller, "nothing")


def test_batch_section_is_excluded_from_the_single_call_library(generated):
    """The single-call library has no batch symbols; the batch library has the same hash."""
    import ctypes
    from pathlib import Path

    controller = generated("arm1")
    single = ctypes.CDLL(str((Path(controller.folder) / controller.meta["library"]).resolve()))
    assert not hasattr(single, "arm1_osc_batch_eval")
    BatchEvaluator(controller, "tau")
    assert (Path(controller.folder) / controller.meta["batch"]["library"]).is_file()
