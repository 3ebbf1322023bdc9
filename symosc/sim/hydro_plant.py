"""MuJoCo plant of an underwater robot: the rigid-body plant plus the hydrodynamic model.

The body tree is :func:`symosc.sim.plant.build_plant`'s (free joint for the floating
base, gravity on; its M and bias equal Pinocchio's). Every step, the generalized forces
of the SAME numeric model that the symbolic model uses (:func:`symosc.hydro.hydro_forces`)
enter ``qfrc_applied``: buoyancy (cancelling gravity on a neutrally buoyant robot, with
the restoring moment of the centre-of-buoyancy offset) and damping, and, with added
mass, its reaction at the true acceleration.

Added mass cannot enter MuJoCo's M, so it is applied as a force: with MuJoCo's
acceleration a_free of everything else (an ``mj_forward`` with the other forces
applied; Pinocchio velocity coordinates), the accelerations of Basso eq. (89b) solve
(M + M_A) a = M a_free − C_A ζ, i.e. M a = M a_free − (M_A a + C_A ζ); the plant adds
−(M_A a + C_A ζ). The step then integrates exactly the dynamics with added mass (forces
held over the step, like the control torque).

``fluid_model=True`` is a plant-model mismatch case, not the nominal one: MuJoCo's own
inertia-box fluid model (``opt.density`` = ρ, ``opt.viscosity`` of sea water) replaces
the damping and added mass of the hydrodynamic model (MuJoCo's fluid model has no
added-mass acceleration terms, mujoco#3452); buoyancy stays the model's (MuJoCo's
inertia-box model applies none: ``qfrc_passive`` is zero at rest).

Generalized forces are in Pinocchio's velocity coordinates (free flyer: base-link axes)
and mapped with :func:`symosc.sim.plant.velocity_map` (``qfrc = T f``).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from symosc.hydro import HydroModel, hydro_forces, hydro_model
from symosc.sim.plant import (
    PlantOptions, build_plant, mujoco_state_from_pinocchio, pinocchio_state_from_mujoco, velocity_map,
)

SEA_WATER_VISCOSITY = 1.08e-3  # Pa·s, sea water at 20 °C (MuJoCo's opt.viscosity)


@dataclass(frozen=True, eq=False)
class HydroPlant:
    """A MuJoCo model with the hydrodynamic model it applies.

    Attributes:
        robot: the :class:`~symosc.robot.RobotModel`.
        hydro: the hydrodynamic model (added mass applied when ``hydro.with_added_mass``).
        mj_model: the compiled MuJoCo model (no actuators act on the free joint: τ enters
            ``qfrc_applied``).
        fluid_model: MuJoCo's inertia-box fluid model replaces damping and added mass.
    """

    robot: object
    hydro: HydroModel
    mj_model: mujoco.MjModel
    fluid_model: bool = False


def build_hydro_plant(robot, hydro: HydroModel | None = None, options: PlantOptions = PlantOptions(),
                      fluid_model: bool = False) -> HydroPlant:
    """The plant of ``robot`` with its hydrodynamic model (default: its ``hydro.toml``).

    Raises:
        ValueError: the robot has no hydrodynamic model.
    """
    hydro = hydro if hydro is not None else hydro_model(robot)
    if hydro is None:
        raise ValueError(f"robot '{robot.name}' has no hydrodynamic model (no hydro.toml next to its description)")
    mj_model = build_plant(robot.model, options)
    if fluid_model:
        mj_model.opt.density = hydro.rho  # kg/m³
        mj_model.opt.viscosity = SEA_WATER_VISCOSITY
    return HydroPlant(robot=robot, hydro=hydro, mj_model=mj_model, fluid_model=fluid_model)


def set_state(plant: HydroPlant, d: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
    """Write a Pinocchio state (q: nq, v: nv) into ``d``."""
    d.qpos[:], d.qvel[:] = mujoco_state_from_pinocchio(plant.robot.model, plant.mj_model, q, v)


def state(plant: HydroPlant, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """The Pinocchio state (q, v) of ``d``."""
    return pinocchio_state_from_mujoco(plant.robot.model, plant.mj_model, d.qpos, d.qvel)


def acceleration(plant: HydroPlant, d: mujoco.MjData) -> np.ndarray:
    """Pinocchio acceleration of ``d.qacc``: a = Tᵀ q̈_mj, free flyer a_lin −= ω × v_lin
    (MuJoCo's world-frame linear acceleration → the spatial one in base-link axes)."""
    q, v = state(plant, d)
    return _acceleration(plant, d, velocity_map(plant.robot.model, plant.mj_model, q), v)


def _acceleration(plant: HydroPlant, d: mujoco.MjData, T: np.ndarray, v: np.ndarray) -> np.ndarray:
    a = T.T @ d.qacc
    if plant.robot.floating_base:
        a[0:3] -= np.cross(v[3:6], v[0:3])
    return a


def apply_forces(plant: HydroPlant, d: mujoco.MjData, tau: np.ndarray) -> np.ndarray:
    """Set ``qfrc_applied`` to T (τ + hydrodynamic forces) for the current state.

    Args:
        plant: the plant.
        d: its data (state set; its ``qacc`` is overwritten when added mass applies).
        tau: generalized force τ of Basso eq. (89b) (nv: base wrench in base-link axes,
            N and N·m, then joint torques, N·m).

    Returns:
        The generalized hydrodynamic force applied (nv, Pinocchio coordinates, right side).
    """
    model = plant.robot.model
    q, v = state(plant, d)
    T = velocity_map(model, plant.mj_model, q)
    hydro = plant.hydro if not plant.fluid_model else plant.hydro.without_added_mass()
    forces = hydro_forces(hydro, model, q, v, coriolis=False)
    f = -forces.G_B if plant.fluid_model else -(forces.D + forces.G_B)
    d.qfrc_applied[:] = T @ (np.asarray(tau, dtype=float) + f)
    if hydro.with_added_mass:
        mujoco.mj_forward(plant.mj_model, d)
        a_free = _acceleration(plant, d, T, v)
        M = pin.crba(model, model.createData(), q)
        M = np.triu(M) + np.triu(M, 1).T
        a = np.linalg.solve(M + forces.M_A, M @ a_free - forces.h_A)
        reaction = forces.M_A @ a + forces.h_A
        f = f - reaction
        d.qfrc_applied[:] -= T @ reaction
    return f


def step(plant: HydroPlant, d: mujoco.MjData, tau: np.ndarray) -> None:
    """One plant step with generalized force τ (nv) held over it."""
    apply_forces(plant, d, tau)
    mujoco.mj_step(plant.mj_model, d)
