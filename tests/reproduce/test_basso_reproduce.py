"""python -m symosc.reproduce basso, quick path (80 s, the ee reference leaves the reach of
the held base at t_c = 40 s): the claims of Basso Sec. 5 on the hydrodynamic plant."""

from __future__ import annotations

import json

import pytest

from symosc.reproduce.basso import reproduce, scenario


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("basso")
    doc, path = reproduce(out, quick=True, default_tolerance=False)
    return doc, path, out


def test_errors_follow_eq_100_while_E_is_constant(report):
    """Two intervals of constant E (before and after the change), each ≥ 30 s; every kept
    row within 2e-3 of the largest initial error of the solution of eq. (100) started at
    the interval (the held-torque bound K_d T / 2, tests/sim/test_floating_loop.py)."""
    claim = report[0]["claims"]["eq100"]
    assert len(claim["segments"]) == 2
    assert all(s["t1"] - s["t0"] > 30.0 for s in claim["segments"])
    assert all(s["max_rel"] < 2e-3 for s in claim["segments"]) and claim["holds"]
    assert claim["scale"] > 0.15  # the base starts 0.22 m off: the errors did move


def test_one_compatibility_change_where_the_base_loses_x(report):
    """m̌ goes from (6, 3, 5) to (6, 2, 6) once, within 2 s before t_c (the arm straight at
    the reach); E_2 then drops x, the only base row whose error grows, and it grows as the
    straight arm predicts: |y2_x| = s (t − t_change') where the ee reference is beyond the
    reach, i.e. s (t_end − t_c) at the end."""
    doc = report[0]
    spec = scenario(quick=True)
    compat = doc["metrics"]["basso"]["compatibility"]
    assert compat["m_check_start"] == [6, 3, 5] and compat["m_check_end"] == [6, 2, 6]
    assert len(compat["changes"]) == 1
    t_change = compat["changes"][0]["t"]
    assert spec.crossing_time - 2.0 < t_change <= spec.crossing_time
    loss = doc["claims"]["base_loss"]
    assert loss["dropped"] == [0] and loss["growing"] == [0] and loss["holds"]
    t_end = doc["metrics"]["basso"]["simulated_time"] - doc["metrics"]["basso"]["control_dt"]
    assert abs(loss["final_abs_m"][0] - spec.speed * (t_end - spec.crossing_time)) < 1e-5
    assert max(loss["final_abs_m"][1:]) < 1e-5  # y and z still converge


def test_tau_jumps_at_the_change(report):
    claim = report[0]["claims"]["tau_jump"]
    assert claim["t_changes"] == [report[0]["metrics"]["basso"]["compatibility"]["changes"][0]["t"]]
    assert claim["t_max_jump"] == claim["t_changes"][0]
    assert claim["max_jump"] > 1000 * claim["median_jump"] and claim["holds"]


def test_report_files(report):
    doc, path, out = report
    assert json.loads((out / "basso.json").read_text())["claims"]["tau_jump"]["holds"] is True
    text = path.read_text()
    assert text.count("**holds**") == 3 and "**fails**" not in text
    for name in ("fig2", "fig3", "fig4", "mcheck"):
        assert (out / f"basso_{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*"))  # no temporary files left
