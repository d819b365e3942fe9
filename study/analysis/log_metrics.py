"""Metrics from trial logs alone: the runner's scores recomputed from the documented MCAP format.

A trial logged on a real robot in the same format is scored by the same code: the task of the
trial is rebuilt from the protocol (its path, table, subject's start point), given the logged
events (pen down, complete, ...), and asked for the metrics of the logged time series.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from study.logs import read_trial_log, to_recorder_frame
from study.protocols import Protocol
from study.subjects.params import SubjectParams
from study.tasks.registry import build_task
from study.tasks.task import Event
from study.trial_spec import TrialSpec


class _LoggedStart:
    """Stands in for the plant when a task is rebuilt: the tool where the log starts."""

    def __init__(self, x0: np.ndarray) -> None:
        self._x0 = x0

    def tool_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self._x0.copy(), np.zeros(3)


def metrics_from_log(
    log_path: Path,
    protocol: Protocol,
    subjects: list[SubjectParams] | None = None,
    key: dict[str, str] | None = None,
) -> dict[str, float]:
    """The task metrics of a logged trial (condition codes resolved with ``key`` if blinded)."""
    log = read_trial_log(log_path)
    if log.metadata is None:
        raise ValueError(f"{log_path} has no trial metadata (protocol, condition, subject)")
    meta = log.metadata
    frame = to_recorder_frame(log)
    name = (key or {}).get(meta.condition, meta.condition)
    index = next((i for i, c in enumerate(protocol.conditions) if c.name == name), None)
    if index is None:
        raise ValueError(f"{log_path}: condition {name!r} is not in protocol {protocol.meta.name!r}")
    people = {s.subject_id: (i, s) for i, s in enumerate(subjects or [])}
    si, subject = people.get(meta.subject, (0, None))
    spec = TrialSpec(
        protocol, protocol.conditions[index], index, subject, si,
        int(meta.extra.get("repetition", 0)), meta.extra.get("training", "false") == "true",
    )  # fmt: skip
    x0 = frame[["x_m", "y_m", "z_m"]].iloc[0].to_numpy(dtype=float)
    task = build_task(spec, _LoggedStart(x0), np.random.default_rng(0))  # type: ignore[arg-type]
    events = log.topics.get("/task/events", pd.DataFrame(columns=["t_s", "name", "detail"]))
    task.events = [Event(float(e.t_s), str(e.name), str(e.detail)) for e in events.itertuples()]
    return task.metrics(frame)
