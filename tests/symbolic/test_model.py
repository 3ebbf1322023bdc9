"""Symbolic model (CasADi) and compiled library against Pinocchio's numeric algorithms."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from conftest import BUILTIN, DATA, frame_tasks, pinocchio_quantities, random_state
from symosc.robot import load_robot
from symosc.symbolic import symbolic_model

STATES = 200


def relative(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(b))))


def symbolic_function(robot):
    sym = symbolic_model(robot)
    outputs = [sym.M, sym.h, sym.g]
    for frame in frame_tasks(robot):
        outputs += [sym.frame_jacobian(frame), sym.frame_dJdq(frame), *sym.frame_placement(frame)]
    return ca.Function("model", [sym.q, sym.dq], outputs, {"cse": True})


ROBOTS = [(name, {}) for name in BUILTIN] + [
    (str(DATA / "branchy.urdf"), {"frame": "left_tool"}),
    (str(DATA / "arm.xml"), {"frame": "tip"}),
    (str(DATA / "branchy.urdf"), {"frame": "right_hand", "floating_base": True}),
    ("g1_full", {}),
]


def load(name, options):
    if name == "g1_full":  # the whole G1 humanoid on a free-flyer: nq = 36, nv = 35
        from symosc._paths import example_robot_data_dir

        path = example_robot_data_dir() / "g1_description/urdf/g1_29dof_rev_1_0.urdf"
        return load_robot(path, frame="left_rubber_hand", floating_base=True)
    return load_robot(name, **options)


@pytest.mark.parametrize("name,options", ROBOTS, ids=[n.split("/")[-1] + ("-ff" if o.get("floating_base") else "") for n, o in ROBOTS])
def test_symbolic_model_matches_pinocchio(name, options):
    robot = load(name, options)
    function = symbolic_function(robot)
    frames = frame_tasks(robot)
    rng = np.random.default_rng(7)
    worst = {}
    for _ in range(STATES):
        q, v = random_state(robot.model, rng)
        out = [np.array(x) for x in function(q, v)]
        ref = pinocchio_quantities(robot.model, q, v, frames)
        pairs = {"M": (out[0], ref["M"]), "h": (out[1].ravel(), ref["h"]), "g": (out[2].ravel(), ref["g"])}
        for k, _ in enumerate(frames):
            J, dJdq, R, p = out[3 + 4 * k: 7 + 4 * k]
            pairs[f"J{k}"] = (J, ref["J"][k])
            pairs[f"dJdq{k}"] = (dJdq.ravel(), ref["dJdq"][k])
            pairs[f"R{k}"] = (R, ref["placement"][k].rotation)
            pairs[f"p{k}"] = (p.ravel(), ref["placement"][k].translation)
        for key, (a, b) in pairs.items():
            worst[key] = max(worst.get(key, 0.0), relative(a, b))
    assert max(worst.values()) < 1e-10, worst


@pytest.mark.parametrize("name", ["panda", "ur5", "pa10", "exo4", "g1_upper", str(DATA / "arm.xml")])
def test_coriolis_matrix_skew_and_consistent(name):
    """Ṁ − 2C is skew-symmetric (Ṁ by symbolic derivative) and C q̇ = h − g."""
    robot = load_robot(name)
    sym = symbolic_model(robot)
    C = sym.coriolis_matrix()
    Mdot = ca.reshape(ca.jtimes(ca.vec(sym.M), sym.q, sym.dq), robot.nv, robot.nv)
    f = ca.Function("c", [sym.q, sym.dq], [Mdot - 2 * C, ca.mtimes(C, sym.dq) - (sym.h - sym.g), Mdot])
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, v = random_state(robot.model, rng)
        S, residual, Md = (np.array(x) for x in f(q, v))
        scale = max(1.0, np.abs(Md).max())
        assert np.abs(S + S.T).max() / scale < 1e-9
        assert np.abs(residual).max() / scale < 1e-9


def test_mdot_by_finite_difference_panda():
    """The symbolic Ṁ used above agrees with a central finite difference of M."""
    robot = load_robot("panda")
    sym = symbolic_model(robot)
    Mdot = ca.reshape(ca.jtimes(ca.vec(sym.M), sym.q, sym.dq), robot.nv, robot.nv)
    f = ca.Function("m", [sym.q, sym.dq], [sym.M, Mdot])
    rng = np.random.default_rng(5)
    q, v = random_state(robot.model, rng)
    eps = 1e-6
    fd = (np.array(f(q + eps * v, v)[0]) - np.array(f(q - eps * v, v)[0])) / (2 * eps)
    assert np.abs(fd - np.array(f(q, v)[1])).max() < 1e-7


def test_coriolis_matrix_refuses_non_euclidean_configurations():
    robot = load_robot(DATA / "branchy.urdf")  # continuous joint: q holds (cos, sin)
    with pytest.raises(ValueError, match="nq == nv"):
        symbolic_model(robot).coriolis_matrix()


SOME_ROBOTS = ROBOTS[:3] + ROBOTS[-3:]  # arm1, exo4 (armature), g1_upper, the MJCF arm, a floating base, G1


@pytest.mark.parametrize("name,options", SOME_ROBOTS,
                         ids=[n.split("/")[-1] + ("-ff" if o.get("floating_base") else "") for n, o in SOME_ROBOTS])
def test_inverse_dynamics_is_M_ddq_plus_h(name, options):
    """RNEA(q, q̇, q̈) (``inverse_dynamics``) = M q̈ + h of Pinocchio (crba, rnea; armature on
    diag M) to 1e-10 relative on 50 seeded states with random q̈."""
    robot = load(name, options)
    sym = symbolic_model(robot)
    function = ca.Function("rnea", [sym.q, sym.dq, sym.ddq], [sym.inverse_dynamics], {"cse": True})
    rng = np.random.default_rng(9)
    worst = 0.0
    for _ in range(50):
        q, v = random_state(robot.model, rng)
        a = rng.standard_normal(robot.nv)
        ref = pinocchio_quantities(robot.model, q, v, frame_tasks(robot))
        worst = max(worst, relative(np.array(function(q, v, a)).ravel(), ref["M"] @ a + ref["h"]))
    assert worst < 1e-10


@pytest.mark.parametrize("name,options", SOME_ROBOTS,
                         ids=[n.split("/")[-1] + ("-ff" if o.get("floating_base") else "") for n, o in SOME_ROBOTS])
def test_frame_velocity_is_J_dq(name, options):
    """``frame_velocity`` (from the body velocities) = J q̇ of Pinocchio's LOCAL_WORLD_ALIGNED frame
    Jacobian to 1e-12 relative on 50 seeded states, for every task frame."""
    robot = load(name, options)
    sym = symbolic_model(robot)
    frames = frame_tasks(robot)
    function = ca.Function("velocity", [sym.q, sym.dq], [sym.frame_velocity(frame) for frame in frames])
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(50):
        q, v = random_state(robot.model, rng)
        ref = pinocchio_quantities(robot.model, q, v, frames)
        out = function(q, v)
        out = out if isinstance(out, (list, tuple)) else [out]
        for k, _ in enumerate(frames):
            worst = max(worst, relative(np.array(out[k]).ravel(), ref["J"][k] @ v))
    assert worst < 1e-12


@pytest.mark.parametrize("name,options", SOME_ROBOTS,
                         ids=[n.split("/")[-1] + ("-ff" if o.get("floating_base") else "") for n, o in SOME_ROBOTS])
def test_velocity_products_are_pinocchio_coriolis_times_dq(name, options):
    """``SymbolicModel.c`` (the gravity-free Newton–Euler pass) = C(q, q̇) q̇ with C from
    Pinocchio's ``computeCoriolisMatrix`` (an independent algorithm), and h = c + g, to
    1e-10 relative on 50 seeded states."""
    import pinocchio as pin

    robot = load(name, options)
    sym = symbolic_model(robot)
    function = ca.Function("c", [sym.q, sym.dq], [sym.c, sym.h - sym.g], {"cse": True})
    data = robot.model.createData()
    rng = np.random.default_rng(13)
    worst = 0.0
    for _ in range(50):
        q, v = random_state(robot.model, rng)
        c, h_minus_g = (np.array(x).ravel() for x in function(q, v))
        expected = pin.computeCoriolisMatrix(robot.model, data, q, v) @ v
        worst = max(worst, relative(c, expected), relative(h_minus_g, expected))
    assert worst < 1e-10
