"""Controller families; each module builds a :class:`ControllerSpec` for a robot."""

from __future__ import annotations

from symosc.controllers.spec import ControllerSpec, FunctionSpec, Port
from symosc.errors import InputError
from symosc.robot import RobotModel


def _osc(robot: RobotModel) -> ControllerSpec:
    from symosc.controllers.osc import build_osc

    return build_osc(robot)


#: Controller name → builder. Later families register here.
CONTROLLERS = {"osc": _osc}


def build_controller(robot: RobotModel, controller: str = "osc") -> ControllerSpec:
    """Build the named controller for ``robot``.

    Raises:
        InputError: unknown controller name.
    """
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller '{controller}' (available: {', '.join(sorted(CONTROLLERS))})")
    return CONTROLLERS[controller](robot)


__all__ = ["CONTROLLERS", "ControllerSpec", "FunctionSpec", "Port", "build_controller"]
