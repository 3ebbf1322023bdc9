"""Errors of the admittance paper's orientation models over the joint-limit box, and the
joint-space PD gains of its Tables 1-2 against the discrete-time limit.

Numerics use Pinocchio (the closed forms of :mod:`symosc.derivations.orientation` equal it,
tests/derivations): O = ``pin.rpy.matrixToRpy`` (xyz), J_aω = T(O)⁻¹ J_gω with
``pin.rpy.computeRpyJacobianInverse(O, WORLD)`` (the admittance paper, eq. (39)).

Per robot and constant Jacobian Ĵ: max and RMS of ‖J_aω(q) − Ĵ‖₂ (spectral norm) over
seeded uniform samples of the box, the worst sample refined by SLSQP; per model O = C q + d:
the rotation angle of R(q)ᵀ R(C q + d) (rad) and per-angle errors (wrapped). J_aω and the
angles α, γ are unbounded near the gimbal lock cos β = 0, which lies inside the boxes of
exo4, orient5 and orient6: Jacobian and per-angle statistics are over the *regular* part
|cos β| ≥ :data:`COS_BETA_MIN` (its share of the box is reported); the rotation angle is
over the whole box.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from symosc.derivations.orientation import PAPER_MODELS

#: Regular part of the box: |cos β| ≥ 0.1 (|β| ≤ 84.3°); beyond it 1/cos β > 10.
COS_BETA_MIN = 0.1
_WORLD = pin.ReferenceFrame.WORLD


def orientation(model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray):
    """R (world), O = (α, β, γ) (rad), J_gω (3 × nv) and J_aω = T(O)⁻¹ J_gω at q."""
    Jw = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[3:6]
    R = data.oMf[frame_id].rotation.copy()
    O = pin.rpy.matrixToRpy(R)
    return R, O, Jw, pin.rpy.computeRpyJacobianInverse(O, _WORLD) @ Jw


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def _angle(R: np.ndarray) -> float:
    """Rotation angle of R (rad), accurate near 0 and π."""
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(np.arctan2(0.5 * np.linalg.norm(w), 0.5 * (np.trace(R) - 1.0)))


def _stats(values: np.ndarray) -> dict:
    return {"max": float(values.max()), "rms": float(np.sqrt(np.mean(values ** 2)))}


def robot_errors(robot, paper, samples: int, seed: int) -> dict:
    """Error tables of one robot's model and constant Jacobians (see the module docstring)."""
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(robot.tasks[0].frame)
    lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    C = np.array(paper.C.tolist(), dtype=float)
    d = np.array(paper.d.tolist(), dtype=float).ravel()
    J_hats = {name: np.array(J.tolist(), dtype=float) for name, J in paper.jacobians.items()}
    qs = np.random.default_rng(seed).uniform(lo, hi, size=(samples, model.nv))
    cos_b, angle, per_angle, norms = [], [], [], {name: [] for name in J_hats}
    for q in qs:
        R, O, _, Ja = orientation(model, data, fid, q)
        O_model = C @ q + d
        angle.append(_angle(R.T @ pin.rpy.rpyToMatrix(O_model)))
        cos_b.append(np.cos(O[1]))
        per_angle.append(np.abs(_wrap(O - O_model)))
        for name, J in J_hats.items():
            norms[name].append(np.linalg.norm(Ja - J, 2))
    regular = np.abs(np.array(cos_b)) >= COS_BETA_MIN
    per_angle = np.array(per_angle)[regular]
    out = {
        "model": paper.equation, "C": C.tolist(), "d": d.tolist(),
        "d_paper": [float(x) for x in paper.d_paper], "samples": samples, "seed": seed,
        "regular_share": float(regular.mean()),
        "orientation_error_rad": _stats(np.array(angle)),
        "per_angle_error_rad": {axis: _stats(per_angle[:, i]) for i, axis in enumerate(("alpha", "beta", "gamma"))},
        "jacobians": {},
    }
    for name, J in J_hats.items():
        values = np.array(norms[name])[regular]
        worst = qs[regular][int(np.argmax(values))]
        refined_q, refined = _refine(model, data, fid, J, worst, lo, hi)
        out["jacobians"][name] = {"J_hat": J.tolist(), **_stats(values), "min": float(values.min()),
                                  "refined_max": refined, "refined_q": refined_q.tolist()}
    if paper.reference is not None:
        out["reference"] = _reference(model, data, fid, paper, C, d, J_hats)
    return out


def _refine(model, data, fid, J_hat, q0, lo, hi):
    """Local maximum of ‖J_aω − Ĵ‖₂ from q0 in the box, on |cos β| ≥ COS_BETA_MIN (SLSQP)."""
    def norm(q):
        return np.linalg.norm(orientation(model, data, fid, q)[3] - J_hat, 2)

    def regular(q):
        return abs(np.cos(orientation(model, data, fid, q)[1][1])) - COS_BETA_MIN

    result = minimize(lambda q: -norm(q), q0, method="SLSQP", bounds=list(zip(lo, hi)),
                      constraints=[{"type": "ineq", "fun": regular}], options={"maxiter": 100})
    q = result.x if regular(result.x) >= -1e-9 and norm(result.x) >= norm(q0) else q0
    return q, float(norm(q))


#: Displacement of the documented pose away from the reference pose, every joint (rad).
REFERENCE_STEP = 0.2


def _reference(model, data, fid, paper, C, d, J_hats) -> dict:
    """Errors at q_ref (zero by construction) and at q_ref + REFERENCE_STEP on every joint."""
    q_ref = np.array(paper.reference, dtype=float)
    rows = {}
    for label, q in (("q_ref", q_ref), ("q_ref + 0.2", q_ref + REFERENCE_STEP)):
        R, O, _, Ja = orientation(model, data, fid, q)
        rows[label] = {"q": q.tolist(), "O": O.tolist(), "O_model": (C @ q + d).tolist(),
                       "orientation_error_rad": _angle(R.T @ pin.rpy.rpyToMatrix(C @ q + d)),
                       "jacobian_error": {name: float(np.linalg.norm(Ja - J, 2)) for name, J in J_hats.items()}}
    return rows


def discrete_pd_check(robot, samples: int = 2000, seed: int = 0) -> dict:
    """The paper's joint-space PD gains (Tables 1-2) against the 1 kHz discrete limit.

    τ = −K_p e − K_v ė on M q̈ = τ decouples (scalar gains) into modes q̈ = λ u with
    λ = eigenvalues of M⁻¹; stability of every mode (Vuong Lemma 1, exact ZOH,
    :func:`symosc.gains.discrete.pd_stable_closed_form`) is set by λ_max = 1/λ_min(M) over
    the box (sampled). Reported with and without the robot's armature.
    """
    from symosc.controllers.admittance_gains import paper_gains
    from symosc.gains.discrete import pd_stable_closed_form, w_max_closed_form

    gains = paper_gains(robot.name, "adm_pd")
    kp, kv = gains["Kp"].value, gains["Kv"].value
    T = robot.control_dt
    model = robot.model.copy()
    data = model.createData()
    qs = np.random.default_rng(seed).uniform(model.lowerPositionLimit, model.upperPositionLimit,
                                             size=(samples, model.nv))
    out = {"Kp": kp, "Kv": kv, "source": gains["Kp"].source, "dt": T}
    for label, armature in (("with_armature", model.armature.copy()), ("without_armature", np.zeros(model.nv))):
        model.armature = armature
        eig_min, diag_q0 = np.inf, None
        for q in qs:
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            eig_min = min(eig_min, float(np.linalg.eigvalsh(M)[0]))
        M0 = pin.crba(model, data, robot.q_rest)
        lam = 1.0 / eig_min
        out[label] = {"armature": armature.tolist(), "diag_M_q_rest": np.diag(M0).tolist(),
                      "lambda_min_M": eig_min, "lambda_max": lam,
                      "lambda_kv_T": lam * kv * T, "stable": bool(pd_stable_closed_form(lam, kp, kv, T)),
                      "w_max_eq24": w_max_closed_form(lam, T)}
    return out


def orientation_report(samples: int = 100_000, seed: int = 11) -> dict:
    """All tables: per robot the model errors, and for pantilt/exo4 the discrete PD check."""
    from symosc.robot import load_robot

    report = {"cos_beta_min": COS_BETA_MIN, "robots": {}}
    for paper in PAPER_MODELS:
        robot = load_robot(paper.robot)
        entry = robot_errors(robot, paper, samples, seed)
        if paper.robot in ("pantilt", "exo4"):
            entry["discrete_pd"] = discrete_pd_check(robot)
        report["robots"][paper.robot] = entry
    return report
