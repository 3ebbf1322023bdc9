"""Hydrodynamic model of an underwater robot: the hydro terms of Basso eq. (89b).

    M(θ) ζ̇ + C(θ, ζ) ζ + D(θ, ζ) ζ + G(ξ) = τ            (Basso eq. 89b)

Each link k carries, in its *hydrodynamic frame* c_k (origin ``center`` in the link
frame, axes of the link frame), with ν_k = (v_k, ω_k) the body velocity of c_k and
a_k = J̇_k q̇ its body acceleration at q̈ = 0 (m/s, rad/s; m/s², rad/s²; c_k axes):

- damping, the wrench on the body  w_D = −(D_l + D_q |ν_k|) ν_k  (elementwise, six linear
  and six quadratic coefficients);
- buoyancy ρ g V at the centre of buoyancy r_B (link frame): force −ρ V g_world (world
  axes; g_world the model's gravity), moment (r_B − c_k) × f;
- optional constant added mass M_A = diag(m_A) (6, c_k axes). The kinetic energy
  ½ Σ ν_kᵀ M_A ν_k adds Σ J_kᵀ M_A J_k to M (Basso eq. 89b, "M including added mass"),
  and its Coriolis part Σ J_kᵀ (M_A a_k + ν_k ×* M_A ν_k) to C ζ (Kirchhoff's equations;
  the spatial force cross product, Fossen 2011 eq. 6.43). With the skew-symmetric
  C_A(ν) = [[0, −S(p₁)], [−S(p₁), −S(p₂)]], (p₁, p₂) = M_A ν (Fossen eq. 6.43), the
  generalized matrix C_A = Σ J_kᵀ (M_A J̇_k + C_A(ν_k) J_k) has C_A ζ = that term and
  Ṁ_A − 2 C_A = Σ (J̇_kᵀ M_A J_k − J_kᵀ M_A J̇_k) − 2 Σ J_kᵀ C_A(ν_k) J_k skew-symmetric:
  the Christoffel property of the augmented M, written in quasi-velocities (the free
  flyer's ζ), where the coordinate Christoffel symbols do not apply.

J_k is the body Jacobian of c_k (6 × nv, c_k axes; linear rows first). Generalized
forces on the left of (89b), as symosc's ``h``: D = Σ J_kᵀ (D_l + D_q|ν_k|) ν_k (the
D(θ, ζ) ζ of 89b), G_B = −Σ J_kᵀ w_B (buoyancy; with the rigid bodies' gravity g it is
G(ξ)). The same formulas run on numpy (Pinocchio's frame velocities and placements,
:func:`hydro_forces`) and on CasADi SX (:mod:`symosc.hydro_symbolic`): they are written
once, below, over a small set of array operations.

Parameters come from ``hydro.toml`` next to the robot's description
(``robots/aiauv/hydro.toml`` documents the schema and where its numbers come from).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
import pinocchio as pin

from symosc.errors import InputError

HYDRO_FILE = "hydro.toml"
_LINK_VECTORS = ("linear", "quadratic", "added_mass")


@dataclass(frozen=True)
class HydroLink:
    """Hydrodynamic parameters of one link (SI units).

    Attributes:
        body: name of the link's BODY frame in the Pinocchio model.
        joint: Pinocchio joint moving the link.
        rotation: R_jc, the hydrodynamic frame's axes in the joint frame (3×3).
        center: p_jc, its origin in the joint frame (m).
        buoyancy: r_B − c, the centre of buoyancy from the origin, hydrodynamic axes (m).
        volume: displaced volume V (m³).
        linear: D_l, six linear damping coefficients (N·s/m, N·m·s/rad).
        quadratic: D_q, six quadratic coefficients (N·s²/m², N·m·s²/rad²).
        added_mass: m_A, diagonal of M_A (kg, kg·m²).
    """

    body: str
    joint: int
    rotation: np.ndarray
    center: np.ndarray
    buoyancy: np.ndarray
    volume: float
    linear: np.ndarray
    quadratic: np.ndarray
    added_mass: np.ndarray


@dataclass(frozen=True)
class HydroModel:
    """The hydrodynamic model of a robot.

    Attributes:
        rho: water density ρ (kg/m³).
        gravity: g_world, the model's gravity (m/s², world axes).
        links: one :class:`HydroLink` per wetted link.
        with_added_mass: whether M_A enters M and C.
        source: the ``hydro.toml`` it was read from.
    """

    rho: float
    gravity: np.ndarray
    links: tuple[HydroLink, ...]
    with_added_mass: bool
    source: Path

    def without_added_mass(self) -> HydroModel:
        """The same model with M_A left out of M and C."""
        return replace(self, with_added_mass=False)


@dataclass(frozen=True)
class HydroForces:
    """Generalized hydrodynamic terms at one state (nv entries, left side of eq. 89b).

    Attributes:
        M_A: Σ J_kᵀ M_A J_k (nv×nv, kg·m² or kg); zero without added mass.
        C_A: Σ J_kᵀ (M_A J̇_k + C_A(ν_k) J_k) (nv×nv); zero without added mass or when
            not asked for (``hydro_forces(..., coriolis=False)``).
        h_A: C_A ζ (N, N·m).
        D: D(θ, ζ) ζ (N, N·m).
        G_B: buoyancy part of G(ξ) (N, N·m).
    """

    M_A: np.ndarray
    C_A: np.ndarray
    h_A: np.ndarray
    D: np.ndarray
    G_B: np.ndarray


@dataclass(frozen=True)
class Ops:
    """The array operations the formulas use: numpy or CasADi SX (``cat`` stacks vectors)."""

    abs: Callable
    cross: Callable
    cat: Callable
    const: Callable
    rotate_back: Callable  # (R, x) → Rᵀ x


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of 3-vectors (np.cross costs ~20 µs a call, a third of a plant step)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


NUMPY = Ops(abs=np.abs, cross=_cross, cat=lambda *parts: np.concatenate(parts),
            const=lambda a: np.asarray(a, dtype=float), rotate_back=lambda R, x: R.T @ x)


def damping_wrench(ops: Ops, link: HydroLink, nu):
    """w_D = −(D_l + D_q |ν|) ν, the damping wrench on the link at c (N, N·m, c axes)."""
    return -(ops.const(link.linear) + ops.const(link.quadratic) * ops.abs(nu)) * nu


def buoyancy_wrench(ops: Ops, model: HydroModel, link: HydroLink, R_wc):
    """Buoyancy ρ V (−g_world) at r_B, as a wrench at c in c axes (R_wc: world ← c)."""
    f = ops.rotate_back(R_wc, ops.const(-model.rho * link.volume * model.gravity))
    return ops.cat(f, ops.cross(ops.const(link.buoyancy), f))


def added_mass_reaction(ops: Ops, link: HydroLink, nu, a):
    """M_A a + ν ×* (M_A ν): the added-mass wrench the link must supply (Kirchhoff;
    C_A(ν) ν of Fossen eq. 6.43), at c in c axes."""
    m_A = ops.const(link.added_mass)
    v, w = nu[0:3], nu[3:6]
    p = m_A * nu
    p1, p2 = p[0:3], p[3:6]
    Ma = m_A * a
    return ops.cat(Ma[0:3] + ops.cross(w, p1), Ma[3:6] + ops.cross(w, p2) + ops.cross(v, p1))


def coriolis_added_mass(link: HydroLink, nu: np.ndarray) -> np.ndarray:
    """Fossen's skew-symmetric C_A(ν) (6×6, eq. 6.43) with C_A(ν) ν = ν ×* M_A ν."""
    p = link.added_mass * nu
    S1, S2 = pin.skew(p[0:3]), pin.skew(p[3:6])
    return np.block([[np.zeros((3, 3)), -S1], [-S1, -S2]])


def hydro_model(robot) -> HydroModel | None:
    """The hydrodynamic model in ``hydro.toml`` next to ``robot``'s description, or None.

    Raises:
        InputError: a malformed file or field (one line naming the file and field).
    """
    path = Path(robot.source).parent / HYDRO_FILE
    if not path.is_file():
        return None
    return read_hydro(path, robot.model)


def read_hydro(path: Path, model: pin.Model) -> HydroModel:
    """Read and validate a ``hydro.toml`` for the Pinocchio ``model``."""
    try:
        document = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: malformed TOML: {' '.join(str(error).split())}") from None
    unknown = sorted(set(document) - {"rho", "added_mass", "links"})
    if unknown:
        raise InputError(f"{path}: unknown field(s) {unknown} (allowed: rho, added_mass, links)")
    rho = _number(document.get("rho"), path, "rho", positive=True)
    with_added_mass = document.get("added_mass", False)
    if not isinstance(with_added_mass, bool):
        raise InputError(f"{path}: field added_mass: expected true or false")
    entries = document.get("links")
    if not isinstance(entries, list) or not entries:
        raise InputError(f"{path}: field links: expected at least one [[links]] table")
    links, seen = [], set()
    for i, entry in enumerate(entries):
        links.append(_read_link(entry, model, path, f"links[{i}]"))
        if links[-1].body in seen:
            raise InputError(f"{path}: field links[{i}].body: link '{links[-1].body}' is listed twice")
        seen.add(links[-1].body)
    return HydroModel(rho=rho, gravity=np.array(model.gravity.linear, dtype=float), links=tuple(links),
                      with_added_mass=with_added_mass, source=path)


def _read_link(entry, model: pin.Model, path: Path, field: str) -> HydroLink:
    if not isinstance(entry, dict):
        raise InputError(f"{path}: field {field}: expected a table")
    allowed = {"body", "volume", "center", "buoyancy", *_LINK_VECTORS}
    unknown = sorted(set(entry) - allowed)
    if unknown:
        raise InputError(f"{path}: unknown field(s) {field}.{unknown} (allowed: {', '.join(sorted(allowed))})")
    body = entry.get("body")
    if not isinstance(body, str) or not model.existFrame(body):
        raise InputError(f"{path}: field {field}.body: no frame '{body}' in the model")
    frame = model.frames[model.getFrameId(body)]
    if frame.parentJoint == 0:
        raise InputError(f"{path}: field {field}.body: link '{body}' does not move")
    center = _vector(entry.get("center"), 3, path, f"{field}.center")
    R_jc = np.array(frame.placement.rotation)
    return HydroLink(
        body=body, joint=int(frame.parentJoint), rotation=R_jc,
        center=np.array(frame.placement.translation) + R_jc @ center,
        buoyancy=_vector(entry.get("buoyancy"), 3, path, f"{field}.buoyancy") - center,
        volume=_number(entry.get("volume"), path, f"{field}.volume", positive=True),
        **{name: _vector(entry.get(name, [0.0] * 6), 6, path, f"{field}.{name}", nonnegative=True)
           for name in _LINK_VECTORS})


def _number(value, path: Path, field: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) \
            or (positive and value <= 0):
        raise InputError(f"{path}: field {field}: expected a finite number{' > 0' if positive else ''}, got {value!r}")
    return float(value)


def _vector(value, n: int, path: Path, field: str, nonnegative: bool = False) -> np.ndarray:
    if not isinstance(value, list) or len(value) != n or \
            any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in value):
        raise InputError(f"{path}: field {field}: expected a list of {n} numbers")
    array = np.array(value, dtype=float)
    if not np.all(np.isfinite(array)) or (nonnegative and np.any(array < 0)):
        raise InputError(f"{path}: field {field}: entries must be finite{' and >= 0' if nonnegative else ''}")
    return array


def hydro_forces(hydro: HydroModel, model: pin.Model, q: np.ndarray, v: np.ndarray,
                 coriolis: bool = True) -> HydroForces:
    """The generalized hydrodynamic terms at (q, v), numerically (numpy on Pinocchio).

    Velocities and body Jacobians come from Pinocchio (``forwardKinematics``,
    ``getJointJacobian`` and its time variation, LOCAL), moved to each hydrodynamic frame.

    Args:
        hydro: the hydrodynamic model.
        model: the robot's Pinocchio model.
        q, v: configuration (nq) and velocity (nv).
        coriolis: also form the matrix C_A (needs J̇); False leaves it zero (h_A is
            computed without it).
    """
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    if coriolis and hydro.with_added_mass:
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
    else:
        pin.computeJointJacobians(model, data, q)
    nv = model.nv
    M_A, C_A, h_A, D, G_B = np.zeros((nv, nv)), np.zeros((nv, nv)), np.zeros(nv), np.zeros(nv), np.zeros(nv)
    for link in hydro.links:
        X = pin.SE3(link.rotation, link.center)  # hydrodynamic frame in the joint frame
        to_c = X.toActionMatrixInverse()
        J = to_c @ pin.getJointJacobian(model, data, link.joint, pin.LOCAL)
        nu = X.actInv(data.v[link.joint]).vector
        R_wc = data.oMi[link.joint].rotation @ link.rotation
        D -= J.T @ damping_wrench(NUMPY, link, nu)
        G_B -= J.T @ buoyancy_wrench(NUMPY, hydro, link, R_wc)
        if hydro.with_added_mass:
            a = X.actInv(data.a[link.joint]).vector  # J̇ q̇ at c (spatial, q̈ = 0)
            M_A += J.T @ (link.added_mass[:, None] * J)
            h_A += J.T @ added_mass_reaction(NUMPY, link, nu, a)
            if coriolis:
                dJ = to_c @ pin.getJointJacobianTimeVariation(model, data, link.joint, pin.LOCAL)
                C_A += J.T @ (link.added_mass[:, None] * dJ + coriolis_added_mass(link, nu) @ J)
    return HydroForces(M_A=M_A, C_A=C_A, h_A=h_A, D=D, G_B=G_B)
