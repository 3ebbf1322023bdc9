"""2-lane code beyond mirrored arms (symosc.codegen.lanes): masked operations and interior seeds.

Two tasks' dampings (symosc.damping) are chains of square roots, divisions, clamps and
comparisons; computed as one 2-lane stream they take about the time of one. These tests
check that such code pairs, and that it gives the bits of the scalar code.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from conftest import random_state
from test_lane_code import _call, _compile
from symosc.codegen.emit import build_dag, scalar_body
from symosc.codegen.lanes import _MASKED, lane_body, lane_code, pair_nodes
from symosc.controllers import build_controller
from symosc.controllers.spec import LaneFunction, _cse_function, lane_function, state_inputs
from symosc.damping import double_diagonalization_damping
from symosc.robot import load_robot, robots_dir
from symosc.symbolic import symbolic_model

#: Values where the masked forms could differ from the scalar ones: NaN, signed zeros,
#: infinities, negatives (sqrt), ties (fmax, <=).
SPECIAL = np.array([np.nan, -0.0, 0.0, np.inf, -np.inf, -1.0, 2.0, 1e-300, 2.0, np.nan, -3.5, 0.0])


def _masked_function() -> LaneFunction:
    """Every masked operation on lane 0 (a, c) and lane 1 (b, d), seeded input by input."""
    n = SPECIAL.size
    a, b, c, d = (ca.SX.sym(name, n) for name in "abcd")

    def ops(x, y):
        return ca.vertcat(ca.sqrt(x), ca.fabs(x), ca.fmax(x, y), ca.fmin(x, y), x <= y, x < y,
                          ca.fmax(x, 2.0), ca.sqrt(ca.fabs(x)) * y)

    function = ca.Function("masked", [a, b, c, d, ca.SX(0, 1)], [ops(a, c), ops(b, d)], {"cse": True})
    seeds = tuple(((0, k), (1, k)) for k in range(n)) + tuple(((2, k), (3, k)) for k in range(n))
    return LaneFunction(function=function, seeds=seeds, values=())


@pytest.mark.parametrize("flags", [(), ("-DSYMOSC_NO_V2",)], ids=["vector", "portable-struct"])
def test_masked_operations_pair_and_give_the_scalar_bits(tmp_path, flags):
    lanes = _masked_function()
    dag = build_dag(lanes.function)
    pairing = pair_nodes(dag, lanes.seeds, (), lanes.function.n_in() - 1)
    masked = [i for i, node in enumerate(dag[0]) if node.op in _MASKED]
    assert len(masked) >= 2 * 7 * SPECIAL.size // 2  # all six kinds, both lanes
    assert all(i in pairing.partner for i in masked)  # every one of them is half of a pair
    helpers, lines = lane_body(lanes.function, dag, pairing)
    assert any("SYMOSC_V2_SQRT" in line for line in lines) and any("SYMOSC_V2_FMAX" in line for line in lines)
    two = _compile(tmp_path, lines, helpers, "two", flags)
    helpers, lines = scalar_body(lanes.function, dag)
    one = _compile(tmp_path, lines, helpers, "one")
    sizes = [lanes.function.nnz_out(j) for j in range(2)]
    rolled = [np.roll(SPECIAL, k) for k in range(4)]
    for shift in range(SPECIAL.size):
        inputs = [rolled[0], rolled[1], np.roll(rolled[2], shift), np.roll(rolled[3], shift)]
        for x, y in zip(_call(two, inputs, sizes), _call(one, inputs, sizes)):
            np.testing.assert_array_equal(x.view(np.uint64), y.view(np.uint64))  # NaN payloads and signs too


def _two_dampings(sym):
    """Two 6×6 dampings of inertias computed from q (interior values, one per lane)."""
    q = sym.q
    P_a = ca.reshape(ca.vertcat(*[ca.sin(q[k % 7] + 0.1 * k) for k in range(36)]), 6, 6)
    P_b = ca.reshape(ca.vertcat(*[ca.cos(q[7 + k % 7] - 0.2 * k) for k in range(36)]), 6, 6)
    Lambda_a, Lambda_b = ca.mtimes(P_a, P_a.T) + 2 * ca.SX.eye(6), ca.mtimes(P_b, P_b.T) + 3 * ca.SX.eye(6)
    for Lambda in (Lambda_a, Lambda_b):  # entries that are negations, which CasADi folds into their users
        for j in range(5):
            Lambda[5, j] = Lambda[j, 5] = -(Lambda[5, j] * 0.5)
    K_a, K_b, zeta = ca.SX.sym("K1", 6), ca.SX.sym("K2", 6), ca.SX.sym("zeta")
    D = ca.vertcat(ca.vec(double_diagonalization_damping(Lambda_a, K_a, zeta)),
                   ca.vec(double_diagonalization_damping(Lambda_b, K_b, zeta)))
    inputs = state_inputs(sym) + [("K1", K_a, ""), ("K2", K_b, ""), ("zeta", zeta, "")]
    return inputs, [("D", D, "")], ((Lambda_a, Lambda_b), (K_a, K_b))


def test_interior_seeds_pair_two_dampings_with_the_scalar_bits(tmp_path):
    """With the inertias as interior seeds, both dampings run as one 2-lane stream; the
    values are the scalar code's bits, and CasADi's to rounding."""
    robot = load_robot("g1_upper")
    sym = symbolic_model(robot, lanes=True)
    inputs, outputs, seeds = _two_dampings(sym)
    lanes = lane_function(sym, "dampings", inputs, outputs, seeds)
    assert lanes.interior >= 21 and lanes.n_out == 1  # the inertias' entries, one marker output
    plain = _cse_function("dampings", inputs, outputs)
    code = lane_code(lanes, plain.n_instructions())
    unseeded = lane_code(lane_function(sym, "dampings", inputs, outputs), plain.n_instructions())
    vector = sum(line.startswith("  const symosc_v2") for line in code.body[0] + code.body[1])
    # One 6x6 damping is about 7000 instructions; with the seeds nearly all of it pairs.
    assert vector > 6500
    assert unseeded is None or sum(line.startswith("  const symosc_v2")
                                   for line in unseeded.body[0] + unseeded.body[1]) < 100
    two = _compile(tmp_path, code.body[1], code.body[0], "two", ("-Wall", "-Wextra", "-Werror"))
    helpers, lines = scalar_body(lanes.function, code.dag)
    one = _compile(tmp_path, lines, helpers, "one")
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, v = random_state(robot.model, rng)
        K1, K2 = rng.uniform(100, 1200, 6), rng.uniform(100, 1200, 6)
        x, = _call(two, [q, v, K1, K2, np.array([0.7])], [72])
        y = _call(one, [q, v, K1, K2, np.array([0.7])], [72, 2 * lanes.interior])[0]
        np.testing.assert_array_equal(x, y)
        expected = np.array(plain(q, v, K1, K2, 0.7)).ravel()
        assert np.abs(x - expected).max() <= 1e-12 * np.abs(expected).max()


def test_hpdplus_runs_both_hand_dampings_and_mu_bar_as_two_lane_code():
    """g1_upper's levels 1 and 2 (6-D each) pair their dampings through their Λ_i, K_i,
    ζ_i, D_i (``wu.damping_lane_seeds``); CasADi's −x folding is seen through (the Λ_i
    entries that are negations are seeded by their operands too). μ̄ y's C u_i of levels
    1 and 2, and 3 and 4, pair through u_i (``wu.mu_bar_lane_seeds``)."""
    robot = load_robot("g1_upper", config=robots_dir() / "g1_upper" / "hierarchy.toml")
    tau = build_controller(robot, "hpdplus").functions[0]
    code = lane_code(tau.lanes, tau.function.n_instructions())
    body = code.body[0] + code.body[1]
    # A 6x6 damping has 164 square roots; the arms' recursions have none.
    assert sum(line.count("SYMOSC_V2_SQRT") for line in body) >= 160
    # 2-lane statements: 5920 with the arms' seeds only, 12952 with the dampings', 17910 with
    # μ̄ y's too (a forward derivative of the Newton–Euler pass is about 3500 instructions).
    assert sum(line.startswith("  const symosc_v2") for line in body) > 17000
