"""The loader's fast path (GeneratedFunction.bind) against the dict call."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from symosc.bench import bench_states
from symosc.robot import load_robot


def test_bound_call_equals_dict_call_and_reuses_arrays(generated):
    controller = generated("panda")
    entry = next(f for f in controller.meta["functions"] if f["role"] == "tau")
    values = bench_states(load_robot("panda"), entry, 5, seed=1)
    arrays = {p["name"]: np.zeros(p["shape"], order="F") for p in entry["inputs"]}
    tau_out = np.zeros((7, 1), order="F")
    bound = controller.tau.bind(tau=tau_out, **arrays)
    assert bound.outputs["tau"] is tau_out
    for i in range(5):
        for name, array in arrays.items():
            array[...] = values[name][i]
        assert bound() == 0
        expected = controller.tau(**{name: value[i] for name, value in values.items()})
        np.testing.assert_array_equal(tau_out[:, 0], expected["tau"])


def test_bind_fills_defaults_and_checks_arrays(generated):
    controller = generated("arm1")
    bound = controller.tau.bind()
    assert bound.inputs["kp1"][0, 0] == controller.tau._defaults["kp1"][0, 0]
    bound.inputs["q"][0] = 0.3
    bound()
    expected = controller.tau(q=[0.3], dq=[0.0], x1_d=bound.inputs["x1_d"][:, 0])
    np.testing.assert_array_equal(bound.outputs["tau"][:, 0], expected["tau"])
    with pytest.raises(TypeError, match="Fortran-contiguous float64"):
        controller.tau.bind(q=np.zeros(1, dtype=np.float32))
    with pytest.raises(TypeError, match="unknown port"):
        controller.tau.bind(nothing=np.zeros(1))


def test_bound_calls_run_in_threads(generated):
    """Each bound call owns its work vectors: two threads give the sequential results."""
    controller = generated("pantilt")
    entry = next(f for f in controller.meta["functions"] if f["role"] == "tau")
    values = bench_states(load_robot("pantilt"), entry, 200, seed=2)
    expected = [controller.tau(**{n: v[i] for n, v in values.items()})["tau"] for i in range(200)]
    results = [[None] * 200, [None] * 200]

    def work(t):
        bound = controller.tau.bind()
        for i in range(200):
            for name, array in bound.inputs.items():
                array[...] = values[name][i]
            bound()
            results[t][i] = bound.outputs["tau"][:, 0].copy()

    threads = [threading.Thread(target=work, args=(t,)) for t in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for t in range(2):
        np.testing.assert_array_equal(np.array(results[t]), np.array(expected))
