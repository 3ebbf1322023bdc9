"""Every Python call path from several threads at once, bit-equal to sequential calls.

ctypes releases the GIL while the generated C code runs, so threads do evaluate at the
same time: buffers shared between them would mix their states (the dict call did, for
about 1 % of the calls below). Each thread walks all states, from a different start.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

import symosc
from symosc.batch import BatchEvaluator
from symosc.benchmarking.states import bench_states
from symosc.robot import load_robot

THREADS, STATES = 4, 2000
CHUNK = 250  # states per BatchEvaluator call


def _inputs(controller, role: str, seed: int):
    """{name: (STATES, rows, cols)} inputs and the same as one dict per state."""
    entry = next(f for f in controller.meta["functions"] if f["role"] == role)
    values = bench_states(load_robot("panda"), entry, STATES, seed=seed)
    return values, [{name: value[i] for name, value in values.items()} for i in range(STATES)]


def _order(thread: int) -> list[int]:
    """All states, starting at thread's share of them."""
    return [(k + thread * STATES // THREADS) % STATES for k in range(STATES)]


def _in_threads(work) -> list:
    """``work(t)`` for t = 0 … THREADS-1, all started at once; their results."""
    barrier = threading.Barrier(THREADS)
    results, errors = [None] * THREADS, []

    def run(t):
        barrier.wait()
        try:
            results[t] = work(t)
        except BaseException as error:  # re-raised below, in the test's thread
            errors.append(error)

    threads = [threading.Thread(target=run, args=(t,)) for t in range(THREADS)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    if errors:
        raise errors[0]
    return results


def _assert_bit_equal(results: list[dict], expected: list[dict]) -> None:
    """Per thread {state: {output: array}} against the sequential dict calls."""
    for t, result in enumerate(results):
        wrong = [i for i in range(STATES)
                 if any(not np.array_equal(np.reshape(result[i][name], value.shape), value)
                        for name, value in expected[i].items())]
        assert not wrong, f"thread {t}: {len(wrong)} of {STATES} states differ from sequential calls: {wrong[:5]}"


@pytest.mark.parametrize("role", ["tau", "opspace"])
def test_dict_call_from_threads_equals_sequential_calls(generated, role):
    function = getattr(generated("panda"), role)
    _, states = _inputs(generated("panda"), role, seed=21)
    expected = [function(**state) for state in states]
    assert all(np.all(np.isfinite(out[next(iter(out))])) for out in expected)
    _assert_bit_equal(_in_threads(lambda t: {i: function(**states[i]) for i in _order(t)}), expected)


@pytest.mark.parametrize("role", ["tau", "opspace"])
def test_one_bound_call_per_thread_equals_sequential_calls(generated, role):
    function = getattr(generated("panda"), role)
    values, states = _inputs(generated("panda"), role, seed=22)
    expected = [function(**state) for state in states]

    def work(t):
        bound, out = function.bind(), {}
        for i in _order(t):
            for name, array in bound.inputs.items():
                array[...] = values[name][i]
            assert bound() == 0
            out[i] = {name: array.copy() for name, array in bound.outputs.items()}
        return out

    _assert_bit_equal(_in_threads(work), expected)


@pytest.mark.parametrize("role", ["tau", "opspace"])
def test_batch_evaluator_from_threads_equals_sequential_calls(generated, role):
    """Threads build evaluators on a newly loaded controller (its batch library loaded
    once, by the first) and share one more evaluator; chunks of states, bit-equal to
    sequential single calls."""
    controller = generated("panda")
    values, states = _inputs(controller, role, seed=23)
    expected = [getattr(controller, role)(**state) for state in states]
    fresh = symosc.load(controller.folder)
    shared = BatchEvaluator(controller, role, threads=1)

    def work(t):
        own = BatchEvaluator(fresh, role, threads=1)
        out = {}
        for k, start in enumerate(range(0, STATES, CHUNK)):
            rows = [_order(t)[i] for i in range(start, start + CHUNK)]
            evaluator = own if k % 2 else shared
            result = evaluator(**{name: value[rows] for name, value in values.items()})
            out.update({i: {name: array[j] for name, array in result.items()} for j, i in enumerate(rows)})
        return out

    _assert_bit_equal(_in_threads(work), expected)


LOAD_RACE = """
import json, shutil, sys, threading
from pathlib import Path
import numpy as np
import symosc

base, root, rounds = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
meta = json.loads((base / "meta.json").read_text())
states = [dict(q=[q], dq=[0.3 - q], x1_d=[0.1, 0.4 * q, 0.0]) for q in np.linspace(-1.2, 1.2, 9)]
expected = [symosc.load(base).tau(**s)["tau"] for s in states]
bad = 0
for k in range(rounds):
    folder = root / f"copy{k}" / base.parent.name / base.name
    shutil.copytree(base, folder)
    (folder / meta["library"]).unlink()
    barrier, results = threading.Barrier(2), []

    def load():
        barrier.wait()
        controller = symosc.load(folder)
        results.append([controller.tau(**s)["tau"] for s in states])

    threads = [threading.Thread(target=load) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    bad += len(results) != 2 or any(not np.array_equal(r, e) for result in results for r, e in zip(result, expected))
    bad += sorted(p.name for p in folder.iterdir()) != sorted([*meta["files"], "meta.json", meta["library"]])
print(json.dumps({"rounds": rounds, "bad": int(bad)}))
"""


def test_two_threads_loading_a_folder_without_library_both_get_working_controllers(tmp_path):
    """Both threads find the library missing and build it; each must load a whole file
    (a half-copied one crashed the process), so this runs in a child process. The first
    round compiles into an empty cache (both threads compile), the others copy from it."""
    base = symosc.generate("arm1", out=tmp_path / "base")
    result = subprocess.run([sys.executable, "-c", LOAD_RACE, str(base), str(tmp_path / "race"), "40"],
                            capture_output=True, text=True, timeout=600,
                            env={**os.environ, "SYMOSC_CACHE": str(tmp_path / "cache")})
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads(result.stdout) == {"rounds": 40, "bad": 0}
