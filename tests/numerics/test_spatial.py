"""axis_rotation: exact entries for coordinate axes, Rodrigues' formula for unaligned ones."""

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from symosc.symbolic.spatial import axis_rotation

C, S = ca.SX.sym("c"), ca.SX.sym("s")
EPS = np.finfo(float).eps


def _is(entry: ca.SX, expected) -> bool:
    """Structural equality of an SX entry with a symbol, −symbol or numeric constant."""
    if isinstance(expected, (int, float)):
        return entry.is_constant() and float(entry) == expected
    return ca.is_equal(entry, expected, 1)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_coordinate_axis_rotation_is_exact(axis, sign):
    """RX/RY/RZ (and −axis): 1 on the axis, c on the other diagonal, ±s, 0; no arithmetic."""
    k = np.zeros(3)
    k[axis] = sign
    R = axis_rotation(k, C, S)
    a, b = (axis + 1) % 3, (axis + 2) % 3  # cyclic: R_ba = sign·s, R_ab = −sign·s
    for i in range(3):
        for j in range(3):
            if i == j:
                expected = 1.0 if i == axis else C
            elif (i, j) == (b, a):
                expected = S if sign > 0 else -S
            elif (i, j) == (a, b):
                expected = -S if sign > 0 else S
            else:
                expected = 0.0
            assert _is(R[i, j], expected), (k, i, j, str(R[i, j]))
            assert R[i, j].n_dep() <= 1  # a symbol, −symbol or constant: no arithmetic
    # and numerically the rotation by θ about k, bit for bit
    theta = 0.7
    c, s = np.cos(theta), np.sin(theta)
    expected = np.eye(3)
    expected[a, a] = expected[b, b] = c
    expected[b, a], expected[a, b] = sign * s, -sign * s
    value = np.array(ca.Function("R", [C, S], [R])(c, s))
    assert np.array_equal(value, expected)
    assert np.abs(value - _rodrigues(k, theta)).max() < 1e-15


def _rodrigues(k: np.ndarray, theta: float) -> np.ndarray:
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


def test_unaligned_axis_matches_rodrigues_and_is_orthonormal():
    rng = np.random.default_rng(3)
    for _ in range(50):
        k = rng.standard_normal(3)
        k /= np.linalg.norm(k)
        R = axis_rotation(k, C, S)
        f = ca.Function("R", [C, S], [R])
        for theta in (0.0, 1e-8, 0.3, 2.0, np.pi, -1.2):
            value = np.array(f(np.cos(theta), np.sin(theta)))
            assert np.abs(value - Rotation.from_rotvec(theta * k).as_matrix()).max() < 1e-15
            assert np.abs(value - _rodrigues(k, theta)).max() < 1e-15
            # RᵀR and det round sums of three products themselves: allow 8 ulp of 1
            assert np.abs(value.T @ value - np.eye(3)).max() < 8 * EPS
            assert abs(np.linalg.det(value) - 1) < 8 * EPS
