"""Stop signals become `RunInterrupted`; full-disk errors are recognised through their chain."""

from __future__ import annotations

import errno
import os
import signal
import sqlite3
import sys
from pathlib import Path

import pytest

from study.faults import DiskFullError, RunInterrupted, disk_full_message, is_disk_full, stop_signals


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_signal_raises_run_interrupted_once_and_the_handlers_come_back(sig: int) -> None:
    before = signal.getsignal(sig)
    with pytest.raises(RunInterrupted) as caught, stop_signals():
        os.kill(os.getpid(), sig)
        for _ in range(10_000):  # the handler runs between bytecodes
            pass
    assert caught.value.signum == sig and caught.value.exit_code == 128 + sig  # 143 for SIGTERM
    assert caught.value.signal_name == signal.Signals(sig).name
    assert signal.getsignal(sig) is before
    assert not isinstance(caught.value, Exception)  # `except Exception` never swallows it


def test_full_disk_errors_are_recognised_through_their_chain() -> None:
    assert is_disk_full(OSError(errno.ENOSPC, "No space left on device"))
    assert is_disk_full(OSError(errno.EDQUOT, "Disk quota exceeded"))
    assert is_disk_full(sqlite3.OperationalError("database or disk is full"))
    assert not is_disk_full(OSError(errno.EACCES, "Permission denied"))
    assert not is_disk_full(ValueError("no"))
    try:
        try:
            raise OSError(errno.ENOSPC, "No space left on device")
        except OSError as inner:
            raise RuntimeError("while closing the log") from inner
    except RuntimeError as outer:
        assert is_disk_full(outer)
    err = DiskFullError("/s/trials/a.mcap", 1234)
    import pickle

    again = pickle.loads(pickle.dumps(err))  # it crosses process pools
    assert again.path == "/s/trials/a.mcap" and again.partial_bytes == 1234


def test_the_message_measures_a_trial_from_the_finished_ones(tmp_path: Path) -> None:
    for name, size in [("a.mcap", 3_000_000), ("a.csv", 1_000_000), ("b.mcap", 2_000_000), ("ab.mcap", 99)]:
        (tmp_path / name).write_bytes(b"\0" * size)
    msg = disk_full_message(
        DiskFullError(str(tmp_path / "c.mcap")), tmp_path, ["a", "b"], 10, "kept", "resume"
    )
    # (4 MB + 2 MB) / 2 trials = 3.0 MB a trial; 10 left: 30 MB ("ab" is another trial)
    assert "a trial needs about 3.0 MB (measured over 2 finished trials), the 10 left about 30 MB" in msg
    assert msg.startswith(f"no space left on the device while writing {tmp_path / 'c.mcap'}")
    assert msg.endswith("; kept; resume") and "\n" not in msg
    none = disk_full_message(DiskFullError("x", 2_500_000), tmp_path, [], 4, "kept", "resume")
    assert "a trial needs more than 2.5 MB (none had finished)" in none
