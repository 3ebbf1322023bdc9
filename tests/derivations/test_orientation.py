"""symosc.derivations: the sympy closed forms against Pinocchio, the paper's exact relations.

Oracles: Pinocchio's frame Jacobian (LOCAL_WORLD_ALIGNED angular rows), ``pin.rpy``
(matrixToRpy, computeRpyJacobianInverse); sympy for exact identities. "the admittance
paper" = Simplified Stable Admittance Control Using End-Effector Orientations.
"""

from __future__ import annotations

import functools
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import symosc
from symosc.derivations.errors import REFERENCE_STEP, orientation
from symosc.derivations.orientation import (analytic_jacobian_at, derive, jacobian_ideal, model_ideal,
                                            paper_model)

ROBOTS = ("pantilt", "exo4", "orient5", "orient6")


@functools.lru_cache(maxsize=None)
def derivation(name):
    return derive(symosc.load_robot(name))


def numeric(expr: sp.Matrix, symbols, q) -> np.ndarray:
    return np.array(expr.subs(dict(zip(symbols, q))).evalf(30).tolist(), dtype=float)


@pytest.mark.parametrize("name", ROBOTS)
def test_closed_forms_equal_pinocchio(name):
    """R, J_gω, O (xyz) and J_aω = T(O)⁻¹ J_gω (eq. 39) at seeded states, to 1e-12."""
    robot = symosc.load_robot(name)
    model, d = robot.model, derivation(name)
    data = model.createData()
    fid = model.getFrameId(robot.tasks[0].frame)
    rng = np.random.default_rng(39)
    checked = 0
    for q in rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, size=(12, model.nv)):
        R, O, Jw, Ja = orientation(model, data, fid, q)
        np.testing.assert_allclose(numeric(d.R, d.q, q), R, rtol=0, atol=1e-12)
        np.testing.assert_allclose(numeric(d.Jw, d.q, q), Jw, rtol=0, atol=1e-12)
        np.testing.assert_allclose(numeric(d.O, d.q, q).ravel(), O, rtol=0, atol=1e-12)
        if abs(np.cos(O[1])) > 0.1:  # J_aω grows as 1/cos β: compare on the regular part
            np.testing.assert_allclose(numeric(d.Ja, d.q, q), Ja, rtol=0, atol=1e-12)
            checked += 1
    assert checked >= 6


def test_pantilt_analytic_jacobian_is_constant_eq43():
    """R(q) = R(0, −q2, q1) exactly (eq. 9 without α's π/2 roll), and J_aω simplifies to (43)."""
    d, paper = derivation("pantilt"), paper_model("pantilt")
    assert model_ideal(d, paper) == []                      # exact for every q
    O_model = paper.C * sp.Matrix(d.q) + paper.d
    assert list(O_model) == [0, -d.q[1], d.q[0]]
    assert analytic_jacobian_at(d, O_model) == sp.Matrix([[0, 0], [0, -1], [1, 0]])
    q2 = d.q[1]
    assert sp.simplify(d.Ja - sp.Matrix([[0, 0], [0, -sp.cos(q2) / sp.Abs(sp.cos(q2))], [1, 0]])) == sp.zeros(3, 2)
    assert max(abs(x) for x in (d.lower[1], d.upper[1])) < np.pi / 2  # cos q2 > 0 on the box
    assert jacobian_ideal(d, paper.jacobians["(43)"]) == []


def test_exo4_exact_sets():
    """(10) is exact on q3 = 0 (and q4 = −π/2); (45) only at q4 = −π/2 with q3 = 0, outside
    the elbow range: factored Gröbner bases (s_i = sin q_i, c_i = cos q_i)."""
    d, paper = derivation("exo4"), paper_model("exo4")
    assert model_ideal(d, paper) == ["s3*(s4 + 1)", "c4*s3", "(c3 - 1)*(c3 + 1)*(s4 + 1)", "c4*(c3 - 1)"]
    assert sp.simplify((d.R - (sp.Matrix(d.R.tolist()).subs(d.q[2], 0))).subs(d.q[2], 0)) == sp.zeros(3, 3)
    ideal = jacobian_ideal(d, paper.jacobians["(45)"])
    assert "s4 + 1" in ideal and "c4" in ideal                # q4 = −π/2 (mod 2π)
    assert d.lower[3] > -np.pi / 2                            # not inside the limits
    assert jacobian_ideal(d, paper.jacobians["(49) J1"]) == ["1"]   # exact nowhere
    assert paper.jacobians["(49) J1+J2"] == paper.jacobians["(45)"]


@pytest.mark.parametrize("name", ["orient5", "orient6"])
def test_reference_pose_relations(name):
    """(12)/(14) hold at q_ref = 0 and J_aω(q_ref) = (46)/(47); the errors grow away from it,
    first order in the Jacobian and second order in the orientation."""
    robot = symosc.load_robot(name)
    model, paper = robot.model, paper_model(name)
    data = model.createData()
    fid = model.getFrameId("ee")
    C = np.array(paper.C.tolist(), dtype=float)
    dd = np.array(paper.d.tolist(), dtype=float).ravel()
    J_hat = C  # (46), (47): the model's coefficients
    q_ref = np.array(paper.reference)
    R, O, _, Ja = orientation(model, data, fid, q_ref)
    np.testing.assert_allclose(O, C @ q_ref + dd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(C @ q_ref + dd), rtol=0, atol=1e-12)
    np.testing.assert_allclose(Ja, J_hat, rtol=0, atol=1e-12)
    assert np.array_equal(J_hat, np.array(paper.jacobians["(46)" if name == "orient5" else "(47)"].tolist(), float))
    direction = np.ones(model.nv)
    jac, rot = [], []
    for t in (REFERENCE_STEP / 4, REFERENCE_STEP / 2, REFERENCE_STEP):
        q = q_ref + t * direction
        R, O, _, Ja = orientation(model, data, fid, q)
        jac.append(np.linalg.norm(Ja - J_hat, 2) / t)
        Re = R.T @ pin.rpy.rpyToMatrix(C @ q + dd)
        rot.append(np.arccos(np.clip((np.trace(Re) - 1) / 2, -1, 1)) / t ** 2)
    assert all(v > 0.5 for v in jac) and all(v > 0.5 for v in rot)
    assert np.ptp(jac) / np.mean(jac) < 0.3 and np.ptp(rot) / np.mean(rot) < 0.3  # orders 1 and 2


@pytest.mark.parametrize("name", ["orient5", "orient6"])
def test_new_robots_load_and_mass_matrix_spd(name):
    robot = symosc.load_robot(name)
    assert robot.nv == int(name[-1]) and robot.tasks[0].kind == "euler"
    assert robot.admittance is not None and robot.admittance.orientation_matrix is not None
    data = robot.model.createData()
    rng = np.random.default_rng(5)
    for q in rng.uniform(robot.model.lowerPositionLimit, robot.model.upperPositionLimit, size=(200, robot.nv)):
        M = pin.crba(robot.model, data, q)
        assert np.linalg.eigvalsh(np.triu(M) + np.triu(M, 1).T).min() > 1e-3


def test_orient5_generates(tmp_path):
    result = subprocess.run([sys.executable, "-m", "symosc.cli", "generate", "orient5", "--no-build",
                             "--out", str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    folder = tmp_path / "orient5" / "osc"
    assert (folder / "meta.json").is_file() and (folder / "orient5_osc.c").is_file()
