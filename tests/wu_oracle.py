"""numpy oracles of Wu, Ott, Dietrich's hierarchy (eqs. 3-7, 10) and of its four laws
(osf eqs. 8-9, hpdplus/hpdplus_eff eqs. 10a-e, pdmt eqs. 12-14), on Pinocchio: M, frame
Jacobians, computeCoriolisMatrix, explicit inverses, J̄̇ and Ḃ by 4th-order central
differences, the double-diagonalisation damping by scipy's eigh. Used by
tests/test_hierarchy.py and the tests of the Wu controllers (g1_upper, Talos upper body)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import scipy.linalg

from conftest import frame_tasks, pinocchio_quantities, task_matrices, textbook_opspace
from controllers.test_osc import random_inputs
from symosc.robot import load_robot, robots_dir

#: g1_upper's four-level hierarchy (Wu Fig. 1 analogue).
CONFIG = robots_dir() / "g1_upper" / "hierarchy.toml"

#: States near the rest posture: q_rest + U(−SPREAD, SPREAD) rad, velocities N(0, 1) rad/s.
SPREAD = 0.3
#: Relative comparisons only on states with cond(J) below this (DESIGN: oracles).
MAX_CONDITION = 1e3
#: Step of the central differences along q̇ (s): their error is truncation-dominated down to
#: ~1e-4 on these states (measured: 1e-3 gave 1e-7 relative on Ḃ, 1e-4 gives ~1e-11).
STEP = 1e-4


def g1_hierarchy():
    """g1_upper with :data:`CONFIG`'s hierarchy."""
    return load_robot("g1_upper", config=CONFIG)


def relative(a, b) -> float:
    """Error relative to the reference's largest entry, floored at 1 (SI units)."""
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


def rate(f, q, v):
    """(d/dt) f(q) along q̇ = v: 4th-order central difference with step :data:`STEP`."""
    h = STEP
    return (8 * (f(q + h * v) - f(q - h * v)) - (f(q + 2 * h * v) - f(q - 2 * h * v))) / (12 * h)


def oracle(robot, q):
    """numpy on Pinocchio: M, J (eq. 3), J̄ = [J_i N_iᵀ] (5), J̄⁻¹ (6) with explicit inverses."""
    zero = np.zeros(robot.nv)
    ref = pinocchio_quantities(robot.model, q, zero, frame_tasks(robot))
    Js, dJdqs = task_matrices(robot, ref)
    textbook = textbook_opspace(ref["M"], ref["h"], ref["g"], Js, dJdqs)
    Jbar = np.vstack([J @ N.T for J, N in zip(Js, textbook["N"])])
    return {"M": ref["M"], "g": ref["g"], "J": np.vstack(Js), "Jbar": Jbar, "Jbar_inv": np.hstack(textbook["Jbar"])}


def wu_oracle(robot, q, v, tau_ext):
    """Wu eqs. (4), (7b), (7c), (10) in numpy: C from pin.computeCoriolisMatrix, J̄̇ and Ḃ by
    central differences of the numpy J̄ and B = J̄ J⁻¹."""
    o = oracle(robot, q)
    C = pin.computeCoriolisMatrix(robot.model, robot.model.createData(), q, v)
    Jbar_inv = o["Jbar_inv"]
    Lambda = Jbar_inv.T @ o["M"] @ Jbar_inv  # (7b), the definition
    dJbar = rate(lambda x: oracle(robot, x)["Jbar"], q, v)
    mu = (Jbar_inv.T @ C - Lambda @ dJbar) @ Jbar_inv  # (7c)

    def coupling(x):
        ox = oracle(robot, x)
        return ox["Jbar"] @ np.linalg.inv(ox["J"])

    return {"Lambda": Lambda, "mu": mu, "B": coupling(q), "dB": rate(coupling, q, v),
            "F_ext": np.linalg.solve(o["J"].T, tau_ext), **o}


def states(robot, count, seed):
    """Seeded states near the rest posture with cond(J) < :data:`MAX_CONDITION`."""
    rng = np.random.default_rng(seed)
    q_rest = np.asarray(robot.q_rest)
    out = []
    while len(out) < count:
        q = q_rest + rng.uniform(-SPREAD, SPREAD, robot.nv)
        if np.linalg.cond(oracle(robot, q)["J"]) < MAX_CONDITION:
            out.append((q, rng.standard_normal(robot.nv), 10.0 * rng.standard_normal(robot.nv)))
    return out


def levels(robot):
    """(i, task, row slice) of every level."""
    out, start = [], 0
    for i, task in enumerate(robot.tasks, start=1):
        out.append((i, task, slice(start, start + task.dim)))
        start += task.dim
    return out


def law_inputs(robot, law, q, rng):
    """The references of ``osc``'s random_inputs near the current pose, random positive gains."""
    inputs = {k: x for k, x in random_inputs(robot, q, rng).items()
              if not k.startswith(("kp", "kd", "q_rest"))}
    for i, task, _ in levels(robot):
        inputs.update({f"K{i}": rng.uniform(50, 1500, task.dim), f"zeta{i}": np.array([rng.uniform(0.3, 1.2)]),
                       f"D{i}": rng.uniform(0, 30, task.dim)})
        if law == "osf":
            inputs[f"Lambda{i}_des"] = rng.uniform(0.01, 10, task.dim)
    return inputs


def tracking_errors(robot, q, inputs):
    """x̃ = x − x_des stacked: p − x_d, log3(R R_dᵀ) (= −log3(R_d Rᵀ)), joints q − q_d."""
    ref = pinocchio_quantities(robot.model, q, np.zeros(robot.nv), frame_tasks(robot))
    out, k = [], 0
    for i, task, _ in levels(robot):
        if task.kind == "joints":
            out.append(q[list(task.rows)] - inputs[f"x{i}_d"])
            continue
        placement = ref["placement"][k]
        k += 1
        position = placement.translation - inputs[f"x{i}_d"] if task.has_position else np.zeros(3)
        angle = pin.log3(placement.rotation @ inputs[f"R{i}_d"].T) if task.has_orientation else np.zeros(3)
        full = np.concatenate([position, angle])
        out.append(full[list(task.rows)])
    return np.concatenate(out)


def damping(Lambda, K, zeta, D_extra):
    """D = Λ Φ diag(2 ζ ω) Φᵀ Λ + diag(D_extra), Φᵀ Λ Φ = I, K Φ = Λ Φ diag(ω²) (scipy eigh)."""
    w, Phi = scipy.linalg.eigh(np.diag(K), Lambda)
    return Lambda @ Phi @ np.diag(2 * zeta * np.sqrt(np.maximum(w, 0))) @ Phi.T @ Lambda + np.diag(D_extra)


def numpy_law(robot, law, q, v, inputs):
    """Wu eqs. (8)-(9) or (10b-c, 10e, 12)-(14) with explicit inverses; returns τ and the parts."""
    tau_ext = inputs["tau_ext"]
    w = wu_oracle(robot, q, v, tau_ext)
    ref = pinocchio_quantities(robot.model, q, v, frame_tasks(robot))
    Js, dJdqs = task_matrices(robot, ref)
    J, dJdq, Jbar, Jbar_inv, Lambda = np.vstack(Js), np.concatenate(dJdqs), w["Jbar"], w["Jbar_inv"], w["Lambda"]
    C = pin.computeCoriolisMatrix(robot.model, robot.model.createData(), q, v)
    x_tilde = tracking_errors(robot, q, inputs)
    dx_des = np.concatenate([inputs[f"v{i}_d"] for i, _, _ in levels(robot)])
    ddx_des = np.concatenate([inputs[f"a{i}_d"] for i, _, _ in levels(robot)])
    dx_tilde = J @ v - dx_des
    F = np.linalg.solve(J.T, tau_ext)  # Wu eq. 4
    K = np.concatenate([inputs[f"K{i}"] for i, _, _ in levels(robot)])
    n = robot.nv
    D, mu_bar, Lambda_des = np.zeros((n, n)), np.zeros((n, n)), None
    for i, _, rows in levels(robot):
        inertia = np.diag(inputs[f"Lambda{i}_des"]) if law == "osf" else Lambda[rows, rows]
        D[rows, rows] = damping(inertia, inputs[f"K{i}"], inputs[f"zeta{i}"][0], inputs[f"D{i}"])
        mu_bar[rows, rows] = w["mu"][rows, rows]
    parts = {"J": J, "dJdq": dJdq, "D": D, "K": K, "x_tilde": x_tilde, "dx_tilde": dx_tilde, "F": F,
             "ddx_des": ddx_des, "Lambda": Lambda, "mu_bar": mu_bar}
    if law == "osf":
        Lambda_des = np.concatenate([inputs[f"Lambda{i}_des"] for i, _, _ in levels(robot)])
        ddx_ref = ddx_des + (F - D @ dx_tilde - K * x_tilde) / Lambda_des  # (9)
        tau = w["g"] + C @ v - tau_ext + w["M"] @ np.linalg.solve(J, ddx_ref - dJdq)  # (8)
        return tau, parts | {"Lambda_des": Lambda_des}
    B, dB, mu = w["B"], w["dB"], w["mu"]
    I = np.eye(n)
    tau_mu = Jbar.T @ (mu - mu_bar) @ (Jbar @ v)  # (10b)
    tau_pd = Jbar.T @ (-D @ dx_tilde - K * x_tilde)  # (10c)
    tau_comp = Jbar.T @ (I - np.linalg.inv(B).T) @ F  # (10e)
    parts |= {"B": B, "dB": dB}
    if law.startswith("hpdplus"):
        tau_ff = Jbar.T @ (Lambda @ (B @ ddx_des + dB @ dx_des) + mu_bar @ B @ dx_des)  # (10d)
        return w["g"] + tau_mu + tau_pd + tau_ff + (tau_comp if law == "hpdplus_eff" else 0.0), parts  # (10a)
    ddx_ref = ddx_des + np.linalg.solve(Lambda, F - (mu_bar + D) @ dx_tilde - K * x_tilde)  # (13)
    tau_ff = Jbar.T @ Lambda @ (ddx_des + (B - I) @ ddx_ref + dB @ (J @ v)) \
        + Jbar.T @ mu_bar @ (dx_des + (B - I) @ (J @ v))  # (12)
    return w["g"] + tau_mu + tau_pd + tau_ff + tau_comp, parts  # (14)


def torque_error(robot, controller, law, count, seed, rng, external_laws) -> float:
    """Worst relative error of a compiled law's ``tau`` against :func:`numpy_law` over
    ``count`` seeded :func:`states` (a law outside ``external_laws`` gets no τ_ext input, and
    its numpy law none either)."""
    worst = 0.0
    for q, v, tau_ext in states(robot, count, seed=seed):
        inputs = law_inputs(robot, law, q, rng) | {"tau_ext": tau_ext if law in external_laws else np.zeros(robot.nv)}
        given = inputs if law in external_laws else {k: x for k, x in inputs.items() if k != "tau_ext"}
        out = controller.tau(q=q, dq=v, **given)
        assert out["status"][0] == 0
        expected, _ = numpy_law(robot, law, q, v, inputs)
        worst = max(worst, relative(out["tau"], expected))
    return worst
