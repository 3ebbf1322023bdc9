"""log3 in CasADi against Pinocchio's log3, including the ±π branch and tiny angles."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from symosc.symbolic.rotation import log3, rotation_to_quaternion

R = ca.SX.sym("R", 3, 3)
LOG3 = ca.Function("log3", [R], [log3(R)])


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 1e-4, 0.5, 2.0, np.pi - 1e-4, np.pi - 1e-9, np.pi])
def test_log3_matches_pinocchio(angle):
    rng = np.random.default_rng(int(angle * 1e3) % 1000)
    for _ in range(200):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        rotation = pin.exp3(angle * axis)
        out = np.array(LOG3(rotation)).ravel()
        assert np.all(np.isfinite(out))
        if angle > np.pi - 1e-3:  # ±axis are both valid: compare the rotations and |θ|
            assert abs(np.linalg.norm(out) - angle) < 1e-6
            assert np.abs(pin.exp3(out) - rotation).max() < 1e-9
        else:
            assert np.abs(out - pin.log3(rotation)).max() < 1e-10 * max(1.0, angle)


def test_quaternion_sign_and_norm_on_random_rotations():
    f = ca.Function("q", [R], list(rotation_to_quaternion(R)))
    rng = np.random.default_rng(2)
    for _ in range(1000):
        coefficients = rng.standard_normal(4)
        rotation = pin.Quaternion(*(coefficients / np.linalg.norm(coefficients))).matrix()
        w, v = (np.array(x).ravel() for x in f(rotation))
        assert w[0] >= 0 and abs(w[0] ** 2 + v @ v - 1) < 1e-12
        q = pin.Quaternion(rotation)
        expected = np.array([q.w, q.x, q.y, q.z]) * (1 if q.w >= 0 else -1)
        assert np.abs(np.concatenate([w, v]) - expected).max() < 1e-12


@pytest.mark.parametrize("angle", [1e-14, 1e-10, 1e-8, 2e-8, 1e-6])
def test_log3_is_relatively_exact_at_tiny_angles(angle):
    """The clamped ‖v‖ (no series branch) keeps log3 exact to rounding relative to θ:
    a wrong small-angle factor (e.g. 2/w without its n²/3 term, or a clamp at 1e-7) would
    show here as a relative error ≫ 1e-15."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        rotation = pin.exp3(angle * axis)
        assert np.abs(np.array(LOG3(rotation)).ravel() - pin.log3(rotation)).max() < 1e-15 * angle
