"""Discrete-time gain limits (Vuong Lemma 1, eqs. (16)-(21), (24)) against independent checks."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

import symosc
from symosc.gains import discrete as dsc
from symosc.gains.sampling import model_robot, sample_states

LAMBDAS = np.geomspace(0.05, 20.0, 23)


def zoh_by_expm(lam, kp, kv, T):
    """Independent ZOH discretisation: expm of the augmented double integrator q̈ = λu."""
    F = np.zeros((3, 3))
    F[0, 1], F[1, 2] = 1.0, lam
    E = scipy.linalg.expm(F * T)
    Ad, Bd = E[:2, :2], E[:2, 2:]
    return Ad - Bd @ np.array([[kp, kv]])


def grows(Phi, steps=20000):
    """Simulate x[k+1] = Φ x[k] (renormalised): True if ‖x‖ grew over the second half."""
    x = np.array([1.0, 0.3] + [0.0] * (Phi.shape[0] - 2))
    log_norm, half = 0.0, 0.0
    for k in range(steps):
        x = Phi @ x
        n = float(np.linalg.norm(x))
        log_norm += np.log(n)
        x /= n
        if k == steps // 2:
            half = log_norm
    return log_norm > half


def test_zoh_matrix_is_the_exact_discretisation():
    for lam in (0.3, 1.0, 2.5):
        for kp, kv, T in ((400.0, 40.0, 1e-3), (4e4, 400.0, 5e-3)):
            assert np.allclose(dsc.zoh_pd_matrix(lam, kp, kv, T), zoh_by_expm(lam, kp, kv, T), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("delay", [False, True])
def test_closed_form_equals_bisection_of_eigenvalues(delay):
    T = 1e-3
    for lam in LAMBDAS:
        assert dsc.w_max_bisect([lam], T, delay) == pytest.approx(dsc.w_max_closed_form(lam, T, delay), rel=1e-8)


def test_jury_closed_form_is_min_of_one_over_lambda_and_four():
    """w_max T λ = 1 only for λ ≥ 1/4; below, the complex pair reaches |z| = 1 at wT = 4."""
    for lam in LAMBDAS:
        assert dsc.w_max_closed_form(lam, 1.0) == pytest.approx(min(1.0 / lam, 4.0))
    assert dsc.w_max_bisect([0.1], 1.0) == pytest.approx(4.0, rel=1e-8)


def test_delay_polynomial_from_sympy_jury():
    lam, x, z = sp.symbols("lambda x z", positive=True)
    M = sp.Matrix([[1, 1, lam / 2], [0, 1, lam], [-x**2, -2 * x, 0]])  # T = 1, kp = x², kv = 2x
    a3, a2, a1, a0 = sp.Poly((z * sp.eye(3) - M).det(), z).all_coeffs()
    jury = sp.factor(1 - a0**2 - (a1 - a0 * a2))  # cubic Jury condition 1 - a0² > |a1 - a0 a2|
    assert sp.simplify(jury + lam * x * (lam * x**3 - 8 * lam * x**2 + (16 * lam + 6) * x - 8) / 4) == 0
    assert dsc.w_max_closed_form(1.0, 1.0, delay=True) == pytest.approx(0.426159, abs=1e-6)


@pytest.mark.parametrize("delay", [False, True])
def test_recurrence_decays_below_and_grows_above_the_limit(delay):
    T = 1e-3
    for lam in (0.2, 1.0, 1.2, 3.0):
        w = dsc.w_max_closed_form(lam, T, delay)
        build = dsc.delayed_pd_matrix if delay else dsc.zoh_pd_matrix
        assert not grows(build(lam, (0.98 * w) ** 2, 2 * 0.98 * w, T))
        assert grows(build(lam, (1.02 * w) ** 2, 2 * 1.02 * w, T))


def test_limit_is_non_increasing_in_lambda():
    for delay in (False, True):
        values = [dsc.w_max_closed_form(lam, 1.0, delay) for lam in LAMBDAS]
        assert all(b <= a + 1e-12 for a, b in zip(values, values[1:]))


def test_general_pd_closed_form_matches_eigenvalues():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        lam, T = rng.uniform(0.1, 3.0), 1e-3
        kv, kp = rng.uniform(1, 3000), rng.uniform(1, 3e6)
        assert dsc.pd_stable_closed_form(lam, kp, kv, T) == (dsc.spectral_radius(dsc.zoh_pd_matrix(lam, kp, kv, T)) < 1)


def test_pi_inner_loop_closed_form():
    for lam in (0.5, 1.0, 2.0):
        for alpha, T in ((0.5, 1e-3), (20.0, 1e-3)):
            assert dsc.pi_k_max([lam], alpha, T) == pytest.approx(4.0 / (lam * T * (2.0 - alpha * T)), rel=1e-8)


def test_period_for_the_papers_w_200():
    """Vuong eq. (24): w < 200 is the exact-model limit at T = 5 ms (2.13 ms with a one-step delay)."""
    assert dsc.period_for_limit(200.0) == pytest.approx(0.005)
    assert dsc.period_for_limit(200.0, delay=True) == pytest.approx(0.0021308, rel=1e-4)
    assert dsc.w_max_bisect([1.0], 0.005) == pytest.approx(200.0, rel=1e-8)


def square_subproblem(samples, drop=2):
    """PA10 with joint S3 locked: the 6×6 sub-blocks of A, Â and J."""
    keep = [i for i in range(samples.A.shape[-1]) if i != drop]
    A = samples.A[:, keep][:, :, keep]
    Ah = samples.Ahat[:, keep][:, :, keep]
    return A, Ah, samples.J[:, :, keep]


@pytest.fixture(scope="module")
def pa10_perturbed():
    robot = symosc.load_robot("pa10")
    model, label = model_robot(robot, mass_error=0.2, seed=1)
    return sample_states(robot, 400, seed=5, model=model, model_label=label)


def test_lemma1_joint_and_task_limits_coincide_for_square_jacobian(pa10_perturbed):
    A, Ah, J = square_subproblem(pa10_perturbed)
    ok = np.linalg.cond(J) < 1e3
    assert ok.sum() > 200
    eig_q, eig_x = dsc.omega_eigenvalues(A[ok], Ah[ok], J[ok])
    assert np.max(np.abs(eig_q - eig_x)) < 1e-9
    T, w = 1e-3, 700.0
    for i in np.flatnonzero(ok)[:20]:  # full (not modal) closed loops, Vuong eqs. (18)-(19)
        Om_q = np.linalg.solve(A[i], Ah[i])
        Lam = np.linalg.inv(J[i] @ np.linalg.solve(A[i], J[i].T))
        Lam_hat = np.linalg.inv(J[i] @ np.linalg.solve(Ah[i], J[i].T))
        Om_x = np.linalg.solve(Lam, Lam_hat)
        assert np.allclose(Om_x, J[i] @ Om_q @ np.linalg.inv(J[i]), rtol=1e-6, atol=1e-6)  # eq. (20)
        radii = []
        for Om in (Om_q, Om_x):
            I = np.eye(6)
            Phi = np.block([[I - Om * w * w * T * T / 2, T * I - Om * 2 * w * T * T / 2], [-Om * w * w * T, I - Om * 2 * w * T]])
            radii.append(dsc.spectral_radius(Phi))
        assert radii[0] == pytest.approx(radii[1], rel=1e-9)
        assert dsc.w_max_bisect(eig_q[list(np.flatnonzero(ok)).index(i)], T) == pytest.approx(
            dsc.w_max_bisect(eig_x[list(np.flatnonzero(ok)).index(i)], T), rel=1e-8)


def test_redundant_pa10_task_eigenvalues_interlace(pa10_perturbed):
    s = pa10_perturbed
    eig_q, eig_x = dsc.omega_eigenvalues(s.A, s.Ahat, s.J)
    assert np.all(eig_x >= eig_q[:, :1] - 1e-10) and np.all(eig_x <= eig_q[:, -1:] + 1e-10)
    # so the task-space limit is never below the joint-space one, state by state
    T = 1e-3
    for i in range(0, 400, 40):
        assert dsc.w_max_closed_form(eig_x[i, -1], T) >= dsc.w_max_closed_form(eig_q[i, -1], T) - 1e-9


def test_uniform_model_error_and_delay_move_the_limit():
    robot = symosc.load_robot("arm1")
    for factor in (0.8, 1.2):
        model, label = model_robot(robot, factors={"*": factor})
        s = sample_states(robot, 100, model=model, model_label=label)
        eig_q, eig_x = dsc.omega_eigenvalues(s.A, s.Ahat, s.J)
        limits = dsc.discrete_limits(label, 0.005, eig_q, eig_x)
        assert limits.w_max_joint == pytest.approx(200.0 / factor, rel=1e-8)
        assert limits.w_max_task == pytest.approx(200.0 / factor, rel=1e-8)
        assert limits.w_max_joint_delay == pytest.approx(dsc.w_max_closed_form(factor, 0.005, True), rel=1e-8)
