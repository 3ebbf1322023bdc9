"""C test harnesses for generated code: a sanitizer runner and a pthread runner.

Both are compiled together with a generated ``<prefix>.c`` and read their cases from a
binary file, so tests can run the generated functions outside Python, under
AddressSanitizer/UndefinedBehaviorSanitizer or ThreadSanitizer, and compare the results
with the loaded library's.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

from symosc.codegen.build import find_compiler

#: Runs cases of one function: every input and output in its own exactly sized heap
#: buffer (so AddressSanitizer sees any access past a port), work vectors likewise.
#: Case mode 0 passes every pointer; mode 1 passes NULL for the last input (read as
#: zeros) and asks only for the first output and ``status`` (the others NULL).
SANITIZER_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
typedef int (*fn_t)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
typedef casadi_int (*count_t)(void);
typedef const casadi_int* (*sparsity_t)(casadi_int);
typedef struct { fn_t f; work_t work; count_t n_in, n_out; sparsity_t sp_in, sp_out; } entry;
@TABLE@
/* CasADi's compressed sparsity: {rows, cols, 1} when dense, else {rows, cols, colind..., row...}. */
static casadi_int nnz(const casadi_int* sp) { return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]]; }
int main(int argc, char** argv) {
  const entry* e = &table[atoi(argv[1])];
  FILE* in = fopen(argv[2], "rb");
  FILE* out = fopen(argv[3], "wb");
  casadi_int n_arg, n_res, n_iw, n_w, n_in = e->n_in(), n_out = e->n_out(), i;
  int cases, c, mode, status_index = atoi(argv[4]);
  e->work(&n_arg, &n_res, &n_iw, &n_w);
  if (fread(&cases, sizeof cases, 1, in) != 1) return 3;
  for (c = 0; c < cases; ++c) {
    const casadi_real** arg = calloc(n_arg ? n_arg : 1, sizeof *arg);
    casadi_real** res = calloc(n_res ? n_res : 1, sizeof *res);
    casadi_int* iw = malloc((n_iw ? n_iw : 1) * sizeof *iw);
    casadi_real* w = malloc((n_w ? n_w : 1) * sizeof *w);
    if (fread(&mode, sizeof mode, 1, in) != 1) return 3;
    for (i = 0; i < n_in; ++i) {
      casadi_int n = nnz(e->sp_in(i));
      casadi_real* x = malloc(n * sizeof *x);
      if (fread(x, sizeof *x, n, in) != (size_t)n) return 3;
      arg[i] = (mode == 1 && i == n_in - 1) ? 0 : x;
      if (!arg[i]) free(x);
    }
    for (i = 0; i < n_out; ++i) {
      res[i] = malloc(nnz(e->sp_out(i)) * sizeof **res);
      memset(res[i], 0xff, nnz(e->sp_out(i)) * sizeof **res);  /* NaN pattern: every output must be written */
      if (mode == 1 && i != 0 && i != status_index) { free(res[i]); res[i] = 0; }
    }
    if (e->f(arg, res, iw, w, 0) != 0) return 4;
    for (i = 0; i < n_out; ++i) {
      casadi_int n = nnz(e->sp_out(i));
      if (res[i]) fwrite(res[i], sizeof **res, n, out);
      else { casadi_real zero = 0; casadi_int k; for (k = 0; k < n; ++k) fwrite(&zero, sizeof zero, 1, out); }
      free(res[i]);
    }
    for (i = 0; i < n_in; ++i) free((void*)arg[i]);
    free(arg); free(res); free(iw); free(w);
  }
  fclose(in); fclose(out);
  return 0;
}
"""

#: Runs one function over the cases from T pthreads at once (own work arrays, own
#: pointer arrays, disjoint output slices), then alone, then through the batch driver
#: with 2 threads, and exits 1 unless all three agree bit for bit.
THREADS_MAIN = r"""
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
@DECLARE@
/* CasADi's compressed sparsity: {rows, cols, 1} when dense, else {rows, cols, colind..., row...}. */
static casadi_int nnz(const casadi_int* sp) { return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]]; }
static int cases, threads;
static casadi_int n_in, n_out, in_size, out_size, n_arg, n_res, n_iw, n_w;
static casadi_real *inputs, *parallel, *serial;
static void run(int first, int step, casadi_real* results) {
  const casadi_real** arg = calloc(n_arg, sizeof *arg);
  casadi_real** res = calloc(n_res, sizeof *res);
  casadi_int* iw = malloc((n_iw + 1) * sizeof *iw);
  casadi_real* w = malloc((n_w + 1) * sizeof *w);
  int c; casadi_int i, o;
  for (c = first; c < cases; c += step) {
    const casadi_real* x = inputs + c * in_size;
    casadi_real* y = results + c * out_size;
    for (i = 0, o = 0; i < n_in; o += nnz(@FUNCTION@_sparsity_in(i)), ++i) arg[i] = x + o;
    for (i = 0, o = 0; i < n_out; o += nnz(@FUNCTION@_sparsity_out(i)), ++i) res[i] = y + o;
    @FUNCTION@(arg, res, iw, w, 0);
  }
  free(arg); free(res); free(iw); free(w);
}
static void* worker(void* index) { run((int)(long)index, threads, parallel); return 0; }
int main(int argc, char** argv) {
  FILE* in = fopen(argv[1], "rb");
  casadi_int i;
  long t;
  threads = atoi(argv[2]);
  if (fread(&cases, sizeof cases, 1, in) != 1) return 3;
  n_in = @FUNCTION@_n_in(); n_out = @FUNCTION@_n_out();
  @FUNCTION@_work(&n_arg, &n_res, &n_iw, &n_w);
  for (i = 0; i < n_in; ++i) in_size += nnz(@FUNCTION@_sparsity_in(i));
  for (i = 0; i < n_out; ++i) out_size += nnz(@FUNCTION@_sparsity_out(i));
  inputs = malloc(cases * in_size * sizeof *inputs);
  parallel = malloc(cases * out_size * sizeof *parallel);
  serial = malloc(cases * out_size * sizeof *serial);
  if (fread(inputs, sizeof *inputs, cases * in_size, in) != (size_t)(cases * in_size)) return 3;
  pthread_t ids[64];
  for (t = 0; t < threads; ++t) pthread_create(&ids[t], 0, worker, (void*)t);
  for (t = 0; t < threads; ++t) pthread_join(ids[t], 0);
  run(0, 1, serial);
  if (memcmp(parallel, serial, cases * out_size * sizeof *serial) != 0) { puts("threads differ"); return 1; }
  {  /* the batch driver (pthreads inside), states in rows: port strides (in_size, 1, rows) */
    const double** bin = malloc(n_in * sizeof *bin);
    double** bout = malloc(n_out * sizeof *bout);
    long* ist = malloc(3 * n_in * sizeof *ist);
    long* ost = malloc(3 * n_out * sizeof *ost);
    double* batch = malloc(cases * out_size * sizeof *batch);
    casadi_int o;
    for (i = 0, o = 0; i < n_in; o += nnz(@FUNCTION@_sparsity_in(i)), ++i) {
      bin[i] = inputs + o; ist[3 * i] = in_size; ist[3 * i + 1] = 1; ist[3 * i + 2] = @FUNCTION@_sparsity_in(i)[0];
    }
    for (i = 0, o = 0; i < n_out; o += nnz(@FUNCTION@_sparsity_out(i)), ++i) {
      bout[i] = batch + o; ost[3 * i] = out_size; ost[3 * i + 1] = 1; ost[3 * i + 2] = @FUNCTION@_sparsity_out(i)[0];
    }
    if (@PREFIX@_batch_eval(@INDEX@, cases, bin, ist, bout, ost, 2) != 0) return 5;
    if (memcmp(batch, serial, cases * out_size * sizeof *serial) != 0) { puts("batch differs"); return 1; }
  }
  puts("ok");
  return 0;
}
"""


def _entries(names: list[str]) -> str:
    rows = [f"{{{n}, {n}_work, {n}_n_in, {n}_n_out, {n}_sparsity_in, {n}_sparsity_out}}" for n in names]
    return "static const entry table[] = {\n  " + ",\n  ".join(rows) + "\n};"


def build_sanitizer_runner(folder: Path, prefix: str, names: list[str], work: Path) -> Path:
    """Compile ``<prefix>.c`` with ASan + UBSan (no recovery) and the case runner."""
    main = work / "sanitize_main.c"
    main.write_text(f'#include "{folder / (prefix + ".h")}"\n' + SANITIZER_MAIN.replace("@TABLE@", _entries(names)))
    program = work / "sanitize"
    flags = ["-O1", "-g", "-std=c99", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer"]
    subprocess.run([find_compiler(), *flags, "-o", str(program), str(folder / f"{prefix}.c"), str(main), "-lm"],
                   check=True, capture_output=True, text=True)
    return program


def write_cases(path: Path, cases: list[tuple[int, list[np.ndarray]]]) -> None:
    """Cases as the runners read them: count, then per case (mode, each input column-major)."""
    with open(path, "wb") as handle:
        np.array([len(cases)], dtype=np.int32).tofile(handle)
        for mode, values in cases:
            np.array([mode], dtype=np.int32).tofile(handle)
            for value in values:
                np.asarray(value, dtype=np.float64).ravel(order="F").tofile(handle)


def write_states(path: Path, states: list[list[np.ndarray]]) -> None:
    """States as the pthread runner reads them: count, then every input of each state."""
    with open(path, "wb") as handle:
        np.array([len(states)], dtype=np.int32).tofile(handle)
        for values in states:
            for value in values:
                np.asarray(value, dtype=np.float64).ravel(order="F").tofile(handle)


def build_thread_runner(folder: Path, prefix: str, function: str, index: int, work: Path) -> Path:
    """Compile ``<prefix>.c`` (single-call and batch sections) with ThreadSanitizer and
    the pthread runner of ``function`` (``index``: its place in meta.json)."""
    main = work / "threads_main.c"
    declare = (f"#include \"{folder / (prefix + '.h')}\"\n"
               "int @PREFIX@_batch_eval(int, long, const double**, const long*, double**, const long*, int);")
    text = THREADS_MAIN.replace("@DECLARE@", declare).replace("@FUNCTION@", function)
    main.write_text(text.replace("@PREFIX@", prefix).replace("@INDEX@", str(index)))
    flags = ["-O1", "-g", "-fsanitize=thread", "-pthread", "-fno-omit-frame-pointer"]
    single, batch = work / "single.o", work / "batch.o"
    compiler = find_compiler()
    subprocess.run([compiler, *flags, "-std=c99", "-c", "-o", str(single), str(folder / f"{prefix}.c")],
                   check=True, capture_output=True, text=True)
    # The batch object defines <prefix>_spec_sha256 too: renamed so both objects link.
    subprocess.run([compiler, *flags, "-std=gnu99", "-DSYMOSC_BATCH", "-ffp-contract=off",
                    f"-D{prefix}_spec_sha256={prefix}_batch_spec_sha256", "-c", "-o", str(batch),
                    str(folder / f"{prefix}.c")], check=True, capture_output=True, text=True)
    program = work / "threads"
    subprocess.run([compiler, *flags, "-o", str(program), str(main), str(single), str(batch), "-lm"],
                   check=True, capture_output=True, text=True)
    return program
