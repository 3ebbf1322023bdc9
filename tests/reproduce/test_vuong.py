"""Reproductions of Vuong et al.: predicted discrete gain limits against MuJoCo (Fig. 2,
Lemma 1) and conventional vs multi-rate OSC under model error (Fig. 4)."""

from __future__ import annotations

import pytest

from symosc.reproduce.vuong import PAPER_LIMIT, fig2, fig4


def test_fig2_predicted_limits_bracket_mujoco_within_2_percent(tmp_path):
    """arm1 and PA10, joint and task space, exact / Â = 1.2 A / one-step delay: stable at
    0.98 × and diverging at 1.02 × the predicted w_max (the issue's acceptance)."""
    checks, report = fig2(tmp_path)
    assert {c.robot for c in checks} == {"arm1", "pa10"} and len(checks) == 12
    failed = [c for c in checks if not c.agrees]
    assert not failed, failed
    exact = [c for c in checks if c.case == "exact model"]
    assert all(abs(c.w_predicted - PAPER_LIMIT) < 1e-9 for c in exact)  # T chosen for w < 200
    text = report.read_text()
    assert "T = 5.000 ms" in text and text.count("| yes |") == 12
    assert (tmp_path / "vuong_fig2.png").stat().st_size > 10_000


@pytest.mark.slow
def test_fig4_multirate_tracks_better_at_equal_task_rate(tmp_path):
    runs, report = fig4(tmp_path, iterations=6)
    conventional_250, multirate_250, conventional_1k, multirate_1k = runs
    for run in runs:
        assert run.w_max > 10.0 and run.saturations == 0
    norm = lambda r: sum(v * v for v in r.rms_xyz_mm) ** 0.5  # noqa: E731
    assert norm(multirate_250) < norm(conventional_250)
    assert norm(multirate_1k) < norm(conventional_1k)
    text = report.read_text()
    assert f"{conventional_1k.w_max:.0f}" in text and "holds in simulation at both rates" in text
