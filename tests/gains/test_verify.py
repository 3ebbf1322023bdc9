"""``symosc.gains.verify``: contract 5, the discrete limits per controller, config files."""

from __future__ import annotations

import pytest

import symosc
from symosc.errors import InputError
from symosc.gains import Gains, verify
from symosc.gains.config import read_config
from symosc.gains.lyapunov import schur_condition
from symosc.gains.sampling import model_robot
from symosc.gains.verify import run_verify


@pytest.fixture(scope="module")
def arm1():
    return symosc.load_robot("arm1")


def test_contract_5_fields(arm1):
    result = verify(arm1, "osc", dt=0.005, samples=500, sensitivity=False)
    data = result.to_json()
    assert data["all_hold"] is True and result.all_hold
    for constant in data["constants"].values():
        assert {"value", "how", "over"} <= set(constant)
    for condition in data["conditions"]:
        assert {"id", "source", "latex", "holds", "margin", "details"} <= set(condition)
        assert "Vuong" in condition["source"]
    assert data["discrete"]["dt"] == 0.005
    assert data["discrete"]["w_max"] == pytest.approx(200.0, rel=1e-8)
    assert {"w_max_joint", "w_max_task", "w_max_joint_delay", "w_max_task_delay"} <= set(data["discrete"])


@pytest.mark.parametrize("controller, cid", [("ct_joint", "discrete_joint"), ("ct_task", "discrete_task")])
def test_paper_limit_w_200_at_5_ms(arm1, controller, cid):
    """Vuong eq. (24): w < 200 for both joint and task space (Lemma 1) at T = 5 ms."""
    for factor, holds in ((0.98, True), (1.02, False)):
        w = 200.0 * factor
        result = verify(arm1, controller, gains={"kp": w * w, "kv": 2 * w}, dt=0.005, samples=200, sensitivity=False)
        assert result.condition(cid).holds is holds
        assert result.all_hold is holds
        assert result.condition(cid).details["w_max"] == pytest.approx(200.0, rel=1e-8)


def test_model_error_and_sensitivity_cases(arm1):
    model, _ = model_robot(arm1, factors={"*": 1.2})
    result = verify(arm1, "ct_joint", dt=0.005, model=model, samples=200)
    assert result.discrete["w_max_joint"] == pytest.approx(200.0 / 1.2, rel=1e-8)
    labels = [case["label"] for case in result.discrete["cases"]]
    assert len(labels) == 4 and "uniform ×0.8" in labels[2]
    assert result.discrete["cases"][2]["w_max_joint"] == pytest.approx(250.0, rel=1e-8)


def test_mrosc_defaults_fail_and_exact_gains_pass():
    pa10 = symosc.load_robot("pa10")
    default = verify(pa10, "mrosc", samples=2000, sensitivity=False)
    assert not default.all_hold and not default.condition("lyapunov_Q_exact").holds
    assert default.condition("lyapunov_P").holds
    sigma = default.constants["sigma"].value
    lo, hi = schur_condition(1.0, 40.0, 0.01, sigma, 0.5).details["kp_interval_for_kv"]
    good = verify(pa10, "mrosc", gains={"kp": (lo * hi) ** 0.5, "kv": 40.0, "k": 0.01, "alpha": 0.5},
                  samples=2000, sensitivity=False)
    assert good.all_hold, good.summary()
    assert good.condition("lyapunov_Q_sampled").holds


def test_config_file(tmp_path, arm1):
    path = tmp_path / "gains.toml"
    path.write_text("[robot]\ncontrol_dt = 0.002\n[mrosc]\nkp = 2.0\nkv = 9.0\nk = 0.5\nalpha = 0.3\n"
                    "outer_dt = 0.008\n[verify]\nsamples = 300\n")
    result = run_verify("arm1", "mrosc", config=path)
    assert result.dt == 0.002 and result.gains.outer_dt == 0.008 and result.gains.inner_dt == 0.002
    assert (result.gains.kp, result.gains.kv, result.gains.k, result.gains.alpha) == (2.0, 9.0, 0.5, 0.3)
    assert result.constants["k_J"].samples == 300


@pytest.mark.parametrize("text, message", [
    ("[nonsense]\nx = 1\n", "unknown table"),
    ("[gains]\nkp = 'high'\n", "field kp"),
    ("[gains]\nkq = 1.0\n", "unknown gain 'kq'"),
    ("[verify]\nsamples = 5\n", "verify.samples"),
    ("[robot]\ncontrol_dt = 7.0\n", "control_dt"),
    ("[gains\n", "malformed TOML"),
])
def test_bad_config(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as error:
        run_verify("arm1", "osc", config=path)
    assert "bad.toml" in str(error.value) and "\n" not in str(error.value)


def test_gains_object_and_unknown_controller(arm1):
    result = verify(arm1, "ct_joint", gains=Gains(100.0, 20.0, source="test"), samples=100, sensitivity=False)
    assert result.gains.source == "test"
    with pytest.raises(InputError, match="unknown controller"):
        verify(arm1, "nosuch")
    with pytest.raises(InputError, match="mrosc only"):
        verify(arm1, "osc", gains={"k": 3.0})
    assert read_config  # imported for the error tests above


@pytest.mark.parametrize("controller", ["osc", "mrosc"])
def test_verify_exo4_euler_task_exits_as_its_conditions_say(tmp_path, controller):
    """``symosc verify exo4``: the constants are those of J_aω = T⁻¹ J_gω (its box reaches the
    Euler lock, so k_J is ~1/tol, not the < 1 m of the linear rows), and the exit code is 0
    exactly when every required condition holds (1 otherwise)."""
    import json

    from symosc.cli import main

    config, report = tmp_path / "v.toml", tmp_path / "v.json"
    config.write_text("[verify]\nsamples = 1000\n")
    code = main(["verify", "exo4", "--controller", controller, "--config", str(config), "--json", str(report)])
    data = json.loads(report.read_text())
    assert code == (0 if data["all_hold"] else 1)
    assert data["constants"]["k_J"]["value"] > 100.0
    if controller == "mrosc":  # the Schur form of Q needs sup σ over the box, ~1e7 at the lock
        assert not data["all_hold"] and data["constants"]["sigma"]["value"] > 1e6
