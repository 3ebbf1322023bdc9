"""The `symosc` command: exit codes, one-line errors, no partial output on bad input."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import DATA

PANDA_URDF_HEAD = '<?xml version="1.0"?>\n<robot name="bad">\n<link name="base"/>\n'


def run(*args, env=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "symosc.cli", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, cwd=cwd)


def link_urdf(mass: str, inertia: str) -> str:
    return (PANDA_URDF_HEAD + f'<link name="arm"><inertial><mass value="{mass}"/>'
            f'<inertia {inertia}/></inertial></link>\n'
            '<joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n</robot>\n')


GOOD_INERTIA = 'ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"'
BAD_CASES = {
    "missing file": (["generate", "{tmp}/nope.urdf"], "nope.urdf"),
    "unknown robot": (["generate", "nosuchrobot"], "unknown robot 'nosuchrobot'"),
    "unknown controller": (["generate", "arm1", "--controller", "nosuch"], "unknown controller 'nosuch'"),
    "unknown frame": (["generate", str(DATA / "branchy.urdf"), "--frame", "nosuchframe"], "nosuchframe"),
    "malformed urdf": (["generate", "{tmp}/broken.urdf"], "malformed XML"),
    "malformed mjcf": (["generate", "{tmp}/broken.xml"], "broken.xml"),
    "negative mass": (["generate", "{tmp}/negative.urdf"], "link 'arm': mass must be non-negative"),
    "massless moving link": (["generate", "{tmp}/zero.urdf"], "joint 'j' (revolute) moves no inertia"),
    "indefinite inertia": (["generate", "{tmp}/indefinite.urdf"], "link 'arm': inertia tensor is not positive semi-definite"),
    "no compiler": (["generate", "arm1"], "no C compiler"),
}


@pytest.fixture
def bad_files(tmp_path):
    (tmp_path / "broken.urdf").write_text(PANDA_URDF_HEAD + "<link name='x'>\n")
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody><body><joint type='hinge'/></body></worldbody></mujoco>")
    (tmp_path / "negative.urdf").write_text(link_urdf("-1", GOOD_INERTIA))
    (tmp_path / "zero.urdf").write_text(link_urdf("0", 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'))
    (tmp_path / "indefinite.urdf").write_text(link_urdf("1", 'ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1"'))
    return tmp_path


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_input_exits_2_with_one_line_and_writes_nothing(case, bad_files):
    args, message = BAD_CASES[case]
    out = bad_files / "out"
    env = {"CC": "/nonexistent/cc", "SYMOSC_CACHE": str(bad_files / "cache")} if case == "no compiler" else None
    result = run(*[a.format(tmp=bad_files) for a in args], "--out", str(out), env=env)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not out.exists(), list(out.rglob("*"))


def test_usage_error_exits_2():
    assert run("generate", "--no-such-flag").returncode == 2
    assert run().returncode == 2


def test_every_subcommand_has_help():
    for command in ("robots", "generate"):
        result = run(command, "--help")
        assert result.returncode == 0 and "usage" in result.stdout


def test_controller_help_lists_every_controller_and_verify_knows_them():
    """The --controller help of generate, bench, simulate and verify names every controller
    symosc builds; verify's default gains exist for each of them (exo4 has an [admittance])."""
    import symosc
    from symosc.controllers import CONTROLLERS
    from symosc.gains.config import ADM_CONTROLLERS, default_gains
    from symosc.sim.scenario import builtin_scenarios

    for command in ("generate", "bench", "simulate", "verify"):
        result = run(command, "--help")
        text = " ".join(result.stdout.split())
        assert result.returncode == 0 and ", ".join(CONTROLLERS) in text, (command, text)
    assert all(name in " ".join(run("simulate", "--help").stdout.split()) for name in builtin_scenarios())
    assert set(ADM_CONTROLLERS) == {name for name in CONTROLLERS if name.startswith("adm_")}
    exo4 = symosc.load_robot("exo4")
    for name in CONTROLLERS:
        gains = default_gains(exo4, name, 1e-3)
        assert gains.kp > 0 and gains.kv > 0, name


def test_robots_lists_builtins():
    result = run("robots")
    assert result.returncode == 0
    for name in ("panda", "ur5", "pa10", "arm1", "pantilt", "exo4", "g1_upper"):
        assert name in result.stdout


def test_generate_default_robot_prints_folder(tmp_path):
    result = run("generate", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    folder = Path(result.stdout.strip())
    assert folder == tmp_path / "panda" / "osc"
    assert sorted(p.name for p in folder.iterdir()) == ["libpanda_osc.so", "meta.json", "panda_osc.c", "panda_osc.h"]


def test_generate_urdf_by_path_and_mjcf(tmp_path):
    for path, frame in ((DATA / "branchy.urdf", "left_tool"), (DATA / "arm.xml", "tip")):
        result = run("generate", str(path), "--frame", frame, "--out", str(tmp_path))
        assert result.returncode == 0, result.stderr
        assert (Path(result.stdout.strip()) / "meta.json").is_file()


def test_generate_with_config_overrides_tasks(tmp_path):
    result = run("generate", "panda", "--config", str(DATA / "panda_split_tasks.toml"), "--out", str(tmp_path), "--no-build")
    assert result.returncode == 0, result.stderr
    import json

    meta = json.loads((Path(result.stdout.strip()) / "meta.json").read_text())
    assert [t["name"] for t in meta["config"]["tasks"]] == ["position", "orientation"]
    opspace = next(f for f in meta["functions"] if f["role"] == "opspace")
    assert {"Lambda1", "Lambda2", "N3", "Jstack", "Jstack_inv"} <= {p["name"] for p in opspace["outputs"]}


@pytest.mark.parametrize("text,message", [
    ("[gains]\nkp = 1\n", "unknown table(s) ['gains']"),
    ("[robot]\nsource = 'x.urdf'\n", "field robot.source cannot be overridden"),
    ("[posture]\nkp = [1, 2]\n", "field posture.kp"),
])
def test_bad_config_exits_2(tmp_path, text, message):
    config = tmp_path / "bad.toml"
    config.write_text(text)
    result = run("generate", "panda", "--config", str(config), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and message in result.stderr and str(config) in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()


def test_an_error_from_a_later_stage_is_one_line_whatever_a_name_holds(tmp_path):
    """A controller stage's error quoting a joint name with a line break (found by the
    CLI fuzzer: a ball joint named 'line\\nbreak') is printed on one line."""
    model = tmp_path / "ball.xml"
    model.write_text('<mujoco><worldbody><body name="b"><joint name="line&#10;break" type="ball"/>'
                     '<inertial pos="0 0 0.1" mass="1" diaginertia="0.01 0.01 0.01"/></body></worldbody></mujoco>')
    result = run("generate", str(model), "--no-build", "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "line\\nbreak" in lines[0], result.stderr
    assert not (tmp_path / "out").exists()
