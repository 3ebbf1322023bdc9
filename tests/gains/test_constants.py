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
