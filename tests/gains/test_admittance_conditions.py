"""Gain conditions of the admittance paper (Theorems 1-3) in ``symosc verify``.

Oracles: finite differences (Ṁ − 2C skew), Pinocchio's RNEA (C q̇ + G), brute-force grids
(β's), numerical integration of the filter's impulse response (reference bounds), numpy
eigenvalues (Q3), sampled states of the tracking ball (soundness of k̄).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy import signal

import symosc
from symosc.cli import main
from symosc.gains import admittance as adm
from symosc.gains import admittance_theorems as thm
from symosc.gains.admittance_conditions import admittance_conditions
from symosc.gains.config import read_config
from symosc.gains.sampling import joint_box, sample_states
from symosc.gains.verify import run_verify

#: The admittance paper's maps (eqs. (9) inverted, (11); models (9), (10)), shared with the
#: controller tests.
DATA = Path(__file__).resolve().parents[1] / "data"
PANTILT = (DATA / "pantilt_admittance.toml").read_text()
EXO4 = (DATA / "exo4_admittance.toml").read_text()


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("adm")
    out = {}
    for name, text in (("pantilt", PANTILT), ("exo4", EXO4)):
        out[name] = folder / f"{name}.toml"
        out[name].write_text(text + "[verify]\nsamples = 2000\n")
    return out


def _robot(name, configs):
    from symosc.gains.config import load_configured_robot

    return load_configured_robot(name, read_config(configs[name]))


@pytest.mark.parametrize("name", ["pantilt", "exo4"])
def test_christoffel_c_skew_and_rnea(name, configs):
    robot = symosc.load_robot(name)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(3)
    lower, upper, _ = joint_box(robot)
    for _ in range(5):
        q, dq = rng.uniform(lower, upper), rng.standard_normal(robot.nv)
        C = adm.coriolis_matrix(adm.coriolis_terms(robot, q), dq)
        h = 1e-6
        Mdot = (pin.crba(model, data, q + h * dq).copy() - pin.crba(model, data, q - h * dq).copy()) / (2 * h)
        Mdot = np.triu(Mdot) + np.triu(Mdot, 1).T
        N = Mdot - 2 * C
        assert np.max(np.abs(N + N.T)) < 1e-7 * max(1.0, np.max(np.abs(Mdot)))
        nle = pin.rnea(model, data, q, dq, np.zeros(robot.nv)) - pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(C @ dq, nle, rtol=1e-10, atol=1e-12)


def test_betas_against_a_brute_force_grid(configs):
    """pantilt (2 DOF): a 61 × 61 grid of the box and 181 directions q̇ = (cos θ, sin θ)."""
    robot = symosc.load_robot("pantilt")
    consts = adm.admittance_constants(robot, sample_states(robot, 10_000, seed=1))
    lower, upper, _ = joint_box(robot)
    grid = np.array(np.meshgrid(*(np.linspace(a, b, 61) for a, b in zip(lower, upper)))).reshape(2, -1).T
    M, G = adm.mass_and_gravity(robot, grid)
    theta = np.linspace(0, np.pi, 181)
    dirs = np.stack([np.cos(theta), np.sin(theta)], 1)
    cn = np.linalg.norm(adm.coriolis_matrix(adm.coriolis_terms(robot, grid)[:, None], dirs[None]), ord=2, axis=(-2, -1))
    brute = {"beta1": np.linalg.eigvalsh(M)[:, -1].max(), "lambda_m": np.linalg.eigvalsh(M)[:, 0].min(),
             "beta2": cn.max(), "beta3": np.linalg.norm(G, axis=1).max()}
    for name, value in brute.items():
        assert consts[name].value == pytest.approx(value, rel=2e-3), name
        sense = -1 if name == "lambda_m" else 1
        assert sense * (consts[name].value - value) >= -1e-9 * abs(value), name  # refined ≥ grid (sup)
    for name in ("beta1", "beta3"):
        assert consts[name].guaranteed >= consts[name].value


@pytest.mark.parametrize("mass, damping, stiffness", [(1.0, 140.0, 4000.0), (1.0, 20.0, 4000.0), (2.0, 8.0, 32.0)])
def test_reference_bounds_from_the_impulse_response(mass, damping, stiffness):
    """G_x, G_dx against the numerically integrated impulse response; S x over the box exact."""
    from symosc.admittance import impulse_bounds

    t = np.linspace(0.0, 40.0 * mass / damping + 20.0 / math.sqrt(stiffness / mass), 400_001)
    _, h = signal.impulse(([1.0], [mass, damping, stiffness]), T=t)
    gx, gdx, _ = impulse_bounds(mass, damping, stiffness)
    assert gx == pytest.approx(np.trapezoid(np.abs(h), t), rel=1e-4)
    assert gdx == pytest.approx(np.trapezoid(np.abs(np.gradient(h, t)), t), rel=1e-3)
    S = np.array([[0.0, 1.0], [-1.0, 0.3]])
    refs = adm.reference_bounds(mass, damping, stiffness, S, [2.0, 3.0], 0.001, 90.0, 0.05, 4.0)
    x = np.random.default_rng(0).uniform(-1, 1, (20000, 2)) * np.array(refs.x_r)
    assert np.linalg.norm(x @ S.T, axis=1).max() / 0.001 <= refs.dq_r * (1 + 1e-12)
    vertices = [np.linalg.norm(S @ (np.array(refs.x_r) * [a, b])) for a in (-1, 1) for b in (-1, 1)]
    assert refs.dq_r == pytest.approx(max(vertices) / 0.001, rel=1e-12)
    assert refs.dq_s == pytest.approx(refs.dq_r + 90.0 * 0.05) and refs.ddq_s == pytest.approx(refs.ddq_r + 90 * (4 + refs.dq_r))


def test_theorem3_sympy_and_q3_condition():
    d = thm.derive()
    assert d["V_residual"] == 0 and d["Vdot_residual"] == 0 and d["Q3_det_residual"] == 0
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(3000):
        kbar = 10 ** rng.uniform(-2, 1)
        k1, k2 = kbar * 10 ** rng.uniform(-1, 2), kbar * 10 ** rng.uniform(-1, 3)
        lam = np.linalg.eigvalsh(thm.q3_matrix(k1, k2, kbar))[0]
        if abs(lam) < 1e-9 * np.abs(thm.q3_matrix(k1, k2, kbar)).max():
            continue
        assert thm.q3_condition(k1, k2, kbar)[0] == (lam > 0)
        checked += 1
    assert checked > 2900
    for k1, k2, kbar in ((1.0, 30.0, 2.0), (0.5, 40.0, 3.0)):  # smallest scale: just above holds, below fails
        s = thm.smallest_scale(k1, k2, kbar)
        assert thm.q3_condition(s * k1 * 1.001, s * k2 * 1.001, kbar)[0]
        assert not thm.q3_condition(s * k1 * 0.999, s * k2 * 0.999, kbar)[0]
    assert thm.smallest_scale(0.15, 0.15, 4.47) is None
    for case in thm.q3_counterexamples():  # (54) holds, Q3 is not positive definite
        assert case["k2"] > case["eq54_k2_min"] and case["k1"] > case["kbar_x"]
        assert case["lambda_min_Q3"] < 0


def test_theorem3_vdot_forms():
    """Scalar: V̇ = −ζᵀQ1ζ/|Ω|^{1/2} < 0; vector (eq. (53) with ‖Ω‖^{1/2}): positive somewhere."""
    k1, k2 = 0.5, 0.5
    q1 = k1 / 2 * np.array([[2 * k2 + k1**2, -k1], [-k1, 1.0]])
    for omega, xi in ((0.3, 0.7), (2.0, -1.0), (1e-4, 5.0)):
        zeta = np.array([math.sqrt(omega), xi])
        assert thm.vector_vdot(k1, k2, [omega], [xi]) == pytest.approx(-(zeta @ q1 @ zeta) / math.sqrt(omega))
    found = thm.vector_counterexample(k1, k2, count=5000)
    omega, xi = np.array(found["Omega"]), np.array(found["xi"])

    def V(o, x):
        z = math.sqrt(np.linalg.norm(o)) * np.sign(o)
        return 2 * k2 * np.linalg.norm(o) + x @ x / 2 + np.sum((k1 * z - x) ** 2) / 2

    h = 1e-9
    do, dx = -k1 * math.sqrt(np.linalg.norm(omega)) * np.sign(omega) + xi, -k2 * np.sign(omega)
    fd = (V(omega + h * do, xi + h * dx) - V(omega - h * do, xi - h * dx)) / (2 * h)
    assert found["vdot"] > 0 and fd == pytest.approx(found["vdot"], rel=1e-5)
    assert thm.bounded_perturbation_vdot(k1, k2, 0.1, 1e-6) > 0  # bounded Y_xΘ_x: V̇ > 0 near Ω = 0


@pytest.mark.parametrize("name, controller", [("pantilt", "adm_sliding"), ("exo4", "adm_adaptive"),
                                              ("exo4", "adm_sliding")])
def test_sampled_states_never_exceed_kbar(name, controller, configs):
    """10⁴ seeded states of the ball: ‖M q̈_s + C q̇_s (+ G)‖ ≤ the reported k̄; q̇_s, q̈_s in bounds."""
    from symosc.gains.config import default_gains

    robot = _robot(name, configs)
    g = default_gains(robot, controller, robot.control_dt)
    consts, conds, ball = admittance_conditions(robot, controller, g, robot.control_dt,
                                                sample_states(robot, 2000), {"samples": 10_000})
    kbar = next(c for c in conds if c.id.startswith("theorem")).details["kbar"]
    refs = adm.ReferenceBounds(**{k: ball[k] for k in adm.ReferenceBounds.__dataclass_fields__})
    states = adm.sample_ball(robot, refs, robot.admittance.joint_map, g.lam, 10_000, seed=11)
    assert np.linalg.norm(states["dq_s"], axis=1).max() <= refs.dq_s
    assert np.linalg.norm(states["ddq_s"], axis=1).max() <= refs.ddq_s
    values = adm.sampled_uncertainty(robot, states, controller == "adm_sliding")
    assert values.max() <= kbar and values.max() > 0.3 * kbar
    assert next(c for c in conds if c.id == "kbar_sampled").holds


def test_cli_exit_codes_and_report(tmp_path, configs, capsys):
    report = tmp_path / "r.html"
    assert main(["verify", "pantilt", "--controller", "adm_sliding", "--config", str(configs["pantilt"]),
                 "--report", str(report)]) == 1  # Table 1: K_m = 0.15 < k̄
    text = report.read_text()
    assert "theorem2_34" in text and "Where the proofs are exact" in text
    smallest = run_verify("pantilt", "adm_sliding", config=configs["pantilt"]).condition(
        "theorem2_34").details["smallest_km"]
    good = tmp_path / "good.toml"  # K_m 10 % above the smallest that satisfies (34)
    good.write_text(PANTILT + f"[gains]\nKm = {1.1 * smallest}\n[verify]\nsamples = 2000\n")
    result = run_verify("pantilt", "adm_sliding", config=good)
    assert result.condition("theorem2_34").holds
    assert main(["verify", "pantilt", "--controller", "adm_sliding", "--config", str(good)]) == (
        0 if result.all_hold else 1)
    assert result.condition("theorem2_34").details["smallest_km"] == pytest.approx(smallest)
    for line in ("[verify]\ne_max = -1.0\n", "[verify]\nwrench_max = 'x'\n", "[gains]\nk1 = 2.0\n"):
        bad = tmp_path / "bad.toml"
        bad.write_text(PANTILT + line)
        capsys.readouterr()
        assert main(["verify", "pantilt", "--controller", "adm_sliding", "--config", str(bad)]) == 2
        err = capsys.readouterr().err.strip()
        assert "bad.toml" in err and len(err.splitlines()) == 1
