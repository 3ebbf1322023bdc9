"""Pictures of a run (symosc.sim.render, ``simulate --video/--snapshot/--view``).

Oracles: the MP4 read back with the ffmpeg of the imageio-ffmpeg wheel (frame count =
duration × fps, frame size); the PNG read back (size, pixel variance: the robot is
drawn); the simulation record with and without pictures (bit for bit); the marker of the
task frame found where MuJoCo's camera projects the frame's origin. Offscreen OpenGL is
EGL (no display is set here).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np
import pytest

from symosc.cli import main
from symosc.errors import InputError
from symosc.sim import render
from symosc.sim.run import simulate
from symosc.sim.scenario import load_scenario, scenarios_dir

SHORT = 0.3  # s, the CLI runs
SMALL = render.RenderOptions(width=320, height=240)


@pytest.fixture(autouse=True)
def headless(monkeypatch):
    """No display, no MUJOCO_GL: the default backend (EGL) is what is tested."""
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL"):
        monkeypatch.delenv(name, raising=False)


@pytest.fixture(scope="module")
def run():
    """Panda, osc, the line scenario cut at 1 s (the hand 0.1 m along y at 1 s)."""
    return simulate("panda", "osc", dataclasses.replace(load_scenario("line"), duration=1.0))


@pytest.fixture(scope="module")
def short_toml(tmp_path_factory):
    """The line scenario's file with its duration cut to SHORT."""
    path = tmp_path_factory.mktemp("scenario") / "short.toml"
    text = (scenarios_dir() / "line.toml").read_text()
    assert "duration = 2.5" in text
    path.write_text(text.replace("duration = 2.5", f"duration = {SHORT}"))
    return path


def test_video_frame_count_and_size(tmp_path, short_toml, capsys):
    video = tmp_path / "run.mp4"
    code = main(["simulate", "panda", "--scenario", str(short_toml), "--video", str(video), "--size", "320x240"])
    assert code == 0, capsys.readouterr().err
    reader = imageio.get_reader(video, format="FFMPEG")
    frames = [frame for frame in reader]
    reader.close()
    assert len(frames) == round(SHORT * 30) == 9
    assert all(frame.shape == (240, 320, 3) for frame in frames)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mp4"]  # no temporary left


def test_rendering_leaves_the_record_bit_for_bit(run, tmp_path):
    before = {name: np.array(getattr(run.record, name)) for name in ("q", "dq", "tau", "tau_cmd")}
    assert render.write_video(run, tmp_path / "a.mp4", SMALL) == 30
    render.write_snapshot(run, tmp_path / "a.png", 0.5, SMALL)
    again = simulate("panda", "osc", run.scenario)
    for name, value in before.items():
        assert np.array_equal(getattr(run.record, name), value)
        assert np.array_equal(getattr(again.record, name), value)


def test_snapshot_size_content_and_time(run, tmp_path):
    first, last = tmp_path / "t0.png", tmp_path / "t1.png"
    render.write_snapshot(run, first, 0.0, SMALL)
    render.write_snapshot(run, last, None, SMALL)
    a, b = imageio.imread(first), imageio.imread(last)
    assert a.shape == b.shape == (240, 320, 3)
    assert a.astype(float).std() > 20.0  # grey levels: floor, sky and robot, not a blank image
    moved = np.any(a != b, axis=2)
    assert moved.sum() > 200  # pixels: the arm and the hand's markers moved 0.1 m


def _project(scene: mujoco.MjvScene, point: np.ndarray, width: int, height: int) -> tuple[int, int]:
    """(row, column) of a world point in the image of MuJoCo's first GL camera."""
    camera = scene.camera[0]
    forward, up = np.array(camera.forward), np.array(camera.up)
    right = np.cross(forward, up)
    relative = point - np.array(camera.pos)
    depth = relative @ forward
    x, y = camera.frustum_near * (relative @ right) / depth, camera.frustum_near * (relative @ up) / depth
    half = camera.frustum_width or 0.5 * (camera.frustum_top - camera.frustum_bottom) * width / height  # 0: aspect
    column = (x - (camera.frustum_center - half)) / (2 * half) * width
    row = (camera.frustum_top - y) / (camera.frustum_top - camera.frustum_bottom) * height
    return int(row), int(column)


def test_markers_drawn_at_the_task_frame(run):
    index = [len(run.record.t) - 1]
    plain = next(render.render_frames(run, index, dataclasses.replace(SMALL, markers=False)))
    marked = next(render.render_frames(run, index, SMALL))
    view = render.RobotView(run.robot, None, SMALL)
    offscreen = render.Offscreen(view.model, SMALL, view.capacity())
    view.aim(offscreen.camera, SMALL)
    view.set(run.record.q[-1])
    offscreen.render(view.data)
    tip = view.frames()[0].translation
    row, column = _project(offscreen.scene, tip, SMALL.width, SMALL.height)
    offscreen.close()
    changed = np.any(plain != marked, axis=2)
    assert changed.sum() > 30
    rows, columns = np.nonzero(changed)
    distance = np.hypot(rows - row, columns - column)  # pixels
    assert distance.min() < 6  # the triad starts at the frame's origin (its spheres sit inside the closed fingers)
    assert np.median(distance) < 40  # the triad, spheres and path are near the hand, nothing elsewhere


def test_view_without_display_is_one_line(capsys):
    assert main(["simulate", "panda", "--view"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--view needs a display" in err


@pytest.mark.parametrize("flag, name, expected", [
    ("--video", "out.avi", "must end in .mp4"),
    ("--snapshot", "out.jpg", "must end in .png"),
    ("--snapshot", "missing/out.png", "does not exist"),
])
def test_bad_paths_are_one_line(tmp_path, capsys, flag, name, expected):
    assert main(["simulate", "panda", flag, str(tmp_path / name)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err and str(tmp_path) in err


@pytest.mark.parametrize("extra", [[], ["--snapshot", "x.png", "--snapshot-time", "-1"]])
def test_snapshot_time_needs_a_snapshot(capsys, extra):
    assert main(["simulate", "panda", "--snapshot-time", "0.5", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--snapshot-time" in err


def test_snapshot_time_outside_the_run(run, tmp_path):
    with pytest.raises(InputError, match="outside the recorded run"):
        render.write_snapshot(run, tmp_path / "late.png", 5.0, SMALL)
    assert not list(tmp_path.iterdir())


def test_no_backend_is_one_line(monkeypatch):
    def broken(name):
        raise ImportError(f"no module {name}")

    monkeypatch.setattr(render.importlib, "import_module", broken)
    with pytest.raises(InputError, match="backend 'egl' failed") as error:
        render._gl_context(64, 64)
    assert "\n" not in str(error.value)


def test_frame_indices():
    t = np.arange(301) * 1e-3
    assert render.frame_indices(t, 0.3, 30.0).tolist() == [0, 33, 67, 100, 133, 167, 200, 233, 267]
    assert render.frame_indices(t[:101], 0.3, 30.0).tolist() == [0, 33, 67, 100]  # stopped at 0.1 s


def _still(robot, plant=None, q=None) -> tuple[np.ndarray, np.ndarray, render.RobotView]:
    """(without, with) the stick figure and markers of ``robot`` at ``q`` (default q_start)."""
    view = render.RobotView(robot, plant, SMALL)
    offscreen = render.Offscreen(view.model, SMALL, view.capacity())
    view.aim(offscreen.camera, SMALL)
    view.set(np.asarray(robot.q_start if q is None else q, float))
    targets = [{"p": pose.translation + [0.0, 0.05, 0.0], "R": pose.rotation} if pose is not None else {}
               for pose in view.frames()]
    images = offscreen.render(view.data), offscreen.render(view.data, lambda scene: view.decorate(scene, targets))
    assert offscreen.scene.ngeom < offscreen.scene.maxgeom  # no marker or stick dropped for want of room
    offscreen.close()
    return *images, view


def test_mjcf_robot_shows_its_own_file():
    from symosc.robot import load_robot
    from symosc.sim.mjcf_plant import build_file_plant

    robot = load_robot(Path(__file__).parents[1] / "data" / "mjcf" / "features_arm.xml")
    plant = build_file_plant(robot, 1e-3)
    before = plant.model.vis.global_.offwidth
    bare, marked, view = _still(robot, plant)
    assert view.model is not plant.model and plant.model.vis.global_.offwidth == before  # plant untouched
    assert view.model.ngeom == plant.model.ngeom > 0
    assert bare.astype(float).std() > 10.0 and np.any(bare != marked, axis=2).sum() > 30
    moved = np.asarray(robot.q_start, float) + 0.5
    assert np.any(_still(robot, plant, moved)[0] != bare, axis=2).sum() > 100  # the file's geoms follow q


def test_robot_without_visuals_is_a_stick_figure():
    from symosc.robot import load_robot

    robot = load_robot("pa10")  # its URDF has no <visual>
    bare, sticks, view = _still(robot)
    assert view.sticks and not view.bindings
    changed = np.any(bare != sticks, axis=2)
    assert changed.sum() > 500  # pixels: capsules between the joint origins
