"""Helpers shared by the reproductions: generated folders reused across runs, report output."""

from __future__ import annotations

from symosc.robot import RobotModel
from symosc.sim.run import controller_folder, controller_robot


def folders(robot: RobotModel, errors: dict, controllers, seed: int = 0) -> dict:
    """One generated controller per (model error, controller), for all the runs that use it.

    Args:
        robot: the nominal robot.
        errors: {key: ``model_error`` of :func:`~symosc.sim.run.simulate`}.
        controllers: controller names.
        seed: seed of random mass factors.

    Returns:
        {(key, controller): generated folder}, to pass as ``folder`` with that model error.
    """
    return {(key, controller): controller_folder(controller_robot(robot, error, seed)[1], controller)
            for key, error in errors.items() for controller in controllers}
