"""Running a campaign: serially, on a Dask ``LocalCluster`` or on an existing scheduler.

Generated controllers are built once per distinct (robot, controller, model error) key
(one Dask task each, cached on disk by spec hash); their results (folder, spec hash) come
back to this process and each sample task receives them by value and loads the library in
its own process. A sample that raises is a row with its error; a sample whose worker dies
is retried elsewhere by Dask up to ``max_failures`` times.

Dask counts a worker's death against every task assigned to it
(``Scheduler.remove_worker`` increments ``suspicious`` for each task in
``WorkerState.processing``, including one that finished but whose report was still in the
worker's batched stream), so a sample beside a crashing one could be failed with it. Hence
at most as many tasks are in flight as the running workers have threads, and a task whose
workers died ``max_failures`` times runs once more alone, after the others: only if it
kills its workers then too is it recorded failed. Rows are written as they arrive, and
``resume`` skips the samples already written.
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from symosc.campaign import results
from symosc.campaign.sample import Settings, build, run_sample
from symosc.campaign.spec import CampaignSpec
from symosc.errors import InputError


#: Sample tasks in flight per worker thread: a second one waits on the worker while the first
#: runs, so no worker idles for a round trip between samples. A sample queued beside one that
#: kills its worker is counted suspicious by Dask, but it runs again alone before it is recorded.
IN_FLIGHT_PER_THREAD = 2
#: Dask settings of the LocalCluster's workers: their periodic timers (profiler every 10 ms,
#: event-loop tick every 20 ms, memory monitor every 100 ms) each wake a process that then
#: preempts a closed loop when the cores are all busy.
QUIET_WORKERS = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.worker.memory.monitor-interval": "1s", "distributed.admin.system-monitor.interval": "2s"}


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
    """``done / failed / ETA``: a bar rewritten in place on a terminal, else a line every 10 %.

    On a terminal: ``symosc: [#####...............] 120/200 done, 3 failed, ETA 41 s``, ending
    with a newline once every sample is done.
    """

    WIDTH = 30  # characters of the bar

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.failed, self.start = total, 0, 0, time.monotonic()
        self.stream = sys.stderr if stream is None else stream

    def text(self) -> str:
        """The counts and the ETA (s, from the mean time per finished sample so far)."""
        elapsed = time.monotonic() - self.start
        eta = elapsed / max(1, self.done) * (self.total - self.done)
        return f"{self.done}/{self.total} done, {self.failed} failed, ETA {eta:.0f} s"

    def bar(self) -> str:
        """``[###...]``: one ``#`` per 1/WIDTH of the samples done."""
        filled = self.WIDTH * self.done // max(1, self.total)
        return "[" + "#" * filled + "." * (self.WIDTH - filled) + "]"

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += row["status"] != "ok"
        last = self.done == self.total
        if self.stream.isatty():
            print(f"\rsymosc: {self.bar()} {self.text()}\033[K", end="\n" if last else "", file=self.stream,
                  flush=True)
        elif last or self.done % max(1, self.total // 10) == 0:
            print(f"symosc: campaign {self.text()}", file=self.stream, flush=True)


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

    if scheduler is not None:  # its max_failures is that scheduler's own allowed-failures setting
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError, ValueError) as error:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({error})") from None
    # Read once, when the scheduler and the nannies start (the spawned workers inherit it);
    # scoped so that the caller's Dask configuration is left as it was.
    with dask.config.set({"distributed.scheduler.allowed-failures": max_failures - 1, **QUIET_WORKERS}):
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address="127.0.0.1:0", host="127.0.0.1")
    return Client(cluster), cluster


def _slots(client) -> int:
    """:data:`IN_FLIGHT_PER_THREAD` × the threads of the workers running now (at least 1: a
    task can wait for a worker)."""
    return max(1, IN_FLIGHT_PER_THREAD * sum(client.nthreads().values()))


def _drain(client, queue: deque, limit: Callable[[], int], done: Callable) -> None:
    """Submit ``queue``'s (item, function, args) with at most ``limit()`` in flight; call
    ``done(item, value, error, queue)`` as each finishes (``error``: why its workers died;
    ``done`` may append to ``queue``)."""
    from distributed import wait

    flight: dict = {}  # future -> item
    while queue or flight:
        slots = limit()
        while queue and len(flight) < slots:
            item, function, args = queue.popleft()
            flight[client.submit(function, *args, pure=False)] = item
        try:
            finished = wait(list(flight), timeout=1.0, return_when="FIRST_COMPLETED").done
        except TimeoutError:  # none finished: count the workers again (a restarted one may be back)
            continue
        for future in finished:
            try:
                value, error = future.result(), None
            except Exception as died:  # noqa: BLE001 - its workers died max_failures times
                value, error = None, f"{type(died).__name__}: {died}"
            future.release()
            done(flight.pop(future), value, error, queue)


def _run_dask(spec, settings, pending, runner, emit, scheduler, workers, say) -> str | None:
    client, cluster = _client(scheduler, workers, spec.max_failures)
    try:
        say(f"dashboard {client.dashboard_link}")
        samples_of: dict[tuple, list] = {}
        for sample in pending:
            samples_of.setdefault(sample.build_key(), []).append(sample)
        tasks = {key: (key, _safe_build, (key,)) for key in samples_of}  # item -> (item, function, args)
        suspects = deque()

        def done(item, value, error, queue, alone=False):
            if error is not None and not alone:  # maybe only queued beside the crash: again, alone
                suspects.append(tasks[item])
            elif isinstance(item, tuple):  # a build: its samples can go
                built = value or (None, None, error)
                for s in samples_of[item]:
                    tasks[s] = (s, _unpack_run, (runner, settings, s, built))
                    queue.append(tasks[s])
            else:
                emit(value if error is None else run_failed(settings, item, error))

        _drain(client, deque(tasks.values()), lambda: _slots(client), done)
        _drain(client, suspects, lambda: 1, lambda *args: done(*args, alone=True))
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
