"""numpy references of the admittance paper's laws, on Pinocchio quantities only."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from conftest import DATA, pinocchio_quantities, random_state
from euler_oracle import divisor, numpy_euler
from symosc.robot import load_robot


def admittance_robot(name: str):
    """A built-in robot with the paper's ``[admittance]`` maps of ``tests/data/<name>_admittance.toml``
    (given as a --config, so the tests do not depend on the robot's own table)."""
    return load_robot(name, config=DATA / f"{name}_admittance.toml")


def gravity_regressor(model: pin.Model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Y_g (nv × 4 per body) and θ (per body m, m·c) from Pinocchio's joint torque
    regressor at q̇ = q̈ = 0: its columns [m, m c_x, m c_y, m c_z] of each body."""
    data = model.createData()
    Y = pin.computeJointTorqueRegressor(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
    columns = [10 * (k - 1) + c for k in range(1, model.njoints) for c in range(4)]
    theta = np.concatenate([model.inertias[k].toDynamicParameters()[:4] for k in range(1, model.njoints)])
    return Y[:, columns], theta


def coriolis(model: pin.Model, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Pinocchio's C(q, q̇), with Ṁ = C + Cᵀ (the skew-symmetry of eq. (22))."""
    return pin.computeCoriolisMatrix(model, model.createData(), q, v)


def euler_quantities(robot, task, q: np.ndarray, v: np.ndarray):
    """O, J_aω = T⁻¹ J_gω, J̇_aω q̇ of an Euler task's frame (all three angles; Pinocchio's
    rpy maps for xyz, :mod:`euler_oracle`), |det T| and the Pinocchio M, h, g."""
    O, Ja, dJadq, _ = numpy_euler(robot.model, q, v, task.frame, task.convention)
    return O, Ja, dJadq, abs(divisor(O, task.convention)), pinocchio_quantities(robot.model, q, v, [])


def wrapped(angle: np.ndarray) -> np.ndarray:
    """Angles to (−π, π] (rad)."""
    return np.angle(np.exp(1j * angle))


def states(robot, seed: int, count: int):
    """``count`` seeded random states inside 90 % of the joint limits."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q, v = random_state(robot.model, rng)
        yield rng, q, v


def close(actual, expected, rtol: float = 1e-9) -> bool:
    """|actual − expected| ≤ rtol · max(1, |expected|) entrywise-max."""
    actual, expected = np.ravel(actual), np.ravel(expected)
    return np.abs(actual - expected).max() <= rtol * max(1.0, np.abs(expected).max())
