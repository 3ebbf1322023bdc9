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
4. D = 2 ζ W Y Wᵀ with W = L V and Y ≈ (diag(w) + E)^{½}: from Ω = diag(ω_i), ω_i = √w_i,
   a few Newton steps for Y² = diag(w) + E with the Fréchet derivative frozen at Ω
   (:func:`root_in_basis`). The first is the first-order correction Y = Ω + X,
   Ω X + X Ω = E, i.e. X_ij = E_ij / (ω_i + ω_j) (a Sylvester equation that is diagonal in
   this basis; its denominators are sums, never small differences, so clustered
   eigenvalues do not matter); each step makes the error one order higher in E and costs
   about a third of a sweep, which is cheaper than the last sweeps (:data:`DAMPING_SWEEPS`).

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
#: varies little across the cluster. The damping itself uses :data:`DAMPING_SWEEPS`.
SWEEPS = {1: 0, 2: 1, 3: 4, 4: 6, 5: 6, 6: 7}

#: (Jacobi sweeps, correction steps of :func:`root_in_basis`) of
#: :func:`double_diagonalization_damping` by m, from the damping's own error: the worst
#: ‖D − D_scipy‖_F / ‖D_scipy‖_F (D_scipy from scipy.linalg.eigh(K, Λ)) over 1000 seeded
#: inputs per m of :data:`SWEEPS`' kind (Λ condition 1 to 1e4, K random SPD or diagonal),
#: for (k sweeps, s steps):
#: m = 3: (2, 0) 1.7e-2, (2, 1) 4.5e-4, (2, 4) 2.9e-9, (3, 0) 3.6e-7, (3, 1) 6.4e-13;
#: m = 4: (4, 0) 3.9e-6, (4, 1) 4.6e-11, (4, 2) 1.9e-13, (5, 0) 1.9e-13;
#: m = 5: (4, 1) 3.6e-6, (4, 2) 7.2e-9, (4, 3) 2.5e-11, (5, 0) 1.0e-8, (5, 1) 6.8e-13;
#: m = 6: (5, 0) 4.1e-4, (5, 1) 1.3e-7, (5, 2) 7.6e-11, (5, 3) 1.0e-12, (6, 0) 1.6e-10,
#: (6, 1) 1.0e-12, (7, 0) 1.0e-12 (the floor is scipy's). Each entry is the cheapest pair
#: with a worst error below 1e-11. Cost of the whole damping with K a vector (CasADi
#: instructions, cse): m = 2: 86; m = 3: 557 ((4, 0): 645); m = 4: 1815 ((6, 0): 2240);
#: m = 5: 4079 ((6, 0): 4456); m = 6: 7831 ((6, 1): 8346, (7, 0): 8971). A correction
#: step costs about a third of a sweep at m = 6 (300-380 vs 1200 instructions).
DAMPING_SWEEPS = {1: (0, 0), 2: (1, 0), 3: (3, 1), 4: (4, 2), 5: (5, 1), 6: (5, 3)}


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


def _guarded_reciprocal(denominator, residual):
    """1 / max(denominator, √|residual|, smallest normal double): the Sylvester
    denominator ω_i + ω_j, which is 0 only where both stiffness directions are 0; then the
    correction is bounded by the square root of the residual entry (its size there)."""
    return reciprocal(ca.fmax(ca.fmax(denominator, ca.sqrt(ca.fabs(residual))), 2.2250738585072014e-308))


def root_in_basis(eigen: Eigen, omega: list, steps: int) -> list:
    """Y ≈ (diag(w) + E)^{½} from Ω = diag(ω): ``steps`` Newton steps with the Sylvester
    operator frozen at Ω, Y_{k+1} = Y_k + S⁻¹(T − Y_k²), T = diag(w) + E, (S⁻¹ R)_ij =
    R_ij / (ω_i + ω_j) (the Fréchet derivative of X ↦ X² at Ω is diagonal in this basis).

    Y_0 = Ω; the first step is Y_1 = Ω + X, X_ij = E_ij / (ω_i + ω_j), the first-order
    (Fréchet) correction; the second step's residual is −X² (Ω X + X Ω = E), the later
    ones T − Y_k² in full; each step gains about one more power of ‖E‖ / min ω².

    Args:
        eigen: the Jacobi decomposition (w, E).
        omega: ω_i = √max(w_i, 0).
        steps: number of steps (0: Y = Ω, the uncorrected square root).

    Returns:
        Y as nested lists, symmetric (1/s).
    """
    m = len(omega)
    Y = [[omega[i] if i == j else ca.SX(0) for j in range(m)] for i in range(m)]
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
                new[i][j] = new[j][i] = Y[i][j] + residual * _guarded_reciprocal(omega[i] + omega[j], residual)
        Y = new
    return Y


def double_diagonalization_damping(Lambda: ca.SX, K: ca.SX, zeta, sweeps: int | None = None,
                                   steps: int | None = None) -> ca.SX:
    """Damping matrix D with modal damping ratio ζ for Λ ẍ + D ẋ + K x = 0.

    D = 2 ζ L V Y Vᵀ Lᵀ with Λ = L Lᵀ, Vᵀ L⁻¹ K L⁻ᵀ V = diag(w_i) + E and Y ≈
    (diag(w) + E)^{½} by :func:`root_in_basis` (module docstring; Wu Table I, footnote *).
    The square roots ω_i = √max(w_i, 0) are bounded below by 0, so a rounding-negative
    eigenvalue of a singular K gives ω_i = 0; the correction's denominator ω_i + ω_j is
    raised to the square root of its residual entry (where two stiffness directions are 0)
    and the smallest normal double, so it never divides by 0.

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
