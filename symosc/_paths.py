"""Where symosc finds the files it ships: templates and built-in robot folders."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _shipped(name: str) -> Path:
    """Folder of shipped data: ``symosc/<name>`` when installed (pyproject maps the
    repository's top-level folder there), else the repository's ``<name>/``."""
    installed = _PACKAGE / name
    return installed if installed.is_dir() else _PACKAGE.parent / name


def templates_dir() -> Path:
    """The folder of code templates (top-level ``templates/``)."""
    return _shipped("templates")


def robots_dir() -> Path:
    """The folder of built-in robots (top-level ``robots/``)."""
    return _shipped("robots")


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder installed by the ``example-robot-data`` wheel."""
    import importlib.metadata

    dist = importlib.metadata.distribution("example-robot-data")
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
