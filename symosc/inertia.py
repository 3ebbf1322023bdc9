"""Inertial validation of robot descriptions (part of stage 1, :mod:`symosc.robot`).

Two rules. Data must be physical where it enters the dynamics: finite numbers (inertias,
joint placements and axes, frames, armature, gravity; :func:`check_model_numbers`), mass
m ≥ 0, rotational inertia positive semi-definite (to rounding). And M(q) must be
positive definite: zero or semi-definite inertia is fine (optical frames fused by fixed
joints, a legged robot's dummy base link on a fixed base, massless feet) unless a joint
moves no inertia at all; that joint is named (one-line :class:`~symosc.errors.InputError`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pinocchio as pin

from symosc.errors import InputError

#: A principal moment below −INERTIA_RTOL × (the description's largest principal moment,
#: kg·m²) is negative; above it, it is rounding of printed digits (iCub's ±1e-20 entries).
INERTIA_RTOL = 1e-12
#: An articulated-body pivot below PIVOT_RTOL × (its subtree's largest composite-inertia
#: entry) is zero: roundoff of the recursion is ~1e-15 of that scale.
PIVOT_RTOL = 1e-12
#: Seeded random configurations at which the pivots are evaluated (see _singular_joint).
PIVOT_SAMPLES = 3
_INERTIAL_FIELDS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


#: Most joints and degrees of freedom of a description: Pinocchio's Data of a model takes
#: ~ 64 · njoints · nv² bytes (0.5 GB for a chain of 200 revolute joints, 24 GB for 1000).
MAX_DOF = 200


def check_model_size(path: Path, model: pin.Model) -> pin.Model:
    """``model``, unless it has more than :data:`MAX_DOF` joints or degrees of freedom."""
    if max(model.nv, model.njoints - 1) > MAX_DOF:
        raise InputError(f"{path}: {model.njoints - 1} joints, {model.nv} degrees of freedom: symosc loads at "
                         f"most {MAX_DOF}")
    return model


def check_model_numbers(path: Path, model: pin.Model) -> None:
    """Refuse non-finite numbers where they enter the kinematics or dynamics (joint
    placements and axes, inertias, frames, gravity; MuJoCo compiles NaN positions, axes
    and gravity without complaint), negative armature, position limits that are not a
    range (lower > upper, NaN), and numbers so large that M or g overflow at q = neutral.
    The joint or frame is named."""
    if not np.all(np.isfinite(model.gravity.linear)):
        raise InputError(f"{path}: gravity is not finite: {model.gravity.linear.tolist()}")
    data, q = model.createData(), pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    for j in range(1, model.njoints):
        name, dofs = model.names[j], slice(model.idx_vs[j], model.idx_vs[j] + model.nvs[j])
        positions = slice(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])
        for what, value in (("placement", model.jointPlacements[j].homogeneous), ("axis", data.joints[j].S),
                            ("inertia", model.inertias[j].matrix()), ("armature", model.armature[dofs])):
            if not np.all(np.isfinite(np.asarray(value))):
                raise InputError(f"{path}: joint '{name}': its {what} is not finite")
        if np.any(model.armature[dofs] < 0.0):
            raise InputError(f"{path}: joint '{name}': armature must be non-negative, "
                             f"got {model.armature[dofs].tolist()}")
        lower, upper = model.lowerPositionLimit[positions], model.upperPositionLimit[positions]
        if np.any(np.isnan(lower) | np.isnan(upper) | (lower > upper)):
            raise InputError(f"{path}: joint '{name}': position limits {lower.tolist()} .. {upper.tolist()} "
                             "are not a range")
    for frame in model.frames:
        if not np.all(np.isfinite(frame.placement.homogeneous)):
            raise InputError(f"{path}: frame '{frame.name}': its placement is not finite")
    M, g = pin.crba(model, data, q), pin.computeGeneralizedGravity(model, data, q)
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(g))):
        raise InputError(f"{path}: M or g overflows at the neutral configuration (masses, inertias or lengths "
                         "too large)")


def check_urdf_inertials(path: Path, root: ElementTree.Element, floating_base: bool = False) -> None:
    """Refuse unreadable inertial data, and physically invalid inertia on a link that moves.

    Every ``<inertial>`` must be numeric and finite. A link that moves must have mass
    m ≥ 0 and a rotational inertia (about its centre of mass) that is positive
    semi-definite to rounding (:data:`INERTIA_RTOL`). Zero or semi-definite inertia is
    accepted (optical frames, a dummy base link, massless feet): whether M(q) stays
    positive definite is decided on the whole tree by :func:`check_model_inertias`.
    Links welded to the world (the root link and links fixed to it, without
    ``floating_base``) never enter M, h or g and are not checked for physics.

    Raises:
        InputError: naming the file and the link.
    """
    inertials = {link.get("name", "?"): _read_inertial(path, link) for link in root.iter("link")
                 if link.find("inertial") is not None}
    moments = {name: np.linalg.eigvalsh(inertia) for name, (_, inertia) in inertials.items()}
    scale = max((float(np.abs(m).max()) for m in moments.values()), default=0.0)  # kg·m²
    welded = set() if floating_base else _welded_links(root)
    for name, (mass, _) in inertials.items():
        if name in welded:
            continue
        if mass < 0.0:
            raise InputError(f"{path}: link '{name}': mass must be non-negative (got {mass:g} kg)")
        if moments[name][0] < -INERTIA_RTOL * scale:
            raise InputError(f"{path}: link '{name}': inertia tensor is not positive semi-definite "
                             f"(principal moment {moments[name][0]:.3g} kg·m²)")


def _read_inertial(path: Path, link: ElementTree.Element) -> tuple[float, np.ndarray]:
    """Mass (kg) and rotational inertia (3×3, kg·m², about the centre of mass) of a
    ``<link>`` with an ``<inertial>``; absent values are 0, as in urdfdom."""
    inertial = link.find("inertial")
    mass_element, inertia_element = inertial.find("mass"), inertial.find("inertia")
    origin = inertial.find("origin")
    try:
        mass = float(mass_element.get("value")) if mass_element is not None else 0.0
        values = [float(inertia_element.get(k, 0.0)) if inertia_element is not None else 0.0
                  for k in _INERTIAL_FIELDS]
        offsets = [float(x) for key in ("xyz", "rpy") for x in
                   (origin.get(key, "0 0 0") if origin is not None else "").split()]
    except (TypeError, ValueError):
        raise InputError(f"{path}: link '{link.get('name', '?')}': <inertial> has a non-numeric value") from None
    if not all(math.isfinite(v) for v in [mass, *values, *offsets]):
        raise InputError(f"{path}: link '{link.get('name', '?')}': <inertial> has a non-finite value")
    ixx, ixy, ixz, iyy, iyz, izz = values
    return mass, np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _welded_links(root: ElementTree.Element) -> set[str]:
    """Links of a fixed-base URDF that cannot move: the root link(s) and every link
    reached from them through ``fixed`` joints only (Pinocchio merges them into the
    universe)."""
    joints = [(j.find("parent"), j.find("child"), j.get("type")) for j in root.iter("joint")]
    edges = [(p.get("link"), c.get("link"), kind) for p, c, kind in joints if p is not None and c is not None]
    children = {child for _, child, _ in edges}
    welded = {link.get("name") for link in root.iter("link")} - children
    grown = True
    while grown:
        grown = False
        for parent, child, kind in edges:
            if kind == "fixed" and parent in welded and child not in welded:
                welded.add(child)
                grown = True
    return welded


def check_model_inertias(path: Path, model: pin.Model) -> None:
    """The model moves, its bodies (links merged by fixed joints) are physical, and M(q)
    is positive definite.

    M(q) is positive definite exactly when every articulated-body pivot
    D_j = S_jᵀ I^A_j S_j is (innovations factorisation M = (1 + HφK) D (1 + HφK)ᵀ,
    Rodriguez, Jain & Kreutz-Delgado 1991; the ABA's D_i, Featherstone RBDA §7.3), so a
    zero pivot names the joint whose motion carries no inertia. See
    :func:`_singular_joint` for the configurations.

    Raises:
        InputError: naming the file and the joint.
    """
    if model.nv == 0:
        raise InputError(f"{path}: the model has no moving joint (nothing to control)")
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if not (inertia.mass >= 0.0 and np.all(np.isfinite(inertia.matrix()))):
            raise InputError(f"{path}: joint '{model.names[j]}' moves a body with negative mass or non-finite inertia")
    moments = [np.linalg.eigvalsh(model.inertias[j].inertia) for j in range(1, model.njoints)]  # kg·m²
    scale = max(float(np.abs(m).max()) for m in moments)
    for j, m in zip(range(1, model.njoints), moments):
        if m[0] < -INERTIA_RTOL * scale:
            raise InputError(f"{path}: joint '{model.names[j]}': body inertia is not positive semi-definite")
    found = _singular_joint(model)
    if found is None:
        return
    j, no_composite = found
    kind = _joint_kind(model.joints[j])
    if no_composite:
        why = "the links it carries are massless or have their mass on its axis"
    else:
        why = "the joints after it reproduce its motion through massless links"
    raise InputError(f"{path}: joint '{model.names[j]}' ({kind}) moves no inertia: {why}, so M(q) is "
                     f"singular (give the links mass and inertia, or make the joint fixed)")


def _singular_joint(model: pin.Model) -> tuple[int, bool] | None:
    """The root-most joint whose articulated-body pivot is zero at every sampled q.

    M(q) is analytic in q, so det M(q) either vanishes identically or only on a set of
    measure zero (a gimbal lock behind massless links, a stretched arm of point masses):
    at a random q a pivot is zero with probability one exactly when it is zero for all
    q. :data:`PIVOT_SAMPLES` configurations q = neutral ⊕ U(−π, π)^nv from the fixed
    seed 0 make this reproducible; a joint is refused only if its pivot is zero at all.

    Returns:
        ``(joint index, True when its composite inertia S_jᵀ I^c_j S_j is zero too)``,
        or None when M(q) is positive definite at some sample.
    """
    rng = np.random.default_rng(0)
    common: dict[int, bool] | None = None
    for _ in range(PIVOT_SAMPLES):
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-np.pi, np.pi, model.nv))
        zero = {j: bool(np.linalg.eigvalsh(C)[0] <= tol)
                for j, (D, C, tol) in _pivots(model, q).items() if np.linalg.eigvalsh(D)[0] <= tol}
        common = zero if common is None else {j: c for j, c in zero.items() if j in common}
        if not common:
            return None
    j = min(common)
    return j, common[j]


def _pivots(model: pin.Model, q: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray, float]]:
    """Articulated-body and composite pivots of every joint at configuration ``q``.

    One leaf-to-root pass (RBDA Table 7.1 without velocities; Table 6.2 for the
    composites), spatial inertias 6×6 at each joint origin in joint axes (linear rows
    first): I^A_λ += X*_j (I^A_j − U_j D_j⁺ U_jᵀ) X*_jᵀ with U_j = I^A_j S_j, and
    I^c_λ += X*_j I^c_j X*_jᵀ, X*_j the force transform joint j → parent λ. D_j⁺
    inverts only the eigenvalues above the tolerance, so a zero pivot passes its
    inertia on unchanged. Armature (rotor inertia on diag(M)) adds to both pivots, as in
    Pinocchio's ABA.

    Returns:
        {j: (D_j = S_jᵀ I^A_j S_j, C_j = S_jᵀ I^c_j S_j, tolerance)}, kg·m² or kg.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    articulated = [np.array(model.inertias[j].matrix()) for j in range(model.njoints)]
    composite = [I.copy() for I in articulated]
    pivots = {}
    for j in range(model.njoints - 1, 0, -1):
        S = np.asarray(data.joints[j].S).reshape(6, model.nvs[j])  # joint frame
        rotor = np.diag(model.armature[model.idx_vs[j]:model.idx_vs[j] + model.nvs[j]])  # on diag(M)
        D, C = S.T @ articulated[j] @ S + rotor, S.T @ composite[j] @ S + rotor
        tol = PIVOT_RTOL * max(float(np.abs(composite[j]).max()), float(np.abs(rotor).max()))
        pivots[j] = (D, C, tol)
        w, V = np.linalg.eigh(D)
        U = articulated[j] @ S @ V[:, w > tol]
        passed = articulated[j] - U @ np.diag(1.0 / w[w > tol]) @ U.T
        X = data.liMi[j].toDualActionMatrix()  # forces: joint j frame → parent frame
        parent = model.parents[j]
        articulated[parent] += X @ passed @ X.T
        composite[parent] += X @ composite[j] @ X.T
    return pivots


def _joint_kind(joint) -> str:
    """URDF-style name of a Pinocchio joint's type, for messages."""
    short = joint.shortname().removeprefix("JointModel")
    for prefix, kind in (("Planar", "planar"), ("FreeFlyer", "free-flyer"), ("Spherical", "spherical"),
                         ("RUB", "continuous"), ("RevoluteUnbounded", "continuous"),
                         ("R", "revolute"), ("P", "prismatic")):
        if short.startswith(prefix):
            return kind
    return short
