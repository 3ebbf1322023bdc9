"""The same campaign serially, on a 2-worker LocalCluster and on a scheduler plus two
workers started with ``dask scheduler`` / ``dask worker``: identical result tables; the
verdicts agree with the discrete-time prediction (Vuong eq. 24); a raising sample and a
worker killed mid-run are recorded while the rest finish."""

from __future__ import annotations

import cloudpickle
import pytest

import campaign_helpers
from campaign_helpers import DOOMED, SMOKE, DaskProcesses, killing_runner, write_spec
from symosc.campaign import parse_spec, run_campaign
from symosc.campaign.report import agrees
from symosc.campaign.results import read_results

cloudpickle.register_pickle_by_value(campaign_helpers)  # workers need not import the tests


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    spec = parse_spec(SMOKE)
    run = run_campaign(spec, tmp_path_factory.mktemp("serial"), workers=0)
    return spec, read_results(run.path, spec)


def test_serial_verdicts_match_the_prediction(serial):
    """w = 0.5 w_max(λ) converges, 1.1 w_max(λ) diverges, for λ = 1 and 1.2 in joint and task space."""
    spec, table = serial
    rows = table.to_pylist()
    assert len(rows) == len(spec.samples) == 8
    assert all(r["status"] == "ok" and agrees(r) for r in rows)
    assert {r["verdict"] for r in rows if r["w_ratio"] == 0.5} == {"stable"}
    assert {r["verdict"] for r in rows if r["w_ratio"] == 1.1} == {"diverged"}
    assert all(len(r["library_sha256"]) == 64 and len(r["spec_sha256"]) == 64 for r in rows)
    assert len({r["seed"] for r in rows}) == 8


def test_local_cluster_gives_the_serial_table(serial, tmp_path):
    spec, table = serial
    run = run_campaign(spec, tmp_path, workers=2)
    assert run.dashboard.startswith("http://127.0.0.1:")
    assert read_results(run.path, spec).equals(table)


def test_dask_scheduler_and_worker_processes_give_the_serial_table(serial, tmp_path):
    spec, table = serial
    cluster = DaskProcesses(2, tmp_path)
    try:
        run = run_campaign(spec, tmp_path / "out", scheduler=cluster.address)
    finally:
        cluster.close()
    assert read_results(run.path, spec).equals(table)


def test_raising_sample_and_killed_worker_are_recorded(tmp_path):
    """adm_pd on arm1 raises (arm1 has no [admittance] table); the worker running DOOMED
    dies each time (SIGKILL): Dask retries it on another worker, max_failures times, then
    it is recorded failed; every other sample finishes with its normal result."""
    spec = parse_spec(write_spec(tmp_path / "spec.toml", [0.5, 1.1], extra_grid="""
[[grid]]
robot = ["arm1"]
controller = ["adm_pd"]
scenario = ["step"]
"""))
    run = run_campaign(spec, tmp_path / "out", workers=2, runner=killing_runner)
    rows = {r["key"]: r for r in read_results(run.path, spec).to_pylist()}
    assert len(rows) == len(spec.samples) == 9 and run.failed == 2
    assert rows[DOOMED]["status"] == "error" and "KilledWorker" in rows[DOOMED]["error"]
    raising = rows["robot=arm1 controller=adm_pd scenario=step"]
    assert raising["status"] == "error" and "[admittance]" in raising["error"]
    others = [r for k, r in rows.items() if k not in (DOOMED, raising["key"])]
    assert len(others) == 7 and all(r["status"] == "ok" and agrees(r) for r in others)
