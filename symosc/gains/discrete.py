"""Discrete-time gain limits of digitally implemented computed-torque loops.

Vuong's fast subsystem (eqs. (14), (16)-(17)): with a computed-torque law the joint (or
task) coordinates obey ``q̈ = Ω u`` with ``Ω = A⁻¹Â`` (joint space) or
``Ω_x = Λ⁻¹Λ̂`` (task space, eq. (20)). ``Ω`` is similar to the SPD matrix
``A^{-1/2} Â A^{-1/2}``, so it has real positive eigenvalues λ_i and the loop decouples
into scalar modes ``q̈ = λ u``. The control ``u = -k_v q̇ - k_p q`` (set point 0, eqs. (6)-(7))
is computed every T seconds and held (zero-order hold), optionally one sample late
(computation delay). Each mode is then a linear recurrence whose spectral radius must be
below 1 (Vuong eq. (18)-(19) and the eigenvalue argument of Lemma 1).

Here the recurrence is the *exact* ZOH discretisation of the double integrator
``q̈ = λu``; Vuong's printed eq. (18) is not the transition matrix of (16) (it lacks the
free response and, read literally, gives w_max·T ≈ 0.534); see :func:`paper_eq18_matrix`.

Closed forms (Jury's test, derived with sympy in ``tests/gains``), with x = w T for the
gains ``k_v = 2w, k_p = w²`` of Vuong eq. (24):

* no delay: stable iff ``x λ < 1`` and ``x < 4``, i.e. ``w_max T = min(1/λ, 4)``;
  for general gains: ``λ k_v T < 2``, ``k_p T < 2 k_v``, ``2 - λ k_v T + λ k_p T²/2 > 0``;
* one-step delay: ``w_max T`` is the smallest positive root of
  ``λx³ - 8λx² + (16λ + 6)x - 8`` (0.42616 for λ = 1).

``w_max`` is non-increasing in λ, so over a set of modes the limit is set by λ_max.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

import numpy as np


def zoh_pd_matrix(lam: float, kp: float, kv: float, T: float) -> np.ndarray:
    """Transition matrix of one mode ``q̈ = λu``, ``u = -k_p q - k_v q̇`` held over T.

    State ``(q, q̇)``; exact zero-order-hold discretisation of Vuong eqs. (16)-(17) with the
    set-point law of eqs. (6)-(7) (the discrete loop whose eigenvalues Lemma 1 compares).

    Args:
        lam: eigenvalue λ of Ω = A⁻¹Â (or Ω_x = Λ⁻¹Λ̂, Vuong eq. (20)).
        kp, kv: PD gains (1/s², 1/s).
        T: sampling period (s).

    Returns:
        The 2×2 matrix Φ with ``[q, q̇][k+1] = Φ [q, q̇][k]``.
    """
    return np.array([[1.0 - lam * kp * T * T / 2.0, T - lam * kv * T * T / 2.0],
                     [-lam * kp * T, 1.0 - lam * kv * T]])


def delayed_pd_matrix(lam: float, kp: float, kv: float, T: float) -> np.ndarray:
    """As :func:`zoh_pd_matrix` with a one-sample computation delay.

    The torque computed from the state sampled at step k is applied during
    ``[t_{k+1}, t_{k+2})`` (Vuong Sec. II.B assumes this time negligible). State
    ``(q, q̇, u_applied)``.

    Returns:
        The 3×3 transition matrix.
    """
    a = np.array([[1.0, T], [0.0, 1.0]])
    b = lam * np.array([[T * T / 2.0], [T]])
    k = np.array([[kp, kv]])
    return np.block([[a, b], [-k, np.zeros((1, 1))]])


def pi_velocity_matrix(lam: float, k: float, ki: float, T: float, delay: bool = False) -> np.ndarray:
    """Inner PI velocity loop of the multi-rate OSC (Vuong eqs. (28)-(29)), one mode.

    With ``w̃ = q̇ - q̇_d`` and ``z = ∫w̃`` the nominal error dynamics are
    ``ẇ̃ = -λ(K w̃ + K_I z)`` (Vuong eq. (34)); u is held over T and z accumulated as
    ``z[k+1] = z[k] + T w̃[k]``.

    Args:
        lam: eigenvalue of Ω = A⁻¹Â.
        k, ki: gains K = kI, K_I = k_I I (1/s, 1/s²).
        T: inner-loop period (s).
        delay: one-sample computation delay.

    Returns:
        The 2×2 (3×3 with delay) transition matrix of ``(w̃, z[, u])``.
    """
    if not delay:
        return np.array([[1.0 - lam * k * T, -lam * ki * T], [T, 1.0]])
    return np.array([[1.0, 0.0, lam * T], [T, 1.0, 0.0], [-k, -ki, 0.0]])


def paper_eq18_matrix(lam: float, w: float, T: float) -> np.ndarray:
    """Vuong eq. (18) taken literally (ε = 1/k_v, α = k_p/k_v, gains of eq. (24)).

    Kept only to document that the printed matrix is not the transition matrix of (16).
    """
    a, eps, e = w / 2.0, 1.0 / (2.0 * w), np.exp(-w / 2.0 * T)
    return lam / eps * np.array([[(1 - e) / a, (1 - e - a * T) / a**2], [e - 1, (e - 1) / a]])


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue modulus (stable iff < 1, Vuong Lemma 1 via [18])."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def pd_stable_closed_form(lam: float, kp: float, kv: float, T: float) -> bool:
    """Jury's test on ``z² - tr z + det`` of :func:`zoh_pd_matrix` (Vuong eqs. (18)-(19)).

    ``det = 1 - λk_vT + λk_pT²/2``, ``tr = 2 - λk_pT²/2 - λk_vT``: P(1) = λk_pT² > 0,
    P(-1) = 4 - 2λk_vT > 0, |det| < 1.
    """
    det = 1.0 - lam * kv * T + lam * kp * T * T / 2.0
    return kp > 0 and kv > 0 and lam * kv * T < 2.0 and abs(det) < 1.0


def w_max_closed_form(lam: float, T: float, delay: bool = False) -> float:
    """Largest w with ``k_v = 2w, k_p = w²`` (Vuong eq. (24)) stable for eigenvalue λ.

    Args:
        lam: eigenvalue of Ω (> 0).
        T: sampling period (s).
        delay: one-sample computation delay.

    Returns:
        ``min(1/λ, 4)/T`` without delay; with delay the smallest positive root of
        ``λx³ - 8λx² + (16λ + 6)x - 8`` divided by T.
    """
    if not delay:
        return min(1.0 / lam, 4.0) / T
    roots = np.roots([lam, -8.0 * lam, 16.0 * lam + 6.0, -8.0])
    real = [r.real for r in roots if abs(r.imag) < 1e-9 * max(1.0, abs(r)) and r.real > 0]
    return min(real) / T


def first_unstable(radius: Callable[[float], float], hi: float, grid: int = 400,
                   tol: float = 1e-10) -> float:
    """Largest p such that ``radius(p') < 1`` for all p' in (0, p]: scan, then bisect.

    Args:
        radius: p ↦ spectral radius of the closed loop.
        hi: upper end of the scan (returned if everything below is stable).
        grid: geometric scan points from ``hi·1e-6`` to ``hi``.
        tol: relative bisection tolerance.

    Returns:
        The first crossing of ρ = 1.
    """
    points = np.geomspace(hi * 1e-6, hi, grid)
    previous = 0.0
    for p in points:
        if radius(float(p)) >= 1.0:
            lo, up = previous, float(p)
            while up - lo > tol * up:
                mid = 0.5 * (lo + up)
                lo, up = (mid, up) if radius(mid) < 1.0 else (lo, mid)
            return 0.5 * (lo + up)
        previous = float(p)
    return hi


def w_max_bisect(lams: Iterable[float], T: float, delay: bool = False) -> float:
    """Largest stable w (Vuong eq. (24) gains) over all modes, from eigenvalues (bisection).

    Independent of :func:`w_max_closed_form`: spectral radius of the exact ZOH matrices.
    """
    lams = np.unique(np.asarray(list(lams), dtype=float))
    build = delayed_pd_matrix if delay else zoh_pd_matrix
    return first_unstable(lambda w: max(spectral_radius(build(lam, w * w, 2 * w, T)) for lam in lams),
                          hi=8.0 / (T * lams.min()))


def pd_radius(lams: Iterable[float], kp: float, kv: float, T: float, delay: bool = False) -> float:
    """Worst spectral radius over the modes λ for given PD gains (Vuong eqs. (18)-(19))."""
    build = delayed_pd_matrix if delay else zoh_pd_matrix
    return max(spectral_radius(build(float(lam), kp, kv, T)) for lam in lams)


def pi_k_max(lams: Iterable[float], alpha: float, T: float, delay: bool = False) -> float:
    """Largest inner-loop gain k (K_I = αK) with the PI velocity loop stable for all λ.

    Closed form without delay (Jury, for αT < 1): ``k_max = 4/(λ_max T (2 - αT))``.
    """
    lams = np.unique(np.asarray(list(lams), dtype=float))
    return first_unstable(lambda k: max(spectral_radius(pi_velocity_matrix(lam, k, alpha * k, T, delay))
                                        for lam in lams), hi=8.0 / (T * lams.min()))


def omega_eigenvalues(A: np.ndarray, Ahat: np.ndarray, J: np.ndarray | None = None):
    """Eigenvalues of Ω_q = A⁻¹Â and, given J, of Ω_x = Λ⁻¹Λ̂ (Vuong eqs. (14), (20)).

    ``Λ⁻¹ = J A⁻¹ Jᵀ``, ``Λ̂ = (J Â⁻¹ Jᵀ)⁻¹`` (Vuong eq. (3), n ≥ m). The task-space
    eigenvalues are those of the pencil ``(UᵀA⁻¹U, UᵀÂ⁻¹U)`` with U an orthonormal basis
    of range(Jᵀ) (same eigenvalues, well conditioned near singularities). For square J this
    is ``JΩ_qJ⁻¹`` (Lemma 1); for n > m they interlace those of Ω_q.

    Args:
        A, Ahat: (..., n, n) plant and model inertia.
        J: (..., m, n) task Jacobian, or None.

    Returns:
        ``eig_q`` (..., n) ascending, and ``eig_x`` (..., m) ascending or None.
    """
    eig_q = _pencil_eigenvalues(Ahat, A)
    if J is None:
        return eig_q, None
    u = np.linalg.svd(np.swapaxes(J, -1, -2), full_matrices=False)[0]
    ut = np.swapaxes(u, -1, -2)
    ainv_u = np.linalg.solve(A, u)
    ahinv_u = np.linalg.solve(Ahat, u)
    eig_x = _pencil_eigenvalues(ut @ ainv_u, ut @ ahinv_u)
    return eig_q, eig_x


def _pencil_eigenvalues(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Eigenvalues of Y⁻¹X for SPD X, Y (batched), ascending."""
    X = 0.5 * (X + np.swapaxes(X, -1, -2))
    Y = 0.5 * (Y + np.swapaxes(Y, -1, -2))
    L = np.linalg.cholesky(Y)
    Linv_X = np.linalg.solve(L, X)
    S = np.linalg.solve(L, np.swapaxes(Linv_X, -1, -2))
    return np.linalg.eigvalsh(0.5 * (S + np.swapaxes(S, -1, -2)))


@dataclass(frozen=True)
class DiscreteLimits:
    """w_max (Vuong eq. (24) gains) of one model error, joint and task space, ±delay.

    Attributes:
        label: which model error (e.g. ``nominal``, ``uniform +20 %``).
        dt: sampling period T (s).
        lam_q: (min, max) eigenvalue of Ω_q = A⁻¹Â over the states.
        lam_x: (min, max) eigenvalue of Ω_x = Λ⁻¹Λ̂ over the states.
        w_max_joint, w_max_task: limits without delay (1/s), bisection.
        w_max_joint_delay, w_max_task_delay: with a one-step delay (1/s), bisection.
        closed_form_joint, closed_form_task: :func:`w_max_closed_form` at λ_max, no delay.
    """

    label: str
    dt: float
    lam_q: tuple[float, float]
    lam_x: tuple[float, float]
    w_max_joint: float
    w_max_task: float
    w_max_joint_delay: float
    w_max_task_delay: float
    closed_form_joint: float
    closed_form_task: float

    @property
    def w_max(self) -> float:
        """Minimum over all modes, joint and task space, no delay."""
        return min(self.w_max_joint, self.w_max_task)

    def as_dict(self) -> dict:
        """JSON-serialisable fields (contract 5 ``discrete``)."""
        return {"label": self.label, "dt": self.dt, "w_max": self.w_max,
                "lambda_omega_q": list(self.lam_q), "lambda_omega_x": list(self.lam_x),
                "w_max_joint": self.w_max_joint, "w_max_task": self.w_max_task,
                "w_max_joint_delay": self.w_max_joint_delay, "w_max_task_delay": self.w_max_task_delay,
                "w_max_closed_form_joint": self.closed_form_joint,
                "w_max_closed_form_task": self.closed_form_task}


def discrete_limits(label: str, dt: float, eig_q: np.ndarray, eig_x: np.ndarray) -> DiscreteLimits:
    """Limits of Vuong Lemma 1 for sampled eigenvalues of Ω_q and Ω_x.

    Args:
        label: model-error label.
        dt: sampling period (s).
        eig_q, eig_x: arrays of eigenvalues of Ω_q, Ω_x over the sampled states.
    """
    lq = (float(np.min(eig_q)), float(np.max(eig_q)))
    lx = (float(np.min(eig_x)), float(np.max(eig_x)))
    return DiscreteLimits(
        label=label, dt=dt, lam_q=lq, lam_x=lx,
        w_max_joint=w_max_bisect(lq, dt), w_max_task=w_max_bisect(lx, dt),
        w_max_joint_delay=w_max_bisect(lq, dt, delay=True), w_max_task_delay=w_max_bisect(lx, dt, delay=True),
        closed_form_joint=w_max_closed_form(lq[1], dt), closed_form_task=w_max_closed_form(lx[1], dt))


def period_for_limit(w_limit: float, lam: float = 1.0, delay: bool = False) -> float:
    """Sampling period T at which ``w_max = w_limit`` (Vuong eq. (24): "w < 200").

    ``w_max T`` depends on λ only, so ``T = (w_max T)|_{T=1} / w_limit``.
    """
    return w_max_closed_form(lam, 1.0, delay) / w_limit
