"""2-lane code of mirrored subtrees (symosc.codegen.lanes): pairing, values, bits."""

from __future__ import annotations

import ctypes
import dataclasses
import subprocess

import casadi as ca
import numpy as np
import pytest

from conftest import random_state
from symosc.codegen.build import find_compiler
from symosc.codegen.emit import SINCOS_C, build_dag, scalar_body
from symosc.codegen.lanes import LANE1, VECTOR_C, lane_body, lane_code, pair_nodes
from symosc.controllers import build_controller
from symosc.controllers.spec import lane_function, state_inputs
from symosc.robot import load_robot
from symosc.symbolic import symbolic_model


def _lane_function(name="g1_upper"):
    robot = load_robot(name)
    sym = symbolic_model(robot, lanes=True)
    return robot, lane_function(sym, "dynamics", state_inputs(sym), [("M", sym.M, ""), ("h", sym.h, ""), ("g", sym.g, "")])


def _lanes_of(dag, seeds):
    nodes, _ = dag
    leaf = {n.leaf: i for i, n in enumerate(nodes) if n.op == ca.OP_INPUT}
    lane = [0] * len(nodes)
    for a, b in seeds:
        lane[leaf[a]], lane[leaf[b]] = 1, 2
    for i, node in enumerate(nodes):
        for a in node.args:
            lane[i] |= lane[a]
    return lane


def test_right_arm_of_the_g1_dynamics_pairs_with_the_left():
    """All but the few nodes where the waist sums the two arms (right arm first) pair up."""
    _, lanes = _lane_function()
    dag = build_dag(lanes.function)
    pairing = pair_nodes(dag, lanes.seeds, lanes.values, lanes.function.n_in() - 1)
    lane = _lanes_of(dag, lanes.seeds)
    right = [i for i, n in enumerate(dag[0]) if n.args and lane[i] == LANE1 and i not in pairing.folded]
    unpaired = [i for i in right if i not in pairing.partner]
    assert len(right) > 2000
    assert len(unpaired) < 0.01 * len(right)
    for a, b in pairing.first.items():  # a pair is one operation
        assert dag[0][a].op == dag[0][b].op and lane[a] == 1 and lane[b] == 2


def _compile(tmp_path, lines, helpers, name, flags=()):
    source = tmp_path / f"{name}.c"
    source.write_text("#include <math.h>\ntypedef double casadi_real;\ntypedef long long casadi_int;\n" + SINCOS_C
                      + VECTOR_C + "\n".join(helpers) + "\nint f(const casadi_real** arg, casadi_real** res, "
                      "casadi_int* iw, casadi_real* w, int mem) {\n" + "\n".join(lines) + "\n}\n")
    library = tmp_path / f"lib{name}.so"
    subprocess.run([find_compiler(), "-O2", "-shared", "-fPIC", "-std=c99", *flags, "-o", str(library), str(source),
                    "-lm"], check=True)
    return ctypes.CDLL(str(library)).f


def _call(entry, inputs, sizes):
    """Call with ``inputs`` and a NULL last argument (the lane parameters, never read)."""
    pointer = ctypes.POINTER(ctypes.c_double)
    buffers = [np.zeros(n) for n in sizes]
    arg = (pointer * (len(inputs) + 1))(*[x.ctypes.data_as(pointer) for x in inputs], pointer())
    res = (pointer * len(sizes))(*[b.ctypes.data_as(pointer) for b in buffers])
    entry(arg, res, None, None, 0)
    return buffers


@pytest.mark.parametrize("split_above,flags", [(0, ()), (10**9, ()), (0, ("-DSYMOSC_NO_V2",))],
                         ids=["parts", "whole", "portable-struct"])
def test_two_lane_code_equals_scalar_code_bit_for_bit_and_casadi(tmp_path, split_above, flags):
    """The 2-lane body (as parts or whole; GNU vectors or, with -DSYMOSC_NO_V2, the
    portable struct of two doubles) and the scalar body of the same constant-folded DAG
    give the same bits; both match CasADi's evaluation of the lock-step function to
    rounding."""
    robot, lanes = _lane_function()
    code = lane_code(lanes, lanes.function.n_instructions())
    dag = build_dag(lanes.function)
    pairing = pair_nodes(dag, lanes.seeds, lanes.values, lanes.function.n_in() - 1)
    helpers, lines = lane_body(lanes.function, dag, pairing, split_above=split_above)
    two = _compile(tmp_path, lines, helpers, "two", flags)
    helpers, lines = scalar_body(lanes.function, code.dag)
    one = _compile(tmp_path, lines, helpers, "one")
    sizes = [lanes.function.nnz_out(j) for j in range(lanes.function.n_out())]
    rng = np.random.default_rng(4)
    for _ in range(100):
        q, v = random_state(robot.model, rng)
        a = _call(two, [q, v], sizes)
        b = _call(one, [q, v], sizes)
        expected = [np.array(x).ravel(order="F") for x in lanes.function(q, v, np.array(lanes.values))]
        for x, y, z in zip(a, b, expected):
            np.testing.assert_array_equal(x, y)
            assert np.abs(x - z).max() <= 1e-14 * max(1.0, np.abs(z).max())


def test_generated_g1_torque_is_two_lane_and_agrees_with_the_plain_build():
    spec = build_controller(load_robot("g1_upper"), "osc")
    tau = spec.functions[0]
    assert tau.lanes is not None and spec.functions[1].lanes is not None  # tau and opspace
    code = lane_code(tau.lanes, tau.function.n_instructions())
    statements = [line for line in code.body[0] + code.body[1] if line.startswith("  const ")]
    # The right arm's nodes pair with the left's: a third of the instructions become 2-lane
    # statements (0.328 measured, 2993 of 9118); without pairing there would be none.
    assert sum("const symosc_v2" in line for line in statements) > 0.3 * tau.function.n_instructions()
    assert len(statements) < 0.65 * tau.function.n_instructions()
    assert any(line.startswith("static SYMOSC_NOINLINE void symosc_") for line in code.body[0])  # in parts


def test_lane_code_falls_back_to_plain_code_when_it_cannot_or_does_not_help():
    """An operation without a scalar C form (erfinv), or pairing that leaves as many units
    as the plain build has instructions, gives no 2-lane code (None: the plain body)."""
    _, lanes = _lane_function()
    assert lane_code(lanes, 10) is None  # no fewer units than a 10-instruction plain build
    function = lanes.function
    symbols = [ca.SX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in())]
    outputs = function(*symbols)
    odd = ca.Function("odd", symbols, [outputs[0], ca.erfinv(outputs[1])])
    assert lane_code(dataclasses.replace(lanes, function=odd), 10**9) is None


def test_generated_g1_library_without_vector_extensions_gives_the_same_bits(tmp_path):
    """The generated file built with -DSYMOSC_NO_V2 (the plain-C99 path other compilers
    take) computes the same torque bits as the GNU-vector build."""
    import json

    import symosc
    from symosc.benchmarking.states import bench_states
    from symosc.codegen.build import compile_library
    from symosc.codegen.load import meta_prefix

    folders = {}
    for label, extra in (("vector", ()), ("portable", ("-DSYMOSC_NO_V2",))):
        folder = symosc.generate("g1_upper", out=tmp_path / label, build=False)
        meta = json.loads((folder / "meta.json").read_text())
        compile_library(folder / f"{meta_prefix(meta)}.c", folder / meta["library"], meta["spec_sha256"],
                        ("-O1", "-fPIC", "-shared", "-std=c99", *extra))
        folders[label] = symosc.load(folder)
    entry = next(f for f in folders["vector"].meta["functions"] if f["role"] == "tau")
    values = bench_states(load_robot("g1_upper"), entry, 16, seed=5)
    for i in range(16):
        state = {name: value[i] for name, value in values.items()}
        a, b = folders["vector"].tau(**state), folders["portable"].tau(**state)
        np.testing.assert_array_equal(a["tau"], b["tau"])
