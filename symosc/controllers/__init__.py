"""Controller families; each module builds a :class:`ControllerSpec` for a robot."""

from __future__ import annotations

from functools import partial

from symosc.controllers.admittance import JOINT_LAWS, build_admittance_joint
from symosc.controllers.admittance_task import TASK_LAWS, build_admittance_task
from symosc.controllers.ct import build_ct_joint
from symosc.controllers.mrosc import build_mrosc
from symosc.controllers.osc import build_osc
from symosc.controllers.spec import ControllerSpec, FunctionSpec, Port
from symosc.controllers.tpfl import build_tpfl
from symosc.controllers.wu import LAWS as WU_LAWS, build_wu
from symosc.errors import InputError
from symosc.robot import RobotModel

#: Controller name → builder (Vuong eqs. 6, 7, 25-32; Khatib OSC; the admittance paper's
#: eqs. (6), (16), (24)-(29), (33) in joint space and (38), (50)-(53) in task space; Wu, Ott,
#: Dietrich eqs. (8)-(9) osf, (10a-e) hpdplus and hpdplus_eff, (12)-(14) pdmt).
CONTROLLERS = {"osc": partial(build_osc, controller="osc"), "ct_task": partial(build_osc, controller="ct_task"),
               "ct_joint": build_ct_joint, "mrosc": build_mrosc,
               **{law: partial(build_admittance_joint, controller=law) for law in JOINT_LAWS},
               **{law: partial(build_admittance_task, controller=law) for law in TASK_LAWS},
               **{law: partial(build_wu, controller=law) for law in WU_LAWS}, "tpfl": build_tpfl}


def build_controller(robot: RobotModel, controller: str = "osc") -> ControllerSpec:
    """Build the named controller for ``robot``.

    Raises:
        InputError: unknown controller name.
    """
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller '{controller}' (available: {', '.join(sorted(CONTROLLERS))})")
    return CONTROLLERS[controller](robot)


__all__ = ["CONTROLLERS", "ControllerSpec", "FunctionSpec", "Port", "build_controller"]
