"""The admittance paper's experiments (python -m symosc.reproduce admittance), test-sized:
the pan-tilt for 1 s in both cases."""

from __future__ import annotations

import json

from symosc.reproduce.admittance import JOINT_LAWS, TASK_LAWS, reproduce


def test_admittance_reproduction_writes_report_json_and_plots(tmp_path):
    results, report = reproduce(tmp_path, duration=1.0, robots=("pantilt",))
    rows = results["pantilt"]
    assert set(rows) == {"best", "worst"} and set(rows["best"]) == set(JOINT_LAWS + TASK_LAWS)
    best = rows["best"]["adm_model"]
    # Model-based law (16), exact model, no disturbance: tracks q_r (Fig. 7).
    assert not best["diverged"] and best["peak_q_rad"] < 1e-5 and best["peak_beta_rad"] < 1e-5
    # The worst case's unmodelled friction, wrench load and ±30 % masses cost precision.
    assert rows["worst"]["adm_model"]["rms_q_rad"] > 100 * best["rms_q_rad"]
    document = json.loads((tmp_path / "admittance.json").read_text())
    assert document["results"] == json.loads(json.dumps(results))
    claims = document["claims"]
    assert claims and all(c["holds"] in (True, False, None) and c["numbers"] for c in claims)
    text = report.read_text()
    assert "| pantilt | best | adm_model | ok |" in text and "first-order sliding chatters" in text
    for case in ("best", "worst"):
        assert (tmp_path / f"admittance_pantilt_{case}.png").stat().st_size > 10_000
