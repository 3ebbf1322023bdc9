"""Writers of one generated folder at once (``symosc generate`` processes, threads):
one complete, loadable folder remains, and no temporary folder or lock file."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import symosc
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller
from symosc.robot import load_robot

STATES = [dict(q=[q], dq=[0.5 - q], x1_d=[0.1, 0.3 * q, 0.0]) for q in np.linspace(-1.4, 1.4, 7)]


def _assert_one_complete_folder(out, reference) -> None:
    """``out/arm1`` holds ``osc`` only; its files have meta.json's hashes, and it loads
    and computes the reference controller's torques bit for bit."""
    assert sorted(p.name for p in (out / "arm1").iterdir()) == ["osc"]
    folder = out / "arm1" / "osc"
    meta = json.loads((folder / "meta.json").read_text())
    for name, digest in meta["files"].items():
        assert hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest, name
    controller = symosc.load(folder)
    for state in STATES:
        np.testing.assert_array_equal(controller.tau(**state)["tau"], reference.tau(**state)["tau"])


def test_two_generate_processes_at_once_leave_one_complete_folder(tmp_path):
    """Three rounds without build (the first creates the folder, the others replace it),
    then one with build; both processes of a round are started at once."""
    reference = symosc.load(symosc.generate("arm1", out=tmp_path / "reference"))
    out = tmp_path / "out"
    for extra in [["--no-build"]] * 3 + [[]]:
        command = [sys.executable, "-m", "symosc.cli", "generate", "arm1", "--out", str(out), *extra]
        processes = [subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                     for _ in range(2)]
        for process in processes:
            stdout, stderr = process.communicate(timeout=600)
            assert process.returncode == 0, stderr
            assert stdout.strip().splitlines()[-1] == str(out / "arm1" / "osc")
        meta = json.loads((out / "arm1" / "osc" / "meta.json").read_text())
        assert (out / "arm1" / "osc" / meta["library"]).is_file() == (not extra)
        _assert_one_complete_folder(out, reference)


def test_writers_in_threads_replace_the_folder_one_at_a_time(tmp_path):
    """4 threads × 100 writes of the same folder; before the lock, two swaps raced (one
    writer moved away the folder another had just moved aside, or renamed onto a
    folder another had just put back)."""
    files = render(build_controller(load_robot("arm1"), "osc"))
    target = tmp_path / "out" / "arm1" / "osc"
    barrier = threading.Barrier(4)

    def work(_):
        barrier.wait()
        for _ in range(100):
            write_folder(files, target, build=False)

    with ThreadPoolExecutor(4) as pool:
        list(pool.map(work, range(4)))  # re-raises a writer's error
    assert {p.name: p.read_text() for p in target.iterdir()} == files
    _assert_one_complete_folder(tmp_path / "out", symosc.load(symosc.generate("arm1", out=tmp_path / "reference")))
