"""What a controller stage hands to code generation: named CasADi functions with docs."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from symosc.linalg import simplification_off
from symosc.opspace import OpspaceModel
from symosc.robot import RobotModel
from symosc.symbolic import SymbolicModel

#: Docs of the ``q`` and ``dq`` inputs every generated function starts with.
STATE_DOCS = {"q": "joint configuration (rad or m), Pinocchio joint order",
              "dq": "joint velocity (rad/s or m/s)"}
#: Doc of the ``status`` outputs (bits: :data:`symosc.codegen.guard.STATUS_BITS`).
STATUS_DOC = ("bit field (meta.json status_bits): 1 task inertia damped near a singularity, 2 non-finite input "
              "(outputs 0), 4 non-finite output (outputs 0), 8 rotation input not orthonormal, 16 Euler-angle "
              "representation singular (bounded T⁻¹)")


@dataclass(frozen=True)
class Port:
    """One input or output of a generated function.

    Attributes:
        name: C/Python name (``q``, ``dq``, ``tau``, ...).
        shape: (rows, cols); vectors are (n, 1); matrices are column-major in C.
        doc: meaning, units and frame.
        default: default value (flattened column-major), if the input has one.
    """

    name: str
    shape: tuple[int, int]
    doc: str
    default: tuple[float, ...] | None = None


#: Inputs indexed like q ("q") or like dq ("v"): in 2-lane code (:mod:`symosc.symbolic.lanes`)
#: the entries of paired joints are corresponding leaves (if the input has nq or nv rows).
PER_JOINT_INPUTS = {
    "q": "q", "dq": "v", "q_rest": "q", "kp_null": "v", "kd_null": "v",  # osc, ct_task (Vuong 31-32)
    "q_d": "q", "dq_d": "v", "ddq_d": "v", "kp": "v", "kd": "v",  # ct_joint (Vuong eq. 6)
    "dq_d0": "v", "z": "v", "K": "v", "K_I": "v", "fv_hat": "v", "fc_hat": "v",  # mrosc inner loop
}


@dataclass(frozen=True, eq=False)
class LaneFunction:
    """A function built with mirrored subtrees in lock-step, for 2-lane code.

    Attributes:
        function: the same inputs and outputs as its :class:`FunctionSpec`, plus a last
            input holding the lane parameters (the per-body constants that differ).
        seeds: ((input, nz) of lane 0, (input, nz) of lane 1) of corresponding leaves.
        values: the lane parameters' values, in the order of the last input.
        interior: number of interior seeds (:attr:`Draft.lane_seeds`, paired in a pass of
            their own, :func:`symosc.codegen.lanes.pair_nodes`); when not 0, ``function``
            has one output more, last, holding their lane-0 values and then their lane-1
            values, which is not generated.
    """

    function: ca.Function
    seeds: tuple[tuple[tuple[int, int], tuple[int, int]], ...]
    values: tuple[float, ...]
    interior: int = 0

    @property
    def n_out(self) -> int:
        """Outputs of the generated function (without the interior seeds' marker)."""
        return self.function.n_out() - (1 if self.interior else 0)


@dataclass(frozen=True, eq=False)
class FunctionSpec:
    """A CasADi SX function to generate, with its role and documented ports.

    ``lanes``: the same function built in lock-step over mirrored subtrees (2-lane
    single-call code, :mod:`symosc.codegen.lanes`), or None. ``meta``: extra JSON-ready
    entries of the function in meta.json (e.g. a regressor's ``theta``), none by default.
    """

    name: str
    role: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    function: ca.Function
    lanes: LaneFunction | None = None
    meta: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class ControllerSpec:
    """A controller: its generated functions and the configuration that defines it.

    Attributes:
        robot: the robot.
        controller: controller name (``osc``, ...).
        prefix: C identifier prefix, ``<robot>_<controller>``.
        functions: the functions, the ``tau`` role first.
        config: JSON-serialisable description of everything the code depends on.
    """

    robot: RobotModel
    controller: str
    prefix: str
    functions: tuple[FunctionSpec, ...]
    config: dict = field(default_factory=dict)


def identifier(text: str) -> str:
    """A C identifier made from ``text`` that CasADi accepts as a function name too (a
    letter, then letters, digits and single underscores): every run of other characters
    and underscores becomes one ``_``, none at the ends, ``r_`` before a leading digit."""
    name = re.sub(r"[^0-9A-Za-z]+", "_", text).strip("_")
    return name if name and name[0].isalpha() else "r_" + name


def _cse_function(name: str, inputs: list, outputs: list) -> ca.Function:
    """ca.Function of (name, SX, doc) triples with CSE and densified outputs.

    The CSE pass runs with CasADi's on-the-fly simplification off, so that it only merges
    common subexpressions and does not rewrite the products with shared pivot
    reciprocals (``symosc.linalg.reciprocal``) back into one division each.
    """
    with simplification_off():
        return ca.Function(
            name,
            [x for _, x, _ in inputs],
            [ca.densify(ca.SX(y)) for _, y, _ in outputs],
            [n for n, _, _ in inputs],
            [n for n, _, _ in outputs],
            {"cse": True},
        )


def make_function(name: str, role: str, inputs: list[tuple[str, ca.SX, str]],
                  outputs: list[tuple[str, ca.SX, str]], defaults: dict | None = None,
                  lanes: LaneFunction | None = None, meta: dict | None = None) -> FunctionSpec:
    """Build a :class:`FunctionSpec` from (name, SX, doc) triples, with CSE.

    Outputs are densified so every generated output is a plain column-major array.
    ``lanes``: its lock-step build (:func:`lane_function`), if any. ``meta``: extra
    meta.json entries of the function (:attr:`FunctionSpec.meta`).
    """
    defaults = defaults or {}
    return FunctionSpec(
        name=name,
        role=role,
        inputs=tuple(Port(n, tuple(x.shape), d, _default(defaults.get(n))) for n, x, d in inputs),
        outputs=tuple(Port(n, tuple(y.shape), d) for n, y, d in outputs),
        function=_cse_function(name, inputs, outputs),
        lanes=lanes,
        meta=dict(meta or {}),
    )


@dataclass(frozen=True, eq=False)
class Draft:
    """A function before CSE.

    Attributes:
        name: C name of the function.
        role: its role (``tau``, ``opspace``, ...).
        inputs: (name, SX, doc) triples.
        outputs: (name, SX, doc) triples.
        defaults: default values of inputs, by name.
        meta: extra JSON-ready entries of the function in meta.json, by key.
        lane_seeds: (lane-0 SX, lane-1 SX) pairs of values computed alike from them
            upwards, e.g. two task levels' inertias and gains, whose dampings then run as
            2-lane code; used by the lock-step build only (:func:`lane_function`).
    """

    name: str
    role: str
    inputs: list
    outputs: list
    defaults: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    lane_seeds: tuple = ()


def make_functions(robot: RobotModel, drafts) -> tuple[FunctionSpec, ...]:
    """The functions a controller's drafts make from the symbolic model of ``robot``.

    For a robot with mirrored subtrees (:func:`symosc.symbolic.lanes.lane_pairs`) the
    drafts are made a second time on the lock-step model, which gives each function its
    :class:`LaneFunction` (2-lane single-call code).

    Args:
        robot: the robot.
        drafts: callable, :class:`~symosc.symbolic.SymbolicModel` → list of :class:`Draft`.

    Returns:
        One :class:`FunctionSpec` per draft, in order.

    Raises:
        RuntimeError: the two builds disagree on a function's name or ports (a bug).
    """
    from symosc.symbolic import symbolic_model
    from symosc.symbolic.lanes import lane_pairs

    made = [make_function(d.name, d.role, d.inputs, d.outputs, d.defaults, meta=d.meta)
            for d in drafts(symbolic_model(robot))]
    if not lane_pairs(robot.model):
        return tuple(made)
    sym = symbolic_model(robot, lanes=True)
    twins = drafts(sym)
    if [d.name for d in twins] != [f.name for f in made]:
        raise RuntimeError(f"lock-step build of {robot.name}: functions {[d.name for d in twins]} "
                           f"differ from {[f.name for f in made]}")
    specs = []
    for function, twin in zip(made, twins):
        lanes = lane_function(sym, twin.name, twin.inputs, twin.outputs, twin.lane_seeds)
        if lanes is None:  # a function of other inputs than the state (e.g. an admittance filter)
            specs.append(function)
            continue
        plain, lane = function.function, lanes.function
        same = (plain.n_in() == lane.n_in() - 1 and plain.n_out() == lanes.n_out
                and all(plain.sparsity_in(i) == lane.sparsity_in(i) for i in range(plain.n_in()))
                and all(plain.sparsity_out(j) == lane.sparsity_out(j) for j in range(plain.n_out())))
        if not same:
            raise RuntimeError(f"lock-step build of {function.name}: its ports differ from the plain build's")
        specs.append(dataclasses.replace(function, lanes=lanes))
    return tuple(specs)


def lane_function(sym: SymbolicModel, name: str, inputs: list, outputs: list,
                  lane_seeds=()) -> LaneFunction | None:
    """The :class:`LaneFunction` ``<name>_lanes`` of (name, SX, doc) inputs and outputs built
    on ``sym``, a model made with ``lanes=True`` (None if it has no mirrored subtrees or
    the function has no ``q`` input, whose entries seed the lanes).

    Seeds are the model's (q, dq, differing constants) and the per-joint inputs of
    :data:`PER_JOINT_INPUTS`; entry by entry, the (lane-0, lane-1) SX pairs ``lane_seeds``
    (:attr:`Draft.lane_seeds`, inputs or computed values) are interior seeds
    (:attr:`LaneFunction.interior`), paired in a pass of their own.
    """
    lanes = sym.lanes
    if lanes is None or "q" not in [port for port, _, _ in inputs]:
        return None
    model = sym.robot.model
    parameters = ca.vertcat(*[symbol for symbol, _ in lanes.parameters])
    seeds = list(lanes.seeds)
    for port, x, _ in inputs:
        per = PER_JOINT_INPUTS.get(port)
        if port not in ("q", "dq") and per is not None and x.shape == ((model.nq if per == "q" else model.nv), 1):
            seeds += lanes.joint_vector_seeds(model, x, per=per)
    where = {}
    for i, x in enumerate([x for _, x, _ in inputs] + [parameters]):
        for k in range(x.numel()):
            where[x[k].element_hash()] = (i, k)
    interior = []
    for a, b in lane_seeds:
        a, b = ca.vec(ca.SX(a)), ca.vec(ca.SX(b))
        for k in range(a.numel()):
            if not (a[k].is_constant() or b[k].is_constant()):
                interior.append((a[k], b[k]))
                if a[k].is_op(ca.OP_NEG) and b[k].is_op(ca.OP_NEG):  # CasADi folds −x into its users
                    interior.append((a[k].dep(0), b[k].dep(0)))
    marker = [("lane_seeds", ca.vertcat(*[a for a, _ in interior], *[b for _, b in interior]), "")] if interior else []
    function = _cse_function(f"{name}_lanes",
                             inputs + [("lane_parameters", parameters, "")], outputs + marker)
    return LaneFunction(
        function=function,
        seeds=tuple((where[a.element_hash()], where[b.element_hash()]) for a, b in seeds),
        values=tuple(value for _, value in lanes.parameters),
        interior=len(interior),
    )


def _default(value) -> tuple[float, ...] | None:
    if value is None:
        return None
    return tuple(float(v) for v in np.asarray(value, dtype=float).ravel(order="F"))


def state_inputs(sym: SymbolicModel) -> list:
    """The ``q`` and ``dq`` inputs every generated function starts with."""
    return [("q", sym.q, STATE_DOCS["q"]), ("dq", sym.dq, STATE_DOCS["dq"])]


def opspace_draft(prefix: str, ops: OpspaceModel) -> Draft:
    """The ``opspace`` role: q, dq → M, h, g and per task J, J̇q̇, Λ, μ, p, J̄, N (Basso 11-19);
    an ``euler`` task i adds O<i>, Ja<i> (T⁻¹ J_gω, admittance paper eq. 39) and dJadq<i>."""
    sym = ops.sym
    inputs = state_inputs(sym)
    outputs = [("M", sym.M, "joint-space inertia matrix (kg·m²), Basso eq. 5"),
               ("h", sym.h, "C(q, dq) dq + g(q) (N·m)"),
               ("g", sym.g, "gravity torque g(q) (N·m)")]
    for i, task in enumerate(ops.tasks, start=1):
        k = i - 1
        what = f"task {i} '{task.name}' ({task.kind}, rows {list(task.rows)})"
        outputs += [
            (f"J{i}", ops.J[k], f"Jacobian of {what}, frame origin, world axes"),
            (f"dJdq{i}", ops.dJdq[k], f"dJ/dt dq of {what} (m/s², rad/s²)"),
            (f"Lambda{i}", ops.Lambda[k], f"task inertia Λ_{i} of {what}, Basso eq. 17"),
            (f"mu{i}", ops.mu[k], f"task Coriolis/centrifugal force μ_{i}, Basso eq. 24"),
            (f"p{i}", ops.p[k], f"task gravity force p_{i}, Basso eq. 25"),
            (f"Jbar{i}", ops.Jbar[k], f"dynamically consistent pseudoinverse J̄_{i}, Basso eq. 18"),
            (f"N{i}", ops.N(i), f"null-space projector N_{i} applied to task {i}'s torque, Basso eq. 19"),
        ]
        euler = ops.euler[k] if ops.euler else None
        if euler is not None:
            angles = f"{task.convention} Euler angles (α, β, γ) of frame '{task.frame}'"
            outputs += [
                (f"O{i}", euler.O, f"{angles} (rad)"),
                (f"Ja{i}", euler.Ja, f"analytic Jacobian T(O)⁻¹ J_gω of the {angles}, admittance paper eq. 39"),
                (f"dJadq{i}", euler.dJadq, f"dJa/dt dq of the {angles} (rad/s²)"),
            ]
    count = len(ops.tasks)
    stacked, stacked_inverse = ops.stacked_jacobian()
    outputs += [
        (f"N{count + 1}", ops.N(count + 1), "projector onto the null space of all tasks, Basso eq. 19b"),
        ("Jstack", stacked, "stacked projected Jacobians [J_i N_iᵀ], Wu eq. 5"),
        ("Jstack_inv", stacked_inverse, "[J̄_1 … J̄_k], the inverse of Jstack, Wu eq. 6"),
        ("status", ops.status, STATUS_DOC),
    ]
    return Draft(f"{prefix}_opspace", "opspace", inputs, outputs)
