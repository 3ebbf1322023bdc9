"""Robot constants of the gain conditions: exact values, guaranteed bounds, evaluators."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.gains.constants import DEFINITIONS, inertia_trace_bound, jacobian_norm_bound, robot_constants
from symosc.gains.sampling import pinocchio_evaluator, sample_box, sample_states


def test_arm1_constants_are_the_closed_forms():
    """Vuong Fig. 1: A = m_rod l²/3 + m_tip l² + I_tip (constant), J = l cos q, k_J = l."""
    robot = symosc.load_robot("arm1")
    s = sample_states(robot, 10_000)
    c = robot_constants(robot, s)
    l, a = 0.5, 0.1 * 0.25 / 3 + 1.0 * 0.25 + 0.00016
    assert c["lambda_min_Ahat"].value == pytest.approx(a, rel=1e-5)
    assert c["lambda_max_Ainv"].value == pytest.approx(1 / a, rel=1e-5)
    assert c["k_J"].value == pytest.approx(l, rel=1e-12)
    assert c["k_J"].guaranteed == pytest.approx(l, rel=1e-12)  # link-length bound is tight here
    assert c["sigma"].value == pytest.approx(l * l / a, rel=1e-5)
    assert c["k_H"].value == pytest.approx(l, rel=1e-5)  # k_J λ_max(A⁻¹) λ_max(Â) with Â = A


@pytest.mark.parametrize("name", ["pa10", "panda", "ur5"])
def test_guaranteed_bounds_hold_on_fresh_states(name):
    robot = symosc.load_robot(name)
    kj, _ = jacobian_norm_bound(robot)
    trace, _ = inertia_trace_bound(robot)
    s = sample_states(robot, 10_000, seed=123)
    assert np.linalg.norm(s.J, 2, axis=(1, 2)).max() <= kj * (1 + 1e-12)
    assert np.linalg.eigvalsh(s.A)[:, -1].max() <= trace * (1 + 1e-12)
    assert np.trace(s.A, axis1=1, axis2=2).max() <= trace * (1 + 1e-12)


def test_optimisation_refines_the_sampled_values_and_attains_them():
    robot = symosc.load_robot("pa10")
    s = sample_states(robot, 10_000, seed=0)
    c = robot_constants(robot, s)
    evaluate = pinocchio_evaluator(robot)
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for name in ("lambda_min_Ahat", "lambda_max_Ahat", "lambda_max_Ainv", "k_J", "sigma"):
        _, sense, fn = DEFINITIONS[name]
        const = c[name]
        assert sense * (const.value - const.sampled) >= -1e-12  # never worse than sampling
        q = np.array(const.argq)
        assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12)
        M, J = evaluate(q)
        assert float(fn(M[None], M[None], J[None])[0]) == pytest.approx(const.value, rel=1e-9)


def test_sampler_takes_any_callable_and_a_batch_evaluator():
    robot = symosc.load_robot("pa10")
    base = pinocchio_evaluator(robot)
    calls = []

    def custom(q):
        calls.append(1)
        return base(q)

    def batch(qs):
        pairs = [base(q) for q in qs]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    custom_batch = lambda q: base(q)  # noqa: E731
    custom_batch.batch = batch
    a = sample_states(robot, 300, evaluator=custom)
    b = sample_states(robot, 300, evaluator=custom_batch)
    assert len(calls) == 300
    assert np.allclose(a.A, b.A) and np.allclose(a.J, b.J)
    qs = sample_box(robot, 300)
    data = robot.model.createData()
    M = pin.crba(robot.model, data, qs[7])
    assert np.allclose(a.A[7], np.triu(M) + np.triu(M, 1).T)


def test_compiled_batch_evaluator_matches_pinocchio(tmp_path):
    from symosc.gains.sampling import compiled_evaluator

    robot = symosc.load_robot("pa10")
    controller = symosc.load(symosc.generate(robot, "osc", out=tmp_path))
    a = sample_states(robot, 2000, evaluator=compiled_evaluator(controller))
    b = sample_states(robot, 2000)
    assert np.max(np.abs(a.A - b.A)) < 1e-12 and np.max(np.abs(a.J - b.J)) < 1e-12


def _regular_rpy_jacobians(robot, samples, floor=0.01):
    """Oracle J_aω = T⁻¹ J_gω of the euler task from Pinocchio's rpy maps, on the sampled
    states with |cos β| >= floor (the regular ones: there T⁻¹ is not bounded)."""
    model, data = robot.model, robot.model.createData()
    task = robot.tasks[0]
    frame = model.getFrameId(task.frame)
    keep, Js = [], []
    for k, q in enumerate(samples.q):
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        O = pin.rpy.matrixToRpy(data.oMf[frame].rotation)
        if abs(np.cos(O[1])) >= floor:
            keep.append(k)
            Js.append((pin.rpy.computeRpyJacobianInverse(O, pin.WORLD) @ J[3:])[list(task.rows)])
    return np.array(keep), np.array(Js)


def test_euler_task_constants_equal_pinocchio_rpy():
    """exo4's euler task (α, β, γ): the sampled J is T⁻¹ J_gω, and k_J, σ, Ω_x (with a
    ±20 % controller model) equal numpy on Pinocchio's computeRpyJacobianInverse."""
    import dataclasses

    from symosc.gains.sampling import model_robot

    robot = symosc.load_robot("exo4")
    assert robot.tasks[0].kind == "euler" and robot.tasks[0].convention == "xyz"
    model, label = model_robot(robot, mass_error=0.2, seed=4)
    s = sample_states(robot, 2000, seed=1, model=model, model_label=label)
    keep, J = _regular_rpy_jacobians(robot, s)
    assert len(keep) > 1900
    np.testing.assert_allclose(s.J[keep], J, rtol=0, atol=1e-12 * np.abs(J).max())
    s = dataclasses.replace(s, q=s.q[keep], A=s.A[keep], Ahat=s.Ahat[keep], J=s.J[keep])
    c = robot_constants(robot, s, model=model, names=("k_J", "sigma", "omega_x_max", "omega_x_min"), optimise=False)
    A, Ah = s.A, s.Ahat
    H = J @ np.linalg.inv(A)  # J A⁻¹
    Lambda_inv, Lambda_hat = H @ np.swapaxes(J, 1, 2), np.linalg.inv(J @ np.linalg.solve(Ah, np.swapaxes(J, 1, 2)))
    omega = np.array([np.sort(np.linalg.eigvals(a @ b).real) for a, b in zip(Lambda_inv, Lambda_hat)])
    assert c["k_J"].value == pytest.approx(np.linalg.norm(J, 2, axis=(1, 2)).max(), rel=1e-12)
    assert c["sigma"].value == pytest.approx(np.linalg.eigvalsh(H @ Ah @ np.swapaxes(H, 1, 2))[:, -1].max(), rel=1e-10)
    assert c["omega_x_max"].value == pytest.approx(omega[:, -1].max(), rel=1e-10)
    assert c["omega_x_min"].value == pytest.approx(omega[:, 0].min(), rel=1e-10)


def test_euler_jacobian_bound_holds_where_the_box_reaches_the_lock():
    """exo4's box reaches |cos β| = 0: the sampled ‖J_aω‖ grows to ~1/tol there (the linear
    rows of J_g would stay below 1 m), and the guaranteed bound still holds."""
    robot = symosc.load_robot("exo4")
    s = sample_states(robot, 10_000)
    norms = np.linalg.norm(s.J, 2, axis=(1, 2))
    bound, text = jacobian_norm_bound(robot)
    assert np.all(np.isfinite(norms)) and norms.max() <= bound * (1 + 1e-12)
    assert norms.max() > 100.0 and "cos β" in text


def test_pantilt_euler_jacobian_is_the_constant_eq_43():
    """pantilt: J_aω of (β, γ) is [[0, −1], [1, 0]] on the whole box (admittance paper eq. (43)),
    so k_J = 1 and σ = sup λ_max(A⁻¹) with Â = A."""
    robot = symosc.load_robot("pantilt")
    s = sample_states(robot, 2000)
    np.testing.assert_allclose(s.J, np.broadcast_to([[0.0, -1.0], [1.0, 0.0]], s.J.shape), atol=1e-15)
    c = robot_constants(robot, s, names=("k_J", "sigma", "lambda_max_Ainv"), optimise=False)
    assert c["k_J"].value == pytest.approx(1.0, rel=1e-14)
    assert c["sigma"].value == pytest.approx(c["lambda_max_Ainv"].value, rel=1e-12)
