"""numpy reference of the tpfl law (Basso & Pettersen eqs. 65-66, 71, 77, 86, 91, Algorithm 1)
and of the Sentis–Khatib law (20)-(25), on Pinocchio and the numeric hydrodynamic model.

Independent of the generated code: M and h from Pinocchio's CRBA and RNEA plus
:func:`symosc.hydro.hydro_forces`; frame Jacobians and J̇q̇ from Pinocchio
(LOCAL_WORLD_ALIGNED); log3 from Pinocchio; d/dt J_l(φ)⁻¹ by complex step; the rank
decision from scipy's pivoted QR (xGEQP3); Algorithm 1 with the dropped rows actually
removed (reduced matrices of size m̌), and A⁻¹ by numpy's inverse.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import scipy.linalg

from symosc.controllers.tpfl_form import RANK_TOLERANCE
from symosc.hydro import hydro_forces, hydro_model


def dynamics(robot, q, v):
    """M (with added mass) and h = C q̇ + D q̇ + G (with hydrodynamics, Basso eq. 89b)."""
    model = robot.model
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, data, q, v, np.zeros(model.nv))
    hydro = hydro_model(robot)
    if hydro is not None:
        forces = hydro_forces(hydro, model, q, v)
        M = M + forces.M_A
        h = h + forces.h_A + forces.D + forces.G_B
    return M, h


def left_jacobian_inverse(phi):
    """J_l(φ)⁻¹ of SO(3) (works on complex φ, for the complex step)."""
    t2 = phi @ phi
    K = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    if abs(t2) < 1e-4:
        c = 1 / 12 + t2 / 720 + t2 * t2 / 30240
    else:
        t = np.sqrt(t2)
        c = 1 / t2 - (1 + np.cos(t)) / (2 * t * np.sin(t))
    return np.eye(3) - 0.5 * K + c * K @ K


def task_terms(robot, task, q, v, references, i):
    """y_i, J_i = ∂y_i/∂q and J̇_i q̇ of one task (the tpfl module's definitions)."""
    model = robot.model
    rows = list(task.rows)
    if task.kind == "joints":
        theta = pin.difference(model, pin.neutral(model), q)[rows]
        return theta - references[f"x{i}_d"], np.eye(model.nv)[rows], np.zeros(task.dim)
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    fid = model.getFrameId(task.frame)
    placement = pin.updateFramePlacement(model, data, fid)
    Jg = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    dJg = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
    y, J, dJdq = np.zeros(6), np.zeros((6, model.nv)), np.zeros(6)
    R_d = references[f"R{i}_d"] if task.has_orientation else np.eye(3)
    if task.has_position:
        y[0:3] = R_d.T @ (placement.translation - references[f"x{i}_d"])
        J[0:3] = R_d.T @ Jg[0:3]
        dJdq[0:3] = R_d.T @ dJg[0:3]
    if task.has_orientation:
        phi = pin.log3(R_d.T @ placement.rotation)
        rate = R_d.T @ Jg[3:6] @ v
        J_inv = left_jacobian_inverse(phi)
        step = 1e-30
        dJ_inv = left_jacobian_inverse(phi + 1j * step * (J_inv @ rate)).imag / step
        y[3:6] = phi
        J[3:6] = J_inv @ R_d.T @ Jg[3:6]
        dJdq[3:6] = J_inv @ R_d.T @ dJg[3:6] + dJ_inv @ rate
    return y[rows], J[rows], dJdq[rows]


def all_tasks(robot, tasks, q, v, references):
    """Per task (y, J, J̇q̇)."""
    return [task_terms(robot, task, q, v, references, i) for i, task in enumerate(tasks, start=1)]


def kept_rows(P, J):
    """Algorithm 1 step 2: rows of y_i whose columns of P = N_i J_iᵀ are independent."""
    R, pivots = scipy.linalg.qr(P, pivoting=True, mode="r")
    threshold = RANK_TOLERANCE * np.max(np.linalg.norm(J, axis=1))
    rank = int(np.sum(np.abs(np.diag(R)) > threshold))
    return np.sort(pivots[:rank])


def tpfl(robot, tasks, q, v, references, gains):
    """τ, the masks E_i, and the fixed-size A, b of the tpfl law at (q, v)."""
    M, h = dynamics(robot, q, v)
    terms = all_tasks(robot, tasks, q, v, references)
    Minv = np.linalg.inv(M)
    nv = robot.nv
    N = np.eye(nv)
    masks, reduced = [], []  # reduced: (rows kept, Ĵ_i reduced, Ň_i)
    for _, J, _ in terms:
        keep = kept_rows(N @ J.T, J)
        E = np.zeros(J.shape[0])
        E[keep] = 1
        J_r = J[keep]
        Lambda = np.linalg.inv(J_r @ Minv @ N @ J_r.T)  # eq. (17) with Ĵ_i
        reduced.append((keep, J_r, N))
        N = (np.eye(nv) - N @ J_r.T @ Lambda @ J_r @ Minv) @ N  # eq. (19b) with Ĵ_i
        masks.append(E)
    T = np.hstack([N_i @ J_r.T for _, J_r, N_i in reduced])  # Ť, eq. (86)
    J_all = np.vstack([J_r for _, J_r, _ in reduced])
    A_r = J_all @ Minv @ T  # Ǎ (m̌×m̌), eq. (97)
    rhs = []
    for i, ((y, J, dJdq), (keep, _, _)) in enumerate(zip(terms, reduced), start=1):
        dy = J @ v - references[f"v{i}_d"]
        mu = -gains[f"Kp{i}"] * y - gains[f"Kd{i}"] * dy  # eq. (77)
        b = dJdq - J @ Minv @ h  # eq. (65)
        rhs.append((mu - b + references[f"a{i}_d"])[keep])
    u = np.linalg.solve(A_r, np.concatenate(rhs))  # eq. (98)
    tau = T @ u
    # the fixed-size Ǎ and b̌: identity / zero at dropped rows
    E_all = np.concatenate(masks)
    index = np.flatnonzero(E_all)
    A = np.eye(E_all.size)
    A[np.ix_(index, index)] = A_r
    b = np.concatenate([E * (dJdq - J @ Minv @ h) for (_, J, dJdq), E in zip(terms, masks)])
    return tau, masks, A, b


def sentis_khatib(robot, tasks, q, v, references, gains):
    """τ of the Sentis–Khatib law, Basso eqs. (20)-(25), with h = C q̇ + D q̇ + G.

    The coupling of eq. (22) is taken through the whole u_j = Λ_j a_j + d_j + p_j of the
    higher-priority tasks, a_i = μ_i − J_i M⁻¹ Σ_{j<i} N_j J_jᵀ u_j: that is the law the
    closed form (73)-(74) gives (Basso Sec. 4.2's equivalence). With only Λ_j a_j, as
    (22) is printed, the forces d_j + p_j of task j leak into task i's acceleration by
    J_i M⁻¹ N_j J_jᵀ (d_j + p_j) (measured on aiauv: 2.05 m/s² in ÿ_2 at a random state).
    """
    M, h = dynamics(robot, q, v)
    Minv = np.linalg.inv(M)
    nv = robot.nv
    N = np.eye(nv)
    tau = np.zeros(nv)
    coupling = np.zeros(nv)  # Σ_{j<i} N_j J_jᵀ Λ_j a_j
    for i, (y, J, dJdq) in enumerate(all_tasks(robot, tasks, q, v, references), start=1):
        Lambda = np.linalg.inv(J @ Minv @ N @ J.T)  # eq. (17)
        mu = references[f"a{i}_d"] - gains[f"Kd{i}"] * (J @ v - references[f"v{i}_d"]) - gains[f"Kp{i}"] * y  # (23)
        a = mu - J @ Minv @ coupling  # eq. (22)
        d_plus_p = Lambda @ (J @ Minv @ h - dJdq)  # eqs. (24)-(25)
        u = Lambda @ a + d_plus_p  # eq. (21)
        tau += N @ J.T @ u  # eq. (20)
        coupling += N @ J.T @ u
        N = (np.eye(nv) - N @ J.T @ Lambda @ J @ Minv) @ N  # eqs. (18)-(19b)
    return tau
