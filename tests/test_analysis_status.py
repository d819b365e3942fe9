"""Per-status summaries of a results table, against the reason strings the monitor really writes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from study.analysis.status import cause, left_out, missing_subjects, status_summary, status_table
from study.control.safety import SafetyLimits, SafetyMonitor


def _verdict_reason(code: int, value: float, q_deg: tuple[float, ...] = (0.0,) * 7) -> str:
    """A reason string produced by the safety monitor itself (not typed by hand)."""
    mon = SafetyMonitor(SafetyLimits(q_min_rad=(-2.0,) * 7, q_max_rad=(2.0,) * 7))
    mon.reset(0.001)
    return mon._verdict(code, value, np.radians(np.asarray(q_deg)), 0.0).reason


def test_causes_of_the_monitors_reasons() -> None:
    from study.control import safety

    joint = _verdict_reason(safety._JOINT, 5.0, (0, 0, 0, 0, 0, 120.4, 0))
    assert joint.startswith("joint limit") and cause(joint) == "joint 6"
    assert cause(_verdict_reason(safety._FORCE, 258.6)) == "force limit"
    assert cause(_verdict_reason(safety._SPEED, 2.0)) == "speed limit"
    assert cause(_verdict_reason(safety._VIBRATION, 9.1)) == "vibration"
    assert cause(_verdict_reason(safety._GROWTH, 0.3)) == "growing oscillation"
    assert cause(_verdict_reason(safety._EXCURSION, 1.2)) == "divergence"
    assert cause(_verdict_reason(safety._NONFINITE, 0.0)) == "divergence"
    assert cause("simulation diverged at t = 0.0040 s (non-finite joint state)") == "divergence"
    assert cause("ValueError: q0_deg has 7 values") == "ValueError"  # run_trial's failed reasons
    assert cause("task not finished in 120 s: 2.7 cm short of P2") == "task not finished"
    timeout = "time-out: the task was not complete after the protocol's duration_s = 120 s"  # engine
    assert cause(timeout) == ""  # the status `timeout` says it: "1 timeout", not "1 timeout (time-out)"
    assert cause("") == "" and cause(float("nan")) == ""


def _results() -> pd.DataFrame:
    rows = [
        ("S1-var-r01", "var", False, "completed", ""),
        ("S1-var-r02", "var", False, "limit", "joint limit: joint 6 at 120.4 deg"),
        ("S2-var-r01", "var", False, "limit", "joint limit: joint 6 at 121.0 deg"),
        ("S2-hconst-r01", "hconst", False, "unstable", "vibration index 9.12 > 8.0 for 0.3 s"),
        ("S2-hconst-r02", "hconst", False, "timeout", "time-out: the task was not complete after 45 s"),
        ("S1-hconst-r01", "hconst", False, "completed", ""),
        ("S1-hconst-r02", "hconst", False, "paused", ""),  # a status string added later
        ("S1-var-t01", "var", True, "limit", "force limit: 258.6 N > 150.0 N"),  # training
    ]
    df = pd.DataFrame(rows, columns=["trial_id", "condition", "training", "status", "reason"])
    df["subject"] = df["trial_id"].str[:2]
    return df


def test_summary_line_counts_every_trial_with_causes() -> None:
    line = status_summary(_results())
    assert line == (
        "2 completed, 1 unstable (vibration), 3 limit (2x joint 6, 1x force limit), 1 timeout, 1 paused"
    )
    assert status_summary(_results().iloc[:0]) == "no trials"
    only = _results().iloc[[0, 1, 2]]
    assert status_summary(only) == "1 completed, 2 limit (joint 6)"


def test_table_by_condition_and_status() -> None:
    table = status_table(_results()).set_index("condition")
    assert list(table.columns) == [
        "completed", "unstable", "limit", "timeout", "failed", "paused", "total", "causes",
    ]  # fmt: skip
    assert table.loc["var", ["completed", "limit", "total"]].tolist() == [1, 2, 3]  # training left out
    assert table.loc["hconst", ["completed", "unstable", "timeout", "paused", "failed"]].tolist() == [
        1,
        1,
        1,
        1,
        0,
    ]
    assert table.loc["var", "causes"] == "limit: joint 6"
    assert table.loc["hconst", "causes"] == "unstable: vibration; timeout; paused"
    assert table.loc["all", "total"] == 7
    with_training = status_table(_results(), include_training=True).set_index("condition")
    assert with_training.loc["var", "limit"] == 3
    assert with_training.loc["var", "causes"] == "limit: 2x joint 6, 1x force limit"


def test_left_out_lists_each_measured_trial_that_did_not_complete() -> None:
    out = left_out(_results())
    expected = {"S1-var-r02", "S2-var-r01", "S2-hconst-r01", "S2-hconst-r02", "S1-hconst-r02"}
    assert set(out["trial_id"]) == expected and len(out) == len(expected)
    assert out.set_index("trial_id").loc["S2-var-r01", "cause"] == "joint 6"


def test_missing_status_column_is_named() -> None:
    with pytest.raises(KeyError, match="no 'status' column"):
        status_summary(pd.DataFrame({"condition": ["a"]}))


def test_missing_subjects_lists_pairs_without_a_completed_trial() -> None:
    res = _results()
    res = res[res["trial_id"] != "S1-hconst-r01"]  # S1 keeps only its 'paused' hconst trial
    res = pd.concat([res, res.iloc[[0]].assign(trial_id="S3-var-r01", subject="S3")])  # S3: var only
    missing = missing_subjects(res).set_index(["subject", "condition"])
    assert set(missing.index) == {("S2", "var"), ("S2", "hconst"), ("S1", "hconst"), ("S3", "hconst")}
    assert missing.loc[("S2", "var"), "statuses"] == "1 limit (joint 6)"  # S1-var-r01 completed: not listed
    assert missing.loc[("S3", "hconst"), "statuses"] == "no measured trial"
    assert missing.loc[("S3", "hconst"), "n_measured"] == 0
    assert missing.loc[("S1", "hconst"), "statuses"] == "1 paused"
