"""The hydrodynamic model (symosc/hydro.py, symosc/hydro_symbolic.py) on aiauv.

Oracles: the numeric model on Pinocchio's velocities and Jacobians vs the symbolic one;
Pinocchio's CRBA/RNEA with the added mass written as extra rigid inertia (where M_A is
one); Ṁ − 2C skew-symmetry by finite differences of the symbolic M; the energy identity
q̇ᵀ C_A q̇ = ½ q̇ᵀ Ṁ_A q̇; closed-form buoyancy of a rolled straight vehicle.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from symosc.errors import InputError
from symosc.hydro import hydro_forces, hydro_model, read_hydro
from symosc.hydro_symbolic import hydro_terms
from symosc.robot import load_robot, robots_dir
from symosc.symbolic import symbolic_model

STATES = 10


@pytest.fixture(scope="module")
def aiauv():
    robot = load_robot("aiauv")
    return robot, hydro_model(robot), symbolic_model(robot)


def relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


def symbolic_function(sym, hydro):
    terms = hydro_terms(sym, hydro)
    return ca.Function("hydro", [sym.q, sym.dq], [terms.M_A, terms.h_A, terms.D, terms.G_B])


def rigid_added_mass(hydro):
    """The model with every link's M_A = diag(m, m, m, I_x, I_y, I_z): a rigid inertia."""
    links = tuple(dataclasses.replace(link, added_mass=np.array([3.0, 3.0, 3.0, 0.1, 0.2, 0.3]) * (k + 1))
                  for k, link in enumerate(hydro.links))
    return dataclasses.replace(hydro, links=links, with_added_mass=True)


@pytest.mark.parametrize("added_mass", [True, False])
def test_numeric_and_symbolic_hydro_forces_agree(aiauv, added_mass):
    robot, hydro, sym = aiauv
    hydro = hydro if added_mass else hydro.without_added_mass()
    function = symbolic_function(sym, hydro)
    rng = np.random.default_rng(3)
    worst = {}
    for _ in range(STATES):
        q, v = random_state(robot.model, rng)
        numeric = hydro_forces(hydro, robot.model, q, v)
        out = [np.array(x) for x in function(q, v)]
        for key, a, b in (("M_A", out[0], numeric.M_A), ("h_A", out[1].ravel(), numeric.h_A),
                          ("D", out[2].ravel(), numeric.D), ("G_B", out[3].ravel(), numeric.G_B)):
            worst[key] = max(worst.get(key, 0.0), relative(a, b))
        assert np.abs(numeric.D).max() > 1.0 and np.abs(numeric.G_B).max() > 1.0  # the terms are not zero
        assert (np.abs(numeric.M_A).max() > 1.0) == added_mass
    assert max(worst.values()) < 1e-12, worst


def test_added_mass_equals_rigid_inertia_where_it_is_one(aiauv):
    """With M_A = diag(m I, I_c) at each centre, the added-mass terms are those of extra rigid
    bodies: Pinocchio's CRBA and RNEA (gravity off) of the augmented model minus the original."""
    robot, hydro, _ = aiauv
    hydro = rigid_added_mass(hydro)
    model = robot.model.copy()
    model.gravity = pin.Motion.Zero()
    augmented = model.copy()
    for link in hydro.links:
        m_A = link.added_mass
        extra = pin.Inertia(m_A[0], np.zeros(3), np.diag(m_A[3:6]))
        augmented.inertias[link.joint] = augmented.inertias[link.joint] + \
            pin.SE3(link.rotation, link.center).act(extra)
    rng = np.random.default_rng(5)
    for _ in range(STATES):
        q, v = random_state(model, rng)
        forces = hydro_forces(hydro, model, q, v)
        data, data_aug = model.createData(), augmented.createData()
        M = pin.crba(model, data, q)
        M_aug = pin.crba(augmented, data_aug, q)
        M_A = np.triu(M_aug - M) + np.triu(M_aug - M, 1).T
        h_A = pin.rnea(augmented, data_aug, q, v, np.zeros(model.nv)) - pin.rnea(model, data, q, v, np.zeros(model.nv))
        assert relative(forces.M_A, M_A) < 1e-12
        assert relative(forces.h_A, h_A) < 1e-12
        assert relative(forces.C_A @ v, h_A) < 1e-12


def test_Mdot_minus_2C_is_skew_with_added_mass(aiauv):
    """Ṁ − 2C skew-symmetric for the symbolic M (rigid + added mass) and C = Pinocchio's
    rigid C + C_A; Ṁ by central differences along q(t) = q ⊕ t q̇; and C q̇ is the symbolic
    h without gravity, buoyancy and damping."""
    robot, hydro, sym = aiauv
    model = robot.model
    function = ca.Function("Mh", [sym.q, sym.dq], [sym.M, sym.h, sym.g, sym.hydro.D])
    rng = np.random.default_rng(8)
    eps = 1e-6
    for _ in range(STATES):
        q, v = random_state(model, rng)
        M_plus = np.array(function(pin.integrate(model, q, eps * v), v)[0])
        M_minus = np.array(function(pin.integrate(model, q, -eps * v), v)[0])
        Mdot = (M_plus - M_minus) / (2 * eps)
        C = pin.computeCoriolisMatrix(model, model.createData(), q, v) + hydro_forces(hydro, model, q, v).C_A
        S = Mdot - 2 * C
        assert np.abs(S + S.T).max() < 1e-6 * np.abs(S).max()
        _, h, g, D = (np.array(x) for x in function(q, v))
        assert relative(C @ v, (h - g - D).ravel()) < 1e-12


def test_added_mass_coriolis_does_no_work(aiauv):
    """q̇ᵀ C_A q̇ = ½ q̇ᵀ Ṁ_A q̇ (the kinetic energy ½ q̇ᵀ M_A q̇ changes only by work)."""
    robot, hydro, _ = aiauv
    model = robot.model
    rng = np.random.default_rng(9)
    eps = 1e-6
    for _ in range(STATES):
        q, v = random_state(model, rng)
        forces = hydro_forces(hydro, model, q, v)
        plus = hydro_forces(hydro, model, pin.integrate(model, q, eps * v), v).M_A
        minus = hydro_forces(hydro, model, pin.integrate(model, q, -eps * v), v).M_A
        half_Mdot = 0.5 * v @ ((plus - minus) / (2 * eps)) @ v
        assert abs(v @ forces.h_A - half_Mdot) < 1e-7 * max(1.0, abs(half_Mdot))


def test_damping_dissipates(aiauv):
    """q̇ᵀ D(θ, ζ) q̇ = Σ ν_kᵀ (D_l + D_q|ν_k|) ν_k > 0 at every moving state."""
    robot, hydro, _ = aiauv
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(10)
    for _ in range(STATES):
        q, v = random_state(model, rng)
        D = hydro_forces(hydro, model, q, v).D
        pin.forwardKinematics(model, data, q, v)
        power = 0.0
        for link in hydro.links:
            nu = pin.SE3(link.rotation, link.center).actInv(data.v[link.joint]).vector
            power += nu @ ((link.linear + link.quadratic * np.abs(nu)) * nu)
        assert power > 0.0
        assert abs(v @ D - power) < 1e-12 * power


def test_restoring_force_of_a_neutrally_buoyant_vehicle(aiauv):
    """G(ξ) = g + G_B: no net force at any pose (neutral buoyancy); straight and rolled by φ
    it is only the roll moment z_B g sin φ Σ m_k (CB z_B = 0.02 m above every CG)."""
    robot, hydro, sym = aiauv
    model = robot.model
    G = ca.Function("G", [sym.q], [sym.g])
    total_mass = sum(inertia.mass for inertia in model.inertias[1:])
    assert abs(total_mass - hydro.rho * sum(link.volume for link in hydro.links)) < 1e-12 * total_mass
    rng = np.random.default_rng(12)
    for _ in range(STATES):
        q, _ = random_state(model, rng)
        value = np.array(G(q)).ravel()
        assert np.abs(value[0:3]).max() < 1e-11 * np.abs(value).max()
        assert np.abs(value).max() > 1.0  # a restoring moment at a random pose
    for phi in (0.0, 0.4, -1.1):
        q = robot.q_rest.copy()
        q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(phi, 0.0, 0.0)).coeffs()
        expected = np.zeros(model.nv)
        expected[3] = 0.02 * 9.81 * np.sin(phi) * total_mass
        assert np.abs(np.array(G(q)).ravel() - expected).max() < 1e-12 * max(1.0, abs(expected[3]))


@pytest.mark.parametrize("edit,field", [
    (("volume = 0.031415926535897934", "volume = -1.0"), "links[0].volume"),
    (('body = "link3"', 'body = "link33"'), "links[3].body"),
    (("quadratic = [3.22013246993, 112.75, 112.75, ", "quadratic = [112.75, 112.75, "), "links[0].quadratic"),
    (("added_mass = true", "added_mass = 1"), "added_mass"),
    (("rho = 1025.0", "rho = 1025.0\ndensity = 3"), "density"),
])
def test_bad_hydro_file_is_one_line_naming_the_field(tmp_path, edit, field):
    robot = load_robot("aiauv")
    text = (robots_dir() / "aiauv" / "hydro.toml").read_text()
    assert edit[0] in text
    path = tmp_path / "hydro.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputError) as error:
        read_hydro(path, robot.model)
    message = str(error.value)
    assert "\n" not in message and str(path) in message and field in message
