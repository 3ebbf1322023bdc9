"""Wu Experiment #1 as a campaign (campaigns/wu_tables.toml): the spec's fields and their
errors, the arm-link model error, and a small campaign whose rows equal the reproduction's
:func:`symosc.reproduce.wu.experiment1` entries for the same laws, errors and seeds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from campaign_helpers import ROOT
from symosc.campaign import parse_spec, run_campaign
from symosc.campaign.report import write_report
from symosc.campaign.results import read_results
from symosc.campaign.sample import model_error, nominal_robot
from symosc.campaign.spec import config_file
from symosc.campaign.wu_sample import level_metric
from symosc.cli import main
from symosc.errors import InputError
from symosc.reproduce import wu
from symosc.sim.run import controller_folder, controller_robot, sim_cache_dir

LEVELS = ["L1_pos_m", "L1_ang_rad", "L2_pos_m", "L2_ang_rad", "L3_pos_m", "L3_ang_rad", "L4_rad"]
WU_GRID = """[[grid]]
robot = ["g1_upper"]
config = ["hierarchy"]
controller = ["pdmt"]
scenario = ["wu_experiment1"]
"""


def test_wu_tables_spec_is_the_reproductions_28_cases():
    spec = parse_spec(ROOT / "campaigns" / "wu_tables.toml")
    cases = {(s.get("controller"), s.get("mass_error"), s.get("mass_seed")) for s in spec.samples}
    assert cases == {(law, 0.0, 0) for law in wu.LAWS} | {
        (law, e, seed) for law in wu.LAWS for e in wu.MASS_ERRORS for seed in wu.SEEDS}
    assert len(spec.samples) == len({s.build_key() for s in spec.samples}) == 28
    assert {s.get("mass_links") for s in spec.samples if s.get("mass_error") > 0} == {"arms"}
    assert spec.duration == wu.EXP1_DURATION and set(LEVELS) <= set(spec.metrics)
    assert config_file("g1_upper", "hierarchy").resolve() == (ROOT / "robots" / "g1_upper" / "hierarchy.toml")


def test_arm_model_error_perturbs_only_the_arm_links_as_the_reproduction():
    robot = nominal_robot("g1_upper", config="hierarchy")
    factors = dict(model_error(robot, 1.0, 0.3, 2, "arms").factors)
    arms = wu.arm_joints(robot)
    assert len(arms) == 14 and all(factors[name] == 1.0 for name in factors if name not in arms)
    drawn = np.random.default_rng(2).uniform(0.7, 1.3, 14)
    assert [factors[name] for name in arms] == drawn.tolist()
    assert model_error(robot, 1.0, 0.0, 2, "arms") is None
    reproduction = wu.arm_perturbation(wu.hierarchy_robot(), 0.3, 2)
    _, campaign = controller_robot(robot, model_error(robot, 1.0, 0.3, 2, "arms"))
    assert (campaign.name, campaign.source_sha256) == (reproduction.name, reproduction.source_sha256)
    for j in range(1, robot.model.njoints):
        f = factors[robot.model.names[j]]
        for model in (campaign.model, reproduction.model):
            assert model.inertias[j].mass == robot.model.inertias[j].mass * f
            assert np.array_equal(model.inertias[j].inertia, robot.model.inertias[j].inertia * f)
    with pytest.raises(InputError, match="mass_links: robot 'arm1' has no arm joints"):
        model_error(nominal_robot("arm1"), 1.0, 0.2, 0, "arms")


def test_level_metric_names_the_columns_of_level_rms():
    assert [level_metric(k) for k in ("L1 pos", "L1 ang", "L4")] == ["L1_pos_m", "L1_ang_rad", "L4_rad"]


@pytest.mark.parametrize("extra, settings, field", [
    ("mass_links = ['legs']", "", "grid[0].mass_links: expected one of all, arms"),
    ("w_ratio = [0.5]", "", "grid[0].w_ratio: scenario wu_experiment1 does not take it"),
    ("mass_scale = [1.2]", "", "grid[0].mass_scale: scenario wu_experiment1 does not take it"),
    ("q_std = [0.001]", "", "grid[0].q_std"),
    ("", "control_dt = 0.002", "grid[0].scenario: wu_experiment1 runs at the robot's control period"),
    ("", "metrics = ['L1_pos']", "campaign.metrics"),
])
def test_bad_wu_spec_is_one_line_naming_the_field(tmp_path, capsys, extra, settings, field):
    path = tmp_path / "bad.toml"
    path.write_text(f"[campaign]\n{settings}\n{WU_GRID}{extra}\n")
    with pytest.raises(InputError, match=r"bad\.toml") as error:
        parse_spec(path)
    assert field in str(error.value) and "\n" not in str(error.value)
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_wu_experiment_needs_an_existing_config(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(WU_GRID.replace('config = ["hierarchy"]\n', ""))
    with pytest.raises(InputError, match=r"grid\[0\]\.config: scenario wu_experiment1 needs the robot's hierarchy"):
        parse_spec(path)
    path.write_text(WU_GRID.replace('"hierarchy"', '"hierarchies"'))
    with pytest.raises(InputError, match=r"grid\[0\]\.config: no file .*hierarchies\.toml"):
        parse_spec(path)


@pytest.mark.slow
def test_wu_campaign_rows_equal_the_reproductions_experiment1(tmp_path):
    """Two builds (pdmt exact, pdmt with the arm links × U[0.8, 1.2] of seed 1), 0.5 s runs,
    serially; against :func:`symosc.reproduce.wu.experiment1` on the same generated folders."""
    duration, law = 0.5, "pdmt"
    path = tmp_path / "wu.toml"
    path.write_text(f"[campaign]\nduration = {duration}\nmetrics = {LEVELS + ['sigma_min_J', 'diverged', 'max_abs_tau']}\n"
                    f"{WU_GRID}\n{WU_GRID}mass_links = ['arms']\nmass_error = [0.2]\nmass_seed = [1]\n")
    spec = parse_spec(path)
    run = run_campaign(spec, tmp_path / "out", workers=0, say=lambda line: None)
    rows = {(r["mass_error"], r["mass_seed"]): r for r in read_results(run.path, spec).to_pylist()}
    assert run.failed == 0 and set(rows) == {(0.0, 0), (0.2, 1)}

    robot = wu.hierarchy_robot()
    models = {(None, 0): robot, (0.2, 1): wu.arm_perturbation(robot, 0.2, 1)}
    folders = {(e, s, law): controller_folder(m, law, sim_cache_dir() / m.name / law) for (e, s), m in models.items()}
    results, _ = wu.experiment1(robot, (law,), folders, duration, (0.2,), (1,))
    worst = 0.0
    for (case, error, seed) in (("nominal", 0.0, 0), ("20%", 0.2, 1)):
        row, expected = rows[error, seed], results[case][law][0]
        folder = folders[None if error == 0 else error, seed, law]
        assert row["spec_sha256"] == json.loads((folder / "meta.json").read_text())["spec_sha256"]
        reference = {wu_metric: expected["rms"][level] for level, wu_metric in
                     ((k, level_metric(k)) for k in expected["rms"])}
        reference |= {"sigma_min_J": expected["sigma_min_J"], "diverged": float(expected["diverged"]),
                      "max_abs_tau": expected["max_abs_tau"]}
        assert set(reference) == set(spec.metrics) and row["verdict"] == "tracked"
        for name, value in reference.items():
            assert row[name] == pytest.approx(value, rel=1e-12, abs=0.0), (case, name)
            worst = max(worst, abs(row[name] - value) / max(abs(value), 1e-300))
    assert 0.0 < rows[0.2, 1]["L1_pos_m"] != rows[0.0, 0]["L1_pos_m"]  # the model error shows
    page = write_report(spec, run.path).read_text()
    assert "Wu Experiment #1 (Tables II/III)" in page and f"{rows[0.0, 0]['L1_pos_m']:.3g}" in page
    for row in rows.values():  # the replay spec reruns the sample's key and seed
        replay = parse_spec(next((tmp_path / "out" / "replay").glob(f"sample-{row['index']:05d}.toml")))
        assert [(s.key, s.seed) for s in replay.samples] == [(row["key"], row["seed"])]
    print(f"largest relative difference to experiment1: {worst:.3g}")
