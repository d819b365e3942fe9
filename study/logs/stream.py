"""Streaming a trial's log while it runs: a `Recorder` that hands its rows to a `TrialLogWriter`.

Every ``flush_steps`` control steps the new rows (and the task events that happened among them,
in time order) go to the writer, which writes a compressed chunk whenever its block fills; a
process killed mid-trial therefore leaves a file whose complete chunks standard MCAP tools read.
`close` writes the rest, the summary and the index (``finally`` in the runner).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from study.control.controller import ControlOutput
from study.logs.blocks import SERIES_COLUMNS, append_row
from study.logs.writer import TrialLogWriter
from study.sim.recorder import COLUMNS, FloatArray, Recorder

if TYPE_CHECKING:  # the type only (the task layer is not the log's dependency)
    from study.tasks.task import LogState

_NAN3 = np.full(3, np.nan)
_NAN33 = np.full((3, 3), np.nan)
_NO_STATE: LogState = (_NAN3, float("nan"), _NAN33, _NAN3)


class EventLike(Protocol):
    """A task event (`study.tasks.task.Event`)."""

    @property
    def t_s(self) -> float: ...

    @property
    def name(self) -> str: ...

    @property
    def detail(self) -> str: ...


class StreamingRecorder(Recorder):
    """A `Recorder` whose rows also stream to ``writer`` every ``flush_steps`` steps.

    The rows are kept in the writer's block layout (``writer.cols``, `study.logs.blocks.Columns`):
    one kernel call (`append_row`) per step writes the whole row, the first `SERIES_COLUMNS`
    columns are the `Recorder`'s time series (``data`` is a view of them, so `frame` is
    `Recorder.frame`), ``q``, ``dq``, ``tau``, ``R``, ... are views of the others, and a flush hands
    the writer a view of the new rows (`TrialLogWriter.extend_rows`).

    Args:
        capacity, n_joints: As `Recorder`.
        writer: The open trial log.
        events: A callable returning the task's events so far (objects with t_s, name, detail).
        efforts: Log the joint command as effort (False for position references: ``tau`` NaN).
        flush_steps: Steps between hand-overs to the writer.
        rotation: The tool orientation now, (3, 3) (None: NaN).
        state: The task's log state now (`study.tasks.task.LogState`; None: NaN).
    """

    def __init__(
        self,
        capacity: int,
        n_joints: int,
        writer: TrialLogWriter,
        events: Callable[[], Sequence[EventLike]],
        efforts: bool = True,
        flush_steps: int = 250,
        rotation: Callable[[], FloatArray] | None = None,
        state: Callable[[], LogState] | None = None,
    ) -> None:
        # Not `Recorder.__init__`: the same attributes, as views of one array in the writer's layout.
        cols = writer.cols
        if cols.n != n_joints or cols.index("t_s", "x", "v", "f_applied", "f_estimated", "dci",
                                            "manipulability", "damping", "mass",
                                            "vibration_index") != list(range(len(COLUMNS))):  # fmt: skip
            raise ValueError("the writer's block layout does not start with the recorder's COLUMNS")
        self.rows = np.full((capacity, cols.width), np.nan)
        self.data = self.rows[:, :SERIES_COLUMNS]
        self.q, self.dq, self.tau = (self.rows[:, cols.slices[name]] for name in ("q", "dq", "tau"))
        self.R = self.rows[:, cols.slices["R"]].reshape(capacity, 3, 3)
        self.hand_target = self.rows[:, cols.slices["hand_target"]]
        self.sigma = self.rows[:, cols.slices["sigma"].start]
        self.stiffness = self.rows[:, cols.slices["stiffness"]].reshape(capacity, 3, 3)
        self.reference = self.rows[:, cols.slices["reference"]]
        self.count = 0
        self._rotation: Callable[[], FloatArray] = (lambda: _NAN33) if rotation is None else rotation
        self._state: Callable[[], LogState] = (lambda: _NO_STATE) if state is None else state
        self._no_effort = None if efforts else np.full(n_joints, np.nan)
        self.writer = writer
        self._events = events
        self._flush_steps = max(int(flush_steps), 1)
        self._done = 0
        self._events_done = 0

    def append(
        self,
        t_s: float,
        x: FloatArray,
        v: FloatArray,
        f_applied: FloatArray,
        out: ControlOutput,
        vibration_index: float,
        q: FloatArray,
        dq: FloatArray,
        command: FloatArray,
    ) -> None:
        """`Recorder.append` with the tool orientation and the task's state: one row of
        ``rows``, one kernel call."""
        k = self.count
        if k < self.rows.shape[0]:
            hand, sigma, K, ref = self._state()
            append_row(
                self.rows, k, t_s, q, dq, command if self._no_effort is None else self._no_effort, x,
                self._rotation(), v, _NAN3, f_applied, out.force_estimate_n, out.damping_ns_per_m,
                out.mass_kg, out.dci, out.manipulability, vibration_index, hand, sigma, K, ref,
            )  # fmt: skip
            self.count = k + 1
        if self.count - self._done >= self._flush_steps:
            self.flush()

    def flush(self) -> None:
        """Hand the rows recorded since the last flush, and the events among them, to the writer."""
        events = sorted(list(self._events())[self._events_done :], key=lambda e: float(e.t_s))
        t = self.data[: self.count, 0]
        for e in events:
            self._rows(int(np.searchsorted(t, float(e.t_s), side="left")))
            self.writer.event(float(e.t_s), str(e.name), str(e.detail))
        self._events_done += len(events)
        self._rows(self.count)

    def _rows(self, upto: int) -> None:
        lo = self._done
        if upto <= lo:
            return
        self.writer.extend_rows(self.rows[lo:upto])
        self._done = upto
