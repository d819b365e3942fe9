"""A local process pool whose workers die with their parent, and that survives a worker's death.

`run_in_pool` runs ``fn`` on each item in ``jobs`` worker processes and yields ``(item, result)``
as the items finish. Three faults a long study meets are handled here:

* The runner is killed (``kill -9 PID``): workers are forked by a *fork server*, a fresh
  interpreter the runner starts (``multiprocessing`` "forkserver", with the task's module
  imported once), so they inherit no file descriptor of the runner: neither the study's run
  lock nor its catalog. The fork server dies with the runner (`study.pool_guard`); every
  worker asked the kernel for SIGKILL when the fork server dies (``prctl(PR_SET_PDEATHSIG)``,
  Linux) and also watches both processes itself, so no worker outlives the run.
* The runner is stopped (SIGTERM, Ctrl-C): the workers ignore SIGINT (the runner decides), and
  however the iteration ends (exception, interrupt, ``close()``) the workers are killed and
  reaped before `run_in_pool` returns.
* A worker dies (killed alone, a segfault, the OOM killer): the pool breaks
  (``BrokenProcessPool``), a new pool is started, and each item that was in flight is run once
  more, alone, so a second death is that item's own; it then comes back as `WorkerDied`.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Generator, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # multiprocessing and the process pool are imported when a pool starts (issue 13)
    from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1
"""``prctl`` option of Linux: the signal a process receives when its parent thread exits."""

RUNNER_ENV = "PHRI_STUDY_RUNNER_PID"
"""Environment variable naming the runner to the fork server (`study.pool_guard`)."""

PARENT_POLL_S = 0.5
"""How often a worker checks that its parent is still alive [s] (where prctl is unavailable)."""


@dataclass(frozen=True)
class Retrying:
    """A notice, not a result: the item's worker died; the item is run once more, alone."""

    reason: str


@dataclass(frozen=True)
class WorkerDied:
    """The result of an item whose worker process died twice (once, then on its retry alone)."""

    reason: str


def set_parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux only).

    Returns:
        True if the request was accepted.
    """
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    return int(libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)) == 0


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (a dead process not yet reaped)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True  # no /proc: trust kill(0)
    return stat.rsplit(")", 1)[-1].split()[0] != "Z"


def _orphaned(parent_pid: int, runner_pid: int) -> bool:
    return os.getppid() != parent_pid or not pid_alive(runner_pid)


def _watch(parent_pid: int, runner_pid: int) -> None:
    """Exit at once when the fork server or the runner is gone."""
    while not _orphaned(parent_pid, runner_pid):
        time.sleep(PARENT_POLL_S)
    os._exit(70)


def init_worker(runner_pid: int, warm: Callable[[], object] | None = None) -> None:
    """Pool initializer: die with the fork server and the runner; leave Ctrl-C to the runner;
    then run ``warm`` (e.g. `study.warmup.warm_up`: compile kernels before the first item).

    The parent may have died before the death signal was armed: the check right after closes
    that window.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    set_parent_death_signal(signal.SIGKILL)
    if _orphaned(parent, runner_pid):
        os._exit(70)
    threading.Thread(target=_watch, args=(parent, runner_pid), name="runner-watch", daemon=True).start()
    if warm is not None:
        warm()


def new_pool(
    jobs: int, preload: tuple[str, ...] = (), warm: Callable[[], object] | None = None
) -> ProcessPoolExecutor:
    """``jobs`` workers forked by a fork server that imported ``preload`` once; they die with this
    process, hold none of its file descriptors and ignore SIGINT; each runs ``warm`` (picklable)
    before its first item."""
    from concurrent.futures import ProcessPoolExecutor

    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    ctx = _fork_server(preload)
    return ProcessPoolExecutor(
        max_workers=jobs, mp_context=ctx, initializer=init_worker, initargs=(os.getpid(), warm)
    )


def _fork_server(preload: tuple[str, ...]) -> Any:
    """The forkserver context, its preload set to `study.pool_guard` and ``preload`` (used when
    the fork server starts: one fork server serves every pool of a process)."""
    import multiprocessing

    ctx = multiprocessing.get_context("forkserver")
    os.environ[RUNNER_ENV] = str(os.getpid())
    ctx.set_forkserver_preload(["study.pool_guard", *preload])
    return ctx


def stop_fork_server() -> None:
    """Stop this process's fork server, if it has one, at once (SIGKILL: it may be importing its
    preload still; it has forked no worker that is in use). Uses `multiprocessing.forkserver`'s
    own stop, which its tests use (no public one)."""
    from multiprocessing import forkserver

    server = forkserver._forkserver  # type: ignore[attr-defined]
    pid = getattr(server, "_forkserver_pid", None)
    if pid is None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    server._stop()  # type: ignore[attr-defined]


def start_fork_server(preload: tuple[str, ...]) -> None:
    """Start the fork server now, importing ``preload``, while this process goes on (a run's
    own imports and the fork server's then share the two cores; issue 13). The pools created
    later use it; a process that creates none leaves it to exit with itself (`study.pool_guard`)."""
    from multiprocessing import forkserver

    _fork_server(preload)
    forkserver.ensure_running()


def worker_pids(pool: ProcessPoolExecutor) -> list[int]:
    """PIDs of the pool's live worker processes."""
    procs = getattr(pool, "_processes", None) or {}  # no public accessor in concurrent.futures
    return [int(p.pid) for p in list(procs.values()) if p.pid is not None and p.is_alive()]


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's workers (SIGKILL), cancel what is queued and reap every process."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        with contextlib.suppress(Exception):
            p.kill()
    pool.shutdown(wait=True, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(timeout=5.0)


def run_in_pool(
    fn: Callable[[Any], Any],
    items: Iterable[Any],
    jobs: int,
    pool_factory: Callable[[int, tuple[str, ...], Callable[[], object] | None], Any] = new_pool,
    warm: Callable[[], object] | None = None,
    preload: tuple[str, ...] | None = None,
) -> Generator[tuple[Any, Any], None, None]:
    """Run ``fn(item)`` in ``jobs`` workers, at most ``jobs`` in flight; yield (item, result).

    ``items`` is consumed lazily (one more each time an item finishes), so a caller can claim
    each item as it is handed out. An exception raised by ``fn`` is re-raised here; the death of
    a worker is not: each item it took with it yields a `Retrying` notice, is run once more,
    alone, and gives its result or `WorkerDied`. The modules ``preload`` (by default the module
    that defines ``fn``) are imported once, by the fork server (a fork server already running,
    `start_fork_server`, keeps its own). Each worker runs ``warm`` (if given) before its first
    item.
    """
    if preload is None:
        preload = (fn.__module__,) if getattr(fn, "__module__", "__main__") != "__main__" else ()
    it = iter(items)
    retry: deque[Any] = deque()
    flying: dict[Future[Any], tuple[Any, bool]] = {}  # future -> (item, is a retry)
    pool = pool_factory(jobs, preload, warm)
    try:
        while True:
            _hand_out(pool, fn, it, retry, flying, jobs)
            if not flying:
                return
            finished, _ = wait(list(flying), return_when=FIRST_COMPLETED)
            broken = yield from _collect(finished, flying, retry)
            if broken:  # every other item of the broken pool fails too; then start afresh
                rest, _ = wait(list(flying))
                yield from _collect(rest, flying, retry)
                stop_pool(pool)
                pool = pool_factory(jobs, preload, warm)
    finally:
        stop_pool(pool)


def _hand_out(
    pool: Any,
    fn: Callable[[Any], Any],
    it: Iterator[Any],
    retry: deque[Any],
    flying: dict[Future[Any], tuple[Any, bool]],
    jobs: int,
) -> None:
    """Submit work: a retry alone once nothing else runs, else new items up to ``jobs``."""
    if any(again for _, again in flying.values()):
        return  # a retry is running alone
    if retry:
        if not flying:
            again = retry.popleft()
            flying[pool.submit(fn, again)] = (again, True)
        return
    while len(flying) < jobs:
        item = next(it, _END)
        if item is _END:
            return
        flying[pool.submit(fn, item)] = (item, False)


def _collect(
    finished: Iterable[Future[Any]], flying: dict[Future[Any], tuple[Any, bool]], retry: deque[Any]
) -> Generator[tuple[Any, Any], None, bool]:
    """Yield the results of ``finished``; queue items whose worker died. Returns: a worker died."""
    from concurrent.futures.process import BrokenProcessPool  # loaded with the pool (new_pool)

    broken = False
    for fut in finished:
        item, was_retry = flying.pop(fut)
        try:
            result = fut.result()
        except BrokenProcessPool as exc:
            broken = True
            if was_retry:
                yield item, WorkerDied(f"its worker process died, twice ({exc})")
            else:
                retry.append(item)
                yield item, Retrying(f"its worker process died ({exc})")
            continue
        yield item, result
    return broken


_END = object()


__all__ = [
    "Retrying",
    "WorkerDied",
    "init_worker",
    "new_pool",
    "pid_alive",
    "run_in_pool",
    "start_fork_server",
    "stop_fork_server",
    "stop_pool",
    "worker_pids",
]
