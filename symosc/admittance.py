"""Admittance-model stage: operator wrench → joint (and orientation) references.

Per sensor axis the admittance paper's model (eqs. 1-3) is the filter

    M_a ẍ_r + B_a ẋ_r + K_a x_r = F,        x_r(s)/F(s) = 1/(M_a s² + B_a s + K_a)   (2)

with state s = (x_r, ẋ_r): ṡ = A s + b F, A = [[0, 1], [−K_a/M_a, −B_a/M_a]],
b = (0, 1/M_a). The wrench is sampled and held over each control period dt, for which
the zero-order-hold discretisation is exact: s_{k+1} = A_d s_k + b_d F_k with
A_d = e^{A dt}, b_d = ∫₀^dt e^{A τ} dτ b = A⁻¹(A_d − I) b, both read off one matrix
exponential of the augmented matrix [[A, b], [0, 0]] dt (Van Loan), which needs no
inverse of A.

**Eq. (7) as an increment per step.** The paper moves the robot by q(t+1) = q(t) + q_r(t)
(7): the filter output, mapped to joints by the force-to-joint map S (eqs. 11, 13, 15),
is the displacement of one control step, not an absolute angle. The generated function
therefore integrates it: with q_ref the reference of the previous step,

    q_r = q_ref + S x_r,    q̇_r = S x_r / dt,    q̈_r = S ẋ_r / dt,

and q_r is the next step's q_ref. At constant wrench x_r → F/K_a, so the reference moves
at S F/(K_a dt): with K_a = 4000 N·m/rad and dt = 1 ms, 1 N·m turns it at 0.25 rad/s.
x_r, ẋ_r are the filter state at the end of the step (F_k held over [t_k, t_{k+1}]) and
ẍ_r = (F_k − B_a ẋ_r − K_a x_r)/M_a the acceleration there, so the reference answers the
wrench of the same step.

**Force-to-joint maps.** :data:`PAPER_JOINT_MAPS` lists the paper's S per robot: the
inverse of the pan-tilt model (9) (q1 = γ = admit(τ_z), q2 = −β = −admit(τ_y)) and
eqs. (11), (13), (15). Eq. (13) prints q2 = +β_q2, unlike (11) and (15) (q2 = −β_q2);
its own orientation model (12), β = −q2 − q4, makes β_r = β_q2 + β_q4 only with
q2 = −β_q2 (the printed sign turns the τ_y share of β against the torque and against the
f_y share), so −1 is taken.

**Bounds.** :func:`impulse_bounds` gives the L1 norms of the impulse responses, hence
sup|x_r| ≤ G_x sup|F|, sup|ẋ_r| ≤ G_dx sup|F| and sup|ẍ_r| ≤ G_ddx sup|F| for any
wrench (the reference bounds of the paper's stability theorems).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.linalg import expm

from symosc.controllers.spec import STATUS_DOC, Draft
from symosc.errors import InputError
from symosc.robot import AdmittanceSpec, RobotModel

#: The paper's force-to-joint maps: robot → (axes, S), S (nv × len(axes)) with
#: Δq_r = S x_r. Axes in the order the paper's equation lists them; joints q1 … qn.
PAPER_JOINT_MAPS = {
    # Inverse of eq. (9): q1 = γ = admit(τ_z), q2 = −β = −admit(τ_y).
    "pantilt": (("tau_y", "tau_z"),
                ((0.0, 1.0),
                 (-1.0, 0.0))),
    # Eq. (11): q3 = π/2 − admit(τ_x), q1 = admit(τ_z), q2 = −admit(τ_y), q4 = −admit(f_y).
    "exo4": (("tau_x", "tau_z", "tau_y", "f_y"),
             ((0.0, 1.0, 0.0, 0.0),
              (0.0, 0.0, -1.0, 0.0),
              (-1.0, 0.0, 0.0, 0.0),
              (0.0, 0.0, 0.0, -1.0))),
    # Eq. (13), q2 = −admit(τ_y) (see the module docstring): q3 = π/2 − admit(τ_x),
    # q1 = admit(τ_z), q4 = −admit(f_y), q5 = admit(f_z).
    "orient5": (("tau_x", "tau_y", "tau_z", "f_y", "f_z"),
                ((0.0, 0.0, 1.0, 0.0, 0.0),
                 (0.0, -1.0, 0.0, 0.0, 0.0),
                 (-1.0, 0.0, 0.0, 0.0, 0.0),
                 (0.0, 0.0, 0.0, -1.0, 0.0),
                 (0.0, 0.0, 0.0, 0.0, 1.0))),
    # Eq. (15): q3 = π/2 − admit(τ_x), q6 = −admit(f_x), q2 = −admit(τ_y),
    # q4 = −admit(f_y), q1 = admit(τ_z), q5 = admit(f_z).
    "orient6": (("tau_x", "f_x", "tau_y", "f_y", "tau_z", "f_z"),
                ((0.0, 0.0, 0.0, 0.0, 1.0, 0.0),
                 (0.0, 0.0, -1.0, 0.0, 0.0, 0.0),
                 (-1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                 (0.0, 0.0, 0.0, -1.0, 0.0, 0.0),
                 (0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
                 (0.0, -1.0, 0.0, 0.0, 0.0, 0.0))),
}


@dataclass(frozen=True, eq=False)
class AdmittanceFilter:
    """The exact zero-order-hold discretisation of eq. (2), one filter per axis.

    State layout: s = (x_1 … x_m, ẋ_1 … ẋ_m), positions first (m or rad, m/s or rad/s).

    Attributes:
        mass, damping, stiffness: M_a, B_a, K_a per axis (kg or kg·m², N·s/m or
            N·m·s/rad, N/m or N·m/rad).
        dt: sampling period (s).
        Ad: per axis A_d = e^{A dt}, shape (m, 2, 2).
        Bd: per axis b_d = A⁻¹(A_d − I) b, shape (m, 2).
    """

    mass: tuple[float, ...]
    damping: tuple[float, ...]
    stiffness: tuple[float, ...]
    dt: float
    Ad: np.ndarray
    Bd: np.ndarray

    @property
    def m(self) -> int:
        """Number of axes."""
        return len(self.mass)

    def step(self, state, force) -> np.ndarray:
        """s_{k+1} = A_d s_k + b_d F_k for the state (2m) and the held force F_k (m)."""
        state, force = np.asarray(state, dtype=float), np.asarray(force, dtype=float)
        s = np.stack([state[:self.m], state[self.m:]], axis=1)  # (m, 2)
        nxt = np.einsum("aij,aj->ai", self.Ad, s) + self.Bd * force[:, None]
        return np.concatenate([nxt[:, 0], nxt[:, 1]])

    def acceleration(self, state, force) -> np.ndarray:
        """ẍ = (F − B_a ẋ − K_a x)/M_a at the state (2m) under the force (m), eq. (2)."""
        state, force = np.asarray(state, dtype=float), np.asarray(force, dtype=float)
        x, dx = state[:self.m], state[self.m:]
        return (force - np.asarray(self.damping) * dx - np.asarray(self.stiffness) * x) / np.asarray(self.mass)


def discretise(spec_or_params, dt: float) -> AdmittanceFilter:
    """The :class:`AdmittanceFilter` of eq. (2) at period ``dt``.

    Args:
        spec_or_params: an :class:`~symosc.robot.AdmittanceSpec` (its ``mass``,
            ``damping``, ``stiffness``) or a tuple (mass, damping, stiffness) of numbers
            or equal-length sequences, all > 0.
        dt: sampling period (s), > 0.

    Raises:
        InputError: non-positive or non-finite parameters or period, unequal lengths.
    """
    if hasattr(spec_or_params, "stiffness"):
        params = (spec_or_params.mass, spec_or_params.damping, spec_or_params.stiffness)
    else:
        params = tuple(spec_or_params)
    arrays = [np.atleast_1d(np.asarray(p, dtype=float)) for p in params]
    size = max(a.size for a in arrays)
    mass, damping, stiffness = (np.broadcast_to(a, (size,)) if a.size == 1 else a for a in arrays)
    for name, values in (("mass", mass), ("damping", damping), ("stiffness", stiffness)):
        if values.size != size or not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise InputError(f"admittance {name}: expected {size} finite numbers > 0, got {values.tolist()}")
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"admittance period dt: expected a finite number > 0, got {dt}")
    Ad, Bd = np.empty((size, 2, 2)), np.empty((size, 2))
    for a in range(size):
        augmented = np.zeros((3, 3))
        augmented[0, 1] = 1.0
        augmented[1] = (-stiffness[a] / mass[a], -damping[a] / mass[a], 1.0 / mass[a])
        E = expm(augmented * dt)  # [[A_d, b_d], [0, 1]]
        Ad[a], Bd[a] = E[:2, :2], E[:2, 2]
    return AdmittanceFilter(mass=tuple(map(float, mass)), damping=tuple(map(float, damping)),
                            stiffness=tuple(map(float, stiffness)), dt=float(dt), Ad=Ad, Bd=Bd)


def impulse_bounds(mass: float, damping: float, stiffness: float) -> tuple[float, float, float]:
    """L1 norms of eq. (2)'s impulse responses: (G_x, G_dx, G_ddx), sup|x_r| ≤ G_x sup|F|.

    With σ = B/(2M), ω_n² = K/M and h the impulse response of x_r:

    - over-damped (σ > ω_n, ν = √(σ² − ω_n²)): h(t) = e^{−σt} sinh(νt)/(Mν) ≥ 0, so
      G_x = H(0) = 1/K; ḣ changes sign once, at t* = artanh(ν/σ)/ν where h peaks, so
      G_dx = ‖ḣ‖₁ = 2 h(t*) (h rises from 0 and decays to 0);
    - critically damped (σ = ω_n): h(t) = t e^{−σt}/M ≥ 0, G_x = 1/K, t* = 1/σ,
      G_dx = 2/(M σ e);
    - under-damped (ω_d = √(ω_n² − σ²) > 0): h(t) = e^{−σt} sin(ω_d t)/(M ω_d); each half
      period's area is ρ = e^{−σπ/ω_d} times the last, the first is (1 + ρ)/K, so
      G_x = (1 + ρ)/((1 − ρ) K); the extrema of h, at t_k = (φ + kπ)/ω_d with
      φ = atan2(ω_d, σ), have |h(t_k)| = ρ^k e^{−σφ/ω_d}/(M ω_n), and ‖ḣ‖₁ is twice their
      sum: G_dx = 2 e^{−σφ/ω_d}/(M ω_n (1 − ρ)).

    G_ddx = (1 + B G_dx + K G_x)/M bounds ẍ_r = (F − B ẋ_r − K x_r)/M by the triangle
    inequality.

    Args:
        mass, damping, stiffness: M_a, B_a, K_a of one axis, all > 0.
    """
    M, B, K = float(mass), float(damping), float(stiffness)
    if not all(math.isfinite(v) and v > 0 for v in (M, B, K)):
        raise InputError(f"admittance impulse bounds: mass, damping, stiffness must be finite and > 0, got {(M, B, K)}")
    sigma, omega_n = B / (2.0 * M), math.sqrt(K / M)
    discriminant = sigma * sigma - omega_n * omega_n
    if discriminant >= 0.0:
        nu = math.sqrt(discriminant)
        t_peak = math.atanh(nu / sigma) / nu if nu > 0.0 else 1.0 / sigma
        sinh_ratio = math.sinh(nu * t_peak) / nu if nu > 0.0 else t_peak  # sinh(νt)/ν → t
        G_x = 1.0 / K
        G_dx = 2.0 * math.exp(-sigma * t_peak) * sinh_ratio / M
    else:
        omega_d = math.sqrt(-discriminant)
        rho = math.exp(-sigma * math.pi / omega_d)
        phi = math.atan2(omega_d, sigma)
        G_x = (1.0 + rho) / ((1.0 - rho) * K)
        G_dx = 2.0 * math.exp(-sigma * phi / omega_d) / (M * omega_n * (1.0 - rho))
    return G_x, G_dx, (1.0 + B * G_dx + K * G_x) / M


def admittance_draft(prefix: str, robot: RobotModel, dt: float) -> Draft:
    """The ``admittance`` role ``<prefix>_admittance``: wrench, filter state, q_ref → references.

    Inputs ``wrench`` (6: f_x, f_y, f_z, tau_x, tau_y, tau_z), ``state`` (2m), ``q_ref`` (nv); outputs
    ``x_r``, ``dx_r``, ``ddx_r`` (m), ``state_next`` (2m), ``q_r``, ``dq_r``, ``ddq_r``
    (nv, eq. 7 as an increment per step, see the module docstring), with the robot's
    orientation model O = C q + d also ``O_r``, ``dO_r``, ``ddO_r`` (3), and ``status``.

    Args:
        prefix: C prefix of the controller.
        robot: a :class:`~symosc.robot.RobotModel` with an ``[admittance]`` table.
        dt: control period (s), the hold period of the wrench.

    Raises:
        InputError: the robot has no ``[admittance]`` table, a free-flyer or spherical
            joint (q_ref + S x_r needs nq = nv), or a joint_map of the wrong shape.
    """
    spec: AdmittanceSpec | None = robot.admittance
    if spec is None:
        raise InputError(f"robot '{robot.name}': the admittance controllers need an [admittance] table in robot.toml")
    if robot.nq != robot.nv:
        raise InputError(f"robot '{robot.name}': [admittance] needs nq = nv (no free-flyer, spherical or "
                         f"continuous joint), got nq = {robot.nq}, nv = {robot.nv}")
    axes = tuple(spec.axes)
    m, nv = len(axes), robot.nv
    S = np.asarray(spec.joint_map, dtype=float)
    if S.shape != (nv, m):
        raise InputError(f"robot '{robot.name}': [admittance] joint_map must be {nv} × {m} (nv × len(axes)), "
                         f"got {S.shape}")
    filt = discretise(spec, dt)
    wrench, state, q_ref = ca.SX.sym("wrench", 6), ca.SX.sym("state", 2 * m), ca.SX.sym("q_ref", nv)
    F = ca.vertcat(*[wrench[i] for i in spec.axis_indices])
    x, dx = state[:m], state[m:]
    x_r = ca.vertcat(*[filt.Ad[a, 0, 0] * x[a] + filt.Ad[a, 0, 1] * dx[a] + filt.Bd[a, 0] * F[a] for a in range(m)])
    dx_r = ca.vertcat(*[filt.Ad[a, 1, 0] * x[a] + filt.Ad[a, 1, 1] * dx[a] + filt.Bd[a, 1] * F[a] for a in range(m)])
    ddx_r = ca.vertcat(*[(F[a] - filt.damping[a] * dx_r[a] - filt.stiffness[a] * x_r[a]) / filt.mass[a]
                         for a in range(m)])
    S_sx = ca.SX(ca.DM(S))
    q_r = q_ref + ca.mtimes(S_sx, x_r)
    dq_r, ddq_r = ca.mtimes(S_sx, x_r) / dt, ca.mtimes(S_sx, dx_r) / dt
    unit = "m or rad per step"
    listed = ", ".join(axes)
    inputs = [
        ("wrench", wrench, "operator wrench (f_x, f_y, f_z (N), tau_x, tau_y, tau_z (N·m)), world axes at the "
                           f"handle frame '{spec.handle}', held over the step; the filters read {listed}"),
        ("state", state, f"admittance filter state (x_1..x_{m} ({unit}), then dx_1..dx_{m}), axes {listed}"),
        ("q_ref", q_ref, "integrated joint reference of the previous step (rad or m), eq. 7"),
    ]
    outputs = [
        ("x_r", x_r, f"filter output x_r at the end of the step ({unit}), the admittance paper, eqs. 2-3"),
        ("dx_r", dx_r, "filter velocity dx_r/dt at the end of the step (per step per s), eq. 2"),
        ("ddx_r", ddx_r, "filter acceleration (F - B_a dx_r - K_a x_r)/M_a (per step per s²), eq. 2"),
        ("state_next", ca.vertcat(x_r, dx_r), "next filter state (x_r, then dx_r), the next step's state input"),
        ("q_r", q_r, "joint reference q_ref + S x_r (rad or m), eq. 7; the next step's q_ref"),
        ("dq_r", dq_r, "joint reference velocity S x_r / dt (rad/s or m/s), eq. 7 per step"),
        ("ddq_r", ddq_r, "joint reference acceleration S dx_r / dt (rad/s² or m/s²), eq. 7 per step"),
    ]
    if spec.orientation_matrix is not None:
        C = ca.SX(ca.DM(np.asarray(spec.orientation_matrix, dtype=float)))
        offset = spec.orientation_offset if spec.orientation_offset is not None else (0.0, 0.0, 0.0)
        d = ca.SX(ca.DM(np.asarray(offset, dtype=float)))
        outputs += [
            ("O_r", ca.mtimes(C, q_r) + d, "orientation reference C q_r + d (alpha, beta, gamma; rad), eq. 8"),
            ("dO_r", ca.mtimes(C, dq_r), "orientation reference rate C dq_r (rad/s), eq. 8"),
            ("ddO_r", ca.mtimes(C, ddq_r), "orientation reference acceleration C ddq_r (rad/s²), eq. 8"),
        ]
    outputs.append(("status", ca.SX(0), STATUS_DOC))
    defaults = {"wrench": np.zeros(6), "state": np.zeros(2 * m), "q_ref": robot.q_rest}
    return Draft(f"{prefix}_admittance", "admittance", inputs, outputs, defaults)
