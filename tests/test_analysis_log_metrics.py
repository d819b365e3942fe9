"""Metrics recomputed from the MCAP logs alone agree with the runner's results (issue 6 item 1)."""

from __future__ import annotations

import math
from pathlib import Path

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
