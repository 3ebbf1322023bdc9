"""Pictures of a closed-loop run: MP4 video, PNG snapshot, MuJoCo's passive viewer.

A run is rendered after it ends, from its record (``SimRecord.q`` at every control step),
in a MuJoCo model of its own: the simulated plant and its data are never touched, so the
simulated numbers are the same with and without pictures.

What is drawn:

* The robot. A URDF robot shows the ``<visual>`` geometry that Pinocchio loads (meshes
  through coal, any format it reads, plus primitives), each shape on a mocap body whose
  pose is Pinocchio's frame pose at q (the geometry rides on its link's frame, which
  survives joint locking); a robot with no ``<visual>`` is a stick figure (capsules
  between joint origins). An MJCF robot shows its own file's compiled model (a copy of
  the file plant) at q; other trees of the file stay at their start pose.
* Markers per task (user geoms of the scene): the current task frame as an RGB axes
  triad (x red, y green, z blue, 8 cm) with a small sphere at its origin; the reference
  (desired pose at t) as a translucent sphere and a thinner triad. Position tasks show no
  triads, orientation tasks no desired sphere; joint and Euler tasks have no reference
  marker.
* A floor under the robot and a camera fixed on the centre of the robot's start pose.

Offscreen OpenGL: ``MUJOCO_GL`` (``egl``, ``osmesa``, ``glfw``, ``cgl``) chooses the backend; unset,
a display (``DISPLAY``/``WAYLAND_DISPLAY``) means GLFW, none means EGL (headless, Mesa's
libEGL). Files are written to a temporary name in the target folder, then renamed.
"""

from __future__ import annotations

import copy
import importlib
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from symosc.errors import InputError

VIDEO_SUFFIXES = (".mp4",)
SNAPSHOT_SUFFIXES = (".png",)
AXIS_LENGTH = 0.08  # m, triad of the current task frame
AXIS_RADIUS = 0.004  # m
SPHERE_RADIUS = 0.02  # m, reference sphere
PATH_SAMPLES = 60  # points of the drawn reference path
VIEWER_FPS = 60.0  # frames per simulated second of --view
TASK_COLOURS = ((1.0, 0.8, 0.0), (0.0, 0.8, 1.0), (1.0, 0.3, 0.9), (0.4, 1.0, 0.3), (1.0, 0.5, 0.2))


@dataclass(frozen=True)
class RenderOptions:
    """Picture options.

    Attributes:
        width, height: image size (pixels); even for a video (yuv420p).
        fps: video frame rate (frames per simulated second).
        markers: draw the task-frame and reference markers.
        azimuth, elevation: camera angles (degrees).
    """

    width: int = 640
    height: int = 480
    fps: float = 30.0
    markers: bool = True
    azimuth: float = 160.0
    elevation: float = -25.0


def check_output(path: str | Path, suffixes: tuple[str, ...], what: str) -> Path:
    """``path`` as an output file of kind ``what``: a known suffix, a folder that exists.

    Raises:
        InputError: another suffix, a missing parent folder, or a folder at ``path``.
    """
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise InputError(f"{path}: {what} must end in {', '.join(suffixes)}")
    if not path.parent.is_dir():
        raise InputError(f"{path}: folder {path.parent} does not exist")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not a {what} file")
    return path


def check_request(video: str | Path | None, snapshot: str | Path | None, view: bool,
                  snapshot_time: float | None = None) -> None:
    """Refuse, before a run, pictures it could not give (see :func:`check_output`,
    :func:`require_display`; a snapshot time without a snapshot, or negative)."""
    if snapshot_time is not None and (snapshot is None or not snapshot_time >= 0.0):
        raise InputError(f"--snapshot-time {snapshot_time:g} s: needs --snapshot FILE.png and a time >= 0")
    if video is not None:
        check_output(video, VIDEO_SUFFIXES, "a video")
    if snapshot is not None:
        check_output(snapshot, SNAPSHOT_SUFFIXES, "a snapshot")
    if view:
        require_display()


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def require_display() -> None:
    """Raise unless a display exists for MuJoCo's (GLFW) viewer.

    Raises:
        InputError: neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` is set (Linux).
    """
    if sys.platform.startswith("linux") and not _has_display():
        raise InputError("--view needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
                         "use --video FILE.mp4 or --snapshot FILE.png to render offscreen")


def _gl_context(width: int, height: int):
    """An OpenGL context of MuJoCo's Python bindings, made current (see module docstring).

    Raises:
        InputError: the backend cannot start (one line naming it and what to set).
    """
    backend = os.environ.get("MUJOCO_GL", "").strip().lower()
    if backend not in ("egl", "osmesa", "glfw", "cgl"):
        backend = "egl" if not _has_display() and sys.platform.startswith("linux") else "glfw"
    try:
        context = importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
        context.make_current()
    except Exception as error:  # a missing libEGL/libOSMesa, no display for GLFW, no device
        raise InputError(f"offscreen rendering: OpenGL backend '{backend}' failed ({error}); headless Linux "
                         "needs Mesa's libEGL (MUJOCO_GL=egl) or libOSMesa (MUJOCO_GL=osmesa)") from None
    return context


class Offscreen:
    """An offscreen MuJoCo renderer for one model (``mjr_render`` into an RGB array).

    Args:
        model: the render model (its ``vis.global_.offwidth/offheight`` at least the size).
        options: size and camera angles.
        max_geom: capacity of the scene (model geoms plus markers).
    """

    def __init__(self, model: mujoco.MjModel, options: RenderOptions, max_geom: int = 10000):
        self.model, self.options = model, options
        self.context = _gl_context(options.width, options.height)
        self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self.option, self.camera = mujoco.MjvOption(), mujoco.MjvCamera()
        self.viewport = mujoco.MjrRect(0, 0, options.width, options.height)

    def render(self, data: mujoco.MjData, extra=None) -> np.ndarray:
        """RGB image (height, width, 3) uint8 of ``data``; ``extra(scene)`` adds user geoms."""
        mujoco.mjv_updateScene(self.model, data, self.option, None, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        if extra is not None:
            extra(self.scene)
        self.context.make_current()
        mujoco.mjr_render(self.viewport, self.scene, self.mjr)
        rgb = np.empty((self.options.height, self.options.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, self.viewport, self.mjr)
        return np.flipud(rgb).copy()

    def close(self) -> None:
        self.mjr.free()
        self.context.free()


def _add_geom(scene: mujoco.MjvScene, kind, size, pos, mat, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], kind, np.asarray(size, float), np.asarray(pos, float),
                        np.asarray(mat, float).reshape(-1), np.asarray(rgba, np.float32))
    scene.ngeom += 1


def _add_segment(scene: mujoco.MjvScene, kind, radius: float, a, b, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), np.eye(3).reshape(-1), np.asarray(rgba, np.float32))
    mujoco.mjv_connector(geom, kind, radius, np.asarray(a, float), np.asarray(b, float))
    scene.ngeom += 1


def _polyline(scene, points: np.ndarray, radius: float, rgba) -> None:
    for a, b in zip(points[:-1], points[1:]):
        if np.linalg.norm(b - a) > 1e-9:
            _add_segment(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, radius, a, b, rgba)


def _triad(scene, p, R, length: float, radius: float, alpha: float) -> None:
    for axis in range(3):
        rgba = np.r_[np.eye(3)[axis], alpha]
        _add_segment(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, radius, p, p + length * R[:, axis], rgba)


def add_markers(scene: mujoco.MjvScene, robot, frames: list, targets: list[dict], size: float = 1.0,
                paths: list | None = None) -> None:
    """Markers of the current task frames and their references (see module docstring).

    Args:
        scene: the scene to append user geoms to.
        robot: the robot (its tasks).
        frames: per task, the current frame pose (pin.SE3, world) or None (joint task).
        targets: per task, the full reference of :meth:`References.at` ({"p", "R"} for
            frame tasks).
        size: scale of the markers (1: an 8 cm triad).
        paths: per task, the reference positions over the run (n, 3) m drawn as a thin
            line, or None.
    """
    sphere = mujoco.mjtGeom.mjGEOM_SPHERE
    for i, (task, pose, target) in enumerate(zip(robot.tasks, frames, targets)):
        if pose is None:
            continue
        colour = TASK_COLOURS[i % len(TASK_COLOURS)]
        p, R = pose.translation, pose.rotation
        _add_geom(scene, sphere, [0.4 * size * SPHERE_RADIUS] * 3, p, np.eye(3), np.r_[colour, 1.0])
        if task.kind == "euler" or task.has_orientation:
            _triad(scene, p, R, size * AXIS_LENGTH, size * AXIS_RADIUS, 1.0)
        if "p" not in target:
            continue
        if task.has_position:
            _add_geom(scene, sphere, [size * SPHERE_RADIUS] * 3, target["p"], np.eye(3), np.r_[colour, 0.45])
            if paths is not None and paths[i] is not None:
                _polyline(scene, paths[i], 0.6 * size * AXIS_RADIUS, np.r_[colour, 0.8])
        if task.has_orientation:
            at = target["p"] if task.has_position else p
            _triad(scene, at, target["R"], 1.3 * size * AXIS_LENGTH, 0.5 * size * AXIS_RADIUS, 0.5)


def _coal_geom(spec: mujoco.MjSpec, body, name: str, shape, rgba) -> bool:
    """One MuJoCo geom on ``body`` for a coal shape (mesh or primitive); False if unknown."""
    kind = type(shape).__name__
    geom = body.add_geom(name=name, contype=0, conaffinity=0, group=1, rgba=np.asarray(rgba, float))
    if kind.startswith("BVHModel"):
        faces = np.array([[shape.tri_indices(i)[k] for k in range(3)] for i in range(shape.num_tris)], dtype=np.int32)
        mesh = spec.add_mesh(name=name, uservert=np.asarray(shape.vertices(), float).reshape(-1).tolist(),
                             userface=faces.reshape(-1).tolist())
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # open visual meshes have no volume
        geom.type, geom.meshname = mujoco.mjtGeom.mjGEOM_MESH, name
    elif kind == "Sphere":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [shape.radius, 0, 0]
    elif kind in ("Cylinder", "Capsule"):
        geom.type = mujoco.mjtGeom.mjGEOM_CYLINDER if kind == "Cylinder" else mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.size = [shape.radius, shape.halfLength, 0]
    elif kind == "Box":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_BOX, np.asarray(shape.halfSide, float)
    else:
        spec.delete(geom)
        return False
    return True


def _visuals(robot):
    """(visual GeometryModel of the full URDF, its model) or None: no file, no visuals."""
    from symosc._paths import example_robot_data_dir

    try:
        full = pin.buildModelFromUrdf(str(robot.source))
        dirs = [str(robot.source.parent), str(example_robot_data_dir().parent.parent)]
        geometry = pin.buildGeomFromUrdf(full, str(robot.source), pin.VISUAL, package_dirs=dirs)
    except Exception:  # a mesh it cannot find or read: the stick figure instead
        return None
    return (geometry, full) if geometry.ngeoms else None


def _floor(spec: mujoco.MjSpec, z: float) -> None:
    grid = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                            rgb1=[0.62, 0.66, 0.70], rgb2=[0.52, 0.56, 0.60], width=256, height=256)
    material = spec.add_material(name="grid", texrepeat=[6, 6], reflectance=0.0)  # no reflection pass: 1.6x faster
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = grid.name
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.75, 0.82, 0.90], rgb2=[0.95, 0.96, 0.98], width=64, height=64)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], pos=[0, 0, z], material="grid",
                            contype=0, conaffinity=0)
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.55, 0.55, 0.55]
    spec.worldbody.add_light(pos=[0, 0, z + 3.0], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             diffuse=[0.6, 0.6, 0.6], castshadow=False)  # shadows: 2x slower in software GL


class RobotView:
    """A render model showing ``robot`` at a configuration (see module docstring).

    Args:
        robot: the nominal robot.
        plant: the run's file plant (MJCF robot), or None (URDF: Pinocchio's visuals).
        options: image size (the offscreen buffer).
    """

    def __init__(self, robot, plant, options: RenderOptions):
        from symosc.sim.loop import StateMap

        self.robot, self.pin_data = robot, robot.model.createData()
        pin.framesForwardKinematics(robot.model, self.pin_data, np.asarray(robot.q_start, float))
        points = np.array([M.translation for M in self.pin_data.oMf])  # m, world, at q_start
        self.center = 0.5 * (points.min(0) + points.max(0))
        self.radius = max(0.5 * float(np.linalg.norm(points.max(0) - points.min(0))), 0.25)
        self.marker_size = float(np.clip(self.radius / 0.5, 1.0, 2.0))  # 1: a robot up to 0.5 m in radius
        self.bindings, self.sticks, self.states = [], False, None
        if plant is not None:
            self.model = copy.deepcopy(plant.model)  # the plant itself stays untouched
            self.states = StateMap(robot.model, self.model, plant.drive)
        else:
            spec = mujoco.MjSpec()
            spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
            _floor(spec, float(points[:, 2].min()) - 0.002)
            found = _visuals(robot)
            for index, item in enumerate(found[0].geometryObjects if found else ()):
                frame = found[1].frames[item.parentFrame]
                if not robot.model.existFrame(frame.name):
                    continue
                body = spec.worldbody.add_body(name=f"visual{index}", mocap=True)
                rgba = item.meshColor if np.any(np.asarray(item.meshColor)[:3] > 0) else [0.8, 0.8, 0.8, 1.0]
                if _coal_geom(spec, body, f"visual{index}", item.geometry, rgba):  # mocap i ↔ bindings[i]
                    self.bindings.append((robot.model.getFrameId(frame.name), frame.placement.inverse() * item.placement))
                else:
                    spec.delete(body)
            self.sticks = not self.bindings
            self.model = spec.compile()
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, options.width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, options.height)
        self.data = mujoco.MjData(self.model)

    def capacity(self) -> int:
        """Scene geoms needed: the model's, the stick figure's, every task's markers and path."""
        return self.model.ngeom + self.robot.model.njoints + len(self.robot.tasks) * (12 + PATH_SAMPLES)

    def set(self, q: np.ndarray) -> None:
        """Show configuration ``q`` (Pinocchio convention)."""
        pin.framesForwardKinematics(self.robot.model, self.pin_data, q)
        if self.states is not None:
            self.states.write(self.data, q, np.zeros(self.robot.nv))
        for mocap, (frame, offset) in enumerate(self.bindings):
            M = self.pin_data.oMf[frame] * offset
            self.data.mocap_pos[mocap] = M.translation
            xyzw = pin.Quaternion(M.rotation).coeffs()
            self.data.mocap_quat[mocap] = [xyzw[3], xyzw[0], xyzw[1], xyzw[2]]
        mujoco.mj_kinematics(self.model, self.data)

    def frames(self) -> list:
        """Current pose (pin.SE3, world) of each task frame, None for a joint task."""
        model = self.robot.model
        return [None if task.kind == "joints" else self.pin_data.oMf[model.getFrameId(task.frame)]
                for task in self.robot.tasks]

    def reference_paths(self, references, t_end: float, samples: int = PATH_SAMPLES) -> list:
        """Per task, its reference positions at ``samples`` times in [0, t_end] (n, 3) m,
        None for a task without position rows."""
        if references is None:
            return [None] * len(self.robot.tasks)
        targets = [references.at(t)[1] for t in np.linspace(0.0, t_end, samples)]
        return [np.array([target[i]["p"] for target in targets]) if task.has_position and "p" in targets[0][i]
                else None for i, task in enumerate(self.robot.tasks)]

    def decorate(self, scene: mujoco.MjvScene, targets: list[dict] | None, paths: list | None = None) -> None:
        """The stick figure (robots without visuals) and, with ``targets``, the markers."""
        if self.sticks:
            model, data = self.robot.model, self.pin_data
            for j in range(1, model.njoints):
                a, b = data.oMi[model.parents[j]].translation, data.oMi[j].translation
                if np.linalg.norm(b - a) > 1e-6:
                    _add_segment(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.02, a, b, [0.75, 0.75, 0.78, 1.0])
            for task, pose in zip(self.robot.tasks, self.frames()):
                if pose is not None:
                    joint = data.oMi[model.frames[model.getFrameId(task.frame)].parentJoint].translation
                    _add_segment(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.015, joint, pose.translation,
                                 [0.6, 0.6, 0.65, 1.0])
        if targets is not None:
            add_markers(scene, self.robot, self.frames(), targets, self.marker_size, paths)

    def aim(self, camera: mujoco.MjvCamera, options: RenderOptions) -> None:
        """Free camera on the centre of the start pose, the whole robot in view."""
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = self.center
        camera.distance = 2.8 * self.radius
        camera.azimuth, camera.elevation = options.azimuth, options.elevation


def frame_indices(t: np.ndarray, duration: float, fps: float) -> np.ndarray:
    """Record samples shown by a video: frame i at i / fps s (i < duration · fps), the
    nearest control step, cut at the record's end (an early-stopped run)."""
    times = np.arange(int(round(duration * fps))) / fps
    times = times[times <= t[-1] + 1e-12]
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    return np.minimum(np.rint(times / dt).astype(int), len(t) - 1)


def _atomic(path: Path, write) -> None:
    """``write(temporary path)`` in ``path``'s folder, then rename it to ``path``."""
    handle, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    try:
        write(name)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(name, 0o666 & ~umask)  # mkstemp's 0600 is for the temporary name only
        os.replace(name, path)
    except BaseException:
        Path(name).unlink(missing_ok=True)
        raise


def render_frames(result, indices, options: RenderOptions = RenderOptions()):
    """Images (height, width, 3) uint8 of the record samples ``indices`` of a run.

    Args:
        result: a :class:`~symosc.sim.run.SimulationResult` (with its references).
        indices: record sample indices (control steps).
        options: picture options.

    Yields:
        One RGB image per index.
    """
    view = RobotView(result.robot, result.plant, options)
    renderer = Offscreen(view.model, options, max_geom=view.capacity())
    view.aim(renderer.camera, options)
    record = result.record
    paths = view.reference_paths(result.references, record.t[-1]) if options.markers else None
    try:
        for k in indices:
            view.set(record.q[k])
            targets = result.references.at(record.t[k])[1] if options.markers else None
            yield renderer.render(view.data, lambda scene: view.decorate(scene, targets, paths))
    finally:
        renderer.close()


def write_video(result, path: str | Path, options: RenderOptions = RenderOptions()) -> int:
    """Write the run as an MP4 (H.264, ``options.fps``) to ``path``; return the frame count.

    Raises:
        InputError: a bad path (see :func:`check_output`), an odd image size, or a
            backend that cannot start.
    """
    import imageio.v2 as imageio

    path = check_output(path, VIDEO_SUFFIXES, "a video")
    if options.width % 2 or options.height % 2:
        raise InputError(f"{path}: video size {options.width}x{options.height} must be even (H.264 yuv420p)")
    indices = frame_indices(result.record.t, result.scenario.duration, options.fps)

    def write(name: str) -> None:
        with imageio.get_writer(name, format="FFMPEG", fps=options.fps, codec="libx264", macro_block_size=1,
                                pixelformat="yuv420p", ffmpeg_log_level="error") as writer:
            for image in render_frames(result, indices, options):
                writer.append_data(image)

    _atomic(path, write)
    return len(indices)


def snapshot_index(t: np.ndarray, time_s: float | None) -> int:
    """Record sample at ``time_s`` (s; None: the last).

    Raises:
        InputError: a time outside the recorded run.
    """
    if time_s is None:
        return len(t) - 1
    if not (0.0 <= time_s <= t[-1] + 1e-12):
        raise InputError(f"--snapshot-time {time_s:g} s is outside the recorded run [0, {t[-1]:g}] s")
    return int(np.argmin(np.abs(t - time_s)))


def write_snapshot(result, path: str | Path, time_s: float | None = None,
                   options: RenderOptions = RenderOptions()) -> None:
    """Write one frame of the run (at ``time_s`` s, default the last sample) as a PNG."""
    import imageio.v2 as imageio

    path = check_output(path, SNAPSHOT_SUFFIXES, "a snapshot")
    index = snapshot_index(result.record.t, time_s)
    image = next(iter(render_frames(result, [index], options)))
    _atomic(path, lambda name: imageio.imwrite(name, image, format="PNG"))


def view_run(result, options: RenderOptions = RenderOptions()) -> None:
    """Replay the run in MuJoCo's passive viewer at real time (needs a display)."""
    import time

    import mujoco.viewer

    require_display()
    view = RobotView(result.robot, result.plant, options)
    record = result.record
    paths = view.reference_paths(result.references, record.t[-1]) if options.markers else None
    with mujoco.viewer.launch_passive(view.model, view.data) as viewer:
        view.aim(viewer.cam, options)
        start = time.perf_counter()
        for k in frame_indices(record.t, result.scenario.duration, VIEWER_FPS):
            if not viewer.is_running():
                break
            view.set(record.q[k])
            with viewer.lock():
                viewer.user_scn.ngeom = 0
                view.decorate(viewer.user_scn, result.references.at(record.t[k])[1] if options.markers else None, paths)
            viewer.sync()
            time.sleep(max(0.0, record.t[k] - (time.perf_counter() - start)))
