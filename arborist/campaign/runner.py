"""Running a campaign's cases on Dask: a local cluster of worker processes, or a scheduler.

    result = run_campaign(spec, "runs/campaign-sort", workers=2)       # a LocalCluster
    result = run_campaign(spec, "runs/campaign-sort", scheduler="tcp://10.0.0.5:8786")
    result = run_campaign(spec, "runs/campaign-sort", workers=0)       # in this process

Workers are processes with one thread each (a run holds the GIL, and py_trees' blackboard is
global to a process). Each task is one case as a small dict (mission path, world path, seed,
drawn faults, settings); the worker loads the mission once and keeps it
(arborist.campaign.execute). At most a few cases per worker are in flight, so a campaign of any
size holds little memory on the client; results go to the store as they finish. Cases the
store already has are skipped (resume). Ctrl-C stores what finished, closes the cluster and
re-raises KeyboardInterrupt.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

from arborist.campaign.cases import CampaignSpec, Case
from arborist.campaign.errors import CampaignError, CaseFailedError, require
from arborist.campaign.execute import run_case
from arborist.campaign.result import CampaignResult
from arborist.campaign.store import ResultStore

__all__ = ["default_workers", "local_cluster", "run_campaign"]

IN_FLIGHT_PER_WORKER = 3
"""Cases submitted ahead per worker: enough to keep it busy, few enough to stay small."""


QUIET_DASK = {
    "distributed.worker.profile.enabled": False,  # a stack sample of every thread each 10 ms
    "distributed.admin.tick.interval": "1s",  # event-loop lag check, 20 ms
    "distributed.admin.system-monitor.interval": "2s",  # psutil readings, 500 ms
    "distributed.admin.system-monitor.gil.enabled": False,  # GIL contention sampling
    "distributed.worker.memory.monitor-interval": "1s",  # RSS check against the limit, 100 ms
}
"""Dask settings for a local cluster of campaign workers: housekeeping timers at intervals that
suit tasks of a second or more. They halve the client's CPU time per case (measured: 20-35 ms
a task -> 13-16 ms, 2 workers, tasks of 0.5 s)."""


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


WORKERS_PER_CORE = 4
"""The most local workers per core `--workers` may ask for: each is a process of ~155 MB, and
more than one per core only shares the cores."""


class _Progress:
    """A rich progress bar on stderr: cases done, failures so far, time left."""

    def __init__(self, total: int, done: int, failures: int, enabled: bool):
        self.failures = failures
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.bar = Progress(
            TextColumn("campaign"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("cases, [bold red]{task.fields[failures]}[/] failed"),
            TimeElapsedColumn(),
            TextColumn("left"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
        )
        self.task = self.bar.add_task("cases", total=total, completed=done, failures=failures)
        self.bar.start()

    def advance(self, success: bool) -> None:
        self.failures += not success
        if self.bar is not None:
            self.bar.update(self.task, advance=1, failures=self.failures)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


@contextmanager
def local_cluster(workers: int) -> Iterator[Any]:
    """A Dask LocalCluster of `workers` single-thread worker processes, closed on exit.

    Its workers start without Dask's MALLOC_TRIM_THRESHOLD_=65536 (glibc's own trimming
    instead): trimming the heap on every free costs a simulator run about 10 % more CPU in
    system time (measured on the sort mission), and a case holds little memory. Dask's own
    housekeeping runs less often (QUIET_DASK): on a machine whose every core runs a case, the
    scheduler's and workers' 10-100 ms timers are CPU taken from the cases.
    """
    require("distributed")
    import dask
    from distributed import LocalCluster

    unset = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
    with dask.config.set({**unset, **QUIET_DASK}):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address="127.0.0.1:0",  # any free port: 8787 may be taken
            silence_logs=logging.ERROR,
        )
    with cluster:
        yield cluster


@contextmanager
def _client(workers: int, scheduler: str | None) -> Iterator[tuple[Any, int]]:
    """A Dask client and its worker count; a LocalCluster it started is closed on exit."""
    require("distributed")
    from distributed import Client

    with ExitStack() as stack:
        if scheduler is not None:
            try:
                client = stack.enter_context(Client(scheduler, timeout="10s"))
            except (OSError, TimeoutError) as error:
                raise CampaignError(f"--scheduler {scheduler}: cannot connect ({error})") from None
            count = len(client.scheduler_info().get("workers", {}))
            if count == 0:
                client.wait_for_workers(1, timeout=60)
                count = len(client.scheduler_info().get("workers", {}))
        else:
            cluster = stack.enter_context(local_cluster(workers))
            client = stack.enter_context(Client(cluster))
            count = workers
        yield client, max(1, count)


def _failed(case: Case, where: str, error: Exception) -> CaseFailedError:
    return CaseFailedError(
        f"case {case.index} (seed {case.seed}, world {case.world or '-'}) failed {where}: "
        f"{type(error).__name__}: {error}"
    )


def _in_process(cases: list[Case]) -> Iterator[dict[str, Any]]:
    for case in cases:
        try:
            record = run_case(case.to_dict())
        except CaseFailedError:
            raise
        except Exception as error:  # a bug in the referee, not a failed run
            raise _failed(case, "in this process", error) from error
        yield record


def _on_cluster(cases: list[Case], client: Any, workers: int) -> Iterator[dict[str, Any]]:
    from distributed import as_completed

    pending = iter(cases)
    by_key: dict[str, Case] = {}

    def submit() -> Any:
        case = next(pending, None)
        if case is None:
            return None
        future = client.submit(run_case, case.to_dict(), key=f"case-{case.key}", pure=False)
        by_key[future.key] = case
        return future

    queue = as_completed(
        [f for f in (submit() for _ in range(workers * IN_FLIGHT_PER_WORKER)) if f is not None]
    )
    try:
        for future in queue:
            case = by_key.pop(future.key)
            try:
                record = future.result()
            except CaseFailedError:
                raise
            except Exception as error:  # e.g. the worker lacks a file, or died
                raise _failed(case, "on a worker", error) from error
            following = submit()
            if following is not None:
                queue.add(following)
            yield record
    finally:
        for future in list(queue.futures):
            future.cancel()


def run_campaign(
    spec: CampaignSpec,
    folder: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    on_case: Callable[[dict[str, Any]], None] | None = None,
    flush_rows: int = 64,
) -> CampaignResult:
    """Run every case of `spec` not yet in the store at `folder`; the stored rows.

    workers: local worker processes (default: the cores; 0 runs in this process).
    scheduler: a Dask scheduler address (tcp://HOST:PORT) to use instead of a local cluster.
    progress: show a progress bar on stderr. on_case: called with each finished case's record
    after it is buffered (tests use it to interrupt). CaseFailedError when a case cannot run on
    a worker (e.g. the worker's copy of the mission differs).
    """
    if workers is not None and workers < 0:
        raise CampaignError(f"--workers {workers}: expected 0 (in this process) or more")
    most = WORKERS_PER_CORE * default_workers()
    if scheduler is None and workers is not None and workers > most:
        raise CampaignError(
            f"--workers {workers}: this machine has {default_workers()} cores; at most {most} "
            "local workers (for more, start a cluster and pass --scheduler)"
        )
    workers = default_workers() if workers is None else workers
    cases = spec.cases()
    store = ResultStore(folder, flush_rows=flush_rows)
    store.write_manifest({**spec.describe(), "cases": len(cases)})
    done = store.done_keys()
    todo = [c for c in cases if c.key not in done]
    keys = {c.key for c in cases}
    stored_failures = sum(1 for r in store.rows(keys)[0] if not r["success"])
    bar = _Progress(len(cases), len(cases) - len(todo), stored_failures, progress)
    started = time.perf_counter()
    ran = 0
    try:
        with ExitStack() as stack:
            if todo and (scheduler is not None or workers > 0):
                # no more local workers than cases left: an idle one only costs its start-up
                client, count = stack.enter_context(_client(min(workers, len(todo)), scheduler))
                records = _on_cluster(todo, client, count)
            else:
                records = _in_process(todo)
            for record in records:
                store.add(record)
                ran += 1
                bar.advance(record["case"]["success"])
                if on_case is not None:
                    on_case(record)
    finally:
        store.flush()
        bar.close()
    case_rows, object_rows = store.rows(keys)
    return CampaignResult(
        spec,
        Path(folder),
        case_rows,
        object_rows,
        ran=ran,
        skipped=len(cases) - len(todo),
        wall_s=time.perf_counter() - started,
    )
