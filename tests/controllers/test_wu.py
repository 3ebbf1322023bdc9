"""The compiled ``osf`` (Wu eqs. 8-9), ``hpdplus``/``hpdplus_eff`` (10a-e) and ``pdmt`` (12-14)
torques of g1_upper's four-level hierarchy against the numpy laws of tests/wu_oracle.py
(Pinocchio; J̄̇ and Ḃ by central differences, D by scipy's eigh), and their closed loops
on the plant M q̈ = τ + τ_ext − h (pin.aba): ẍ = ẍ_ref (OSF), Wu eq. (11) (HPD+, with and
without the bottom-up coupling B⁻ᵀ F_ext) and Wu eq. (15) (PDMT)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller
from symosc.controllers.wu import EXTERNAL_FORCE_LAWS, LAWS
from wu_oracle import g1_hierarchy, law_inputs, levels, numpy_law, relative, states, torque_error, wu_oracle



@pytest.fixture(scope="module")
def robot():
    return g1_hierarchy()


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


@pytest.mark.parametrize("law", LAWS)
def test_compiled_torque_matches_numpy_law(robot, compiled, law):
    """Generated τ = the numpy law to 1e-9 relative on 10 seeded states with cond(J) < 1e3."""
    worst = torque_error(robot, compiled[law], law, 10, 11, np.random.default_rng(23), EXTERNAL_FORCE_LAWS)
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
