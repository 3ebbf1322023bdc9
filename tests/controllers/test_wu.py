"""The compiled ``osf`` (Wu eqs. 8-9), ``hpdplus``/``hpdplus_eff`` (10a-e) and ``pdmt`` (12-14)
torques of g1_upper's
four-level hierarchy against numpy laws on Pinocchio (crba, computeCoriolisMatrix, frame
Jacobians, J̄̇ and Ḃ by central differences, D by scipy's eigh), and their closed loops
on the plant M q̈ = τ + τ_ext − h (pin.aba): ẍ = ẍ_ref (OSF), Wu eq. (11) (HPD+, with and
without the bottom-up coupling B⁻ᵀ F_ext) and Wu eq. (15) (PDMT)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import symosc
from conftest import frame_tasks, pinocchio_quantities, task_matrices
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller
from symosc.controllers.wu import EXTERNAL_FORCE_LAWS, LAWS
from symosc.robot import load_robot, robots_dir
from test_hierarchy import states, wu_oracle
from test_osc import random_inputs

CONFIG = robots_dir() / "g1_upper" / "hierarchy.toml"


@pytest.fixture(scope="module")
def robot():
    return load_robot("g1_upper", config=CONFIG)


@pytest.fixture(scope="module")
def specs(robot):
    return {law: build_controller(robot, law) for law in LAWS}


@pytest.fixture(scope="module")
def compiled(specs, tmp_path_factory):
    """Each law's ``tau`` function alone, generated, compiled and loaded."""
    out = tmp_path_factory.mktemp("generated")
    loaded = {}
    for law, spec in specs.items():
        tau_only = dataclasses.replace(spec, functions=tuple(f for f in spec.functions if f.role == "tau"))
        loaded[law] = symosc.load(write_folder(render(tau_only), out / "g1_upper" / law))
    return loaded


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
        full = np.concatenate([placement.translation - inputs[f"x{i}_d"],
                               pin.log3(placement.rotation @ inputs[f"R{i}_d"].T)])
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


def relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


@pytest.mark.parametrize("law", LAWS)
def test_compiled_torque_matches_numpy_law(robot, compiled, law):
    """Generated τ = the numpy law to 1e-9 relative on 10 seeded states with cond(J) < 1e3."""
    rng = np.random.default_rng(23)
    worst = 0.0
    for q, v, tau_ext in states(robot, 10, seed=11):
        inputs = law_inputs(robot, law, q, rng) | {"tau_ext": tau_ext}
        given = inputs if law in EXTERNAL_FORCE_LAWS else {k: x for k, x in inputs.items() if k != "tau_ext"}
        out = compiled[law].tau(q=q, dq=v, **given)
        assert out["status"][0] == 0
        expected, _ = numpy_law(robot, law, q, v, inputs if law in EXTERNAL_FORCE_LAWS
                                else inputs | {"tau_ext": np.zeros(robot.nv)})
        worst = max(worst, relative(out["tau"], expected))
    print(law, worst)
    assert worst < 1e-9


def task_acceleration(robot, q, v, tau, parts):
    """ẍ = J q̈ + J̇ q̇ with q̈ from pin.aba of τ (τ_ext included by the caller)."""
    ddq = pin.aba(robot.model, robot.model.createData(), q, v, tau)
    return parts["J"] @ ddq + parts["dJdq"]


def test_osf_closed_loop_is_the_desired_impedance(robot, compiled):
    """Wu eqs. (8)-(9) on the plant: Λ_des ẍ̃ + D ẋ̃ + K x̃ = F_ext on every level, with a
    random τ_ext the controller knows (ground truth); D from scipy, ζ = 0.7 per Table I."""
    rng = np.random.default_rng(29)
    worst = 0.0
    for q, v, tau_ext in states(robot, 5, seed=12):
        inputs = law_inputs(robot, "osf", q, rng) | {"tau_ext": tau_ext}
        tau = compiled["osf"].tau(q=q, dq=v, **inputs)["tau"]
        _, p = numpy_law(robot, "osf", q, v, inputs)
        ddx = task_acceleration(robot, q, v, tau + tau_ext, p)
        left = p["Lambda_des"] * (ddx - p["ddx_des"]) + p["D"] @ p["dx_tilde"] + p["K"] * p["x_tilde"]
        worst = max(worst, relative(left, p["F"]))
    print(worst)
    assert worst < 1e-8


def test_pdmt_closed_loop_is_decoupled(robot, compiled):
    """Wu eq. (15) on the plant; a torque on L4's joints (the shoulder rolls) is F_ext on L4
    only, and with ground-truth τ_ext it leaves L1-L3's task accelerations unchanged: L1
    follows Λ_1 ẍ̃_1 + (μ̄_1 + D_1) ẋ̃_1 + K_1 x̃_1 = 0 while the joint accelerations change."""
    rng = np.random.default_rng(31)
    L4 = list(robot.tasks[3].rows)
    upper = slice(0, robot.nv - len(L4))
    worst = {"(15)": 0.0, "L1-L3 unchanged": 0.0, "L1 F = 0": 0.0}
    for q, v, _ in states(robot, 5, seed=13):
        inputs = law_inputs(robot, "pdmt", q, rng)
        tau_ext = np.zeros(robot.nv)
        tau_ext[L4] = rng.uniform(20, 40, len(L4)) * rng.choice([-1, 1], len(L4))  # N·m on the shoulder rolls
        accelerations = []
        for applied in (np.zeros(robot.nv), tau_ext):
            case = inputs | {"tau_ext": applied}
            tau = compiled["pdmt"].tau(q=q, dq=v, **case)["tau"]
            _, p = numpy_law(robot, "pdmt", q, v, case)
            ddx = task_acceleration(robot, q, v, tau + applied, p)
            left = p["Lambda"] @ (ddx - p["ddx_des"]) + (p["mu_bar"] + p["D"]) @ p["dx_tilde"] + p["K"] * p["x_tilde"]
            worst["(15)"] = max(worst["(15)"], relative(left, p["F"]))
            accelerations.append(ddx)
        assert np.max(np.abs(p["F"][upper])) < 1e-12 * np.max(np.abs(tau_ext))  # F_ext only on L4
        change = accelerations[1] - accelerations[0]
        assert np.max(np.abs(change[upper.stop:])) > 10.0  # L4 feels the torque (rad/s²)
        worst["L1-L3 unchanged"] = max(worst["L1-L3 unchanged"], np.max(np.abs(change[upper]))
                                       / np.max(np.abs(change)))
        rows = slice(0, 6)
        left = (p["Lambda"][rows, rows] @ (accelerations[1][rows] - p["ddx_des"][rows])
                + (p["mu_bar"] + p["D"])[rows, rows] @ p["dx_tilde"][rows] + p["K"][rows] * p["x_tilde"][rows])
        scale = np.max(np.abs(p["K"][rows] * p["x_tilde"][rows]))  # N, N·m
        worst["L1 F = 0"] = max(worst["L1 F = 0"], np.max(np.abs(left)) / scale)
    print(worst)
    assert max(worst.values()) < 1e-8, worst


@pytest.mark.parametrize("law", ["hpdplus", "hpdplus_eff"])
def test_hpdplus_closed_loop_is_eq_11(robot, compiled, law):
    """Wu eq. (11) on the plant: Λ ẍ̃ + (μ̄ + D) ẋ̃ + K x̃ = F − μ̄ (B − I) ẋ̃ − Λ ((B − I) ẍ̃ + Ḃ ẋ̃)
    with F = F_ext (``hpdplus_eff``) or B⁻ᵀ F_ext (``hpdplus``). A torque on L4's joints (F_ext on
    L4 only) leaves L1 (B's first block row is [I 0 ...], constant) unaffected with (10e), and
    moves it through the bottom-up coupling (B⁻ᵀ F_ext)_1 ≠ 0 without."""
    rng = np.random.default_rng(37)
    L4 = list(robot.tasks[3].rows)
    n, I = robot.nv, np.eye(robot.nv)
    L1 = slice(0, 6)
    worst, moved = 0.0, []
    for q, v, _ in states(robot, 5, seed=14):
        inputs = law_inputs(robot, law, q, rng)
        tau_ext = np.zeros(n)
        tau_ext[L4] = rng.uniform(20, 40, len(L4)) * rng.choice([-1, 1], len(L4))  # N·m on the shoulder rolls
        accelerations = []
        for applied in (np.zeros(n), tau_ext):
            given = inputs | {"tau_ext": applied} if law in EXTERNAL_FORCE_LAWS else inputs
            tau = compiled[law].tau(q=q, dq=v, **given)["tau"]
            _, p = numpy_law(robot, law, q, v, inputs | {"tau_ext": applied})
            ddx = task_acceleration(robot, q, v, tau + applied, p)
            B, ddx_tilde = p["B"], ddx - p["ddx_des"]
            F = p["F"] if law == "hpdplus_eff" else np.linalg.solve(B.T, p["F"])
            left = p["Lambda"] @ ddx_tilde + (p["mu_bar"] + p["D"]) @ p["dx_tilde"] + p["K"] * p["x_tilde"]
            right = F - p["mu_bar"] @ (B - I) @ p["dx_tilde"] - p["Lambda"] @ ((B - I) @ ddx_tilde + p["dB"] @ p["dx_tilde"])
            worst = max(worst, relative(left, right))
            accelerations.append(ddx)
        change = accelerations[1] - accelerations[0]
        moved.append(np.max(np.abs(change[L1])) / np.max(np.abs(change)))
    print(law, worst, moved)
    assert worst < 1e-8
    if law == "hpdplus_eff":
        assert max(moved) < 1e-9  # L1 decoupled from the L4 torque
    else:
        assert min(moved) > 1e-3  # bottom-up coupling B⁻ᵀ F_ext reaches L1


def test_roles_and_table_i_defaults(robot, specs):
    """Roles tau, opspace, hierarchy, observer (their 2-lane twins named apart); K, ζ, D defaults = Wu Table I (Experiments #1);
    Λ_des default = the diagonal of numpy's natural Λ_i at q_rest."""
    w = wu_oracle(robot, np.asarray(robot.q_rest), np.zeros(robot.nv), np.zeros(robot.nv))
    table = {1: [900] * 3 + [150] * 3, 2: [900] * 3 + [150] * 3, 3: [1200, 1200, 150], 4: [150, 150]}
    for law, spec in specs.items():
        assert [f.role for f in spec.functions] == ["tau", "opspace", "hierarchy", "observer"]
        twins = [f.lanes.function.name() for f in spec.functions if f.lanes is not None]
        assert len(twins) == 4 and len(set(twins)) == 4, twins  # one C name each in the folder
        defaults = {p.name: np.array(p.default) for p in spec.functions[0].inputs if p.default is not None}
        for i, _, rows in levels(robot):
            assert np.array_equal(defaults[f"K{i}"], table[i])
            assert defaults[f"zeta{i}"][0] == (0.0 if i == 4 else 0.7)
            assert np.array_equal(defaults[f"D{i}"], [20, 20] if i == 4 else np.zeros(len(table[i])))
            if law == "osf":
                assert relative(defaults[f"Lambda{i}_des"], np.diag(w["Lambda"])[rows]) < 1e-9
            else:
                assert f"Lambda{i}_des" not in defaults
        if law in EXTERNAL_FORCE_LAWS:
            assert np.array_equal(defaults["tau_ext"], np.zeros(robot.nv))
        else:
            assert "tau_ext" not in [p.name for p in spec.functions[0].inputs]  # HPD+ w/o eff: no τ_ext
