"""A study survives what a long run meets (issue 9, sections 6 and 7).

kill -9 of the runner's PID alone (at seeded random moments, twice) and of its whole process
group, SIGTERM, a pool worker killed alone: every time the study restarts at once, runs every
trial once and gives the results of an uninterrupted twin, and no process of the stopped run is
left. The references are the uninterrupted twin (same plan, same seed, run in this process) and
the kernel's process table (/proc), not the code under test.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.logs import read_trial_log
from study.studies.catalog import Catalog
from study.studies.folder import plan_study, run_study
from study.studies.lock import StudyBusyError, lock_holder, processes_using

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and prctl")

ROOT = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-m", "study.cli"]
COLS = ["trial_id", "condition", "status", "max_force_n", "work_j", "settle_force_sign_changes"]


def _protocol(folder: Path, duration_s: float = 4.0, name: str = "one-dof.toml") -> Path:
    """one-dof.toml, 8 conditions x 2 repetitions of ``duration_s`` (4 s: 16 trials of ~0.3 s of
    CPU; 0.6 s: logs of ~150 kB each)."""
    text = (ROOT / "protocols" / "one-dof.toml").read_text()
    path = folder / name
    text = text.replace("duration_s = 7.0", f"duration_s = {duration_s}")
    path.write_text(text.replace("repetitions = 1", "repetitions = 2"))
    return path


@pytest.fixture(scope="module")
def twin(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    """The uninterrupted run of the same plan (seed 5), in this process."""
    folder = tmp_path_factory.mktemp("twin")
    study = plan_study(_protocol(folder), folder / "study", seed=5)
    run_study(study)
    return _sorted(pd.read_csv(study / "results.csv"))


def _sorted(table: pd.DataFrame) -> pd.DataFrame:
    return table[COLS].sort_values("trial_id").reset_index(drop=True)


def _plan(tmp_path: Path) -> Path:
    return plan_study(_protocol(tmp_path), tmp_path / "study", seed=5)


# ------------------------------------------------------------------------ the process table
def _stat(pid: int) -> tuple[str, int] | None:
    """(state, parent pid) of a process, None once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return fields[0], int(fields[1])


def _alive(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] != "Z"


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (workers, fork server, resource tracker)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit() and (st := _stat(int(entry))) is not None and st[0] != "Z":
            children.setdefault(st[1], []).append(int(entry))
    found: set[int] = set()
    todo = [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in found:
                found.add(c)
                todo.append(c)
    return found


def _gone_within(pids: set[int], seconds: float) -> set[int]:
    """The processes of ``pids`` still alive after waiting up to ``seconds``."""
    deadline = time.monotonic() + seconds
    while (left := {p for p in pids if _alive(p)}) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


# ------------------------------------------------------------------------------ the runner
def _start(study: Path, log: Path, new_session: bool = False) -> subprocess.Popen[bytes]:
    with open(log, "ab") as out:
        return subprocess.Popen(
            [*CLI, "run", str(study), "--jobs", "2"], stdout=out, stderr=out, start_new_session=new_session
        )


def _wait_for_running_trials(study: Path, proc: subprocess.Popen[bytes], timeout_s: float = 60.0) -> None:
    """Until a worker of ``proc`` writes a trial's log (``.<trial>.mcap.<worker pid>.tmp``)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        pids = {f.name.split(".")[-2] for f in (study / "trials").glob(".*.tmp")}
        if pids & {str(p) for p in _descendants(proc.pid)}:
            return
        time.sleep(0.02)
    raise AssertionError(f"no trial started within {timeout_s} s (runner exit code {proc.poll()})")


def _resume_and_check(study: Path, twin: pd.DataFrame, log: Path) -> Catalog:
    """`study run` again at once: accepted, every trial done once, the twin's results."""
    t0 = time.monotonic()
    with open(log, "ab") as out:
        done = subprocess.run([*CLI, "run", str(study), "--jobs", "2"], stdout=out, stderr=out, timeout=120)
    assert done.returncode == 0, log.read_text()[-3000:]
    assert time.monotonic() - t0 < 120
    results = pd.read_csv(study / "results.csv")
    assert sorted(results["trial_id"]) == sorted(twin["trial_id"])  # each trial once
    pd.testing.assert_frame_equal(_sorted(results), twin)
    cat = Catalog.open(study / "catalog.sqlite")
    assert all(t.status == "completed" and t.log_sha256 for t in cat.trials())
    assert len(list((study / "trials").glob("*.mcap"))) == len(twin)
    assert not [f.name for f in (study / "trials").iterdir() if f.name.startswith(".")]
    return cat


# ----------------------------------------------------------------------------------- tests
def test_kill_9_of_the_runner_pid_alone_twice(tmp_path: Path, twin: pd.DataFrame) -> None:
    study, log = _plan(tmp_path), tmp_path / "console.log"
    rng = np.random.default_rng(906)
    for _ in range(2):  # the PID alone (what a person does), at random moments while trials run
        _kill_while_running(study, log, rng, group=False)
    cat = _resume_and_check(study, twin, log)
    assert max(t.attempts for t in cat.trials()) >= 2  # trials really were cut and run again
    cat.close()


@pytest.mark.slow  # ~20 s on a loaded machine; everything dies by the signal itself
def test_kill_9_of_the_runner_process_group(tmp_path: Path, twin: pd.DataFrame) -> None:
    study, log = _plan(tmp_path), tmp_path / "console.log"
    _kill_while_running(study, log, np.random.default_rng(907), group=True)
    _resume_and_check(study, twin, log).close()


def _kill_while_running(study: Path, log: Path, rng: np.random.Generator, group: bool) -> None:
    """Start a run, SIGKILL it (its PID or its group) while trials run; nothing may survive it."""
    proc = _start(study, log, new_session=group)
    _wait_for_running_trials(study, proc)
    time.sleep(float(rng.uniform(0.0, 0.5)))
    family = _descendants(proc.pid)
    assert proc.poll() is None and family, "a --jobs 2 run has worker processes"
    if group:
        os.killpg(proc.pid, signal.SIGKILL)
    else:
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert not _gone_within(family, 5.0), "processes of the killed run outlived it"
    assert lock_holder(study) is None  # nobody holds the study any more


def test_sigterm_stops_cleanly_a_second_run_is_refused_and_the_restart_matches(
    tmp_path: Path, twin: pd.DataFrame
) -> None:
    study, log = _plan(tmp_path), tmp_path / "console.log"
    proc = _start(study, log)
    _wait_for_running_trials(study, proc)
    with pytest.raises(StudyBusyError, match=f"pid {proc.pid}"):  # never two runners in one study
        run_study(study)
    time.sleep(float(np.random.default_rng(7).uniform(0.0, 0.5)))
    family = _descendants(proc.pid)
    os.kill(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=20) == 128 + signal.SIGTERM
    assert not _gone_within(family, 2.0), "workers outlived a SIGTERM'd run"
    console = log.read_text()
    assert "stopped by SIGTERM" in console and f"resume with `study run {study}`" in console
    assert "Traceback" not in console
    cat = Catalog.open(study / "catalog.sqlite")
    counts = cat.counts()
    assert "running" not in counts  # running trials given back
    done = [t for t in cat.trials() if t.status == "completed"]
    cat.close()
    assert f"{len(done)} of {len(twin)} trials done" in console
    assert not [f.name for f in (study / "trials").iterdir() if f.name.startswith(".")]  # no partial log
    assert {p.stem for p in (study / "trials").glob("*.mcap")} == {t.trial_id for t in done}
    results = pd.read_csv(study / "results.csv")  # consistent with the catalog
    assert sorted(results["trial_id"]) == sorted(t.trial_id for t in done)
    assert lock_holder(study) is None
    _resume_and_check(study, twin, log).close()


@pytest.mark.slow  # ~20 s on a loaded machine; the retry itself is tested fast in test_pool.py
def test_a_worker_killed_alone_has_its_trial_retried_and_the_run_goes_on(
    tmp_path: Path, twin: pd.DataFrame
) -> None:
    study, log = _plan(tmp_path), tmp_path / "console.log"
    proc = _start(study, log)
    _wait_for_running_trials(study, proc)
    writers: list[int] = []
    deadline = time.monotonic() + 30
    while not writers and time.monotonic() < deadline:
        writers = processes_using(study / "trials", match=lambda p: Path(p).name.startswith("."))
    assert writers and proc.pid not in writers
    os.kill(writers[0], signal.SIGKILL)  # the worker alone, mid-trial
    assert proc.wait(timeout=120) == 0, log.read_text()[-3000:]
    cat = Catalog.open(study / "catalog.sqlite")
    attempts = sorted(t.attempts for t in cat.trials())
    cat.close()
    # The broken pool takes the other worker's trial with it: one or two trials ran twice, alone.
    assert attempts[-1] == 2 and attempts[-3] == 1
    results = pd.read_csv(study / "results.csv")
    pd.testing.assert_frame_equal(_sorted(results), twin)
    assert not _descendants(proc.pid)


# ------------------------------------------------------------------------------ a full disk
def _small_protocol(folder: Path) -> Path:
    return _protocol(folder, duration_s=0.6, name="small.toml")


def _fill_disk_after(monkeypatch: pytest.MonkeyPatch, budget_bytes: int) -> None:
    """Every MCAP write of this process fails with ENOSPC once ``budget_bytes`` were written."""
    import errno

    from study.logs import mcap_file

    written = [0]
    real = mcap_file.McapFile._write

    def write(self: mcap_file.McapFile, data: bytes | memoryview) -> None:
        if written[0] + len(data) > budget_bytes:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        written[0] += len(data)
        real(self, data)

    monkeypatch.setattr(mcap_file.McapFile, "_write", write)


def _trial_bytes(trials: Path, ids: list[str]) -> float:
    """Mean size of the files of these trials (the test's own measure)."""
    return sum(f.stat().st_size for i in ids for f in trials.iterdir() if f.name.startswith(f"{i}.")) / len(
        ids
    )


def test_a_full_disk_stops_a_study_with_one_line_and_keeps_what_finished(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from typer.testing import CliRunner

    from study.cli import app

    twin = plan_study(_small_protocol(tmp_path), tmp_path / "twin", seed=3)
    run_study(twin)
    study = plan_study(_small_protocol(tmp_path), tmp_path / "study", seed=3)
    _fill_disk_after(monkeypatch, 400_000)  # about two and a half trial logs
    result = CliRunner().invoke(app, ["run", str(study)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and isinstance(result.exception, SystemExit)
    lines = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1
    cat = Catalog.open(study / "catalog.sqlite")
    counts = cat.counts()
    done = [t.trial_id for t in cat.trials() if t.status == "completed"]
    cat.close()
    assert counts == {"completed": len(done), "pending": 16 - len(done)} and 1 <= len(done) < 16
    trials = study / "trials"
    failing = next(t for t in pd.read_csv(study / "schedule.csv")["trial_id"] if t not in done)
    assert f"while writing {trials / failing}.mcap" in lines[0]
    per_mb = _trial_bytes(trials, done) / 1e6
    assert f"a trial needs about {per_mb:.1f} MB (measured over {len(done)} finished trials)" in lines[0]
    assert f"the {len(done)} finished trials are kept" in lines[0]
    assert f"resume with `study run {study}`" in lines[0]
    assert sorted(pd.read_csv(study / "results.csv")["trial_id"]) == sorted(done)  # results.csv = catalog
    assert not [f.name for f in trials.iterdir() if f.name.startswith(".")]  # no partial file
    assert {f.name.split(".")[0] for f in trials.iterdir()} == set(done)  # nothing of the failed trial
    monkeypatch.undo()  # space freed: the study resumes and gives the twin's numbers
    resumed = CliRunner().invoke(app, ["run", str(study)])
    assert resumed.exit_code == 0, resumed.output
    pd.testing.assert_frame_equal(
        _sorted(pd.read_csv(study / "results.csv")), _sorted(pd.read_csv(twin / "results.csv"))
    )


def test_a_full_disk_stops_a_protocol_run_with_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from typer.testing import CliRunner

    from study.cli import app

    out = tmp_path / "run"
    _fill_disk_after(monkeypatch, 400_000)
    result = CliRunner().invoke(app, ["run", str(_small_protocol(tmp_path)), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "no space left on the device while writing" in lines[0]
    trials = out / "trials"
    finished = sorted({f.name.split(".")[0] for f in trials.iterdir()})
    assert 1 <= len(finished) < 16
    for trial_id in finished:  # every finished trial keeps its files (default [logging]: no CSV)
        assert {f.name[len(trial_id) :] for f in trials.glob(f"{trial_id}.*")} == {".mcap", ".events.csv"}
    assert f"a trial needs about {_trial_bytes(trials, finished) / 1e6:.1f} MB" in lines[0]
    assert f"the {len(finished)} finished trials keep their files" in lines[0]
    assert not (out / "results.csv").exists()  # written by a complete run only
    assert not [f.name for f in trials.iterdir() if f.name.startswith(".")]


def test_an_exception_in_a_trials_code_fails_that_trial_and_the_run_goes_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import study.runner

    real = study.runner.run_loop
    calls = [0]

    def flaky(*args: object, **kwargs: object) -> object:
        calls[0] += 1
        if calls[0] == 3:
            raise ZeroDivisionError("injected")
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(study.runner, "run_loop", flaky)
    folder = plan_study(_small_protocol(tmp_path), tmp_path / "study", seed=3)
    table = run_study(folder)
    failed = table[table["status"] == "failed"]
    assert len(table) == 16 and len(failed) == 1 and (table["status"] == "completed").sum() == 15
    assert failed["reason"].iloc[0].startswith("ZeroDivisionError: injected (at test_studies_faults.py:")
    trial_id = failed["trial_id"].iloc[0]
    assert not list((folder / "trials").glob(f"{trial_id}.*")) and not list((folder / "trials").glob(".*"))
    cat = Catalog.open(folder / "catalog.sqlite")
    assert {t.trial_id: t.status for t in cat.trials()}[trial_id] == "failed"
    cat.close()


def test_sigterm_stops_a_protocol_run_cleanly(tmp_path: Path) -> None:
    out, log = tmp_path / "run", tmp_path / "console.log"
    with open(log, "ab") as console:
        proc = subprocess.Popen(
            [*CLI, "run", str(_protocol(tmp_path)), "--out", str(out), "--jobs", "2"],
            stdout=console,
            stderr=console,
        )
    (out / "trials").mkdir(parents=True, exist_ok=True)
    _wait_for_running_trials(out, proc)
    family = _descendants(proc.pid)
    os.kill(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=20) == 128 + signal.SIGTERM
    assert not _gone_within(family, 2.0)
    text = log.read_text()
    assert "stopped by SIGTERM" in text and "Traceback" not in text
    trials = out / "trials"
    assert not [f.name for f in trials.iterdir() if f.name.startswith(".")]  # no partial file
    finished = sorted({f.name.split(".")[0] for f in trials.iterdir()})
    assert f"{len(finished)} of 16 trials had finished" in text
    for trial_id in finished:  # whole trials only, under final names
        assert {f.name[len(trial_id) :] for f in trials.glob(f"{trial_id}.*")} == {
            ".mcap",
            ".csv",
            ".events.csv",
        }
        assert read_trial_log(trials / f"{trial_id}.mcap").complete
    assert not (out / "results.csv").exists()


def _fork_server_of(pid: int) -> int | None:
    """The multiprocessing fork server among ``pid``'s descendants, if it has started."""
    for child in _descendants(pid):
        try:
            if b"multiprocessing.forkserver" in Path(f"/proc/{child}/cmdline").read_bytes():
                return child
        except OSError:
            continue
    return None


@pytest.mark.parametrize("stop", [signal.SIGKILL, signal.SIGTERM])
def test_a_protocol_run_stopped_while_its_fork_server_starts_leaves_no_process(
    tmp_path: Path, stop: int
) -> None:
    # `study run --jobs 2` starts its trial pool's fork server before its own imports
    # (study.cli._start_trial_pool): stopped then, while both import, nothing outlives it.
    out, log = tmp_path / "run", tmp_path / "console.log"
    with open(log, "ab") as console:
        command = [*CLI, "run", str(_protocol(tmp_path)), "--out", str(out), "--jobs", "2"]
        proc = subprocess.Popen(command, stdout=console, stderr=console)
    deadline = time.monotonic() + 30.0
    while _fork_server_of(proc.pid) is None and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.005)
    assert _fork_server_of(proc.pid) is not None, "the fork server started before the trials"
    family = _descendants(proc.pid)
    os.kill(proc.pid, stop)
    proc.wait(timeout=20)
    assert not _gone_within(family, 5.0), "processes of the stopped run outlived it"
    assert not (out / "results.csv").exists()
