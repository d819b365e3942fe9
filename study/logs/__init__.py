"""Trial logs: one MCAP file per trial (ROS 2 profile), read back as DataFrames, replayed in Rerun.

The format (topics, types, fields, units, frames) is documented in ``docs/log-format.md``.
`log_to_rerun` and `replay` import Rerun (half a second) on first use only: a run that writes
logs does not pay for it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from study.logs.cost import log_cost_per_step_us
from study.logs.exceptions import LogError, LogFormatError, LogWriteError
from study.logs.metadata import ROBOTS, TrialLogMetadata
from study.logs.reader import TrialLog, read_trial_log, to_recorder_frame
from study.logs.schemas import TOPICS, Topic
from study.logs.writer import TrialLogWriter, write_trial_log

if TYPE_CHECKING:
    from study.logs.rerun_recording import log_to_rerun, replay


def __getattr__(name: str) -> Any:
    if name in ("log_to_rerun", "replay"):
        from study.logs import rerun_recording

        return getattr(rerun_recording, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ROBOTS",
    "TOPICS",
    "LogError",
    "LogFormatError",
    "LogWriteError",
    "Topic",
    "TrialLog",
    "TrialLogMetadata",
    "TrialLogWriter",
    "log_cost_per_step_us",
    "log_to_rerun",
    "read_trial_log",
    "replay",
    "to_recorder_frame",
    "write_trial_log",
]
