"""adm_pd (6), adm_model (16), adm_adaptive (24), (27), (29), adm_sliding (33) of the
admittance paper: the generated C against numpy on Pinocchio quantities."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import symosc
from controllers.admittance_oracle import admittance_robot, close, coriolis, gravity_regressor, states
from conftest import pinocchio_quantities
from symosc.controllers import build_controller
from symosc.controllers.admittance_gains import paper_gains
from symosc.errors import InputError
from symosc.robot import load_robot

ROBOTS = ["pantilt", "exo4"]


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    out = tmp_path_factory.mktemp("admittance")
    cache = {}

    def get(name: str, law: str):
        if (name, law) not in cache:
            cache[name, law] = symosc.load(symosc.generate(admittance_robot(name), law, out=out))
        return cache[name, law]

    return get


def references(rng, q, nv):
    return {"q_r": q + 0.1 * rng.standard_normal(nv), "dq_r": rng.standard_normal(nv),
            "ddq_r": rng.standard_normal(nv)}


@pytest.mark.parametrize("name", ROBOTS)
def test_adm_pd_and_adm_model_match_eqs_6_and_16(name, folders):
    robot = admittance_robot(name)
    pd, model_based = folders(name, "adm_pd"), folders(name, "adm_model")
    assert set(pd.roles) == {"tau", "admittance", "opspace"}
    assert set(model_based.roles) == {"tau", "admittance", "opspace", "regressor"}
    nv = robot.nv
    for rng, q, v in states(robot, 31, 50):
        refs = references(rng, q, nv)
        Kp, Kv = rng.uniform(10, 5000, nv), rng.uniform(1, 100, nv)
        e, de = q - refs["q_r"], v - refs["dq_r"]
        tau = pd.tau(q=q, dq=v, Kp=Kp, Kv=Kv, **refs)["tau"]
        assert close(tau, -Kp * e - Kv * de)  # eq. (6): no gravity term
        ref = pinocchio_quantities(robot.model, q, v, [])
        out = model_based.tau(q=q, dq=v, Kp=Kp, Kv=Kv, **refs)
        expected = ref["M"] @ (refs["ddq_r"] - Kv * de - Kp * e) + ref["h"]  # eq. (16), x = q
        assert close(out["tau"], expected) and out["status"] == 0


@pytest.mark.parametrize("name", ROBOTS)
def test_defaults_are_the_papers_tables(name, folders):
    robot = admittance_robot(name)
    rng = np.random.default_rng(32)
    q, v = robot.q_rest, rng.standard_normal(robot.nv)
    refs = references(rng, q, robot.nv)
    cells = paper_gains(name, "adm_pd")
    tau = folders(name, "adm_pd").tau(q=q, dq=v, **refs)["tau"]
    assert close(tau, -cells["Kp"].value * (q - refs["q_r"]) - cells["Kv"].value * (v - refs["dq_r"]))
    assert (paper_gains("pantilt", "adm_pd")["Kp"].value, paper_gains("exo4", "adm_sliding")["Km"].value) == (5e3, 1.0)


@pytest.mark.parametrize("name", ROBOTS)
def test_adm_adaptive_matches_eqs_24_27_29(name, folders):
    robot = admittance_robot(name)
    controller = folders(name, "adm_adaptive")
    assert set(controller.roles) == {"tau", "admittance", "opspace", "regressor"}
    nv = robot.nv
    for rng, q, v in states(robot, 33, 50):
        refs = references(rng, q, nv)
        Yg, theta = gravity_regressor(robot.model, q)
        Lam, Ks = rng.uniform(1, 100, nv), rng.uniform(0.1, 10, nv)
        K_theta = rng.uniform(1e-3, 1, theta.size)
        theta_hat = theta * rng.uniform(0.5, 1.5, theta.size)
        dt = rng.uniform(1e-4, 1e-2)
        out = controller.tau(q=q, dq=v, Lambda=Lam, Ks=Ks, K_theta=K_theta, theta_hat=theta_hat, dt=dt, **refs)
        Omega = (v - refs["dq_r"]) + Lam * (q - refs["q_r"])  # eq. (24)
        assert close(out["tau"], -Ks * Omega + Yg @ theta_hat)  # eq. (27)
        assert close(out["theta_hat_next"], theta_hat - dt * (Yg.T @ Omega) / K_theta)  # eq. (29), Euler
        # The default Θ̂ is the nominal θ: with K_s = 0 the law is exact gravity compensation.
        g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
        assert close(controller.tau(q=q, dq=v, Ks=np.zeros(nv), **refs)["tau"], g)


@pytest.mark.parametrize("name", ROBOTS)
def test_adaptive_update_gives_the_lyapunov_derivative_of_eq_30(name, folders):
    """With the plant's own model (Θ* = θ, d = 0) the closed loop (5) + (27) and the update
    (29) give V̇ of (30) = −ΩᵀK_sΩ − ΩᵀY_{s2}Θ_{s2}, Y_{s2}Θ_{s2} = M q̈_s + C q̇_s (eq. 26)."""
    robot = admittance_robot(name)
    controller = folders(name, "adm_adaptive")
    nv = robot.nv
    for rng, q, v in states(robot, 34, 30):
        refs = references(rng, q, nv)
        _, theta = gravity_regressor(robot.model, q)
        Lam, Ks = rng.uniform(1, 100, nv), rng.uniform(0.1, 10, nv)
        K_theta, dt = rng.uniform(1e-3, 1, theta.size), 1e-3
        theta_hat = theta * rng.uniform(0.5, 1.5, theta.size)
        out = controller.tau(q=q, dq=v, Lambda=Lam, Ks=Ks, K_theta=K_theta, theta_hat=theta_hat, dt=dt, **refs)
        ref = pinocchio_quantities(robot.model, q, v, [])
        M, C = ref["M"], coriolis(robot.model, q, v)
        ddq = np.linalg.solve(M, out["tau"] - ref["h"])  # the plant, eq. (5)
        e, de = q - refs["q_r"], v - refs["dq_r"]
        Omega, dOmega = de + Lam * e, (ddq - refs["ddq_r"]) + Lam * de
        dtheta_hat = (out["theta_hat_next"] - theta_hat) / dt
        V_dot = Omega @ M @ dOmega + 0.5 * Omega @ (C + C.T) @ Omega + (theta_hat - theta) @ (K_theta * dtheta_hat)
        dq_s, ddq_s = refs["dq_r"] - Lam * e, refs["ddq_r"] - Lam * de
        expected = -Omega @ (Ks * Omega) - Omega @ (M @ ddq_s + C @ dq_s)
        assert abs(V_dot - expected) <= 1e-9 * max(1.0, abs(expected), abs(Omega @ (Ks * Omega)))


@pytest.mark.parametrize("name", ROBOTS)
def test_adm_sliding_matches_eq_33_and_its_boundary_layer(name, folders):
    robot = admittance_robot(name)
    controller = folders(name, "adm_sliding")
    nv = robot.nv
    for rng, q, v in states(robot, 35, 50):
        refs = references(rng, q, nv)
        Lam, Ks, Km = rng.uniform(1, 100, nv), rng.uniform(0.1, 10, nv), rng.uniform(0.1, 5, nv)
        Omega = (v - refs["dq_r"]) + Lam * (q - refs["q_r"])
        tau = controller.tau(q=q, dq=v, Lambda=Lam, Ks=Ks, Km=Km, **refs)["tau"]  # default φ = 0
        assert close(tau, -Ks * Omega - Km * np.sign(Omega))
        phi = rng.uniform(0.1, 3.0)
        tau = controller.tau(q=q, dq=v, Lambda=Lam, Ks=Ks, Km=Km, phi=phi, **refs)["tau"]
        assert close(tau, -Ks * Omega - Km * np.clip(Omega / phi, -1, 1))


def test_adm_sliding_sign_at_zero_and_across_the_layer(folders):
    """sgn(0) = 0 exactly (q = q_r, q̇ = q̇_r row by row); sat(Ω/φ) is linear inside |Ω| < φ."""
    robot = admittance_robot("exo4")
    controller = folders("exo4", "adm_sliding")
    nv = robot.nv
    q, Lam, Ks, Km = robot.q_rest, np.full(nv, 2.0), np.full(nv, 3.0), np.array([1.0, 2.0, 3.0, 4.0])
    on_surface = {"q_r": q.copy(), "dq_r": np.zeros(nv), "ddq_r": np.zeros(nv)}
    for phi in (0.0, 0.5):
        out = controller.tau(q=q, dq=np.zeros(nv), Lambda=Lam, Ks=Ks, Km=Km, phi=phi, **on_surface)
        assert np.all(out["tau"] == 0.0) and out["status"] == 0
    # Ω = q̇ − q̇_r: rows 0, 1 at ±1e-12 (sgn jumps to ±K_m), row 2 inside the layer, row 3 outside.
    dq = np.array([1e-12, -1e-12, 0.2, -0.9])
    tau = controller.tau(q=q, dq=dq, Lambda=Lam, Ks=np.zeros(nv), Km=Km, **on_surface)["tau"]
    assert np.array_equal(tau, -Km * np.sign(dq))
    tau = controller.tau(q=q, dq=dq, Lambda=Lam, Ks=np.zeros(nv), Km=Km, phi=0.5, **on_surface)["tau"]
    assert close(tau, -Km * np.array([2e-12, -2e-12, 0.4, -1.0]), 1e-12)


def test_admittance_laws_need_an_admittance_table():
    with pytest.raises(InputError, match=r"robot 'panda': controller 'adm_pd' needs an \[admittance\] table"):
        build_controller(load_robot("panda"), "adm_pd")
    robot = admittance_robot("pantilt")
    with pytest.raises(InputError, match="robot 'pantilt': controller 'adm_sliding' needs an \\[admittance\\]"):
        build_controller(dataclasses.replace(robot, admittance=None), "adm_sliding")
