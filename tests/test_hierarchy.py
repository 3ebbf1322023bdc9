"""Wu's stacked quantities (Wu eqs. 3-7, 10) on g1_upper's four-level hierarchy: properties,
and the compiled ``hierarchy`` function against numpy on Pinocchio (M, frame Jacobians,
Coriolis matrix, ABA) with J̄̇, Ḃ, Λ̇ by 4th-order central differences along q̇."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import symosc
from conftest import DATA, random_state
from symosc.codegen.render import render, write_folder
from symosc.controllers.spec import ControllerSpec, make_functions
from symosc.errors import InputError
from symosc.hierarchy import hierarchy, hierarchy_draft, stacked_law
from symosc.opspace import opspace, task_scales
from symosc.robot import load_robot
from symosc.symbolic import symbolic_model
from wu_oracle import MAX_CONDITION, SPREAD, g1_hierarchy, oracle, rate, relative, states, wu_oracle

@pytest.fixture(scope="module")
def robot():
    return g1_hierarchy()


@pytest.fixture(scope="module")
def symbolic(robot):
    """The Hierarchy's quantities as one CasADi SX function (q, dq, τ_ext) → dict."""
    sym = symbolic_model(robot)
    h = hierarchy(opspace(sym))
    names = ["J", "Jbar", "Jbar_inv", "Lambda", "mu", "mu_bar", "B", "dB", "F_ext"]
    f = ca.Function("hierarchy", [sym.q, sym.dq, h.tau_ext], [getattr(h, n) for n in names])

    def evaluate(q, v, tau_ext=None):
        out = f(q, v, np.zeros(robot.nv) if tau_ext is None else tau_ext)
        return {n: np.array(x) for n, x in zip(names, out)} | {"F_ext": np.array(out[-1]).ravel()}

    return h, evaluate


@pytest.fixture(scope="module")
def compiled(robot, tmp_path_factory):
    """The ``hierarchy`` draft generated, compiled and loaded."""
    scales = task_scales(robot)
    prefix = "g1_upper_hierarchy_test"
    functions = make_functions(robot, lambda sym: [hierarchy_draft(prefix, opspace(sym, scales=scales))])
    spec = ControllerSpec(robot=robot, controller="hierarchy_test", prefix=prefix, functions=functions,
                          config={"law": "hierarchy_test"})
    return symosc.load(write_folder(render(spec), tmp_path_factory.mktemp("generated") / "g1_upper" / "hierarchy_test"))


def blocks(h, X):
    """(i, j, block) of a stacked matrix for every pair of levels."""
    r = len(h.offsets) - 1
    return [(i, j, X[h.offsets[i - 1]:h.offsets[i], h.offsets[j - 1]:h.offsets[j]])
            for i in range(1, r + 1) for j in range(1, r + 1)]


def test_hierarchy_config_is_square(robot):
    dims = [task.dim for task in robot.tasks]
    assert dims == [6, 6, 3, 2] and sum(dims) == robot.nv == 17
    assert robot.tasks[3].rows == (robot.joint_names.index("left_shoulder_roll_joint"),
                                   robot.joint_names.index("right_shoulder_roll_joint"))


def test_stacked_jacobian_conditioning(robot, symbolic):
    """J (3) = Pinocchio's stacked task rows, and invertible at the rest posture, near it and
    over the joint-limit box; prints σ_min(J) (reported in hierarchy.toml)."""
    _, evaluate = symbolic
    rng = np.random.default_rng(0)
    q_rest = np.asarray(robot.q_rest)
    near = [q_rest + rng.uniform(-SPREAD, SPREAD, robot.nv) for _ in range(500)]
    box = [random_state(robot.model, rng)[0] for _ in range(2000)]
    for q in [q_rest] + near[:20]:
        assert relative(evaluate(q, np.zeros(robot.nv))["J"], oracle(robot, q)["J"]) < 1e-12
    sigma = {name: np.array([np.linalg.svd(oracle(robot, q)["J"], compute_uv=False)[[0, -1]] for q in qs])
             for name, qs in (("rest", [q_rest]), ("near", near), ("box", box))}
    for name, s in sigma.items():
        smallest = s[:, 1]
        print(f"{name}: sigma_min min {smallest.min():.3g}, 1 % {np.percentile(smallest, 1):.3g}, "
              f"median {np.median(smallest):.3g}; cond median {np.median(s[:, 0] / smallest):.3g}")
        assert np.all(smallest > 0.0)
    assert sigma["rest"][0, 0] / sigma["rest"][0, 1] < MAX_CONDITION  # well-conditioned at rest


def test_properties(robot, symbolic):
    """J̄ M⁻¹ J̄ᵀ = diag{Λ_i⁻¹} (dynamic consistency), J̄ J̄⁻¹ = I, B lower block-triangular with
    identity diagonal blocks and J̄ = B J, Jᵀ F_ext = τ_ext, Λ̇ − 2μ̄ and Λ̇ − 2μ skew-symmetric."""
    h, evaluate = symbolic
    worst = {}

    def record(key, value):
        worst[key] = max(worst.get(key, 0.0), value)

    for q, v, tau_ext in states(robot, 20, seed=3):
        out = evaluate(q, v, tau_ext)
        M = oracle(robot, q)["M"]
        inverse_inertia = out["Jbar"] @ np.linalg.solve(M, out["Jbar"].T)
        Lambda_inv = np.linalg.inv(out["Lambda"])
        scale = np.max(np.abs(inverse_inertia))
        for i, j, block in blocks(h, inverse_inertia):
            expected = Lambda_inv[h.offsets[i - 1]:h.offsets[i], h.offsets[j - 1]:h.offsets[j]]
            record("JMJ block-diagonal", np.max(np.abs(block - expected)) / scale)
        record("Jbar Jbar_inv = I", np.max(np.abs(out["Jbar"] @ out["Jbar_inv"] - np.eye(robot.nv))))
        for i, j, block in blocks(h, out["B"]):
            expected = np.eye(block.shape[0]) if i == j else np.zeros(block.shape) if j > i else None
            if expected is not None:
                record("B structure", np.max(np.abs(block - expected)))
        record("Jbar = B J", relative(out["B"] @ out["J"], out["Jbar"]))
        record("J^T F_ext = tau_ext", relative(out["J"].T @ out["F_ext"], tau_ext))
        dLambda = rate(lambda x: evaluate(x, v)["Lambda"], q, v)
        for key in ("mu_bar", "mu"):
            S = dLambda - 2 * out[key]
            record(f"dLambda - 2 {key} skew", np.max(np.abs(S + S.T)) / max(1.0, np.max(np.abs(dLambda))))
        assert np.max(np.abs(out["mu"] - out["mu_bar"])) > 1e-3 * np.max(np.abs(out["mu_bar"]))  # μ ≠ μ̄
    print(worst)
    assert worst["dLambda - 2 mu_bar skew"] < 1e-8 and worst["dLambda - 2 mu skew"] < 1e-8, worst
    assert max(worst.values()) < 1e-9, worst


def test_task_space_dynamics(robot, symbolic):
    """Wu eq. (7a): Λ v̇ + μ v = J̄⁻ᵀ(τ + τ_ext − g) with v = J̄ q̇ and q̈ from Pinocchio's ABA
    (v̇ = J̄ q̈ + J̄̇ q̇, J̄̇ by central differences)."""
    _, evaluate = symbolic
    data = robot.model.createData()
    rng = np.random.default_rng(5)
    worst = 0.0
    for q, v, tau_ext in states(robot, 10, seed=4):
        tau = 10.0 * rng.standard_normal(robot.nv)
        out = evaluate(q, v)
        ddq = pin.aba(robot.model, data, q, v, tau + tau_ext)
        dJbar = rate(lambda x: evaluate(x, v)["Jbar"], q, v)
        velocity, acceleration = out["Jbar"] @ v, out["Jbar"] @ ddq + dJbar @ v
        g = pin.computeGeneralizedGravity(robot.model, data, q)
        right = out["Jbar_inv"].T @ (tau + tau_ext - g)
        worst = max(worst, relative(out["Lambda"] @ acceleration + out["mu"] @ velocity, right))
    assert worst < 1e-9, worst


def test_compiled_matches_symbolic_and_numpy(robot, symbolic, compiled):
    """The generated ``hierarchy`` function = the SX evaluation (1e-12) and numpy (1e-9)."""
    h, evaluate = symbolic
    meta = next(f for f in compiled.meta["functions"] if f["role"] == "hierarchy")
    assert meta["name"] == "g1_upper_hierarchy_test_hierarchy"
    assert [p["name"] for p in meta["inputs"]] == ["q", "dq", "tau_ext"]
    assert [p["name"] for p in meta["outputs"]] == ["Lambda", "mu", "mu_bar", "B", "dB", "F_ext", "status"]
    worst_symbolic, worst_numpy = 0.0, {}
    for q, v, tau_ext in states(robot, 10, seed=6):
        out = compiled.hierarchy(q=q, dq=v, tau_ext=tau_ext)
        assert out["status"][0] == 0
        sx = evaluate(q, v, tau_ext)
        ref = wu_oracle(robot, q, v, tau_ext)
        for key in ("Lambda", "mu", "mu_bar", "B", "dB", "F_ext"):
            worst_symbolic = max(worst_symbolic, relative(out[key].reshape(sx[key].shape), sx[key]))
        for key in ("Lambda", "mu", "B", "dB", "F_ext"):
            worst_numpy[key] = max(worst_numpy.get(key, 0.0), relative(out[key].reshape(ref[key].shape), ref[key]))
        for i, j, block in blocks(h, ref["B"]):  # numpy's J̄ J⁻¹: lower block-triangular, identity diagonal
            if j >= i:
                expected = np.eye(block.shape[0]) if i == j else np.zeros(block.shape)
                worst_numpy["B structure"] = max(worst_numpy.get("B structure", 0.0), np.max(np.abs(block - expected)))
    print(worst_symbolic, worst_numpy)
    assert worst_symbolic < 1e-12
    assert max(worst_numpy.values()) < 1e-9, worst_numpy


def test_stacked_law_products_equal_numpy(robot):
    """StackedLaw (block LDLᵀ of J M⁻¹ Jᵀ, products only) = numpy's matrices times vectors:
    Λ_i (7b) and Δ_i = Λ_i⁻¹, B (10), Ḃ y (10d, central differences), μ̄ y (10b, Pinocchio's C
    and J̄̇ by central differences), F_ext (4), J̄ᵀ f and J̄⁻ᵀ x (5-6), status 0; to 1e-9."""
    sym = symbolic_model(robot)
    s = stacked_law(opspace(sym))
    n = robot.nv
    y, f, tau_ext = ca.SX.sym("y", n), ca.SX.sym("f", n), ca.SX.sym("tau_ext", n)
    outputs = {"Lambda": ca.diagcat(*s.Lambda), "Delta": ca.diagcat(*s.Delta), "B": s.B, "dB y": s.dB(y),
               "mu_bar y": s.mu_bar(y), "F_ext": s.F_ext(tau_ext), "Jbar^T f": s.Jbar_T(f),
               "Jbar^-T f": s.Jbar_inv_T(f), "status": s.status}
    function = ca.Function("stacked", [sym.q, sym.dq, y, f, tau_ext], list(outputs.values()))
    rng = np.random.default_rng(8)
    worst = {}
    for q, v, torque in states(robot, 8, seed=9):
        ref = wu_oracle(robot, q, v, torque)
        mu_bar = np.zeros((n, n))
        for i in range(len(s.Lambda)):
            mu_bar[s.rows(i), s.rows(i)] = ref["mu"][s.rows(i), s.rows(i)]  # (10b)
        yv, fv = rng.standard_normal(n), rng.standard_normal(n)
        out = dict(zip(outputs, (np.array(x) for x in function(q, v, yv, fv, torque))))
        expected = {"Lambda": ref["Lambda"], "Delta": np.linalg.inv(ref["Lambda"]), "B": ref["B"],
                    "dB y": ref["dB"] @ yv, "mu_bar y": mu_bar @ yv, "F_ext": ref["F_ext"],
                    "Jbar^T f": ref["Jbar"].T @ fv, "Jbar^-T f": ref["Jbar_inv"].T @ fv}
        for key, value in expected.items():
            worst[key] = max(worst.get(key, 0.0), relative(out[key].reshape(value.shape), value))
        assert out["status"].item() == 0
    print(worst)
    assert max(worst.values()) < 1e-9, worst


def test_not_square_is_one_line_input_error():
    robot = load_robot("g1_upper", config=DATA / "g1_three_tasks.toml")  # 6 + 3 + 2 = 11 ≠ 17
    with pytest.raises(InputError) as error:
        hierarchy(opspace(symbolic_model(robot)))
    message = str(error.value)
    assert "\n" not in message and "field tasks" in message and "nv = 17" in message and "got 11" in message
