"""Public entry points that chain the stages: ``generate`` and ``load``."""

from __future__ import annotations

from pathlib import Path

from symosc.robot import DEFAULT_ROBOT, RobotModel, load_robot

DEFAULT_OUT = Path("generated")


def generate(robot: str | Path | RobotModel = DEFAULT_ROBOT, controller: str = "osc",
             out: str | Path = DEFAULT_OUT, build: bool = True, frame: str | None = None) -> Path:
    """Generate (and compile) a controller: writes ``<out>/<robot>/<controller>/``.

    Args:
        robot: built-in name, robot folder, URDF/MJCF path, or a loaded :class:`RobotModel`.
        controller: controller name (``osc``).
        out: output directory.
        build: compile the shared library too.
        frame: task frame for a bare URDF/MJCF.

    Returns:
        The generated folder.
    """
    from symosc.codegen.render import render, write_folder
    from symosc.controllers import build_controller

    model = robot if isinstance(robot, RobotModel) else load_robot(robot, frame=frame)
    spec = build_controller(model, controller)
    files = render(spec)
    return write_folder(files, Path(out) / model.name / controller, build=build)


def load(folder: str | Path):
    """Load a generated folder as a :class:`symosc.codegen.load.Controller`."""
    from symosc.codegen.load import load_folder

    return load_folder(folder)
