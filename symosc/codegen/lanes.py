"""2-lane C bodies: the mirrored subtrees of a lock-step build computed as one stream.

A :class:`~symosc.controllers.spec.LaneFunction` holds two isomorphic subgraphs (the
left and right arm's recursions, :mod:`symosc.symbolic.lanes`). :func:`pair_nodes`
matches them from their seeds (corresponding inputs and constants) upwards: a node of
lane 0 pairs with the node of lane 1 that has the same operation on the partners of its
lane-0 operands and the same other operands. :func:`lane_body` then emits each pair as
one operation on a 2-lane vector (GCC/clang vector extensions: SSE2 on x86-64, NEON on
aarch64), and everything else as :mod:`symosc.codegen.emit` does. Per lane the
arithmetic is the same IEEE operations on the same operands as the scalar code, so
results are equal bit for bit. Nodes that depend on lane parameters only (products of
body constants) are evaluated here, in IEEE double arithmetic as the C code would; the
batch kernels are generated from the same folded DAG (:func:`lane_code`).

Seeds can also be computed values (interior seeds,
:attr:`~symosc.controllers.spec.LaneFunction.interior`): two
task levels' inertias, whose dampings (:mod:`symosc.damping`, chains of square roots,
divisions, clamps and comparisons) then pair from there upwards. Square roots, fabs,
fmax/fmin and comparisons have 2-lane forms through bit masks (:data:`_MASKED`), with the
scalar forms' bits, NaN and signed zeros included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from symosc.codegen.emit import (
    _SCALAR, Dag, Node, Parts, body_frame, build_dag, literal, scalar_statement, supported, write_output,
)

#: Operations a pair is computed with, as C on ``symosc_v2`` (sin and cos: per lane),
#: through the macros of :data:`VECTOR_C`.
_VECTOR = {
    ca.OP_ASSIGN: "{a}", ca.OP_ADD: "SYMOSC_V2_ADD({a}, {b})", ca.OP_SUB: "SYMOSC_V2_SUB({a}, {b})",
    ca.OP_MUL: "SYMOSC_V2_MUL({a}, {b})", ca.OP_DIV: "SYMOSC_V2_DIV({a}, {b})", ca.OP_NEG: "SYMOSC_V2_NEG({a})",
    ca.OP_SQ: "SYMOSC_V2_MUL({a}, {a})", ca.OP_TWICE: "SYMOSC_V2_MUL(SYMOSC_V2_ALL(2.), {a})",
    ca.OP_INV: "SYMOSC_V2_DIV(SYMOSC_V2_ALL(1.), {a})",
}
_TRIG = (ca.OP_SIN, ca.OP_COS)
#: Operations a pair is computed with through bit masks and the square root (the
#: damping's Jacobi rotations and clamps, :mod:`symosc.damping`), each the same bits per
#: lane as its scalar form in :data:`symosc.codegen.emit._SCALAR`: fmax/fmin keep the
#: first operand when the second is NaN, a comparison gives 1.0 or 0.0. Operands equal in
#: both lanes are passed as a full vector (``SYMOSC_V2_SET``), never as a scalar.
_MASKED = {
    ca.OP_SQRT: "SYMOSC_V2_SQRT({a})", ca.OP_FABS: "SYMOSC_V2_FABS({a})",
    ca.OP_FMAX: "SYMOSC_V2_FMAX({a}, {b})", ca.OP_FMIN: "SYMOSC_V2_FMIN({a}, {b})",
    ca.OP_LE: "SYMOSC_V2_LE({a}, {b})", ca.OP_LT: "SYMOSC_V2_LT({a}, {b})",
}

#: Evaluation of parameter-only nodes (Python floats are IEEE doubles, as in C).
_FOLD = {
    ca.OP_ASSIGN: lambda a, b: a, ca.OP_ADD: lambda a, b: a + b, ca.OP_SUB: lambda a, b: a - b,
    ca.OP_MUL: lambda a, b: a * b, ca.OP_NEG: lambda a, b: -a, ca.OP_SQ: lambda a, b: a * a,
    ca.OP_TWICE: lambda a, b: 2.0 * a, ca.OP_DIV: lambda a, b: a / b, ca.OP_INV: lambda a, b: 1.0 / a,
    ca.OP_SQRT: lambda a, b: math.sqrt(a),
}

#: The 2-lane type and its operations, defined once per C file: a GNU vector (GCC,
#: clang: one SSE2/NEON instruction per operation), or, for other compilers and with
#: ``-DSYMOSC_NO_V2``, a struct of two doubles with the same operations lane by lane
#: (plain C99, same bits).
VECTOR_C = r"""#ifndef SYMOSC_V2_DEFINED
#define SYMOSC_V2_DEFINED
#if (defined(__GNUC__) || defined(__clang__)) && !defined(SYMOSC_NO_V2)
typedef double symosc_v2 __attribute__((vector_size(16)));
#define SYMOSC_V2_SET(a, b) ((symosc_v2){a, b})
#define SYMOSC_V2_ALL(a) (a)
#define SYMOSC_V2_LANE(x, k) ((x)[k])
#define SYMOSC_V2_ADD(a, b) ((a) + (b))
#define SYMOSC_V2_SUB(a, b) ((a) - (b))
#define SYMOSC_V2_MUL(a, b) ((a) * (b))
#define SYMOSC_V2_DIV(a, b) ((a) / (b))
#define SYMOSC_V2_NEG(a) (-(a))
typedef long long symosc_v2i __attribute__((vector_size(16)));
#define SYMOSC_V2_BITS(a) ((symosc_v2i)(a))
#define SYMOSC_V2_SELECT(m, a, b) ((symosc_v2)(((m) & SYMOSC_V2_BITS(a)) | (~(m) & SYMOSC_V2_BITS(b))))
#define SYMOSC_V2_FMAX(a, b) SYMOSC_V2_SELECT((symosc_v2i)((a) > (b)) | (symosc_v2i)((b) != (b)), a, b)
#define SYMOSC_V2_FMIN(a, b) SYMOSC_V2_SELECT((symosc_v2i)((a) < (b)) | (symosc_v2i)((b) != (b)), a, b)
#define SYMOSC_V2_FABS(a) ((symosc_v2)(SYMOSC_V2_BITS(a) & (symosc_v2i){0x7fffffffffffffffLL, 0x7fffffffffffffffLL}))
#define SYMOSC_V2_LE(a, b) ((symosc_v2)((symosc_v2i)((a) <= (b)) & SYMOSC_V2_BITS(((symosc_v2){1., 1.}))))
#define SYMOSC_V2_LT(a, b) ((symosc_v2)((symosc_v2i)((a) < (b)) & SYMOSC_V2_BITS(((symosc_v2){1., 1.}))))
#if defined(__SSE2__)
#include <emmintrin.h>
#define SYMOSC_V2_SQRT(a) ((symosc_v2)_mm_sqrt_pd((__m128d)(a)))
#elif defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>
#define SYMOSC_V2_SQRT(a) ((symosc_v2)vsqrtq_f64((float64x2_t)(a)))
#else
#define SYMOSC_V2_SQRT(a) ((symosc_v2){sqrt((a)[0]), sqrt((a)[1])})
#endif
#define SYMOSC_NOINLINE __attribute__((noinline))
#else
#if defined(_MSC_VER)
#define SYMOSC_INLINE __inline
#else
#define SYMOSC_INLINE inline
#endif
typedef struct { double lane[2]; } symosc_v2;
static SYMOSC_INLINE symosc_v2 symosc_v2_set(double a, double b) { symosc_v2 r; r.lane[0] = a; r.lane[1] = b; return r; }
#define SYMOSC_V2_OP(name, op) static SYMOSC_INLINE symosc_v2 name(symosc_v2 a, symosc_v2 b) \
  { return symosc_v2_set(a.lane[0] op b.lane[0], a.lane[1] op b.lane[1]); }
SYMOSC_V2_OP(symosc_v2_add, +)
SYMOSC_V2_OP(symosc_v2_sub, -)
SYMOSC_V2_OP(symosc_v2_mul, *)
SYMOSC_V2_OP(symosc_v2_div, /)
static SYMOSC_INLINE symosc_v2 symosc_v2_neg(symosc_v2 a) { return symosc_v2_set(-a.lane[0], -a.lane[1]); }
#define SYMOSC_V2_LANEWISE(name, x) static SYMOSC_INLINE symosc_v2 name(symosc_v2 a, symosc_v2 b) \
  { double r[2]; int k; for (k = 0; k < 2; ++k) { const double a_ = a.lane[k], b_ = b.lane[k]; (void)b_; r[k] = (x); } \
    return symosc_v2_set(r[0], r[1]); }
SYMOSC_V2_LANEWISE(symosc_v2_fmax, a_ > b_ || b_ != b_ ? a_ : b_)
SYMOSC_V2_LANEWISE(symosc_v2_fmin, a_ < b_ || b_ != b_ ? a_ : b_)
SYMOSC_V2_LANEWISE(symosc_v2_le, a_ <= b_)
SYMOSC_V2_LANEWISE(symosc_v2_lt, a_ < b_)
SYMOSC_V2_LANEWISE(symosc_v2_fabs, fabs(a_))
SYMOSC_V2_LANEWISE(symosc_v2_sqrt, sqrt(a_))
#define SYMOSC_V2_SET(a, b) symosc_v2_set(a, b)
#define SYMOSC_V2_ALL(a) symosc_v2_set(a, a)
#define SYMOSC_V2_LANE(x, k) ((x).lane[k])
#define SYMOSC_V2_ADD(a, b) symosc_v2_add(a, b)
#define SYMOSC_V2_SUB(a, b) symosc_v2_sub(a, b)
#define SYMOSC_V2_MUL(a, b) symosc_v2_mul(a, b)
#define SYMOSC_V2_DIV(a, b) symosc_v2_div(a, b)
#define SYMOSC_V2_NEG(a) symosc_v2_neg(a)
#define SYMOSC_V2_FMAX(a, b) symosc_v2_fmax(a, b)
#define SYMOSC_V2_FMIN(a, b) symosc_v2_fmin(a, b)
#define SYMOSC_V2_LE(a, b) symosc_v2_le(a, b)
#define SYMOSC_V2_LT(a, b) symosc_v2_lt(a, b)
#define SYMOSC_V2_FABS(a) symosc_v2_fabs(a, a)
#define SYMOSC_V2_SQRT(a) symosc_v2_sqrt(a, a)
#define SYMOSC_NOINLINE
#endif
#endif
"""

#: Lane of a node: its leaves' lanes or-ed (3: depends on both lanes, never paired).
NEUTRAL, LANE0, LANE1 = 0, 1, 2

#: 2-lane bodies above this many units (pairs and single nodes) are emitted as a chain of
#: parts of LANE_PART_SIZE units. Measured (C loop, lowest median of 6 interleaved
#: rounds): G1 torque 1458 ns whole, 932 with parts of 150, 902 with 300; Talos 1569,
#: 1039, 999 ns. GCC allocates the vector registers far better in small functions.
LANE_SPLIT_ABOVE = 2000
LANE_PART_SIZE = 300


@dataclass(frozen=True)
class Pairing:
    """Result of :func:`pair_nodes`.

    Attributes:
        partner: node id → its corresponding node in the other lane (leaves included).
        first: lane-0 compute node id → its lane-1 partner.
        folded: node id → its value, for nodes computed from constants only.
    """

    partner: dict
    first: dict
    folded: dict

    def unit(self, i: int) -> int:
        """The unit of compute node ``i``: its lane-0 node if paired, else itself."""
        return i if i in self.first or i not in self.partner else self.partner[i]


def _pairable(op: int) -> bool:
    return op in _VECTOR or op in _TRIG or op in _MASKED


def _lanes(nodes: list[Node], lane: list[int]) -> list[int]:
    """``lane`` (the seeds' lanes) with every other compute node's lane: its operands' or-ed."""
    for i, node in enumerate(nodes):
        if node.args and lane[i] == NEUTRAL:
            for a in node.args:
                lane[i] |= lane[a]
    return lane


def _match(nodes: list[Node], lane: list[int], counterpart: dict, partner: dict, first: dict, folded: dict) -> None:
    """Pair lane-0 compute nodes with lane-1 nodes of the same operation on the
    counterparts of their operands (``counterpart``: seeds and the pairs found so far);
    nodes already in ``partner`` stay as they are. Adds to ``counterpart``, ``partner``
    and ``first``."""
    def key(i: int, swap: bool):
        args = []
        for a in nodes[i].args:
            if lane[a] == NEUTRAL:
                args.append(("c", repr(nodes[a].leaf)) if nodes[a].op == ca.OP_CONST else a)
            elif swap:
                if a not in counterpart:
                    return None
                args.append(counterpart[a])
            else:
                args.append(a)
        return nodes[i].op, tuple(args)

    ones = {key(i, False): i for i, node in enumerate(nodes)
            if lane[i] == LANE1 and node.args and _pairable(node.op) and i not in partner}
    for i, node in enumerate(nodes):
        if lane[i] != LANE0 or not node.args or not _pairable(node.op) or i in partner:
            continue
        match = ones.get(key(i, True))
        if match is not None and match not in partner and (i in folded) == (match in folded):
            partner[i], partner[match] = match, i
            counterpart[i], counterpart[match] = match, i
            first[i] = match


def pair_nodes(dag: Dag, seeds, values: tuple[float, ...], parameter_input: int, interior=()) -> Pairing:
    """Match the lane-0 and lane-1 subgraphs of ``dag`` (see the module docstring).

    Only nodes of the same operation pair, and each lane keeps its own operands, so
    wrong or missing seeds can only lose pairs, never change a value.

    Args:
        dag: :func:`~symosc.codegen.emit.build_dag` of the lane function.
        seeds: ((input, nz), (input, nz)) pairs of corresponding leaves.
        values: the lane parameters' values.
        parameter_input: index of the input holding the lane parameters (the last).
        interior: (lane-0 node, lane-1 node) pairs of corresponding computed values
            (e.g. two task levels' inertias, whose dampings are computed alike), matched
            in a second pass of their own, after the leaves' pass: there every node not
            above an interior seed counts as shared by both lanes (the same q-dependent
            value used by both levels' computations), and the seeds themselves are
            computed singly.

    Returns:
        The :class:`Pairing`.
    """
    nodes, _ = dag
    leaf = {node.leaf: i for i, node in enumerate(nodes) if node.op == ca.OP_INPUT}
    lane = [NEUTRAL] * len(nodes)
    partner: dict[int, int] = {}
    for a, b in seeds:
        if a in leaf and b in leaf:
            partner[leaf[a]], partner[leaf[b]] = leaf[b], leaf[a]
            lane[leaf[a]], lane[leaf[b]] = LANE0, LANE1
    folded: dict[int, float] = {}
    for i, node in enumerate(nodes):
        if node.op == ca.OP_CONST:
            folded[i] = node.leaf
        elif node.op == ca.OP_INPUT:
            if node.leaf[0] == parameter_input:
                folded[i] = values[node.leaf[1]]
        elif node.op in _FOLD and all(a in folded for a in node.args):
            x = [folded[a] for a in node.args]
            try:
                folded[i] = _FOLD[node.op](x[0], x[-1])
            except (ZeroDivisionError, ValueError):  # left to the C code (inf, NaN)
                pass
    first: dict[int, int] = {}
    _match(nodes, _lanes(nodes, lane), dict(partner), partner, first, folded)  # mirrored subtrees
    if interior:
        lane, mate = [NEUTRAL] * len(nodes), {}
        for a, b in interior:
            if a != b and not any(x in mate or x in partner for x in (a, b)):
                mate[a], mate[b] = b, a
                lane[a], lane[b] = LANE0, LANE1
        _match(nodes, _lanes(nodes, lane), mate, partner, first, folded)
    return Pairing(partner=partner, first=first, folded=folded)


def _units(nodes: list[Node], pairing: Pairing, outputs) -> tuple[list[int], dict[int, list[int]]]:
    """Emission order of the units (a pair, named by its lane-0 node, or a single node):
    depth-first post-order from the outputs, as CasADi orders its own instructions.

    Returns:
        (order of unit ids, unit id → operand unit ids).
    """
    unit = pairing.unit
    folded = pairing.folded

    def computed(i: int) -> bool:
        return nodes[i].op not in (ca.OP_INPUT, ca.OP_CONST) and i not in folded

    children: dict[int, list[int]] = {}
    for i in range(len(nodes)):
        if computed(i):
            u = unit(i)
            below = children.setdefault(u, [])
            for a in nodes[i].args:
                if computed(a) and unit(a) not in below:
                    below.append(unit(a))
    order, seen = [], set()
    roots = [unit(i) for _, _, i in outputs if computed(i)] + sorted(children)
    for root in roots:
        if root in seen:
            continue
        stack = [(root, iter(children[root]))]
        seen.add(root)
        while stack:
            u, pending = stack[-1]
            for c in pending:
                if c not in seen:
                    seen.add(c)
                    stack.append((c, iter(children[c])))
                    break
            else:
                stack.pop()
                order.append(u)
    return order, children


def lane_body(function: ca.Function, dag: Dag, pairing: Pairing, split_above: int = LANE_SPLIT_ABOVE,
              part_size: int = LANE_PART_SIZE, n_out: int | None = None) -> tuple[list[str], list[str]]:
    """(helper functions, body lines) of CasADi's ``casadi_fK`` for the lane build
    ``function`` (its :func:`~symosc.codegen.emit.build_dag` ``dag``, paired by
    ``pairing``): the inputs read in place, one ``const casadi_real`` per single node and
    one ``const symosc_v2`` per pair, each output written when known; above
    ``split_above`` units, a chain of part functions of ``part_size`` units (values
    crossing parts go through stack arrays ``m[]`` and ``mv[]``), as
    :func:`~symosc.codegen.emit.scalar_body` does. The last input (lane parameters) is
    not read: its values are literals.

    Args:
        function: the lane function (:class:`~symosc.controllers.spec.LaneFunction`).
        dag: its DAG; every operation must have a scalar form (``emit.supported``).
        pairing: :func:`pair_nodes` of ``dag``.
        split_above: split into parts above this many units.
        part_size: units per part.
        n_out: outputs of the generated function (default all of ``function``'s; fewer
            when its last output marks interior seeds, :attr:`LaneFunction.interior`).

    Returns:
        (helper functions, body lines).
    """
    nodes, outputs = dag
    first, folded, partner = pairing.first, pairing.folded, pairing.partner
    order, children = _units(nodes, pairing, outputs)
    split = len(order) > split_above
    parts = Parts({u: Node(nodes[u].op, tuple(children[u])) for u in order}, order,
                  part_size if split else max(len(order), 1), outputs)
    slots, count = {}, {"m": 0, "mv": 0}  # crossing unit -> its slot in m[] (single) or mv[] (pair)
    for u in parts.crossing:
        kind = "mv" if u in first else "m"
        slots[u] = f"{kind}[{count[kind]}]"
        count[kind] += 1
    def name(u: int, here: int) -> str:
        prefix = "v" if u in first else "t"
        return f"{prefix}{u}" if parts.part[u] == here else slots[u]

    def scalar(i: int, here: int) -> str:
        node = nodes[i]
        if i in folded:
            return literal(folded[i])
        if node.op == ca.OP_INPUT:
            return f"x{node.leaf[0]}[{node.leaf[1]}]"
        if i in first:
            return f"SYMOSC_V2_LANE({name(i, here)}, 0)"
        if i in partner:
            return f"SYMOSC_V2_LANE({name(partner[i], here)}, 1)"
        return name(i, here)

    def vector(a: int, b: int, here: int, full: bool = False) -> tuple[str, bool]:
        """Operand text for lanes (a, b), and whether it differs between the lanes
        (``full``: a value equal in both lanes as a vector, for :data:`_MASKED`)."""
        if (a in folded and b in folded and repr(folded[a]) == repr(folded[b])) or a == b:
            text = scalar(a, here)
            return (f"SYMOSC_V2_SET({text}, {text})" if full else f"SYMOSC_V2_ALL({text})"), False
        if a in first and first[a] == b and a not in folded:
            return name(a, here), True
        return f"SYMOSC_V2_SET({scalar(a, here)}, {scalar(b, here)})", True

    def statements(units: list[int], here: int) -> list[str]:
        lines = []
        trig: dict = {}
        for u in units:
            node = nodes[u]
            if u in first:
                other = nodes[first[u]]
                if node.op in _TRIG:
                    pair = (node.args[0], other.args[0])
                    cached = trig.get(pair)
                    if cached is None:
                        cached = trig[pair] = f"sc{u}"
                        lines.append(f"  casadi_real {cached}[4]; symosc_sincos({scalar(pair[0], here)}, {cached}, "
                                     f"{cached} + 1); symosc_sincos({scalar(pair[1], here)}, {cached} + 2, {cached} + 3);")
                    k = int(node.op == ca.OP_COS)
                    expression = f"SYMOSC_V2_SET({cached}[{k}], {cached}[{k + 2}])"
                else:
                    masked = node.op in _MASKED
                    operands = [vector(a, b, here, masked) for a, b in zip(node.args, other.args)]
                    if any(differs for _, differs in operands):
                        form = _MASKED[node.op] if masked else _VECTOR[node.op]
                        expression = form.format(a=operands[0][0], b=operands[-1][0])
                    else:  # equal lanes (constants that coincide): one scalar operation
                        same = _SCALAR[node.op].format(a=scalar(node.args[0], here), b=scalar(node.args[-1], here))
                        expression = f"SYMOSC_V2_SET({same}, {same})"
                lines.append(f"  const symosc_v2 v{u} = {expression};")
                members = ((u, f"SYMOSC_V2_LANE(v{u}, 0)"), (first[u], f"SYMOSC_V2_LANE(v{u}, 1)"))
            else:
                lines += scalar_statement(u, node, [scalar(a, here) for a in node.args], trig)
                members = ((u, f"t{u}"),)
            if u in slots:
                lines.append(f"  {slots[u]} = {'v' if u in first else 't'}{u};")
            for index, value in members:
                lines += [write_output(target, value) for target in parts.targets.pop(index, [])]
        return lines

    n_in = function.n_in() - 1  # the lane parameters are literals
    stacks = [("casadi_real", "m", count["m"]), ("symosc_v2", "mv", count["mv"])] if split else []
    n_out = function.n_out() if n_out is None else n_out
    helpers, body = body_frame(function.name(), [function.nnz_in(i) for i in range(n_in)], n_out,
                               statements, parts.chunks if split else [order], stacks, "static SYMOSC_NOINLINE")
    body += parts.leftover_stores(scalar, write_output)  # outputs that are inputs or constants
    body.append("  return 0;")
    return helpers, body


@dataclass(frozen=True, eq=False)
class LaneCode:
    """A :class:`~symosc.controllers.spec.LaneFunction` prepared for code generation.

    Attributes:
        body: (helper functions, body lines) of its 2-lane ``casadi_fK``.
        dag: its DAG with the lane parameters and the nodes computed from constants only
            turned into constants: what the batch kernels are generated from, so that
            batches equal single calls bit for bit.
    """

    body: tuple[list[str], list[str]]
    dag: Dag


def _without_dead_nodes(nodes: list[Node], outputs) -> tuple[list[Node], list, dict[int, int]]:
    """The nodes ``outputs`` depend on, in their order, renumbered.

    Returns:
        (nodes, outputs, old id → new id of every kept node).
    """
    live = {node for _, _, node in outputs}
    for i in range(len(nodes) - 1, -1, -1):
        if i in live:
            live.update(nodes[i].args)
    ids = sorted(live)
    index = {old: new for new, old in enumerate(ids)}
    kept = [Node(nodes[i].op, tuple(index[a] for a in nodes[i].args), nodes[i].leaf) for i in ids]
    return kept, [(output, nz, index[node]) for output, nz, node in outputs], index


def lane_code(lanes, plain_instructions: int) -> LaneCode | None:
    """Pair, emit and constant-fold a :class:`~symosc.controllers.spec.LaneFunction`.

    Args:
        lanes: the lock-step build.
        plain_instructions: compute instructions of the plain build of the function.

    Returns:
        The :class:`LaneCode`, or None (plain code then) when an operation has no scalar
        C form here or when pairing does not leave fewer units than the plain build has
        instructions (subtrees of the same shape but unrelated constants, which lose
        CasADi's folding of exact 0/±1).
    """
    nodes, every_output = build_dag(lanes.function)
    if not supported(nodes):
        return None
    n_out = lanes.n_out
    outputs = [entry for entry in every_output if entry[0] < n_out]
    nodes, outputs, index = _without_dead_nodes(nodes, outputs)  # those only the marker output used
    marker = {nz: index[node] for output, nz, node in every_output if output == n_out and node in index}
    interior = [(marker[k], marker[k + lanes.interior]) for k in range(lanes.interior)
                if k in marker and k + lanes.interior in marker]
    dag = (nodes, outputs)
    pairing = pair_nodes(dag, lanes.seeds, lanes.values, lanes.function.n_in() - 1, interior)
    if len(_units(nodes, pairing, outputs)[0]) >= plain_instructions:
        return None
    folded_nodes = [Node(ca.OP_CONST, (), pairing.folded[i]) if i in pairing.folded else node
                    for i, node in enumerate(nodes)]
    return LaneCode(body=lane_body(lanes.function, dag, pairing, n_out=n_out), dag=(folded_nodes, outputs))
