"""Metrics recomputed from the MCAP logs alone agree with the runner's results (issue 6 item 1)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.analysis.log_metrics import metrics_from_log
from study.protocols import load_protocol
from study.runner import resolve_cohort, run_protocol, sample_subjects

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    ("file", "overrides"),
    [
        ("writing-task.toml", ["subjects.n=1", "subjects.training_repetitions=0", "protocol.repetitions=1"]),
        ("one-dof.toml", ["protocol.duration_s=5"]),
    ],
)
def test_metrics_from_logs_equal_the_runners(tmp_path: Path, file: str, overrides: list[str]) -> None:
    proto = load_protocol(ROOT / "protocols" / file, overrides)
    table = run_protocol(proto, tmp_path / "run", jobs=2)
    subjects = sample_subjects(proto, resolve_cohort(proto))
    metric_cols = ["time_s", "length_error_m", "path_length_m", "area_error_m2", "mean_force_n"]
    metric_cols += ["max_force_n", "work_j", "settle_force_sign_changes"]
    metric_cols += ["undrawn_m", "centroid_offset_m", "task_completed"]  # issue 9 item 4
    checked = 0
    undrawn = 0
    for _, row in table.iterrows():
        again = metrics_from_log(tmp_path / "run" / "trials" / f"{row['trial_id']}.mcap", proto, subjects)
        for col in metric_cols:
            if col in again and col in row and not (pd.isna(row[col]) and math.isnan(again[col])):
                assert again[col] == pytest.approx(float(row[col]), rel=1e-6, abs=1e-9), (
                    row["trial_id"],
                    col,
                )
                checked += 1
                undrawn += col == "undrawn_m"
    assert checked >= len(table) * 3
    if proto.meta.task == "writing":
        assert undrawn == len(table)
        assert table["undrawn_m"].between(0.0, table["reference_length_m"]).all()


def test_the_lean_default_log_gives_exactly_the_metrics_of_the_full_rate_log(tmp_path: Path) -> None:
    """Reference: the same trial logged with every topic at 1 kHz (``logging.slow_decimation = 1``,
    the log before issue 13), and the runner's metrics of its in-memory series."""
    from study.logs import read_trial_log
    from study.runner import run_trial, trials
    from study.tasks.metrics import TaskMetrics

    short = [
        "subjects.n=1",
        "subjects.training_repetitions=0",
        "protocol.repetitions=1",
        "protocol.duration_s=7",
    ]
    scores = {}
    for name, extra in (("lean", []), ("full", ["logging.slow_decimation=1"])):
        proto = load_protocol(ROOT / "protocols" / "writing-task.toml", [*short, *extra])
        subjects = sample_subjects(proto, resolve_cohort(proto))
        out = run_trial(next(trials(proto, subjects)), log_path=tmp_path / f"{name}.mcap")
        log = read_trial_log(tmp_path / f"{name}.mcap")
        assert log.metadata is not None and log.metadata.slow_decimation == (50 if name == "lean" else 1)
        assert len(log["/tool/pose"]) == len(out.frame)
        scores[name] = metrics_from_log(tmp_path / f"{name}.mcap", proto, subjects)
        scores[f"{name}-runner"] = {k: float(out.row[k]) for k in TaskMetrics.__dataclass_fields__}  # type: ignore[arg-type]
    assert len(read_trial_log(tmp_path / "lean.mcap")["/joint_states"]) == -(-len(out.frame) // 50)
    np.testing.assert_equal(scores["full-runner"], scores["lean-runner"])  # the same trial (nan == nan)
    assert scores["lean"]["path_length_m"] > 0.05  # the pen drew
    for name in TaskMetrics.__dataclass_fields__:
        lean, full, runner = scores["lean"][name], scores["full"][name], scores["lean-runner"][name]
        assert lean == full or (math.isnan(lean) and math.isnan(full)), name
        # the log's stamps are whole nanoseconds: the work's dt (their median step) differs in the 13th digit
        assert lean == pytest.approx(runner, rel=1e-11, abs=1e-15) or math.isnan(runner), name
