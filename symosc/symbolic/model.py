"""Stage 2: :class:`RobotModel` → :class:`SymbolicModel` (CasADi SX).

Recursive algorithms in the world convention (Featherstone, *Rigid Body Dynamics
Algorithms*, ch. 5-6; Pinocchio's world-frame variants): one forward pass gives joint
placements, world motion subspaces S_w, spatial velocities V and velocity-product
accelerations A (q̈ = 0, no gravity). From them:

- frame placement, frame Jacobian J (LOCAL_WORLD_ALIGNED: frame origin, world axes,
  linear rows first) and J̇q̇ (classical acceleration of the frame origin at q̈ = 0);
- M by the composite-rigid-body algorithm, M_ij = S_iᵀ I^c_j S_j (i ancestor of j);
- h = C(q, q̇)q̇ + g(q) by the recursive Newton–Euler algorithm with a_0 = -gravity;
- g from the composite inertias;
- C with Ṁ − 2C skew-symmetric from the Christoffel symbols of M.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from symosc.robot import RobotModel
from symosc.symbolic.spatial import (
    constant, cross_force, cross_motion, inertia_times, joint_transform, skew,
)


@dataclass(frozen=True, eq=False)
class SymbolicModel:
    """Symbolic kinematics and dynamics of a robot, in CasADi SX.

    Attributes:
        robot: the source :class:`RobotModel`.
        q: configuration symbols (nq), Pinocchio's ordering and joint conventions.
        dq: velocity symbols (nv), rad/s or m/s (free-flyer: local frame).
        M: joint-space inertia matrix (nv×nv), kg·m² (Basso eq. 5).
        h: C(q, q̇) q̇ + g(q) (nv), N·m.
        g: gravity torque (nv), N·m.
        placements: per joint (universe first) world rotation R and position p (m).
        subspaces: per joint the world motion subspace S_w (6×nv_j, at the world origin).
        velocities: per joint the world spatial velocity (linear at origin, angular).
        accelerations: per joint the world spatial acceleration at q̈ = 0, no gravity.
    """

    robot: RobotModel
    q: ca.SX
    dq: ca.SX
    M: ca.SX
    h: ca.SX
    g: ca.SX
    placements: tuple
    subspaces: tuple
    velocities: tuple
    accelerations: tuple

    def _frame(self, name: str):
        model = self.robot.model
        frame = model.frames[model.getFrameId(name)]
        R_joint, p_joint = self.placements[frame.parentJoint]
        R = ca.mtimes(R_joint, constant(frame.placement.rotation))
        p = p_joint + ca.mtimes(R_joint, constant(frame.placement.translation))
        return frame.parentJoint, R, p

    def frame_placement(self, name: str) -> tuple[ca.SX, ca.SX]:
        """World rotation (3×3) and position (m) of frame ``name``."""
        _, R, p = self._frame(name)
        return R, p

    def frame_jacobian(self, name: str) -> ca.SX:
        """6×nv Jacobian of frame ``name``: origin velocity (m/s) and ω (rad/s), world axes."""
        joint, _, p = self._frame(name)
        model = self.robot.model
        J = ca.SX.zeros(6, model.nv)
        for k in _support(model, joint):
            S = self.subspaces[k]
            for c in range(model.nvs[k]):
                column = model.idx_vs[k] + c
                J[0:3, column] = S[0:3, c] + ca.cross(S[3:6, c], p)
                J[3:6, column] = S[3:6, c]
        return J

    def frame_dJdq(self, name: str) -> ca.SX:
        """J̇q̇ of frame ``name``: classical acceleration of its origin at q̈ = 0 (m/s², rad/s²)."""
        joint, _, p = self._frame(name)
        v_lin, omega = self.velocities[joint]
        a_lin, alpha = self.accelerations[joint]
        v_point = v_lin + ca.cross(omega, p)
        return ca.vertcat(a_lin + ca.cross(alpha, p) + ca.cross(omega, v_point), alpha)

    def coriolis_matrix(self) -> ca.SX:
        """C(q, q̇) from the Christoffel symbols, so that Ṁ − 2C is skew-symmetric.

        C_ij = Σ_k ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k, written as
        C = ½(Ṁ + ∂(M q̇)/∂q − ∂(M q̇)/∂qᵀ), hence Ṁ − 2C = (∂(M q̇)/∂q)ᵀ − ∂(M q̇)/∂q.
        Defined for robots with nq = nv (no quaternion or cos/sin coordinates).
        """
        if self.robot.nq != self.robot.nv:
            raise ValueError("coriolis_matrix needs nq == nv (no free-flyer, spherical or continuous joints)")
        Mdot = ca.reshape(ca.jtimes(ca.vec(self.M), self.q, self.dq), self.robot.nv, self.robot.nv)
        D = ca.jacobian(ca.mtimes(self.M, self.dq), self.q)
        return 0.5 * (Mdot + D - D.T)


def _support(model, joint: int) -> list[int]:
    """Joints from the root to ``joint`` (universe excluded)."""
    chain = []
    while joint > 0:
        chain.append(joint)
        joint = model.parents[joint]
    return chain[::-1]


def symbolic_model(robot: RobotModel) -> SymbolicModel:
    """Build the CasADi model of ``robot`` (one forward and one backward pass).

    Args:
        robot: a loaded robot.

    Returns:
        The :class:`SymbolicModel` with M, h, g and the per-joint kinematics.
    """
    model = robot.model
    q = ca.SX.sym("q", model.nq)
    dq = ca.SX.sym("dq", model.nv)
    zero = ca.SX.zeros(3, 1)
    placements = [(ca.SX.eye(3), zero)]
    subspaces = [ca.SX.zeros(6, 0)]
    velocities = [(zero, zero)]
    accelerations = [(zero, zero)]
    # World-frame spatial inertias (m, h = m c, I_O), later summed into composites.
    inertias = [(0, zero, ca.SX.zeros(3, 3))]
    for j in range(1, model.njoints):
        parent = model.parents[j]
        joint = model.joints[j]
        iq, iv, nv_j = model.idx_qs[j], model.idx_vs[j], model.nvs[j]
        R_J, p_J, S_local = joint_transform(joint, q[iq:iq + model.nqs[j]], model.names[j])
        placement = model.jointPlacements[j]
        R_parent, p_parent = placements[parent]
        R_fixed = ca.mtimes(R_parent, constant(placement.rotation))
        p = p_parent + ca.mtimes(R_parent, constant(placement.translation)) + ca.mtimes(R_fixed, p_J)
        R = ca.mtimes(R_fixed, R_J)
        placements.append((R, p))
        # World motion subspace at the world origin: (R s_lin + p × R s_ang, R s_ang).
        S_ang = ca.mtimes(R, constant(S_local[3:, :]))
        S_lin = ca.mtimes(R, constant(S_local[:3, :]))
        S_lin = S_lin + ca.mtimes(skew(p), S_ang)
        S = ca.vertcat(S_lin, S_ang)
        subspaces.append(S)
        joint_velocity = ca.mtimes(S, dq[iv:iv + nv_j])
        v_lin = velocities[parent][0] + joint_velocity[0:3]
        v_ang = velocities[parent][1] + joint_velocity[3:6]
        velocities.append((v_lin, v_ang))
        # Ṡ_w = V × S_w for S constant in the joint frame, so A = A_parent + V × (S q̇).
        c_lin, c_ang = cross_motion(v_lin, v_ang, joint_velocity[0:3], joint_velocity[3:6])
        accelerations.append((accelerations[parent][0] + c_lin, accelerations[parent][1] + c_ang))
        body = model.inertias[j]
        mass = float(body.mass)
        com = p + ca.mtimes(R, constant(body.lever))
        rotational = ca.mtimes(ca.mtimes(R, constant(body.inertia)), R.T) - mass * ca.mtimes(skew(com), skew(com))
        inertias.append((mass, mass * com, rotational))

    gravity = constant(model.gravity.linear)  # m/s², world axes
    tau_h = [None] * model.njoints
    # Backward pass: body forces (Newton–Euler, world frame) and composite inertias.
    forces = []
    for j in range(model.njoints):
        mass, first, rot = inertias[j]
        if j == 0:
            forces.append((zero, zero))
            continue
        v_lin, v_ang = velocities[j]
        a_lin, a_ang = accelerations[j]
        f_lin, f_ang = inertia_times(mass, first, rot, a_lin - gravity, a_ang)
        m_lin, m_ang = inertia_times(mass, first, rot, v_lin, v_ang)
        x_lin, x_ang = cross_force(v_lin, v_ang, m_lin, m_ang)
        forces.append((f_lin + x_lin, f_ang + x_ang))
    composite = list(inertias)
    forces = list(forces)
    M = ca.SX.zeros(model.nv, model.nv)
    g = ca.SX.zeros(model.nv, 1)
    h = ca.SX.zeros(model.nv, 1)
    for j in range(model.njoints - 1, 0, -1):
        parent = model.parents[j]
        iv, nv_j = model.idx_vs[j], model.nvs[j]
        S = subspaces[j]
        mass, first, rot = composite[j]
        f_lin, f_ang = forces[j]
        h[iv:iv + nv_j] = ca.mtimes(S[0:3, :].T, f_lin) + ca.mtimes(S[3:6, :].T, f_ang)
        g_lin, g_ang = inertia_times(mass, first, rot, -gravity, zero)
        g[iv:iv + nv_j] = ca.mtimes(S[0:3, :].T, g_lin) + ca.mtimes(S[3:6, :].T, g_ang)
        F_lin, F_ang = inertia_times(mass, first, rot, S[0:3, :], S[3:6, :])
        for k in _support(model, j):
            ik = model.idx_vs[k]
            block = ca.mtimes(subspaces[k][0:3, :].T, F_lin) + ca.mtimes(subspaces[k][3:6, :].T, F_ang)
            M[ik:ik + model.nvs[k], iv:iv + nv_j] = block
            M[iv:iv + nv_j, ik:ik + model.nvs[k]] = block.T
        if parent > 0:
            p_mass, p_first, p_rot = composite[parent]
            composite[parent] = (p_mass + mass, p_first + first, p_rot + rot)
            forces[parent] = (forces[parent][0] + f_lin, forces[parent][1] + f_ang)
    return SymbolicModel(
        robot=robot, q=q, dq=dq, M=M, h=h, g=g,
        placements=tuple(placements), subspaces=tuple(subspaces),
        velocities=tuple(velocities), accelerations=tuple(accelerations),
    )
