"""Task damping by double diagonalisation, as branch-free CasADi SX for generated C.

Wu Table I prescribes the damping of levels 1-3 as a damping ratio ζ = 0.7 "realized
using the double diagonalization technique" (Wu Table I, footnote; its ref. [26], the
double diagonalisation of Albu-Schäffer, Ott, Frese and Hirzinger, ICRA 2003). For a
task closed loop Λ ẍ + D ẋ + K x = 0 (Wu eqs. (11), (15) with the coupling terms
aside) with Λ and K symmetric positive definite, the generalised eigenvectors Φ of
K φ = ω² Λ φ, normalised to Φᵀ Λ Φ = I, diagonalise both matrices at once:
Φᵀ K Φ = diag(ω_i²). Choosing

    D = Φ⁻ᵀ diag(2 ζ ω_i) Φ⁻¹

decouples the loop into modes η̈_i + 2 ζ ω_i η̇_i + ω_i² η_i = 0 (x = Φ η), each with
damping ratio exactly ζ.

Computation (fixed size, no numeric library call per tick):

1. Cholesky Λ = L Lᵀ (one square root and one reciprocal per pivot).
2. A = L⁻¹ K L⁻ᵀ by forward substitution (symmetric positive definite).
3. Vᵀ A V = diag(w) + E by a fixed number of Jacobi sweeps in the parallel (round-robin)
   order (:func:`jacobi_eigen`), E the small off-diagonal residual; then Φ = L⁻ᵀ V and
   Φ⁻¹ = Vᵀ Lᵀ.
4. D = 2 ζ W Y Wᵀ with W = L V and Y ≈ (diag(w) + E)^{½}: from Ω = diag(ω_i), ω_i = √w_i,
   a few Newton steps for Y² = diag(w) + E with the Fréchet derivative frozen at Ω
   (:func:`root_in_basis`). The first is the first-order correction Y = Ω + X,
   Ω X + X Ω = E, i.e. X_ij = E_ij / (ω_i + ω_j) (a Sylvester equation that is diagonal in
   this basis; its denominators are sums, never small differences, so clustered
   eigenvalues do not matter); each step makes the error one order higher in E and costs
   a fraction of a sweep (:data:`DAMPING_SWEEPS`).

The generated code of this is bound by the latency of its square roots and divisions, not
by its operation count (``python benchmarks/damping_sweeps.py``: 0.26-0.6 ns per CasADi
instruction in a C loop, against about 0.1 for throughput-bound code), so the rotations of
a sweep are ordered in rounds of independent ones, each rotation's chain holds two square
roots and one division, and the Newton steps share one set of reciprocals.

Equivalently D = 2 ζ L A^{½} Lᵀ: D is the symmetric positive definite solution of
D Λ⁻¹ D = 4 ζ² K.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from symosc.linalg import reciprocal

#: Jacobi sweeps of :func:`jacobi_eigen` by matrix size m. Measured on 20 000 seeded
#: inputs per m (``python benchmarks/damping_sweeps.py``), A = L⁻¹ K L⁻ᵀ with Λ random SPD
#: of condition 1 to 1e4 and K random SPD (condition 1 to 1e2) or diagonal (100 to 1200):
#: the worst off-diagonal Frobenius norm relative to ‖A‖_F after k = 1, 2, ... sweeps is
#: m = 3: 4.1e-1, 5.4e-2, 1.2e-5, 4.5e-21;
#: m = 4: 5.8e-1, 1.3e-1, 8.9e-4, 2.1e-10, 9.6e-39;
#: m = 5: 5.0e-1, 1.9e-1, 1.8e-2, 2.2e-5, 1.2e-13, 6.2e-43;
#: m = 6: 4.6e-1, 2.0e-1, 2.9e-2, 7.1e-4, 1.8e-7, 5.2e-22, 9.7e-57
#: (m = 2: one rotation is exact). Each count is the first whose worst case is below
#: 1e-14. (The cyclic row order used before needed 6 sweeps at m = 4 and 7 at m = 6.)
#: Convergence is quadratic once the off-diagonal part is below the eigenvalue gaps; a
#: closer cluster converges later, but D = f(A) stays accurate there because f = √·
#: varies little across the cluster. The damping itself uses :data:`DAMPING_SWEEPS`.
SWEEPS = {1: 0, 2: 1, 3: 4, 4: 5, 5: 6, 6: 6}

#: (Jacobi sweeps, correction steps of :func:`root_in_basis`) of
#: :func:`double_diagonalization_damping` by m, from the damping's own error
#: (``python benchmarks/damping_sweeps.py``): the worst ‖D − D_scipy‖_F / ‖D_scipy‖_F
#: (D_scipy from scipy.linalg.eigh(K, Λ)) over 1000 seeded inputs per m of
#: :data:`SWEEPS`' kind, for (k sweeps, s steps):
#: m = 3: (3, 0) 3.9e-6, (3, 1) 1.3e-11, (3, 2) 3.1e-13;
#: m = 4: (3, 1) 1.3e-6, (3, 2) 1.7e-9, (3, 3) 2.9e-12, (4, 0) 3.2e-10, (4, 1) 1.9e-13;
#: m = 5: (4, 0) 7.8e-6, (4, 1) 5.8e-11, (4, 2) 6.8e-13, (5, 0) 6.8e-13;
#: m = 6: (4, 2) 1.5e-9, (4, 3) 6.9e-12, (5, 0) 2.6e-10, (5, 1) 1.0e-12 (the floor is
#: scipy's). Each entry is the cheapest pair with a worst error below 1e-11 whose D, with
#: two zero stiffness directions, keeps at most 1e-6 of its norm in them (m = 6: (4, 3)
#: leaves 1.2e-5 there, (5, 1) 3.3e-7). Cost of the whole damping with K a vector (CasADi
#: instructions, cse; ns per call in a C loop, 2026-12-16): m = 3: 596; m = 4: 1537;
#: m = 5: 3484; m = 6: 6927, 1.7-2.0 µs (before the parallel order and the shared
#: reciprocals: (5, 3) with 7623 instructions, 2.7-3.4 µs, in alternating runs).
DAMPING_SWEEPS = {1: (0, 0), 2: (1, 0), 3: (3, 2), 4: (3, 3), 5: (4, 2), 6: (5, 1)}


@dataclass(frozen=True, eq=False)
class Eigen:
    """Symmetric eigen-decomposition A ≈ V diag(w) Vᵀ from :func:`jacobi_eigen`.

    Attributes:
        w: m×1 SX eigenvalues (diagonal of the rotated matrix), unsorted.
        V: m×m SX orthogonal matrix, eigenvectors as columns.
        off: SX scalar, the Frobenius norm of the rotated matrix's off-diagonal part
            (the residual of the fixed sweep count).
        E: m×m SX, that off-diagonal part of Vᵀ A V itself (zero diagonal), so that
            Vᵀ A V = diag(w) + E.
    """

    w: ca.SX
    V: ca.SX
    off: ca.SX
    E: ca.SX


def round_robin(m: int) -> list[list[tuple[int, int]]]:
    """The pairs (p, q), p < q, of one Jacobi sweep in rounds of disjoint pairs.

    The round-robin (tournament) ordering of parallel Jacobi methods (Golub & Van Loan,
    Matrix Computations, 4th ed., Sec. 8.5.5; Brent & Luk 1985): index 0 stays, the others
    move one place per round, so every pair occurs once per sweep, in m − 1 rounds of m/2
    pairs (m even) or m rounds of (m − 1)/2 pairs (m odd, one index idle per round).
    The rotations of one round touch disjoint rows and columns, so their angles do not
    depend on each other: in the generated code the dependency chain of a sweep is m − 1
    (or m) rotations long instead of m(m − 1)/2.

    Args:
        m: matrix size, ≥ 1.
    """
    players = list(range(m)) + ([None] if m % 2 else [])
    count = len(players)
    rounds = []
    for _ in range(count - 1):
        pairs = [(players[k], players[count - 1 - k]) for k in range(count // 2)]
        rounds.append([(min(p, q), max(p, q)) for p, q in pairs if p is not None and q is not None])
        players = [players[0], players[-1], *players[1:-1]]
    return rounds


def jacobi_eigen(A: ca.SX, sweeps: int | None = None) -> Eigen:
    """Eigen-decomposition of a small symmetric matrix by fixed-sweep parallel-order Jacobi.

    Each sweep annihilates every off-diagonal entry (p, q) once, in the rounds of
    :func:`round_robin`, with the rotation J (J_pp = J_qq = c, J_pq = −J_qp = s) of the
    smaller angle |θ| ≤ π/4, which converges quadratically (Golub & Van Loan, Matrix
    Computations, Secs. 8.5.2-8.5.5):

        d = a_qq − a_pp,   r = √(d² + 4 a_pq²),   u = |d| + r,
        t = sgn(d) · 2 a_pq / u,   c = 1/√(1 + t²) = u / √(u² + 4 a_pq²),   s = t c,

    with sgn(0) = 1; then a_pp −= t a_pq, a_qq += t a_pq, a_pq = 0 and the other entries
    of rows p, q and the columns of V are rotated. c and s come from one reciprocal square
    root of u² + 4 a_pq² and t a_pq = sgn(d) · 2 a_pq² / u from a reciprocal of u computed
    beside it, so a rotation's dependency chain holds two square roots and one division.
    u is raised to 1e-150 (it is 0 only if a_pq = d = 0, where then c = 1, s = 0); any u
    keeps c² + s² = 1, so there is no branch and no NaN.

    Args:
        A: symmetric m×m SX matrix (only the lower triangle is read).
        sweeps: number of sweeps (each m(m−1)/2 rotations); default :data:`SWEEPS` of m,
            which must then be at most 6.

    Returns:
        The :class:`Eigen` decomposition.

    Raises:
        ValueError: no sweep count given for m > 6 (none was measured).
    """
    m = A.shape[0]
    if sweeps is None:
        if m not in SWEEPS:
            raise ValueError(f"jacobi_eigen: no measured sweep count for a {m}x{m} matrix; pass sweeps")
        sweeps = SWEEPS[m]
    a = {(i, j): A[i, j] for i in range(m) for j in range(i + 1)}  # lower triangle, (row ≥ col)
    V = [[ca.SX(1.0 if i == j else 0.0) for j in range(m)] for i in range(m)]

    def entry(i, j):
        return a[max(i, j), min(i, j)]

    def put(i, j, value):
        a[max(i, j), min(i, j)] = value

    rounds = round_robin(m)
    for _ in range(sweeps):
        for pairs in rounds:
            for p, q in pairs:
                apq = entry(p, q)
                d = entry(q, q) - entry(p, p)
                twice_signed = (4 * (d >= 0) - 2) * apq  # sgn(d) · 2 a_pq
                apq2 = 4 * apq * apq
                u = ca.fmax(ca.fabs(d) + ca.sqrt(d * d + apq2), 1e-150)
                w = reciprocal(ca.sqrt(u * u + apq2))
                c, s = u * w, twice_signed * w
                shift = twice_signed * apq * reciprocal(u)  # t a_pq
                put(p, p, entry(p, p) - shift)
                put(q, q, entry(q, q) + shift)
                put(p, q, ca.SX(0))
                for r in range(m):
                    if r not in (p, q):
                        arp, arq = entry(r, p), entry(r, q)
                        put(r, p, c * arp - s * arq)
                        put(r, q, s * arp + c * arq)
                for r in range(m):
                    vrp, vrq = V[r][p], V[r][q]
                    V[r][p] = c * vrp - s * vrq
                    V[r][q] = s * vrp + c * vrq
    off = ca.sqrt(2 * sum((a[i, j] ** 2 for i in range(m) for j in range(i)), ca.SX(0)))
    E = ca.SX(ca.blockcat([[ca.SX(0) if i == j else entry(i, j) for j in range(m)] for i in range(m)]))
    return Eigen(w=ca.vertcat(*[a[i, i] for i in range(m)]), V=ca.SX(ca.blockcat(V)), off=off, E=E)


def cholesky(Lambda: ca.SX) -> tuple[list, list]:
    """Cholesky factor Λ = L Lᵀ of a small SPD matrix, L lower triangular.

    Args:
        Lambda: symmetric positive definite m×m SX matrix (only the lower triangle is read).

    Returns:
        (L, L_inv_diag): nested lists L[i][j] for j ≤ i, and the reciprocals 1/L_ii
        (one division each, shared by every use).
    """
    m = Lambda.shape[0]
    L = [[None] * m for _ in range(m)]
    inv = [None] * m
    for j in range(m):
        L[j][j] = ca.sqrt(Lambda[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), ca.SX(0)))
        inv[j] = reciprocal(L[j][j])
        for i in range(j + 1, m):
            L[i][j] = (Lambda[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))) * inv[j]
    return L, inv


def _forward(L: list, inv: list, B: list) -> list:
    """L⁻¹ B by forward substitution; B a list of m rows (lists of SX)."""
    m = len(inv)
    X = []
    for i in range(m):
        row = [B[i][c] - sum((L[i][k] * X[k][c] for k in range(i)), ca.SX(0)) for c in range(len(B[i]))]
        X.append([value * inv[i] for value in row])
    return X


def whitened_stiffness(L: list, inv: list, K: ca.SX) -> ca.SX:
    """A = L⁻¹ K L⁻ᵀ (symmetric), from the Cholesky factor of Λ.

    Args:
        L, inv: the output of :func:`cholesky`.
        K: symmetric m×m SX stiffness (N/m, N m/rad in the task's units).
    """
    m = len(inv)
    Y = _forward(L, inv, [[K[i, j] for j in range(m)] for i in range(m)])  # L⁻¹ K
    A = _forward(L, inv, [[Y[j][i] for j in range(m)] for i in range(m)])  # L⁻¹ (L⁻¹ K)ᵀ
    return ca.SX(ca.blockcat([[A[i][j] if i >= j else A[j][i] for j in range(m)] for i in range(m)]))


def root_in_basis(eigen: Eigen, omega: list, steps: int) -> list:
    """Y ≈ (diag(w) + E)^{½} from Ω = diag(ω): ``steps`` Newton steps with the Sylvester
    operator frozen at Ω, Y_{k+1} = Y_k + S⁻¹(T − Y_k²), T = diag(w) + E, (S⁻¹ R)_ij =
    R_ij / (ω_i + ω_j) (the Fréchet derivative of X ↦ X² at Ω is diagonal in this basis).

    Y_0 = Ω; the first step is Y_1 = Ω + X, X_ij = E_ij / (ω_i + ω_j), the first-order
    (Fréchet) correction; the second step's residual is −X² (Ω X + X Ω = E), the later
    ones T − Y_k² in full; each step gains about one more power of ‖E‖ / min ω².
    The frozen operator's reciprocals are computed once and shared by every step (square
    roots and divisions set this code's time): 1/max(ω_i + ω_j, √off), off = ‖E‖_F. The
    guard √off matters only where ω_i + ω_j is about 0 (two directions without
    stiffness), where no step converges; there the first step's change E_ij / √off is at
    most √off, and each later one is clamped to ±(ω_i + ω_j + √off), so D stays bounded
    (in the order of √off) in those directions.

    Args:
        eigen: the Jacobi decomposition (w, E).
        omega: ω_i = √max(w_i, 0).
        steps: number of steps (0: Y = Ω, the uncorrected square root).

    Returns:
        Y as nested lists, symmetric (1/s).
    """
    m = len(omega)
    Y = [[omega[i] if i == j else ca.SX(0) for j in range(m)] for i in range(m)]
    if steps == 0:
        return Y
    guard = ca.fmax(ca.sqrt(eigen.off), 2.2250738585072014e-308)
    inverse = {(i, j): reciprocal(ca.fmax(omega[i] + omega[j], guard)) for i in range(m) for j in range(i + 1)}
    bound = {(i, j): omega[i] + omega[j] + guard for i in range(m) for j in range(i + 1)}
    for step in range(steps):
        new = [row[:] for row in Y]
        for i in range(m):
            for j in range(i + 1):
                if step == 0:  # T − Ω² = E off the diagonal, and 0 on it (ω_i² = w_i or w_i < 0 clipped)
                    if i == j:
                        continue
                    residual = eigen.E[i, j]
                elif step == 1:  # T − (Ω + X)² = E − (Ω X + X Ω) − X² = −X² (X has a zero diagonal)
                    residual = -sum((Y[i][k] * Y[k][j] for k in range(m) if k not in (i, j)), ca.SX(0))
                else:
                    residual = ((eigen.w[i] if i == j else eigen.E[i, j])
                                - sum((Y[i][k] * Y[k][j] for k in range(m)), ca.SX(0)))
                change = residual * inverse[i, j]
                if step > 0:  # step 0: |E_ij| / max(ω_i + ω_j, √off) ≤ √off already
                    change = ca.fmin(ca.fmax(change, -bound[i, j]), bound[i, j])
                new[i][j] = new[j][i] = Y[i][j] + change
        Y = new
    return Y


def double_diagonalization_damping(Lambda: ca.SX, K: ca.SX, zeta, sweeps: int | None = None,
                                   steps: int | None = None) -> ca.SX:
    """Damping matrix D with modal damping ratio ζ for Λ ẍ + D ẋ + K x = 0.

    D = 2 ζ L V Y Vᵀ Lᵀ with Λ = L Lᵀ, Vᵀ L⁻¹ K L⁻ᵀ V = diag(w_i) + E and Y ≈
    (diag(w) + E)^{½} by :func:`root_in_basis` (module docstring; Wu Table I, footnote *).
    The square roots ω_i = √max(w_i, 0) are bounded below by 0, so a rounding-negative
    eigenvalue of a singular K gives ω_i = 0; the correction's denominator ω_i + ω_j is
    raised to the square root of the Jacobi residual ‖E‖_F (where two stiffness directions
    are 0) and the smallest normal double, so it never divides by 0.

    Args:
        Lambda: symmetric positive definite m×m SX task inertia (kg, kg m² in the task's
            units).
        K: symmetric positive semidefinite m×m SX stiffness, or an m×1 vector of its
            diagonal (N/m, N m/rad).
        zeta: damping ratio (float or SX scalar), e.g. 0.7 (Wu Table I).
        sweeps: Jacobi sweeps (default :data:`DAMPING_SWEEPS` of m).
        steps: correction steps of :func:`root_in_basis` (default :data:`DAMPING_SWEEPS` of m).

    Returns:
        Symmetric m×m SX damping matrix D (N s/m, N m s/rad).
    """
    m = Lambda.shape[0]
    K = ca.SX(K)
    if K.shape == (m, 1):
        K = ca.diag(K)
    default_sweeps, default_steps = DAMPING_SWEEPS.get(m, (None, 1))
    sweeps = default_sweeps if sweeps is None else sweeps
    steps = default_steps if steps is None else steps
    L, inv = cholesky(Lambda)
    eigen = jacobi_eigen(whitened_stiffness(L, inv, K), sweeps)
    omega = [ca.sqrt(ca.fmax(eigen.w[i], 0)) for i in range(m)]  # ω_i, 1/s
    S = root_in_basis(eigen, omega, steps)  # ≈ (Vᵀ A V)^{½}, 1/s
    W = [[sum((L[i][k] * eigen.V[k, j] for k in range(i + 1)), ca.SX(0)) for j in range(m)] for i in range(m)]
    WS = [[sum((W[i][k] * S[k][j] for k in range(m)), ca.SX(0)) for j in range(m)] for i in range(m)]
    D = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            D[i][j] = D[j][i] = 2 * zeta * sum((WS[i][k] * W[j][k] for k in range(m)), ca.SX(0))
    return ca.SX(ca.blockcat(D))
