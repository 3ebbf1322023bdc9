"""`symosc verify ... --report --json`: exit codes, contract 5, report numbers recomputed."""

from __future__ import annotations

import base64
import json
import math
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import symosc
from symosc.report import fmt


def run(*args):
    return subprocess.run([sys.executable, "-m", "symosc.cli", *args], capture_output=True, text=True,
                          env={**os.environ})


@pytest.fixture(scope="module")
def pa10_mrosc(tmp_path_factory):
    folder = tmp_path_factory.mktemp("verify")
    md, js = folder / "X.md", folder / "X.json"
    result = run("verify", "pa10", "--controller", "mrosc", "--report", str(md), "--json", str(js))
    return result, md.read_text(), json.loads(js.read_text())


def row(markdown: str, first_cell: str) -> str:
    return next(line for line in markdown.splitlines() if line.startswith(f"| {first_cell} |"))


def test_exit_code_and_contract(pa10_mrosc):
    result, _, data = pa10_mrosc
    assert result.returncode == 1, result.stderr  # default gains: Q > 0 (exact) fails
    assert data["all_hold"] is False
    assert {"all_hold", "constants", "conditions", "discrete"} <= set(data)
    ids = [c["id"] for c in data["conditions"]]
    assert {"lyapunov_P", "lyapunov_Q_paper_41", "lyapunov_Q_corrected", "lyapunov_Q_exact",
            "discrete_outer", "discrete_inner"} <= set(ids)
    failing_required = [c["id"] for c in data["conditions"] if c["required"] and not c["holds"]]
    assert failing_required == ["lyapunov_Q_exact"]
    assert "FAILS" in result.stdout and "lyapunov_Q_exact" in result.stdout


def pinocchio_at(robot, q):
    model = robot.model
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    J = pin.computeFrameJacobian(model, data, q, model.getFrameId("tool"), pin.LOCAL_WORLD_ALIGNED)
    return M, J


def test_constants_recomputed_at_their_argument_and_not_beaten_by_fresh_samples(pa10_mrosc):
    _, markdown, data = pa10_mrosc
    robot = symosc.load_robot("pa10")
    c = data["constants"]
    recompute = {
        "lambda_min_Ahat": lambda M, J: np.linalg.eigvalsh(M)[0],
        "lambda_max_Ahat": lambda M, J: np.linalg.eigvalsh(M)[-1],
        "lambda_max_Ainv": lambda M, J: 1 / np.linalg.eigvalsh(M)[0],
        "k_J": lambda M, J: np.linalg.norm(J, 2),
        "sigma": lambda M, J: np.linalg.eigvalsh(J @ np.linalg.inv(M) @ J.T)[-1],
    }
    rng = np.random.default_rng(99)
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    fresh = [pinocchio_at(robot, rng.uniform(lower, upper)) for _ in range(2000)]
    for name, fn in recompute.items():
        value = c[name]["value"]
        assert fn(*pinocchio_at(robot, np.array(c[name]["argq"]))) == pytest.approx(value, rel=1e-9)
        worst = [fn(M, J) for M, J in fresh]
        if name == "lambda_min_Ahat":
            assert min(worst) >= value * (1 - 1e-9)
        else:
            assert max(worst) <= value * (1 + 1e-9)
        assert fmt(value) in row(markdown, name)
    assert c["k_H"]["value"] == pytest.approx(c["k_J"]["value"] * c["lambda_max_Ainv"]["value"] * c["lambda_max_Ahat"]["value"])
    assert c["k_J"]["guaranteed_bound"] >= c["k_J"]["value"]


def test_condition_margins_recomputed(pa10_mrosc):
    _, markdown, data = pa10_mrosc
    g = data["gains"]
    kp, kv, k, alpha = g["kp"], g["kv"], g["k"], g["alpha"]
    c = {name: v["value"] for name, v in data["constants"].items()}
    cond = {x["id"]: x for x in data["conditions"]}
    beta = k * c["sigma"] / 4
    schur = np.array([[kp - beta, kp / 2 - beta], [kp / 2 - beta, kv - 1 - beta]])
    assert cond["lyapunov_Q_exact"]["margin"] == pytest.approx(np.linalg.eigvalsh(schur)[0], rel=1e-9)
    lam = c["lambda_min_Ahat"]
    t = 1 + (1 + alpha**2) * lam
    D = t - math.sqrt(t * t - 4 * alpha**2 * lam)
    lambda1 = 0.5 * (kp + kv - 1 - math.sqrt(kp**2 + (kp - kv + 1) ** 2))
    assert cond["lyapunov_Q_paper_41"]["margin"] == pytest.approx(lambda1 - (alpha + 1) * k**2 * c["k_H"] ** 2 / D, rel=1e-9)
    assert cond["lyapunov_Q_corrected"]["margin"] == pytest.approx(lambda1 - (1 + alpha**2) * k * c["k_H"] ** 2 / D, rel=1e-9)
    assert cond["lyapunov_P"]["holds"] is (kv > 1 and k > 0 and alpha > 0)
    for cid in ("lyapunov_Q_exact", "lyapunov_Q_paper_41", "lyapunov_Q_corrected", "discrete_outer"):
        assert fmt(cond[cid]["margin"]) in row(markdown, cid)
    # smallest k_v overall of the exact form: 1 + β at k_p = 2β
    assert f"smallest k_v overall {fmt(1 + beta)} (at k_p = {fmt(2 * beta)})" in markdown


def test_discrete_numbers_recomputed(pa10_mrosc):
    _, markdown, data = pa10_mrosc
    d = data["discrete"]
    T, g = d["dt"], data["gains"]
    assert T == symosc.load_robot("pa10").control_dt
    assert d["w_max"] == pytest.approx(1 / T, rel=1e-8)  # Â = A: Ω = I, w_max T = 1
    assert d["w_max_outer"] == pytest.approx(1 / g["outer_dt"], rel=1e-8)
    assert d["k_max_inner"] == pytest.approx(4 / (T * (2 - g["alpha"] * T)), rel=1e-8)
    assert d["T_for_paper_w_limit"]["no_delay"] == pytest.approx(1 / 200)
    assert f"w_max = {fmt(d['w_max'])} 1/s" in markdown
    assert f"T = {fmt(d['T_for_paper_w_limit']['delay'])} s with a one-step delay" in markdown
    random_case = d["cases"][3]
    assert random_case["w_max_joint"] == pytest.approx(1 / (T * random_case["lambda_omega_q"][1]), rel=1e-8)
    assert random_case["w_max_task"] >= random_case["w_max_joint"] - 1e-9  # interlacing (redundant PA10)
    assert fmt(random_case["w_max_joint"]) in markdown


def test_html_report_embeds_plots(tmp_path):
    html_path, config = tmp_path / "arm1.html", tmp_path / "g.toml"
    config.write_text("[mrosc]\nkp = 4.0\nkv = 4.0\nk = 1.0\nalpha = 0.5\n[verify]\nsamples = 2000\n")
    result = run("verify", "arm1", "--controller", "mrosc", "--config", str(config), "--report", str(html_path))
    assert result.returncode == 0, result.stdout + result.stderr
    text = html_path.read_text()
    images = text.split("data:image/png;base64,")[1:]
    assert len(images) == 2
    for image in images:
        assert base64.b64decode(image.split("'", 1)[0])[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, message", [
    (["verify", "arm1", "--controller", "nosuch"], "unknown controller 'nosuch'"),
    (["verify", "nosuchrobot"], "unknown robot 'nosuchrobot'"),
    (["verify", "arm1", "--dt", "0"], "--dt"),
    (["verify", "arm1", "--report", "out.pdf"], "out.pdf"),
    (["verify", "arm1", "--config", "/nonexistent/g.toml"], "/nonexistent/g.toml"),
])
def test_bad_input_exits_2_with_one_line(args, message):
    result = run(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
