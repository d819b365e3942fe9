"""A study planned from a resolved protocol.toml, which now holds a ``[logging]`` table (issue 13),
resumes as the same protocol, and its logs follow that table."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd
import pytest

from study.logs import read_trial_log
from study.protocols import dump_toml, load_protocol
from study.studies.folder import StudyError, open_study, plan_study, run_study

ROOT = Path(__file__).resolve().parent.parent


def _resolved(tmp_path: Path) -> Path:
    """What `study run` writes as DIR/protocol.toml (defaults filled in), with [logging] set to
    values other than the defaults: slow topics on one step in 5, no message indexes."""
    overrides = ["protocol.duration_s=0.3", "protocol.repetitions=1", "logging.slow_decimation=5",
                 "logging.message_indexes=false"]  # fmt: skip
    proto = load_protocol(ROOT / "protocols" / "one-dof.toml", overrides)
    path = tmp_path / "resolved.toml"
    path.write_text(dump_toml(proto.to_dict()))
    return path


def test_a_resolved_protocol_with_a_logging_table_resumes_unchanged(tmp_path: Path) -> None:
    source = _resolved(tmp_path)
    assert tomllib.loads(source.read_text())["logging"] == {
        "slow_decimation": 5, "message_indexes": False, "csv": False}  # fmt: skip
    study = plan_study(source, tmp_path / "study", seed=4)
    _, proto, _ = open_study(study)
    assert (proto.logging.slow_decimation, proto.logging.message_indexes) == (5, False)
    table = run_study(study)
    assert (table["status"] == "completed").all() and len(table) == len(proto.conditions)
    again = run_study(study)  # resumed: the same protocol, nothing left to run
    pd.testing.assert_frame_equal(table, again)
    log = read_trial_log(study / "trials" / f"{table['trial_id'].iloc[0]}.mcap")
    assert log.metadata is not None and log.metadata.slow_decimation == 5
    n = len(log["/tool/pose"])
    assert len(log["/joint_states"]) == -(-n // 5)


def test_a_changed_logging_table_after_planning_is_refused(tmp_path: Path) -> None:
    study = plan_study(_resolved(tmp_path), tmp_path / "study")
    frozen = study / "protocol.toml"
    frozen.write_text(frozen.read_text().replace("slow_decimation = 5", "slow_decimation = 6"))
    with pytest.raises(StudyError, match="changed after planning"):
        run_study(study)
