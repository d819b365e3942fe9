"""What a task gives the engine for one trial: the human, the environment, events and scores.

A `TrialTask` is built by a task module (`study.tasks.writing`, `study.tasks.one_dof`, ...) for
one trial. The engine asks it each step for the force of the human (or scripted operator) on
the tool, the force of the environment (a table), and whether the task is complete; after the
trial the runner asks it for the metrics of the recorded time series. Events (pen down, start,
complete, ...) are kept with their time for the logs.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.sim.sources import WrenchSource

FloatArray = NDArray[np.float64]
_ZERO = np.zeros(3)


_NAN3 = np.full(3, np.nan)
_NAN33 = np.full((3, 3), np.nan)

LogState = tuple[FloatArray, float, FloatArray, FloatArray]
"""Per-step task state for the logs (`TrialTask.log_state`): the hand target [m] (3,), sigma,
the arm stiffness [N/m] (3, 3) and the reference point [m] (3,), NaN where there is none (a plain
tuple: read every control step, it is built without a dataclass's constructor)."""


@dataclass(frozen=True)
class Event:
    """Something that happened during a trial, at simulated time ``t_s``."""

    t_s: float
    name: str
    detail: str = ""


class TrialTask(ABC):
    """One trial of a task.

    Attributes:
        source: The human or scripted operator (its force is what the logs call "applied").
        events: Events so far, in time order.
        has_goal: The task ends by reaching a goal (`update` returns True); running out of the
            protocol's duration before then is a ``timeout``. False: the trial is a fixed-time
            probe, complete at its duration.
    """

    source: WrenchSource
    has_goal: bool = False

    def __init__(self) -> None:
        self.events: list[Event] = []

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        """Start of the trial with the tool at x0 [m]."""
        self.events = []
        self.source.reset(x0, dt_s)

    def environment(self, t_s: float, x: FloatArray, v: FloatArray) -> FloatArray:
        """Force of the environment on the tool [N] (default: none)."""
        return _ZERO

    def update(self, t_s: float, x: FloatArray, v: FloatArray) -> bool:
        """Track the task after a step; True once it is complete (the trial then ends)."""
        return False

    def log_state(self) -> LogState:
        """What the logs show of the task now: the subject's hand target, co-contraction and arm
        stiffness (from ``self.subject``, a `study.subjects.Subject`, when the task has one), and
        the reference point on the path (`reference_point`); NaN where there is none. The arrays
        are the subject's and the task's own (the caller copies them at once)."""
        subject = getattr(self, "subject", None)
        reference = self.reference_point()
        ref = _NAN3 if reference is None else reference
        if subject is None or not hasattr(subject, "target"):
            return _NAN3, math.nan, _NAN33, ref
        return subject.target, subject.sigma, subject.K, ref

    def reference_point(self) -> FloatArray | None:
        """The reference point on the task's path now (None: the task has no path)."""
        return None

    def event(self, t_s: float, name: str, detail: str = "") -> None:
        self.events.append(Event(t_s, name, detail))

    def end(self, t_s: float, status: str, reason: str = "") -> None:
        """Record how the trial ended, at ``t_s``: an event named after a ``status`` other than
        ``completed`` (``timeout``, ``limit``, ...) with its reason, or ``end`` for a fixed-time
        task that ran its duration (a task with a goal logged its own ``complete``)."""
        if status != "completed":
            self.event(t_s, status, reason)
        elif not self.has_goal:
            self.event(t_s, "end", "duration reached")

    def event_time(self, name: str) -> float:
        """Time of the first event called ``name`` (nan if none)."""
        return next((e.t_s for e in self.events if e.name == name), float("nan"))

    @abstractmethod
    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        """Scores of the trial from its time series (columns of `study.sim.recorder.COLUMNS`)."""
