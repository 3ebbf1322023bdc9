"""A worker that lacks the driver's generated folder rebuilds it by spec hash and gives the
same row; a controller whose hash differs is refused; the model error composes λ and
the seeded link factors."""

from __future__ import annotations

import pytest

from campaign_helpers import SMOKE
from symosc.campaign.sample import Settings, build, model_error, nominal_robot, run_sample
from symosc.campaign.spec import parse_spec
from symosc.sim.perturb import link_factors


@pytest.fixture(scope="module")
def sample():
    spec = parse_spec(SMOKE)
    chosen = next(s for s in spec.samples if s.get("mass_scale") == 1.2 and s.get("controller") == "ct_task")
    return Settings.of(spec), chosen


def test_missing_folder_is_rebuilt_by_hash_with_the_same_row(sample, tmp_path):
    settings, chosen = sample
    folder, sha = build(*chosen.build_key())
    here = run_sample(settings, chosen, folder, sha)
    elsewhere = run_sample(settings, chosen, str(tmp_path / "not-on-this-worker"), sha)
    assert here["status"] == "ok" and here == elsewhere


def test_a_different_spec_hash_is_an_error_row(sample, tmp_path):
    settings, chosen = sample
    _, sha = build(*chosen.build_key())
    row = run_sample(settings, chosen, str(tmp_path / "missing"), "0" * 64)
    assert row["status"] == "error" and sha[:12] in row["error"] and row["verdict"] is None


def test_model_error_is_lambda_times_the_seeded_factors():
    robot = nominal_robot("pantilt")
    assert model_error(robot) is None
    base = dict(link_factors(robot, scale=0.3, seed=5).factors)
    scaled = dict(model_error(robot, 1.2, 0.3, 5).factors)
    assert scaled.keys() == base.keys() and all(scaled[k] == 1.2 * base[k] for k in base)
    assert len(set(base.values())) == len(base) and all(0.7 <= f <= 1.3 for f in base.values())
    assert set(dict(model_error(robot, 0.8).factors).values()) == {0.8}
