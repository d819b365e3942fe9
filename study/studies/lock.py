"""One active run per study: an exclusive lock on ``STUDY/.run.lock`` (released if the process dies).

The lock is a ``flock`` on a descriptor that is closed on ``exec`` and that no worker inherits
(the pools of `study.pool` spawn fresh interpreters), so it lives exactly as long as the
runner: the kernel drops it when the runner ends, even by ``kill -9``. A lock file that still
names a dead runner is therefore stale and is simply taken over. If the lock is held although
the runner it names is dead, some other process kept the descriptor (an orphaned worker of an
older version, a child the runner forked): the error names those processes instead of the dead
runner. Before a new run writes into the folder, `processes_using` checks that no process of a
dead run still has a file of the study open.
"""

from __future__ import annotations

import fcntl
import os
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

from study.pool import pid_alive

GRACE_S = 5.0
"""How long to wait for the workers of a dead runner to die before refusing to start [s]."""


class StudyBusyError(RuntimeError):
    """Another `study run` holds the study's lock (or processes of a dead run still write into it)."""


def processes_using(path: Path, match: Callable[[str], bool] | None = None) -> list[int]:
    """PIDs (other than this one) with a file descriptor on ``path`` or on a file below it.

    Args:
        path: A file or folder.
        match: Only count open files whose path passes this test (e.g. partial files).

    Reads ``/proc/*/fd`` (Linux); elsewhere, or for processes of other users, nothing is found.
    """
    root = os.path.realpath(path)
    found: list[int] = []
    me = os.getpid()
    try:
        pids = [int(p) for p in os.listdir("/proc") if p.isdigit()]
    except OSError:
        return found
    for pid in pids:
        if pid == me:
            continue
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            inside = target == root or target.startswith(root + os.sep)
            if inside and (match is None or match(target)):
                found.append(pid)
                break
    return [p for p in found if pid_alive(p)]


def lock_holder(folder: Path) -> int | None:
    """The PID named by the study's lock while a run holds it; None when no run holds it."""
    path = Path(folder) / ".run.lock"
    if not path.exists():
        return None
    fd = os.open(path, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 32, 0).decode(errors="replace").strip()
            return int(text) if text.isdigit() else -1
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


class StudyLock:
    """Context manager holding the study folder's run lock (``flock``, non-blocking).

    Args:
        folder: The study folder.
        grace_s: When the lock is held but the runner it names is dead, how long to wait for
            the processes still holding it (dying workers) before giving up [s].
    """

    def __init__(self, folder: Path, grace_s: float = GRACE_S) -> None:
        self.path = Path(folder) / ".run.lock"
        self.grace_s = grace_s
        self._fd: int | None = None

    def __enter__(self) -> StudyLock:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        deadline = time.monotonic() + self.grace_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                text = os.pread(fd, 32, 0).decode(errors="replace").strip()
                holder = int(text) if text.isdigit() else -1
                if pid_alive(holder) or time.monotonic() > deadline:
                    os.close(fd)
                    raise StudyBusyError(self._busy(holder)) from None
                time.sleep(0.1)  # the named runner is dead: its last processes are dying
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd
        return self

    def _busy(self, holder: int) -> str:
        folder = self.path.parent
        if pid_alive(holder):
            return (
                f"{folder} is being run by another process (pid {holder}); wait for it to finish "
                f"or stop it first (`kill {holder}` stops it cleanly)"
            )
        others = processes_using(self.path)
        who = ", ".join(map(str, others)) or "unknown"
        return (
            f"{folder}: its last runner (pid {holder}) is dead, but process(es) {who} still hold "
            f"its lock (orphaned workers of that run?); stop them (kill {who.replace(', ', ' ')}) "
            "and run again"
        )

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
