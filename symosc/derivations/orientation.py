"""Orientation models and analytic Jacobians of the admittance paper, derived with sympy.

From a robot's Pinocchio model (joint placements and axes as parsed from its URDF, entries
snapped to exact 0, ±1, ±1/2, ±√2/2, ±√3/2) this module builds, in closed form:

- R(q), the world rotation of a frame, and J_gω(q), its world angular-velocity Jacobian
  (the admittance paper, eqs. (42), (44));
- the xyz Euler angles O = (α, β, γ), R = Rz(γ) Ry(β) Rx(α) (Pinocchio's roll-pitch-yaw),
  with the rate map ω = T(O) Ȯ derived from Ṙ Rᵀ;
- the analytic Jacobian J_aω = T(O)⁻¹ J_gω (eq. (39)), written with the entries of R
  (cos β = √(R₀₀² + R₁₀²)).

The paper's linear orientation models O = C q + d (eqs. (9), (10), (12), (14)) and constant
Jacobians (eqs. (43), (45)-(49)) are :class:`PaperModel` data; :func:`model_ideal` and
:func:`jacobian_ideal` give, as factored Gröbner bases in s_i = sin q_i, c_i = cos q_i,
the exact sets where R(q) = R(C q + d) and where J_aω(q) = Ĵ.

``python -m symosc.derivations.orientation [--out FILE] [--samples N]`` writes the error
tables of :mod:`symosc.derivations.errors` (default
``benchmarks/results/orientation_models.json``).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin
import sympy as sp

from symosc.errors import InputError

#: Exact values a URDF rotation or axis entry is snapped to (within 1e-12).
_EXACT = (sp.S(0), sp.S(1), sp.S(-1), sp.Rational(1, 2), sp.Rational(-1, 2), sp.sqrt(2) / 2,
          -sp.sqrt(2) / 2, sp.sqrt(3) / 2, -sp.sqrt(3) / 2)
_AXES = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
_ALPHA, _BETA, _GAMMA = sp.symbols("alpha beta gamma", real=True)
_E_Z = sp.Matrix([0, 0, 1])


def exact_number(x: float, tol: float = 1e-12) -> sp.Expr:
    """The exact value of a URDF entry (0, ±1, ±1/2, ±√2/2, ±√3/2), else the float itself."""
    for value in _EXACT:
        if abs(float(value) - float(x)) < tol:
            return value
    return sp.Float(float(x), 17)


def rot_x(a) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def rot_y(a) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def rot_z(a) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def rpy_matrix(O) -> sp.Matrix:
    """R = Rz(γ) Ry(β) Rx(α) of O = (α, β, γ) (the paper's convention, Pinocchio's rpy)."""
    return rot_z(O[2]) * rot_y(O[1]) * rot_x(O[0])


def axis_rotation(axis: sp.Matrix, angle) -> sp.Matrix:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues), exact for exact axes."""
    k = sp.Matrix([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return sp.eye(3) + sp.sin(angle) * k + (1 - sp.cos(angle)) * k * k


def _vee(S: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([S[2, 1], S[0, 2], S[1, 0]])


def rate_map() -> sp.Matrix:
    """T(O) with ω_world = T(O) Ȯ for R = Rz(γ)Ry(β)Rx(α), from ω^ = Ṙ Rᵀ (columns ∂R/∂O_i Rᵀ)."""
    R = rpy_matrix((_ALPHA, _BETA, _GAMMA))
    columns = [_vee(sp.simplify(R.diff(angle) * R.T)) for angle in (_ALPHA, _BETA, _GAMMA)]
    return sp.simplify(sp.Matrix.hstack(*columns))


def rate_map_inverse(O) -> sp.Matrix:
    """T(O)⁻¹ at the angles ``O`` (singular where cos β = 0)."""
    Tinv = sp.simplify(rate_map().inv())
    return sp.simplify(Tinv.subs({_ALPHA: O[0], _BETA: O[1], _GAMMA: O[2]}))


@dataclass(frozen=True)
class Derivation:
    """Closed-form orientation quantities of one frame of a robot.

    Attributes:
        robot: robot name.
        frame: Pinocchio frame.
        q: joint angle symbols q1..qn (velocity order; rad).
        R: world rotation of the frame, R(q) (exact).
        Jw: world angular-velocity Jacobian J_gω (3 × n, rad/s per rad/s), eqs. (42), (44).
        O: xyz Euler angles (α, β, γ) (rad) as atan2 of entries of R, β ∈ [−π/2, π/2].
        Ja: analytic Jacobian J_aω = T(O)⁻¹ J_gω (3 × n), eq. (39), in entries of R (not
            simplified: sympy needs minutes for 5-6 joints; simplify where a proof needs it).
        lower, upper: joint limits (rad).
    """

    robot: str
    frame: str
    q: tuple[sp.Symbol, ...]
    R: sp.Matrix
    Jw: sp.Matrix
    O: sp.Matrix
    Ja: sp.Matrix
    lower: tuple[float, ...]
    upper: tuple[float, ...]


def derive(robot, frame: str | None = None) -> Derivation:
    """R(q), J_gω(q), O(q) and J_aω(q) of ``frame`` (default: the first task's) in closed form.

    Args:
        robot: a :class:`symosc.robot.RobotModel` of revolute (and prismatic) 1-DOF joints.
        frame: Pinocchio frame name.

    Raises:
        InputError: unknown frame, or a joint that is not a 1-DOF revolute or prismatic joint.
    """
    model = robot.model
    frame = frame or robot.tasks[0].frame
    if not model.existFrame(frame):
        raise InputError(f"{robot.name}: unknown frame '{frame}'")
    q = sp.symbols(f"q1:{model.nv + 1}", real=True)
    f = model.frames[model.getFrameId(frame)]
    chain, joint = [], f.parentJoint
    while joint > 0:
        chain.append(joint)
        joint = model.parents[joint]
    R, columns = sp.eye(3), [sp.zeros(3, 1) for _ in range(model.nv)]
    for k in reversed(chain):
        R = R * _exact_matrix(model.jointPlacements[k].rotation)
        kind = model.joints[k].shortname()
        if "Prismatic" in kind or kind.startswith("JointModelP"):
            continue
        if kind in _AXES:
            axis = sp.Matrix(_AXES[kind])
        elif kind == "JointModelRevoluteUnaligned":
            axis = _exact_matrix(model.joints[k].extract().axis.reshape(3, 1))
        else:
            raise InputError(f"{robot.name}: joint '{model.names[k]}' ({kind}) is not a 1-DOF "
                             "revolute or prismatic joint")
        i = model.idx_vs[k]
        columns[i] = R * axis  # world axis of joint k (invariant under its own rotation)
        R = R * axis_rotation(axis, q[i])
    R = sp.simplify(R * _exact_matrix(f.placement.rotation))
    Jw = sp.simplify(sp.Matrix.hstack(*columns))
    cb = sp.sqrt(sp.simplify(R[0, 0] ** 2 + R[1, 0] ** 2))  # cos β ≥ 0
    O = sp.Matrix([sp.atan2(R[2, 1], R[2, 2]), sp.atan2(-R[2, 0], cb), sp.atan2(R[1, 0], R[0, 0])])
    Ja = _inverse_rate_map_of(R) * Jw  # exact; simplify on demand (minutes for 5-6 joints)
    return Derivation(robot=robot.name, frame=frame, q=q, R=R, Jw=Jw, O=O, Ja=Ja,
                      lower=tuple(float(x) for x in model.lowerPositionLimit),
                      upper=tuple(float(x) for x in model.upperPositionLimit))


def _exact_matrix(values) -> sp.Matrix:
    return sp.Matrix([[exact_number(x) for x in row] for row in values.tolist()])


def _inverse_rate_map_of(R: sp.Matrix) -> sp.Matrix:
    """T(O(R))⁻¹ in entries of R: cos β = √(R₀₀² + R₁₀²), sin β = −R₂₀, (cos γ, sin γ) ∝ (R₀₀, R₁₀)."""
    cb, sb, cg, sg = sp.symbols("c_b s_b c_g s_g", real=True)
    Tinv = rate_map_inverse((_ALPHA, _BETA, _GAMMA))
    Tinv = Tinv.subs({sp.tan(_BETA): sb / cb}).subs(
        {sp.cos(_BETA): cb, sp.sin(_BETA): sb, sp.cos(_GAMMA): cg, sp.sin(_GAMMA): sg})
    norm = sp.sqrt(sp.simplify(R[0, 0] ** 2 + R[1, 0] ** 2))
    return Tinv.subs({cb: norm, sb: -R[2, 0], cg: R[0, 0] / norm, sg: R[1, 0] / norm})


@dataclass(frozen=True)
class PaperModel:
    """One of the paper's linear orientation models O = C q + d and its constant Jacobians.

    Attributes:
        robot: the built-in robot it is checked on.
        equation: the paper's equation of the model ("(10)").
        C: 3 × n coefficients (the paper's c_i of eq. (8)).
        d_paper: the paper's offsets d (rad).
        d: the offsets in the robot's own ``ee`` frame (rad); differs from ``d_paper`` only
            by a constant roll α where the robot's frame leaves the paper's π/2 out.
        jacobians: name → Ĵ (3 × n) for the paper's constant Jacobians of that robot.
        reference: the documented reference pose q_ref (rad), where the model is meant to
            hold to first order (None: no such pose inside the joint limits).
    """

    robot: str
    equation: str
    C: sp.Matrix
    d_paper: sp.Matrix
    d: sp.Matrix
    jacobians: dict
    reference: tuple | None = None


_HALF_PI = sp.pi / 2
_J43 = sp.Matrix([[0, 0], [0, -1], [1, 0]])
_J45 = sp.Matrix([[0, 0, -1, 0], [0, -1, 0, -1], [1, 0, 0, 0]])
_J46 = sp.Matrix([[0, 0, -1, 0, 0], [0, -1, 0, -1, 0], [1, 0, 0, 0, 1]])
_J47 = sp.Matrix([[0, 0, -1, 0, 0, -1], [0, -1, 0, -1, 0, 0], [1, 0, 0, 0, 1, 0]])
_J48 = sp.Matrix([[0, 0, -1, 0, 0, sp.Rational(1, 10)], [0, sp.Rational(-3, 4), 0, sp.Rational(-1, 4), 0, 0],
                  [1, 0, 0, 0, 0, 0]])
# (49), 6-DOF: Ĵ1 keeps q1..q3, Ĵ2 the rest; Ĵ2's printed third row "0 0 0 1 0" has five
# entries, read as (0, 0, 0, 0, 1, 0) (the γ = q1 + q5 term of (14)). Sec. 4 uses the split
# on exo4 with Ĵ1 = (45) without q4 and Ĵ2 = its q4 column; Ĵ1 + Ĵ2 is (45) (resp. (47)).
_J49_1_6 = sp.Matrix([[0, 0, -1, 0, 0, 0], [0, -1, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0]])
_J49_2_6 = sp.Matrix([[0, 0, 0, 0, 0, -1], [0, 0, 0, -1, 0, 0], [0, 0, 0, 0, 1, 0]])
_J49_1_4 = sp.Matrix([[0, 0, -1, 0], [0, -1, 0, 0], [1, 0, 0, 0]])
_J49_2_4 = sp.Matrix([[0, 0, 0, 0], [0, 0, 0, -1], [0, 0, 0, 0]])

#: The paper's models on the four built-in robots. pantilt and exo4 leave the paper's
#: constant roll α = π/2 out of their ``ee`` frame (d = 0); orient5 and orient6 carry it
#: in a fixed rotation of ``ee`` (d = d_paper).
PAPER_MODELS = (
    PaperModel("pantilt", "(9)", _J43, sp.Matrix([_HALF_PI, 0, 0]), sp.zeros(3, 1), {"(43)": _J43}),
    PaperModel("exo4", "(10)", _J45, sp.Matrix([_HALF_PI, 0, 0]), sp.zeros(3, 1),
               {"(45)": _J45, "(49) J1+J2": _J49_1_4 + _J49_2_4, "(49) J1": _J49_1_4}),
    PaperModel("orient5", "(12)", _J46, sp.Matrix([_HALF_PI, 0, 0]), sp.Matrix([_HALF_PI, 0, 0]),
               {"(46)": _J46}, reference=(0.0,) * 5),
    PaperModel("orient6", "(14)", _J47, sp.Matrix([_HALF_PI, 0, 0]), sp.Matrix([_HALF_PI, 0, 0]),
               {"(47)": _J47, "(48)": _J48, "(49) J1+J2": _J49_1_6 + _J49_2_6, "(49) J1": _J49_1_6},
               reference=(0.0,) * 6),
)


def paper_model(robot: str) -> PaperModel:
    """The :class:`PaperModel` of a built-in robot (pantilt, exo4, orient5, orient6)."""
    for entry in PAPER_MODELS:
        if entry.robot == robot:
            return entry
    raise InputError(f"no orientation model of the admittance paper for robot '{robot}' "
                     f"({', '.join(m.robot for m in PAPER_MODELS)})")


def model_rotation(derivation: Derivation, paper: PaperModel) -> sp.Matrix:
    """R(C q + d): the rotation the linear model predicts."""
    return rpy_matrix(paper.C * sp.Matrix(derivation.q) + paper.d)


def analytic_jacobian_at(derivation: Derivation, O) -> sp.Matrix:
    """T(O)⁻¹ J_gω(q) with the angles given as expressions ``O`` (e.g. a model C q + d)."""
    return sp.simplify(rate_map_inverse(O) * derivation.Jw)


def _polynomial(derivation: Derivation):
    """Substitution sin q_i → s_i, cos q_i → c_i, and the circle relations s_i² + c_i² = 1."""
    n = len(derivation.q)
    s, c = sp.symbols(f"s1:{n + 1}", real=True), sp.symbols(f"c1:{n + 1}", real=True)
    subs = {}
    for i, qi in enumerate(derivation.q):
        subs[sp.sin(qi)], subs[sp.cos(qi)] = s[i], c[i]

    def poly(expr):
        return sp.expand(sp.expand(sp.expand_trig(sp.expand(expr))).subs(subs))

    return poly, s, c, [s[i] ** 2 + c[i] ** 2 - 1 for i in range(n)]


def _ideal(derivation: Derivation, equations) -> list[str]:
    poly, s, c, circles = _polynomial(derivation)
    system = [e for e in (poly(x) for x in equations) if e != 0] + circles
    basis = sp.groebner(system, *s, *c, order="lex")
    return [str(sp.factor(g)) for g in basis.exprs if g not in circles]


def model_ideal(derivation: Derivation, paper: PaperModel) -> list[str]:
    """Factored Gröbner basis (beyond s_i² + c_i² = 1) of R(q) = R(C q + d).

    ``["1"]`` means the model is exact nowhere; ``[]`` everywhere.
    """
    return _ideal(derivation, list(derivation.R - model_rotation(derivation, paper)))


def jacobian_ideal(derivation: Derivation, J_hat: sp.Matrix) -> list[str]:
    """Factored Gröbner basis of J_gω(q) = T(O(q)) Ĵ, i.e. J_aω(q) = Ĵ where cos β ≠ 0.

    Column j of T Ĵ is a e_α + b e_β + c e_z with (a, b, c) = Ĵ[:, j], e_α = R[:, 0] and
    e_β the horizontal unit vector ⊥ e_α (T's columns); u = J_gω[:, j] − a e_α − c e_z must
    be b e_β: u = 0 if b = 0, else u_z = 0, u·e_α = 0, |u|² = b² (polynomial), plus the
    sign (e_z × e_α)·u ∝ b, which the caller checks on the solutions.
    """
    e_alpha, equations = derivation.R[:, 0], []
    for j in range(J_hat.shape[1]):
        a, b, c = J_hat[:, j]
        u = derivation.Jw[:, j] - a * e_alpha - c * _E_Z
        equations += list(u) if b == 0 else [u[2], u.dot(e_alpha), u.dot(u) - b ** 2]
    return _ideal(derivation, equations)


def main(argv: list[str] | None = None) -> int:
    """Write the error tables of the four robots to a JSON file and print its path."""
    from symosc.derivations.errors import orientation_report

    parser = argparse.ArgumentParser(prog="python -m symosc.derivations.orientation",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="benchmarks/results/orientation_models.json")
    parser.add_argument("--samples", type=int, default=100_000, help="uniform samples per robot")
    parser.add_argument("--seed", type=int, default=11)
    args = parser.parse_args(argv)
    report = orientation_report(samples=args.samples, seed=args.seed)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1, sort_keys=False) + "\n")
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
