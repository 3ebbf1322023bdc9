"""The aiauv robot: description, symbolic model with hydrodynamics, and its MuJoCo plant.

Oracles: Pinocchio (CRBA, RNEA, frame Jacobians) plus the numeric hydrodynamic model;
MuJoCo's mass matrix (``mj_fullM``), bias and accelerations of the plant
(symosc/sim/hydro_plant.py) with the hydrodynamic forces applied; closed forms of the
cylinder links and of the restoring moment.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from symosc.hydro import hydro_forces, hydro_model
from symosc.robot import load_robot, robots_dir
from symosc.sim.hydro_plant import acceleration, apply_forces, build_hydro_plant, set_state, state, step
from symosc.sim.plant import PlantOptions, velocity_map
from symosc.symbolic import symbolic_model

STATES = 10
RHO, RADIUS = 1025.0, 0.1  # kg/m³, m (robots/aiauv/robot.toml)


def relative(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """aiauv as built in (added mass on) and a copy whose hydro.toml has added_mass = false."""
    folder = tmp_path_factory.mktemp("aiauv_no_added_mass") / "aiauv"
    shutil.copytree(robots_dir() / "aiauv", folder)
    hydro = folder / "hydro.toml"
    text = hydro.read_text()
    assert "added_mass = true" in text
    hydro.write_text(text.replace("added_mass = true", "added_mass = false", 1))
    return {True: load_robot("aiauv"), False: load_robot(folder)}


@pytest.fixture(scope="module")
def functions(robots):
    out = {}
    for added_mass, robot in robots.items():
        sym = symbolic_model(robot)
        out[added_mass] = ca.Function("model", [sym.q, sym.dq], [sym.M, sym.h, sym.g, sym.hydro.M_A])
    return out


def test_description():
    """14 DOF (m̌ = n + 6), joints alternating pitch/yaw, neutrally buoyant solid cylinders."""
    robot = load_robot("aiauv")
    model = robot.model
    assert (robot.nq, robot.nv) == (15, 14) and robot.floating_base
    assert [t.name for t in robot.tasks] == ["ee", "base", "joints"]
    assert [t.dim for t in robot.tasks] == [6, 3, 8]
    assert all(t.kp == (0.04,) * t.dim and t.kd == (0.4,) * t.dim for t in robot.tasks)  # Basso Sec. 5
    for k in range(1, 9):
        # odd joints pitch (about link y), even joints yaw (about link z)
        assert model.joints[k + 1].shortname() == ("JointModelRY" if k % 2 else "JointModelRZ")
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.q_rest)
    assert np.allclose(data.oMf[model.getFrameId("ee")].translation, [0.5 + 8 * 0.45, 0.0, 0.0], atol=1e-15)
    hydro = hydro_model(robot)
    assert len(hydro.links) == 9 and hydro.with_added_mass
    for link in hydro.links:
        inertia = model.inertias[link.joint]
        length = link.volume / (np.pi * RADIUS**2)
        assert inertia.mass == pytest.approx(RHO * link.volume, rel=1e-15)  # neutrally buoyant
        expected = np.diag([0.5, 0.0, 0.0]) * inertia.mass * RADIUS**2 + \
            np.diag([0.0, 1.0, 1.0]) * inertia.mass * (3 * RADIUS**2 + length**2) / 12
        assert np.allclose(inertia.inertia, expected, rtol=1e-15, atol=0)
        assert np.allclose(link.center, inertia.lever, atol=1e-15)  # hydrodynamic centre at the CG
        assert np.allclose(link.buoyancy, [0.0, 0.0, 0.02], atol=1e-15)
    assert np.all(robot.effort_limits == [250, 200, 200, 100, 100, 100] + [50] * 8)


@pytest.mark.parametrize("added_mass", [True, False])
def test_symbolic_model_matches_pinocchio_with_hydrodynamics(robots, added_mass):
    """M, h, g and the task frames' J, J̇q̇ vs Pinocchio + the numeric hydrodynamic model."""
    robot = robots[added_mass]
    model = robot.model
    sym = symbolic_model(robot)
    frames = ["ee", "base_link"]
    outputs = [sym.M, sym.h, sym.g] + [x for f in frames for x in (sym.frame_jacobian(f), sym.frame_dJdq(f))]
    function = ca.Function("f", [sym.q, sym.dq], outputs)
    hydro = hydro_model(robot)
    rng = np.random.default_rng(21)
    for _ in range(STATES):
        q, v = random_state(model, rng)
        out = [np.array(x) for x in function(q, v)]
        data = model.createData()
        forces = hydro_forces(hydro, model, q, v)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T + forces.M_A
        h = pin.rnea(model, data, q, v, np.zeros(model.nv)) + forces.h_A + forces.D + forces.G_B
        g = pin.computeGeneralizedGravity(model, data, q) + forces.G_B
        assert relative(out[0], M) < 1e-12 and relative(out[1].ravel(), h) < 1e-12
        assert relative(out[2].ravel(), g) < 1e-12
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        for k, name in enumerate(frames):
            fid = model.getFrameId(name)
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            dJdq = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
            assert relative(out[3 + 2 * k], J) < 1e-12 and relative(out[4 + 2 * k].ravel(), dJdq) < 1e-12


@pytest.mark.parametrize("added_mass", [True, False])
def test_plant_matches_symbolic_model(robots, functions, added_mass):
    """At 10 seeded states and random τ: MuJoCo's M equals the symbolic M (minus Σ J_bᵀ M_A J_b
    with added mass), its bias minus the applied hydrodynamic force equals the symbolic
    h = C q̇ + D + G (no added mass), and the plant's accelerations equal M⁻¹(τ − h) of
    the symbolic model (with added mass: of the augmented M and C), all to 1e-9 relative."""
    robot = robots[added_mass]
    model = robot.model
    plant = build_hydro_plant(robot)
    mj, d = plant.mj_model, mujoco.MjData(plant.mj_model)
    rng = np.random.default_rng(31)
    for _ in range(STATES):
        q, v = random_state(model, rng)
        tau = rng.uniform(-1, 1, model.nv) * robot.effort_limits
        M, h, _, M_A = (np.array(x) for x in functions[added_mass](q, v))
        h = h.ravel()
        set_state(plant, d, q, v)
        T = velocity_map(model, mj, q)
        mujoco.mj_forward(mj, d)
        M_mj = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, M_mj)
        assert relative(T.T @ M_mj @ T, M - M_A) < 1e-9
        assert (np.abs(M_A).max() > 1.0) == added_mass
        applied = apply_forces(plant, d, tau)
        mujoco.mj_forward(mj, d)
        a = acceleration(plant, d)
        assert relative(a, np.linalg.solve(M, tau - h)) < 1e-9
        if not added_mass:  # MuJoCo's bias is T rnea(q, v, a0), a0 = (−ω × v_lin, 0) (plant.py)
            a0 = np.zeros(model.nv)
            a0[0:3] = -np.cross(v[3:6], v[0:3])
            forces = T.T @ (d.qfrc_bias - d.qfrc_applied) + tau - M @ a0
            assert relative(forces, h) < 1e-9
            assert relative(-applied, h - pin.rnea(model, model.createData(), q, v, np.zeros(model.nv))) < 1e-12


def test_plant_at_rest_feels_only_the_restoring_moment(robots):
    """Zero τ, zero velocity: horizontal and straight the plant stays at rest; rolled by φ
    the net generalized force is the roll moment −z_B g sin φ Σ m_k only (no force)."""
    robot = robots[True]
    model = robot.model
    plant = build_hydro_plant(robot)
    mj, d = plant.mj_model, mujoco.MjData(plant.mj_model)
    total_mass = sum(inertia.mass for inertia in model.inertias[1:])
    for phi in (0.0, 0.3, -0.8):
        q = robot.q_rest.copy()
        q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(phi, 0.0, 0.0)).coeffs()
        set_state(plant, d, q, np.zeros(model.nv))
        apply_forces(plant, d, np.zeros(model.nv))
        mujoco.mj_forward(mj, d)
        T = velocity_map(model, mj, q)
        net = T.T @ (d.qfrc_applied - d.qfrc_bias)  # gravity + buoyancy, base-link axes
        expected = np.zeros(model.nv)
        expected[3] = -0.02 * 9.81 * np.sin(phi) * total_mass
        assert np.abs(net - expected).max() < 1e-11 * total_mass * 9.81
        if phi == 0.0:
            assert np.abs(d.qacc).max() < 1e-12


def test_fluid_model_is_a_different_plant(robots):
    """MuJoCo's inertia-box fluid model (the mismatch case): no force at rest, dissipative in
    motion; the plant then applies the model's buoyancy only (no damping, no added mass)."""
    robot = robots[True]
    model = robot.model
    plant = build_hydro_plant(robot, fluid_model=True)
    mj, d = plant.mj_model, mujoco.MjData(plant.mj_model)
    set_state(plant, d, robot.q_rest, np.zeros(model.nv))
    mujoco.mj_forward(mj, d)
    assert np.abs(d.qfrc_passive).max() == 0.0
    rng = np.random.default_rng(41)
    for _ in range(STATES):
        q, v = random_state(model, rng)
        set_state(plant, d, q, v)
        mujoco.mj_forward(mj, d)
        passive = velocity_map(model, mj, q).T @ d.qfrc_passive
        assert v @ passive < 0.0
        applied = apply_forces(plant, d, np.zeros(model.nv))
        assert relative(applied, -hydro_forces(plant.hydro, model, q, v).G_B) < 1e-15


def test_generate_osc_refuses_the_floating_base_in_one_line(tmp_path):
    """The default osc law has no free-flyer posture error: exit 2, one line naming the joint."""
    result = subprocess.run([sys.executable, "-m", "symosc.cli", "generate", "aiauv", "--controller", "osc",
                             "--no-build", "--out", str(tmp_path)], capture_output=True, text=True,
                            env=dict(os.environ))
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "root_joint" in result.stderr
    assert "Traceback" not in result.stderr


def test_free_drift_loses_energy(robots):
    """Zero τ from a rolled, bent pose: the energy ½ q̇ᵀ(M + M_A)q̇ + U, U = −Σ ρ V g (r_B − r_G)·z
    (gravity + buoyancy), decreases over every 0.1 s of a 3 s plant run with added mass."""
    robot = robots[True]
    model = robot.model
    plant = build_hydro_plant(robot, options=PlantOptions(timestep=0.002))
    mj, d = plant.mj_model, mujoco.MjData(plant.mj_model)
    q = robot.q_rest.copy()
    q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0.3, 0.0, 0.0)).coeffs()
    q[7:] = 0.3
    set_state(plant, d, q, np.zeros(model.nv))

    def energy():
        q, v = state(plant, d)
        data = model.createData()
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T + hydro_forces(plant.hydro, model, q, v).M_A
        pin.forwardKinematics(model, data, q)
        U = -sum(plant.hydro.rho * link.volume * 9.81 * (data.oMi[link.joint].rotation @ link.rotation
                                                          @ link.buoyancy)[2] for link in plant.hydro.links)
        return 0.5 * v @ M @ v + U

    energies = []
    for k in range(1501):
        if k % 50 == 0:
            energies.append(energy())
        step(plant, d, np.zeros(model.nv))
    assert np.all(np.diff(energies) < 0.0), np.diff(energies)
    assert energies[0] - energies[-1] > 0.1  # J: the motion did happen
