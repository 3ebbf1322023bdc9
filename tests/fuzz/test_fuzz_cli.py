"""Fuzzing what users see: ``symosc generate FILE --no-build`` on generated and mutated
URDF, MJCF, robot folders and --config files, each in its own process.

Every command line exits 0 with a complete generated folder (meta.json, the C file and
header; nothing else under --out), or exits 2 with exactly one line on stderr that names
the file and leaves no output folder; never a traceback, another exit code, a signal or a
hang. When the loader refuses the input in this process, the command line prints that
same message. The processes are forked from a server that imported symosc once
(:mod:`cli_runner`); a few command lines also run as ``python -m symosc.cli`` to show
that the server's children behave as the real command does.
"""

from __future__ import annotations

import itertools
import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from oracles import folder  # noqa: F401 (the module's folder fixture)
from oracles import load_or_refuse
from strategies import ALLOCATING, FUZZ, mutate_bytes, mutate_tree, mutated_xml, mutations, toml_document
from test_fuzz_mjcf import FAMILIES, TEXTS, mjcf_models
from test_fuzz_toml import FOLDERS, TARGETS, generate
from test_fuzz_urdf import SEED_TEXT, SEEDS, serialize, urdf_robots

EXAMPLES = 200
TIMEOUT = 120.0  # s per command line (generation of a small robot takes ~0.1-0.5 s)
RUNNER = Path(__file__).with_name("cli_runner.py")
SMALL_URDF = [i for i, path in enumerate(SEEDS) if path.stat().st_size < 12000]
SMALL_MJCF = [i for i, (_, main, _) in enumerate(FAMILIES) if main in (
    "arm.xml", "floating.xml", "features_arm.xml", "reacher.xml", "inverted_double_pendulum.xml", "acrobot.xml")]

cases = st.one_of(
    st.tuples(st.just("urdf"), urdf_robots()),
    st.tuples(st.just("urdf_mutated"), st.sampled_from(SMALL_URDF), mutations),
    st.tuples(st.just("mjcf"), mjcf_models()),
    st.tuples(st.just("mjcf_mutated"), st.sampled_from(SMALL_MJCF), mutations, st.integers(0, 3)),
    st.tuples(st.just("folder"), st.sampled_from(sorted(FOLDERS)), st.integers(0, 2**32 - 1), st.integers(0, 2)),
    st.tuples(st.just("config"), st.integers(0, len(TARGETS) - 1), st.integers(0, 2**32 - 1), st.integers(0, 2)))


def _same_symosc() -> dict:
    """The environment of child processes, so that they import the symosc this process
    imported (a source checkout on the path, or the installed package): its file paths,
    e.g. of the built-in robots, appear in the messages that are compared."""
    import os

    import symosc

    root = str(Path(symosc.__file__).resolve().parents[1])
    return {**os.environ, "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}


class Runner:
    """The fork server (:mod:`cli_runner`) of this module."""

    def __init__(self):
        self.process = subprocess.Popen([sys.executable, str(RUNNER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        text=True, cwd=RUNNER.parent, env=_same_symosc())

    def __call__(self, argv: list[str]) -> dict:
        self.process.stdin.write(json.dumps({"argv": argv, "timeout": TIMEOUT}) + "\n")
        self.process.stdin.flush()
        return json.loads(self.process.stdout.readline())

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=60)


@pytest.fixture(scope="module")
def cli():
    runner = Runner()
    yield runner
    runner.close()


_count = itertools.count()


def write_case(case, example: Path) -> tuple[list[str], dict, list]:
    """The files of a case in ``example`` → (robot argument and options, load_robot
    keywords, the files an error may name)."""
    kind = case[0]
    if kind == "urdf":
        path = example / "robot.urdf"
        path.write_text(serialize(case[1]))
        return [str(path)], {}, [path]
    if kind == "urdf_mutated":
        path = example / "robot.urdf"
        path.write_bytes(mutated_xml(SEED_TEXT[SEEDS[case[1]]], case[2]))
        return [str(path)], {}, [path]
    if kind == "mjcf":
        path = example / "robot.xml"
        path.write_bytes(case[1][0])
        return [str(path)], {}, [path]
    if kind == "mjcf_mutated":
        source, main, included = FAMILIES[case[1]]
        for name in (main,) + included:
            (example / name).parent.mkdir(parents=True, exist_ok=True)
            (example / name).write_text(TEXTS[(source.name, name)])
        name = included[case[3]] if case[3] < len(included) else main
        root = ElementTree.fromstring(TEXTS[(source.name, name)])
        mutate_tree(root, case[2][0], skip=ALLOCATING)
        (example / name).write_bytes(mutate_bytes(ElementTree.tostring(root, encoding="utf-8"), case[2][1]))
        return [str(example / main)], {}, [example / main, example / name]
    if kind == "folder":
        files, base = FOLDERS[case[1]]
        robot = example / case[1]
        robot.mkdir()
        for file in files:
            shutil.copy(file, robot / file.name)
        (robot / "robot.toml").write_text(toml_document(generate(np.random.default_rng(case[2]), base, case[3], False)))
        return [str(robot)], {}, [robot / "robot.toml", base.file] + [robot / f.name for f in files]
    name, folder_document, base = TARGETS[case[1]]
    locked = (folder_document or {}).get("robot", {}).get("locked_joints", ())
    path = example / "config.toml"
    document = generate(np.random.default_rng(case[2]), base, case[3], True, folder_locked=locked)
    path.write_text(toml_document(document))
    return [name, "--config", str(path)], {"config": path}, [path, base.file]


def check_command(result: dict, argv: list[str], out: Path, message: str | None) -> None:
    """Exit 0 and one complete folder, or exit 2, one line and no folder."""
    stderr = result["stderr"]
    assert result["code"] in (0, 2), f"exit {result['code']} for {argv}: {stderr[-2000:]}"
    assert "Traceback" not in stderr, stderr[-2000:]
    warned = [line for line in stderr.splitlines() if line.startswith("symosc: warning: ")]
    lines = [line for line in stderr.splitlines() if line not in warned]  # warnings: one line each
    if result["code"] == 2:
        assert len(lines) == 1 and lines[0].startswith("symosc: error: "), stderr[-2000:]
        # refused by the loader: its message (naming the file); by a later stage (a robot the
        # controllers do not support): one line naming the element
        assert message is None or lines[0] == f"symosc: error: {message}", (lines[0], message)
        assert not out.exists(), f"exit 2 left {sorted(p.name for p in out.rglob('*'))}"
        return
    assert message is None, f"the loader refuses this input ({message}) but the command line exits 0"
    assert lines == [], stderr[-2000:]
    generated = Path(result["stdout"].strip())
    assert generated.parent.parent == out and generated.name == "osc", result["stdout"]
    assert [p.name for p in out.iterdir()] == [generated.parent.name]
    assert [p.name for p in generated.parent.iterdir()] == ["osc"]
    meta = json.loads((generated / "meta.json").read_text())
    assert meta["robot"]["name"] == generated.parent.name
    names = [p.name for p in generated.iterdir()]
    assert "meta.json" in names and any(n.endswith(".c") for n in names) and any(n.endswith(".h") for n in names)


@pytest.mark.slow
@settings(FUZZ, max_examples=EXAMPLES)
@given(case=cases, frame=st.sampled_from([None] * 8 + ["nosuchframe", ""]))
def test_generate_command_lines(folder, cli, case, frame):
    example = folder / f"example{next(_count)}"
    example.mkdir()
    robot_argument, keywords, files = write_case(case, example)
    out = example / "out"
    argv = ["generate", *robot_argument, "--no-build", "--out", str(out)]
    argv += ["--frame", frame] if frame is not None else []
    _, message = load_or_refuse(files, robot_argument[0], frame=frame, **keywords)
    check_command(cli(argv), argv, out, message)
    shutil.rmtree(example)


@pytest.mark.slow
def test_the_fork_server_behaves_as_the_command(folder, cli):
    """The same command lines through ``python -m symosc.cli``: same exit code, same stderr."""
    (folder / "real").mkdir()
    bad = folder / "real" / "bad.urdf"
    bad.write_text('<robot name="r"><link name="a"/><joint name="j" type="spherical"/></robot>')
    toml = folder / "real" / "bad.toml"
    toml.write_text("[robot]\ncontrol_dt = 'fast'\n")
    for k, (robot, *options) in enumerate([(str(bad),), ("arm1", "--config", str(toml)), ("arm1", "--frame", "a\nb"),
                                           ("arm1",)]):
        out = folder / "real" / f"out{k}"
        argv = ["generate", robot, *options, "--no-build", "--out", str(out)]
        real = subprocess.run([sys.executable, "-m", "symosc.cli", *argv], capture_output=True, text=True, timeout=300,
                              env=_same_symosc())
        shutil.rmtree(out, ignore_errors=True)
        forked = cli(argv)
        assert (forked["code"], forked["stderr"], forked["stdout"]) == (real.returncode, real.stderr, real.stdout)
        assert forked["code"] == (0 if k == 3 else 2)
