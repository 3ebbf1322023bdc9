"""The admittance paper's experiments (python -m symosc.reproduce admittance), test-sized:
the pan-tilt for 1 s, the gain scans in the worst case only. The verdicts are checked
against the run's own numbers, not against stored results."""

from __future__ import annotations

import json

from symosc.gains.admittance import E_MAX
from symosc.gains.verify import verify
from symosc.reproduce.admittance import (JOINT_LAWS, KI_FACTORS, K_THETA_VALUES, TASK_LAWS, THEOREM,
                                         load_admittance_robot, reproduce)


def test_admittance_reproduction_report_verdicts_and_theorem_gains(tmp_path):
    doc, report = reproduce(tmp_path, duration=1.0, robots=("pantilt",), scan_cases=("worst",), samples=2000)
    rows = doc["results"]["pantilt"]
    assert set(rows) == {"best", "worst"} and set(rows["best"]) == set(JOINT_LAWS + TASK_LAWS)
    best = rows["best"]["adm_model"]
    # Model-based law (16), exact model, no disturbance: tracks q_r (Fig. 7).
    assert not best["diverged"] and best["peak_q_rad"] < 1e-5 and best["peak_beta_rad"] < 1e-5
    # The worst case's unmodelled friction, wrench load and ±30 % masses cost precision.
    assert rows["worst"]["adm_model"]["rms_q_rad"] > 100 * best["rms_q_rad"]
    # pantilt's linear model (9) is exact: the task error C(q − q_r) is the β, γ error.
    pid = rows["best"]["adm_task_pid"]
    assert abs(pid["rms_task_rad"] - pid["rms_beta_rad"]) <= 0.5 * pid["rms_beta_rad"]

    claims = {(c["robot"], c["claim"]): c for c in doc["claims"]}
    assert all(c["holds"] in (True, False, None) and c["numbers"] for c in claims.values())
    # Claim verdicts follow from the run's numbers.
    for case in ("best", "worst"):
        c = {law: rows[case][law]["chattering_Nm"] for law in JOINT_LAWS + TASK_LAWS}
        assert claims["pantilt", f"first-order sliding chatters ({case})"]["holds"] == (c["adm_sliding"] > 10 * c["adm_model"])
        assert claims["pantilt", f"super-twisting removes most of the chattering ({case})"]["holds"] == (
            c["adm_twisting"] < 0.5 * c["adm_sliding"])

    # Theorem gains: re-verified by symosc verify (all required conditions hold), larger than the tables'.
    robot = load_admittance_robot("pantilt")
    for law, entry in doc["theorem"]["pantilt"].items():
        assert law in THEOREM and entry["all_hold"] and not entry["failing"], (law, entry["failing"])
        assert verify(robot, law, gains=entry["gains"], samples=2000, options={"d_max": entry["d_max"]}).all_hold
        for case in ("best", "worst"):
            run = entry[case]
            error = run["peak_task_rad" if law in TASK_LAWS else "peak_q_rad"]
            verdict = claims["pantilt", f"{law}: {THEOREM[law]} gains converge as the theorem says ({case})"]["holds"]
            assert verdict == (not run["diverged"] and error <= E_MAX)

    # Scans: one run per value, and the K_Θ verdict is the ball test of the table's value.
    assert len(doc["ki"]["pantilt"]["worst"]) == len(KI_FACTORS)
    scan = doc["k_theta"]["pantilt"]["worst"]
    assert set(scan) == {f"{v:g}" for v in K_THETA_VALUES}
    table = scan["0.001"]
    lost = table["diverged"] or table["peak_q_rad"] > E_MAX
    tracks = any(not r["diverged"] and r["peak_q_rad"] <= E_MAX for r in scan.values())
    assert claims["pantilt", "the table's K_Θ loses tracking; a larger K_Θ tracks (worst)"]["holds"] == (lost and tracks)

    document = json.loads((tmp_path / "admittance.json").read_text())
    assert document["results"] == json.loads(json.dumps(doc["results"]))
    text = report.read_text()
    assert "| pantilt | best | adm_model | ok |" in text and "K_i scan" in text and "Theorem 1" in text
    for case in ("best", "worst"):
        assert (tmp_path / f"admittance_pantilt_{case}.png").stat().st_size > 10_000
