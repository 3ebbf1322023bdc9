"""The ``[admittance]`` table and ``kind = "euler"`` tasks of robot.toml and --config
files: parsed values, --config merging, and every bad field refused by the CLI with exit
code 2 and one line naming the file and the field."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

from symosc.gains.config import load_configured_robot, read_config
from symosc.robot import WRENCH_AXES, load_robot
from symosc.symbolic.euler import CONVENTIONS

#: The interface's example: pantilt, torques about y and z, S and C of eqs. (9), (11).
PANTILT = """
[admittance]
mass = 1.0
damping = 140.0
stiffness = 4000.0
axes = ["tau_y", "tau_z"]
joint_map = [[0.0, 1.0], [-1.0, 0.0]]
orientation_matrix = [[0.0, 0.0], [0.0, -1.0], [1.0, 0.0]]
"""


def bare_pantilt(tmp_path):
    """A copy of the pantilt folder whose robot.toml has no [admittance] table."""
    folder = tmp_path / "pantilt"
    shutil.copytree(load_robot("pantilt").source.parent, folder)
    text = (folder / "robot.toml").read_text()
    start = text.index("\n[admittance]")
    end = text.find("\n[", start + 1)
    (folder / "robot.toml").write_text(text[:start + 1] + (text[end + 1:] if end >= 0 else ""))
    assert load_robot(folder).admittance is None
    return folder


def test_admittance_table_is_parsed_with_defaults(tmp_path):
    config = tmp_path / "adm.toml"
    config.write_text(PANTILT)
    folder = bare_pantilt(tmp_path)
    robot = load_robot(folder, config=config)
    spec = robot.admittance
    assert spec.mass == (1.0, 1.0) and spec.damping == (140.0, 140.0) and spec.stiffness == (4000.0, 4000.0)
    assert spec.axes == ("tau_y", "tau_z") and spec.dim == 2 and spec.axis_indices == (4, 5)
    assert spec.handle == robot.tasks[0].frame == "ee"  # default: the first task's frame
    assert np.array_equal(spec.joint_map, [[0.0, 1.0], [-1.0, 0.0]])
    assert np.array_equal(spec.orientation_matrix, [[0, 0], [0, -1], [1, 0]])
    assert spec.orientation_offset == (0.0, 0.0, 0.0)
    assert WRENCH_AXES[spec.axis_indices[0]] == "tau_y"
    shipped = load_robot("pantilt").admittance  # the built-in table: the same maps, eqs. (9), (43)
    assert (shipped.axes, shipped.joint_map, shipped.orientation_matrix) == (spec.axes, spec.joint_map,
                                                                             spec.orientation_matrix)


def test_config_updates_the_robot_table_field_by_field(tmp_path):
    """A robot folder's [admittance] with a --config changing one field; the verify
    config path (symosc.gains.config) passes the table on too."""
    folder = bare_pantilt(tmp_path)
    (folder / "robot.toml").write_text((folder / "robot.toml").read_text() + PANTILT)
    config = tmp_path / "stiffer.toml"
    config.write_text('[admittance]\nstiffness = [5000.0, 6000.0]\norientation_offset = [1.5707963, 0.0, 0.0]\n'
                      'handle = "tilt_link"\n')
    robot = load_robot(folder, config=config)
    assert robot.admittance.stiffness == (5000.0, 6000.0) and robot.admittance.damping == (140.0, 140.0)
    assert robot.admittance.orientation_offset == (1.5707963, 0.0, 0.0) and robot.admittance.handle == "tilt_link"
    assert load_robot(folder).admittance.stiffness == (4000.0, 4000.0)
    verify_config = tmp_path / "verify.toml"
    verify_config.write_text("[gains]\nkp = 100.0\n" + PANTILT)
    verified = load_configured_robot(bare_pantilt(tmp_path / "bare"), read_config(verify_config))
    assert verified.admittance.joint_map == ((0.0, 1.0), (-1.0, 0.0))


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_euler_task_is_parsed(tmp_path, convention):
    config = tmp_path / "euler.toml"
    config.write_text(f'[[tasks]]\nframe = "ee"\nkind = "euler"\nconvention = "{convention}"\ncomponents = [2, 0]\n')
    task = load_robot("exo4", config=config).tasks[0]
    assert (task.kind, task.convention, task.rows, task.dim) == ("euler", convention, (0, 2), 2)
    config.write_text('[[tasks]]\nframe = "ee"\nkind = "euler"\n')
    task = load_robot("exo4", config=config).tasks[0]
    assert (task.convention, task.rows) == ("xyz", (0, 1, 2))  # the defaults
    assert not task.has_position and not task.has_orientation  # its reference is O_d, not x_d / R_d


BAD = [  # (text of --config for pantilt, expected message)
    (PANTILT.replace("mass = 1.0", "mass = 0.0"), "field admittance.mass: must be positive"),
    (PANTILT.replace("damping = 140.0", "damping = [140.0, -1.0]"), "field admittance.damping: must be positive"),
    (PANTILT.replace("mass = 1.0", "mass = [1.0, 1.0, 1.0]"), "field admittance.mass: expected 2 finite numbers"),
    (PANTILT.replace("stiffness = 4000.0", "stiffness = nan"), "field admittance.stiffness: expected 2 finite"),
    (PANTILT.replace("damping = 140.0", 'damping = "high"'), "field admittance.damping: expected a number or"),
    (PANTILT.replace("stiffness = 4000.0\n", ""), "field admittance.stiffness: missing"),
    (PANTILT.replace('"tau_z"]', '"torque_z"]'), "field admittance.axes: expected distinct names of f_x"),
    (PANTILT.replace('"tau_z"]', '"tau_y"]'), "field admittance.axes: expected distinct names"),
    (PANTILT.replace("[[0.0, 1.0], [-1.0, 0.0]]", "[[0.0, 1.0]]"), "field admittance.joint_map: expected a 2×2 matrix"),
    (PANTILT.replace("[[0.0, 1.0], [-1.0, 0.0]]", "[[0.0, 1.0], [-1.0]]"), "field admittance.joint_map: expected a 2×2"),
    (PANTILT.replace("[1.0, 0.0]]\n", "[1.0, inf]]\n"), "field admittance.orientation_matrix: expected a 3×2 matrix"),
    (PANTILT.replace("orientation_matrix = [[0.0, 0.0], [0.0, -1.0], [1.0, 0.0]]", "orientation_offset = [0, 0, 0]"),
     "field admittance.orientation_offset: needs admittance.orientation_matrix"),
    (PANTILT + 'handle = "nowhere"\n', "field admittance.handle: unknown frame 'nowhere'"),
    (PANTILT + "gain = 3.0\n", "unknown field admittance.gain"),
    ('[admittance]\nmass = 1.0\n[admittance.x]\ny = 1\n', "unknown field admittance.x"),
    ('admittance = 3\n', "[admittance] must be a table"),
    ('[[tasks]]\nframe = "ee"\nkind = "orientation"\nconvention = "xyz"\n',
     "field tasks[0].convention: only kind = \"euler\" tasks have one"),
    ('[[tasks]]\nframe = "ee"\nkind = "euler"\nconvention = "xzx"\n', "field tasks[0].convention: unknown Euler "
                                                                     "convention 'xzx' (xyz, zyz)"),
    ('[[tasks]]\nframe = "ee"\nkind = "euler"\nconvention = 1\n', "field tasks[0].convention: expected a string"),
    ('[[tasks]]\nframe = "ee"\nkind = "euler"\ncomponents = [3]\n', "field tasks[0].components: [3] must be distinct "
                                                                    "indices in 0..2 (α β γ)"),
]


@pytest.mark.parametrize("text,message", BAD, ids=[message.split(":")[-1][:40] for _, message in BAD])
def test_bad_fields_exit_2_with_one_line(tmp_path, text, message):
    config = tmp_path / "bad.toml"
    config.write_text(text)
    folder = bare_pantilt(tmp_path)  # a missing field is not filled in from the robot's own table
    result = subprocess.run([sys.executable, "-m", "symosc.cli", "generate", str(folder), "--config", str(config),
                             "--out", str(tmp_path / "out"), "--no-build"], capture_output=True, text=True)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert message in lines[0] and str(config) in lines[0], lines[0]
    assert not (tmp_path / "out").exists()
