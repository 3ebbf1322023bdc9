"""Model error for robustness studies: a copy of a robot with scaled link inertias.

The controller is generated from the perturbed :class:`~symosc.robot.RobotModel` while the
MuJoCo plant keeps the nominal one, so the controller's M, h, g, Λ, μ, p are wrong by
the given factors (as in Wu, Ott, Dietrich, Table III: ±20 %, ±30 % link masses).

A "link" is a moving body of the Pinocchio model, i.e. ``model.inertias[j]`` of joint
``j > 0`` (fixed URDF links and locked joints are already merged into it). Its mass
(kg) and rotational inertia about its COM (kg·m², body axes) are multiplied by the same
factor f; the COM position is kept, so the spatial inertia scales by f as a whole.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from symosc.errors import InputError
from symosc.robot import RobotModel


@dataclass(frozen=True)
class MassPerturbation:
    """Per-link inertia factors applied to a robot.

    Attributes:
        factors: ``(joint name, factor)`` per moving body, Pinocchio joint order.
        scale: half-width of the uniform random interval [1 - scale, 1 + scale], or None
            when the factors were given explicitly.
        seed: seed of the random factors (numpy ``default_rng``).
    """

    factors: tuple[tuple[str, float], ...]
    scale: float | None = None
    seed: int = 0

    def as_dict(self) -> dict:
        """JSON-serialisable description (used in hashes and reports)."""
        return {"factors": {name: f for name, f in self.factors}, "scale": self.scale, "seed": self.seed}


def _link_names(model: pin.Model) -> dict[str, int]:
    """Names by which a moving body may be addressed: joint name or URDF link name."""
    names = {model.names[j]: j for j in range(1, model.njoints)}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint > 0 and frame.placement.isIdentity():
            names.setdefault(frame.name, frame.parentJoint)
    return names


def link_factors(robot: RobotModel, scale: float | None = None, factors: dict | None = None,
                 seed: int = 0) -> MassPerturbation:
    """Resolve the factor of every moving body of ``robot``.

    Args:
        robot: nominal robot.
        scale: random factors uniform in [1 - scale, 1 + scale] (0 <= scale < 1); bodies
            named in ``factors`` keep their given factor.
        factors: {joint or link name: factor > 0}; bodies not named get 1 (or a random
            factor when ``scale`` is given).
        seed: seed of the random factors.

    Returns:
        The :class:`MassPerturbation`.

    Raises:
        InputError: bad scale, unknown body name, non-positive factor.
    """
    model = robot.model
    if scale is not None and not (0.0 <= float(scale) < 1.0):
        raise InputError(f"mass error: scale must be in [0, 1), got {scale}")
    rng = np.random.default_rng(seed)
    # One draw per joint in order, so the factor of a body does not depend on `factors`.
    random = rng.uniform(1.0 - scale, 1.0 + scale, model.njoints - 1) if scale is not None else None
    result = {model.names[j]: float(random[j - 1]) if random is not None else 1.0
              for j in range(1, model.njoints)}
    names = _link_names(model)
    for key, value in (factors or {}).items():
        if key not in names:
            raise InputError(f"mass error: no joint or link '{key}' in robot '{robot.name}' "
                             f"(moving bodies: {', '.join(model.names[1:])})")
        value = float(value)
        if not (np.isfinite(value) and value > 0.0):
            raise InputError(f"mass error: factor of '{key}' must be positive, got {value}")
        result[model.names[names[key]]] = value
    return MassPerturbation(tuple(result.items()), None if scale is None else float(scale), int(seed))


def perturb_robot(robot: RobotModel, scale: float | None = None, factors: dict | None = None,
                  seed: int = 0, suffix: str | None = None) -> RobotModel:
    """Copy of ``robot`` whose link masses and inertia tensors are scaled.

    Args:
        robot: nominal robot (left unchanged).
        scale: random per-link factors uniform in [1 - scale, 1 + scale].
        factors: explicit {joint or link name: factor}; see :func:`link_factors`.
        seed: seed of the random factors.
        suffix: appended to the robot name so generated folders and C prefixes do not
            collide with the nominal ones; default ``_merr<8 hex digits of the factors>``.

    Returns:
        A new :class:`RobotModel` with a copied, perturbed Pinocchio model, a
        ``source_sha256`` that includes the factors (so spec hashes differ) and the
        perturbation recorded in ``provenance``.
    """
    return apply_perturbation(robot, link_factors(robot, scale, factors, seed), suffix)


def apply_perturbation(robot: RobotModel, perturbation: MassPerturbation,
                       suffix: str | None = None) -> RobotModel:
    """Copy of ``robot`` with the factors of ``perturbation`` applied (see :func:`perturb_robot`)."""
    model = pin.Model(robot.model)  # deep copy
    names = {model.names[j]: j for j in range(1, model.njoints)}
    for name, factor in perturbation.factors:
        if name not in names:
            raise InputError(f"mass error: no joint '{name}' in robot '{robot.name}'")
        j = names[name]
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass * factor, inertia.lever.copy(),
                                        np.asarray(inertia.inertia) * factor)
    description = json.dumps(perturbation.as_dict(), sort_keys=True)
    tag = hashlib.sha256(description.encode()).hexdigest()
    digest = hashlib.sha256((robot.source_sha256 + description).encode()).hexdigest()
    name = robot.name + (suffix if suffix is not None else f"_merr{tag[:8]}")
    provenance = (robot.provenance + "\n" if robot.provenance else "") + f"mass error: {description}"
    return dataclasses.replace(robot, name=name, model=model, source_sha256=digest, provenance=provenance)
