"""Numpy reference of the ``osc`` law, evaluated from MuJoCo's own dynamics (robosuite-style).

Same law as :mod:`symosc.controllers.osc` (Basso eqs. 17-25, Vuong eqs. 26, 31-32), but
every model quantity comes from the MuJoCo plant at the measured state:

* M: ``mj_fullM`` (dense, MuJoCo dof order), mapped to Pinocchio order Tᵀ M T with the
  orthogonal velocity map T of :func:`symosc.sim.plant.velocity_map`;
* h = C q̇ + g: ``qfrc_bias`` (after ``mj_fwdPosition`` + ``mj_fwdVelocity``);
* g: Σ_b m_b J_com,bᵀ (−gravity) with ``mj_jacBodyCom`` (MuJoCo has no separate g);
* J: ``mj_jacSite`` at the task frame's site: linear velocity of the site origin and
  angular velocity, world axes = Pinocchio LOCAL_WORLD_ALIGNED, rows linear then angular;
* J̇q̇: ``mj_jacDot`` (MuJoCo ≥ 3.2; analytic, no finite differences) at the site
  origin on its body, times q̇: the classical acceleration of the frame origin at q̈ = 0;
* frame pose: ``site_xpos`` / ``site_xmat``.

Euler tasks: J = the kept rows of T(O)⁻¹ J (angular rows, admittance paper eq. 39) and
J̇q̇ = T⁻¹(J̇_gω q̇ − Ṫ Ȯ), with O, T⁻¹, Ṫ the numbers of
:func:`symosc.symbolic.euler.numeric_euler` at the site's rotation and MuJoCo's angular
velocity and acceleration rows.

Errors, gains and the null-space term are those of the generated controller: position
x_d − x (m, world), orientation log3(R_d Rᵀ) (rad, world), Euler angles O_d − O wrapped
to (−π, π] (rad), joints q_d − q, and
τ_null = −K_nd q̇ − K_np (q ⊖ q_rest). Matrices are inverted densely (``numpy.linalg``);
no clamping near singularities (``status`` is always 0).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from symosc.robot import RobotModel
from symosc.sim.loop import StateMap
from symosc.sim.plant import task_sites, velocity_map
from symosc.symbolic.euler import numeric_euler, wrap_angle


class ReferenceOSC:
    """The ``osc`` law in numpy from MuJoCo quantities; call like a generated ``tau``.

    Args:
        robot: the robot whose tasks, gains and posture defaults are used (the controller's
            model: pass the nominal robot to compare with a nominally generated library).
        mj_model: the MuJoCo model the dynamics are read from (e.g. the plant).
    """

    def __init__(self, robot: RobotModel, mj_model: mujoco.MjModel):
        self.robot, self.m = robot, mj_model
        self.d = mujoco.MjData(mj_model)  # scratch data: the measured state goes here
        self.nv = robot.nv
        q0 = np.asarray(robot.q_start, dtype=float)
        self.T = velocity_map(robot.model, mj_model, q0)  # constant for fixed-base robots
        if robot.floating_base:
            raise NotImplementedError("ReferenceOSC: floating-base robots are not supported")
        self._states = StateMap(robot.model, mj_model)
        self.sites = task_sites(robot, mj_model)
        self._jacp, self._jacr = np.zeros((3, mj_model.nv)), np.zeros((3, mj_model.nv))
        self._M = np.zeros((mj_model.nv, mj_model.nv))
        self.defaults = {"q_rest": np.asarray(robot.q_rest, dtype=float),
                         "kp_null": np.asarray(robot.posture_kp, dtype=float),
                         "kd_null": np.asarray(robot.posture_kd, dtype=float)}
        for i, task in enumerate(robot.tasks, start=1):
            self.defaults.update({f"kp{i}": np.asarray(task.kp), f"kd{i}": np.asarray(task.kd),
                                  f"v{i}_d": np.zeros(task.dim), f"a{i}_d": np.zeros(task.dim)})

    # -- MuJoCo quantities, in Pinocchio velocity order ------------------------------
    def _set_state(self, q: np.ndarray, dq: np.ndarray) -> None:
        self._states.write(self.d, q, dq)
        mujoco.mj_fwdPosition(self.m, self.d)  # kinematics, com, CRB (M), site poses
        mujoco.mj_fwdVelocity(self.m, self.d)  # cvel, cdof_dot, qfrc_bias

    def mass_matrix(self) -> np.ndarray:
        mujoco.mj_fullM(self.m, self.d, self._M)
        return self.T.T @ self._M @ self.T

    def bias(self) -> np.ndarray:
        """h = C q̇ + g (N·m)."""
        return self.T.T @ self.d.qfrc_bias

    def gravity(self) -> np.ndarray:
        """g(q) = Σ_b m_b J_com,bᵀ (−gravity) (N·m)."""
        g = np.zeros(self.m.nv)
        for body in range(1, self.m.nbody):
            mujoco.mj_jacBodyCom(self.m, self.d, self._jacp, None, body)
            g -= self.m.body_mass[body] * (self._jacp.T @ self.m.opt.gravity)
        return self.T.T @ g

    def frame(self, site: int):
        """(p (m), R (world <- frame), J (6×nv), J̇q̇ (6)) of a site, Pinocchio order."""
        mujoco.mj_jacSite(self.m, self.d, self._jacp, self._jacr, site)
        J = np.vstack([self._jacp, self._jacr]) @ self.T
        mujoco.mj_jacDot(self.m, self.d, self._jacp, self._jacr, self.d.site_xpos[site],
                         int(self.m.site_bodyid[site]))
        dJdq = np.vstack([self._jacp, self._jacr]) @ self.d.qvel
        return self.d.site_xpos[site].copy(), self.d.site_xmat[site].reshape(3, 3).copy(), J, dJdq

    # -- the law -------------------------------------------------------------------
    def __call__(self, **values) -> dict[str, np.ndarray]:
        """τ (nv) and status from ``q``, ``dq`` and the generated function's other inputs."""
        v = {**self.defaults, **values}
        q, dq = np.asarray(v["q"], dtype=float), np.asarray(v["dq"], dtype=float)
        self._set_state(q, dq)
        model, nv = self.robot.model, self.nv
        M = self.mass_matrix()
        h, g = self.bias(), self.gravity()
        Minv = np.linalg.inv(M)
        Minv = 0.5 * (Minv + Minv.T)
        b = h - g  # C q̇
        tau_null = -v["kd_null"] * dq - v["kp_null"] * pin.difference(model, v["q_rest"], q)
        tau = np.zeros(nv)
        N = np.eye(nv)  # N_i (torque space), N_1 = I
        forces = []
        for i, (task, site) in enumerate(zip(self.robot.tasks, self.sites), start=1):
            rows = list(task.rows)
            if task.kind == "joints":
                J, dJdq = np.zeros((task.dim, nv)), np.zeros(task.dim)
                J[np.arange(task.dim), rows] = 1.0
                error = v[f"x{i}_d"] - pin.difference(model, pin.neutral(model), q)[rows]
            elif task.kind == "euler":  # J_aω = T⁻¹ J_gω (eq. 39), J̇_aω q̇ = T⁻¹(J̇_gω q̇ − Ṫ Ȯ)
                _, R, J6, dJdq6 = self.frame(site)
                O, T_inv, dJadq, _ = numeric_euler(R, task.convention, J6[3:] @ dq, dJdq6[3:])
                J, dJdq = (T_inv @ J6[3:])[rows], dJadq[rows]
                error = wrap_angle(np.asarray(v[f"O{i}_d"]) - O[rows])
            else:
                p, R, J6, dJdq6 = self.frame(site)
                J, dJdq = J6[rows], dJdq6[rows]
                full = np.zeros(6)
                if task.has_position:
                    full[:3] = np.asarray(v[f"x{i}_d"]) - p
                if task.has_orientation:
                    full[3:] = pin.log3(np.asarray(v[f"R{i}_d"]).reshape(3, 3, order="F") @ R.T)
                error = full[rows]
            u = v[f"a{i}_d"] + v[f"kd{i}"] * (v[f"v{i}_d"] - J @ dq) + v[f"kp{i}"] * error
            Minv_JT = Minv @ J.T
            Z = Minv_JT if i == 1 else N.T @ Minv_JT  # M⁻¹ N_i J_iᵀ
            Lambda_inv = J @ Z
            Lambda = np.linalg.inv(0.5 * (Lambda_inv + Lambda_inv.T))
            Jbar = Z @ Lambda
            mu = Lambda @ (Minv_JT.T @ b - dJdq)
            p_grav = Lambda @ (Minv_JT.T @ g)
            a = u - Minv_JT.T @ sum(forces) if forces else u
            force = Lambda @ a
            pushed = N @ (J.T @ (force + mu + p_grav))
            tau += pushed
            forces.append(pushed)  # the whole u_j coupled (Basso eq. 22 corrected, controllers/osc.py)
            N = N - N @ J.T @ Jbar.T  # Basso eq. (19)
        tau += N @ (g + tau_null)
        return {"tau": tau, "status": np.zeros(1)}
