"""Euler-angle tasks (``kind = "euler"``) in generated code: the opspace outputs O, Ja,
dJadq, Λ, μ, p, J̄, N against numpy on Pinocchio (admittance paper eq. 39; Basso eqs.
17-19, 24-25), the osc / ct_task torque realising the commanded Euler-angle accelerations
J_a M⁻¹(τ − h) + J̇_a q̇ = u exactly, and status bits 16 (gimbal lock) and 1 + 16."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import symosc
from conftest import random_state, textbook_opspace
from euler_oracle import divisor, numpy_euler
from symosc.robot import load_robot

#: exo4's ``ee`` as an Euler task: all three xyz angles (redundant by one), or zyz β, γ.
TASKS = {
    "xyz": '[[tasks]]\nname = "ee"\nframe = "ee"\nkind = "euler"\nkp = 400.0\nkd = 40.0\n',
    "zyz": '[[tasks]]\nname = "ee"\nframe = "ee"\nkind = "euler"\nconvention = "zyz"\ncomponents = [1, 2]\n'
           'kp = 400.0\nkd = 40.0\n',
}
MAX_CONDITION = 50.0


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Generated exo4 controllers with an Euler task, per (convention, controller)."""
    out = tmp_path_factory.mktemp("euler")
    cache = {}

    def get(convention: str, controller: str = "osc"):
        if (convention, controller) not in cache:
            config = out / f"{convention}.toml"
            config.write_text(TASKS[convention])
            robot = load_robot("exo4", config=config)
            folder = symosc.generate(robot, controller, out=out / f"{convention}_{controller}")
            cache[convention, controller] = robot, symosc.load(folder)
        return cache[convention, controller]

    return get


def relative(a, b) -> float:
    return float(np.max(np.abs(np.reshape(a, np.shape(b)) - b)) / max(1.0, np.max(np.abs(b))))


def regular_states(robot, rng, count: int):
    """Random states with cond(J_a rows) < 50 and |cos β| (|sin β|) > 0.1, with the numpy
    Euler quantities and Pinocchio's M, h."""
    task = robot.tasks[0]
    model, data = robot.model, robot.model.createData()
    found = 0
    while found < count:
        q, v = random_state(model, rng)
        O, Ja, dJadq, _ = numpy_euler(model, q, v, task.frame, task.convention)
        rows = list(task.rows)
        if abs(divisor(O, task.convention)) < 0.1 or np.linalg.cond(Ja[rows]) > MAX_CONDITION:
            continue
        found += 1
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.rnea(model, data, q, v, np.zeros(model.nv))
        g = pin.computeGeneralizedGravity(model, data, q)
        yield q, v, O, Ja, dJadq, M, h, g


@pytest.mark.parametrize("convention", sorted(TASKS))
def test_compiled_opspace_of_an_euler_task_matches_numpy(convention, folders):
    robot, controller = folders(convention)
    rows = list(robot.tasks[0].rows)
    worst = {}
    for q, v, O, Ja, dJadq, M, h, g in regular_states(robot, np.random.default_rng(21), 150):
        out = controller.opspace(q=q, dq=v)
        assert out["status"][0] == 0
        textbook = textbook_opspace(M, h, g, [Ja[rows]], [dJadq[rows]])
        for key, value in (("O1", O), ("Ja1", Ja), ("dJadq1", dJadq), ("J1", Ja[rows]), ("dJdq1", dJadq[rows]),
                           ("Lambda1", textbook["Lambda"][0]), ("mu1", textbook["mu"][0]),
                           ("p1", textbook["p"][0]), ("Jbar1", textbook["Jbar"][0]), ("N2", textbook["N"][1])):
            worst[key] = max(worst.get(key, 0.0), relative(out[key], value))
    assert max(worst.values()) < 1e-9, worst


def commanded_inputs(robot, O, rng):
    """Random references: O_d within 0.3 rad of O, shifted by a multiple of 2π (the error
    is wrapped), random feed-forward and gains."""
    m = robot.tasks[0].dim
    rows = list(robot.tasks[0].rows)
    return {"O1_d": O[rows] + 0.3 * rng.standard_normal(m) + 2 * np.pi * rng.integers(-1, 2, m),
            "v1_d": rng.standard_normal(m), "a1_d": rng.standard_normal(m),
            "kp1": rng.uniform(50, 500, m), "kd1": rng.uniform(5, 50, m)}


@pytest.mark.parametrize("convention,law", [("xyz", "osc"), ("zyz", "osc"), ("xyz", "ct_task")])
def test_torque_realises_the_commanded_euler_accelerations(convention, law, folders):
    """Closed form: with τ of the compiled law, the plant's q̈ = M⁻¹(τ − h) gives
    Ö = J_a q̈ + J̇_a q̇ = u = ä_d + K_d(v_d − J_a q̇) + K_p wrap(O_d − O)."""
    robot, controller = folders(convention, law)
    rows = list(robot.tasks[0].rows)
    rng = np.random.default_rng(22)
    worst = 0.0
    for q, v, O, Ja, dJadq, M, h, _ in regular_states(robot, rng, 150):
        inputs = commanded_inputs(robot, O, rng)
        out = controller.tau(q=q, dq=v, **inputs)
        assert out["status"][0] == 0
        error = np.angle(np.exp(1j * (inputs["O1_d"] - O[rows])))  # wrapped to (−π, π]
        u = inputs["a1_d"] + inputs["kd1"] * (inputs["v1_d"] - Ja[rows] @ v) + inputs["kp1"] * error
        realised = Ja[rows] @ np.linalg.solve(M, out["tau"] - h) + dJadq[rows]
        worst = max(worst, relative(realised, u))
    assert worst < 1e-9, worst


def test_gimbal_lock_sets_bit_16_and_keeps_outputs_finite(folders):
    """exo4 at q3 = 0: xyz β = −(q2 + q4). At q2 + q4 = π/2 the lock gives status 16; at
    q2 = q3 = 0 J_gω also loses rank, so Λ is damped too: status 1 + 16 = 17."""
    robot, controller = folders("xyz")
    v = np.array([0.3, -0.2, 0.5, 0.1])
    references = {"O1_d": np.zeros(3), "v1_d": np.zeros(3), "a1_d": np.zeros(3)}
    for q, status in ((np.array([0.4, 0.5, 0.0, np.pi / 2 - 0.5]), 16.0), (np.array([0.4, 0.0, 0.0, np.pi / 2]), 17.0)):
        ops = controller.opspace(q=q, dq=v)
        assert ops["status"][0] == status
        assert all(np.all(np.isfinite(value)) for value in ops.values())
        out = controller.tau(q=q, dq=v, **references)
        assert out["status"][0] == status and np.all(np.isfinite(out["tau"]))
    # Away from the lock and from kinematic singularities no bit is set.
    assert controller.opspace(q=robot.q_rest, dq=v)["status"][0] == 0
