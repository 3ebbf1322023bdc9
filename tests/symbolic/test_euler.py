"""Euler-angle coordinates and the orientation-only analytic Jacobian (admittance paper
eq. 39) against Pinocchio's roll-pitch-yaw maps, numpy reconstructions of R(O) and finite
differences; the representation singularity keeps the outputs finite."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from euler_oracle import divisor, numpy_euler, rotation_of, world_rates
from symosc.robot import load_robot
from symosc.symbolic import symbolic_model
from symosc.symbolic.euler import (
    CONVENTIONS, SINGULARITY_TOLERANCE, analytic_jacobian, euler_angles, inverse_rate_map, rate_map,
)


def euler_function(sym, frame: str, convention: str) -> ca.Function:
    rows = analytic_jacobian(sym, frame, convention)
    return ca.Function("euler", [sym.q, sym.dq], [rows.O, rows.Ja, rows.dJadq, rows.singular])


def evaluate(function, q, v):
    O, Ja, dJadq, singular = function(q, v)
    return np.ravel(O), np.asarray(Ja), np.ravel(dJadq), float(singular)


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_angles_reconstruct_the_rotation_and_match_pinocchio_rpy(convention):
    """10000 uniform random rotations and the two gimbal locks: R(O(R)) = R; xyz = rpy."""
    rng = np.random.default_rng(3)
    R_s = ca.SX.sym("R", 3, 3)
    angles = ca.Function("O", [R_s], [euler_angles(R_s, convention)])
    rotations = [pin.exp3(rng.standard_normal(3) * rng.uniform(0, np.pi)) for _ in range(10000)]
    locks = [rotation_of([0.3, b, -1.1], convention) for b in ((np.pi / 2, -np.pi / 2) if convention == "xyz"
                                                                  else (0.0, np.pi))]
    worst_R, worst_rpy = 0.0, 0.0
    for R in rotations + locks:
        O = np.ravel(angles(R))
        assert np.all(np.isfinite(O))
        worst_R = max(worst_R, np.abs(rotation_of(O, convention) - R).max())
        assert -np.pi <= O.min() and O.max() <= np.pi
        assert (-np.pi / 2 <= O[1] <= np.pi / 2) if convention == "xyz" else (0 <= O[1] <= np.pi)
        if convention == "xyz" and abs(np.cos(O[1])) > 1e-3:
            worst_rpy = max(worst_rpy, np.abs(O - pin.rpy.matrixToRpy(R)).max())
    assert worst_R < 1e-13, worst_R  # measured 2.9e-14 (zyz, rounding of α near the lock)
    assert worst_rpy < 1e-11, worst_rpy


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_rate_map_and_its_bounded_inverse(convention):
    """T(O) gives ω of numeric differences of R(O); xyz T equals Pinocchio's RPY Jacobian
    (WORLD); the closed-form T⁻¹ inverts it away from the lock and stays bounded at it."""
    rng = np.random.default_rng(4)
    O_s = ca.SX.sym("O", 3)
    T_inv_s, c_s = inverse_rate_map(O_s, convention)
    maps = ca.Function("maps", [O_s], [rate_map(O_s, convention), T_inv_s, c_s])
    for _ in range(2000):
        O = rng.uniform(-np.pi, np.pi, 3)
        dO = rng.standard_normal(3)
        T, T_inv, c = (np.asarray(x) for x in maps(O))
        c = c.item()
        assert abs(c - divisor(O, convention)) < 1e-15
        assert np.abs(T @ dO - world_rates(O, dO, convention)).max() < 1e-8
        if convention == "xyz":
            assert np.abs(T - pin.rpy.computeRpyJacobian(O, pin.WORLD)).max() < 1e-15
        if abs(c) >= SINGULARITY_TOLERANCE:
            assert np.abs(T_inv @ T - np.eye(3)).max() < 1e-12 / abs(c)
    for beta in ((np.pi / 2, -np.pi / 2) if convention == "xyz" else (0.0, np.pi)):
        T_inv = np.asarray(maps(np.array([0.7, beta, -0.4]))[1])
        assert np.all(np.isfinite(T_inv)) and np.abs(T_inv).max() <= 2 / SINGULARITY_TOLERANCE


@pytest.mark.parametrize("name,frame", [("exo4", "ee"), ("panda", "panda_hand")])
@pytest.mark.parametrize("convention", CONVENTIONS)
def test_analytic_jacobian_against_finite_differences_and_pinocchio(name, frame, convention):
    """Ja = ∂O/∂q (central differences, relative 1e-7), Ja = T⁻¹ J_gω with Pinocchio's
    RPY inverse for xyz (1e-10), J̇a q̇ = d/dt Ja(q + t q̇) q̇ (central differences) and the
    numpy T⁻¹(J̇_gω q̇ − Ṫ Ȯ) (1e-10); states with |cos β| (|sin β|) > 0.1."""
    robot = load_robot(name)
    model = robot.model
    function = euler_function(symbolic_model(robot), frame, convention)
    rng = np.random.default_rng(5)
    checked, h = 0, 1e-6
    worst = {"fd": 0.0, "numpy": 0.0, "dfd": 0.0, "dnumpy": 0.0}
    while checked < 40:
        q, v = random_state(model, rng)
        O, Ja, dJadq, singular = evaluate(function, q, v)
        O_ref, Ja_ref, dJadq_ref, R = numpy_euler(model, q, v, frame, convention)
        if abs(divisor(O, convention)) < 0.1:
            continue
        checked += 1
        assert singular == 0
        assert np.abs(rotation_of(O, convention) - R).max() < 1e-13
        scale = max(1.0, np.abs(Ja_ref).max())
        central = np.column_stack([
            (evaluate(function, q + h * e, v)[0] - evaluate(function, q - h * e, v)[0]) / (2 * h)
            for e in np.eye(model.nv)])
        worst["fd"] = max(worst["fd"], np.abs(Ja - central).max() / scale)
        worst["numpy"] = max(worst["numpy"], np.abs(Ja - Ja_ref).max() / scale)
        rate = (evaluate(function, q + h * v, v)[1] @ v - evaluate(function, q - h * v, v)[1] @ v) / (2 * h)
        dscale = max(1.0, np.abs(dJadq_ref).max())
        worst["dfd"] = max(worst["dfd"], np.abs(dJadq - rate).max() / dscale)
        worst["dnumpy"] = max(worst["dnumpy"], np.abs(dJadq - dJadq_ref).max() / dscale)
        if convention == "xyz":
            assert np.abs(O - O_ref).max() < 1e-12
    assert worst["fd"] < 1e-7 and worst["dfd"] < 1e-6, worst
    assert worst["numpy"] < 1e-10 and worst["dnumpy"] < 1e-10, worst


def test_exo4_gimbal_lock_is_flagged_and_finite():
    """exo4 at q3 = 0 has R = Rz(q1) Ry(−q2 − q4): xyz β = −(q2 + q4), so q2 + q4 = ±π/2 is
    the xyz lock; q2 = q4 = 0 (R = Rz(q1 + q3)) is the zyz lock (β = 0)."""
    robot = load_robot("exo4")
    sym = symbolic_model(robot)
    xyz, zyz = euler_function(sym, "ee", "xyz"), euler_function(sym, "ee", "zyz")
    v = np.array([0.3, -0.2, 0.5, 0.1])
    for q2 in (0.5, -0.7):
        q = np.array([0.4, q2, 0.0, np.sign(q2) * np.pi / 2 - q2])
        O, Ja, dJadq, singular = evaluate(xyz, q, v)
        assert singular == 1 and abs(abs(O[1]) - np.pi / 2) < 1e-12
        assert np.all(np.isfinite(Ja)) and np.all(np.isfinite(dJadq)) and np.abs(Ja).max() < 1e4
        assert evaluate(zyz, q, v)[3] == 0
    O, Ja, dJadq, singular = evaluate(zyz, np.array([0.4, 0.0, 0.3, 0.0]), v)
    assert singular == 1 and abs(O[1]) < 1e-12 and np.all(np.isfinite(Ja)) and np.all(np.isfinite(dJadq))
    # Just outside the tolerance the flag is off and Ja is the exact T⁻¹ J_gω.
    q = np.array([0.4, 0.5, 0.0, np.pi / 2 - 0.5 - 2 * SINGULARITY_TOLERANCE])
    O, Ja, _, singular = evaluate(xyz, q, v)
    assert singular == 0
    assert np.abs(Ja - numpy_euler(robot.model, q, v, "ee", "xyz")[1]).max() < 1e-9
