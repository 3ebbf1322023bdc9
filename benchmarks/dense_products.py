"""A dense product as symosc emits it, against Eigen: the projector N = I − Jᵀ J̄ᵀ.

Run:  python benchmarks/dense_products.py [--rounds N]   (default 5 rounds)

The ``opspace`` function's null-space projector of one task (Basso eq. 19, N_2 = N_1 −
N_1 J_1ᵀ J̄_1ᵀ with N_1 = I) is an nv × nv product of rank m = 6. Here it is a function
of its inputs J (m × nv) and J̄ (nv × m) alone, for nv = 7, 17 and 32 (Panda,
``g1_upper``, Talos), dense and with the structural zeros it has inside ``opspace``
(:data:`CASES`): once as symosc's scalar C (``symosc.codegen.emit.scalar_body``,
CasADi's operations and order, the library's default flags) and once as Eigen's
dynamic-size product (``N.noalias() = -Jᵀ J̄ᵀ; N.diagonal() += 1``, the flags of the
Pinocchio C++ baseline), each a function of its own (not inlined into the loop). Both
run on the same 64 random inputs in interleaved rounds; each row reports the lowest
round's ns per product and the largest difference between the two results.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from symosc.benchmarking.pinocchio_cpp import CXX_FLAGS, find_cxx, include_dirs
from symosc.codegen.build import BUILD_FLAGS, find_compiler, object_flags
from symosc.codegen.emit import build_dag, scalar_body

M, STATES, ITERATIONS = 6, 64, 200
#: The timing loop both programs share: inputs J, B (= J̄) of STATES products, N of the
#: first pass written to OUT, then one line "ns" per call.
LOOP = r"""
  static double J[STATES_][M_ * NV_], B[STATES_][NV_ * M_], N[STATES_][NV_ * NV_];
  FILE * in = fopen(argv[1], "rb");
  if (!in || fread(J, sizeof J, 1, in) != 1 || fread(B, sizeof B, 1, in) != 1) return 1;
  fclose(in);
  for (int s = 0; s < STATES_; ++s) PRODUCT(J[s], B[s], N[s]);
  FILE * out = fopen(argv[2], "wb");
  fwrite(N, sizeof N, 1, out);
  fclose(out);
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (int r = 0; r < ITERATIONS_; ++r) for (int s = 0; s < STATES_; ++s) PRODUCT(J[s], B[s], N[s]);
  clock_gettime(CLOCK_MONOTONIC, &t1);
  printf("%.1f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / (ITERATIONS_ * STATES_));
  return 0;
}
"""
HEAD = "#define _POSIX_C_SOURCE 199309L\n#include <stdio.h>\n#include <time.h>\n#include <math.h>\n"
SIZES = "#define NV_ {nv}\n#define M_ {m}\n#define STATES_ {states}\n#define ITERATIONS_ {iterations}\n"


#: (label, nv, nonzero columns of J, nonzero rows of J̄): dense products, and the structure
#: the projector has inside each robot's ``opspace`` (J has zero columns for the joints
#: off the task chain; Talos' J̄ has zero rows for its legs, which M does not couple to the
#: arm in a fixed-base tree), which CasADi folds away.
CASES = (("dense", 7, 7, 7), ("dense", 17, 17, 17), ("dense", 32, 32, 32),
         ("as in g1_upper's opspace", 17, 10, 17), ("as in Talos' opspace", 32, 9, 20))


def symosc_source(nv: int, columns: int, rows: int) -> tuple[str, int]:
    """C of the product from symosc's scalar emitter, and its CasADi instruction count:
    J's columns from ``columns`` on and J̄'s rows from ``rows`` on structurally zero."""
    J_in, B_in = ca.SX.sym("J", M, nv), ca.SX.sym("B", nv, M)
    J = ca.horzcat(J_in[:, :columns], ca.SX(M, nv - columns))
    B = ca.vertcat(B_in[:rows, :], ca.SX(nv - rows, M))
    function = ca.Function("projector", [J_in, B_in], [ca.densify(ca.SX.eye(nv) - ca.mtimes(J.T, B.T))])
    helpers, body = scalar_body(function, build_dag(function))
    code = [HEAD, "typedef double casadi_real;\ntypedef long long casadi_int;", *helpers,
            "__attribute__((noinline)) static int projector(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, "
            "int mem) {", *body, "}",
            "#define PRODUCT(j, b, n) do { const double * a[2] = {j, b}; double * r[1] = {n}; "
            "projector(a, r, 0, 0, 0); } while (0)",
            "int main(int argc, char ** argv) {" + LOOP]
    return "\n".join(code), function.n_instructions()


def eigen_source() -> str:
    """C++ of the same product with Eigen's dynamic-size matrices, as in the C++ baseline."""
    return (HEAD + "#include <Eigen/Dense>\n"
            "__attribute__((noinline)) static void product(const double * j, const double * b, double * n) {\n"
            "  Eigen::Map<const Eigen::MatrixXd> Jm(j, M_, NV_), Bm(b, NV_, M_);\n"
            "  Eigen::Map<Eigen::MatrixXd> Nm(n, NV_, NV_);\n"
            "  Nm.noalias() = -Jm.transpose() * Bm.transpose();\n"
            "  Nm.diagonal().array() += 1.0;\n}\n"
            "#define PRODUCT(j, b, n) product(j, b, n)\n"
            "int main(int argc, char ** argv) {" + LOOP)


def build(compiler: str, flags: list[str], source: str, work: Path, name: str) -> Path:
    path, binary = work / name, work / (name + ".bin")
    path.write_text(source)
    subprocess.run([compiler, *flags, "-o", str(binary), str(path), "-lm"], check=True)
    return binary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print("| product | nv | CasADi instructions | symosc scalar C ns | Eigen (dense) ns | symosc / Eigen "
          "| max abs difference |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="symosc-dense-") as folder:
        work = Path(folder)
        c_flags = [f for f in object_flags(BUILD_FLAGS) if f != "-c"]
        cxx_flags = [*CXX_FLAGS, *[f"-I{p}" for p in include_dirs()]]
        for label, nv, columns, rows in CASES:
            name = f"{nv}_{columns}_{rows}"
            sizes = SIZES.format(nv=nv, m=M, states=STATES, iterations=ITERATIONS)
            c_source, instructions = symosc_source(nv, columns, rows)
            programs = [build(find_compiler(), c_flags, sizes + c_source, work, f"symosc{name}.c"),
                        build(find_cxx(), cxx_flags, sizes + eigen_source(), work, f"eigen{name}.cpp")]
            J = rng.uniform(-1, 1, (STATES, nv, M))  # J^T, so that J is column-major below
            B = rng.uniform(-1, 1, (STATES, M, nv))  # J̄^T
            J[:, columns:, :] = 0.0
            B[:, :, rows:] = 0.0
            inputs = work / f"inputs{name}.bin"
            np.concatenate([J.ravel(), B.ravel()]).tofile(inputs)
            best = [float("inf")] * 2
            for _ in range(args.rounds):
                for k, program in enumerate(programs):
                    line = subprocess.run([str(program), str(inputs), str(work / f"out{k}.bin")], check=True,
                                          capture_output=True, text=True).stdout
                    best[k] = min(best[k], float(line))
            difference = np.max(np.abs(np.fromfile(work / "out0.bin") - np.fromfile(work / "out1.bin")))
            print(f"| {label} | {nv} | {instructions} | {best[0]:.0f} | {best[1]:.0f} | {best[0] / best[1]:.2f} | "
                  f"{difference:.1e} |", flush=True)


if __name__ == "__main__":
    main()
