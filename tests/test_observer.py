"""Momentum observer (``symosc.observer``): the exact Cᵀq̇, the generated ``observer``
function and its closed-loop convergence.

Oracles: Pinocchio's Coriolis matrix (``pin.computeCoriolisMatrix``, Christoffel
symbols, the same C as the symbolic model's), ``pin.crba`` and
``pin.computeGeneralizedGravity`` in a numpy implementation of the discrete observer
(module docstring of :mod:`symosc.observer`); the first-order filter the observer's error
dynamics should follow, measured in a MuJoCo closed loop of the same Panda with a known
external joint torque on ``qfrc_applied``.
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.codegen.render import render, write_folder
from symosc.controllers.spec import ControllerSpec, make_functions
from symosc.errors import InputError
from symosc.observer import DEFAULT_GAIN, coriolis_transpose_dq, observer_draft
from symosc.robot import load_robot
from symosc.sim.plant import PlantOptions, build_plant, joint_mapping
from symosc.symbolic import symbolic_model
from tests.conftest import DATA, random_state

ROBOTS = ["panda", "g1_upper", str(DATA / "talos_upper")]  # Talos upper body: tests/data
DT = 1e-3  # control period (s)


def reference_tick(model: pin.Model, q, dq, tau_prev, s_prev, K_O, dt):
    """One observer tick in numpy on Pinocchio: r_k = K_O(M q̇ − s_{k−1} − Δt τ_{k−1}),
    s_k = s_{k−1} + Δt τ_{k−1} + Δt(Cᵀq̇ − g + r_k)."""
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    C = pin.computeCoriolisMatrix(model, data, q, dq)
    g = pin.computeGeneralizedGravity(model, data, q)
    z = s_prev + dt * tau_prev
    r = K_O * (M @ dq - z)
    return r, z + dt * (C.T @ dq - g + r)


def relative_error(a, b) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def generate_observer(robot, root):
    """``robot`` with only an observer function, generated under ``root``, compiled, loaded."""
    prefix = f"{robot.name}_observer_test"
    spec = ControllerSpec(robot=robot, controller="observer_test", prefix=prefix,
                          functions=make_functions(robot, lambda sym: [observer_draft(prefix, sym)]),
                          config={"law": "observer_test"})
    return spec, symosc.load(write_folder(render(spec), root / robot.name / "observer_test"))


@pytest.fixture(scope="module", params=ROBOTS)
def generated(request, tmp_path_factory):
    robot = load_robot(request.param)
    return robot, *generate_observer(robot, tmp_path_factory.mktemp("generated"))


@pytest.mark.parametrize("name", ROBOTS)
def test_coriolis_transpose_dq_is_pinocchios(name):
    """∂T/∂q = Cᵀq̇ of Pinocchio's Christoffel C and of the symbolic model's C."""
    robot = load_robot(name)
    sym = symbolic_model(robot)
    f = ca.Function("f", [sym.q, sym.dq], [coriolis_transpose_dq(sym), ca.mtimes(sym.coriolis_matrix().T, sym.dq)])
    rng = np.random.default_rng(3)
    data = robot.model.createData()
    for _ in range(10):
        q, dq = random_state(robot.model, rng)
        ours, christoffel = (np.asarray(x).ravel() for x in f(q, dq))
        pinocchio = pin.computeCoriolisMatrix(robot.model, data, q, dq).T @ dq
        assert relative_error(ours, pinocchio) <= 1e-12
        assert relative_error(christoffel, pinocchio) <= 1e-12
        # Cᵀq̇ ≠ Cq̇ in general: the transpose matters
        assert relative_error(pin.computeCoriolisMatrix(robot.model, data, q, dq) @ dq, pinocchio) > 1e-3


def test_generated_observer_matches_numpy(generated):
    """40 chained ticks at random states and torques: compiled C and CasADi = numpy to 1e-9."""
    robot, spec, controller = generated
    function = spec.functions[0]
    assert function.role == "observer" and function.name == f"{robot.name}_observer_test_observer"
    assert [p.name for p in function.inputs] == ["q", "dq", "tau", "integral", "K_O", "dt"]
    assert [p.name for p in function.outputs] == ["tau_ext", "integral_next", "status"]
    assert (function.lanes is not None) == (robot.name in ("g1_upper", "talos_upper"))  # two arms: 2-lane C
    rng = np.random.default_rng(17)
    nv = robot.nv
    K_O = rng.uniform(10.0, 75.0, nv)
    s_c = s_ref = np.zeros(nv)
    worst = 0.0
    for _ in range(40):
        q, dq = random_state(robot.model, rng)
        tau = rng.uniform(-20.0, 20.0, nv)
        out = controller.observer(q=q, dq=dq, tau=tau, integral=s_c, K_O=K_O, dt=[DT])
        casadi = function.function(q=q, dq=dq, tau=tau, integral=s_ref, K_O=K_O, dt=DT)
        r_ref, s_next = reference_tick(robot.model, q, dq, tau, s_ref, K_O, DT)
        assert out["status"] == 0
        for value in (out["tau_ext"], np.asarray(casadi["tau_ext"]).ravel()):
            worst = max(worst, relative_error(value, r_ref))
        for value in (out["integral_next"], np.asarray(casadi["integral_next"]).ravel()):
            worst = max(worst, relative_error(value, s_next))
        s_c, s_ref = out["integral_next"], s_next
    assert worst <= 1e-9, worst


def test_defaults_and_bad_input(generated):
    """K_O defaults to Wu's 25 1/s, dt to the robot's period; r_0 = 0 from integral = p(0)."""
    robot, _, controller = generated
    ports = {p["name"]: p for p in controller.observer.inputs}
    assert ports["K_O"]["default"] == [DEFAULT_GAIN] * robot.nv
    assert ports["dt"]["default"] == [robot.control_dt]
    rng = np.random.default_rng(5)
    q, dq = random_state(robot.model, rng)
    M = pin.crba(robot.model, robot.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    out = controller.observer(q=q, dq=dq, integral=M @ dq)
    assert np.abs(out["tau_ext"]).max() <= 1e-12 * np.abs(M @ dq).max() * DEFAULT_GAIN
    nan = controller.observer(q=np.full(robot.nq, np.nan), dq=dq)
    assert int(nan["status"][0]) & 2 and not np.any(nan["tau_ext"])
    with pytest.raises(InputError, match="observer gain K_O"):
        observer_draft("x", symbolic_model(robot), gain=-1.0)


def test_needs_nq_equal_nv():
    """A continuous joint (cos, sin coordinates) has no ∂T/∂q over its angle: one-line InputError."""
    robot = load_robot(DATA / "branchy.urdf")
    assert robot.nq != robot.nv
    with pytest.raises(InputError, match=f"robot '{robot.name}'.*nq == nv"):
        observer_draft("branchy", symbolic_model(robot))


def closed_loop(controller, robot, tau_ext, amplitude, t_on=0.5, duration=2.0, K_O=DEFAULT_GAIN, dt=DT):
    """Panda in MuJoCo under PD + gravity (numpy, Pinocchio g) tracking
    q_start + ``amplitude`` sin(π t) (rad), with ``tau_ext`` on ``qfrc_applied`` from
    ``t_on``; the generated observer runs every tick.

    Returns:
        times (s) and the observer's estimates r (N·m), one row per tick.
    """
    model, data = robot.model, robot.model.createData()
    plant = build_plant(model, PlantOptions(timestep=dt))
    mj = mujoco.MjData(plant)
    joints = joint_mapping(model, plant)
    qadr = np.array([j.qposadr for j in joints])
    vadr = np.array([j.dofadr for j in joints])
    actuators = np.array([j.actuator_ids[0] for j in joints])
    q0 = robot.q_start.copy()
    mj.qpos[qadr] = q0
    mujoco.mj_forward(plant, mj)
    M0 = pin.crba(model, data, q0)
    w = 10.0  # closed-loop natural frequency of each joint (rad/s)
    kp, kd = np.diag(M0) * w ** 2, np.diag(M0) * 2 * w
    tau_prev, s = np.zeros(model.nv), np.zeros(model.nv)  # at rest: p(0) = 0
    K = np.full(model.nv, K_O)
    times, estimates = [], []
    while mj.time < duration - 1e-12:
        q, dq = mj.qpos[qadr].copy(), mj.qvel[vadr].copy()
        out = controller.observer(q=q, dq=dq, tau=tau_prev, integral=s, K_O=K, dt=[dt])
        s = out["integral_next"]
        times.append(mj.time)
        estimates.append(out["tau_ext"])
        q_d, dq_d = q0 + amplitude * np.sin(np.pi * mj.time), amplitude * np.pi * np.cos(np.pi * mj.time)
        tau = pin.computeGeneralizedGravity(model, data, q) + kp * (q_d - q) + kd * (dq_d - dq)
        mj.ctrl[actuators] = tau
        mj.qfrc_applied[vadr] = tau_ext if mj.time >= t_on - 1e-12 else 0.0
        mujoco.mj_step(plant, mj)
        tau_prev = tau
    return np.array(times), np.array(estimates)


@pytest.fixture(scope="module")
def panda_observer(tmp_path_factory):
    robot = load_robot("panda")
    return robot, generate_observer(robot, tmp_path_factory.mktemp("loop"))[1]


def filter_errors(t, r, tau_ext, dt, t_on=0.5):
    """Largest |r − expected| / max|τ_ext| per tick against the continuous filter
    τ_ext (1 − e^{−K_O (t − t_on)}) and against the discrete one τ_ext (1 − (1 − K_O Δt)^k),
    k ticks after t_on (r reacts one tick later); both 0 before t_on."""
    k = np.maximum(np.round((t - t_on) / dt), 0.0)
    on = (t >= t_on - 1e-12)[:, None]
    continuous = on * np.outer(1.0 - np.exp(-DEFAULT_GAIN * k * dt), tau_ext)
    discrete = on * np.outer(1.0 - (1.0 - DEFAULT_GAIN * dt) ** k, tau_ext)
    scale = np.abs(tau_ext).max()
    return np.abs(r - continuous).max(axis=1) / scale, np.abs(r - discrete).max(axis=1) / scale


TAU_EXT = np.array([4.0, -3.0, 2.5, 3.0, -1.5, 1.0, 0.5])  # N·m, on every Panda joint from t = 0.5 s


def test_closed_loop_converges_like_first_order_filter(panda_observer):
    """Holding q_start, a constant τ_ext from t = 0.5 s: r = τ_ext (1 − e^{−K_O (t − 0.5)}),
    0 before (exactly: the arm is at rest)."""
    robot, controller = panda_observer
    t, r = closed_loop(controller, robot, TAU_EXT, np.zeros(robot.nv))
    continuous, discrete = filter_errors(t, r, TAU_EXT, DT)
    at_02 = continuous[np.searchsorted(t, 0.7 - 1e-9)]
    print(f"\nholding: vs 1 − exp(−K_O t) max {continuous.max():.2e}, after 0.2 s {at_02:.2e}, "
          f"at the end {continuous[-1]:.2e}; vs 1 − (1 − K_O Δt)^k max {discrete.max():.2e}")
    assert discrete.max() <= 1e-3  # the arm deflects under τ_ext: the O(Δt) mismatch of the moving test
    # max_k |e^{−K_O k Δt} − (1 − K_O Δt)^k| = 4.6e-3 (near t = 1/K_O), plus the deflection's ≤ 1e-3
    assert continuous.max() <= 6e-3
    assert at_02 <= 1e-3
    assert continuous[-1] <= 1e-6


def test_closed_loop_moving_error_is_first_order_in_dt(panda_observer):
    """Every joint swinging ±0.3 rad at 0.5 Hz (|q̇| up to 0.94 rad/s) with the same τ_ext:
    the only error left is the O(Δt) mismatch between MuJoCo's semi-implicit Euler step and
    the observer's rectangle rule, so halving Δt halves it (a wrong Cᵀq̇ or g would leave
    a bias that does not shrink with Δt)."""
    robot, controller = panda_observer
    errors = {}
    for dt in (DT, DT / 2):
        t, r = closed_loop(controller, robot, TAU_EXT, np.full(robot.nv, 0.3), dt=dt)
        continuous, discrete = filter_errors(t, r, TAU_EXT, dt)
        errors[dt] = discrete.max()
        at_02 = continuous[np.searchsorted(t, 0.7 - 1e-9)]
        print(f"\nmoving, Δt {dt:.1e} s: vs 1 − (1 − K_O Δt)^k max {discrete.max():.2e}; vs 1 − exp(−K_O t) "
              f"max {continuous.max():.2e}, after 0.2 s {at_02:.2e}, at the end {continuous[-1]:.2e}")
    ratio = errors[DT] / errors[DT / 2]
    assert 1.8 <= ratio <= 2.2, ratio
    assert errors[DT] <= 5e-3
