"""Conditions of the Wu, Ott, Dietrich laws (``osf``, ``hpdplus``, ``hpdplus_eff``, ``pdmt``).

What the paper's stability statements assume, checked with numpy on Pinocchio at the seeded
states of :mod:`symosc.gains.wu_samples` (the path set around q_rest and a joint-box sample;
states with cond(J) ≥ 1e6 enter only the J conditions):

* ``K_positive``, ``D_positive``, ``Lambda_des_positive`` (``osf``): K_i ≻ 0, D_i ≻ 0, Λ_i,des ≻ 0
  (Wu Sec. III-A after eq. 9), D_i = D_ζ(Λ̂_i, K_i, ζ_i) + diag(D<i>) as the generated code
  forms it (:mod:`symosc.damping`; Λ̂_i = diag(Λ_i,des) for ``osf``, the natural Λ_i(q) else);
* ``J_invertible_path`` (required), ``J_invertible_box`` (informative): the stacked J (Wu eq. 3)
  with cond(J) < :data:`MAX_CONDITION` at every sampled state;
* ``skew_symmetry``: Λ̇ − 2μ̄ skew-symmetric (Wu after eq. 10e, its ref. [15]), Λ̇ and J̄̇ in
  μ (Wu eq. 7c) propagated from Ṁ and J̇_i (:mod:`symosc.gains.wu_samples`);
* ``discrete_L<i>``: the decoupled closed loop of level i at the control period T, in the
  manner of Vuong Lemma 1: ``osf`` Λ_des ẍ̃ + D ẋ̃ + K x̃ = 0 (Wu eqs. 8-9); ``hpdplus``,
  ``hpdplus_eff`` (left side of Wu eq. 11) and ``pdmt`` (Wu eq. 15) Λ_i ẍ̃ + (μ̄_i + D_i) ẋ̃ +
  K_i x̃ = 0 with μ̄_i **dropped** (it vanishes at q̇ = 0; the frozen-state loop). The force
  is computed at t_k and held over T (zero-order hold, no delay), so per level
  ẍ̃ = −A_K x̃ − A_D ẋ̃ with A_K = Λ⁻¹K, A_D = Λ⁻¹D held, whose exact discretisation is

      Φ = [[I − T²/2 A_K, T I − T²/2 A_D], [−T A_K, I − T A_D]]

  (:func:`symosc.gains.discrete.zoh_pd_matrix` for a scalar mode λ = 1, k_p = ω², k_v = 2ζω).
  ρ(Φ) < 1 at every sampled state; margin s_max − 1, the bandwidth scale (s² K, s D) at
  which the first sampled state goes unstable. The continuous loop's largest eigenvalue
  real part is reported beside it (a gain set can be stable in continuous time and fail here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from symosc.gains import discrete as dsc
from symosc.gains.conditions import Condition
from symosc.gains.constants import Constant
from symosc.gains.verify import VerificationResult
from symosc.gains.wu_gains import WuGains, wu_gains
from symosc.gains.wu_samples import (
    MAX_CONDITION, SKEW_TOLERANCE, STEP, HierarchySamples, hierarchy_samples, natural_inertias)
from symosc.robot import RobotModel


def dd_damping(Lambda: np.ndarray, K: np.ndarray, zeta: float) -> np.ndarray:
    """D_ζ = L V diag(2ζ√max(w, 0)) Vᵀ Lᵀ, Λ = L Lᵀ, L⁻¹ K L⁻ᵀ = V diag(w) Vᵀ, batched over
    the leading axes of Λ (:func:`symosc.damping.double_diagonalization_damping`, Wu Table I *)."""
    L = np.linalg.cholesky(Lambda)
    L_inv = np.linalg.inv(L)
    w, V = np.linalg.eigh(L_inv @ np.diag(K) @ np.swapaxes(L_inv, -1, -2))
    W = L @ V
    return (W * (2.0 * zeta * np.sqrt(np.maximum(w, 0.0)))[..., None, :]) @ np.swapaxes(W, -1, -2)


def level_inertias(law: str, g: WuGains, s: HierarchySamples) -> tuple[np.ndarray, np.ndarray]:
    """Per level the closed loop's inertia and the states it is evaluated at: (1, m, m)
    diag(Λ_i,des) for ``osf`` (index 0, q_rest), else Λ_i(q) at the regular states."""
    if law == "osf":
        return tuple(np.diag(L)[None] for L in g.Lambda_des), np.zeros(1, dtype=int)
    used = s.regular
    return tuple(L[used] for L in s.Lambda), used


def level_damping(inertia: np.ndarray, K: np.ndarray, zeta: float, D: np.ndarray) -> np.ndarray:
    """D_i = D_ζ(Λ̂_i, K_i, ζ_i) + diag(D<i>) (:mod:`symosc.controllers.wu`)."""
    return dd_damping(inertia, K, zeta) + np.diag(D)


def transition(A_K: np.ndarray, A_D: np.ndarray, T: float) -> np.ndarray:
    """Φ of the held-force loop ẍ = −A_K x − A_D ẋ over T (module docstring), batched."""
    m = A_K.shape[-1]
    eye = np.broadcast_to(np.eye(m), A_K.shape)
    top = np.concatenate([eye - 0.5 * T * T * A_K, T * eye - 0.5 * T * T * A_D], axis=-1)
    return np.concatenate([top, np.concatenate([-T * A_K, eye - T * A_D], axis=-1)], axis=-2)


def radius(A_K: np.ndarray, A_D: np.ndarray, T: float) -> np.ndarray:
    """Spectral radius of :func:`transition` per state."""
    return np.max(np.abs(np.linalg.eigvals(transition(A_K, A_D, T))), axis=-1)


def bandwidth_limit(rho: Callable[[float], float], tol: float = 1e-4) -> float:
    """The scale s at which ``rho(s)`` (spectral radius at gains s² K, s D) first reaches 1:
    doubling from s = 1 (halving if s = 1 is unstable), then bisection to ``tol`` relative."""
    lo, up = 1.0, 1.0
    if rho(1.0) < 1.0:
        while rho(up) < 1.0 and up < 1e6:
            lo, up = up, 2.0 * up
    else:
        while rho(lo) >= 1.0 and lo > 1e-6:
            lo, up = 0.5 * lo, lo
    while up - lo > tol * up:
        mid = 0.5 * (lo + up)
        lo, up = (mid, up) if rho(mid) < 1.0 else (lo, mid)
    return 0.5 * (lo + up)


def continuous_abscissa(A_K: np.ndarray, A_D: np.ndarray) -> np.ndarray:
    """Largest real part of the eigenvalues of [[0, I], [−A_K, −A_D]] per state (< 0: stable)."""
    m = A_K.shape[-1]
    top = np.concatenate([np.zeros_like(A_K), np.broadcast_to(np.eye(m), A_K.shape)], axis=-1)
    return np.max(np.linalg.eigvals(np.concatenate([top, np.concatenate([-A_K, -A_D], axis=-1)], axis=-2)).real,
                  axis=-1)


def _q(s: HierarchySamples, index: int) -> list[float]:
    return [float(x) for x in s.q[index]]


def _where(s: HierarchySamples, index: int) -> str:
    return "q_rest" if index == 0 else ("path set" if s.path[index] else "box") + f" state {index}"


def positivity(law: str, g: WuGains, s: HierarchySamples, dampings: list[np.ndarray] | None,
               used: np.ndarray) -> list[Condition]:
    """K_i ≻ 0, D_i ≻ 0 over the states (``dampings`` None: not evaluated), Λ_i,des ≻ 0 (osf):
    Wu Sec. III-A after eq. (9)."""
    source = "Wu Sec. III-A after eq. (9): Λ_i,des, K_i, D_i positive definite"
    k_min = [float(np.min(K)) for K in g.K]
    worst = int(np.argmin(k_min))
    out = [Condition("K_positive", source, r"K_i = \mathrm{diag}(k_{i,j}) \succ 0\ \ \forall i",
                     min(k_min) > 0, min(k_min),
                     {"min_per_level": k_min, "worst_level": worst + 1, "margin_units": "N/m or N·m/rad"})]
    if dampings is None:
        out.append(not_evaluated("D_positive", source, "Λ_i,des is not positive definite: D_ζ(Λ_i,des, K_i, ζ_i) "
                                                       "is undefined (its Cholesky factor does not exist)"))
    else:
        out.append(damping_positive(law, s, dampings, used, source))
    if law == "osf":
        l_min = [float(np.min(L)) for L in g.Lambda_des]
        out.append(Condition("Lambda_des_positive", source, r"\Lambda_{i,des} = \mathrm{diag} \succ 0",
                             min(l_min) > 0, min(l_min), {"min_per_level": l_min, "margin_units": "kg or kg·m²"}))
    return out


def not_evaluated(id_: str, source: str, reason: str) -> Condition:
    """A required condition that cannot be evaluated, so fails (margin NaN, JSON null)."""
    return Condition(id_, source, r"\text{not evaluated}", False, float("nan"), {"not_evaluated": reason})


def damping_positive(law: str, s: HierarchySamples, dampings: list[np.ndarray], used: np.ndarray,
                     source: str) -> Condition:
    """D_i ≻ 0 at every evaluated state (smallest eigenvalue)."""
    d_min = [np.linalg.eigvalsh(0.5 * (D + np.swapaxes(D, -1, -2)))[:, 0] for D in dampings]
    worst_level = int(np.argmin([x.min() for x in d_min]))
    at = int(np.argmin(d_min[worst_level]))
    where = ({"evaluated_at": "the constant diag(Λ_i,des)"} if law == "osf" else
             {"evaluated_at": f"{len(used)} sampled states with cond(J) < 1e6", "argmin_q": _q(s, used[at]),
              "argmin_where": _where(s, used[at])})
    return Condition(
        "D_positive", source + "; D_i as the generated code forms it",
        r"D_i = D_\zeta(\hat\Lambda_i, K_i, \zeta_i) + \mathrm{diag}(D_i^{c}) \succ 0\ \ \forall i,\ \forall q",
        bool(d_min[worst_level][at] > 0), float(d_min[worst_level][at]),
        {"min_eigenvalue_per_level": [float(x.min()) for x in d_min], "worst_level": worst_level + 1, **where,
         "margin_units": "N·s/m or N·m·s/rad (smallest eigenvalue)"})


def invertibility(s: HierarchySamples) -> tuple[list[Condition], dict]:
    """cond(J) < :data:`MAX_CONDITION` on the path set (required) and the box (informative)."""
    sigma = s.sigma
    smallest, cond = sigma[:, -1], sigma[:, 0] / sigma[:, -1]
    out, constants = [], {}
    for name, mask, required in (("path", s.path, True), ("box", ~s.path, False)):
        idx = np.flatnonzero(mask)
        at = int(idx[np.argmin(smallest[idx])])
        worst = int(idx[np.argmax(cond[idx])])
        bad = int(np.sum(cond[idx] >= MAX_CONDITION))
        out.append(Condition(
            f"J_invertible_{name}", "Wu eq. (3): the stacked J square and invertible (F_ext = J⁻ᵀτ_ext, eq. 4; "
                                    "B = J̄J⁻¹, eq. 10)",
            r"\mathrm{cond}(J(q)) = \sigma_{\max}/\sigma_{\min} < 10^6 \text{ at every sampled } q",
            bad == 0, math.log10(MAX_CONDITION / cond[worst]),
            {"set": s.sets[name], "states": len(idx), "sigma_min": float(smallest[at]), "sigma_min_at": _where(s, at),
             "sigma_min_q": _q(s, at), "cond_max": float(cond[worst]), "cond_max_at": _where(s, worst),
             "cond_median": float(np.median(cond[idx])), "sigma_min_at_q_rest": float(smallest[0]),
             "cond_at_q_rest": float(cond[0]), "states_over_threshold": bad, "threshold_cond": MAX_CONDITION,
             "units": "mixed: m/s and rad/s per rad/s",
             "margin_units": "decades: log10(1e6 / worst cond(J))"}, required))
        constants[f"sigma_min_J_{name}"] = Constant(
            f"sigma_min_J_{name}", r"\min_q \sigma_{\min}(J(q))", float(smallest[at]), float(smallest[at]),
            tuple(_q(s, at)), "numpy SVD of Pinocchio's stacked frame Jacobians at every sampled state",
            s.sets[name], len(idx))
    return out, constants


def skew_symmetry(s: HierarchySamples) -> Condition:
    """‖sym(Λ̇ − 2μ̄)‖_F / ‖Λ̇‖_F ≤ :data:`SKEW_TOLERANCE` at the states with cond(J) < 1e6."""
    X = s.dLambda - 2.0 * s.mu_bar
    ratio = np.linalg.norm(0.5 * (X + np.swapaxes(X, -1, -2)), axis=(1, 2)) / np.linalg.norm(s.dLambda, axis=(1, 2))
    used = s.regular
    at = int(used[np.argmax(ratio[used])])
    return Condition(
        "skew_symmetry", "Wu after eq. (10e) (its ref. [15]): τ_μ transmits no power as Λ̇ − 2μ̄ is skew-symmetric",
        r"\frac{\|\tfrac12(N + N^T)\|_F}{\|\dot\Lambda\|_F} \le 10^{-6},\ N = \dot\Lambda - 2\bar\mu",
        bool(ratio[at] <= SKEW_TOLERANCE), math.log10(SKEW_TOLERANCE / ratio[at]),
        {"worst_ratio": float(ratio[at]), "median_ratio": float(np.median(ratio[used])), "worst_at": _where(s, at),
         "worst_q": _q(s, at), "states": len(used), "tolerance": SKEW_TOLERANCE,
         "method": (f"C from pin.computeCoriolisMatrix; Λ̇ and J̄̇ (in μ, Wu eq. 7c) forward-mode through the "
                    f"recursion from J̇_i (getFrameJacobianTimeVariation) and Ṁ (4th-order central difference "
                    f"of crba along unit q̇, step {STEP} rad)"),
         "set": "path and box states with cond(J) < 1e6",
         "margin_units": "decades: log10(tolerance / worst ratio)"})


def discrete(law: str, g: WuGains, s: HierarchySamples, inertias: tuple[np.ndarray, ...], used: np.ndarray,
             dampings: list[np.ndarray], T: float) -> list[Condition]:
    """Per level ρ(Φ) < 1 of the held-force loop at period T (module docstring)."""
    loop = ("Λ_des ẍ̃ + D ẋ̃ + K x̃ = 0 (Wu eqs. 8-9)" if law == "osf" else
            "Λ_i ẍ̃ + (μ̄_i + D_i) ẋ̃ + K_i x̃ = 0, μ̄_i dropped (q̇ = 0), "
            + ("left side of Wu eq. (11)" if law.startswith("hpdplus") else "Wu eq. (15)"))
    out = []
    for i, (Lam, K, D) in enumerate(zip(inertias, g.K, dampings), start=1):
        A_K = np.linalg.solve(Lam, np.broadcast_to(np.diag(K), Lam.shape))
        A_D = np.linalg.solve(Lam, D)
        rho = radius(A_K, A_D, T)
        at = int(np.argmax(rho))
        z = np.linalg.eigvals(transition(A_K[at], A_D[at], T))
        mode = z[int(np.argmax(np.abs(z)))]
        omega2 = np.linalg.eigvals(A_K).real
        d = np.linalg.eigvals(A_D).real
        alpha = continuous_abscissa(A_K, A_D)
        s_max = bandwidth_limit(lambda x: float(np.max(radius(x * x * A_K, x * A_D, T))))
        out.append(Condition(
            f"discrete_L{i}", f"Wu level {i}: {loop}, discrete at period T as Vuong Lemma 1 (ZOH, no delay)",
            r"\rho\Big(\begin{bmatrix} I - \tfrac{T^2}{2}\Lambda_i^{-1}K_i & TI - \tfrac{T^2}{2}\Lambda_i^{-1}D_i\\ "
            r"-T\Lambda_i^{-1}K_i & I - T\Lambda_i^{-1}D_i\end{bmatrix}\Big) < 1\ \ \forall q",
            bool(rho[at] < 1.0), s_max - 1.0,
            {"T": T, "states": len(used), "spectral_radius": float(rho[at]),
             "worst_mode_z": [float(mode.real), float(mode.imag)], "worst_mode_abs": float(abs(mode)),
             "worst_mode_at": "constant Λ_des" if law == "osf" else _where(s, int(used[at])),
             "omega_max": float(np.sqrt(np.max(omega2))), "omega_max_T": float(np.sqrt(np.max(omega2)) * T),
             "eig_Lambda_inv_D_max_T": float(np.max(d) * T),
             "eig_Lambda_inv_K_range": [float(np.min(omega2)), float(np.max(omega2))],
             "eig_Lambda_inv_D_range": [float(np.min(d)), float(np.max(d))],
             "continuous_max_real_part": float(np.max(alpha)), "continuous_stable": bool(np.max(alpha) < 0),
             "bandwidth_scale_max": s_max,
             "margin_units": "s_max - 1: gains (s² K_i, s D_i) stay stable for s < s_max"}))
    return out


@dataclass(frozen=True, eq=False)
class WuVerificationResult(VerificationResult):
    """:class:`~symosc.gains.verify.VerificationResult` of a Wu law (``gains`` a :class:`WuGains`)."""

    def summary(self) -> str:
        """One line per condition and a verdict."""
        levels = ", ".join(f"L{i} K≤{np.max(K):g} ζ={z:g} D≤{np.max(D):g}"
                           for i, (K, z, D) in enumerate(zip(self.gains.K, self.gains.zeta, self.gains.D), start=1))
        lines = [f"{self.robot} / {self.controller}: {levels}, dt={self.dt:g} s"]
        for c in self.conditions:
            flag = "holds" if c.holds else "FAILS"
            lines.append(f"  {flag:5}  {c.id:28} margin {c.margin:+.4g}{'' if c.required else '  (informative)'}")
        failing = [c.id for c in self.conditions if c.required and not c.holds]
        lines.append("all required conditions hold" if self.all_hold
                     else f"some required condition FAILS: {', '.join(failing)}")
        return "\n".join(lines)


def verify_wu(robot: RobotModel, law: str, gains: WuGains | dict | None = None, dt: float = 1e-3,
              seed: int = 0, samples: HierarchySamples | None = None, box: int | None = None,
              where: str = "gains", say: Callable[[str], None] = lambda message: None) -> WuVerificationResult:
    """The conditions of the Wu law ``law`` on ``robot``'s square hierarchy (module docstring).

    Args:
        robot: the plant; its ``tasks`` are the levels (Σ m_i = nv).
        law: one of :data:`symosc.controllers.wu.LAWS`.
        gains: a :class:`WuGains`, ``[gains]`` overrides (:mod:`symosc.gains.wu_gains`), or None
            for Wu Table I, Experiments #1.
        dt: control period T (s).
        seed: seed of the sampled states.
        samples: precomputed :func:`hierarchy_samples` (reused across laws), else computed.
        box: joint-box states (default :data:`symosc.gains.wu_samples.BOX_SAMPLES`).
        where: the config file, for error messages.
        say: progress callback.

    Raises:
        InputError: tasks that do not form a square hierarchy, bad gain fields.
    """
    from symosc.controllers.wu import LAWS
    from symosc.errors import InputError

    if law not in LAWS:
        raise InputError(f"unknown Wu law '{law}' (available: {', '.join(LAWS)})")
    dims = [t.dim for t in robot.tasks]
    if sum(dims) != robot.nv or robot.nq != robot.nv:
        raise InputError(f"robot '{robot.name}': field tasks: {law} needs a square hierarchy (task dimensions "
                         f"summing to nv = {robot.nv}, Wu eq. 3), got {dims}")
    if not isinstance(gains, WuGains):
        rest = tuple(natural_inertias(robot, robot.q_rest)) if law == "osf" else None
        gains = wu_gains(robot, law, gains, where, Lambda_rest=rest)
    if samples is None:
        say(f"evaluating the hierarchy of {robot.name} at the sampled states (numpy on Pinocchio)")
        samples = hierarchy_samples(robot, seed, box=box) if box else hierarchy_samples(robot, seed)
    inertias, used = level_inertias(law, gains, samples)
    defined = law != "osf" or min(float(np.min(L)) for L in gains.Lambda_des) > 0
    dampings = ([level_damping(L, K, z, D) for L, K, z, D in zip(inertias, gains.K, gains.zeta, gains.D)]
                if defined else None)
    conditions = positivity(law, gains, samples, dampings, used)
    j_conditions, constants = invertibility(samples)
    conditions += j_conditions + [skew_symmetry(samples)]
    say("discrete-time limits of the decoupled level loops")
    if defined:
        conditions += discrete(law, gains, samples, inertias, used, dampings, dt)
    else:
        conditions += [not_evaluated(f"discrete_L{i}", f"Wu level {i}, eqs. 8-9", "Λ_i,des is not positive definite")
                       for i in range(1, len(robot.tasks) + 1)]
    levels = [c.details for c in conditions if c.id.startswith("discrete_L") and "T" in c.details]
    w_max = dsc.w_max_bisect((1.0, 1.0), dt, False)
    section = {"dt": dt, "w_max": w_max, "w_max_delay": dsc.w_max_bisect((1.0, 1.0), dt, True),
               "w_max_note": ("modes λ = 1: the level loops are written with Λ_i⁻¹K_i, Λ_i⁻¹D_i, so eq. (24)'s "
                              "k_p = w², k_v = 2w are the eigenvalues ω², 2ζω at ζ = 1"),
               "levels": [{"level": i, "omega_max": d["omega_max"], "omega_max_T": d["omega_max_T"],
                           "spectral_radius": d["spectral_radius"], "bandwidth_scale_max": d["bandwidth_scale_max"]}
                          for i, d in enumerate(levels, start=1)],
               "mu_bar": "dropped (frozen-state loop at q̇ = 0)" if law != "osf" else "not in the osf loop",
               "sets": samples.sets}
    return WuVerificationResult(robot.name, law, gains, dt, "nominal (Â = A)", constants, tuple(conditions), section)
