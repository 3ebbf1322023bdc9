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
3. Vᵀ A V = diag(w) + E by a fixed number of cyclic Jacobi sweeps (:func:`jacobi_eigen`),
   E the small off-diagonal residual; then Φ = L⁻ᵀ V and Φ⁻¹ = Vᵀ Lᵀ.
4. D = 2 ζ W (Ω + X) Wᵀ with W = L V, Ω = diag(ω_i), ω_i = √w_i, and X the first-order
   (Fréchet) correction of the square root for E: (diag(w) + E)^{½} = Ω + X + O(‖E‖²) with
   Ω X + X Ω = E, i.e. X_ij = E_ij / (ω_i + ω_j) (a Sylvester equation that is diagonal in
   this basis; its denominators are sums, never small differences, so clustered
   eigenvalues do not matter). The correction makes the error second order in E, which
   saves one sweep (:data:`DAMPING_SWEEPS`).

Equivalently D = 2 ζ L A^{½} Lᵀ: D is the symmetric positive definite solution of
D Λ⁻¹ D = 4 ζ² K.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from symosc.linalg import reciprocal

#: Cyclic Jacobi sweeps of :func:`jacobi_eigen` by matrix size m. Measured on 20 000
#: seeded inputs per m, A = L⁻¹ K L⁻ᵀ with Λ random SPD of condition 1 to 1e4 and K
#: random SPD (condition 1 to 1e2) or diagonal (100 to 1200): the worst off-diagonal
#: Frobenius norm relative to ‖A‖_F after k = 1, 2, ... sweeps is
#: m = 3: 3.8e-1, 5.4e-2, 2.3e-6, 3.2e-24;
#: m = 4: 4.4e-1, 1.3e-1, 1.2e-2, 3.7e-5, 5.4e-16, 4.0e-49;
#: m = 5: 4.6e-1, 1.9e-1, 4.4e-2, 1.6e-3, 1.5e-7, 1.1e-22;
#: m = 6: 4.7e-1, 1.8e-1, 4.7e-2, 6.1e-3, 1.3e-4, 5.4e-10, 6.8e-28
#: (m = 2: one rotation is exact). Each count is the first whose worst case is below
#: 1e-14, except m = 4, which gets one more (its 5-sweep worst, 5.4e-16, is close).
#: Convergence is quadratic once the off-diagonal part is below the eigenvalue gaps; a
#: closer cluster converges later, but D = f(A) stays accurate there because f = √·
#: varies little across the cluster. Cost of the whole damping (CasADi instructions):
#: m = 2: 95, m = 3: 692, m = 6: 9355.
SWEEPS = {1: 0, 2: 1, 3: 4, 4: 6, 5: 6, 6: 7}

#: Jacobi sweeps of :func:`double_diagonalization_damping` (with the first-order correction
#: of step 4) by m, from the damping's own error: the worst ‖D − D_scipy‖_F / ‖D_scipy‖_F
#: (D_scipy from scipy.linalg.eigh(K, Λ)) over 1000 seeded inputs per m of
#: :data:`SWEEPS`' kind (Λ condition 1 to 1e4, K random SPD or diagonal) after k sweeps,
#: uncorrected / corrected:
#: m = 3, k = 2, 3: 1.7e-2 / 4.5e-4, 3.6e-7 / 6.4e-13;
#: m = 4, k = 3, 4, 5: 1.2e-2 / 4.3e-4, 3.9e-6 / 4.6e-11, 1.9e-13 / 1.9e-13;
#: m = 5, k = 4, 5, 6: 2.1e-3 / 3.6e-6, 1.0e-8 / 6.8e-13, 6.8e-13 / 6.8e-13;
#: m = 6, k = 5, 6, 7: 4.1e-4 / 1.3e-7, 1.6e-10 / 1.0e-12, 1.0e-12 / 1.0e-12
#: (the floor is scipy's). Each count is the first with a worst error below 1e-11 (m = 4
#: gets 5: its 4-sweep 4.6e-11 is close). Cost of the whole damping with K a vector
#: (CasADi instructions, cse): m = 2: 85, m = 3: 556 (uncorrected 4 sweeps: 645),
#: m = 6: 8345 (uncorrected 7 sweeps: 8971).
DAMPING_SWEEPS = {1: 0, 2: 1, 3: 3, 4: 5, 5: 5, 6: 6}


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


def jacobi_eigen(A: ca.SX, sweeps: int | None = None) -> Eigen:
    """Eigen-decomposition of a small symmetric matrix by fixed-sweep cyclic Jacobi.

    Each sweep annihilates every off-diagonal entry (p, q), p < q, in row order with the
    rotation J (J_pp = J_qq = c, J_pq = −J_qp = s) of the smaller angle |θ| ≤ π/4, which
    converges quadratically (Golub & Van Loan, Matrix Computations, Sec. 8.5):

        d = a_qq − a_pp,   t = sgn(d) · 2 a_pq / (|d| + √(d² + 4 a_pq²)),
        c = 1/√(1 + t²),   s = t c,   with sgn(0) = 1,

    then a_pp −= t a_pq, a_qq += t a_pq, a_pq = 0 and the other entries of rows p, q and
    the columns of V are rotated. The denominator is 0 only if a_pq = d = 0, where t = 0
    (it is raised to the smallest normal double): no branch, no NaN.

    Args:
        A: symmetric m×m SX matrix (only the lower triangle is read).
        sweeps: number of cyclic sweeps (each m(m−1)/2 rotations); default
            :data:`SWEEPS` of m, which must then be at most 6.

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

    for _ in range(sweeps):
        for p in range(m):
            for q in range(p + 1, m):
                apq = entry(p, q)
                d = entry(q, q) - entry(p, p)
                sign = 2 * (d >= 0) - 1
                denominator = ca.fmax(ca.fabs(d) + ca.sqrt(d * d + 4 * apq * apq), 2.2250738585072014e-308)
                t = sign * 2 * apq * reciprocal(denominator)
                c = reciprocal(ca.sqrt(1 + t * t))
                s = t * c
                put(p, p, entry(p, p) - t * apq)
                put(q, q, entry(q, q) + t * apq)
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


def double_diagonalization_damping(Lambda: ca.SX, K: ca.SX, zeta, sweeps: int | None = None) -> ca.SX:
    """Damping matrix D with modal damping ratio ζ for Λ ẍ + D ẋ + K x = 0.

    D = 2 ζ L V (Ω + X) Vᵀ Lᵀ with Λ = L Lᵀ, Vᵀ L⁻¹ K L⁻ᵀ V = diag(ω_i²) + E and
    X_ij = E_ij / (ω_i + ω_j) (module docstring; Wu Table I, footnote *). The square
    roots ω_i = √max(w_i, 0) are bounded below by 0, so a rounding-negative eigenvalue of a
    singular K gives ω_i = 0; the correction's denominator is at least √|E_ij| (the size of
    the square root of an entry E_ij where ω_i = ω_j = 0, i.e. two zero stiffness
    directions) and the smallest normal double, so it never divides by 0.

    Args:
        Lambda: symmetric positive definite m×m SX task inertia (kg, kg m² in the task's
            units).
        K: symmetric positive semidefinite m×m SX stiffness, or an m×1 vector of its
            diagonal (N/m, N m/rad).
        zeta: damping ratio (float or SX scalar), e.g. 0.7 (Wu Table I).
        sweeps: Jacobi sweeps (default :data:`DAMPING_SWEEPS` of m).

    Returns:
        Symmetric m×m SX damping matrix D (N s/m, N m s/rad).
    """
    m = Lambda.shape[0]
    K = ca.SX(K)
    if K.shape == (m, 1):
        K = ca.diag(K)
    if sweeps is None and m in DAMPING_SWEEPS:
        sweeps = DAMPING_SWEEPS[m]
    L, inv = cholesky(Lambda)
    eigen = jacobi_eigen(whitened_stiffness(L, inv, K), sweeps)
    omega = [ca.sqrt(ca.fmax(eigen.w[i], 0)) for i in range(m)]  # ω_i, 1/s
    S = [[None] * m for _ in range(m)]  # 2 ζ (Ω + X), 1/s
    for i in range(m):
        S[i][i] = 2 * zeta * omega[i]
        for j in range(i):
            e = eigen.E[i, j]
            floor = ca.fmax(ca.fmax(omega[i] + omega[j], ca.sqrt(ca.fabs(e))), 2.2250738585072014e-308)
            S[i][j] = S[j][i] = 2 * zeta * e * reciprocal(floor)
    W = [[sum((L[i][k] * eigen.V[k, j] for k in range(i + 1)), ca.SX(0)) for j in range(m)] for i in range(m)]
    WS = [[sum((W[i][k] * S[k][j] for k in range(m)), ca.SX(0)) for j in range(m)] for i in range(m)]
    D = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            D[i][j] = D[j][i] = sum((WS[i][k] * W[j][k] for k in range(m)), ca.SX(0))
    return ca.SX(ca.blockcat(D))
