"""Where a study's trials run: a local process pool, or a Dask distributed cluster.

Both executors take picklable work items and give back ``(item, result)`` pairs as the trials
finish. The catalog stays with the coordinating process (the caller), which claims each trial
before submitting it and records its result as it arrives; trial logs are written by the workers
straight into the study folder (shared storage for a real cluster). Every trial is seeded from
the study seed and its id, so the results do not depend on the executor or on the order in which
trials finish.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from study.pool import run_in_pool
from study.run_libraries import WORKER_PRELOAD


class Executor(Protocol):
    """Runs ``fn`` on each item, yielding (item, result) as they complete.

    A result may also be a `study.pool.Retrying` notice (the item runs again) or a
    `study.pool.WorkerDied` (its process died twice). Closing the iterator stops the work.
    """

    def run(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]: ...


class InlineExecutor:
    """In this process, one trial after another (``--jobs 1``)."""

    def run(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        for item in items:
            yield item, fn(item)


class LocalExecutor:
    """A pool of ``jobs`` worker processes on this machine; at most ``jobs`` trials in flight.

    The workers die with the coordinator (even by ``kill -9``) and hold none of its files
    (`study.pool`); a trial whose worker dies yields a `study.pool.Retrying` notice, is run
    once more, alone, and then yields its result or `study.pool.WorkerDied`.
    """

    def __init__(self, jobs: int) -> None:
        if jobs < 1:
            raise ValueError(f"jobs must be >= 1, got {jobs}")
        self.jobs = jobs

    def run(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        # the fork server prepares the workers for trials once (study.worker_preload)
        yield from run_in_pool(fn, items, self.jobs, preload=(WORKER_PRELOAD, fn.__module__))


class DaskExecutor:
    """A Dask distributed cluster at ``address`` (``tcp://host:8786``), or a given client."""

    def __init__(self, address: str | None = None, client: Any = None, in_flight: int = 8) -> None:
        from distributed import Client

        self.client = client if client is not None else Client(address)
        self.in_flight = in_flight

    def run(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        from distributed import as_completed

        pending: dict[Any, Any] = {}
        it = iter(items)
        for item in it:
            pending[self.client.submit(fn, item, pure=False)] = item
            if len(pending) >= self.in_flight:
                break
        done = as_completed(list(pending))
        try:
            for fut in done:
                item = pending.pop(fut)
                yield item, fut.result()
                nxt = next(it, None)
                if nxt is not None:
                    new = self.client.submit(fn, nxt, pure=False)
                    pending[new] = nxt
                    done.add(new)
        finally:  # stopped early: what has not started on the cluster is cancelled
            if pending:
                self.client.cancel(list(pending))
