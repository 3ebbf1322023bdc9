"""Speed-up of a 200-sample Fig. 2 sweep (campaigns/vuong_fig2_sweep.toml) on a 2-worker
LocalCluster against a serial run, and the engine's per-sample overhead.

- serial: ``run_campaign(workers=0)`` in this process;
- 2 workers: ``run_campaign(workers=2)``, LocalCluster start-up included and also timed alone;
- per-sample overhead: the same 200 samples with a runner that only returns the row
  (no closed loop), serial and on 2 workers, divided by 200;
- compute: the mean of ``run_sample`` called directly (the closed loop itself).

Not a test: prints a table and writes ``benchmarks/results/campaign_speedup.md``.
Run: ``python benchmarks/campaign_speedup.py``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from symosc.campaign import parse_spec, run_campaign
from symosc.campaign.sample import Settings, build, run_sample
from symosc.campaign.results import read_results

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "campaigns" / "vuong_fig2_sweep.toml"


def empty_runner(settings, sample, folder, sha, error):
    """The row of a sample without its closed loop: what the engine costs by itself."""
    return run_sample(settings, sample, None, None, build_error="not run (overhead benchmark)")


def timed(function) -> tuple[float, object]:
    start = time.perf_counter()
    value = function()
    return time.perf_counter() - start, value


def main() -> None:
    spec = parse_spec(SPEC)
    n = len(spec.samples)
    quiet = lambda line: None  # noqa: E731
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        settings = Settings.of(spec)
        keys = sorted({s.build_key() for s in spec.samples})
        build_time, built = timed(lambda: {key: build(*key) for key in keys})  # warm: no compile
        direct, _ = timed(lambda: [run_sample(settings, s, *built[s.build_key()]) for s in spec.samples])
        serial, a = timed(lambda: run_campaign(spec, out / "serial", workers=0))
        parallel, b = timed(lambda: run_campaign(spec, out / "two", workers=2, say=quiet))
        from distributed import LocalCluster

        start, cluster = timed(lambda: LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                                    dashboard_address="127.0.0.1:0", host="127.0.0.1"))
        cluster.close()
        empty_serial, _ = timed(lambda: run_campaign(spec, out / "e1", workers=0, runner=empty_runner))
        empty_two, _ = timed(lambda: run_campaign(spec, out / "e2", workers=2, runner=empty_runner, say=quiet))
        same = read_results(a.path, spec).equals(read_results(b.path, spec))
    load = os.getloadavg()[0]
    rows = [("closed loops called directly (sum)", direct, direct / n),
            ("campaign, serial", serial, serial / n),
            ("campaign, 2-worker LocalCluster", parallel, parallel / n),
            (f"controller builds, {len(keys)} keys (cache warm: regeneration, no compile)", build_time, None),
            ("LocalCluster start-up + close (2 workers)", start, None),
            ("engine only (no closed loop), serial", empty_serial, empty_serial / n),
            ("engine only (no closed loop), 2 workers", empty_two, empty_two / n)]
    lines = ["| run | wall (s) | per sample (ms) |", "|---|---:|---:|"]
    lines += [f"| {name} | {wall:.2f} | {'' if per is None else f'{1e3 * per:.1f}'} |" for name, wall, per in rows]
    text = f"""# Campaign engine: speed-up and overhead

{n} samples of `campaigns/vuong_fig2_sweep.toml` (arm1, ct_joint and ct_task, 4 s step runs at
T = 5 ms, RK4 at 0.5 ms: 8000 physics steps each), controllers already built (cache warm),
on {os.cpu_count()} cores shared with other work (1-min load average at the end: {load:.1f}).

{chr(10).join(lines)}

Speed-up, 2 workers vs serial: **{serial / parallel:.2f}×** (start-up included;
{serial / max(parallel - start, 1e-9):.2f}× without it). Engine overhead per sample: serial
{1e3 * (serial - direct) / n:.1f} ms (campaign minus direct calls; the {len(keys)} builds alone
{1e3 * build_time / n:.1f} ms), on 2 workers {1e3 * max(empty_two - start, 0.0) / n:.1f} ms per
sample with no closed loop, start-up excluded (the builds run as Dask tasks there, and each
worker imports symosc, Pinocchio and CasADi once).
Tables of the serial and the 2-worker runs identical: {same}.

Reproduce: `python benchmarks/campaign_speedup.py` ({sys.version.split()[0]}).
"""
    print(text)
    (ROOT / "benchmarks" / "results" / "campaign_speedup.md").write_text(text)


if __name__ == "__main__":
    main()
