"""Double-diagonalisation damping (Wu Table I, ζ = 0.7) against scipy, the closed loop's
modal damping ratios, its generated C, and the fixed-sweep Jacobi's convergence."""

from __future__ import annotations

import functools
import hashlib
import re

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from symosc.codegen.build import compile_library, library_name
from symosc.damping import (DAMPING_SWEEPS, SWEEPS, cholesky, double_diagonalization_damping, jacobi_eigen,
                            round_robin, whitened_stiffness)


@functools.lru_cache(maxsize=None)
def damping_function(m: int, sweeps: int | None = None, steps: int | None = None) -> ca.Function:
    """(Lambda m×m, K m×m, zeta) → D as an SX function (default sweeps, steps: DAMPING_SWEEPS)."""
    Lambda, K, zeta = ca.SX.sym("Lambda", m, m), ca.SX.sym("K", m, m), ca.SX.sym("zeta")
    return ca.Function("damping", [Lambda, K, zeta], [double_diagonalization_damping(Lambda, K, zeta, sweeps, steps)],
                       ["Lambda", "K", "zeta"], ["D"])


@functools.lru_cache(maxsize=None)
def jacobi_function(m: int, sweeps: int) -> ca.Function:
    """(Lambda, K) → (off-diagonal residual / ‖A‖_F, A, w, V, E) of A = L⁻¹ K L⁻ᵀ."""
    Lambda, K = ca.SX.sym("Lambda", m, m), ca.SX.sym("K", m, m)
    L, inv = cholesky(Lambda)
    A = whitened_stiffness(L, inv, K)
    eigen = jacobi_eigen(A, sweeps)
    return ca.Function("jacobi", [Lambda, K], [eigen.off / ca.norm_fro(A), A, eigen.w, eigen.V, eigen.E])


def random_spd(rng, m: int, condition: float) -> np.ndarray:
    """Q diag(s) Qᵀ with log-uniform s in [1, condition] and a random orthogonal Q."""
    Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
    return Q @ np.diag(np.exp(rng.uniform(0.0, np.log(condition), m))) @ Q.T


def task_inertia(rng, m: int) -> np.ndarray:
    """A random SPD Λ (condition up to 1e3) in the range of a hand's task inertia."""
    return random_spd(rng, m, 1e3) * rng.uniform(0.05, 5.0)


def stiffness_cases(rng, m: int, Lambda: np.ndarray) -> dict[str, np.ndarray]:
    """K: random SPD, diagonal (Table I magnitudes), multiple of Λ (all ω equal), and a
    repeated / a nearly repeated generalised eigenvalue (K = L Q diag(ω²) Qᵀ Lᵀ)."""
    L = np.linalg.cholesky(Lambda)
    Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
    omega2 = rng.uniform(50.0, 2000.0, m)
    repeated, near = omega2.copy(), omega2.copy()
    repeated[1] = repeated[0]
    near[1] = near[0] * (1 + 1e-9)
    return {"spd": random_spd(rng, m, 1e2) * 1000.0,
            "diagonal": np.diag(rng.uniform(100.0, 1200.0, m)),
            "multiple": 900.0 * Lambda,
            "repeated": L @ Q @ np.diag(repeated) @ Q.T @ L.T,
            "near_repeated": L @ Q @ np.diag(near) @ Q.T @ L.T}


def scipy_damping(Lambda, K, zeta):
    """Λ Φ diag(2 ζ ω) Φᵀ Λ from scipy's K φ = ω² Λ φ with Φᵀ Λ Φ = I (Φ⁻¹ = Φᵀ Λ)."""
    w, Phi = scipy.linalg.eigh(K, Lambda)
    return Lambda @ Phi @ np.diag(2 * zeta * np.sqrt(np.maximum(w, 0.0))) @ Phi.T @ Lambda


def seeded_cases(m: int, draws: int = 4):
    rng = np.random.default_rng(1200 + m)
    for _ in range(draws):
        Lambda = task_inertia(rng, m)
        for name, K in stiffness_cases(rng, m, Lambda).items():
            yield name, Lambda, 0.5 * (K + K.T)


@pytest.mark.parametrize("m", [2, 3, 6])
def test_damping_matches_scipy_generalised_eigenvectors(m):
    f = damping_function(m)
    for name, Lambda, K in seeded_cases(m):
        reference = scipy_damping(Lambda, K, 0.7)
        error = np.linalg.norm(np.array(f(Lambda, K, 0.7)) - reference) / np.linalg.norm(reference)
        assert error < 1e-10, (name, error)


def clustered_cases(m: int, draws: int = 6):
    """Λ of condition 1e4 exactly with K whose generalised eigenvalues ω² form a cluster
    (all within 1e-9 relative of one value, or two pairs 1e-12 apart) besides spread ones."""
    rng = np.random.default_rng(4400 + m)
    for n in range(draws):
        Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
        Lambda = Q @ np.diag(np.geomspace(1.0, 1e4, m)) @ Q.T * 1e-2
        L = np.linalg.cholesky(Lambda)
        omega2 = rng.uniform(50.0, 2000.0, m)
        if n % 2:
            omega2[:] = omega2[0] * (1 + 1e-9 * rng.standard_normal(m))
        else:
            omega2[1], omega2[m - 1] = omega2[0] * (1 + 1e-12), omega2[2 % m] * (1 - 1e-12)
        Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
        K = L @ Q @ np.diag(omega2) @ Q.T @ L.T
        yield Lambda, 0.5 * (K + K.T)


def worst_damping_error(f: ca.Function, m: int, count: int = 1000) -> float:
    """Worst ‖D − D_scipy‖_F / ‖D_scipy‖_F of ``f`` over the seeded :func:`convergence_inputs`."""
    Lambdas, Ks = convergence_inputs(m, count)
    D = np.array(f.map(count)(Lambdas, Ks, 0.7))
    worst = 0.0
    for n in range(count):
        cols = slice(n * m, (n + 1) * m)
        reference = scipy_damping(Lambdas[:, cols], 0.5 * (Ks[:, cols] + Ks[:, cols].T), 0.7)
        worst = max(worst, np.linalg.norm(D[:, cols] - reference) / np.linalg.norm(reference))
    return worst


@pytest.mark.parametrize("m", [2, 3, 4, 5, 6])
def test_corrected_damping_within_its_sweeps(m):
    """With DAMPING_SWEEPS[m] (sweeps, correction steps), D equals scipy's to 1e-10
    relative over 1000 seeded inputs (Λ condition to 1e4) and on clustered generalised
    eigenvalues at condition 1e4; each part of the pair is needed (one sweep fewer, or no
    correction, misses 1e-10)."""
    sweeps, steps = DAMPING_SWEEPS[m]
    f = damping_function(m)
    assert worst_damping_error(f, m) < 1e-10
    for Lambda, K in clustered_cases(m):
        reference = scipy_damping(Lambda, K, 0.7)
        assert np.linalg.norm(np.array(f(Lambda, K, 0.7)) - reference) < 1e-10 * np.linalg.norm(reference)
    if m > 2:
        assert worst_damping_error(damping_function(m, sweeps - 1, steps), m) > 1e-10
        assert worst_damping_error(damping_function(m, sweeps, 0), m) > 1e-10


@pytest.mark.parametrize("m", range(1, 9))
def test_round_robin_rounds_are_disjoint_and_cover_every_pair_once(m):
    rounds = round_robin(m)
    assert len(rounds) == (m if m % 2 else m - 1) or m == 1
    for pairs in rounds:
        indices = [i for pair in pairs for i in pair]
        assert len(indices) == len(set(indices)) and len(pairs) == m // 2
    assert sorted(pair for pairs in rounds for pair in pairs) == [(p, q) for p in range(m) for q in range(p + 1, m)]


@pytest.mark.parametrize("sweeps, steps", [(5, 3), (6, 3), (6, 1)])
def test_extra_steps_stay_bounded_without_stiffness(sweeps, steps):
    """Two zero stiffness directions with more sweeps and Newton steps than the default:
    where ω_i + ω_j = 0 no step converges, and without the clamp of root_in_basis the later
    steps grow without bound (measured: D of norm 1e76 at (5, 3)). With it, D keeps at most
    1e-5 of its norm there (measured 3.6e-7 at (5, 3), 1.1e-6 at (6, 1) and (6, 3), where
    the converged sweeps leave √(rounding) eigenvalues, ~√(ε cond Λ); the default (5, 1)
    keeps the 1e-6 of test_two_zero_stiffness_directions)."""
    m = 6
    rng = np.random.default_rng(11)
    Lambda_s, k_s = ca.SX.sym("Lambda", m, m), ca.SX.sym("k", m)
    f = ca.Function("d", [Lambda_s, k_s], [double_diagonalization_damping(Lambda_s, k_s, 0.7, sweeps, steps)])
    for _ in range(20):
        Lambda = random_spd(rng, m, 1e4)
        k = rng.uniform(100.0, 1200.0, m)
        k[[1, 4]] = 0.0
        D = np.array(f(Lambda, k))
        assert np.linalg.norm(D[:, [1, 4]]) < 1e-5 * np.linalg.norm(D)
        assert np.linalg.norm(D @ np.linalg.solve(Lambda, D) - 4 * 0.49 * np.diag(k)) < 1e-9 * 1200


def test_two_zero_stiffness_directions():
    """Two zero entries of K: ω_i = ω_j = 0 in the correction's denominator; D stays finite,
    D e_i = 0 there up to the square root of the eigen-solve's rounding (~√(ε cond Λ), measured
    1.8e-7 relative at cond 1e4, as before the correction) and D Λ⁻¹ D = 4 ζ² K."""
    m = 6
    rng = np.random.default_rng(11)
    Lambda_s, k_s = ca.SX.sym("Lambda", m, m), ca.SX.sym("k", m)
    f = ca.Function("d", [Lambda_s, k_s], [double_diagonalization_damping(Lambda_s, k_s, 0.7)])
    for _ in range(20):
        Lambda = random_spd(rng, m, 1e4)
        k = rng.uniform(100.0, 1200.0, m)
        k[[1, 4]] = 0.0
        D = np.array(f(Lambda, k))
        assert np.all(np.isfinite(D))
        assert np.linalg.norm(D[:, [1, 4]]) < 1e-6 * np.linalg.norm(D)
        assert np.linalg.norm(D @ np.linalg.solve(Lambda, D) - 4 * 0.49 * np.diag(k)) < 1e-9 * 1200


@pytest.mark.parametrize("m", [2, 3, 6])
@pytest.mark.parametrize("zeta", [0.7, 0.2])
def test_closed_loop_modal_damping_ratio(m, zeta):
    """Eigenvalues λ of [[0, I], [−Λ⁻¹K, −Λ⁻¹D]]: −Re λ / |λ| = ζ for every mode."""
    f = damping_function(m)
    for name, Lambda, K in seeded_cases(m):
        D = np.array(f(Lambda, K, zeta))
        A = np.block([[np.zeros((m, m)), np.eye(m)],
                      [-np.linalg.solve(Lambda, K), -np.linalg.solve(Lambda, D)]])
        poles = np.linalg.eigvals(A)
        ratio = -poles.real / np.abs(poles)
        assert np.max(np.abs(ratio - zeta)) < 1e-9, (name, ratio)
        omega = np.sort(np.abs(poles))[::2]  # each mode's |λ| = ω_i, as a conjugate pair
        np.testing.assert_allclose(omega, np.sqrt(np.sort(scipy.linalg.eigh(K, Lambda, eigvals_only=True))),
                                   rtol=1e-9)


@pytest.mark.parametrize("m", [3, 6])
def test_damping_is_the_spd_root_of_the_riccati_identity(m):
    """D is symmetric positive definite and D Λ⁻¹ D = 4 ζ² K (D = 2ζ Λ # K, the geometric mean)."""
    f = damping_function(m)
    for name, Lambda, K in seeded_cases(m, draws=2):
        D = np.array(f(Lambda, K, 0.7))
        assert np.array_equal(D, D.T)
        assert np.min(np.linalg.eigvalsh(D)) > 0
        residual = D @ np.linalg.solve(Lambda, D) - 4 * 0.49 * K
        assert np.linalg.norm(residual) / np.linalg.norm(K) < 1e-10, name


def test_diagonal_stiffness_as_vector_and_singular_stiffness():
    """K given as its diagonal vector builds the same D; a zero stiffness direction gives
    a zero mode (ω = 0), D finite, D e₃ = 0 and D Λ⁻¹ D = 4 ζ² K still (scipy's
    √ of its rounding-size eigenvalue, ~1e-13, would put 4e-7 into D there)."""
    m = 3
    rng = np.random.default_rng(7)
    Lambda_s, k_s = ca.SX.sym("Lambda", m, m), ca.SX.sym("k", m)
    vector = ca.Function("d", [Lambda_s, k_s], [double_diagonalization_damping(Lambda_s, k_s, 0.7)])
    Lambda = task_inertia(rng, m)
    k = np.array([1200.0, 1200.0, 150.0])
    np.testing.assert_array_equal(np.array(vector(Lambda, k)), np.array(damping_function(m)(Lambda, np.diag(k), 0.7)))
    k[2] = 0.0
    D = np.array(vector(Lambda, k))
    assert np.all(np.isfinite(D))
    assert np.linalg.norm(D[:, 2]) < 1e-12 * np.linalg.norm(D)  # D e₃ = 0: no damping without stiffness
    assert np.linalg.norm(D @ np.linalg.solve(Lambda, D) - 4 * 0.49 * np.diag(k)) < 1e-10 * 1200


def test_generated_c_matches_sx(tmp_path):
    """The 6×6 damping as CasADi-generated C, built by symosc's compiler helper, equals
    the SX evaluation, and calls no numeric library (only sqrt, fabs, fmax of libm)."""
    f = damping_function(6)
    generator = ca.CodeGenerator("damping.c")
    generator.add(f)
    generator.generate(f"{tmp_path}/")
    c_file = tmp_path / "damping.c"
    source = c_file.read_text()
    library = compile_library(c_file, tmp_path / library_name("damping"), hashlib.sha256(source.encode()).hexdigest())
    external = ca.external("damping", str(library))
    called = set(re.findall(r"\b([a-z_][a-z0-9_]*)\s*\(", source))
    libm = called & {"sqrt", "fabs", "fmax", "fmin", "exp", "log", "pow", "sin", "cos", "atan2"}
    assert libm <= {"sqrt", "fabs", "fmax"}, libm
    assert not re.search(r"lapack|dgesv|dsyev|blas", source, re.I)
    for name, Lambda, K in seeded_cases(6):
        expected = np.array(f(Lambda, K, 0.7))
        error = np.linalg.norm(np.array(external(Lambda, K, 0.7)) - expected) / np.linalg.norm(expected)
        assert error < 1e-14, (name, error)


def convergence_inputs(m: int, count: int):
    """``count`` seeded (Λ, K) stacked side by side: Λ of condition 1 to 1e4, K random SPD
    or diagonal (as in the measurement behind :data:`SWEEPS`)."""
    rng = np.random.default_rng(9000 + m)
    Lambdas, Ks = [], []
    for n in range(count):
        Lambdas.append(random_spd(rng, m, 10 ** rng.uniform(0, 4)))
        Ks.append(random_spd(rng, m, 10 ** rng.uniform(0, 2)) * 1000 if n % 2 else np.diag(rng.uniform(100, 1200, m)))
    return np.hstack(Lambdas), np.hstack(Ks)


@pytest.mark.parametrize("m", [2, 3, 4, 5, 6])
def test_jacobi_converges_within_the_fixed_sweeps(m):
    """Over 1000 seeded inputs: off(Vᵀ A V)/‖A‖_F < 1e-14 after SWEEPS[m] sweeps, V is
    orthogonal, V diag(w) Vᵀ = A and Vᵀ A V = diag(w) + E (E: zero diagonal, its
    Frobenius norm the residual); and one sweep fewer is not enough on these inputs
    (m = 3, 4, 6; at m = 5 five sweeps leave at most 1.2e-13 over the 20 000 inputs of
    ``benchmarks/damping_sweeps.py`` but none above 1e-14 among these 1000)."""
    count = 1000
    Lambdas, Ks = convergence_inputs(m, count)
    off, A, w, V, E = jacobi_function(m, SWEEPS[m]).map(count)(Lambdas, Ks)
    off, A, w, V, E = np.array(off).ravel(), np.array(A), np.array(w), np.array(V), np.array(E)
    assert off.max() < 1e-14, off.max()
    for n in range(0, count, 50):
        An, Vn = A[:, n * m:(n + 1) * m], V[:, n * m:(n + 1) * m]
        np.testing.assert_allclose(Vn.T @ Vn, np.eye(m), rtol=0, atol=1e-14)
        assert np.linalg.norm(Vn @ np.diag(w[:, n]) @ Vn.T - An) < 1e-13 * np.linalg.norm(An)
        np.testing.assert_allclose(np.sort(w[:, n]), np.linalg.eigvalsh(An), rtol=1e-12)
        En = E[:, n * m:(n + 1) * m]
        assert np.all(np.diag(En) == 0) and np.isclose(np.linalg.norm(En), off[n] * np.linalg.norm(An), rtol=1e-12)
        assert np.linalg.norm(Vn.T @ An @ Vn - np.diag(w[:, n]) - En) < 1e-13 * np.linalg.norm(An)
    if m in (3, 4, 6):
        fewer = np.array(jacobi_function(m, SWEEPS[m] - 1).map(count)(Lambdas, Ks)[0])
        assert fewer.max() > 1e-14, fewer.max()


def test_unmeasured_size_needs_an_explicit_sweep_count():
    with pytest.raises(ValueError, match="7x7"):
        jacobi_eigen(ca.SX.sym("A", 7, 7))
    assert jacobi_eigen(ca.SX.sym("A", 7, 7), sweeps=1).V.shape == (7, 7)
