"""Stage 2: :class:`RobotModel` → :class:`SymbolicModel` (CasADi SX).

Recursive algorithms in joint (local) frames, as in Featherstone, *Rigid Body Dynamics
Algorithms* (RBDA) and Pinocchio, where body inertias are constants and joint axes are
unit vectors, so CasADi folds most products away. One forward pass gives the joint
placements (parent → child ``(R_i, p_i)`` and world ``(oR_i, op_i)``), body velocities
v_i and velocity-product accelerations a_i (q̈ = 0, no gravity) in body axes. Then:

- frame placement, frame Jacobian J (LOCAL_WORLD_ALIGNED: frame origin, world axes,
  linear rows first), J q̇ (from the body velocity, without J) and J̇q̇ (classical
  acceleration of the frame origin at q̈ = 0);
- M by the composite-rigid-body algorithm (RBDA Table 6.2), composites in body frames,
  plus the joint armature (rotor inertia, ``model.armature``) on its diagonal;
- c = C(q, q̇)q̇ by the recursive Newton–Euler algorithm (RBDA Table 5.1) at q̈ = 0 without
  gravity; g from the composite inertias of the CRBA (the same pass at q̇ = 0, in composite
  form); h = c + g; the same pass with a symbolic q̈ and gravity as a base acceleration
  gives the inverse dynamics M q̈ + h without forming M (its body accelerations split as
  a_i(0) + b_i, the a_i(0) of J̇q̇ plus the part driven by q̈ and −g);
- C with Ṁ − 2C skew-symmetric from the Christoffel symbols of M.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from symosc.robot import RobotModel
from symosc.symbolic.lanes import LaneConstants, Lanes, lane_pairs
from symosc.symbolic.spatial import (
    constant, cross_motion, inertia_times, joint_transform, skew,
)


@dataclass(frozen=True, eq=False)
class SymbolicModel:
    """Symbolic kinematics and dynamics of a robot, in CasADi SX.

    Attributes:
        robot: the source :class:`RobotModel`.
        q: configuration symbols (nq), Pinocchio's ordering and joint conventions.
        dq: velocity symbols (nv), rad/s or m/s (free-flyer: local frame).
        M: joint-space inertia matrix (nv×nv), kg·m² (Basso eq. 5), armature included.
        g: gravity torque (nv), N·m.
        c: C(q, q̇) q̇ (nv), N·m, the velocity-product torque (h − g; with ``hydro`` also the
            hydrodynamic damping and added-mass Coriolis terms).
        placements: per joint (universe first) world rotation oR and position op (m).
        subspaces: per joint (universe: None) the motion subspace S as SX constants
            ``(S_lin, S_ang)``, its linear and angular rows (3×nv_j each, joint frame).
        velocities: per joint the body velocity (linear at the joint origin, angular),
            joint axes (m/s, rad/s).
        accelerations: per joint the body acceleration at q̈ = 0 without gravity, same
            point and axes (m/s², rad/s²).
        ddq: acceleration symbols q̈ (nv) of ``inverse_dynamics``, rad/s² or m/s².
        inverse_dynamics: RNEA(q, q̇, q̈) = M q̈ + h (nv), N·m, of the rigid bodies and
            armature (no hydrodynamic terms: use M and h where ``hydro`` is set).
        lanes: for a model built with ``lanes=True`` and mirrored subtrees, their
            :class:`~symosc.symbolic.lanes.Lanes` (per-body constants that differ are
            symbols); else None.
        hydro: for a robot with a ``hydro.toml`` (an underwater robot), its
            :class:`~symosc.hydro_symbolic.HydroTerms`, already in M (added mass), h (added-mass
            Coriolis, damping, buoyancy) and g (buoyancy: g is G(ξ) of Basso eq. 89b); else None.
    """

    robot: RobotModel
    q: ca.SX
    dq: ca.SX
    M: ca.SX
    g: ca.SX
    c: ca.SX
    placements: tuple
    subspaces: tuple
    velocities: tuple
    accelerations: tuple
    ddq: ca.SX = None
    inverse_dynamics: ca.SX = None
    lanes: Lanes | None = None
    hydro: object = None

    @functools.cached_property
    def h(self) -> ca.SX:
        """C(q, q̇) q̇ + g(q) (nv), N·m: c + g (one SX expression per model)."""
        return self.c + self.g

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
            oR, op = self.placements[k]
            S_lin, S_ang = self.subspaces[k]
            axes = ca.mtimes(oR, S_ang)  # world axes of the joint's rotations
            linear = ca.mtimes(oR, S_lin) + ca.mtimes(skew(op - p), axes)
            J[0:3, model.idx_vs[k]:model.idx_vs[k] + model.nvs[k]] = linear
            J[3:6, model.idx_vs[k]:model.idx_vs[k] + model.nvs[k]] = axes
        return J

    def frame_velocity(self, name: str) -> ca.SX:
        """J q̇ of frame ``name`` from the body velocity of its joint: origin velocity (m/s) and
        ω (rad/s), world axes; the same vector as ``frame_jacobian(name) @ dq`` without forming
        the product."""
        model = self.robot.model
        frame = model.frames[model.getFrameId(name)]
        t = constant(frame.placement.translation)  # frame origin in the joint frame (m)
        v_lin, omega = self.velocities[frame.parentJoint]
        oR = self.placements[frame.parentJoint][0]
        return ca.vertcat(ca.mtimes(oR, v_lin + ca.cross(omega, t)), ca.mtimes(oR, omega))

    def frame_dJdq(self, name: str) -> ca.SX:
        """J̇q̇ of frame ``name``: classical acceleration of its origin at q̈ = 0, world axes
        (m/s², rad/s²)."""
        model = self.robot.model
        frame = model.frames[model.getFrameId(name)]
        joint = frame.parentJoint
        t = constant(frame.placement.translation)  # frame origin in the joint frame (m)
        v_lin, omega = self.velocities[joint]
        a_lin, alpha = self.accelerations[joint]
        v_point = v_lin + ca.cross(omega, t)
        classical = a_lin + ca.cross(alpha, t) + ca.cross(omega, v_point)
        oR = self.placements[joint][0]
        return ca.vertcat(ca.mtimes(oR, classical), ca.mtimes(oR, alpha))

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


def _moved_inertia(R: ca.SX, rotational: ca.SX, Rh: ca.SX, p: ca.SX, mass: ca.SX) -> ca.SX:
    """R I Rᵀ − [Rh]×[p]× − [p]×[Rh]× − m [p]×², symmetric, from its six distinct entries.

    With [a]×[b]× = b aᵀ − (a·b) I the skew products are rank-one terms; only the lower
    triangle of R I Rᵀ is formed. Same value as the matrix products, about 40 % fewer
    operations per joint.
    """
    A = ca.mtimes(R, rotational)
    dot_hp = ca.dot(Rh, p)
    dot_pp = ca.dot(p, p)
    moved = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(i + 1):
            value = A[i, 0] * R[j, 0] + A[i, 1] * R[j, 1] + A[i, 2] * R[j, 2]
            value = value - (p[i] * Rh[j] + Rh[i] * p[j]) - mass * (p[i] * p[j])
            if i == j:
                value = value + 2 * dot_hp + mass * dot_pp
            moved[i, j] = value
            moved[j, i] = value
    return moved


def _motion_to_child(R: ca.SX, p: ca.SX, parent: tuple, joint: tuple) -> tuple[ca.SX, ca.SX]:
    """A parent body's motion vector (linear at its origin, angular; its axes) in the child
    frame (R, p) of the parent, plus the joint's own term: (Rᵀ(v + ω × p) + j_lin, Rᵀω + j_ang)
    (the motion transform of RBDA eq. 2.24 for velocities and accelerations alike)."""
    (lin, ang), (joint_lin, joint_ang) = parent, joint
    return ca.mtimes(R.T, lin + ca.cross(ang, p)) + joint_lin, ca.mtimes(R.T, ang) + joint_ang


def _project(subspace: tuple, force: tuple) -> ca.SX:
    """Sᵀ f: the joint's generalized force of a body force (f, n) at its origin (its axes)."""
    (S_lin, S_ang), (lin, ang) = subspace, force
    return ca.mtimes(S_lin.T, lin) + ca.mtimes(S_ang.T, ang)


def _add_to_parent(total: tuple, R: ca.SX, p: ca.SX, force: tuple) -> tuple[ca.SX, ca.SX]:
    """``total`` (a parent's body force) plus a child's force (f, n) at the child origin, moved to
    the parent: (R f, R n + p × R f) (the force transform, RBDA eq. 2.25)."""
    rf = ca.mtimes(R, force[0])
    return total[0] + rf, total[1] + ca.mtimes(R, force[1]) + ca.cross(p, rf)


def _newton_euler(mass: ca.SX, c: ca.SX, I_c: ca.SX, v: ca.SX, omega: ca.SX, a: ca.SX, alpha: ca.SX):
    """Body force at the joint origin, I a + v ×* I v (RBDA eq. 5.9), in centre-of-mass form.

    With v, ω the spatial velocity and a, α the spatial acceleration (gravity included)
    at the origin, the centre of mass has the classical acceleration
    a_c = a + α × c + ω × (v + ω × c) (the velocity of the centre of mass first, one cross
    product fewer than a + ω × v + α × c + ω × (ω × c)); then F = m a_c and
    n = I_c α + ω × (I_c ω) + c × F (Newton–Euler about the centre of mass, moved to
    the origin). Same force as the spatial form, about 20 % fewer operations.
    """
    a_c = a + ca.cross(alpha, c) + ca.cross(omega, v + ca.cross(omega, c))
    F = mass * a_c
    n = ca.mtimes(I_c, alpha) + ca.cross(omega, ca.mtimes(I_c, omega)) + ca.cross(c, F)
    return F, n


def symbolic_model(robot: RobotModel, lanes: bool = False) -> SymbolicModel:
    """Build the CasADi model of ``robot`` (one forward and one backward pass).

    Args:
        robot: a loaded robot.
        lanes: build mirrored sibling subtrees in lock-step
            (:mod:`symosc.symbolic.lanes`): their differing body constants become
            symbols, listed in ``SymbolicModel.lanes`` with their values.

    Returns:
        The :class:`SymbolicModel` with M, h, g and the per-joint kinematics.
    """
    model = robot.model
    constants = LaneConstants(lane_pairs(model) if lanes else ())
    q = ca.SX.sym("q", model.nq)
    dq = ca.SX.sym("dq", model.nv)
    ddq = ca.SX.sym("ddq", model.nv)
    zero = ca.SX.zeros(3, 1)
    gravity = constant(model.gravity.linear)  # m/s², world axes
    world = [(ca.SX.eye(3), zero)]  # (oR_i, op_i)
    local = [None]  # (R_i, p_i): joint i's frame in its parent's frame
    subspaces = [None]
    velocities = [(zero, zero)]
    accelerations = [(zero, zero)]
    # The forward pass is linear in q̈: a_i(q̈) = a_i(0) + b_i, where b_i propagates only S q̈ and
    # the base acceleration −g (RBDA §5.3). a_i(0) = ``accelerations`` is the same pass that
    # gives J̇q̇ (frame_dJdq), so a function with both (osf) does the velocity-product part once.
    driven = [(-gravity, zero)]  # b_i: S q̈ and −g carried down the tree, body axes
    gravities = [-gravity]  # base acceleration -g in each body's axes (RBDA §5.3)
    for j in range(1, model.njoints):
        parent = model.parents[j]
        iq, iv, nv_j = model.idx_qs[j], model.idx_vs[j], model.nvs[j]
        R_J, p_J, S = joint_transform(model.joints[j], q[iq:iq + model.nqs[j]], model.names[j])
        R_place = constants(j, "rotation", lambda k: model.jointPlacements[k].rotation)
        R = ca.mtimes(R_place, R_J)
        p = constants(j, "translation", lambda k: model.jointPlacements[k].translation) + ca.mtimes(R_place, p_J)
        local.append((R, p))
        S_lin, S_ang = constant(S[0:3, :]), constant(S[3:6, :])
        subspaces.append((S_lin, S_ang))
        oR_parent, op_parent = world[parent]
        world.append((ca.mtimes(oR_parent, R), op_parent + ca.mtimes(oR_parent, p)))
        # Motion transform parent → child: (R, p)⁻¹ acting on (linear, angular).
        joint_lin = ca.mtimes(S_lin, dq[iv:iv + nv_j])
        joint_ang = ca.mtimes(S_ang, dq[iv:iv + nv_j])
        v_lin, v_ang = _motion_to_child(R, p, velocities[parent], (joint_lin, joint_ang))
        velocities.append((v_lin, v_ang))
        accelerations.append(_motion_to_child(R, p, accelerations[parent],
                                              cross_motion(v_lin, v_ang, joint_lin, joint_ang)))  # + v × S q̇
        joint_ddq = ddq[iv:iv + nv_j]
        driven.append(_motion_to_child(R, p, driven[parent],
                                       (ca.mtimes(S_lin, joint_ddq), ca.mtimes(S_ang, joint_ddq))))
        gravities.append(ca.mtimes(R.T, gravities[parent]))

    # Body inertias in body frames: (m, h = m c, I about the joint origin), constants.
    composite = [None]
    forces = [None]
    forces_ddq = [None]
    for j in range(1, model.njoints):
        mass = constants(j, "mass", lambda k: model.inertias[k].mass)  # kg
        c = constants(j, "lever", lambda k: model.inertias[k].lever)  # centre of mass (m)
        I_c = constants(j, "inertia", lambda k: model.inertias[k].inertia)  # about c, body axes (kg·m²)
        composite.append((mass, mass * c, I_c - mass * ca.mtimes(skew(c), skew(c))))
        v_lin, v_ang = velocities[j]
        a_lin, a_ang = accelerations[j]
        forces.append(_newton_euler(mass, c, I_c, v_lin, v_ang, a_lin, a_ang))  # of C q̇: no gravity
        b_lin, b_ang = driven[j]
        forces_ddq.append(_newton_euler(mass, c, I_c, v_lin, v_ang, a_lin + b_lin, a_ang + b_ang))

    M = ca.SX.zeros(model.nv, model.nv)
    velocity_products = ca.SX.zeros(model.nv, 1)  # C q̇
    g = ca.SX.zeros(model.nv, 1)
    tau = ca.SX.zeros(model.nv, 1)  # M q̈ + h
    for j in range(model.njoints - 1, 0, -1):
        parent = model.parents[j]
        iv, nv_j = model.idx_vs[j], model.nvs[j]
        S_lin, S_ang = subspaces[j]
        mass, first, rotational = composite[j]
        velocity_products[iv:iv + nv_j] = _project(subspaces[j], forces[j])
        tau[iv:iv + nv_j] = _project(subspaces[j], forces_ddq[j])
        g[iv:iv + nv_j] = _project(subspaces[j], inertia_times(mass, first, rotational, gravities[j], zero))
        # CRBA: F = I^c_j S_j, carried up the support with force transforms (RBDA 6.2).
        F_lin, F_ang = inertia_times(mass, first, rotational, S_lin, S_ang)
        M[iv:iv + nv_j, iv:iv + nv_j] = _project(subspaces[j], (F_lin, F_ang))
        k = j
        while model.parents[k] > 0:
            R, p = local[k]
            F_lin = ca.mtimes(R, F_lin)
            F_ang = ca.mtimes(R, F_ang) + ca.mtimes(skew(p), F_lin)
            k = model.parents[k]
            ik, nv_k = model.idx_vs[k], model.nvs[k]
            block = _project(subspaces[k], (F_lin, F_ang))
            M[ik:ik + nv_k, iv:iv + nv_j] = block
            M[iv:iv + nv_j, ik:ik + nv_k] = block.T
        if parent > 0:
            R, p = local[j]
            forces[parent] = _add_to_parent(forces[parent], R, p, forces[j])
            forces_ddq[parent] = _add_to_parent(forces_ddq[parent], R, p, forces_ddq[j])
            # Composite inertia in the parent frame: h' = R h + m p,
            # I' = R I Rᵀ − [R h]×[p]× − [p]×[R h]× − m [p]×².
            Rh = ca.mtimes(R, first)
            moved = _moved_inertia(R, rotational, Rh, p, mass)
            p_mass, p_first, p_rot = composite[parent]
            composite[parent] = (p_mass + mass, p_first + Rh + mass * p, p_rot + moved)
    for i, rotor in enumerate(model.armature):  # armature: rotor inertia on diag(M) (kg·m² or kg)
        if rotor != 0.0:  # zero terms are not added, so models without armature keep their SX graph
            M[i, i] = M[i, i] + float(rotor)
            tau[i] = tau[i] + float(rotor) * ddq[i]
    from symosc.hydro_symbolic import with_hydro  # it builds on this module's SymbolicModel

    return with_hydro(SymbolicModel(  # hydrodynamic terms, for a robot with a hydro.toml
        robot=robot, q=q, dq=dq, M=M, g=g, c=velocity_products,
        placements=tuple(world), subspaces=tuple(subspaces),
        velocities=tuple(velocities), accelerations=tuple(accelerations), ddq=ddq, inverse_dynamics=tau,
        lanes=constants.lanes(model, q, dq),
    ))

