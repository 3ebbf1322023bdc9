"""Controller tpfl (Basso & Pettersen: eqs. 65-66, 71, 73-74, 77, 86, 91, 97-100, Algorithm 1) on aiauv.

Oracles: the numpy law of tests/tpfl_oracle.py (Pinocchio + numeric hydrodynamics, scipy's
pivoted QR, Algorithm 1 with the dropped rows removed, numpy inverses); the Sentis–Khatib
law (20)-(25) in numpy; numpy's inverse of A; a closed loop on the rigid model (Pinocchio
CRBA/RNEA + symosc.hydro, RK4) against the analytic solution of (100).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import symosc
import tpfl_oracle as oracle
from conftest import random_state
from symosc.codegen.render import render, write_folder
from symosc.controllers import build_controller
from symosc.controllers.osc import configuration_error
from symosc.controllers.tpfl import build_tpfl
from symosc.errors import InputError
from symosc.robot import load_robot

SIZES = (6, 3, 8)
POSES = ("x1_d", "R1_d", "x2_d", "x3_d")


@pytest.fixture(scope="module")
def robot():
    return load_robot("aiauv")


@pytest.fixture(scope="module")
def controller(robot, tmp_path_factory):
    return symosc.load(symosc.generate(robot, "tpfl", out=tmp_path_factory.mktemp("tpfl")))


def references(robot, q, rng, sizes=SIZES, spread=1.0):
    """Seeded references near the current task values, random σ̇_d, σ̈_d."""
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    ee, base = (data.oMf[model.getFrameId(name)] for name in ("ee", "base_link"))
    out = {"x1_d": ee.translation + spread * 0.05 * rng.standard_normal(3),
           "R1_d": pin.exp3(spread * 0.3 * rng.standard_normal(3)) @ ee.rotation,
           "x2_d": base.translation + spread * 0.05 * rng.standard_normal(3),
           "x3_d": q[7:] + spread * 0.1 * rng.standard_normal(8)}
    for i, m in enumerate(sizes, start=1):
        out[f"v{i}_d"] = rng.standard_normal(m)
        out[f"a{i}_d"] = rng.standard_normal(m)
    return out


def gains(rng, sizes=SIZES):
    out = {f"Kp{i}": rng.uniform(0.01, 1.0, m) for i, m in enumerate(sizes, start=1)}
    out.update({f"Kd{i}": rng.uniform(0.1, 2.0, m) for i, m in enumerate(sizes, start=1)})
    return out


def relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


def check_state(robot, controller, q, v, inputs, K):
    """Compiled τ, E_i, A, b, A_inv vs the numpy oracle at one state; returns the masks."""
    out = controller.tau(q=q, dq=v, **inputs, **K)
    ops = controller.opspace(q=q, dq=v, **{name: inputs[name] for name in POSES})
    tau, masks, A, b = oracle.tpfl(robot, robot.tasks, q, v, inputs, K)
    assert out["status"][0] == 0.0 and ops["status"][0] == 0.0
    for i, E in enumerate(masks, start=1):
        assert np.array_equal(ops[f"E{i}"], E)
    assert relative(out["tau"], tau) < 1e-9
    assert relative(ops["A"], A) < 1e-9  # incl. the zero blocks above the diagonal (eq. 66)
    assert relative(ops["b"], b) < 1e-9
    m = A.shape[0]
    assert np.max(np.abs(ops["A"] @ ops["A_inv"] - np.eye(m))) < 1e-9
    assert relative(ops["A_inv"], np.linalg.inv(ops["A"])) < 1e-9
    return masks


def test_tau_and_feedback_form_match_numpy_on_random_states(robot, controller):
    """At 20 seeded states: τ, E_i, A, b, A_inv as the oracle; Σ m̌_i = 14 = nv (Corollary 2,
    Basso Sec. 5: y_1 and y_3 always compatible) so E_3 drops 3 of the 8 joint rows."""
    rng = np.random.default_rng(7)
    dropped = set()
    for _ in range(20):
        q, v = random_state(robot.model, rng)
        masks = check_state(robot, controller, q, v, references(robot, q, rng), gains(rng))
        assert sum(E.sum() for E in masks) == robot.nv
        assert masks[0].all() and masks[1].all() and masks[2].sum() == 5
        dropped.add(tuple(np.flatnonzero(masks[2] == 0)))
    assert len(dropped) > 3  # which joint rows are dropped changes with the state


def test_gains_default_to_robot_toml(robot, controller):
    """Omitted K_p, K_d, σ̇_d, σ̈_d are robot.toml's K_p = 0.04, K_d = 0.4 (Basso Sec. 5) and 0."""
    rng = np.random.default_rng(12)
    q, v = random_state(robot.model, rng)
    poses = {name: x for name, x in references(robot, q, rng).items() if name in POSES}
    K = {f"K{kind}{i}": np.full(m, value) for i, m in enumerate(SIZES, start=1)
         for kind, value in (("p", 0.04), ("d", 0.4))}
    zeros = {f"{kind}{i}_d": np.zeros(m) for i, m in enumerate(SIZES, start=1) for kind in "va"}
    tau = controller.tau(q=q, dq=v, **poses)["tau"]
    assert np.array_equal(tau, controller.tau(q=q, dq=v, **poses, **K, **zeros)["tau"])
    assert relative(tau, oracle.tpfl(robot, robot.tasks, q, v, {**poses, **zeros}, K)[0]) < 1e-9


def test_incompatible_base_task_loses_its_x_direction(robot, controller):
    """Arm straight along world x (joints ~1e-7 rad, base level): the base position task can
    no longer move along the arm with the end-effector pose held, so Algorithm 1 drops its
    x row (E_2 = (0, 1, 1)) and gives it to the joint task (E_3 keeps 6 rows); τ, A, b and
    A_inv still match the oracle, A A_inv = I."""
    rng = np.random.default_rng(8)
    for _ in range(5):
        q = robot.q_rest.copy()
        q[0:3] = rng.uniform(-1, 1, 3)
        q[3:7] = [*(1e-7 * rng.standard_normal(3)), 1.0]
        q[3:7] /= np.linalg.norm(q[3:7])
        q[7:] = 1e-7 * rng.standard_normal(8)
        v = rng.standard_normal(robot.nv)
        masks = check_state(robot, controller, q, v, references(robot, q, rng), gains(rng))
        assert np.array_equal(masks[1], [0, 1, 1]) and masks[2].sum() == 6 and masks[0].all()


def test_compatible_tasks_equal_sentis_khatib(robot, tmp_path):
    """With compatible tasks (ee pose, base position; bent random states: E = 1), the
    feedback-linearizing law (71), (77), (38) equals the Sentis–Khatib law (20)-(25)
    (Basso Sec. 4.2)."""
    tasks = robot.tasks[:2]
    spec = build_tpfl(robot, tasks)
    controller = symosc.load(write_folder(render(spec), tmp_path / "aiauv" / "tpfl"))
    rng = np.random.default_rng(9)
    for _ in range(20):
        q, v = random_state(robot.model, rng)
        inputs = {k: x for k, x in references(robot, q, rng, SIZES[:2]).items() if k != "x3_d"}
        K = gains(rng, SIZES[:2])
        out = controller.tau(q=q, dq=v, **inputs, **K)
        ops = controller.opspace(q=q, dq=v, **{name: inputs[name] for name in POSES[:3]})
        assert ops["E1"].all() and ops["E2"].all()
        expected = oracle.sentis_khatib(robot, tasks, q, v, inputs, K)
        assert relative(out["tau"], expected) < 1e-9
        assert relative(out["tau"], oracle.tpfl(robot, tasks, q, v, inputs, K)[0]) < 1e-9


def _rate(robot, controller, q, v, inputs):
    """(q̇, v̇) of the rigid model with hydrodynamics under the compiled τ; q̇ = J_ξ(q) v
    (Basso eq. 90: ṗ = R v, quaternion (ε, η) rates ½(η ω + ε × ω, −ε·ω), θ̇)."""
    tau = controller.tau(q=q, dq=v, **inputs)["tau"]
    M, h = oracle.dynamics(robot, q, v)
    x, y, z, w = q[3:7]
    R = pin.Quaternion(w, x, y, z).toRotationMatrix()
    eps, omega = q[3:6], v[3:6]
    dq = np.concatenate([R @ v[0:3], 0.5 * (w * omega + np.cross(eps, omega)), [-0.5 * eps @ omega], v[6:]])
    return dq, np.linalg.solve(M, tau - h)


def test_closed_loop_gives_decoupled_linear_error_dynamics(robot, controller):
    """Rigid model + hydrodynamics, RK4 (dt 4 ms, 3 s), constant references, K_p = 4, K_d = 4
    (ω = 2 rad/s, critically damped): while E_i stays constant, every kept row of every
    task error follows y(t) = (y₀ + (ẏ₀ + ω y₀) t) e^{−ωt}, the solution of Basso eq. (100)."""
    rng = np.random.default_rng(10)
    q, _ = random_state(robot.model, rng, margin=0.5)
    v = 0.1 * rng.standard_normal(robot.nv)
    inputs = {k: x for k, x in references(robot, q, rng).items() if k[0] not in "va"}
    inputs.update({f"Kp{i}": np.full(m, 4.0) for i, m in enumerate(SIZES, start=1)})
    inputs.update({f"Kd{i}": np.full(m, 4.0) for i, m in enumerate(SIZES, start=1)})
    omega, dt, steps = 2.0, 0.004, 750

    def errors(q, v):
        ops = controller.opspace(q=q, dq=v, **{name: inputs[name] for name in POSES})
        y = np.concatenate([ops[f"y{i}"] for i in (1, 2, 3)])
        dy = np.concatenate([ops[f"J{i}"] @ v for i in (1, 2, 3)])
        return y, dy, np.concatenate([ops[f"E{i}"] for i in (1, 2, 3)])

    y0, dy0, E0 = errors(q, v)
    assert E0.sum() == robot.nv
    worst, scale = 0.0, np.abs(y0).max()
    for n in range(1, steps + 1):
        k1 = _rate(robot, controller, q, v, inputs)
        k2 = _rate(robot, controller, q + 0.5 * dt * k1[0], v + 0.5 * dt * k1[1], inputs)
        k3 = _rate(robot, controller, q + 0.5 * dt * k2[0], v + 0.5 * dt * k2[1], inputs)
        k4 = _rate(robot, controller, q + dt * k3[0], v + dt * k3[1], inputs)
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        if n % 25:
            continue
        y, _, E = errors(q, v)
        assert np.array_equal(E, E0)
        t = n * dt
        expected = (y0 + (dy0 + omega * y0) * t) * np.exp(-omega * t)
        worst = max(worst, np.max(np.abs(y - expected)[E0 == 1]))
    assert np.abs(y0[E0 == 1]).max() > 0.05  # the errors did move
    assert worst < 1e-8 * max(1.0, scale)


def test_free_flyer_configuration_error(robot):
    """q ⊖ q_ref with a free-flyer root: p − p_ref (world) and log3(R_refᵀ R), then joints."""
    q_sym, r_sym = ca.SX.sym("q", robot.nq), ca.SX.sym("r", robot.nq)
    function = ca.Function("e", [q_sym, r_sym], [configuration_error(robot, q_sym, r_sym, free_flyer=True)])
    rng = np.random.default_rng(11)
    for _ in range(5):
        (q, _), (r, _) = random_state(robot.model, rng), random_state(robot.model, rng)
        e = np.array(function(q, r)).ravel()
        R, R_ref = (pin.Quaternion(x[6], *x[3:6]).toRotationMatrix() for x in (q, r))
        expected = np.concatenate([q[0:3] - r[0:3], pin.log3(R_ref.T @ R), q[7:] - r[7:]])
        assert np.max(np.abs(e - expected)) < 1e-12


def test_euler_task_is_refused_in_one_line():
    """exo4's task is an Euler-angle task: InputError naming the task, one line."""
    with pytest.raises(InputError, match=r"^task 'ee_orientation': controller tpfl does not take euler tasks") as error:
        build_controller(load_robot("exo4"), "tpfl")
    assert "\n" not in str(error.value)
