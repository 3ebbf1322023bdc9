"""The same campaign serially, on a 2-worker LocalCluster and on a scheduler plus two
workers started with ``dask scheduler`` / ``dask worker``: identical result tables; the
verdicts agree with the discrete-time prediction (Vuong eq. 24); a raising sample and a
worker killed mid-run are recorded while the rest finish, and a crashing sample fails no
other sample; the progress bar on a terminal."""

from __future__ import annotations

import io

import cloudpickle
import pytest

import campaign_helpers
from campaign_helpers import DOOMED, RAISING, RAISING_GRID, SMOKE, DaskProcesses, killing_runner, write_spec
from symosc.campaign import parse_spec, run_campaign
from symosc.campaign.engine import Progress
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
    spec = parse_spec(write_spec(tmp_path / "spec.toml", [0.5, 1.1], extra_grid=RAISING_GRID))
    run = run_campaign(spec, tmp_path / "out", workers=2, runner=killing_runner)
    rows = {r["key"]: r for r in read_results(run.path, spec).to_pylist()}
    assert len(rows) == len(spec.samples) == 9 and run.failed == 2
    assert rows[DOOMED]["status"] == "error" and "KilledWorker" in rows[DOOMED]["error"]
    raising = rows[RAISING]
    assert raising["status"] == "error" and "[admittance]" in raising["error"]
    others = [r for k, r in rows.items() if k not in (DOOMED, raising["key"])]
    assert len(others) == 7 and all(r["status"] == "ok" and agrees(r) for r in others)


def test_a_crashing_sample_fails_no_other(tmp_path):
    """DOOMED, the second of 41 samples over 5 builds, kills its worker every time. Dask
    counts each death against every task assigned to that worker, so with all samples
    submitted at once the samples queued behind DOOMED were failed with it. Only DOOMED and
    the raising sample fail, and every other row is bit for bit the serial one."""
    w_ratios = [1.1, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.05]
    spec = parse_spec(write_spec(tmp_path / "spec.toml", w_ratios, ("ct_task", "ct_joint"), RAISING_GRID))
    assert [s.key for s in spec.samples].index(DOOMED) == 1 and len(spec.samples) == 41
    run = run_campaign(spec, tmp_path / "dask", workers=2, runner=killing_runner)
    rows = {r["key"]: r for r in read_results(run.path, spec).to_pylist()}
    serial = {r["key"]: r for r in read_results(run_campaign(spec, tmp_path / "serial", workers=0).path,
                                                 spec).to_pylist()}
    failed = sorted(k for k, r in rows.items() if r["status"] != "ok")
    assert failed == sorted([DOOMED, RAISING]) and run.failed == 2
    assert "KilledWorker" in rows[DOOMED]["error"] and serial[DOOMED]["status"] == "ok"
    assert all(rows[k] == serial[k] for k in rows if k != DOOMED)


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_terminal_and_lines_elsewhere():
    """On a terminal: one bar rewritten in place (\\r), done / failed / ETA, a newline at the
    end; elsewhere a plain line every 10 % of the samples."""
    tty, log = Terminal(), io.StringIO()
    bar, lines = Progress(4, stream=tty), Progress(20, stream=log)
    for status in ["ok", "error", "ok", "ok"]:
        bar.update({"status": status})
    frames = tty.getvalue().split("\r")[1:]
    assert len(frames) == 4 and tty.getvalue().endswith("\n") and tty.getvalue().count("\n") == 1
    assert frames[1].startswith("symosc: [" + "#" * 15 + "." * 15 + "] 2/4 done, 1 failed, ETA ")
    assert frames[3].startswith("symosc: [" + "#" * 30 + "] 4/4 done, 1 failed, ETA 0 s")
    for i in range(20):
        lines.update({"status": "error" if i == 3 else "ok"})
    printed = log.getvalue().splitlines()
    assert len(printed) == 10 and "\r" not in log.getvalue() and "[" not in log.getvalue()
    assert printed[0].startswith("symosc: campaign 2/20 done, 0 failed, ETA ")
    assert printed[-1] == "symosc: campaign 20/20 done, 1 failed, ETA 0 s"
