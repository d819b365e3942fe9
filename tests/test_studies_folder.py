"""Study folders: plan, run, resume after kill -9 with identical results, refuse changed inputs."""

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

from study.studies.catalog import Catalog
from study.studies.folder import StudyError, open_study, plan_study, run_study

ROOT = Path(__file__).resolve().parent.parent


def _protocol(tmp_path: Path, duration: float = 0.6) -> Path:
    text = (
        (ROOT / "protocols" / "one-dof.toml")
        .read_text()
        .replace("duration_s = 7.0", f"duration_s = {duration}")
    )
    text = text.replace("repetitions = 1", "repetitions = 2")
    path = tmp_path / "one-dof.toml"
    path.write_text(text)
    return path


def test_plan_then_run_gives_every_trial_once_under_blinded_codes(tmp_path: Path) -> None:
    study = plan_study(_protocol(tmp_path), tmp_path / "study", seed=3)
    table = run_study(study)
    assert len(table) == 8 * 2 and (table["status"] == "completed").all()
    assert set(table["condition"]) == {f"C{i}" for i in range(1, 9)}  # blinded
    cat = Catalog.open(study / "catalog.sqlite")
    assert all(t.status == "completed" and t.attempts == 1 and t.log_sha256 for t in cat.trials())
    assert len(list((study / "trials").glob("*.mcap"))) == 16
    again = run_study(study)  # nothing pending: nothing runs again
    pd.testing.assert_frame_equal(table, again)


def test_a_protocol_changed_after_planning_is_refused(tmp_path: Path) -> None:
    study = plan_study(_protocol(tmp_path), tmp_path / "study")
    (study / "protocol.toml").write_text((study / "protocol.toml").read_text() + "\n# edited\n")
    with pytest.raises(StudyError, match="changed after planning"):
        run_study(study)
    with pytest.raises(StudyError, match="not a study folder"):
        open_study(tmp_path / "nowhere")
    with pytest.raises(StudyError, match="already exists"):
        plan_study(_protocol(tmp_path), study)


def test_killed_and_resumed_run_matches_an_uninterrupted_one(tmp_path: Path) -> None:
    proto = _protocol(tmp_path, duration=2.0)
    reference = run_study(plan_study(proto, tmp_path / "reference", seed=5))
    study = plan_study(proto, tmp_path / "killed", seed=5)
    code = "import sys; from study.studies.folder import run_study; run_study(sys.argv[1])"
    rng = np.random.default_rng(2024)
    for _ in range(2):  # kill -9 twice, at random moments once trials are running
        proc = subprocess.Popen([sys.executable, "-c", code, str(study)])
        deadline = time.time() + 120
        while time.time() < deadline and not list((study / "trials").glob(".*.tmp")) and proc.poll() is None:
            time.sleep(0.02)
        time.sleep(float(rng.uniform(0.0, 1.5)))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    resumed = run_study(study)
    cols = ["trial_id", "condition", "status", "max_force_n", "settle_force_sign_changes", "work_j"]
    pd.testing.assert_frame_equal(
        reference[cols].sort_values("trial_id").reset_index(drop=True),
        resumed[cols].sort_values("trial_id").reset_index(drop=True),
    )
    cat = Catalog.open(study / "catalog.sqlite")
    assert all(t.status == "completed" for t in cat.trials())


def test_results_are_identical_across_executors(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    from study.studies.executors import DaskExecutor, LocalExecutor

    proto = _protocol(tmp_path, duration=0.4)
    cols = ["trial_id", "condition", "status", "max_force_n", "work_j", "settle_min_velocity_m_s"]

    def results(name: str, executor: object) -> pd.DataFrame:
        table = run_study(plan_study(proto, tmp_path / name, seed=9), executor=executor)  # type: ignore[arg-type]
        return table[cols].sort_values("trial_id").reset_index(drop=True)

    inline = results("inline", None)
    pool = results("pool", LocalExecutor(2))
    cluster = LocalCluster(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None)
    with cluster, Client(cluster) as client:
        dask = results("dask", DaskExecutor(client=client))
    pd.testing.assert_frame_equal(inline, pool)
    pd.testing.assert_frame_equal(inline, dask)


def test_personal_data_never_leave_the_registry_and_missing_logs_are_refused(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from study.cli import app

    cli = CliRunner()
    study = plan_study(_protocol(tmp_path, duration=0.3), tmp_path / "study")
    added = cli.invoke(app, ["subjects", "add", str(study), "--name", "Grace Hopper", "--age", "45",
                             "--height-m", "1.68", "--handedness", "right"])  # fmt: skip
    assert added.exit_code == 0 and added.stdout.strip() == "P01"  # details go to stderr
    assert cli.invoke(app, ["run", str(study)]).exit_code == 0
    for path in study.rglob("*"):
        if path.is_file() and path.name != "participants.json":
            assert b"Grace Hopper" not in path.read_bytes(), path
    key = cli.invoke(app, ["subjects", "export-key", str(study)])
    assert key.exit_code == 0 and "Grace Hopper" in key.output and "P01" in key.output
    bad = cli.invoke(app, ["subjects", "add", str(study), "--name", "X", "--age", "45", "--height-m", "1.7",
                           "--handedness", "both"])  # fmt: skip
    assert bad.exit_code == 2 and "right, left, ambidextrous" in bad.output
    log = next((study / "trials").glob("*.mcap"))
    log.unlink()
    before = (study / "catalog.sqlite").read_bytes()
    with pytest.raises(StudyError, match="is missing"):
        run_study(study)
    assert (study / "catalog.sqlite").read_bytes() == before


def test_the_analysis_plan_is_frozen_with_the_study(tmp_path: Path) -> None:
    plan = tmp_path / "plan.toml"
    plan.write_text('[analysis]\nmetrics = ["max_force_n"]\ncomparisons = [["d5-l1_1", "d60-l1_1"]]\n')
    study = plan_study(_protocol(tmp_path), tmp_path / "study", analysis_plan=plan)
    assert (study / "analysis.toml").read_text() == plan.read_text()
    (study / "analysis.toml").write_text(plan.read_text().replace("max_force_n", "work_j"))
    with pytest.raises(StudyError, match="analysis.toml is missing or changed"):
        run_study(study)
    bad = tmp_path / "bad.toml"
    bad.write_text("[analysis]\nmetrics = []\n")
    with pytest.raises(StudyError, match="metrics"):
        plan_study(_protocol(tmp_path), tmp_path / "other", analysis_plan=bad)
    assert not (tmp_path / "other").exists()


def test_a_missing_log_is_refused_whatever_the_trial_s_status(tmp_path: Path) -> None:
    """Every finished status keeps its log's checksum, a timed-out or failed trial's as well."""
    import shutil
    import sqlite3

    from study.studies.catalog import FINISHED

    study = plan_study(_protocol(tmp_path, duration=0.3), tmp_path / "study")
    run_study(study)
    log = next((study / "trials").glob("*.mcap"))
    kept = tmp_path / "kept.mcap"
    shutil.copyfile(log, kept)
    for status in FINISHED:
        with sqlite3.connect(study / "catalog.sqlite") as db:
            db.execute("UPDATE trials SET status = ? WHERE trial_id = ?", (status, log.stem))
        log.unlink()
        with pytest.raises(StudyError, match="is missing"):
            open_study(study)
        shutil.copyfile(kept, log)
        cat, _, _ = open_study(study)  # restored: accepted again
        cat.close()
