"""Singularities, measured: the generated ``osc`` torque along joint-space paths through
each built-in robot's singular configurations, against the same law with plain inverses.

Run:  python benchmarks/singularities.py [--points 2001] [--json benchmarks/results/singularities.json]

Each path moves one joint through the value s* at which the task Jacobian J (the task
rows of the frame Jacobian, world axes) loses rank, the other joints fixed (see
:func:`builtin_paths` for every path, its singular configuration and why J is singular
there). It is sampled at s* + δ: 1001 points evenly over |δ| ≤ w and 500 on each side
at |δ| = w · 10^-14 … w · 10^-1 (log-spaced), so points come to within ~1e-14 rad of s*.

At every point both laws get the same state and references:

- q̇ = 0 (so h = g and J̇q̇ = 0), the controller's default gains (robot.toml), q_rest and
  posture gains; v_d = a_d = 0;
- a fixed task error e: position x_d = x(q) + 1 cm · â, orientation R_d = exp(0.01 rad ·
  â^) R(q), â = (1, 1, 1)/√3 in world axes, so e = (0.01 â m, 0.01 â rad) restricted to
  the task's rows (‖e‖ = 0.0141 for a pose task, m and rad mixed; arm1's y row gets
  5.77 mm, pantilt's two angular rows 8.16 mrad, exo4's three 10 mrad).

*generated*: the compiled ``tau`` of ``symosc.generate(robot, "osc")`` (single-task fused
law, Λ applied through the damped LDLᵀ of Λ⁻¹, ``symosc.linalg.spd_ldl``: a pivot d_j below
t_j = ε s_j, ε = ``symosc.opspace.TASK_DAMPING`` = 1e-6 and s_j the largest (J M⁻¹ Jᵀ)_jj
over the joint-limit box (``symosc.opspace.task_scales``), becomes d_j + t_j (1 − (d_j/t_j)²),
so every pivot is ≥ t_j; status bit 0 set when a pivot was damped).
*plain*: the textbook law in numpy on Pinocchio's M, h, g, J, J̇q̇ with explicit inverses,
no damping (Basso eqs. 16-19, 24-25; Vuong eqs. 26, 31-32):
Λ = inv(J M⁻¹ Jᵀ), μ + p = Λ(J M⁻¹ h − J̇q̇), N = I − Jᵀ Λ J M⁻¹,
τ = Jᵀ(Λ u + μ + p) + N(g + τ_null), u = K_p e (+ damping, zero here),
τ_null = −K_nd q̇ − K_np (q − q_rest).

Reported per path: σ_min(J) reached (overall and on the part of the path inside the
joint limits), peak ‖τ‖ and peak ‖τ‖/‖e‖ of both laws, the worst-direction gain
σ_max(∂τ/∂e) (generated: from τ at unit a_d, since u = a_d + K_p e; plain: σ_max(JᵀΛK_p)),
where status bit 0 is set, non-finite torques, and the two laws' agreement on the samples
with σ_min(J) ≥ 0.01.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq, minimize_scalar

import symosc
from symosc.codegen.build import cache_dir
from symosc.opspace import TASK_DAMPING, task_scales
from symosc.robot import RobotModel, builtin_robots, load_robot

RESULTS = Path(__file__).parent / "results" / "singularities.json"
AXIS = np.ones(3) / np.sqrt(3.0)  # direction â of the task error (world)
POSITION_ERROR = 0.01  # m along â
ANGLE_ERROR = 0.01  # rad about â
REGULAR_SIGMA = 0.01  # samples with σ_min(J) ≥ this are used for the agreement check
PI = np.pi

#: g1_upper's left arm folded onto the torso's vertical axis (waist and left arm, rad;
#: the right arm stays at q_rest). Found by minimising σ_min(J)² within the joint limits
#: (L-BFGS-B then Nelder–Mead from q_rest with the shoulder roll at −0.578 rad); the
#: benchmark checks σ_min(J) < 1e-14 here before using it.
G1_FOLDED = (4.112691216336869e-06, 0.5090765679566123, 0.0006362982849113909, 0.032257021338340464,
             -0.46940468987183814, -1.5333078154045467, 1.4636963170570079, 1.3523360015873318,
             0.13115115550327183, 0.00041732310499690753)


@dataclass(frozen=True)
class SingularPath:
    """A joint-space path q(δ) = q_base with joint ``joint`` at s* + δ, |δ| ≤ ``half_width``.

    Attributes:
        robot: built-in robot name.
        name: short label (``wrist``, ``elbow``, ``shoulder``, ...).
        joint: index of the moving joint in q (all built-in robots have nq = nv).
        q_base: the other joints (rad); its entry ``joint`` is replaced.
        s_star: the moving joint's value at the singular configuration (rad).
        half_width: w, the path covers s* ± w (rad).
        why: which axes align there and why J loses rank (or, for ``task_singular =
            False``, why it does not).
        task_singular: whether σ_min(J) is zero at s* (checked at run time).
    """

    robot: str
    name: str
    joint: int
    q_base: tuple[float, ...]
    s_star: float
    half_width: float
    why: str
    task_singular: bool = True

    def q(self, offset: float) -> np.ndarray:
        """The configuration at δ = ``offset`` (rad)."""
        q = np.array(self.q_base, dtype=float)
        q[self.joint] = self.s_star + offset
        return q


def task_jacobian(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """The task rows of the frame Jacobian at q (LOCAL_WORLD_ALIGNED)."""
    task = robot.tasks[0]
    frame = robot.model.getFrameId(task.frame)
    J = pin.computeFrameJacobian(robot.model, robot.model.createData(), q, frame, pin.LOCAL_WORLD_ALIGNED)
    return np.reshape(J, (6, robot.nv))[list(task.rows)]


def sigma_min(J: np.ndarray) -> float:
    """Smallest of the m singular values of the m×n task Jacobian."""
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def _ur5_wrist_point_x(robot: RobotModel, q: np.ndarray) -> float:
    """World x of the UR5 wrist_3 joint origin (where the wrist_2 and wrist_3 axes meet)."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    return float(data.oMi[robot.model.getJointId("wrist_3_joint")].translation[0])


def _arm_sigma_argmin(robot: RobotModel, q_base, joint: int, bounds, columns) -> float:
    """The joint value minimising σ_min of the Jacobian's ``columns`` (bounded Brent)."""
    def arm_sigma(value):
        q = np.array(q_base, dtype=float)
        q[joint] = value
        return sigma_min(task_jacobian(robot, q)[:, columns])

    return float(minimize_scalar(arm_sigma, bounds=bounds, method="bounded", options={"xatol": 1e-12}).x)


def builtin_paths(robots: dict[str, RobotModel]) -> list[SingularPath]:
    """The swept paths of every built-in robot (``robots``: name → loaded model)."""
    panda_rest = (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398)
    ur5_rest = (0.0, -PI / 2, PI / 2, -PI / 2, -PI / 2, 0.0)
    pa10_rest = (0.0, PI / 6, 0.0, PI / 2, 0.0, PI / 3, 0.0)
    g1 = robots["g1_upper"]
    g1_rest = tuple(g1.q_rest)
    g1_arm = list(range(3, 10))  # left shoulder pitch … wrist yaw columns
    ur5_shoulder = (0.0, 0.0, PI / 2, -PI / 2, -PI / 2, 0.0)
    ur5_q2 = brentq(lambda v: _ur5_wrist_point_x(robots["ur5"], np.r_[0.0, v, ur5_shoulder[2:]]),
                    0.2, 1.2, xtol=1e-15)
    return [
        SingularPath("panda", "elbow", 3, panda_rest, -(np.arctan2(0.0825, 0.316) + np.arctan2(0.0825, 0.384)),
                     0.3, "q4 = -(atan(a4/d3) + atan(a4/d5)) = -0.4670 (a4 = 0.0825, d3 = 0.316, d5 = 0.384 m): "
                     "shoulder centre, elbow and wrist centre (axes 5, 6 meet) collinear, arm stretched; with "
                     "q3 = q5 = 0 the arm is planar and axis 7 meets that line, so a force along it does no work "
                     "on any joint. Inside the limits"),
        SingularPath("panda", "upright", 3, (0.0, 0.0, 0.0, 0.0, 0.0, PI / 2, PI / 4), 0.0, 0.3,
                     "q2 = 0, q4 = 0: axes 1, 3 and 5 collinear (vertical through the base), 3 equal columns, "
                     "rank 5. q4 = 0 is beyond its upper limit -0.0698; the path runs q4 in [-0.3, 0.3]"),
        SingularPath("panda", "shoulder", 2, (0.0, 0.0, 0.0, -2.356194, 0.0, PI / 2, PI / 4), PI / 2, 0.3,
                     "q2 = 0 makes axes 1 and 3 collinear (redundancy gone); at q3 = pi/2 (q5 = 0) the elbow "
                     "bends in the plane through axis 1 parallel to axis 2, so axes 1 and 2 move the wrist "
                     "the same way. Inside the limits"),
        SingularPath("ur5", "wrist", 4, ur5_rest, 0.0, 0.5,
                     "q5 = 0: wrist_1 and wrist_3 axes parallel, with shoulder_lift, elbow and wrist_1 four "
                     "parallel axes, rank 5"),
        SingularPath("ur5", "elbow", 2, ur5_rest, 0.0, 0.5,
                     "q3 = 0: upper arm and forearm aligned (stretched), the wrist cannot move along the arm"),
        SingularPath("ur5", "shoulder", 1, ur5_shoulder, ur5_q2, 0.5,
                     f"q2 = {ur5_q2:.6f} (q3 = pi/2, q4 = q5 = -pi/2): the wrist point (wrist_2 and wrist_3 axes "
                     "meet) crosses the plane through the base axis parallel to the shoulder axis; the 0.109 m "
                     "lateral offset keeps it off the base axis itself. Root of its x coordinate (brentq)"),
        SingularPath("pa10", "elbow", 3, pa10_rest, 0.0, 0.5,
                     "E1 = 0: shoulder centre (S1-S3), elbow and wrist centre (E2-W2) collinear, arm stretched"),
        SingularPath("pa10", "wrist", 5, (0.0, 0.0, 0.0, PI / 2, 0.0, 0.0, 0.0), 0.0, 0.5,
                     "W1 = 0: E2 and W2 collinear; with S2 = 0 also S1 and S3, so 5 distinct columns"),
        SingularPath("pa10", "shoulder", 2, (0.0, 0.0, 0.0, PI / 2, 0.0, PI / 3, 0.0), PI / 2, 0.5,
                     "S2 = 0 (S1, S3 collinear), S3 = pi/2: the elbow bends in the plane through S1 parallel to "
                     "S2, so S1 and S2 move the wrist centre the same way (the 6R arm's shoulder singularity)"),
        SingularPath("g1_upper", "elbow", 6, g1_rest, _arm_sigma_argmin(g1, g1_rest, 6, (1.2, 1.7), g1_arm), 0.3,
                     "left elbow at the angle where the arm's own 6x7 Jacobian is closest to singular (arm "
                     "stretched); the waist keeps the 6x17 task Jacobian regular", task_singular=False),
        SingularPath("g1_upper", "shoulder", 4, g1_rest,
                     _arm_sigma_argmin(g1, g1_rest, 4, (-1.588, -1.0), g1_arm), 0.15,
                     "left shoulder roll at the angle where the arm's 6x7 Jacobian is closest to singular "
                     "(shoulder yaw axis within 8 deg of the pitch axis); the waist keeps J regular",
                     task_singular=False),
        SingularPath("g1_upper", "wrist", 8, g1_rest, PI / 2, 0.04,
                     "left wrist pitch = pi/2 (limit 1.614): wrist roll and yaw axes collinear; the other "
                     "arm and waist joints keep J regular", task_singular=False),
        SingularPath("g1_upper", "folded", 6, G1_FOLDED + g1_rest[10:], G1_FOLDED[6], 0.3,
                     "all 10 waist and left-arm axes are reciprocal to one wrench, nearly a force along a "
                     "vertical line through the torso (pitch 5e-5 m, every axis within 9 mm of it): left arm "
                     "folded onto the torso axis, hand inside the pelvis, kinematic only. Found by minimising "
                     "sigma_min(J) inside the limits; the path moves the elbow"),
        SingularPath("arm1", "tip y", 0, (0.0,), PI / 2, 0.5,
                     "q = pi/2: dy/dq = l cos q = 0. Beyond the limit 1.5 rad"),
        SingularPath("pantilt", "pan", 0, (0.0, 0.3), PI / 2, 0.5,
                     "q1 = pi/2: rows (y, z) of the angular Jacobian [[0, -cos q1], [1, 0]] have det cos q1 = 0 "
                     "(eq. 42). Beyond the limit 1.4 rad"),
        SingularPath("exo4", "flexion", 1, (0.0, 0.0, 0.0, 1.0), 0.0, 0.5,
                     "q2 = q3 = 0: all 3x3 minors of eq. (44) (-s2, c2 s3, s2 c3, -s3) vanish; q3 = 0 fixed, "
                     "q2 moves"),
        SingularPath("exo4", "rotation", 2, (0.0, 0.0, 0.0, 1.0), 0.0, 0.5,
                     "q2 = q3 = 0 as above; q2 = 0 fixed, the upper-arm rotation q3 moves"),
    ]


def offsets(points: int, half_width: float) -> np.ndarray:
    """δ samples: about half evenly over ±w (with 0), the rest log-spaced towards 0 on both sides."""
    even = points // 2 + 1 - (points // 2) % 2  # odd, so δ = 0 is a sample
    side = (points - even) // 2
    near = half_width * np.logspace(-14, -1, side)
    return np.sort(np.concatenate([np.linspace(-half_width, half_width, even), -near, near]))


@dataclass(frozen=True)
class Sample:
    """Both laws at one configuration."""

    sigma: float
    tau_generated: np.ndarray
    tau_plain: np.ndarray  # NaN where np.linalg.inv failed
    gain_generated: float  # σ_max(∂τ/∂e)
    gain_plain: float
    status: int
    e_norm: float
    plain_failed: bool


class Evaluator:
    """Evaluates the generated and the plain-inverse law of one robot at q̇ = 0."""

    def __init__(self, robot: RobotModel, controller):
        self.robot = robot
        self.task = robot.tasks[0]
        self.tau = controller.tau
        self.model = robot.model
        self.data = robot.model.createData()
        self.frame = robot.model.getFrameId(self.task.frame)
        self.rows = list(self.task.rows)
        self.kp = np.array(self.task.kp)
        defaults = {p["name"]: np.reshape(p["default"], -1) for p in self.tau.inputs if "default" in p}
        self.q_rest, self.kp_null = defaults["q_rest"], defaults["kp_null"]

    def references(self, placement: pin.SE3) -> dict:
        """x_d = x + 1 cm â, R_d = exp(0.01 â^) R (world), for the rows the task has."""
        inputs = {}
        if self.task.has_position:
            inputs["x1_d"] = placement.translation + POSITION_ERROR * AXIS
        if self.task.has_orientation:
            inputs["R1_d"] = pin.exp3(ANGLE_ERROR * AXIS) @ placement.rotation
        return inputs

    def __call__(self, q: np.ndarray) -> Sample:
        model, data, nv = self.model, self.data, self.robot.nv
        dq = np.zeros(nv)
        M = np.reshape(pin.crba(model, data, q), (nv, nv))
        M = np.triu(M) + np.triu(M, 1).T
        h = np.reshape(pin.rnea(model, data, q, dq, np.zeros(nv)), nv).copy()
        g = np.reshape(pin.computeGeneralizedGravity(model, data, q), nv).copy()
        J = np.reshape(pin.computeFrameJacobian(model, data, q, self.frame, pin.LOCAL_WORLD_ALIGNED), (6, nv))
        J = J[self.rows]
        pin.forwardKinematics(model, data, q, dq, np.zeros(nv))
        pin.updateFramePlacements(model, data)
        dJdq = pin.getFrameClassicalAcceleration(model, data, self.frame, pin.LOCAL_WORLD_ALIGNED).vector[self.rows]
        placement = data.oMf[self.frame].copy()
        refs = self.references(placement)
        full = np.zeros(6)
        if "x1_d" in refs:
            full[:3] = refs["x1_d"] - placement.translation
        if "R1_d" in refs:
            full[3:] = pin.log3(refs["R1_d"] @ placement.rotation.T)
        e = full[self.rows]

        out = self.tau(q=q, dq=dq, **refs)
        tau_generated = np.reshape(out["tau"], nv)
        columns = []  # ∂τ/∂e_k = K_p,k ∂τ/∂a_d,k (τ is affine in a_d)
        for k in range(len(self.rows)):
            unit = np.zeros(len(self.rows))
            unit[k] = 1.0
            columns.append(self.kp[k] * (np.reshape(self.tau(q=q, dq=dq, a1_d=unit, **refs)["tau"], nv) - tau_generated))
        gain_generated = float(np.linalg.norm(np.array(columns).T, 2))

        failed = False
        try:
            Minv = np.linalg.inv(M)
            Lambda = np.linalg.inv(J @ Minv @ J.T)
            u = self.kp * e
            mu_p = Lambda @ (J @ Minv @ h - dJdq)
            N = np.eye(nv) - J.T @ Lambda @ J @ Minv
            tau_null = -self.kp_null * (q - self.q_rest)  # − K_nd q̇ vanishes at q̇ = 0
            tau_plain = J.T @ (Lambda @ u + mu_p) + N @ (g + tau_null)
            gain_plain = float(np.linalg.norm(J.T @ Lambda @ np.diag(self.kp), 2))
        except np.linalg.LinAlgError:
            failed, tau_plain, gain_plain = True, np.full(nv, np.nan), np.nan
        return Sample(sigma=sigma_min(J), tau_generated=tau_generated, tau_plain=tau_plain,
                      gain_generated=gain_generated, gain_plain=gain_plain,
                      status=int(round(float(np.reshape(out["status"], -1)[0]))), e_norm=float(np.linalg.norm(e)),
                      plain_failed=failed)


def _peak(values: np.ndarray, deltas: np.ndarray) -> dict:
    """Largest finite value and the δ where it occurs (None if none is finite)."""
    finite = np.isfinite(values)
    if not finite.any():
        return {"value": None, "offset": None}
    i = int(np.argmax(np.where(finite, values, -np.inf)))
    return {"value": float(values[i]), "offset": float(deltas[i])}


def sweep(path: SingularPath, robot: RobotModel, evaluate: Evaluator, points: int) -> dict:
    """Evaluate both laws along ``path`` and summarise."""
    sigma_star = sigma_min(task_jacobian(robot, path.q(0.0)))
    if path.task_singular and sigma_star > 1e-14:
        raise RuntimeError(f"{path.robot} {path.name}: sigma_min(J) = {sigma_star:.3g} at s*, not singular")
    deltas = offsets(points, path.half_width)
    samples = [evaluate(path.q(d)) for d in deltas]
    lower = robot.model.lowerPositionLimit[path.joint]
    upper = robot.model.upperPositionLimit[path.joint]
    inside = (path.s_star + deltas >= lower) & (path.s_star + deltas <= upper)
    sigma = np.array([s.sigma for s in samples])
    norm_generated = np.array([np.linalg.norm(s.tau_generated) for s in samples])
    norm_plain = np.array([np.linalg.norm(s.tau_plain) for s in samples])
    e_norm = samples[0].e_norm
    flagged = np.array([s.status & 1 for s in samples], dtype=bool)
    regular = sigma >= REGULAR_SIGMA
    agreement = [np.linalg.norm(s.tau_generated - s.tau_plain) / np.linalg.norm(s.tau_plain)
                 for s, ok in zip(samples, regular) if ok]
    U = np.linalg.svd(task_jacobian(robot, path.q(0.0)))[0]
    e_star = np.array([AXIS * POSITION_ERROR, AXIS * ANGLE_ERROR]).reshape(6)[list(robot.tasks[0].rows)]
    flag_offsets = np.abs(deltas[flagged])
    record = {
        "robot": path.robot, "path": path.name, "joint": robot.model.names[path.joint + 1],
        "s_star": path.s_star, "half_width": path.half_width, "why": path.why,
        "task_singular": path.task_singular, "s_star_in_limits": bool(lower <= path.s_star <= upper),
        "joint_limits": [float(lower), float(upper)], "samples": len(deltas),
        "sigma_min_at_s_star": sigma_star, "sigma_min_reached": float(sigma.min()),
        "sigma_min_in_limits": float(sigma[inside].min()) if inside.any() else None,
        "e_norm": e_norm, "e_along_singular_direction": float(abs(U[:, -1] @ e_star) / np.linalg.norm(e_star)),
        "peak_tau_generated": _peak(norm_generated, deltas), "peak_tau_plain": _peak(norm_plain, deltas),
        "peak_tau_in_limits_generated": float(norm_generated[inside].max()) if inside.any() else None,
        "peak_tau_in_limits_plain": float(np.nanmax(norm_plain[inside])) if inside.any() else None,
        "peak_gain_generated": _peak(np.array([s.gain_generated for s in samples]), deltas),
        "peak_gain_plain": _peak(np.array([s.gain_plain for s in samples]), deltas),
        "status_at_peak_generated": int(samples[int(np.argmax(norm_generated))].status),
        "peak_tau_status0_generated": _peak(np.where(flagged, -np.inf, norm_generated), deltas),
        "status_bit0_samples": int(flagged.sum()),
        "status_bit0_max_offset": float(flag_offsets.max()) if flagged.any() else None,
        "status_bit0_max_sigma": float(sigma[flagged].max()) if flagged.any() else None,
        "status_bit0_contiguous": bool(not flagged.any() or flagged[np.abs(deltas) <= flag_offsets.max()].all()),
        "status_bits_seen": int(np.bitwise_or.reduce([s.status for s in samples])),
        "nonfinite_generated": int(sum(not np.all(np.isfinite(s.tau_generated)) for s in samples)),
        "nonfinite_plain": int(sum(not np.all(np.isfinite(s.tau_plain)) for s in samples)),
        "plain_linalg_errors": int(sum(s.plain_failed for s in samples)),
        "regular_samples": int(regular.sum()),
        "regular_max_rel_diff": float(max(agreement)) if agreement else None,
    }
    for law in ("generated", "plain"):
        peak = record[f"peak_tau_{law}"]["value"]
        record[f"peak_tau_per_error_{law}"] = None if peak is None else peak / e_norm
    return record


def _g(value) -> str:
    return "–" if value is None else f"{value:.3g}"


def table(records: list[dict]) -> str:
    """The markdown table of the sweep."""
    lines = ["| robot | path (joint → s*) | s* in limits | σ_min(J) reached (in limits) | peak ‖τ‖ generated (N·m) "
             "| peak ‖τ‖ plain (N·m) | peak ‖τ‖/‖e‖ generated | peak ‖τ‖/‖e‖ plain "
             "| peak σ_max(∂τ/∂e) generated / plain | status bit 0 set | peak ‖τ‖ generated at status 0 (N·m) "
             "| non-finite generated / plain |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---|---:|---|"]
    for r in records:
        if r["status_bit0_samples"]:
            flag = (f"{r['status_bit0_samples']} of {r['samples']}: δ within ±{r['status_bit0_max_offset']:.2g} rad "
                    f"(σ_min ≤ {r['status_bit0_max_sigma']:.2g})")
        else:
            flag = "never"
        sigma = _g(r["sigma_min_reached"])
        if not r["s_star_in_limits"]:
            sigma += f" ({_g(r['sigma_min_in_limits'])})"
        failures = f"{r['nonfinite_generated']} / {r['nonfinite_plain']}"
        if r["plain_linalg_errors"]:
            failures += f" ({r['plain_linalg_errors']} LinAlgError)"
        lines.append(
            f"| {r['robot']} | {r['path']} ({r['joint']} → {r['s_star']:.4f}) | "
            f"{'yes' if r['s_star_in_limits'] else 'no'} | {sigma} | {_g(r['peak_tau_generated']['value'])} | "
            f"{_g(r['peak_tau_plain']['value'])} | {_g(r['peak_tau_per_error_generated'])} | "
            f"{_g(r['peak_tau_per_error_plain'])} | {_g(r['peak_gain_generated']['value'])} / "
            f"{_g(r['peak_gain_plain']['value'])} | {flag} | {_g(r['peak_tau_status0_generated']['value'])} | {failures} |")
    return "\n".join(lines)


#: World-axes angular rows of the robots that ship an Euler task (pantilt, exo4: the
#: admittance paper's α, β, γ): their kinematic singularities are those of these rows; the
#: Euler representation's own singularity (|cos β| → 0) is status bit 16, not swept here.
FRAME_TASK_CONFIG = {"pantilt": '[[tasks]]\nname = "ee_orientation"\nframe = "ee"\nkind = "orientation"\n'
                                'components = [1, 2]\nkp = 400.0\nkd = 40.0\n',
                     "exo4": '[[tasks]]\nname = "ee_orientation"\nframe = "ee"\nkind = "orientation"\n'
                             'kp = 400.0\nkd = 40.0\n'}


def _frame_task_robot(name: str) -> RobotModel:
    """The built-in robot, with :data:`FRAME_TASK_CONFIG`'s world-axes task where it has one."""
    if name not in FRAME_TASK_CONFIG:
        return load_robot(name)
    config = cache_dir() / "singularities" / f"{name}_frame_task.toml"
    config.parent.mkdir(parents=True, exist_ok=True)
    config.write_text(FRAME_TASK_CONFIG[name])
    return load_robot(name, config=config)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=2001, help="samples per path (default 2001)")
    parser.add_argument("--json", type=Path, default=RESULTS, help=f"output JSON (default {RESULTS})")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    robots = {name: _frame_task_robot(name) for name in builtin_robots()}
    robots = {name: robots[name] for name in dict.fromkeys(path.robot for path in builtin_paths(robots))}
    out = cache_dir() / "singularities"
    evaluators = {name: Evaluator(robot, symosc.load(symosc.generate(robot, "osc", out=out)))
                  for name, robot in robots.items()}
    records = []
    for path in builtin_paths(robots):
        records.append(sweep(path, robots[path.robot], evaluators[path.robot], args.points))
    print(table(records))
    agreement = max(r["regular_max_rel_diff"] for r in records)
    regular = sum(r["regular_samples"] for r in records)
    print(f"\nWhere σ_min(J) ≥ {REGULAR_SIGMA} ({regular} samples) the two laws agree to {agreement:.2g} "
          "relative (‖Δτ‖/‖τ_plain‖).")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    settings = {"points": args.points, "dq": 0.0, "error_axis_world": AXIS.tolist(),
                "position_error_m": POSITION_ERROR, "angle_error_rad": ANGLE_ERROR,
                "regular_sigma": REGULAR_SIGMA, "task_damping": TASK_DAMPING,
                "task_scales": {name: list(task_scales(robot)[0]) for name, robot in robots.items()}, "wall_s": time.perf_counter() - start}
    args.json.write_text(json.dumps({"command": "python benchmarks/singularities.py", "settings": settings,
                                     "paths": records}, indent=1) + "\n")
    print(f"\n{len(records)} paths, {time.perf_counter() - start:.1f} s; JSON: {args.json}")


if __name__ == "__main__":
    main()
