"""The branch-free pivoted Householder QR (symosc.pivoted_qr) against scipy's xGEQP3.

Oracle: scipy.linalg.qr(pivoting=True) on seeded random matrices, full-rank and of
constructed rank r < m (products of n×r and r×m factors, so the trailing |R_kk| are
round-off): the same |R| diagonal to 1e-9 relative to |R_00|, the same pivots within
the numerical rank, the same rank decision and kept-column set.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from symosc.pivoted_qr import pivoted_qr

SHAPES = [(14, 6), (14, 3), (14, 8), (5, 5), (7, 1)]


@pytest.fixture(scope="module")
def functions():
    out = {}
    for n, m in SHAPES:
        P = ca.SX.sym("P", n, m)
        t = ca.SX.sym("t")
        qr = pivoted_qr(P, t)
        out[(n, m)] = ca.Function("qr", [P, t], [qr.R_abs, qr.pivots, qr.kept])
    return out


def _check(function, P: np.ndarray, tolerance: float, expected_rank: int | None):
    R_ref, piv_ref = scipy.linalg.qr(P, pivoting=True, mode="r")
    d_ref = np.abs(np.diag(R_ref))
    threshold = tolerance * d_ref[0]
    R_abs, pivots, kept = (np.array(x).ravel() for x in function(P, threshold))
    assert np.max(np.abs(R_abs - d_ref)) <= 1e-9 * d_ref[0]
    rank_ref = int(np.sum(d_ref > threshold))
    if expected_rank is not None:
        assert rank_ref == expected_rank
    assert int(np.sum(R_abs > threshold)) == rank_ref
    assert np.array_equal(pivots[:rank_ref].astype(int), piv_ref[:rank_ref])
    assert sorted(pivots.astype(int)) == list(range(P.shape[1]))  # a permutation
    kept_ref = np.zeros(P.shape[1])
    kept_ref[piv_ref[:rank_ref]] = 1
    assert np.array_equal(kept, kept_ref)


@pytest.mark.parametrize("shape", SHAPES)
def test_full_rank_matches_scipy(functions, shape):
    rng = np.random.default_rng(3)
    for _ in range(50):
        P = rng.standard_normal(shape) * rng.uniform(0.1, 10.0, shape[1])  # unequal column scales
        _check(functions[shape], P, 1e-9, shape[1])


@pytest.mark.parametrize("shape", [s for s in SHAPES if s[1] > 1])
def test_rank_deficient_matches_scipy(functions, shape):
    rng = np.random.default_rng(4)
    n, m = shape
    for rank in range(1, m):
        for _ in range(10):
            P = rng.standard_normal((n, rank)) @ rng.standard_normal((rank, m))
            _check(functions[shape], P, 1e-9, rank)


def test_zero_matrix_and_zero_columns(functions):
    """A zero column gives |R_kk| = 0 and no NaN; an all-zero matrix keeps nothing."""
    function = functions[(14, 6)]
    R_abs, _, kept = (np.array(x).ravel() for x in function(np.zeros((14, 6)), 1e-12))
    assert np.all(R_abs == 0) and np.all(kept == 0)
    rng = np.random.default_rng(5)
    P = rng.standard_normal((14, 6))
    P[:, [1, 4]] = 0.0
    _check(function, P, 1e-9, 4)
    R_abs, _, kept = (np.array(x).ravel() for x in function(P, 1e-9))
    assert np.all(np.isfinite(R_abs)) and kept[1] == kept[4] == 0
