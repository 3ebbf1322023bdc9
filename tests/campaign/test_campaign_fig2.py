"""``symosc campaign campaigns/vuong_fig2.toml`` reproduces the Fig. 2 verdicts of
``python -m symosc.reproduce fig2`` (Vuong Lemma 1, eq. 24) and maps (w / w_max, λ)."""

from __future__ import annotations

import pytest

from campaign_helpers import ROOT
from symosc.campaign import parse_spec
from symosc.campaign.report import agrees
from symosc.campaign.results import read_results
from symosc.cli import main
from symosc.reproduce.vuong import fig2

CASES = {(1.0, 0): "exact model", (1.2, 0): "Â = 1.2 A", (1.0, 1): "one-step delay"}


@pytest.mark.slow
def test_vuong_fig2_spec_reproduces_the_fig2_verdicts(tmp_path):
    spec_path = ROOT / "campaigns" / "vuong_fig2.toml"
    assert main(["campaign", str(spec_path), "--out", str(tmp_path), "--workers", "2"]) == 0
    spec = parse_spec(spec_path)
    rows = read_results(tmp_path / "results.parquet", spec).to_pylist()
    assert len(rows) == len(spec.samples) == 132 and all(r["status"] == "ok" for r in rows)

    checks, _ = fig2()  # the reproduction's own closed loops
    assert len(checks) == 12 and all(c.agrees for c in checks)
    for check in checks:
        (lam, delay), = [k for k, v in CASES.items() if v == check.case]
        pair = {r["w_ratio"]: r for r in rows if (r["robot"], r["controller"], r["mass_scale"], r["delay_steps"])
                == (check.robot, check.controller, lam, delay) and r["w_ratio"] in (0.98, 1.02)}
        assert pair[0.98]["w_max_predicted"] == pytest.approx(check.w_predicted, rel=1e-12)
        assert (pair[0.98]["verdict"] == "stable") == check.stable_below
        assert (pair[1.02]["verdict"] == "diverged") == check.diverged_above
    # The README's table: w_max 200.0, 166.7, 85.2 rad/s at T = 5 ms.
    assert sorted({round(r["w_max_predicted"], 1) for r in rows if r["w_ratio"] in (0.98, 1.02)}) == [85.2, 166.7, 200.0]

    grid = [r for r in rows if r["robot"] == "arm1" and r["w_ratio"] not in (0.98, 1.02)]
    assert len(grid) == 108 and all(agrees(r) for r in grid)  # every map point on its predicted side
    text = (tmp_path / "report.html").read_text()
    assert "132/132 agree" in text
    assert text.count("data:image/png;base64,") == 5  # maps: arm1, pa10 × ct_joint, ct_task; distribution
