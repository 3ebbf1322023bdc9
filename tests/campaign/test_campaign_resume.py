"""A campaign killed mid-run resumes without redoing its finished samples and ends with the
table of an uninterrupted run; the CSV format holds the same table; the report's replay
command reruns a sample to the same numbers."""

from __future__ import annotations

import html
import json
import os
import shlex
import signal
import subprocess
import sys
import time

import pytest

from campaign_helpers import ROOT, SMOKE, write_spec
from symosc.campaign import parse_spec, run_campaign
from symosc.campaign.results import read_results
from symosc.cli import main


def test_resume_after_a_kill_skips_finished_samples(tmp_path):
    spec_path = write_spec(tmp_path / "spec.toml", [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.05, 1.1, 1.2])
    spec = parse_spec(spec_path)
    out = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "symosc.cli", "campaign", str(spec_path), "--out", str(out),
                                "--workers", "0"], cwd=ROOT, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list((out / "parts").glob("part-*")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=30)
    written = read_results_so_far(out, spec)
    assert 0 < len(written) < len(spec.samples) == 40 and not (out / "results.parquet").exists()

    run = run_campaign(spec, out, workers=0, resume=True)
    assert (run.skipped, run.ran) == (len(written), 40 - len(written))
    fresh = run_campaign(spec, tmp_path / "fresh", workers=0)
    table = read_results(run.path, spec)
    assert table.equals(read_results(fresh.path, spec))
    assert sorted(table.column("key").to_pylist()) == sorted(s.key for s in spec.samples)
    again = run_campaign(spec, out, workers=0, resume=True)
    assert (again.ran, again.skipped) == (0, 40)


def read_results_so_far(out, spec):
    from symosc.campaign.results import read_parts

    return read_parts(out, spec).to_pylist()


@pytest.fixture(scope="module")
def csv_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("csv")
    assert main(["campaign", str(SMOKE), "--out", str(out), "--workers", "0", "--format", "csv"]) == 0
    return out


def test_csv_table_equals_the_parquet_table(csv_run, tmp_path):
    spec = parse_spec(SMOKE)
    parquet = run_campaign(spec, tmp_path, workers=0)
    assert read_results(csv_run / "results.csv", spec).equals(read_results(parquet.path, spec))


def test_report_replay_commands_rerun_the_samples(csv_run, tmp_path):
    """Each worst sample's `symosc simulate ...` command gives the row's torque, error and divergence."""
    spec = parse_spec(SMOKE)
    text = (csv_run / "report.html").read_text()
    assert text.count("data:image/png;base64,") == 3 and "8/8 agree" in text  # 2 maps + distribution
    rows = {r["index"]: r for r in read_results(csv_run / "results.csv", spec).to_pylist()}
    commands = [shlex.split(html.unescape(c.split("</code>")[0])) for c in text.split("<code>")[1:]]
    assert len(commands) == 8 and sum("--mass-scale" in words for words in commands) == 4
    for words in commands:
        assert words[:2] == ["symosc", "simulate"] and "--gain" in words and "--no-effort-limits" in words
        row = rows[int(words[words.index("--scenario") + 1].rsplit("-", 1)[1].split(".")[0])]
        code = main([*words[1:], "--json", str(tmp_path / "run.json")])
        metrics = json.loads((tmp_path / "run.json").read_text())
        assert code == int(metrics["diverged"]) and (row["verdict"] == "diverged") >= metrics["diverged"]
        assert metrics["max_abs_tau"] == row["max_abs_tau"]
        assert metrics["tasks"][0]["rms_pos_m"] == row["rms_pos_m"]
