"""Campaign specs: sample keys and seeds independent of order, seeded draws, one-line errors."""

from __future__ import annotations

import pytest

from campaign_helpers import SMOKE, write_spec
from symosc.campaign.spec import parse_spec, sample_seed
from symosc.cli import main
from symosc.errors import InputError


def test_seed_of_a_sample_depends_on_campaign_seed_and_key_not_order(tmp_path):
    forward = parse_spec(write_spec(tmp_path / "a.toml", [0.5, 0.8, 1.1]))
    backward = parse_spec(write_spec(tmp_path / "b.toml", [1.1, 0.8, 0.5], controllers=("ct_task", "ct_joint")))
    assert [s.key for s in forward.samples] != [s.key for s in backward.samples]  # another order
    assert {s.key: s.seed for s in forward.samples} == {s.key: s.seed for s in backward.samples}
    assert len({s.seed for s in forward.samples}) == len(forward.samples) == 12
    assert all(s.seed == sample_seed(11, s.key) for s in forward.samples)
    assert sample_seed(12, forward.samples[0].key) != forward.samples[0].seed


def test_random_draws_are_seeded_within_bounds_and_reproducible(tmp_path):
    text = """[campaign]
seed = 3
[[random]]
count = 50
robot = ["arm1", "pantilt"]
controller = ["ct_joint"]
w_ratio = { uniform = [0.5, 1.5] }
mass_seed = { integers = [0, 4] }
"""
    (tmp_path / "r.toml").write_text(text)
    (tmp_path / "s.toml").write_text(text.replace("seed = 3", "seed = 4"))
    a, b, c = (parse_spec(tmp_path / n) for n in ("r.toml", "r.toml", "s.toml"))
    assert a.samples == b.samples and len(a.samples) == 50
    assert [s.key for s in a.samples] != [s.key for s in c.samples]
    assert all(0.5 <= s.get("w_ratio") <= 1.5 and s.get("mass_seed") in range(5) for s in a.samples)
    assert {s.get("robot") for s in a.samples} == {"arm1", "pantilt"}
    assert {s.get("mass_seed") for s in a.samples} == set(range(5))


@pytest.mark.parametrize("text, field", [
    ("[campaign]\nseeds = 1\n[[grid]]\nrobot = ['arm1']", "campaign.seeds"),
    ("[[grid]]\nrobots = ['arm1']", "grid[0]: unknown field 'robots'"),
    ("[[grid]]\nmass_scale = [0.0]", "grid[0].mass_scale"),
    ("[[grid]]\ndelay_steps = [2]", "grid[0].delay_steps"),
    ("[[random]]\ncount = 0", "random[0].count"),
    ("[[random]]\ncount = 2\nw_ratio = { uniform = [2, 1] }", "random[0].w_ratio.uniform"),
    ("[campaign]\nmetrics = ['speed']\n[[grid]]\nrobot = ['arm1']", "campaign.metrics"),
    ("[campaign]\nseed = 1", "needs at least one [[grid]] or [[random]]"),
])
def test_bad_spec_is_one_line_naming_the_field(tmp_path, capsys, text, field):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=r"bad\.toml") as error:
        parse_spec(path)
    assert field in str(error.value) and "\n" not in str(error.value)
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err


def test_existing_results_without_resume_are_refused(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "parts").mkdir(parents=True)
    (out / "parts" / "part-00001.parquet").write_bytes(b"x")
    assert main(["campaign", str(SMOKE), "--out", str(out), "--workers", "0"]) == 2
    assert "--resume" in capsys.readouterr().err
