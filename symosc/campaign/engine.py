"""Running a campaign: serially, on a Dask ``LocalCluster`` or on an existing scheduler.

Generated controllers are built once per distinct (robot, controller, model error) key
(one Dask task each, cached on disk by spec hash); each sample task receives the folder
and spec hash and loads the library in its own process. A sample that raises is a row
with its error; a sample whose worker dies is retried elsewhere by Dask up to
``max_failures`` times, then recorded failed. Rows are written as they arrive, and
``resume`` skips the samples already written.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from symosc.campaign import results
from symosc.campaign.sample import Settings, build, run_sample
from symosc.campaign.spec import CampaignSpec
from symosc.errors import InputError


@dataclass(frozen=True)
class CampaignRun:
    """Outcome of :func:`run_campaign`: the results file and what this run did."""

    path: Path
    total: int
    ran: int
    skipped: int
    failed: int
    dashboard: str | None


class Progress:
    """The ``done / failed / ETA`` line, rewritten in place on a terminal."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.failed, self.start, self.stream = total, 0, 0, time.monotonic(), stream

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += row["status"] != "ok"
        elapsed = time.monotonic() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        line = f"symosc: campaign {self.done}/{self.total} done, {self.failed} failed, ETA {eta:.0f} s"
        if self.stream.isatty():
            print("\r" + line, end="\n" if self.done == self.total else "", file=self.stream, flush=True)
        elif self.done == self.total or self.done % max(1, self.total // 10) == 0:
            print(line, file=self.stream, flush=True)


def _builds(pending) -> dict:
    return {s.build_key(): None for s in pending}


def _safe_build(key: tuple) -> tuple[str | None, str | None, str | None]:
    """(folder, spec hash, None) or (None, None, error) for one build key."""
    try:
        return (*build(*key), None)
    except Exception as error:  # noqa: BLE001 - recorded on every sample of the key
        return None, None, f"{type(error).__name__}: {error}".replace("\n", " ")


def _run_serial(spec, settings, pending, runner, emit) -> None:
    built = {key: _safe_build(key) for key in _builds(pending)}
    for sample in pending:
        folder, sha, error = built[sample.build_key()]
        emit(runner(settings, sample, folder, sha, error))


def _client(scheduler: str | None, workers: int | None, max_failures: int):
    import dask
    from distributed import Client, LocalCluster

    dask.config.set({"distributed.scheduler.allowed-failures": max_failures - 1})
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError, ValueError) as error:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({error})") from None
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address="127.0.0.1:0", host="127.0.0.1")
    return Client(cluster), cluster


def _run_dask(spec, settings, pending, runner, emit, scheduler, workers, say) -> str | None:
    from distributed import as_completed

    client, cluster = _client(scheduler, workers, spec.max_failures)
    try:
        say(f"dashboard {client.dashboard_link}")
        builds = {key: client.submit(_safe_build, key, pure=False) for key in _builds(pending)}
        futures = {client.submit(_unpack_run, runner, settings, s, builds[s.build_key()], pure=False): s
                   for s in pending}
        for future in as_completed(futures):
            sample = futures[future]
            try:
                row = future.result()
            except Exception as error:  # noqa: BLE001 - a worker died max_failures times
                row = run_failed(settings, sample, f"{type(error).__name__}: {error}")
            emit(row)
            future.release()
        return client.dashboard_link
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _unpack_run(runner, settings, sample, built) -> dict:
    folder, sha, error = built
    return runner(settings, sample, folder, sha, error)


def run_failed(settings: Settings, sample, error: str) -> dict:
    """The row of a sample that could not run (its error, no metrics)."""
    return run_sample(settings, sample, None, None, build_error=error.replace("\n", " "))


def run_campaign(spec: CampaignSpec, out: str | Path, *, scheduler: str | None = None, workers: int | None = None,
                 resume: bool = False, fmt: str = "parquet", runner: Callable = run_sample,
                 say: Callable[[str], None] = lambda line: print(f"symosc: {line}", file=sys.stderr)) -> CampaignRun:
    """Run every sample of ``spec`` not yet written to ``out``; write the results table.

    Args:
        spec: the parsed campaign.
        out: output folder (``parts/``, ``results.<fmt>``).
        scheduler: address of an existing Dask scheduler (``tcp://host:port``).
        workers: LocalCluster workers (default: one per core); 0 runs serially in this process.
        resume: keep the rows already in ``out`` and run only the others.
        fmt: ``parquet`` or ``csv``.
        runner: the per-sample function (default :func:`~symosc.campaign.sample.run_sample`).
        say: where the dashboard address goes.

    Raises:
        InputError: bad format, ``out`` holding results without ``resume``, unreachable scheduler.
    """
    if fmt not in results.FORMATS:
        raise InputError(f"--format: expected one of {', '.join(results.FORMATS)}, got '{fmt}'")
    out = Path(out)
    if (out / "parts").is_dir() and any((out / "parts").iterdir()) and not resume:
        raise InputError(f"{out}: holds results of an earlier run (use --resume, or another --out)")
    done = set(results.read_parts(out, spec).column("key").to_pylist()) if resume else set()
    pending = [s for s in spec.samples if s.key not in done]
    settings = Settings.of(spec)
    writer = results.ResultWriter(out, spec, fmt)
    progress = Progress(len(pending))

    def emit(row):
        writer.add(row)
        progress.update(row)

    dashboard = None
    try:
        if workers == 0 and scheduler is None:
            _run_serial(spec, settings, pending, runner, emit)
        elif pending:
            dashboard = _run_dask(spec, settings, pending, runner, emit, scheduler, workers, say)
    finally:
        writer.flush()
    path = results.finalize(out, spec, fmt)
    return CampaignRun(path, len(spec.samples), len(pending), len(done), progress.failed, dashboard)
