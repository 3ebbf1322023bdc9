"""adm_task_model (37), (38), (50), adm_task_pid (51)-(52), adm_twisting (53) of the
admittance paper: the generated C against numpy on Pinocchio quantities (pin.rpy maps)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import symosc
from controllers.admittance_oracle import admittance_robot, close, euler_quantities, states, wrapped
from conftest import DATA, textbook_opspace
from symosc.cli import main
from symosc.controllers import build_controller
from symosc.controllers.admittance_task import euler_task
from symosc.errors import InputError

ROBOTS = ["pantilt", "exo4"]


def with_model(robot, model: str | None):
    """``robot`` with ``[admittance] task_model = model``."""
    return dataclasses.replace(robot, admittance=dataclasses.replace(robot.admittance, task_model=model))


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    cache = {}

    def get(name: str, law: str, model: str | None = None):
        if (name, law, model) not in cache:
            out = tmp_path_factory.mktemp(f"{name}_{law}_{model}")
            cache[name, law, model] = symosc.load(symosc.generate(with_model(admittance_robot(name), model),
                                                                  law, out=out))
        return cache[name, law, model]

    return get


def test_euler_task_rows_are_the_papers_angles():
    assert euler_task(admittance_robot("pantilt"), "adm_twisting").rows == (1, 2)  # β, γ: eq. (9)
    assert euler_task(admittance_robot("exo4"), "adm_twisting").rows == (0, 1, 2)  # α, β, γ: eq. (10)


def linear_model(robot, rows, q):
    """x = C q + d and Ĵ = C of the kept rows (eqs. (8)-(10), (40)-(41)); e unwrapped."""
    C = np.asarray(robot.admittance.orientation_matrix)[list(rows)]
    d = np.asarray(robot.admittance.orientation_offset)[list(rows)]
    return C @ q + d, C, lambda e: e


def law_states(folders, name: str, law: str, model: str | None, seed: int):
    """A task-space law's generated functions, its row count and seeded cases (rng, q, q̇,
    x, Ĵ, error wrap, reference inputs): the default 'linear' model (model None) or the
    Euler angles of pin.rpy."""
    robot = with_model(admittance_robot(name), model)
    task = euler_task(robot, law)
    rows = list(task.rows)

    def cases():
        for rng, q, v in states(robot, seed, 50):
            if model is None:
                x, J, wrap = linear_model(robot, rows, q)
            else:
                O, Ja, _, _, _ = euler_quantities(robot, task, q, v)
                x, J, wrap = O[rows], Ja[rows], wrapped
            yield rng, q, v, x, J, wrap, reference_inputs(rng, x, task.dim)

    return folders(name, law, model), task.dim, cases()


def reference_inputs(rng, x, m):
    """O_r near x, shifted by whole turns (the Euler error must wrap, the linear must not)."""
    O_r = x + 0.2 * rng.standard_normal(m) + 2 * np.pi * rng.integers(-1, 2, m)
    return {"O_r": O_r, "dO_r": rng.standard_normal(m), "ddO_r": rng.standard_normal(m)}


@pytest.mark.parametrize("name", ROBOTS)
def test_adm_task_model_matches_eqs_37_38_50(name, folders):
    robot = admittance_robot(name)
    controller = folders(name, "adm_task_model")
    assert set(controller.roles) == {"tau", "admittance", "opspace"}
    task = euler_task(robot, "adm_task_model")
    rows, m, nv = list(task.rows), task.dim, robot.nv
    checked = 0
    for rng, q, v in states(robot, 41, 120):
        O, Ja, dJadq, cos_beta, ref = euler_quantities(robot, task, q, v)
        J, dJdq, x = Ja[rows], dJadq[rows], O[rows]
        refs = reference_inputs(rng, x, m)
        Kp, Kv = rng.uniform(10, 500, m), rng.uniform(1, 50, m)
        posture = {"q_rest": robot.q_rest + 0.1 * rng.standard_normal(nv), "kp_null": rng.uniform(0, 5, nv),
                   "kd_null": rng.uniform(0, 2, nv)}
        out = controller.tau(q=q, dq=v, Kp=Kp, Kv=Kv, **refs, **posture)
        if np.linalg.cond(J) > 50 or cos_beta < 0.1:
            continue
        checked += 1
        u = refs["ddO_r"] - Kv * (J @ v - refs["dO_r"]) - Kp * wrapped(x - refs["O_r"])  # eq. (50)
        ops = textbook_opspace(ref["M"], ref["h"], ref["g"], [J], [dJdq])
        tau_null = -posture["kd_null"] * v - posture["kp_null"] * (q - posture["q_rest"])
        f = ops["Lambda"][0] @ u + ops["mu"][0] + ops["p"][0]  # M_x u_x + C_x ẋ + G_x
        expected = J.T @ f + ops["N"][1] @ (ref["g"] + tau_null)  # eq. (38) + null space
        assert close(out["tau"], expected) and out["status"] == 0
        # The closed loop realises the commanded angle accelerations: J_a q̈ + J̇_a q̇ = u.
        ddq = np.linalg.solve(ref["M"], out["tau"] - ref["h"])
        assert close(J @ ddq + dJdq, u, 1e-8)
    assert checked >= 60


@pytest.mark.parametrize("model", [None, "euler"])
@pytest.mark.parametrize("name", ROBOTS)
def test_adm_task_pid_matches_eqs_51_52(name, model, folders):
    controller, m, cases = law_states(folders, name, "adm_task_pid", model, 42)
    for rng, q, v, x, J, wrap, refs in cases:
        Lam, Ks, Ki = rng.uniform(1, 100, m), rng.uniform(0.1, 10, m), rng.uniform(-2, 2, m)
        xi, dt = rng.standard_normal(m), rng.uniform(1e-4, 1e-2)
        out = controller.tau(q=q, dq=v, Lambda=Lam, Ks=Ks, Ki=Ki, xi=xi, dt=dt, **refs)
        e = wrap(x - refs["O_r"])
        Omega = (J @ v - refs["dO_r"]) + Lam * e - xi  # eq. (51)
        assert close(out["tau"], J.T @ (-Ks * Omega))  # τ = Ĵᵀ f, eq. (38)
        assert close(out["xi_next"], xi + dt * Ki * e)  # ξ̇ = K_i e, explicit Euler


@pytest.mark.parametrize("model", [None, "euler"])
@pytest.mark.parametrize("name", ROBOTS)
def test_adm_twisting_matches_eq_53_per_component(name, model, folders):
    controller, m, cases = law_states(folders, name, "adm_twisting", model, 43)
    for rng, q, v, x, J, wrap, refs in cases:
        Lam, Ks = rng.uniform(1, 100, m), rng.uniform(0.1, 10, m)
        k1, k2 = rng.uniform(0.1, 5, m), rng.uniform(0.1, 5, m)
        xi, dt = rng.standard_normal(m), rng.uniform(1e-4, 1e-2)
        out = controller.tau(q=q, dq=v, Lambda=Lam, Ks=Ks, k1=k1, k2=k2, xi=xi, dt=dt, **refs)
        Omega = (J @ v - refs["dO_r"]) + Lam * wrap(x - refs["O_r"])  # eq. (53)
        f = -Ks * Omega - k1 * np.sqrt(np.abs(Omega)) * np.sign(Omega) + xi
        assert close(out["tau"], J.T @ f)
        assert close(out["xi_next"], xi - dt * k2 * np.sign(Omega))


def test_adm_twisting_sign_at_zero(folders):
    """On the surface Ω_x = 0 (x = x_r, ẋ = ẋ_r): sgn(0) = 0, so f = ξ and ξ stays."""
    robot = admittance_robot("pantilt")
    controller = folders("pantilt", "adm_twisting")
    task = euler_task(robot, "adm_twisting")
    q, v = robot.q_rest + 0.3, np.array([0.2, -0.1])
    x, C, _ = linear_model(robot, task.rows, q)
    xi = np.array([0.4, -0.7])
    out = controller.tau(q=q, dq=v, O_r=x, dO_r=C @ v, ddO_r=np.zeros(2), xi=xi)
    assert close(out["tau"], C.T @ xi, 1e-15) and np.array_equal(out["xi_next"], xi)


@pytest.mark.parametrize("law, model", [("adm_task_model", None), ("adm_twisting", "euler"),
                                        ("adm_task_pid", "euler")])
def test_euler_singularity_sets_status_bit_16_with_finite_torque(law, model, folders):
    robot = admittance_robot("pantilt")
    controller = folders("pantilt", law, model)
    m = euler_task(robot, law).dim
    refs = {"O_r": np.zeros(m), "dO_r": np.zeros(m), "ddO_r": np.zeros(m)}
    singular = controller.tau(q=np.array([0.3, np.pi / 2]), dq=np.array([0.1, 0.2]), **refs)  # β = −q2 = −π/2
    regular = controller.tau(q=np.array([0.3, 0.4]), dq=np.array([0.1, 0.2]), **refs)
    assert int(singular["status"].item()) & 16 and np.all(np.isfinite(singular["tau"]))
    assert not int(regular["status"].item()) & 16
    linear = folders("pantilt", "adm_twisting").tau(q=np.array([0.3, np.pi / 2]), dq=np.zeros(2), **refs)
    assert linear["status"] == 0


def test_orientation_model_choices_are_checked():
    robot = admittance_robot("exo4")
    with pytest.raises(InputError, match="field admittance.task_model: adm_task_model .* uses the 'euler' model"):
        build_controller(with_model(robot, "linear"), "adm_task_model")
    no_model = dataclasses.replace(robot.admittance, orientation_matrix=None, orientation_offset=None)
    with pytest.raises(InputError, match="'adm_task_pid' with the 'linear' orientation model needs"):
        build_controller(dataclasses.replace(robot, admittance=no_model), "adm_task_pid")
    position = dataclasses.replace(robot.tasks[0], kind="position", rows=(0, 1, 2),
                                   frame=robot.admittance.handle)
    no_task = dataclasses.replace(robot, tasks=(position,))
    with pytest.raises(InputError, match="needs a task of kind 'euler' or an orientation task on the"):
        build_controller(no_task, "adm_twisting")


def test_cli_generates_exo4_adm_twisting(tmp_path, capsys):
    assert main(["generate", "exo4", "--controller", "adm_twisting", "--out", str(tmp_path)]) == 0
    folder = tmp_path / "exo4" / "adm_twisting"
    assert str(folder) in capsys.readouterr().out
    meta = json.loads((folder / "meta.json").read_text())
    assert [f["role"] for f in meta["functions"]] == ["tau", "admittance", "opspace"]
    tau = next(f for f in meta["functions"] if f["role"] == "tau")
    assert {"O_r", "dO_r", "xi", "k1", "k2"} <= {port["name"] for port in tau["inputs"]}
    assert main(["generate", "panda", "--controller", "adm_twisting", "--no-build", "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "robot 'panda'" in error and "[admittance]" in error


def test_config_selects_the_orientation_model(tmp_path, capsys):
    config = tmp_path / "euler.toml"
    paper = (DATA / "exo4_admittance.toml").read_text()
    config.write_text(paper + 'task_model = "euler"\n')
    args = ["generate", "exo4", "--controller", "adm_task_pid", "--no-build", "--out", str(tmp_path)]
    assert main(args + ["--config", str(config)]) == 0
    meta = json.loads((tmp_path / "exo4" / "adm_task_pid" / "meta.json").read_text())
    tau = next(f for f in meta["functions"] if f["role"] == "tau")
    assert "'euler' orientation model" in next(port["doc"] for port in tau["outputs"] if port["name"] == "tau")
    config.write_text(paper + 'task_model = "quaternion"\n')
    capsys.readouterr()
    assert main(args + ["--config", str(config)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "field admittance.task_model" in error and str(config) in error
