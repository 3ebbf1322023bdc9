"""Where symosc finds the files it ships: templates and built-in robot folders."""

from __future__ import annotations

import importlib.resources
from pathlib import Path


def _shipped(package: str, fallback: str) -> Path:
    """Folder of shipped data: the installed ``package``, else the repository folder."""
    try:
        path = Path(str(importlib.resources.files(package)))
        if path.is_dir():
            return path
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parent.parent / fallback


def templates_dir() -> Path:
    """The folder of code templates (top-level ``templates/``)."""
    return _shipped("symosc.templates", "templates")


def robots_dir() -> Path:
    """The folder of built-in robots (top-level ``robots/``)."""
    return _shipped("symosc.robots", "robots")


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder installed by the ``example-robot-data`` wheel."""
    import importlib.metadata

    dist = importlib.metadata.distribution("example-robot-data")
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
