"""Batch-major C for every generated function: the ``SYMOSC_BATCH`` section of ``<prefix>.c``.

Each CasADi SX function is re-emitted from its instruction list (the same algorithm, the
same operations in the same order as CasADi's own C) with every work variable a GCC/Clang
vector of ``SYMOSC_LANES`` doubles, one lane per state: the compiler maps the arithmetic
to SIMD registers (AVX-512 / AVX2 / SSE2 by ``-march``), and libm calls (sin, cos, atan2,
fmax, ...) are made lane by lane. Compiled with ``-ffp-contract=off`` every lane computes
bit for bit what a single call computes. A pthread driver splits the states over threads.
The section is compiled only with ``-DSYMOSC_BATCH`` (:data:`BATCH_FLAGS`), into a second
library ``lib<prefix>_batch.so``; the single-call library and its API are unchanged.

Exported (next to ``<prefix>_spec_sha256`` for the loader's hash check)::

    int <prefix>_batch_eval(int f, long n, const double** in, const long* in_strides,
                            double** out, const long* out_strides, int threads);

f indexes meta.json's ``functions``; strides are three per port, in doubles: per state,
per row, per column (0 per state broadcasts one value to every state). Returns 0, or -1
for an unknown f.
"""

from __future__ import annotations

import math

import casadi as ca

from symosc.codegen.emit import SINCOS_C, Dag, Parts
from symosc.codegen.guard import batch_guard_lines, status_index
from symosc.controllers.spec import ControllerSpec

#: Flags of the batch library: host SIMD, both cores, IEEE-exact (no FMA contraction).
BATCH_FLAGS = ("-DSYMOSC_BATCH", "-O2", "-march=native", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-shared",
               "-std=gnu99", "-pthread")

_BINARY = {ca.OP_ADD: "({a}+{b})", ca.OP_SUB: "({a}-{b})", ca.OP_MUL: "({a}*{b})", ca.OP_DIV: "({a}/{b})"}
_UNARY = {ca.OP_ASSIGN: "{a}", ca.OP_NEG: "(-{a})", ca.OP_SQ: "({a}*{a})", ca.OP_TWICE: "(2.*{a})",
          ca.OP_INV: "(1./{a})"}
#: Lane-by-lane helpers: op → (helper name, arity, scalar C expression of a [, b]).
_LANE = {
    ca.OP_EXP: ("v_exp", 1, "exp(a)"), ca.OP_LOG: ("v_log", 1, "log(a)"), ca.OP_SQRT: ("v_sqrt", 1, "sqrt(a)"),
    ca.OP_SIN: ("v_sin", 1, "symosc_sin1(a)"), ca.OP_COS: ("v_cos", 1, "symosc_cos1(a)"), ca.OP_TAN: ("v_tan", 1, "tan(a)"),
    ca.OP_ASIN: ("v_asin", 1, "asin(a)"), ca.OP_ACOS: ("v_acos", 1, "acos(a)"), ca.OP_ATAN: ("v_atan", 1, "atan(a)"),
    ca.OP_FLOOR: ("v_floor", 1, "floor(a)"), ca.OP_CEIL: ("v_ceil", 1, "ceil(a)"),
    ca.OP_FABS: ("v_fabs", 1, "fabs(a)"), ca.OP_SIGN: ("v_sign", 1, "(a<0 ? -1 : a>0 ? 1 : a)"),
    ca.OP_ERF: ("v_erf", 1, "erf(a)"), ca.OP_SINH: ("v_sinh", 1, "sinh(a)"), ca.OP_COSH: ("v_cosh", 1, "cosh(a)"),
    ca.OP_TANH: ("v_tanh", 1, "tanh(a)"), ca.OP_ASINH: ("v_asinh", 1, "asinh(a)"),
    ca.OP_ACOSH: ("v_acosh", 1, "acosh(a)"), ca.OP_ATANH: ("v_atanh", 1, "atanh(a)"),
    ca.OP_LOG1P: ("v_log1p", 1, "log1p(a)"), ca.OP_EXPM1: ("v_expm1", 1, "expm1(a)"),
    ca.OP_POW: ("v_pow", 2, "pow(a, b)"), ca.OP_CONSTPOW: ("v_pow", 2, "pow(a, b)"),
    ca.OP_FMOD: ("v_fmod", 2, "fmod(a, b)"), ca.OP_COPYSIGN: ("v_copysign", 2, "copysign(a, b)"),
    ca.OP_ATAN2: ("v_atan2", 2, "atan2(a, b)"),
    ca.OP_HYPOT: ("v_hypot", 2, "hypot(a, b)"),
}

#: Operations done on whole vectors with masks (bit-exact selects, no libm call):
#: comparisons and logic give 1.0/0.0 as in C; fmax/fmin follow x86 glibc
#: (fmax(x, y) = x > y ? x : y, the non-NaN operand when one is NaN).
_MASKED = {
    ca.OP_LT: "VBOOL(({a}) < ({b}))", ca.OP_LE: "VBOOL(({a}) <= ({b}))", ca.OP_EQ: "VBOOL(({a}) == ({b}))",
    ca.OP_NE: "VBOOL(({a}) != ({b}))", ca.OP_NOT: "VBOOL(({a}) == 0)",
    ca.OP_AND: "VBOOL((({a}) != 0) & (({b}) != 0))", ca.OP_OR: "VBOOL((({a}) != 0) | (({b}) != 0))",
    ca.OP_IF_ELSE_ZERO: "VSEL(({a}) != 0, {b}, VZERO)",
    ca.OP_FMAX: "VSEL((({a}) > ({b})) | (({b}) != ({b})), {a}, {b})",
    ca.OP_FMIN: "VSEL((({a}) < ({b})) | (({b}) != ({b})), {a}, {b})",
}

_PRELUDE = r"""#include <math.h>
#include <pthread.h>

#ifndef SYMOSC_LANES
#if defined(__AVX512F__)
#define SYMOSC_LANES 8
#elif defined(__AVX__)
#define SYMOSC_LANES 4
#else
#define SYMOSC_LANES 2
#endif
#endif
typedef double V __attribute__((vector_size(8 * SYMOSC_LANES)));
typedef void (*symosc_block)(const double* const*, const long*, double* const*, const long*, const long*);

#if SYMOSC_LANES == 8
#define VSET(x) ((V){x, x, x, x, x, x, x, x})
#define VLD(p, o) ((V){p[0][o], p[1][o], p[2][o], p[3][o], p[4][o], p[5][o], p[6][o], p[7][o]})
#elif SYMOSC_LANES == 4
#define VSET(x) ((V){x, x, x, x})
#define VLD(p, o) ((V){p[0][o], p[1][o], p[2][o], p[3][o]})
#elif SYMOSC_LANES == 2
#define VSET(x) ((V){x, x})
#define VLD(p, o) ((V){p[0][o], p[1][o]})
#else
#error "SYMOSC_LANES must be 2, 4 or 8"
#endif
typedef long VI __attribute__((vector_size(8 * SYMOSC_LANES)));
#define VZERO VSET(0.0)
#define VSEL(m, x, y) ((V)((((VI)(x)) & (VI)(m)) | (((VI)(y)) & ~(VI)(m))))
#define VBOOL(m) VSEL(m, VSET(1.0), VZERO)
#ifndef SYMOSC_EXPONENT
#define SYMOSC_EXPONENT 0x7ff0000000000000ULL
#endif
/* 1 if no lane of the mask m is set. */
static inline int symosc_vnone(VI m) { long a = 0; for (int l = 0; l < SYMOSC_LANES; ++l) a |= m[l]; return a == 0; }
@SINCOS@
static inline double symosc_sin1(double x) { double s, c; symosc_sincos(x, &s, &c); return s; }
static inline double symosc_cos1(double x) { double s, c; symosc_sincos(x, &s, &c); return c; }
/* SIMD form of symosc_sincos: the same operations on every lane. */
static inline void symosc_vsincos(V x, V* s, V* c) {
  int large = 0;
  for (int l = 0; l < SYMOSC_LANES; ++l) large |= !(fabs(x[l]) <= SYMOSC_TRIG_LIMIT);
  if (large) {
    for (int l = 0; l < SYMOSC_LANES; ++l) { double a, b; symosc_sincos(x[l], &a, &b); (*s)[l] = a; (*c)[l] = b; }
    return;
  }
  {
    SYMOSC_TRIG_BODY(V, x)
    const VI q = __builtin_convertvector(k, VI);
    const VI swap = (q & 1) != 0;
    const VI sign = ((VI){0}) + (long)(-0x7fffffffffffffffL - 1);
    *s = (V)((VI)VSEL(swap, ck, sk) ^ (((q & 2) != 0) & sign));
    *c = (V)((VI)VSEL(swap, sk, ck) ^ ((((q + 1) & 2) != 0) & sign));
  }
}
#ifndef CASADI_SYMBOL_EXPORT
#define CASADI_SYMBOL_EXPORT __attribute__((visibility("default")))
#endif
#define VST(p, o, v) do { for (int l_ = 0; l_ < SYMOSC_LANES; ++l_) p[l_][o] = (v)[l_]; } while (0)
#define LANE1(name, expr) static inline V name(V x) { V r; for (int l = 0; l < SYMOSC_LANES; ++l) { double a = x[l]; r[l] = (expr); } return r; }
#define LANE2(name, expr) static inline V name(V x, V y) { V r; for (int l = 0; l < SYMOSC_LANES; ++l) { double a = x[l], b = y[l]; r[l] = (expr); } return r; }
"""

_DRIVER = r"""
typedef struct {
  symosc_block fn; long start, stop;
  const double* const* in; const long* st; double* const* out; const long* ot;
} symosc_job;

static void* symosc_run(void* arg) {
  symosc_job* job = (symosc_job*)arg;
  long idx[SYMOSC_LANES];
  for (long s = job->start; s < job->stop; s += SYMOSC_LANES) {
    for (int l = 0; l < SYMOSC_LANES; ++l) idx[l] = s + l < job->stop ? s + l : job->stop - 1;
    job->fn(job->in, job->st, job->out, job->ot, idx);
  }
  return 0;
}

CASADI_SYMBOL_EXPORT int @PREFIX@_batch_lanes(void) { return SYMOSC_LANES; }

CASADI_SYMBOL_EXPORT int @PREFIX@_batch_eval(int f, long n, const double** in, const long* in_strides,
                                            double** out, const long* out_strides, int threads) {
  static const symosc_block table[] = { @TABLE@ };
  if (f < 0 || f >= (int)(sizeof(table) / sizeof(table[0]))) return -1;
  if (n <= 0) return 0;
  if (threads < 1) threads = 1;
  if (threads > 64) threads = 64;
  long blocks = (n + SYMOSC_LANES - 1) / SYMOSC_LANES;
  if (threads > blocks) threads = (int)blocks;
  long per = (blocks + threads - 1) / threads * SYMOSC_LANES;
  symosc_job jobs[64];
  pthread_t ids[64];
  int started[64] = {0};
  for (int t = 0; t < threads; ++t) {
    long start = t * per, stop = start + per < n ? start + per : n;
    symosc_job job = {table[f], start, stop, (const double* const*)in, in_strides, (double* const*)out, out_strides};
    jobs[t] = job;
  }
  /* a thread that cannot be started runs its share here */
  for (int t = 1; t < threads; ++t)
    if (pthread_create(&ids[t], 0, symosc_run, &jobs[t]) == 0) started[t] = 1; else symosc_run(&jobs[t]);
  symosc_run(&jobs[0]);
  for (int t = 1; t < threads; ++t) if (started[t]) pthread_join(ids[t], 0);
  return 0;
}
"""


def _constant(value: float) -> str:
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    return repr(float(value))


#: Batch kernels are emitted as parts of this many instructions: the vector values that
#: cross parts live in a stack array, which keeps GCC's register allocation local.
BATCH_PART_SIZE = 400


def _vector_expression(op: int, operands: list[str], helpers: set, name: str) -> str:
    a, b = operands[0], operands[-1]
    if op in _BINARY:
        return _BINARY[op].format(a=a, b=b)
    if op in _UNARY:
        return _UNARY[op].format(a=a)
    if op in _MASKED:
        return _MASKED[op].format(a=a, b=b)
    if op in _LANE:
        helper, arity, _ = _LANE[op]
        helpers.add(op)
        return f"{helper}(" + ", ".join(operands[:arity]) + ")"
    raise NotImplementedError(f"{name}: CasADi operation {op} has no batch form")


def function_block(function: ca.Function, name: str, helpers: set, dag: Dag, status: int) -> list[str]:
    """C lines of ``static void <name>(...)`` (one block of SYMOSC_LANES states) and of
    the part functions it calls.

    The block gathers every input entry into ``x[]`` (and sin/cos of joint angles into
    ``trig[]``, one sincos per lane), runs the parts, which leave the outputs in ``y[]``,
    applies the non-finite guard lane by lane (:func:`~symosc.codegen.guard.batch_guard_lines`,
    ``status``: the index of the status output) and scatters ``y[]``. ``dag`` is
    :func:`~symosc.codegen.emit.build_dag` of ``function``.
    """
    nodes, outputs = dag
    n_in = function.n_in()
    in_offset = [0]
    for i in range(n_in):
        in_offset.append(in_offset[-1] + function.nnz_in(i))
    in_rows = [function.size1_in(i) for i in range(n_in)]
    out_rows = [function.size1_out(j) for j in range(function.n_out())]
    trig: dict = {}  # (input, nz) -> index into trig[] (sin at 2k, cos at 2k + 1)
    order = []
    for index, node in enumerate(nodes):
        if node.op in (ca.OP_INPUT, ca.OP_CONST):
            continue
        if node.op in (ca.OP_SIN, ca.OP_COS) and nodes[node.args[0]].op == ca.OP_INPUT:
            trig.setdefault(nodes[node.args[0]].leaf, len(trig))
            continue
        order.append(index)
    parts = Parts(nodes, order, BATCH_PART_SIZE, outputs)

    def ref(index: int, here: int) -> str:
        node = nodes[index]
        if node.op == ca.OP_INPUT:
            return f"x[{in_offset[node.leaf[0]] + node.leaf[1]}]"
        if node.op == ca.OP_CONST:
            return f"VSET({_constant(node.leaf)})"
        if node.op in (ca.OP_SIN, ca.OP_COS) and index not in parts.part:
            return f"trig[{2 * trig[nodes[node.args[0]].leaf] + (node.op == ca.OP_COS)}]"
        return parts.local(index, here)

    def write(target: tuple, value: str) -> str:
        return f"  y[{target[0]}] = {value};"

    lines = []
    for k, chunk in enumerate(parts.chunks):
        lines.append(f"static void {name}_part{k}(const V* x, const V* trig, V* m, V* y) {{")
        lines.append("  (void)x; (void)trig; (void)m; (void)y;")
        for index in chunk:
            node = nodes[index]
            expression = _vector_expression(node.op, [ref(a, k) for a in node.args], helpers, function.name())
            lines.append(f"  const V t{index} = {expression};")
            lines += parts.stores(index, write)
        lines.append("}")
    lines.append(f"static void {name}(const double* const* in, const long* st, double* const* out, const long* ot,"
                 " const long* idx) {")
    lines.append(f"  V x[{in_offset[-1] + 1}], trig[{2 * len(trig) + 1}], m[{len(parts.crossing) + 1}], "
                 f"y[{len(outputs) + 1}];")
    for i in range(n_in):
        lines.append(f"  {{ const double* p[SYMOSC_LANES]; for (int l = 0; l < SYMOSC_LANES; ++l) p[l] = in[{i}] + idx[l] * st[{3 * i}];")
        lines.append(f"    const long r = st[{3 * i + 1}], c = st[{3 * i + 2}];")
        for nz in range(function.nnz_in(i)):
            lines.append(f"    x[{in_offset[i] + nz}] = VLD(p, {nz % in_rows[i]}*r + {nz // in_rows[i]}*c);")
        lines.append("  }")
    for (i, nz), k in trig.items():
        lines.append(f"  symosc_vsincos(x[{in_offset[i] + nz}], &trig[{2 * k}], &trig[{2 * k + 1}]);")
    lines += [f"  {name}_part{k}(x, trig, m, y);" for k in range(len(parts.chunks))]
    lines += parts.leftover_stores(ref, write)  # outputs that are inputs, constants or trig
    status_slot = next(slot for slot, (out, nz, _) in enumerate(outputs) if out == status and nz == 0)
    lines += batch_guard_lines(in_offset[-1], status_slot, len(outputs))
    for j in range(function.n_out()):
        lines.append(f"  {{ double* p[SYMOSC_LANES]; for (int l = 0; l < SYMOSC_LANES; ++l) p[l] = out[{j}] + idx[l] * ot[{3 * j}];")
        lines.append(f"    const long r = ot[{3 * j + 1}], c = ot[{3 * j + 2}];")
        for slot, (out, nz, _) in enumerate(outputs):
            if out == j:
                lines.append(f"    VST(p, {nz % out_rows[j]}*r + {nz // out_rows[j]}*c, y[{slot}]);")
        lines.append("  }")
    lines.append("}")
    return lines


def render_batch(spec: ControllerSpec, spec_sha256: str, header: str, dags: list[Dag]) -> tuple[str, bool]:
    """The batch section of ``<prefix>.c`` for ``spec`` (deterministic), and whether it
    needs the single-call functions (compiled in too when ``SYMOSC_BATCH`` is defined).

    ``header`` is a comment opening the section; ``dags`` the
    :func:`~symosc.codegen.emit.build_dag` of each function of ``spec``. Functions with an
    operation that has no lane form are evaluated state by state through the single-call
    C function.
    """
    helpers: set = set()
    bodies, table, fallback = [], [], False
    for index, (spec_function, dag) in enumerate(zip(spec.functions, dags)):
        function = spec_function.function
        name = f"symosc_block{index}"
        try:
            bodies += function_block(function, name, helpers, dag, status_index(spec_function)) + [""]
        except NotImplementedError:
            fallback = True
            bodies += _fallback_block(function, spec_function.name, name) + [""]
        table.append(name)
    parts = [header, _PRELUDE.replace("@SINCOS@", SINCOS_C)]
    if not fallback:
        parts.append(f'CASADI_SYMBOL_EXPORT const char* {spec.prefix}_spec_sha256(void) {{ return "{spec_sha256}"; }}')
    used = sorted({_LANE[op][0]: op for op in helpers}.items())
    for helper, op in used:
        _, arity, expr = _LANE[op]
        parts.append(f"LANE{arity}({helper}, {expr})")
    parts.append("\n".join(bodies))
    parts.append(_DRIVER.replace("@PREFIX@", spec.prefix).replace("@TABLE@", ", ".join(table)))
    return "\n".join(parts), fallback


def _fallback_block(function: ca.Function, c_name: str, name: str) -> list[str]:
    """A block evaluated lane by lane through the single-call function ``c_name``."""
    n_in, n_out = function.n_in(), function.n_out()
    lines = [f"static void {name}(const double* const* in, const long* st, double* const* out, const long* ot,"
             " const long* idx) {",
             f"  casadi_real w[{c_name}_SZ_W + 1], buf[{sum(function.nnz_in(i) for i in range(n_in)) + sum(function.nnz_out(j) for j in range(n_out)) + 1}];",
             f"  casadi_int iw[{c_name}_SZ_IW + 1];",
             f"  const casadi_real* arg[{c_name}_SZ_ARG + 1]; casadi_real* res[{c_name}_SZ_RES + 1];",
             "  for (int l = 0; l < SYMOSC_LANES; ++l) {", "    long k = 0;"]
    for i in range(n_in):
        rows, cols = function.size1_in(i), function.size2_in(i)
        lines += [f"    arg[{i}] = buf + k;",
                  f"    for (long c = 0; c < {cols}; ++c) for (long r = 0; r < {rows}; ++r)"
                  f" buf[k++] = in[{i}][idx[l] * st[{3 * i}] + r * st[{3 * i + 1}] + c * st[{3 * i + 2}]];"]
    for j in range(n_out):
        lines += [f"    res[{j}] = buf + k; k += {function.nnz_out(j)};"]
    lines.append(f"    {c_name}(arg, res, iw, w, 0);")
    for j in range(n_out):
        rows, cols = function.size1_out(j), function.size2_out(j)
        lines += [f"    for (long c = 0, m = 0; c < {cols}; ++c) for (long r = 0; r < {rows}; ++r, ++m)"
                  f" out[{j}][idx[l] * ot[{3 * j}] + r * ot[{3 * j + 1}] + c * ot[{3 * j + 2}]] = res[{j}][m];"]
    lines += ["  }", "}"]
    return lines
