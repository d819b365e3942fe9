"""`study bench`: the rows it prints are there, in the order the CLI relies on, and finite."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from study.bench import run_bench


def test_bench_rows_are_ordered_and_positive() -> None:
    rows = run_bench(steps=200)
    names = [r.name for r in rows]
    assert names[0].startswith("floor") and "rigid" in names[0]
    assert names[1].startswith("floor") and "elastic" in names[1]
    assert names[2].startswith("full loop, rigid") and names[3].startswith("full loop")
    assert any("DCI gradient" in n and "(used)" in n for n in names)
    assert all(np.isfinite(r.us_per_step) and r.us_per_step > 0 for r in rows)


@pytest.mark.slow
def test_trial_bench_rows_have_their_floors_and_the_log_meets_its_byte_target() -> None:
    from study.bench import RAW_METRIC_NUMBERS, trial_bench

    rows = trial_bench(writing_s=4.0)
    assert [r.unit for r in rows] == ["us", "us", "s", "kB", "us", "s", "us"]
    assert all(np.isfinite(r.figure) and r.figure > 0 and np.isfinite(r.floor) and r.floor > 0 for r in rows)
    log = rows[3]
    # bytes are not a timing: the default log of a writing trial is within the target, and above
    # the raw numbers the metrics need (float64 noise does not compress below ~6 bytes a number)
    assert log.floor == RAW_METRIC_NUMBERS * 8.0
    assert 0.5 * log.floor < log.figure <= 250.0
    # CPU rows: a trial's CPU per step cannot be below the physics + dynamics it runs each step,
    # and a process's CPU not below the imports it shares with the floor
    assert rows[4].figure > rows[4].floor and rows[5].figure > rows[5].floor


def test_the_fresh_copy_runs_its_own_sources_without_any_numba_cache(tmp_path: Path) -> None:
    from study.bench import fresh_copy

    copy = fresh_copy(tmp_path)
    assert not list(copy.rglob("__pycache__")) and (copy / "protocols" / "writing-task.toml").exists()
    where = subprocess.run(
        [sys.executable, "-c", "import study.warmup; print(study.warmup.__file__)"],
        env={**os.environ, "PYTHONPATH": str(copy)}, cwd=copy, capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    assert Path(where).is_relative_to(tmp_path)


@pytest.mark.slow
def test_the_cold_demo_row_compiles_from_nothing_and_is_slower_than_the_warm_demo() -> None:
    from study.bench import cold_demo_row

    row = cold_demo_row()
    assert row.unit == "s" and 0 < row.floor < row.figure  # ~25 s of compiling on two workers
