"""One run per study at a time; personal data only in the registry."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from study.studies.lock import StudyBusyError, StudyLock, lock_holder
from study.studies.registry import add_participant, export_key, pseudonyms


def test_a_second_run_is_refused_while_one_holds_the_lock(tmp_path: Path) -> None:
    with StudyLock(tmp_path), pytest.raises(StudyBusyError, match=str(os.getpid())), StudyLock(tmp_path):
        pass
    with StudyLock(tmp_path):  # released: it can be taken again
        pass


def test_a_killed_holder_does_not_leave_the_study_locked(tmp_path: Path) -> None:
    code = (
        "import sys, time; from pathlib import Path; from study.studies.lock import StudyLock\n"
        "with StudyLock(Path(sys.argv[1])):\n    print('locked', flush=True); time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    with pytest.raises(StudyBusyError):
        StudyLock(tmp_path).__enter__()
    proc.kill()
    proc.wait(timeout=10)
    with StudyLock(tmp_path):
        pass


def test_participants_get_pseudonyms_and_only_the_key_names_them(tmp_path: Path) -> None:
    p1 = add_participant(tmp_path, "Ada Lovelace", 36, 1.65, "right")
    p2 = add_participant(tmp_path, "Alan Turing", 41, 1.78, "left")
    assert (p1, p2) == ("P01", "P02") and pseudonyms(tmp_path) == ["P01", "P02"]
    key = {p.pseudonym: p.name for p in export_key(tmp_path)}
    assert key == {"P01": "Ada Lovelace", "P02": "Alan Turing"}
    registry = tmp_path / "participants.json"
    assert stat.S_IMODE(registry.stat().st_mode) == 0o600
    with pytest.raises(ValueError, match="handedness"):
        add_participant(tmp_path, "X", 30, 1.7, "both")
    assert pseudonyms(tmp_path) == ["P01", "P02"]  # a rejected entry changes nothing


def test_a_stale_lock_naming_a_dead_runner_is_taken_over(tmp_path: Path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / ".run.lock").write_text(str(dead.pid))  # left by a runner that died (flock gone)
    with StudyLock(tmp_path):
        assert (tmp_path / ".run.lock").read_text() == str(os.getpid())
        assert lock_holder(tmp_path) == os.getpid()
    assert lock_holder(tmp_path) is None


def test_a_lock_kept_by_an_orphan_of_a_dead_runner_names_the_orphan(tmp_path: Path) -> None:
    """The bug of issue 9: a worker that inherited the lock outlives its runner."""
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    code = (
        "import fcntl, os, sys, time\n"
        "fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX)\n"
        "os.ftruncate(fd, 0); os.pwrite(fd, sys.argv[2].encode(), 0)\n"
        "print('locked', flush=True); time.sleep(60)\n"
    )
    orphan = subprocess.Popen(
        [sys.executable, "-c", code, str(tmp_path / ".run.lock"), str(dead.pid)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert orphan.stdout is not None and orphan.stdout.readline().strip() == "locked"
        with pytest.raises(StudyBusyError) as busy, StudyLock(tmp_path, grace_s=0.3):
            pass
        message = str(busy.value)
        assert f"last runner (pid {dead.pid}) is dead" in message and f"kill {orphan.pid}" in message
    finally:
        orphan.kill()
        orphan.wait(timeout=10)
    with StudyLock(tmp_path, grace_s=0.3):  # the orphan gone, the study is free
        pass
