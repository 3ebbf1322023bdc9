"""Controller families; each module builds a :class:`ControllerSpec` for a robot."""

from __future__ import annotations

from symosc.controllers.spec import ControllerSpec, FunctionSpec, Port
from symosc.errors import InputError
from symosc.robot import RobotModel


def _osc(robot: RobotModel) -> ControllerSpec:
    from symosc.controllers.osc import build_osc

    return build_osc(robot, "osc")


def _ct_task(robot: RobotModel) -> ControllerSpec:
    from symosc.controllers.osc import build_osc

    return build_osc(robot, "ct_task")


def _ct_joint(robot: RobotModel) -> ControllerSpec:
    from symosc.controllers.ct import build_ct_joint

    return build_ct_joint(robot)


def _mrosc(robot: RobotModel) -> ControllerSpec:
    from symosc.controllers.mrosc import build_mrosc

    return build_mrosc(robot)


#: Controller name → builder (Vuong eqs. 6, 7, 25-32; Khatib OSC).
CONTROLLERS = {"osc": _osc, "ct_task": _ct_task, "ct_joint": _ct_joint, "mrosc": _mrosc}


def build_controller(robot: RobotModel, controller: str = "osc") -> ControllerSpec:
    """Build the named controller for ``robot``.

    Raises:
        InputError: unknown controller name.
    """
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller '{controller}' (available: {', '.join(sorted(CONTROLLERS))})")
    return CONTROLLERS[controller](robot)


__all__ = ["CONTROLLERS", "ControllerSpec", "FunctionSpec", "Port", "build_controller"]
