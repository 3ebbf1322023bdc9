"""The measurements behind ``symosc.damping.SWEEPS`` and ``DAMPING_SWEEPS``, and the damping's cost.

Run:  python benchmarks/damping_sweeps.py [--sizes 2 3 4 5 6] [--count 20000] [--damping-count 1000]

For each task size m:

- **Jacobi convergence** (:func:`symosc.damping.jacobi_eigen`): the worst off-diagonal
  Frobenius norm of Vᵀ A V relative to ‖A‖_F after k = 1, 2, ... sweeps, over ``--count``
  seeded A = L⁻¹ K L⁻ᵀ (Λ = L Lᵀ random SPD of condition 1 to 1e4, K random SPD of
  condition 1 to 1e2 times 1000, or diagonal in 100-1200: every other draw);
- **damping error** (:func:`symosc.damping.double_diagonalization_damping`): the worst
  ‖D − D_scipy‖_F / ‖D_scipy‖_F over ``--damping-count`` such inputs for (sweeps, correction
  steps) pairs, D_scipy from ``scipy.linalg.eigh(K, Λ)``, and with two zero stiffness
  directions (m > 3) the worst share of D in them (:func:`zero_direction_leak`, which
  must stay below 1e-6: ``tests/test_damping.py``);
- **cost** of each pair with K a vector: CasADi instructions (cse) and ns per call
  of the CasADi-generated C in a C loop (``cc -O3 -std=c99``, lowest of 15 repeats of 20 000
  calls), which shows whether the code is bound by its dependency chain (ns per
  instruction well above the ~0.1 of throughput-bound code on this machine).
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.linalg

from symosc.codegen.build import find_compiler
from symosc.damping import DAMPING_SWEEPS, cholesky, double_diagonalization_damping, jacobi_eigen, whitened_stiffness

LOOP = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
typedef long long casadi_int;
int damping(const double** arg, double** res, casadi_int* iw, double* w, int mem);
static const double LAMBDA[%(mm)d] = {%(lambda)s};
static const double K[%(m)d] = {%(k)s};
int main(void) {
  double Lambda[%(mm)d], D[%(mm)d], zeta = 0.7, work[%(work)d], best = 1e30, sum = 0;
  const double* arg[3] = {Lambda, K, &zeta};
  double* res[1] = {D};
  for (int i = 0; i < %(mm)d; i++) Lambda[i] = LAMBDA[i];
  for (int r = 0; r < 15; r++) {
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (int k = 0; k < 20000; k++) { Lambda[0] += 1e-13; damping(arg, res, 0, work, 0); sum += D[0]; }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / 20000;
    if (ns < best) best = ns;
  }
  printf("%%.1f %%.17g\n", best, sum);
  return 0;
}
"""


def random_spd(rng, m: int, condition: float) -> np.ndarray:
    """Q diag(s) Qᵀ with log-uniform s in [1, condition] and a random orthogonal Q."""
    Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
    return Q @ np.diag(np.exp(rng.uniform(0.0, np.log(condition), m))) @ Q.T


def inputs(m: int, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` seeded (Λ, K) side by side (m × m·count each), the distribution above."""
    rng = np.random.default_rng(seed)
    Lambdas, Ks = [], []
    for n in range(count):
        Lambdas.append(random_spd(rng, m, 10 ** rng.uniform(0, 4)))
        Ks.append(random_spd(rng, m, 10 ** rng.uniform(0, 2)) * 1000 if n % 2 else np.diag(rng.uniform(100, 1200, m)))
    return np.hstack(Lambdas), np.hstack(Ks)


def convergence(m: int, count: int, most: int) -> list[float]:
    """Worst off(Vᵀ A V) / ‖A‖_F after 1..``most`` sweeps."""
    Lambda, K = ca.SX.sym("Lambda", m, m), ca.SX.sym("K", m, m)
    L, inv = cholesky(Lambda)
    A = whitened_stiffness(L, inv, K)
    Lambdas, Ks = inputs(m, count, 9000 + m)
    worst = []
    for sweeps in range(1, most + 1):
        f = ca.Function("off", [Lambda, K], [jacobi_eigen(A, sweeps).off / ca.norm_fro(A)], {"cse": True})
        worst.append(float(np.max(np.array(f.map(count)(Lambdas, Ks)))))
    return worst


def damping_function(m: int, sweeps: int, steps: int, vector: bool = False) -> ca.Function:
    Lambda, zeta = ca.SX.sym("Lambda", m, m), ca.SX.sym("zeta")
    K = ca.SX.sym("K", m) if vector else ca.SX.sym("K", m, m)
    D = double_diagonalization_damping(Lambda, K, zeta, sweeps, steps)
    return ca.Function("damping", [Lambda, K, zeta], [D], {"cse": True})


def damping_error(m: int, sweeps: int, steps: int, count: int) -> float:
    """Worst relative Frobenius error of D against scipy's generalised eigenvectors."""
    Lambdas, Ks = inputs(m, count, 9000 + m)
    D = np.array(damping_function(m, sweeps, steps).map(count)(Lambdas, Ks, 0.7))
    worst = 0.0
    for n in range(count):
        cols = slice(n * m, (n + 1) * m)
        Lambda, K = Lambdas[:, cols], 0.5 * (Ks[:, cols] + Ks[:, cols].T)
        w, Phi = scipy.linalg.eigh(K, Lambda)
        reference = Lambda @ Phi @ np.diag(1.4 * np.sqrt(np.maximum(w, 0.0))) @ Phi.T @ Lambda
        worst = max(worst, np.linalg.norm(D[:, cols] - reference) / np.linalg.norm(reference))
    return worst


def zero_direction_leak(m: int, sweeps: int, steps: int, draws: int = 20) -> float:
    """Worst ‖D [:, Z]‖_F / ‖D‖_F with K diagonal and zero on Z = {1, m − 2} (two stiffness
    directions without stiffness, where D must vanish), Λ of condition 1e4."""
    rng = np.random.default_rng(11)
    f = damping_function(m, sweeps, steps, vector=True)
    worst = 0.0
    for _ in range(draws):
        Lambda = random_spd(rng, m, 1e4)
        k = rng.uniform(100.0, 1200.0, m)
        k[[1, m - 2]] = 0.0
        D = np.array(f(Lambda, k, 0.7))
        worst = max(worst, float(np.linalg.norm(D[:, [1, m - 2]]) / np.linalg.norm(D)))
    return worst


def c_loop_ns(f: ca.Function, m: int) -> float:
    """ns per call of ``f``'s CasADi-generated C in a C loop (Λ of condition 1e3, K diagonal)."""
    rng = np.random.default_rng(5)
    Lambda = random_spd(rng, m, 1e3)
    with tempfile.TemporaryDirectory(prefix="symosc-damping-") as work:
        work = Path(work)
        generator = ca.CodeGenerator("damping.c")
        generator.add(f)
        generator.generate(f"{work}/")
        fill = {"m": m, "mm": m * m, "work": max(f.sz_w(), 1),
                "lambda": ", ".join(repr(float(v)) for v in Lambda.ravel(order="F")),
                "k": ", ".join(repr(float(v)) for v in rng.uniform(100, 1200, m))}
        (work / "loop.c").write_text(LOOP % fill)
        program = work / "loop"
        subprocess.run([find_compiler(), "-O3", "-std=c99", "-o", str(program), str(work / "damping.c"),
                        str(work / "loop.c"), "-lm"], check=True)
        return float(subprocess.run([str(program)], capture_output=True, text=True, check=True).stdout.split()[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[2, 3, 4, 5, 6])
    parser.add_argument("--count", type=int, default=20000)
    parser.add_argument("--damping-count", type=int, default=1000)
    args = parser.parse_args()
    print("| m | worst off / ‖A‖_F after 1, 2, ... sweeps |")
    print("|---|---|")
    for m in args.sizes:
        worst = convergence(m, args.count, m + 1)
        print(f"| {m} | " + ", ".join(f"{w:.1e}" for w in worst) + " |", flush=True)
    print()
    print("| m | sweeps | steps | worst damping error | zero-direction leak | instructions | C ns | ns / instruction | |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for m in args.sizes:
        default = DAMPING_SWEEPS[m]
        for k in range(max(default[0] - 1, 1), default[0] + 2):
            for steps in range(0, 4 if m > 2 else 1):
                f = damping_function(m, k, steps, vector=True)
                ns = c_loop_ns(f, m)
                error = damping_error(m, k, steps, args.damping_count)
                leak = zero_direction_leak(m, k, steps) if m > 3 else float("nan")
                print(f"| {m} | {k} | {steps} | {error:.1e} | {leak:.1e} | {f.n_instructions()} | {ns:.0f} | "
                      f"{ns / f.n_instructions():.3f} | {'default' if (k, steps) == default else ''} |", flush=True)


if __name__ == "__main__":
    main()
