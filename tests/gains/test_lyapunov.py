"""Lyapunov conditions of the multi-rate OSC (Vuong eqs. (38)-(41)).

Acceptance: for gains satisfying the derived Q > 0 bound, no sampled state (10⁴ per robot)
has a Q whose symmetric part is indefinite; the paper's printed (41) is shown not to be
sufficient by a counterexample.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import symosc
from symosc.gains import lyapunov as lya
from symosc.gains.constants import robot_constants
from symosc.gains.lyapunov_check import random_sufficiency_check, sampled_q
from symosc.gains.sampling import model_robot, sample_states


def test_sympy_derivation():
    d = lya.derive()
    s = d["symbols"]
    assert d["Vdot_residual"] == 0  # V̇ = -XᵀQX along (35) with Ȧ = 2c, any K_I
    assert d["schur_minus_rank_one"] == sp.zeros(2, 2)  # Schur complement = M₁ - β11ᵀ
    assert sp.simplify(d["beta"] - s["k"] * s["j"] ** 2 * s["lam"] / (4 * s["a"] ** 2)) == 0
    kv, k, al, a = s["kv"], s["k"], s["alpha"], s["a"]
    assert [sp.simplify(m) for m in d["P_minors"]] == [kv / 2, (kv - 1) / 4, a * (kv - 1) / 8, a * al * k * (kv - 1) / 16]
    g, lam = s["gamma"], s["lam"]
    assert sp.simplify(d["Q2_general_det"] - lam * (4 * al * g - lam * (g - al) ** 2) / 4) == 0
    values = {s["kp"]: 7.0, kv: 5.0, al: 0.3, lam: 0.8}
    m1 = min(float(e.subs(values)) for e in d["M1_eigenvalues"])
    n = min(float(e.subs(values)) for e in d["N_eigenvalues"])
    assert m1 == pytest.approx(lya.lambda1(7.0, 5.0))
    assert n == pytest.approx(lya.d_term(0.3, 0.8) / 2)


def spd(rng, n):
    u = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return (u * rng.uniform(0.1, 3.0, n)) @ u.T


def test_matrix_vdot_and_schur_identities():
    """Matrix versions (n = 4, m = 3) of the sympy scalar results."""
    rng = np.random.default_rng(0)
    n, m, kp, kv, k, al, ki = 4, 3, 7.0, 5.0, 2.0, 0.4, 1.3
    A, Ah, J = spd(rng, n), spd(rng, n), rng.standard_normal((m, n))
    C = rng.standard_normal((n, n))
    Adot = C + C.T  # skew-symmetry of Ȧ - 2C in the form Ȧ = C + Cᵀ
    Ai, I, Im = np.linalg.inv(A), np.eye(n), np.eye(m)
    H = J @ Ai @ Ah
    Om = np.block([[0 * Im, Im, np.zeros((m, n)), np.zeros((m, n))],
                   [-kp * Im, -kv * Im, -k * H, -ki * H],
                   [np.zeros((n, m)), np.zeros((n, m)), -k * Ai @ Ah - Ai @ C - al * I - k * Ai, -ki * Ai @ Ah - al * Ai @ C],
                   [np.zeros((n, m)), np.zeros((n, m)), I, 0 * I]])  # Vuong eq. (35)
    Z = np.zeros((2 * m, 2 * n))
    P = 0.5 * np.block([[np.block([[kv * Im, Im], [Im, Im]]), Z], [Z.T, np.block([[A, al * A], [al * A, al * k * I + al**2 * A]])]])
    Pdot = 0.5 * np.block([[np.zeros((2 * m, 2 * m)), Z], [Z.T, np.block([[Adot, al * Adot], [al * Adot, al**2 * Adot]])]])
    Q = lya.q_matrix(A, Ah, J, kp, kv, k, ki, al)
    lhs = P @ Om + Om.T @ P + Pdot
    assert np.allclose(0.5 * (lhs + lhs.T), -0.5 * (Q + Q.T), atol=1e-10)
    Qs = 0.5 * (lya.q_matrix(A, Ah, J, kp, kv, k, al * k, al) + lya.q_matrix(A, Ah, J, kp, kv, k, al * k, al).T)
    Q1, Cq, Q2 = Qs[: 2 * m, : 2 * m], Qs[: 2 * m, 2 * m:], Qs[2 * m:, 2 * m:]
    S = J @ Ai @ Ah @ Ai @ J.T
    expected = np.kron([[kp, kp / 2], [kp / 2, kv - 1]], Im) - k / 4 * np.kron(np.ones((2, 2)), S)
    assert np.allclose(Q1 - Cq @ np.linalg.solve(Q2, Cq.T), expected, atol=1e-10)


def test_paper_41_is_not_sufficient_counterexample_arm1():
    """Vuong eq. (41) holds, yet Q_s is indefinite (k small: (α+1)k² < (1+α²)k)."""
    robot = symosc.load_robot("arm1")
    s = sample_states(robot, 10_000)
    c = robot_constants(robot, s)
    kp, kv, k, alpha = 1e-3, 2.0, 1e-2, 0.5
    paper = lya.block_condition(kp, kv, k, alpha, c["lambda_min_Ahat"].value, c["k_H"].value, paper=True)
    assert paper.holds
    assert not lya.schur_condition(kp, kv, k, c["sigma"].value, alpha).holds
    assert not lya.block_condition(kp, kv, k, alpha, c["lambda_min_Ahat"].value, c["k_H"].value, paper=False).holds
    at_zero = lya.q_matrix(np.array([[0.258493]]), np.array([[0.258493]]), np.array([[0.5]]), kp, kv, k, alpha * k, alpha)
    assert lya.q_sym_min_eigenvalue(at_zero) < 0  # q = 0, J = l: indefinite
    assert sampled_q(s, kp, kv, k, alpha)["indefinite"] > 1000


def test_exact_condition_needs_its_premises_k_positive_alpha_nonzero():
    """k = -1, k_p = 0.1, k_v = 2 satisfy both inequalities, yet Q_s is indefinite; α = 0
    leaves Q_s singular: the exact condition must fail in both cases."""
    A = np.array([[0.5]])
    J = np.array([[0.7]])
    sigma = float(J[0, 0] ** 2 / A[0, 0])
    kp, kv = 0.1, 2.0
    beta = -1.0 * sigma / 4.0
    assert kp > beta and (kv - 1.0) * (kp - beta) > kp * kp / 4.0  # the two inequalities hold
    assert lya.q_sym_min_eigenvalue(lya.q_matrix(A, A, J, kp, kv, -1.0, -0.5, 0.5)) < 0
    assert not lya.schur_condition(kp, kv, -1.0, sigma, 0.5).holds
    assert lya.q_sym_min_eigenvalue(lya.q_matrix(A, A, J, kp, kv, 0.01, 0.0, 0.0)) <= 1e-15
    assert not lya.schur_condition(kp, kv, 0.01, sigma, 0.0).holds
    assert lya.schur_condition(kp, kv, 0.01, sigma, 0.5).holds


def test_counterexample_fraction_depends_on_mass_length_and_range():
    """The share of states where (41) holds but Q_s is indefinite (k_p = 0.001, k_v = 2,
    k = 0.01, α = 0.5) is a property of the arm: the crossing angle q* of a point mass m on
    a link l gives the exact fraction q*/(half range). m = l = 1 on [-π/2, π/2]: 0.5642;
    symosc's arm1 (A = 0.258493 kg·m², l = 0.5 m, |q| ≤ 1.5 rad): 0.5816 (5781 of its
    10⁴ seed-0 samples)."""
    from scipy.optimize import brentq

    kp, kv, k, alpha = 1e-3, 2.0, 1e-2, 0.5

    def crossing(A, l, hi):
        def lowest(q):
            Q = lya.q_matrix(np.array([[A]]), np.array([[A]]), np.array([[l * np.cos(q)]]), kp, kv, k, alpha * k, alpha)
            return float(np.min(lya.q_sym_min_eigenvalue(Q)))
        return brentq(lowest, 0.01, hi - 1e-9)

    assert abs(crossing(1.0, 1.0, np.pi / 2) / (np.pi / 2) - 0.5642) < 5e-5
    assert abs(crossing(0.258493, 0.5, 1.5) / 1.5 - 0.5816) < 5e-5


def test_random_instances_paper_fails_corrected_and_exact_hold():
    paper = random_sufficiency_check("paper", 2000, seed=0)
    assert paper.tried > 1500 and paper.violations > 0  # (41) as printed is not sufficient
    assert paper.worst["k"] < 1.0
    assert random_sufficiency_check("paper", 1000, seed=1, k_range=(1.0, 100.0)).violations == 0
    for rule in ("corrected", "exact"):
        check = random_sufficiency_check(rule, 2000, seed=0)
        assert check.tried > 1500 and check.violations == 0, check.worst
    outside = random_sufficiency_check("exact", 300, seed=2, inside=-1e-3)
    assert outside.violations == outside.tried  # the exact form is also necessary


def exact_gains(sigma, k=1e-2, kv=40.0):
    """k_p in the middle of the exact-form interval for given k_v, k."""
    lo, hi = lya.schur_condition(1.0, kv, k, sigma, 0.5).details["kp_interval_for_kv"]
    return np.sqrt(lo * hi), lo, hi


@pytest.mark.parametrize("name, mass_error", [("arm1", None), ("arm1", 0.2), ("pa10", None), ("pa10", 0.2)])
def test_derived_bound_implies_positive_q_on_10k_states(name, mass_error):
    robot = symosc.load_robot(name)
    model, label = model_robot(robot, mass_error=mass_error, seed=0)
    model = None if mass_error is None else model
    s = sample_states(robot, 10_000, seed=11, model=model, model_label=label)
    c = robot_constants(robot, s, model)
    sigma = c["sigma"].value
    kp, lo, hi = exact_gains(sigma)
    for gains in ((kp, 40.0, 1e-2, 0.5), (lo * (1 + 1e-3), 40.0, 1e-2, 0.9), (hi * (1 - 1e-3), 40.0, 1e-2, 2.0)):
        assert lya.schur_condition(*gains[:3], sigma, gains[3]).holds
        check = sampled_q(s, *gains)
        assert check["indefinite"] == 0, (gains, check["min"], check["argq"])
    # corrected block-norm form (needs a tiny k with these constants)
    lam, k_h = c["lambda_min_Ahat"].value, c["k_H"].value
    k = 0.5 * lya.block_condition(10.0, 10.0, 1.0, 0.5, lam, k_h, paper=False).details["max_k_for_kp_kv"]
    assert lya.block_condition(10.0, 10.0, k, 0.5, lam, k_h, paper=False).holds
    assert sampled_q(s, 10.0, 10.0, k, 0.5)["indefinite"] == 0
    # just outside the exact interval the worst state (σ attained) is indefinite
    worst = np.array(c["sigma"].argq)
    from symosc.gains.sampling import Samples, pinocchio_evaluator

    A, J = pinocchio_evaluator(robot)(worst)
    Ah = A if model is None else pinocchio_evaluator(model)(worst)[0]
    one = Samples(worst[None], A[None], Ah[None], J[None], s.box, label)
    assert sampled_q(one, lo * (1 - 1e-3), 40.0, 1e-2, 0.5)["indefinite"] == 1


def test_alpha_zero_fails_the_block_conditions_instead_of_crashing(tmp_path):
    """α = 0 gives D = 0: the right side of (41) is infinite, the condition fails (no ZeroDivisionError)."""
    for paper in (False, True):
        verdict = lya.block_condition(400.0, 40.0, 100.0, 0.0, 1.0, 1.0, paper)
        assert not verdict.holds and verdict.margin == -np.inf
        assert verdict.details["D"] == 0.0 and verdict.details["max_k_for_kp_kv"] is None
        assert not lya.block_holds(400.0, 40.0, 100.0, 0.0, 1.0, 1.0, paper)
    from symosc.gains.verify import run_verify

    path = tmp_path / "alpha0.toml"
    path.write_text("[mrosc]\nalpha = 0.0\n[verify]\nsamples = 200\n")
    with np.errstate(divide="raise", invalid="raise"):  # no nan from P's scaled eigenvalue either
        result = run_verify("arm1", "mrosc", config=path)
    assert not result.all_hold
    assert not result.condition("gains_positive").holds and not result.condition("lyapunov_Q_corrected").holds
    P = result.condition("lyapunov_P")
    assert not P.holds and P.details["sampled_min_scaled_eigenvalue_P"] <= 0.0
