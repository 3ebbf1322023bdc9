"""Python contenders of ``symosc bench``: the same ``osc`` torque written with
Pinocchio's Python bindings + numpy, and with MuJoCo + numpy in the style of robosuite's
OSC (mass matrix by ``mj_fullM``, site Jacobian by ``mj_jacSite``, explicit
``np.linalg.inv`` of M and of Λ⁻¹); and a loaded symosc function called from Python.

Both implement the law of :func:`symosc.controllers.osc.single_task_torque`:
x = g + τ_null, τ = x + JᵀΛ(u − J̇q̇ + J M⁻¹(h − x)), Λ⁻¹ = J M⁻¹ Jᵀ.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from symosc.benchmarking.states import baseline_applies, relative_error
from symosc.robot import RobotModel


def _median_ns(call, count: int, repeats: int, minimum_s: float = 0.05) -> float:
    """Median over ``repeats`` of the mean ns of ``call(i)`` over states i = 0..count-1."""
    call(0)
    times = []
    start = time.perf_counter()
    for i in range(count):
        call(i)
    elapsed = time.perf_counter() - start
    loops = max(1, int(minimum_s / max(elapsed, 1e-9)))
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(loops):
            for i in range(count):
                call(i)
        times.append((time.perf_counter() - start) / (loops * count))
    return 1e9 * float(np.median(times))


def _law(task, M_solve, J, dJdq, h, g, q, dq, e, s: dict, i: int, inv=None):
    """The fused single-task law in numpy; ``M_solve(B)`` = M⁻¹B."""
    rows = list(task.rows)
    J, dJdq, e = J[rows], dJdq[rows], e[rows]
    x = g - s["kd_null"][i, :, 0] * dq - s["kp_null"][i, :, 0] * (q - s["q_rest"][i, :, 0])
    u = s["a1_d"][i, :, 0] + s["kd1"][i, :, 0] * (s["v1_d"][i, :, 0] - J @ dq) + s["kp1"][i, :, 0] * e
    MinvJT = M_solve(J.T)
    Lambda_inv = J @ MinvJT
    rhs = u - dJdq + MinvJT.T @ (h - x)
    force = inv(Lambda_inv) @ rhs if inv is not None else np.linalg.solve(Lambda_inv, rhs)
    return x + J.T @ force


def _error(s: dict, i: int, position, rotation) -> np.ndarray:
    e = np.zeros(6)
    if "x1_d" in s:
        e[:3] = s["x1_d"][i, :, 0] - position
    if "R1_d" in s:
        e[3:] = pin.log3(s["R1_d"][i] @ rotation.T)
    return e


def pinocchio_numpy(robot: RobotModel, s: dict):
    """call(i) → τ of state i with Pinocchio's Python bindings and numpy."""
    model, task = robot.model, robot.tasks[0]
    data = model.createData()
    frame = model.getFrameId(task.frame)
    nv = model.nv
    zero = np.zeros(nv)

    def call(i: int) -> np.ndarray:
        q, dq = s["q"][i, :, 0], s["dq"][i, :, 0]
        M = np.reshape(pin.crba(model, data, q), (nv, nv))  # eigenpy squeezes 1×1 results
        M = np.triu(M) + np.triu(M, 1).T
        h = np.reshape(pin.nonLinearEffects(model, data, q, dq), nv).copy()
        g = np.reshape(pin.computeGeneralizedGravity(model, data, q), nv).copy()
        J = np.reshape(pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED), (6, nv))
        pin.forwardKinematics(model, data, q, dq, zero)
        pin.updateFramePlacement(model, data, frame)
        dJdq = pin.getFrameClassicalAcceleration(model, data, frame, pin.LOCAL_WORLD_ALIGNED).vector
        placement = data.oMf[frame]
        e = _error(s, i, placement.translation, placement.rotation)
        L = np.linalg.cholesky(M)
        return _law(task, lambda B: np.linalg.solve(L.T, np.linalg.solve(L, B)), J, dJdq, h, g, q, dq, e, s, i)

    return call


def mujoco_numpy(robot: RobotModel, s: dict):
    """call(i) → τ of state i with MuJoCo + numpy, robosuite style.

    The plant is :func:`symosc.sim.plant.build_plant` (same inertias, fixed base): per
    call mj_kinematics, mj_comPos, mj_crb (M), mj_comVel, mj_rne (h; again at q̇ = 0 for
    g), mj_jacSite and mj_jacDot; then numpy with explicit inverses.
    """
    import mujoco

    from symosc.sim.plant import build_plant

    model, task = robot.model, robot.tasks[0]
    if model.nq != model.nv:
        raise ValueError("the MuJoCo contender supports fixed-base revolute/prismatic robots")
    mj_model = build_plant(model)
    data = mujoco.MjData(mj_model)
    site = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, task.frame)
    body = int(mj_model.site_bodyid[site])
    nv = mj_model.nv
    M = np.zeros((nv, nv))
    jacp, jacr, dp, dr = (np.zeros((3, nv)) for _ in range(4))
    h = np.zeros(nv)

    def call(i: int) -> np.ndarray:
        q, dq = s["q"][i, :, 0], s["dq"][i, :, 0]
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_kinematics(mj_model, data)
        mujoco.mj_comPos(mj_model, data)
        mujoco.mj_crb(mj_model, data)
        mujoco.mj_fullM(mj_model, data, M)
        mujoco.mj_comVel(mj_model, data)
        mujoco.mj_rne(mj_model, data, 0, h)
        g = h.copy()
        data.qvel[:] = dq
        mujoco.mj_comVel(mj_model, data)
        mujoco.mj_rne(mj_model, data, 0, h)
        mujoco.mj_jacSite(mj_model, data, jacp, jacr, site)
        mujoco.mj_jacDot(mj_model, data, dp, dr, data.site_xpos[site], body)
        J = np.vstack([jacp, jacr])
        dJdq = np.concatenate([dp @ dq, dr @ dq])
        rotation = data.site_xmat[site].reshape(3, 3)
        e = _error(s, i, data.site_xpos[site], rotation)
        Minv = np.linalg.inv(M)
        return _law(task, lambda B: Minv @ B, J, dJdq, h, g, q, dq, e, s, i, inv=np.linalg.inv)

    return call


def symosc_python(loaded, s: dict):
    """(call(i), bound): the generated tau through ``GeneratedFunction.bind`` (preallocated)."""
    function = loaded.tau
    arrays = {p["name"]: np.zeros(p["shape"], order="F") for p in function.inputs}
    bound = function.bind(**arrays)
    names = list(arrays)
    flat = {n: np.asfortranarray(s[n]) for n in names}

    def call(i: int) -> np.ndarray:
        for n in names:
            arrays[n][...] = flat[n][i]
        bound.call()
        return bound.outputs["tau"]

    return call, bound


def time_python(robot: RobotModel, loaded, s: dict, reference: np.ndarray, checks: dict, notes: list,
                repeats: int = 7) -> list[dict]:
    """Rows for the Python contenders, with their torque checked against ``reference``."""
    count = len(s["q"])
    rows = []
    contenders = [("Pinocchio Python + numpy", pinocchio_numpy, "pinocchio_python_tau_max_rel_err"),
                  ("MuJoCo + numpy (robosuite style)", mujoco_numpy, "mujoco_numpy_tau_max_rel_err")]
    if not baseline_applies(robot):
        notes.append("Python contenders skipped: they implement one pose, position or orientation task")
        contenders = []
    for name, make, key in contenders:
        try:
            call = make(robot, s)
        except ValueError as error:
            notes.append(f"{name} skipped: {error}")
            continue
        checks[key] = relative_error(np.array([call(i) for i in range(count)]), reference[:, :, 0])
        rows.append({"name": name, "ns": _median_ns(call, count, repeats)})
    function = loaded.tau
    per_state = [{n: s[n][i] for n in (p["name"] for p in function.inputs)} for i in range(count)]
    rows.append({"name": "symosc tau via Python (dict call)", "ns": _median_ns(lambda i: function(**per_state[i]),
                                                                                 count, repeats)})
    call, bound = symosc_python(loaded, s)
    checks["symosc_python_tau_max_rel_err"] = relative_error(np.array([call(i).copy() for i in range(count)]),
                                                        reference[:, :, 0])
    rows.append({"name": "symosc tau via Python (bind, copy inputs)", "ns": _median_ns(call, count, repeats)})
    call_only = bound.call
    rows.append({"name": "symosc tau via Python (bound call only)", "ns": _median_ns(lambda i: call_only(), count, repeats)})
    return rows
