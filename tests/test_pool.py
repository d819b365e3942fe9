"""The local process pool: workers that die with the runner, a dead worker's items retried once.

References: the kernel (a worker really killed with SIGKILL, its process gone afterwards) and
marker files the tasks write, not the pool's own bookkeeping.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest

from study.pool import Retrying, WorkerDied, run_in_pool

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="SIGKILL, /proc")


def task(item: tuple[str, str]) -> tuple[str, int, int]:
    """Picklable task: ``die-once`` kills its worker the first time, ``die`` every time."""
    name, marker = item
    if name == "die-once" and not Path(marker).exists():
        Path(marker).write_text("died")
        os.kill(os.getpid(), signal.SIGKILL)
    if name == "die":
        os.kill(os.getpid(), signal.SIGKILL)
    if name == "raise":
        raise ZeroDivisionError("from the task")
    time.sleep(0.05)
    return name, os.getpid(), os.getppid()


def test_a_worker_that_died_once_costs_its_items_one_retry_and_the_run_goes_on(tmp_path: Path) -> None:
    marker = str(tmp_path / "marker")
    names = ["a", "die-once", "b", "c", "d"]
    got = list(run_in_pool(task, [(n, marker) for n in names], jobs=2))
    results = {item[0]: r for item, r in got if not isinstance(r, Retrying)}
    retried = [item[0] for item, r in got if isinstance(r, Retrying)]
    assert set(results) == set(names) and len(got) == len(names) + len(retried)  # one result each
    assert Path(marker).read_text() == "died"  # a worker really died ...
    assert "die-once" in retried and len(retried) <= 2  # ... with its item and at most one other
    assert all(isinstance(r, tuple) and r[0] == n for n, r in results.items())  # then every item ran
    workers = {r[1] for r in results.values()}
    assert os.getpid() not in workers  # the items ran in other processes
    time.sleep(0.2)
    assert all(_state(p) in ("gone", "Z") for p in workers)  # no worker outlives the run


def test_an_item_whose_worker_dies_twice_gives_worker_died(tmp_path: Path) -> None:
    got = list(run_in_pool(task, [("a", ""), ("die", ""), ("b", "")], jobs=2))
    results = {item[0]: r for item, r in got if not isinstance(r, Retrying)}
    assert isinstance(results["die"], WorkerDied) and "twice" in results["die"].reason
    assert results["a"][0] == "a" and results["b"][0] == "b"  # the others ran
    assert [item[0] for item, r in got if isinstance(r, Retrying)].count("die") == 1  # retried once


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def test_an_exception_of_the_task_reaches_the_caller_and_stops_the_workers(tmp_path: Path) -> None:
    seen: list[int] = []
    with pytest.raises(ZeroDivisionError, match="from the task"):
        for _, r in run_in_pool(task, [("a", ""), ("raise", ""), ("b", ""), ("c", "")], jobs=2):
            seen.append(r[1])
    time.sleep(0.2)
    assert all(_state(p) in ("gone", "Z") for p in seen)


def test_closing_the_iteration_early_kills_the_running_workers(tmp_path: Path) -> None:
    items = [("a", ""), ("slow", ""), ("b", "")]
    it = run_in_pool(_sleepy, items, jobs=2)
    first = next(it)
    pids = [first[1][1]]
    it.close()  # as an interrupt does: the other worker is mid-task
    time.sleep(0.2)
    assert all(_state(p) in ("gone", "Z") for p in pids)


def _sleepy(item: tuple[str, str]) -> tuple[str, int]:
    time.sleep(5.0 if item[0] == "slow" else 0.01)
    return item[0], os.getpid()


def _mark_warm(folder: str) -> None:
    """Picklable warm-up: leaves a file named after the worker's pid."""
    (Path(folder) / str(os.getpid())).write_text("warm")


def _warm_before(item: str) -> tuple[int, bool]:
    """Picklable task: whether this worker's warm-up ran before its item."""
    return os.getpid(), (Path(item) / str(os.getpid())).exists()


def test_each_worker_runs_the_warm_up_before_its_first_item(tmp_path: Path) -> None:
    from functools import partial

    warm = partial(_mark_warm, str(tmp_path))
    got = list(run_in_pool(_warm_before, [str(tmp_path)] * 4, jobs=2, warm=warm))
    assert len(got) == 4 and all(warm for _, (_, warm) in got)
    # each worker that ran an item warmed itself (one worker may take all four instant items)
    assert {str(pid) for _, (pid, _) in got} <= {p.name for p in tmp_path.iterdir()}


def _loaded_in_worker(module: str) -> bool:
    """Picklable task: whether ``module`` is in the worker's sys.modules."""
    return module in sys.modules


@pytest.mark.parametrize("preload", [("colorsys",), ()])
def test_the_fork_server_preloads_the_modules_the_warm_up_names(preload: tuple[str, ...]) -> None:
    """`study.warmup.PoolWarmUp.preload` is imported by the fork server, so every worker has it
    (without it, the probe: the worker has not). In a fresh interpreter: a process starts one
    fork server, with the preload of its first pool."""
    import subprocess

    code = (
        f"import sys\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_pool import _loaded_in_worker\nfrom study.pool import run_in_pool\n"
        f"from study.warmup import PoolWarmUp\nwarm = PoolWarmUp((), {preload!r})\n"
        "print(list(run_in_pool(_loaded_in_worker, ['colorsys'], jobs=1, warm=warm, preload=warm.preload)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == repr([("colorsys", bool(preload))])


STOP_EARLY = """
import json, os
from multiprocessing import forkserver
from study.pool import run_in_pool, start_fork_server, stop_fork_server
start_fork_server(("study.runner",))  # a slow preload: stopped while it imports
pid = forkserver._forkserver._forkserver_pid
stop_fork_server()
stop_fork_server()  # nothing left to stop
gone = not os.path.exists(f"/proc/{pid}")
print(json.dumps([pid is not None, gone, sorted(r for _, r in run_in_pool(abs, [-1, -2], jobs=2))]))
"""


def test_a_fork_server_started_early_is_stopped_at_once_and_a_later_pool_starts_its_own() -> None:
    # `study run --jobs 2` of a single trial stops the fork server it started (study.cli)
    import json
    import subprocess

    command = [sys.executable, "-c", STOP_EARLY]
    out = subprocess.run(command, capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == [True, True, [1, 2]]
