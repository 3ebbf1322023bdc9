"""``symosc verify`` for the Wu laws (:mod:`symosc.gains.wu`) on g1_upper's four-level hierarchy.

Oracles: numpy SVD of Pinocchio's stacked frame Jacobians and Basso's textbook Λ_i (conftest),
the symbolic Λ_des default of the generated code, finite differences of the numpy Λ_i (Λ̇),
scipy's generalised eigh (double-diagonalisation damping), scipy's expm of the held-input
system (the discrete transition matrix), Vuong's scalar ZOH matrix
(:func:`symosc.gains.discrete.zoh_pd_matrix`), and the CLI's exit codes and JSON.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg

from conftest import frame_tasks, pinocchio_quantities, task_matrices, textbook_opspace
from symosc.controllers import wu as laws
from symosc.errors import InputError
from symosc.gains import discrete as dsc
from symosc.gains.wu import dd_damping, skew_symmetry, transition, verify_wu
from symosc.gains.wu_gains import scaled, wu_gains
from symosc.gains.wu_samples import hierarchy_samples, natural_inertias
from symosc.robot import load_robot, robots_dir

CONFIG = robots_dir() / "g1_upper" / "hierarchy.toml"


@pytest.fixture(scope="module")
def robot():
    return load_robot("g1_upper", config=CONFIG)


def oracle(robot, q):
    """The stacked J (Wu eq. 3) and Basso's textbook Λ_i (explicit inverses), from conftest."""
    ref = pinocchio_quantities(robot.model, q, np.zeros(robot.nv), frame_tasks(robot))
    Js, dJdqs = task_matrices(robot, ref)
    return {"J": np.vstack(Js), "Lambda": textbook_opspace(ref["M"], ref["h"], ref["g"], Js, dJdqs)["Lambda"]}


@pytest.fixture(scope="module")
def samples(robot):
    return hierarchy_samples(robot, seed=0, near=100, box=300)


def config_with(tmp_path, text: str):
    path = tmp_path / "hierarchy_test.toml"
    path.write_text(CONFIG.read_text() + "\n" + text)
    return path


def cli(*args):
    return subprocess.run([sys.executable, "-m", "symosc.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def test_table_i_defaults_hold_for_every_law(robot, samples):
    assert set(laws.LAWS) >= {"osf", "pdmt"}
    defaults = laws.table_i_defaults(robot.tasks)
    for law in laws.LAWS:
        result = verify_wu(robot, law, samples=samples)
        assert result.all_hold, result.summary()
        for i in range(1, len(robot.tasks) + 1):
            assert np.array_equal(result.gains.K[i - 1], defaults[f"K{i}"])
            assert np.array_equal(result.gains.D[i - 1], defaults[f"D{i}"])
        assert result.gains.K[0].tolist() == [900.0] * 3 + [150.0] * 3 and result.gains.zeta[:3] == (0.7,) * 3
        ids = {c.id for c in result.conditions}
        assert {"K_positive", "D_positive", "J_invertible_path", "skew_symmetry", "discrete_L4"} <= ids
        assert ("Lambda_des_positive" in ids) == (law == "osf")


def test_osf_lambda_des_is_the_natural_inertia_diagonal_at_q_rest(robot, samples):
    """Λ_i,des default = diag Λ_i(q_rest): against the generated code's symbolic default
    (:func:`symosc.controllers.wu.natural_inertia_diagonal`) and Basso's textbook recursion
    with explicit inverses (conftest)."""
    from symosc.opspace import opspace, task_scales
    from symosc.symbolic import symbolic_model

    g = verify_wu(robot, "osf", samples=samples).gains
    sym = symbolic_model(robot)
    symbolic = laws.natural_inertia_diagonal(sym, opspace(sym, scales=task_scales(robot)), robot.q_rest)
    textbook = oracle(robot, np.asarray(robot.q_rest))["Lambda"]
    for i in range(len(robot.tasks)):
        assert np.allclose(g.Lambda_des[i], np.diag(textbook[i]), rtol=1e-9, atol=0)
        assert np.allclose(g.Lambda_des[i], symbolic[f"Lambda{i + 1}_des"], rtol=1e-9, atol=0)


def test_sigma_min_equals_numpy_svd_of_pinocchio_stacked_j_at_q_rest(robot, samples):
    result = verify_wu(robot, "pdmt", samples=samples)
    q = np.asarray(robot.q_rest)
    sigma = np.linalg.svd(oracle(robot, q)["J"], compute_uv=False)
    details = result.condition("J_invertible_path").details
    assert abs(details["sigma_min_at_q_rest"] - sigma[-1]) <= 1e-10 * sigma[-1]
    assert abs(details["cond_at_q_rest"] - sigma[0] / sigma[-1]) <= 1e-10 * sigma[0] / sigma[-1]
    box = np.array([np.linalg.svd(oracle(robot, x)["J"], compute_uv=False)[-1] for x in samples.q[~samples.path]])
    assert result.constants["sigma_min_J_box"].value == pytest.approx(box.min(), rel=1e-10)


def test_non_positive_definite_k_fails_naming_k(robot, samples):
    bad = verify_wu(robot, "pdmt", {"K2": [900, 900, -5, 150, 150, 150]}, samples=samples)
    assert not bad.all_hold
    k = bad.condition("K_positive")
    assert not k.holds and k.margin == -5 and k.details["worst_level"] == 2
    assert "FAILS: K_positive" in bad.summary()


def test_zero_damping_fails_d_positive(robot, samples):
    bad = verify_wu(robot, "pdmt", {"zeta1": 0.0}, samples=samples)
    assert not bad.condition("D_positive").holds and bad.condition("D_positive").details["worst_level"] == 1
    assert bad.condition("K_positive").holds


def test_non_positive_lambda_des_fails_without_a_traceback(robot, samples):
    bad = verify_wu(robot, "osf", {"Lambda3_des": [3.2, -1.0, 0.09]}, samples=samples)
    failing = {c.id for c in bad.conditions if c.required and not c.holds}
    assert failing == {"Lambda_des_positive", "D_positive", "discrete_L1", "discrete_L2", "discrete_L3", "discrete_L4"}
    assert bad.condition("Lambda_des_positive").margin == -1.0
    assert json.dumps(bad.to_json())  # NaN margins serialise as null


def test_damping_is_the_double_diagonalisation(robot, samples):
    """D Λ⁻¹ D = 4ζ² K and D = Λ Φ diag(2ζω) Φᵀ Λ with scipy's eigh(K, Λ)."""
    Lam = samples.Lambda[0][:5]
    K = np.array([900.0, 900, 900, 150, 150, 150])
    D = dd_damping(Lam, K, 0.7)
    for L, Di in zip(Lam, D):
        w, Phi = scipy.linalg.eigh(np.diag(K), L)
        oracle = L @ Phi @ np.diag(1.4 * np.sqrt(w)) @ Phi.T @ L
        assert np.allclose(Di, oracle, rtol=1e-9, atol=1e-9 * np.abs(oracle).max())
        assert np.allclose(Di @ np.linalg.solve(L, Di), 4 * 0.49 * np.diag(K), rtol=1e-8, atol=1e-8 * 900)


def test_transition_matrix_is_the_exact_zoh_of_the_held_force_loop(samples):
    rng = np.random.default_rng(3)
    T = 1e-3
    L = samples.Lambda[2][7]
    A_K = np.linalg.solve(L, np.diag(rng.uniform(100, 1500, 3)))
    A_D = np.linalg.solve(L, dd_damping(L, np.diag(A_K @ L), 0.7))
    m = 3
    # x' = v, v' = -u, u held: exp of [[0, I, 0], [0, 0, -I], [0, 0, 0]] T, then u = A_K x + A_D v.
    F = np.zeros((3 * m, 3 * m))
    F[:m, m:2 * m], F[m:2 * m, 2 * m:] = np.eye(m), -np.eye(m)
    E = scipy.linalg.expm(F * T)
    oracle = E[:2 * m, :2 * m] + E[:2 * m, 2 * m:] @ np.hstack([A_K, A_D])
    assert np.allclose(transition(A_K, A_D, T), oracle, rtol=0, atol=1e-13)
    scalar = transition(np.array([[400.0]]), np.array([[40.0]]), T)
    assert np.allclose(scalar, dsc.zoh_pd_matrix(1.0, 400.0, 40.0, T), rtol=0, atol=1e-15)


def test_gains_stable_in_continuous_time_fail_at_1khz(robot, samples):
    nominal = verify_wu(robot, "pdmt", samples=samples)
    s_max = nominal.condition("discrete_L1").details["bandwidth_scale_max"]
    assert 1.5 < s_max < 20
    fast = verify_wu(robot, "pdmt", scaled(nominal.gains, 1.05 * s_max), samples=samples)
    level = fast.condition("discrete_L1")
    assert not level.holds and level.details["spectral_radius"] > 1.0 and not fast.all_hold
    assert level.details["continuous_stable"] and level.details["continuous_max_real_part"] < 0
    assert fast.condition("K_positive").holds and fast.condition("D_positive").holds
    assert "discrete_L1" in fast.summary().splitlines()[-1]
    slow = verify_wu(robot, "pdmt", scaled(nominal.gains, 0.95 * s_max), samples=samples)
    assert slow.condition("discrete_L1").holds
    # the same gains at 0.2 ms are stable: the failure is the period's
    assert verify_wu(robot, "pdmt", scaled(nominal.gains, 1.05 * s_max), dt=2e-4, samples=samples).condition(
        "discrete_L1").holds


def test_osf_discrete_limit_is_vuong_lemma1_per_mode(robot, samples):
    """osf's loop Λ_des ẍ + D ẋ + K x = 0 decouples (D from ζ only) into modes with k_p = ω²,
    k_v = 2ζω; Vuong's closed form ζωT < 1 (ZOH, no delay, ζ ≤ 1) gives s_max = 1/(ζ ω_max T)."""
    result = verify_wu(robot, "osf", samples=samples)
    d = result.condition("discrete_L1").details
    assert d["bandwidth_scale_max"] == pytest.approx(1.0 / (0.7 * d["omega_max"] * 1e-3), rel=1e-3)


def test_skew_symmetry_and_lambda_dot_against_finite_differences(robot, samples):
    c = skew_symmetry(samples)
    assert c.holds and c.details["worst_ratio"] < 1e-8
    h = 1e-6
    for k in (0, 5, 150):
        q, dq = samples.q[k], samples.dq[k]
        fd = [(a - b) / (2 * h) for a, b in zip(natural_inertias(robot, q + h * dq), natural_inertias(robot, q - h * dq))]
        o = samples.offsets
        for i, block in enumerate(fd):
            exact = samples.dLambda[k][o[i]:o[i + 1], o[i]:o[i + 1]]
            assert np.linalg.norm(exact - block) <= 1e-6 * np.linalg.norm(block)
    wrong = dataclasses.replace(samples, mu_bar=samples.mu_bar * 1.01)
    assert not skew_symmetry(wrong).holds


def test_experiments_2_switch_and_overrides(robot, tmp_path):
    g = wu_gains(robot, "pdmt", {"experiment": 2, "D1": 3.0})
    assert g.K[0].tolist() == [200.0] * 3 + [50.0] * 3 and g.K[1].tolist() == [400.0] * 3 + [100.0] * 3
    assert g.K[2].tolist() == [1200.0, 1200.0, 100.0] and g.K[3].tolist() == [100.0, 100.0]
    assert g.D[3].tolist() == [20.0, 20.0] and g.D[0].tolist() == [3.0] * 6 and g.zeta[0] == 0.7
    for bad, field in (({"K9": 1.0}, "gains.K9"), ({"K1": [1, 2]}, "gains.K1"), ({"zeta2": "a"}, "gains.zeta2"),
                       ({"Lambda1_des": 1.0}, "gains.Lambda1_des"), ({"experiment": 3}, "gains.experiment"),
                       ({"kp": 1.0}, "gains.kp")):
        with pytest.raises(InputError, match=field.replace(".", r"\.")):
            wu_gains(robot, "pdmt", bad, where="x.toml")


def test_cli_exit_codes_and_contract_5_json(tmp_path):
    path = config_with(tmp_path, "[verify]\nsamples = 100\n")
    out = tmp_path / "v.json"
    run = cli("verify", "g1_upper", "--controller", "pdmt", "--config", path, "--json", out)
    assert run.returncode == 0, run.stdout + run.stderr
    data = json.loads(out.read_text())
    assert data["all_hold"] is True and data["controller"] == "pdmt"
    for c in data["conditions"]:
        assert {"id", "source", "latex", "holds", "margin", "details"} <= set(c) and "Wu" in c["source"]
    for constant in data["constants"].values():
        assert {"value", "how", "over"} <= set(constant)
    assert data["discrete"]["dt"] == 1e-3 and data["discrete"]["w_max"] == pytest.approx(1000.0, rel=1e-6)
    assert data["gains"]["K1"] == [900.0] * 3 + [150.0] * 3
    bad_k = cli("verify", "g1_upper", "--controller", "osf", "--config",
                config_with(tmp_path, "[verify]\nsamples = 100\n[gains]\nK3 = [1200, -1, 150]\n"))
    assert bad_k.returncode == 1 and "FAILS: K_positive" in bad_k.stdout
    bad_field = cli("verify", "g1_upper", "--controller", "pdmt", "--config",
                    config_with(tmp_path, "[gains]\nK5 = 1.0\n"))
    assert bad_field.returncode == 2 and "gains.K5" in bad_field.stderr
    assert len(bad_field.stderr.strip().splitlines()) == 1 and "Traceback" not in bad_field.stderr


def test_report_markdown_and_html_carry_the_numbers(robot, samples, tmp_path):
    from symosc.report import fmt, write_report

    result = verify_wu(robot, "pdmt", samples=samples)
    text = write_report(result, tmp_path / "r.md").read_text()
    for level in range(1, 5):
        assert fmt(result.condition(f"discrete_L{level}").details["bandwidth_scale_max"]) in text
    assert fmt(result.constants["sigma_min_J_path"].value) in text and "Wu, Ott, Dietrich" in text
    page = write_report(result, tmp_path / "r.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "discrete_L4" in page
    bad = verify_wu(robot, "osf", {"Lambda2_des": -1.0}, samples=samples)
    assert "not positive definite" in write_report(bad, tmp_path / "bad.md").read_text()


def test_cli_refuses_a_non_square_hierarchy_and_model_error_in_one_line():
    for args, text in ((("--controller", "pdmt"), "field tasks"),
                       (("--controller", "osf", "--config", CONFIG, "--mass-error", "0.2"), "--mass-error")):
        run = cli("verify", "g1_upper", *args)
        assert run.returncode == 2 and text in run.stderr and len(run.stderr.strip().splitlines()) == 1
