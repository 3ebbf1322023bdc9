"""Admittance stage: the exact discretisation of 1/(M s² + B s + K) (the admittance paper,
eqs. 1-3), its impulse-response bounds, the force-to-joint maps (11), (13), (15) and the
generated ``admittance`` function (eq. 7 as a per-step increment).

Oracles: the closed-form continuous step response at the samples (a zero-order hold is
exact for piecewise-constant F, so the response to a staircase is a sum of shifted step
responses), quadrature of the impulse response propagated with the matrix exponential on
a fine grid, scipy.signal.cont2discrete's ZOH, and the paper's orientation models
(9), (10), (12), (14).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import casadi as ca
import numpy as np
import pytest
import scipy.signal
from scipy.linalg import expm

import symosc
from symosc.admittance import PAPER_JOINT_MAPS, admittance_draft, discretise, impulse_bounds
from symosc.codegen.render import render, write_folder
from symosc.controllers.spec import ControllerSpec, make_functions
from symosc.errors import InputError
from symosc.robot import WRENCH_AXES, AdmittanceSpec, load_robot
from symosc.symbolic.regressor import regressor_draft

PAPER = (1.0, 140.0, 4000.0)  # M_a (kg·m²), B_a (N·m·s/rad), K_a (N·m/rad): over-damped, ζ = 1.107
UNDERDAMPED = (1.0, 20.0, 4000.0)  # ζ = 0.158
CRITICAL = (1.0, 2.0 * math.sqrt(4000.0), 4000.0)  # ζ = 1
DT = 1e-3


def step_response(mass, damping, stiffness, t):
    """x(t) and ẋ(t) of M ẍ + B ẋ + K x = 1 from rest (textbook forms per damping case)."""
    M, B, K = mass, damping, stiffness
    sigma, wn = B / (2 * M), math.sqrt(K / M)
    e = np.exp(-sigma * t)
    if math.isclose(sigma, wn, rel_tol=1e-12):
        return (1 - e * (1 + sigma * t)) / K, t * e / M
    if sigma > wn:
        nu = math.sqrt(sigma ** 2 - wn ** 2)
        return (1 - e * (np.cosh(nu * t) + sigma / nu * np.sinh(nu * t))) / K, e * np.sinh(nu * t) / (M * nu)
    wd = math.sqrt(wn ** 2 - sigma ** 2)
    return (1 - e * (np.cos(wd * t) + sigma / wd * np.sin(wd * t))) / K, e * np.sin(wd * t) / (M * wd)


@pytest.mark.parametrize("params", [PAPER, UNDERDAMPED, CRITICAL], ids=["paper", "underdamped", "critical"])
def test_step_response_is_exact_at_the_samples(params):
    filt = discretise(params, DT)
    steps = 1500
    t = DT * np.arange(1, steps + 1)
    x_c, dx_c = step_response(*params, t)
    state, xs = np.zeros(2), []
    for _ in range(steps):
        state = filt.step(state, [1.0])
        xs.append(state.copy())
    xs = np.array(xs)
    assert np.abs(xs[:, 0] - x_c).max() <= 1e-12 * np.abs(x_c).max()
    assert np.abs(xs[:, 1] - dx_c).max() <= 1e-12 * np.abs(dx_c).max()


@pytest.mark.parametrize("params", [PAPER, UNDERDAMPED, CRITICAL], ids=["paper", "underdamped", "critical"])
def test_staircase_response_is_exact_at_the_samples(params):
    """A random piecewise-constant F: the response is Σ_k (F_k − F_{k−1}) s(t − t_k)."""
    rng = np.random.default_rng(7)
    steps = 400
    F = rng.uniform(-5.0, 5.0, steps)
    filt = discretise(params, DT)
    state, xs = np.zeros(2), []
    for f in F:
        state = filt.step(state, [f])
        xs.append(state.copy())
    xs = np.array(xs)
    jumps = np.diff(F, prepend=0.0)
    t = DT * np.arange(1, steps + 1)
    exact = np.zeros((steps, 2))
    for k, jump in enumerate(jumps):
        x_c, dx_c = step_response(*params, t[k:] - DT * k)
        exact[k:, 0] += jump * x_c
        exact[k:, 1] += jump * dx_c
    for column in range(2):
        assert np.abs(xs[:, column] - exact[:, column]).max() <= 1e-12 * np.abs(exact[:, column]).max()


def fine_impulse_norms(mass, damping, stiffness, points=2 ** 18):
    """∫|h|, ∫|ḣ| and 1/M + ∫|ḧ| (t > 0) by the trapezoid rule, the impulse response
    s(t) = e^{At} b propagated by matrix exponentials (doubling) on a fine grid over the
    fast pole's time scale and another over the slow pole's."""
    A = np.array([[0.0, 1.0], [-stiffness / mass, -damping / mass]])
    rates = -np.linalg.eigvals(A).real
    end = 32.0 / rates.min()  # e^{-32} ≈ 1e-14 of the peak left
    bounds = sorted({0.0, min(end, 40.0 / rates.max()), end})
    norms = np.zeros(3)
    start = np.array([0.0, 1.0 / mass])
    for t0, t1 in zip(bounds[:-1], bounds[1:]):
        delta = (t1 - t0) / (points - 1)
        states = start[None, :]
        while len(states) < points:
            states = np.vstack([states, states @ expm(A * delta * len(states)).T])
        states = states[:points]
        h, dh = states[:, 0], states[:, 1]
        ddh = -(damping * dh + stiffness * h) / mass
        norms += [np.trapezoid(np.abs(y), dx=delta) for y in (h, dh, ddh)]
        start = expm(A * (t1 - t0)) @ start
    return norms[0], norms[1], 1.0 / mass + norms[2]


@pytest.mark.parametrize("params", [
    PAPER, UNDERDAMPED, CRITICAL, (2.0, 5.0, 300.0), (0.5, 400.0, 100.0),
    (1.0, 2.0 * math.sqrt(4000.0) * (1 + 1e-7), 4000.0), (1.0, 2.0 * math.sqrt(4000.0) * (1 - 1e-7), 4000.0),
], ids=["paper", "underdamped", "critical", "light", "heavy", "critical+", "critical-"])
def test_impulse_bounds_are_the_l1_norms(params):
    G_x, G_dx, G_ddx = impulse_bounds(*params)
    x1, dx1, ddx1 = fine_impulse_norms(*params)
    assert G_x == pytest.approx(x1, rel=1e-7)  # trapezoid error here: ≤ 3.4e-8
    assert G_dx == pytest.approx(dx1, rel=1e-7)
    M, B, K = params
    assert G_ddx == pytest.approx((1 + B * G_dx + K * G_x) / M, rel=1e-15)
    assert G_ddx >= ddx1 * (1 - 1e-7)  # the triangle-inequality bound holds over the true norm


def test_impulse_bounds_are_attained():
    """The worst wrench F(t) = sign h(T − t) drives x_r(T) to G_x sup|F| (the bound is tight)."""
    params = UNDERDAMPED
    G_x = impulse_bounds(*params)[0]
    dt, steps = 2e-5, 75000  # T = 1.5 s: e^{-σT} = 3e-7
    filt = discretise(params, dt)
    t_mid = dt * (steps - np.arange(steps) - 0.5)  # T − t at the middle of each hold
    F = np.sign(step_response(*params, t_mid)[1])  # sign of the impulse response ẋ_step = h
    state = np.zeros(2)
    for f in F:
        state = filt.step(state, [f])
    assert state[0] == pytest.approx(G_x, rel=1e-4)
    assert state[0] > 2.0 / params[2]  # under-damped: well above the static 1/K


#: The paper's orientation models O = C q + d: (9), (10), (12), (14) (rows α, β, γ).
PAPER_ORIENTATION = {
    "pantilt": [[0, 0], [0, -1], [1, 0]],
    "exo4": [[0, 0, -1, 0], [0, -1, 0, -1], [1, 0, 0, 0]],
    "orient5": [[0, 0, -1, 0, 0], [0, -1, 0, -1, 0], [1, 0, 0, 0, 1]],
    "orient6": [[0, 0, -1, 0, 0, -1], [0, -1, 0, -1, 0, 0], [1, 0, 0, 0, 1, 0]],
}
#: Which orientation each sensor axis drives in the paper's maps (τ_x, f_x → α; τ_y, f_y → β; τ_z, f_z → γ).
DRIVES = {"tau_x": 0, "f_x": 0, "tau_y": 1, "f_y": 1, "tau_z": 2, "f_z": 2}


@pytest.mark.parametrize("name", sorted(PAPER_JOINT_MAPS))
def test_paper_joint_maps_drive_their_orientation(name):
    """C S = E: each axis's admittance output moves exactly its own angle, by +x_r."""
    axes, S = PAPER_JOINT_MAPS[name]
    S = np.array(S)
    C = np.array(PAPER_ORIENTATION[name], dtype=float)
    assert S.shape == (C.shape[1], len(axes)) and set(axes) <= set(WRENCH_AXES)
    expected = np.zeros((3, len(axes)))
    for j, axis in enumerate(axes):
        expected[DRIVES[axis], j] = 1.0
    np.testing.assert_array_equal(C @ S, expected)
    assert np.all(np.count_nonzero(S, axis=0) == 1) and np.all(np.count_nonzero(S, axis=1) == 1)


def admittance_robot(name: str, params, orientation: bool):
    robot = load_robot(name)
    axes, S = PAPER_JOINT_MAPS[name]
    m = len(axes)
    masses, dampings, stiffnesses = (tuple(np.resize(np.atleast_1d(p), m).tolist()) for p in params)
    C = PAPER_ORIENTATION[name] if orientation else None
    spec = AdmittanceSpec(mass=masses, damping=dampings, stiffness=stiffnesses, axes=axes,
                          handle=robot.tasks[0].frame, joint_map=S,
                          orientation_matrix=None if C is None else tuple(tuple(float(v) for v in r) for r in C),
                          orientation_offset=(math.pi / 2, 0.0, 0.0) if orientation else None)
    return dataclasses.replace(robot, admittance=spec)


CASES = {  # robot → (M_a, B_a, K_a) per axis (cycled), orientation model given
    "pantilt": ((1.0, 2.0), (140.0, 20.0), (4000.0, 4000.0), True),
    "exo4": ((1.0, 0.5, 2.0), (140.0, 2.0 * math.sqrt(2000.0), 30.0), (4000.0, 4000.0, 500.0), False),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def generated(request, tmp_path_factory):
    name = request.param
    *params, orientation = CASES[name]
    robot = admittance_robot(name, params, orientation)
    prefix = f"{name}_admittance_test"
    spec = ControllerSpec(robot=robot, controller="admittance_test", prefix=prefix,
                          functions=make_functions(robot, lambda sym: [admittance_draft(prefix, robot, DT)]),
                          config={"law": "admittance_test"})
    folder = write_folder(render(spec), tmp_path_factory.mktemp("generated") / name / "admittance_test")
    return robot, symosc.load(folder)


@functools.cache
def zoh(M: float, B: float, K: float, dt: float):
    """(A_d, b_d) of one axis by scipy.signal.cont2discrete (ZOH)."""
    Ad, Bd, *_ = scipy.signal.cont2discrete(
        (np.array([[0, 1], [-K / M, -B / M]]), np.array([[0], [1 / M]]), np.eye(2), np.zeros((2, 1))), dt)
    return Ad, Bd[:, 0]


def numpy_admittance(spec: AdmittanceSpec, wrench, state, q_ref, dt):
    """The admittance function in numpy, discretised by scipy.signal.cont2discrete (ZOH)."""
    m = len(spec.axes)
    F = np.array([wrench[WRENCH_AXES.index(axis)] for axis in spec.axes])
    x, dx = np.empty(m), np.empty(m)
    for a in range(m):
        Ad, Bd = zoh(spec.mass[a], spec.damping[a], spec.stiffness[a], dt)
        x[a], dx[a] = Ad @ [state[a], state[m + a]] + Bd * F[a]
    ddx = (F - np.array(spec.damping) * dx - np.array(spec.stiffness) * x) / np.array(spec.mass)
    S = np.array(spec.joint_map)
    out = {"x_r": x, "dx_r": dx, "ddx_r": ddx, "state_next": np.concatenate([x, dx]),
           "q_r": q_ref + S @ x, "dq_r": S @ x / dt, "ddq_r": S @ dx / dt}
    if spec.orientation_matrix is not None:
        C, d = np.array(spec.orientation_matrix), np.array(spec.orientation_offset)
        out.update(O_r=C @ out["q_r"] + d, dO_r=C @ out["dq_r"], ddO_r=C @ out["ddq_r"])
    return out


def test_generated_admittance_matches_numpy(generated):
    robot, controller = generated
    spec = robot.admittance
    m = len(spec.axes)
    rng = np.random.default_rng(3)
    phases, rates = rng.uniform(0, 2 * np.pi, 6), rng.uniform(0.5, 4.0, 6)
    state, q_ref = np.zeros(2 * m), robot.q_rest.copy()
    names = set(numpy_admittance(spec, np.zeros(6), state, q_ref, DT))
    assert {p["name"] for p in controller.admittance.outputs} == names | {"status"}
    for k in range(300):
        wrench = 3.0 * np.sin(rates * k * DT * 2 * np.pi + phases) + 0.3 * rng.standard_normal(6)
        out = controller.admittance(wrench=wrench, state=state, q_ref=q_ref)
        expected = numpy_admittance(spec, wrench, state, q_ref, DT)
        assert out["status"] == 0
        for name, value in expected.items():
            np.testing.assert_allclose(out[name], value, rtol=0, atol=1e-12 * max(1.0, np.abs(value).max()),
                                       err_msg=f"step {k}: {name}")
        state, q_ref = out["state_next"], out["q_r"]
    assert np.abs(q_ref - robot.q_rest).max() > 1e-4  # the reference did move


def test_generated_admittance_defaults_and_guard(generated):
    robot, controller = generated
    m = len(robot.admittance.axes)
    at_rest = controller.admittance()  # wrench 0, state 0, q_ref = q_rest
    np.testing.assert_array_equal(at_rest["q_r"], robot.q_rest)
    np.testing.assert_array_equal(at_rest["state_next"], np.zeros(2 * m))
    wrench = np.zeros(6)
    wrench[3] = np.nan
    assert int(controller.admittance(wrench=wrench)["status"][0]) & 2


def test_increment_reading_of_eq_7():
    """Constant 1 N·m on pantilt's τ_z at K_a = 4000 N·m/rad, 1 kHz: q1 ramps at 0.25 rad/s."""
    robot = admittance_robot("pantilt", PAPER, orientation=False)
    draft = admittance_draft("pantilt_test", robot, DT)
    f = ca.Function("f", [x for _, x, _ in draft.inputs], [y for _, y, _ in draft.outputs],
                    [n for n, _, _ in draft.inputs], [n for n, _, _ in draft.outputs])
    state, q_ref = np.zeros(4), robot.q_rest.copy()
    for _ in range(2000):  # 2 s: the filter settles (slow pole 40 1/s)
        out = f(wrench=[0, 0, 0, 0, 0, 1.0], state=state, q_ref=q_ref)
        state, q_ref = np.array(out["state_next"]).ravel(), np.array(out["q_r"]).ravel()
    assert float(out["dq_r"][0]) == pytest.approx(0.25, rel=1e-9)
    assert float(out["dq_r"][1]) == 0.0


def test_bad_input_is_one_line():
    robot = load_robot("pantilt")
    with pytest.raises(InputError, match=r"\[admittance\]") as error:
        admittance_draft("p", dataclasses.replace(robot, admittance=None), DT)
    assert "\n" not in str(error.value)
    with pytest.raises(InputError, match="damping"):
        discretise((1.0, -1.0, 4000.0), DT)
    with pytest.raises(InputError, match="dt"):
        discretise(PAPER, 0.0)
    with pytest.raises(InputError, match="mass"):
        impulse_bounds(0.0, 1.0, 1.0)


def test_robot_with_mirrored_arms():
    """On g1_upper (2-lane code for mirrored arms) the admittance function, which has no q
    input, is built without lanes; the regressor beside it keeps its lock-step build."""
    robot = load_robot("g1_upper")
    S = np.zeros((robot.nv, 1))
    S[0, 0] = 1.0
    spec = AdmittanceSpec(mass=(1.0,), damping=(140.0,), stiffness=(4000.0,), axes=("tau_z",),
                          handle=robot.tasks[0].frame, joint_map=tuple(map(tuple, S)))
    robot = dataclasses.replace(robot, admittance=spec)
    admittance, regressor = make_functions(
        robot, lambda sym: [admittance_draft("g1", robot, DT), regressor_draft("g1", sym)])
    assert admittance.lanes is None and regressor.lanes is not None
    q = np.random.default_rng(5).uniform(-1.0, 1.0, robot.nq)
    plain = np.array(regressor.function(q, np.zeros(robot.nv))[0])
    lock_step = np.array(regressor.lanes.function(q, np.zeros(robot.nv), regressor.lanes.values)[0])
    np.testing.assert_allclose(lock_step, plain, rtol=0, atol=1e-12 * np.abs(plain).max())
    wrench, state = np.arange(6.0), np.array([1e-4, -2e-3])
    out = admittance.function(wrench=wrench, state=state, q_ref=robot.q_rest)
    expected = numpy_admittance(spec, wrench, state, robot.q_rest, DT)
    for name, value in expected.items():
        np.testing.assert_allclose(np.array(out[name]).ravel(), value, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(value).max()))
