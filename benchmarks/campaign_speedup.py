"""Speed-up of a 200-sample Fig. 2 sweep (campaigns/vuong_fig2_sweep.toml) on a 2-worker
LocalCluster against a serial run, the engine's per-sample overhead, and where the
2-worker engine time goes.

- serial: ``run_campaign(workers=0)`` in this process;
- 2 workers: ``run_campaign(workers=2)``, LocalCluster start-up included and also timed alone;
- per-sample overhead: the same samples with a runner that only returns the row
  (no closed loop), serial and on 2 workers, divided by the number of samples;
- compute: the mean of ``run_sample`` called directly (the closed loop itself);
- breakdown of the 2-worker engine: cluster start, worker imports (symosc, Pinocchio,
  CasADi, MuJoCo: once per worker process), the builds as Dask tasks, the empty sample
  tasks through the engine's in-flight loop (at most one task per worker thread), the same
  tasks submitted all at once (what the in-flight limit costs), the closed-loop samples
  again with the time the workers spent computing them (Dask's task stream), a no-op
  task's round trip, and the pickled size of one sample task;
- control: the same closed loops split over two plain processes without Dask, with each
  one's compute time: the speed-up the machine allows while it is shared.

Not a test: prints a table; a full run (all samples) writes
``benchmarks/results/campaign_speedup.md``.
Run: ``python benchmarks/campaign_speedup.py [--samples N]`` (N: the first N samples only).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from collections import deque
from pathlib import Path

import cloudpickle

from symosc.campaign import engine, parse_spec, run_campaign
from symosc.campaign.results import read_results
from symosc.campaign.sample import Settings, build, run_sample

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "campaigns" / "vuong_fig2_sweep.toml"


def empty_runner(settings, sample, folder, sha, error):
    """The row of a sample without its closed loop: what the engine costs by itself."""
    return run_sample(settings, sample, None, None, build_error="not run (overhead benchmark)")


def noop(index: int) -> int:
    """A task that does nothing: Dask's own round trip."""
    return index


def import_symosc() -> None:
    """What a worker imports before its first sample."""
    import symosc.campaign.sample  # noqa: F401


def closed_loops(settings, samples, built) -> float:
    """Seconds this process takes for ``samples``' closed loops (run_sample called directly)."""
    start = time.perf_counter()
    for sample in samples:
        run_sample(settings, sample, *built[sample.build_key()])
    return time.perf_counter() - start


def two_processes(settings, samples, built) -> tuple[float, float]:
    """Wall time and summed compute of the closed loops split over two plain processes
    (no Dask): the speed-up the machine allows at the moment."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        list(pool.map(closed_loops, [settings] * 2, [samples[:2], samples[:2]], [built] * 2))  # imports, warm
        start = time.perf_counter()
        halves = list(pool.map(closed_loops, [settings] * 2, [samples[0::2], samples[1::2]], [built] * 2))
        return time.perf_counter() - start, sum(halves)


def timed(function) -> tuple[float, object]:
    start = time.perf_counter()
    value = function()
    return time.perf_counter() - start, value


def breakdown(spec, settings) -> list[tuple[str, float, int | None]]:
    """(phase, wall s, tasks) of the 2-worker engine, phase by phase, on one LocalCluster."""
    from distributed import as_completed, get_task_stream

    start, (client, cluster) = timed(lambda: engine._client(None, 2, spec.max_failures))
    try:
        warm, _ = timed(lambda: client.run(import_symosc))
        keys = sorted({s.build_key() for s in spec.samples})
        built: dict = {}

        def drain(items):
            return timed(lambda: engine._drain(client, deque(items), lambda: engine._slots(client),
                                               lambda item, value, error, queue: built.setdefault(item, value)))

        builds, _ = drain((key, engine._safe_build, (key,)) for key in keys)
        tasks = [(s, engine._unpack_run, (empty_runner, settings, s, built[s.build_key()])) for s in spec.samples]
        flight, _ = drain(tasks)

        def all_at_once():
            futures = [client.submit(function, *args, pure=False) for _, function, args in tasks]
            for future in as_completed(futures):
                future.result()
                future.release()

        at_once, _ = timed(all_at_once)
        loops = [(s, engine._unpack_run, (run_sample, settings, s, built[s.build_key()])) for s in spec.samples]
        with get_task_stream(client) as stream:
            closed, _ = drain(loops)
        busy = sum(x["stop"] - x["start"] for task in stream.data for x in task["startstops"]
                   if x["action"] == "compute")
        n = len(spec.samples)
        trip, _ = timed(lambda: [client.submit(noop, i, pure=False).result() for i in range(n)])
        slots, _ = timed(lambda: [engine._slots(client) for _ in range(n)])
    finally:
        client.close()
        close, _ = timed(cluster.close)
    size = len(cloudpickle.dumps(tasks[0][2]))
    return [("LocalCluster + Client start (2 workers)", start, None),
            ("importing symosc.campaign.sample on both workers (spawned workers re-import the main module: "
             "mostly paid in the start above)", warm, None),
            (f"builds of the {len(keys)} keys as Dask tasks (cache warm)", builds, len(keys)),
            (f"empty sample tasks, engine's in-flight loop (<= {engine.IN_FLIGHT_PER_THREAD} per worker thread)", flight, n),
            ("the same tasks submitted all at once (as_completed)", at_once, n),
            ("closed-loop sample tasks, engine's in-flight loop", closed, n),
            (f"  of which computing in the workers (sum over both; {busy / (2 * closed):.0%} of 2 x wall)", busy, n),
            ("no-op task round trip, one at a time (submit + result)", trip, n),
            ("client.nthreads() (the in-flight limit's scheduler call)", slots, n),
            ("LocalCluster close", close, None),
            (f"pickled sample task (runner, settings, sample, build): {size} bytes", 0.0, None)]


def table(rows) -> list[str]:
    lines = ["| run | wall (s) | per sample (ms) |", "|---|---:|---:|"]
    return lines + [f"| {name} | {wall:.2f} | {'' if per is None else f'{1e3 * per:.1f}'} |"
                    for name, wall, per in rows]


def main(samples: int | None = None) -> None:
    spec = parse_spec(SPEC)
    if samples is not None:
        spec = dataclasses.replace(spec, samples=spec.samples[:samples])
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
        phases = breakdown(spec, settings)
        plain, plain_busy = two_processes(settings, spec.samples, built)
    load = os.getloadavg()[0]
    rows = [("closed loops called directly (sum)", direct, direct / n),
            ("campaign, serial", serial, serial / n),
            ("campaign, 2-worker LocalCluster", parallel, parallel / n),
            (f"controller builds, {len(keys)} keys (cache warm: regeneration, no compile)", build_time, None),
            ("LocalCluster start-up + close (2 workers)", start, None),
            ("engine only (no closed loop), serial", empty_serial, empty_serial / n),
            ("engine only (no closed loop), 2 workers", empty_two, empty_two / n)]
    phases += [("control: the closed loops split over 2 plain processes (no Dask)", plain, n),
               (f"  of which computing (sum over both; {plain_busy / (2 * plain):.0%} of 2 x wall)", plain_busy, n)]
    phase_rows = [(name, wall, None if count is None else wall / count) for name, wall, count in phases]
    text = f"""# Campaign engine: speed-up and overhead

{n} samples of `campaigns/vuong_fig2_sweep.toml` (arm1, ct_joint and ct_task, 4 s step runs at
T = 5 ms, RK4 at 0.5 ms: 8000 physics steps each), controllers already built (cache warm),
on {os.cpu_count()} cores shared with other work (1-min load average at the end: {load:.1f}).

{chr(10).join(table(rows))}

Speed-up, 2 workers vs serial: **{serial / parallel:.2f}×** (start-up included;
{serial / max(parallel - start, 1e-9):.2f}× without it). Engine overhead per sample: serial
{1e3 * (serial - direct) / n:.1f} ms (campaign minus direct calls; the {len(keys)} builds alone
{1e3 * build_time / n:.1f} ms), on 2 workers {1e3 * max(empty_two - start, 0.0) / n:.1f} ms per
sample with no closed loop, start-up excluded.
Tables of the serial and the 2-worker runs identical: {same}.

Where the 2-worker time goes (one more LocalCluster, phase by phase; "per sample" = per task):

{chr(10).join(table(phase_rows))}

Reproduce: `python benchmarks/campaign_speedup.py{'' if samples is None else f' --samples {samples}'}`
({sys.version.split()[0]}).
"""
    print(text)
    if samples is None:
        (ROOT / "benchmarks" / "results" / "campaign_speedup.md").write_text(text)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=None, help="run only the first N samples (profiling)")
    main(parser.parse_args().samples)
