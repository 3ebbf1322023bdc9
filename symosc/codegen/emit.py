"""Scalar C bodies of SX functions from their instruction DAG.

:func:`scalar_body` writes the body of CasADi's ``static int casadi_fK(arg, res, iw, w,
mem)`` for one function: one ``const casadi_real`` per instruction in CasADi's order,
inputs and constants read where they are used (no copies into work variables), each
output written as soon as it is known. (A greedy register-pressure reordering was tried
and was 2-10 % slower than CasADi's depth-first order: GCC does better on it.)
Operations are CasADi's (same operands, same order), so results equal CasADi's own C
bit for bit;
``fmax``/``fmin`` are inlined with x86 glibc's semantics (the non-NaN operand, else
``x > y ? x : y``), and sin/cos come from :data:`SINCOS_C` (one reduction for both), as
in the batch kernels, so single calls and batches agree bit for bit. :class:`Parts`
(large functions as a chain of part functions) is shared with the batch kernels.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca


@dataclass
class Node:
    """One instruction: ``op`` on operand nodes ``args`` (ids), or a leaf.

    Attributes:
        op: CasADi operation code.
        args: operand node ids (compute nodes) or leaves.
        leaf: for OP_INPUT (input, nz); for OP_CONST the value; else None.
    """

    op: int
    args: tuple
    leaf: object = None


#: What :func:`build_dag` returns: the nodes, and the outputs as (output, nz, node id).
Dag = tuple[list[Node], list[tuple[int, int, int]]]


def build_dag(function: ca.Function) -> Dag:
    """Nodes of ``function`` in CasADi's order, and its outputs (output, nz, node id).

    Built once per function by :func:`symosc.codegen.render.render` and shared by the
    single-call bodies and the batch kernels."""
    nodes: list[Node] = []
    slot: dict[int, int] = {}  # work slot -> node currently held
    outputs = []
    for k in range(function.n_instructions()):
        op = function.instruction_id(k)
        args = function.instruction_input(k)
        res = function.instruction_output(k)
        if op == ca.OP_OUTPUT:
            outputs.append((res[0], res[1], slot[args[0]]))
            continue
        if op == ca.OP_INPUT:
            node = Node(op, (), (args[0], args[1]))
        elif op == ca.OP_CONST:
            node = Node(op, (), float(function.instruction_constant(k)))
        else:
            node = Node(op, tuple(slot[a] for a in args))
        slot[res[0]] = len(nodes)
        nodes.append(node)
    return nodes, outputs


_SCALAR = {
    ca.OP_ASSIGN: "{a}", ca.OP_ADD: "{a}+{b}", ca.OP_SUB: "{a}-{b}", ca.OP_MUL: "{a}*{b}", ca.OP_DIV: "{a}/{b}",
    ca.OP_NEG: "-{a}", ca.OP_SQ: "{a}*{a}", ca.OP_TWICE: "2.*{a}", ca.OP_INV: "1./{a}",
    ca.OP_EXP: "exp({a})", ca.OP_LOG: "log({a})", ca.OP_SQRT: "sqrt({a})", ca.OP_SIN: "sin({a})",
    ca.OP_COS: "cos({a})", ca.OP_TAN: "tan({a})", ca.OP_ASIN: "asin({a})", ca.OP_ACOS: "acos({a})",
    ca.OP_ATAN: "atan({a})", ca.OP_LT: "{a}<{b}", ca.OP_LE: "{a}<={b}", ca.OP_EQ: "{a}=={b}",
    ca.OP_NE: "{a}!={b}", ca.OP_NOT: "!{a}", ca.OP_AND: "{a}&&{b}", ca.OP_OR: "{a}||{b}",
    ca.OP_FLOOR: "floor({a})", ca.OP_CEIL: "ceil({a})", ca.OP_FMOD: "fmod({a},{b})", ca.OP_FABS: "fabs({a})",
    ca.OP_SIGN: "({a}<0 ? -1 : {a}>0 ? 1 : {a})", ca.OP_COPYSIGN: "copysign({a},{b})",
    ca.OP_IF_ELSE_ZERO: "({a} ? {b} : 0)", ca.OP_ERF: "erf({a})",
    ca.OP_FMIN: "({a}<{b} || {b}!={b} ? {a} : {b})", ca.OP_FMAX: "({a}>{b} || {b}!={b} ? {a} : {b})",
    ca.OP_SINH: "sinh({a})", ca.OP_COSH: "cosh({a})", ca.OP_TANH: "tanh({a})", ca.OP_ASINH: "asinh({a})",
    ca.OP_ACOSH: "acosh({a})", ca.OP_ATANH: "atanh({a})", ca.OP_ATAN2: "atan2({a},{b})",
    ca.OP_HYPOT: "hypot({a},{b})", ca.OP_LOG1P: "log1p({a})", ca.OP_EXPM1: "expm1({a})",
    ca.OP_POW: "pow({a},{b})", ca.OP_CONSTPOW: "pow({a},{b})",
}


#: sin and cos with one range reduction in plain IEEE arithmetic (no libm call, no FMA),
#: shared by the single-call code and the batch kernels (whose SIMD form,
#: ``symosc_vsincos``, runs the same operations lane-wise), so both give the same bits:
#: fdlibm's kernels (__kernel_sin, __kernel_cos with a zero tail) after a 3-term
#: Cody-Waite reduction by π/2; within 1 ulp of glibc on |x| ≤ 20 (4·10⁶ points).
#: |x| > 1e5 rad, inf and NaN go to libm.
SINCOS_C = r"""#ifndef SYMOSC_SINCOS_DEFINED
#define SYMOSC_SINCOS_DEFINED
#define SYMOSC_TRIG_LIMIT 1e5
#define SYMOSC_TRIG_BODY(T, x) \
  const T k = (x * 6.36619772367581382433e-01 + 6755399441055744.0) - 6755399441055744.0; \
  const T r = ((x - k * 1.57079632673412561417e+00) - k * 6.07710050630396597660e-11) - k * 2.02226624871116645580e-21; \
  const T z = r * r; \
  const T sk = r + (z * r) * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (-1.98412698298579493134e-04 \
    + z * (2.75573137070700676789e-06 + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10))))); \
  const T pc = z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 \
    + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11))))); \
  const T hz = 0.5 * z; \
  const T w = 1.0 - hz; \
  const T ck = w + (((1.0 - w) - hz) + z * pc);
static inline void symosc_sincos(double x, double* s, double* c) {
  if (!(fabs(x) <= SYMOSC_TRIG_LIMIT)) { *s = sin(x); *c = cos(x); return; }
  {
    SYMOSC_TRIG_BODY(double, x)
    const long q = (long)k;
    double sv = (q & 1) ? ck : sk, cv = (q & 1) ? sk : ck;
    if (q & 2) sv = -sv;
    if ((q + 1) & 2) cv = -cv;
    *s = sv;
    *c = cv;
  }
}
#endif
"""


def compute_count(dag: Dag) -> int:
    """Number of compute nodes (not inputs or constants) of a :func:`build_dag` DAG."""
    return sum(1 for node in dag[0] if node.op not in (ca.OP_INPUT, ca.OP_CONST))


def supported(nodes: list[Node]) -> bool:
    """True when every instruction (the nodes of :func:`build_dag`) has a scalar form here."""
    known = set(_SCALAR) | {ca.OP_INPUT, ca.OP_CONST}
    return all(node.op in known for node in nodes)


def literal(value: float) -> str:
    """A double as C text (parenthesised when negative; NaN and ±inf as expressions)."""
    if math.isnan(value):
        return "(0./0.)"
    if math.isinf(value):
        return "(1./0.)" if value > 0 else "(-1./0.)"
    text = repr(float(value))
    return f"({text})" if text.startswith("-") else text


def replace_bodies(body: str, functions: list, lane_bodies: dict | None = None) -> str:
    """CasADi's generated C with each ``casadi_fK`` body re-emitted by :func:`scalar_body`.

    ``functions``: (C name, ca.Function, its :func:`build_dag`) triples; CasADi's wrapper
    ``<name>(...)`` says which ``casadi_fK`` implements each. Functions with an operation
    outside :data:`_SCALAR` keep CasADi's body. ``lane_bodies``: C name → (helpers,
    lines) of a 2-lane body (:mod:`symosc.codegen.lanes`) used instead.
    """
    import re

    from symosc.codegen.lanes import VECTOR_C

    lane_bodies = lane_bodies or {}
    first = True
    for name, function, dag in functions:
        match = re.search(r"int " + re.escape(name) + r"\(const casadi_real\*\* arg[^{]*\{\s*return (casadi_f\d+)\(", body)
        if match is None or not supported(dag[0]):
            continue
        head = f"static int {match.group(1)}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{"
        begin = body.index(head)
        start = begin + len(head)
        end = body.index("\n}\n", start)
        helpers, lines = lane_bodies[name] if name in lane_bodies else scalar_body(function, dag)
        prefix = "\n".join(helpers) + "\n\n" if helpers else ""
        if first:
            prefix = SINCOS_C + "\n" + (VECTOR_C + "\n" if lane_bodies else "") + prefix
            first = False
        body = body[:begin] + prefix + head + "\n" + "\n".join(lines) + body[end:]
    return body


#: Functions with more instructions than this are emitted as a chain of parts of
#: PART_SIZE instructions (values crossing parts go through a stack array): GCC allocates
#: registers better in the smaller functions (17-DOF OSC: -12 % with 300, -5 % more with
#: 150; Panda's 3.4 k-instruction torque: +5 %, so it stays whole).
SPLIT_ABOVE = 6000
PART_SIZE = 150


class Parts:
    """Compute nodes emitted as consecutive parts (C functions) of ``size`` nodes; values
    used by a later part cross through a stack array ``m[]``. Shared by the single-call
    bodies, the batch kernels and the 2-lane bodies (whose nodes are units, by id).

    Attributes:
        chunks: the node ids of each part, in order.
        part: node id → its part.
        crossing: node id → its slot in ``m[]``, for values used by a later part.
        targets: node id → the outputs it is written to, (slot in ``outputs``, output,
            nz) triples; :meth:`stores` pops them as they are written.
    """

    def __init__(self, nodes: list[Node] | dict[int, Node], order: list[int], size: int,
                 outputs: list[tuple[int, int, int]]):
        self.chunks = [order[k * size:(k + 1) * size] for k in range((len(order) + size - 1) // size)]
        self.part = {index: k // size for k, index in enumerate(order)}
        self.crossing: dict[int, int] = {}
        for index in order:
            for a in nodes[index].args:
                if a in self.part and self.part[a] != self.part[index]:
                    self.crossing.setdefault(a, len(self.crossing))
        self.targets: dict[int, list] = {}
        for slot, (out, nz, index) in enumerate(outputs):
            self.targets.setdefault(index, []).append((slot, out, nz))

    def local(self, index: int, here: int) -> str:
        """How part ``here`` reads compute node ``index``: ``t<index>`` or its ``m[]`` slot."""
        return f"t{index}" if self.part[index] == here else f"m[{self.crossing[index]}]"

    def stores(self, index: int, write) -> list[str]:
        """Lines after ``t<index>`` is computed: its ``m[]`` slot if it crosses parts, then
        ``write(target, "t<index>")`` for each output it is written to."""
        lines = [f"  m[{self.crossing[index]}] = t{index};"] if index in self.crossing else []
        return lines + [write(target, f"t{index}") for target in self.targets.pop(index, [])]

    def leftover_stores(self, ref, write) -> list[str]:
        """Lines writing the outputs no part computed (inputs, constants, ...):
        ``write(target, ref(index, -1))``."""
        return [write(target, ref(index, -1)) for index, targets in sorted(self.targets.items()) for target in targets]


def write_output(target: tuple, value: str) -> str:
    """The line storing ``value`` into output nonzero ``target`` ((slot, output, nz) of
    :attr:`Parts.targets`) of a single-call body, if the caller asked for that output."""
    _, out, nz = target
    return f"  if (r{out}) r{out}[{nz}] = {value};"


def scalar_statement(index: int, node: Node, operands: list[str], trig: dict) -> list[str]:
    """C lines computing ``const casadi_real t<index>`` from its operands' C text; sin and
    cos share one :data:`SINCOS_C` call per argument node (cached in ``trig``, per part)."""
    lines = []
    if node.op in (ca.OP_SIN, ca.OP_COS):
        pair = trig.get(node.args[0])
        if pair is None:
            pair = trig[node.args[0]] = f"sc{index}"
            lines.append(f"  casadi_real {pair}[2]; symosc_sincos({operands[0]}, {pair}, {pair} + 1);")
        expression = f"{pair}[{int(node.op == ca.OP_COS)}]"
    else:
        expression = _SCALAR[node.op].format(a=operands[0], b=operands[-1])
    return lines + [f"  const casadi_real t{index} = {expression};"]


def body_frame(name: str, nnz_in: list[int], n_out: int, statements, chunks: list, stacks: list,
               qualifier: str = "static") -> tuple[list[str], list[str]]:
    """(helper functions, body lines) around the statements of a ``casadi_fK`` body.

    The body points ``x<i>`` at each input (a zero array when absent) and ``r<j>`` at each
    output, then holds ``statements(chunk, 0)`` of a single chunk, or calls one part
    function ``symosc_<name>_part<k>`` per chunk (``qualifier`` void, with the stack
    arrays ``stacks``, (C type, name, size) triples, shared between the parts). The
    caller appends the remaining stores and ``return 0;``.
    """
    n_in = len(nnz_in)
    body = [f"  static const casadi_real zero[{max(list(nnz_in) + [1])}] = {{0}};"]
    body += [f"  const casadi_real* x{i} = arg[{i}] ? arg[{i}] : zero;" for i in range(n_in)]
    body += [f"  casadi_real* r{j} = res[{j}];" for j in range(n_out)]
    body.append("  (void)iw; (void)w; (void)mem;")
    helpers: list[str] = []
    if len(chunks) == 1 and not stacks:
        return helpers, body + statements(chunks[0], 0)
    parameters = ", ".join([f"const casadi_real* x{i}" for i in range(n_in)] + [f"casadi_real* r{j}" for j in range(n_out)]
                           + [f"{kind}* {array}" for kind, array, _ in stacks])
    arguments = ", ".join([f"x{i}" for i in range(n_in)] + [f"r{j}" for j in range(n_out)] + [a for _, a, _ in stacks])
    body += [f"  {kind} {array}[{size + 1}];" for kind, array, size in stacks]
    names = [f"x{i}" for i in range(n_in)] + [f"r{j}" for j in range(n_out)] + [a for _, a, _ in stacks]
    for k, chunk in enumerate(chunks):
        lines = statements(chunk, k)
        text = "\n".join(lines)
        unused = [n for n in names if not re.search(r"\b" + n + r"\b", text)]  # -Wextra: unused parameter
        helpers.append(f"{qualifier} void symosc_{name}_part{k}({parameters}) {{")
        if unused:
            helpers.append("  " + " ".join(f"(void){n};" for n in unused))
        helpers += lines
        helpers.append("}")
        body.append(f"  symosc_{name}_part{k}({arguments});")
    return helpers, body


def scalar_body(function: ca.Function, dag: Dag) -> tuple[list[str], list[str]]:
    """(helper functions, body lines) of CasADi's ``casadi_fK`` for ``function``.

    The body (between the braces) reads the inputs in place, computes one ``const
    casadi_real`` per instruction in CasADi's order and writes each output when known;
    above :data:`SPLIT_ABOVE` instructions it calls ``static`` part functions instead.
    ``dag`` is :func:`build_dag` of ``function``.
    """
    nodes, outputs = dag
    order = [i for i, n in enumerate(nodes) if n.op not in (ca.OP_INPUT, ca.OP_CONST)]
    split = len(order) > SPLIT_ABOVE
    parts = Parts(nodes, order, PART_SIZE if split else max(len(order), 1), outputs)

    def ref(index: int, here: int) -> str:
        node = nodes[index]
        if node.op == ca.OP_INPUT:
            return f"x{node.leaf[0]}[{node.leaf[1]}]"
        if node.op == ca.OP_CONST:
            return literal(node.leaf)
        return parts.local(index, here)

    def statements(indices: list[int], here: int) -> list[str]:
        lines = []
        trig: dict[int, str] = {}  # argument node -> name of its sincos pair in this part
        for index in indices:
            node = nodes[index]
            lines += scalar_statement(index, node, [ref(a, here) for a in node.args], trig)
            lines += parts.stores(index, write_output)
        return lines

    n_in = function.n_in()
    helpers, body = body_frame(function.name(), [function.nnz_in(i) for i in range(n_in)], function.n_out(),
                               statements, parts.chunks if split else [order],
                               [("casadi_real", "m", len(parts.crossing))] if split else [])
    body += parts.leftover_stores(ref, write_output)  # outputs that are inputs or constants
    body.append("  return 0;")
    return helpers, body
