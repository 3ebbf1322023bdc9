"""Shared fixtures and independent numpy references (textbook formulas on Pinocchio)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.robot import builtin_robots

DATA = Path(__file__).parent / "data"
#: Built-in robots of the generic tests (rigid-body, fixed-base oracles, the default osc
#: controller). aiauv (free flyer, hydrodynamics in M, h, g) has its own oracles in
#: tests/robots/test_aiauv.py and tests/test_hydro.py.
BUILTIN = [name for name in builtin_robots() if name != "aiauv"]


def random_state(model: pin.Model, rng: np.random.Generator, margin: float = 0.9):
    """A random configuration inside the joint limits (shrunk by ``margin``) and velocity."""
    lower = np.clip(model.lowerPositionLimit, -np.pi, np.pi)
    upper = np.clip(model.upperPositionLimit, -np.pi, np.pi)
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        iq, nq_j, nv_j = model.idx_qs[j], model.nqs[j], model.nvs[j]
        if nq_j == nv_j == 1:
            mid, half = 0.5 * (lower[iq] + upper[iq]), 0.5 * (upper[iq] - lower[iq])
            q[iq] = mid + margin * half * rng.uniform(-1, 1)
        elif nq_j == 2:  # continuous joint: (cos, sin)
            angle = rng.uniform(-np.pi, np.pi)
            q[iq:iq + 2] = np.cos(angle), np.sin(angle)
        else:  # free flyer / spherical: position in a 1 m box, uniform unit quaternion
            quaternion = rng.standard_normal(4)
            quaternion /= np.linalg.norm(quaternion)
            q[iq + nq_j - 4: iq + nq_j] = quaternion
            q[iq: iq + nq_j - 4] = rng.uniform(-1, 1, nq_j - 4)
    return q, rng.standard_normal(model.nv)


def pinocchio_quantities(model: pin.Model, q: np.ndarray, v: np.ndarray, frames: list[str]):
    """M (symmetrised), h, g, and per frame J (LOCAL_WORLD_ALIGNED) and J̇q̇ from Pinocchio."""
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, data, q, v, np.zeros(model.nv))
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    out = {"M": M, "h": h, "g": g, "J": [], "dJdq": [], "placement": [], "model": model, "q": q, "v": v}
    for name in frames:
        fid = model.getFrameId(name)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED).reshape(6, model.nv)
        out["J"].append(J)
        out["dJdq"].append(pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector)
        out["placement"].append(data.oMf[fid].copy())
    return out


def task_matrices(robot, quantities):
    """J_i and J̇_i q̇ of the robot's tasks from Pinocchio's frame quantities (Euler tasks:
    kept rows of J_a = T(O)⁻¹ J_gω and J̇_a q̇, the admittance paper's eq. (39), from
    :func:`euler_oracle.numpy_euler` on Pinocchio's rpy maps)."""
    from euler_oracle import numpy_euler

    Js, dJdqs, k = [], [], 0
    for task in robot.tasks:
        if task.kind == "joints":
            Js.append(np.eye(robot.nv)[list(task.rows)])
            dJdqs.append(np.zeros(task.dim))
        elif task.kind == "euler":
            _, Ja, dJadq, _ = numpy_euler(quantities["model"], quantities["q"], quantities["v"], task.frame,
                                          task.convention)
            Js.append(Ja[list(task.rows)])
            dJdqs.append(dJadq[list(task.rows)])
            k += 1
        else:
            Js.append(quantities["J"][k][list(task.rows)])
            dJdqs.append(quantities["dJdq"][k][list(task.rows)])
            k += 1
    return Js, dJdqs


def textbook_opspace(M, h, g, Js, dJdqs):
    """Basso eqs. (16-19, 24-25) with explicit inverses: the numpy oracle."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    N = np.eye(n)
    out = {"Lambda": [], "Jbar": [], "N": [N], "mu": [], "p": []}
    for J, dJdq in zip(Js, dJdqs):
        Lambda = np.linalg.inv(J @ Minv @ N @ J.T)
        Jbar = Minv @ N @ J.T @ Lambda
        out["Lambda"].append(Lambda)
        out["Jbar"].append(Jbar)
        out["mu"].append(Lambda @ (J @ Minv @ (h - g) - dJdq))
        out["p"].append(Lambda @ J @ Minv @ g)
        N = (np.eye(n) - N @ J.T @ Jbar.T) @ N
        out["N"].append(N)
    return out


def frame_tasks(robot) -> list[str]:
    return [task.frame for task in robot.tasks if task.kind != "joints"]


@pytest.fixture(scope="session")
def generated(tmp_path_factory):
    """Generate (once per session) and load the ``osc`` controller of a built-in robot."""
    out = tmp_path_factory.mktemp("generated")
    cache = {}

    def get(name: str):
        if name not in cache:
            folder = symosc.generate(name, "osc", out=out)
            cache[name] = symosc.load(folder)
        return cache[name]

    return get
