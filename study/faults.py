"""Faults a long run meets that are not a trial's doing: a stop signal, a full disk.

* `stop_signals` turns SIGTERM (a job scheduler, ``systemctl stop``) and SIGINT (Ctrl-C) into
  `RunInterrupted`, raised in the main thread, so a run unwinds through its ``finally`` blocks:
  workers stopped, partial files removed, running trials given back, the lock released.
* `DiskFullError` is what a trial raises when its files cannot be written for lack of space
  (``ENOSPC``, ``EDQUOT``, SQLite's "database or disk is full"); `disk_full_message` turns it
  into the one line a researcher needs (which file, how much space a trial takes, what is kept).
"""

from __future__ import annotations

import errno
import shutil
import signal
import sqlite3
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType

_FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)


class RunInterrupted(BaseException):
    """A stop signal reached the run (a BaseException, like KeyboardInterrupt: never swallowed)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)

    @property
    def signum(self) -> int:
        return int(self.args[0])

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        """The shell's convention for a process stopped by a signal: 128 + its number."""
        return 128 + self.signum


@contextmanager
def stop_signals(signals: Iterable[int] = (signal.SIGTERM, signal.SIGINT)) -> Iterator[None]:
    """Raise `RunInterrupted` in the main thread on the first of ``signals``; ignore repeats.

    A repeated signal while the run cleans up is ignored (``kill -9`` still ends it at once).
    Outside the main thread this does nothing (Python delivers signals to the main thread only).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = list(signals)
    fired: list[int] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        if fired:
            return
        fired.append(signum)
        raise RunInterrupted(signum)

    previous = {s: signal.signal(s, handler) for s in sigs}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


class DiskFullError(RuntimeError):
    """A trial's file could not be written: no space left (picklable, crosses process pools).

    Args:
        path: The file that was being written (its final name).
        partial_bytes: Bytes of that trial already written when the space ran out (a lower
            bound of what a trial needs, before any trial has finished).
    """

    def __init__(self, path: str, partial_bytes: int = 0) -> None:
        super().__init__(path, partial_bytes)

    @property
    def path(self) -> str:
        return str(self.args[0])

    @property
    def partial_bytes(self) -> int:
        return int(self.args[1])

    def __str__(self) -> str:
        return f"no space left on the device while writing {self.path}"


def is_disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` (or an exception it was raised from) says the disk or quota is full."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, DiskFullError):
            return True
        if isinstance(e, OSError) and e.errno in _FULL_ERRNOS:
            return True
        if isinstance(e, sqlite3.OperationalError) and "full" in str(e).lower():
            return True
        e = e.__cause__ or e.__context__
    return False


def files_bytes(folder: Path, stems: Iterable[str]) -> int:
    """Total size of the files ``folder/<stem>.*`` (one trial's log, CSV and events)."""
    total = 0
    for stem in stems:
        for f in Path(folder).glob(f"{stem}.*"):
            if f.is_file():
                total += f.stat().st_size
    return total


def disk_full_message(
    exc: DiskFullError, trials_dir: Path, finished: list[str], left: int, kept: str, resume: str
) -> str:
    """The one line shown when the disk fills up.

    Args:
        exc: The error (which file, how much of the trial had been written).
        trials_dir: Where the trials' files are.
        finished: Ids of the trials whose files are complete (their size is the measure).
        left: Trials still to run.
        kept: What is kept (e.g. "the 12 finished trials are kept in STUDY/results.csv").
        resume: How to go on (e.g. "free space and resume with `study run STUDY`").
    """
    MB = 1e6
    if finished:
        per = files_bytes(trials_dir, finished) / len(finished)
        need = f"a trial needs about {per / MB:.1f} MB (measured over {len(finished)} finished trials)"
        if left:
            need += f", the {left} left about {per * left / MB:.0f} MB"
    else:
        need = f"a trial needs more than {exc.partial_bytes / MB:.1f} MB (none had finished)"
    try:
        free = f"; {shutil.disk_usage(trials_dir).free / MB:.0f} MB free now"
    except OSError:
        free = ""
    return f"{exc}: {need}{free}; {kept}; {resume}"
