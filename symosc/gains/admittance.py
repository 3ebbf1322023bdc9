"""Robot constants and reference bounds of the admittance paper's stability theorems.

Properties (the admittance paper, eqs. (20)-(23)) over the joint-limit box
(:func:`symosc.gains.sampling.joint_box`):

* β1 (20) = sup_q λ_max(M(q)), with λ_m = inf_q λ_min(M(q));
* β2 (21) = sup_{q, ‖q̇‖=1} ‖C(q, q̇)‖₂ with C from the Christoffel symbols of M (so that
  Ṁ − 2C is skew-symmetric, eq. (22)); C is linear in q̇, so ‖C(q, q̇)‖ ≤ β2 ‖q̇‖;
* β3 (23) = sup_q ‖G(q)‖.

Each is sampled (≥ 10⁴ states by default; β2 also over random unit directions q̇ per state)
and refined by L-BFGS-B inside the box: an estimate from inside. Guaranteed bounds valid for
every q: β1 ≤ sup tr M (:func:`symosc.gains.constants.inertia_trace_bound`) and
β3 ≤ ‖g0‖ sqrt(Σ_i (Σ_{b⪰i} m_b d_ib)²) (:func:`gravity_norm_bound`). No guaranteed
bound is given for β2 and λ_m.

Reference bounds (:func:`reference_bounds`): the admittance filter 1/(M_a s² + B_a s + K_a)
of eqs. (1)-(3) maps a wrench with |F_i| ≤ F̄_i to |x_r,i| ≤ G_x F̄_i, |ẋ_r,i| ≤ G_dx F̄_i
(L1 norms of its impulse responses, :func:`symosc.admittance.impulse_bounds`). Eq. (7)
read per control step gives q̇_r = S x_r / T and q̈_r = S ẋ_r / T (S the joint map of
eqs. (11)/(13)/(15), T the control period); the sup of ‖S x‖ over the box |x_i| ≤ b_i is
attained at a vertex and computed exactly. On the tracking ball ‖q − q_r‖ ≤ e_max,
‖q̇‖ ≤ v_max (the set on which the semi-global results are stated),
q̇_s = q̇_r − Λ(q − q_r) (eq. (26)) and q̈_s = q̈_r − Λ(q̇ − q̇_r) are bounded by the triangle
inequality.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from symosc.gains.constants import Constant, _kind, _path_length, inertia_trace_bound, robot_constants
from symosc.gains.sampling import Samples, joint_box
from symosc.robot import RobotModel

#: [verify] defaults of the admittance conditions (documented in symosc.gains.config).
WRENCH_MAX = 5.0      # N or N·m per F/T axis: a firm push on a handle
E_MAX = 0.05          # rad, ‖q − q_r‖ of the tracking ball
D_MAX = 0.0           # N·m, ‖d‖ of eq. (19): exact gravity regressor, no friction


def coriolis_terms(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Christoffel matrices Γ_i(q) with C(q, q̇) = Σ_i q̇_i Γ_i(q) (eqs. (21)-(22)).

    ``Γ_i[k, j] = ½(∂M_kj/∂q_i + ∂M_ki/∂q_j − ∂M_ij/∂q_k)``; ∂M/∂q from Pinocchio's RNEA
    derivatives at q̇ = 0, q̈ = e_k without gravity (∂(M e_k)/∂q).

    Args:
        robot: robot with nq = nv.
        q: (N, nq) or (nq,) configurations (rad, m).

    Returns:
        (N, n, n, n) array ``Γ[s, i]`` (or (n, n, n) for one q).
    """
    model = robot.model.copy()
    model.gravity.linear[:] = 0.0
    data = model.createData()
    qs = np.atleast_2d(np.asarray(q, dtype=float))
    n = model.nv
    eye, zero = np.eye(n), np.zeros(n)
    out = np.empty((len(qs), n, n, n))
    for s, qq in enumerate(qs):
        dM = np.empty((n, n, n))  # dM[r, k, i] = ∂M_rk/∂q_i
        for k in range(n):
            dM[:, k, :] = pin.computeRNEADerivatives(model, data, qq, zero, eye[k])[0]
        out[s] = 0.5 * (dM.transpose(2, 0, 1) + dM.transpose(1, 0, 2) - dM.transpose(0, 2, 1))
    return out if np.ndim(q) > 1 else out[0]


def coriolis_matrix(gamma: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C(q, q̇) = Σ_i q̇_i Γ_i from :func:`coriolis_terms` (batched over leading axes)."""
    return np.einsum("...i,...ikj->...kj", dq, gamma)


def mass_and_gravity(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q) (crba, symmetrised) and G(q) (N·m) for (N, nq) configurations."""
    model = robot.model
    data = model.createData()
    qs = np.atleast_2d(np.asarray(q, dtype=float))
    M = np.empty((len(qs), model.nv, model.nv))
    G = np.empty((len(qs), model.nv))
    for s, qq in enumerate(qs):
        A = pin.crba(model, data, qq)
        M[s] = np.triu(A) + np.triu(A, 1).T
        G[s] = pin.computeGeneralizedGravity(model, data, qq)
    return M, G


def unit_directions(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """The 2n signed axes, the normalised all-ones directions, then random unit vectors (count, n)."""
    fixed = [np.eye(n), -np.eye(n), np.ones((1, n)) / math.sqrt(n)]
    random = rng.standard_normal((max(count - 2 * n - 1, 0), n))
    dirs = np.vstack(fixed + [random])[:max(count, 2 * n + 1)]
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def _refine(fn, starts: list[np.ndarray], bounds: list[tuple[float, float]], best: float) -> tuple[float, np.ndarray | None]:
    """Maximise ``fn`` by L-BFGS-B from ``starts`` within ``bounds``; best value and argument."""
    arg = None
    for x0 in starts:
        result = minimize(lambda x: -fn(x), x0, method="L-BFGS-B", bounds=bounds, options={"maxiter": 200})
        if -result.fun > best:
            best, arg = float(-result.fun), np.clip(result.x, [b[0] for b in bounds], [b[1] for b in bounds])
    return best, arg


def gravity_norm_bound(robot: RobotModel) -> tuple[float | None, str]:
    """Guaranteed ``sup_q ‖G(q)‖`` over every q from masses and link lengths (eq. (23)).

    For a revolute joint i, ``G_i = −(z_i × Σ_{b⪰i} m_b (c_b − p_i))·g0`` so
    ``|G_i| ≤ ‖g0‖ Σ_{b⪰i} m_b d_ib``, d_ib the summed placement lengths from joint i to the
    COM of body b; for a prismatic joint ``|G_i| ≤ ‖g0‖ Σ_{b⪰i} m_b``.
    """
    model = robot.model
    g0 = float(np.linalg.norm(model.gravity.linear))
    total = 0.0
    for i in range(1, model.njoints):
        kind = _kind(model, i)
        if kind == "other":
            return None, "no bound (multi-DOF joint)"
        share = 0.0
        for b in model.subtrees[i]:
            inertia = model.inertias[b]
            lever = 1.0 if kind == "prismatic" else _path_length(model, i, b) + float(np.linalg.norm(inertia.lever))
            share += inertia.mass * lever
        total += (g0 * share) ** 2
    return math.sqrt(total), "‖G‖ ≤ ‖g0‖ sqrt(Σ_i (Σ_{b⪰i} m_b d_ib)²), d_ib from link lengths (every q)"


def admittance_constants(robot: RobotModel, samples: Samples, directions: int = 16, seed: int = 0,
                         optimise: bool = True, starts: int = 3) -> dict[str, Constant]:
    """β1 (20), λ_m (20), β2 (21), β3 (23) over the joint-limit box (module docstring).

    Args:
        robot: the plant.
        samples: states from :func:`symosc.gains.sampling.sample_states` (Â = A).
        directions: unit q̇ directions per state for β2 (:func:`unit_directions`).
        seed: seed of the random directions.
        optimise: refine the sampled sup by L-BFGS-B.
        starts: local optimisations per constant.

    Returns:
        name → :class:`~symosc.gains.constants.Constant` (``beta1``, ``lambda_m``, ``beta2``,
        ``beta3``).
    """
    base = robot_constants(robot, samples, names=("lambda_min_Ahat", "lambda_max_Ahat"), optimise=optimise,
                           starts=starts)
    out = {"beta1": replace(base["lambda_max_Ahat"], name="beta1",
                            symbol=r"\beta_1 = \sup_q \lambda_M(M(q))"),
           "lambda_m": replace(base["lambda_min_Ahat"], name="lambda_m",
                               symbol=r"\lambda_m = \inf_q \lambda_m(M(q))")}
    lower, upper, box = joint_box(robot)
    bounds = list(zip(lower, upper))
    n, count = robot.nv, len(samples.q)
    rng = np.random.default_rng(seed)
    dirs = unit_directions(n, directions, rng)

    gamma = coriolis_terms(robot, samples.q)
    norms = np.linalg.norm(coriolis_matrix(gamma[:, None], dirs[None]), ord=2, axis=(-2, -1))  # (N, D)
    flat = np.argsort(-norms, axis=None)
    sampled = float(norms.flat[flat[0]])
    s0, d0 = np.unravel_index(flat[0], norms.shape)
    argq = samples.q[s0]

    def c_norm(x: np.ndarray) -> float:
        v = x[n:] / max(np.linalg.norm(x[n:]), 1e-12)
        return float(np.linalg.norm(coriolis_matrix(coriolis_terms(robot, x[:n]), v), 2))

    value, how = sampled, f"max over {count} sampled states × {len(dirs)} unit directions q̇"
    if optimise:
        picks = [np.concatenate([samples.q[s], dirs[d]]) for s, d in
                 (np.unravel_index(i, norms.shape) for i in flat[:starts])]
        value, arg = _refine(c_norm, picks, bounds + [(-1.0, 1.0)] * n, sampled)
        argq = arg[:n] if arg is not None else argq
        how += f", then L-BFGS-B over (q, q̇) from the best {starts} (sampled best {sampled:.6g})"
    out["beta2"] = Constant("beta2", r"\beta_2 = \sup_{q,\ \|\dot q\| = 1} \|C(q, \dot q)\|", value, sampled,
                            tuple(float(v) for v in argq), how + "; C from the Christoffel symbols",
                            box, count, None, "none (needs bounds of ∂M/∂q over the box)")

    _, G = mass_and_gravity(robot, samples.q)
    gn = np.linalg.norm(G, axis=1)
    order = np.argsort(-gn)
    sampled, argq = float(gn[order[0]]), samples.q[order[0]]
    value, how = sampled, f"max over {count} sampled states"
    if optimise and np.ptp(gn) > 1e-12:
        def g_norm(x):
            return float(np.linalg.norm(mass_and_gravity(robot, x)[1][0]))
        value, arg = _refine(g_norm, [samples.q[i] for i in order[:starts]], bounds, sampled)
        argq = arg if arg is not None else argq
        how += f", then L-BFGS-B from the best {starts} (sampled best {sampled:.6g})"
    bound, text = gravity_norm_bound(robot)
    out["beta3"] = Constant("beta3", r"\beta_3 = \sup_q \|G(q)\|", value, sampled, tuple(float(v) for v in argq),
                            how, box, count, bound, text)
    trace, text = inertia_trace_bound(robot)
    out["beta1"] = replace(out["beta1"], guaranteed=trace, guaranteed_how=text)
    return out


@dataclass(frozen=True)
class ReferenceBounds:
    """Bounds of the admittance references and of q̇_s, q̈_s on the tracking ball.

    Attributes:
        wrench_max: F̄ per filtered axis (N or N·m).
        gains: (G_x, G_dx, G_ddx) per axis (impulse-response L1 norms, m/N or rad/(N·m)).
        x_r, dx_r: per-axis sup |x_r,i|, |ẋ_r,i| (rad, rad/s per step).
        dq_r, ddq_r: sup ‖q̇_r‖ (rad/s), sup ‖q̈_r‖ (rad/s²) by eq. (7) per step.
        e_max, v_max: the ball ‖q − q_r‖ ≤ e_max (rad), ‖q̇‖ ≤ v_max (rad/s).
        lam: λ_max(Λ) (1/s).
        dq_s, ddq_s: sup ‖q̇_s‖ (rad/s), sup ‖q̈_s‖ (rad/s²) on the ball.
        dt: the control period T of eq. (7) (s).
    """

    wrench_max: tuple[float, ...]
    gains: tuple[tuple[float, float, float], ...]
    x_r: tuple[float, ...]
    dx_r: tuple[float, ...]
    dq_r: float
    ddq_r: float
    e_max: float
    v_max: float
    lam: float
    dq_s: float
    ddq_s: float
    dt: float

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def box_image_norm(S: np.ndarray, b: np.ndarray) -> float:
    """``sup {‖S x‖₂ : |x_i| ≤ b_i}``, exact: a convex function peaks at a vertex of the box."""
    m = len(b)
    if m > 16:
        return float(np.linalg.norm(S, 2) * np.linalg.norm(b))
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=m)))
    return float(np.max(np.linalg.norm((signs * b) @ np.asarray(S, dtype=float).T, axis=1)))


def reference_bounds(mass, damping, stiffness, joint_map, wrench_max, dt: float, lam: float, e_max: float,
                     v_max: float) -> ReferenceBounds:
    """Bounds of q̇_r, q̈_r (eq. (7) per step) and q̇_s, q̈_s on the tracking ball.

    Args:
        mass, damping, stiffness: per-axis M_a, B_a, K_a (eqs. (1)-(3)).
        joint_map: S (nv × m), Δq_r = S x_r (eqs. (11)/(13)/(15)).
        wrench_max: F̄ per axis (N or N·m), scalar or per axis.
        dt: control period T (s).
        lam: λ_max(Λ) of Ω = (q̇ − q̇_r) + Λ(q − q_r) (eq. (24)), 1/s.
        e_max, v_max: the ball ‖q − q_r‖ ≤ e_max (rad), ‖q̇‖ ≤ v_max (rad/s).
    """
    from symosc.admittance import impulse_bounds

    S = np.asarray(joint_map, dtype=float)
    m = S.shape[1]
    F = np.broadcast_to(np.asarray(wrench_max, dtype=float), (m,))
    per_axis = [tuple(float(v) for v in impulse_bounds(*(np.broadcast_to(np.asarray(p, float), (m,))[i]
                                                       for p in (mass, damping, stiffness)))) for i in range(m)]
    x_r = np.array([g[0] for g in per_axis]) * F
    dx_r = np.array([g[1] for g in per_axis]) * F
    dq_r = box_image_norm(S, x_r) / dt
    ddq_r = box_image_norm(S, dx_r) / dt
    dq_s = dq_r + lam * e_max
    ddq_s = ddq_r + lam * (v_max + dq_r)
    return ReferenceBounds(tuple(float(f) for f in F), tuple(per_axis), tuple(map(float, x_r)),
                           tuple(map(float, dx_r)), dq_r, ddq_r, e_max, v_max, lam, dq_s, ddq_s, dt)


def uncertainty_bound(constants: dict[str, Constant], refs: ReferenceBounds, gravity: bool, d_max: float = 0.0,
                      guaranteed: bool = False) -> float:
    """k̄ ≥ ‖M q̈_s + C q̇_s − d‖ (Theorem 1, ``gravity=False``) or ‖M q̈_s + C q̇_s + G‖ (Theorem 2).

    ``k̄ = β1 ‖q̈_s‖ + β2 v_max ‖q̇_s‖ + (β3 | d̄)`` on the ball (eqs. (20), (21), (23)); with
    ``guaranteed=True`` the guaranteed β1, β3 are used (β2 has no guaranteed bound: its
    sampled value is kept).
    """
    def pick(name):
        c = constants[name]
        return c.guaranteed if guaranteed and c.guaranteed is not None else c.value

    return pick("beta1") * refs.ddq_s + pick("beta2") * refs.v_max * refs.dq_s + (pick("beta3") if gravity else d_max)


def sample_ball(robot: RobotModel, refs: ReferenceBounds, joint_map, lam: np.ndarray, count: int, seed: int):
    """Seeded states of the tracking ball with references inside the filter's bounds.

    q uniform in the joint-limit box; e = q − q_r uniform in ‖e‖ ≤ e_max; q̇ in ‖q̇‖ ≤ v_max;
    x_r, ẋ_r per axis in [−bound, bound] (half of the states at a random vertex, the
    adversarial case); q̇_r = S x_r / T, q̈_r = S ẋ_r / T (eq. (7)).

    Returns:
        dict of (count, n) arrays ``q``, ``dq``, ``dq_s``, ``ddq_s``.
    """
    rng = np.random.default_rng(seed)
    lower, upper, _ = joint_box(robot)
    n = robot.nv
    S = np.asarray(joint_map, dtype=float)
    m = S.shape[1]

    def ball(radius):
        v = rng.standard_normal((count, n))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        return v * radius * rng.uniform(0, 1, (count, 1)) ** (1.0 / n)

    def box(b):
        u = rng.uniform(-1, 1, (count, m))
        vertex = rng.uniform(size=count) < 0.5
        u[vertex] = np.sign(u[vertex])
        return u * np.asarray(b)

    q = rng.uniform(lower, upper, (count, n))
    e, dq = ball(refs.e_max), ball(refs.v_max)
    dq_r, ddq_r = box(refs.x_r) @ S.T / refs.dt, box(refs.dx_r) @ S.T / refs.dt
    L = np.diag(np.broadcast_to(np.asarray(lam, float), (n,)))
    return {"q": q, "dq": dq, "dq_s": dq_r - e @ L.T, "ddq_s": ddq_r - (dq - dq_r) @ L.T}


def sampled_uncertainty(robot: RobotModel, states: dict, gravity: bool) -> np.ndarray:
    """‖M q̈_s + C(q, q̇) q̇_s (+ G)‖ at :func:`sample_ball` states (N·m), Christoffel C."""
    M, G = mass_and_gravity(robot, states["q"])
    C = coriolis_matrix(coriolis_terms(robot, states["q"]), states["dq"])
    y = np.einsum("sij,sj->si", M, states["ddq_s"]) + np.einsum("sij,sj->si", C, states["dq_s"])
    return np.linalg.norm(y + G if gravity else y, axis=1)
