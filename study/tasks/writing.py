"""The writing task of 000 Section VII: a subject guides a marker along a path on a table.

The path (lines, arcs, sharp corners; `study.tasks.path`) is drawn on a horizontal sheet of
paper on the desk, a few millimetres below the pen tip's initial position, at one place for every
subject: its origin at ``origin_offset_m`` (x, y) from the initial pen tip (000 Section VII-B:
one path on a paper sheet, the initial configuration q_i "chosen to facilitate the execution of
the writing task"). Each subject starts at the point of the closed figure it prefers (000
Section VII-B: "the best fitting starting point of the path"): it first carries the pen, lifted
`APPROACH_CLEARANCE_M` above the paper, from where q_i holds it to over that point (the
subject's `approach`, with its own arm, pace and delays), presses it down there and, once it sees
the pen on the paper, traces the figure once, back to its starting point.

* Events: ``approach`` (the carry begins; the distance to the start point), ``press`` (the pen
  over the start point, the subject pushes it down), ``pen_down``, then ``complete``.
* Pen-down is the first contact with the paper after the approach (a touch while the pen is
  carried would be logged as ``touch``; it starts nothing).
* Completion is the whole figure traced: the pen, down on the paper, has progressed along the
  figure to within ``completion_tol_m`` of its end (the start point, after going round), and it
  is within `END_REACH_M` of that point (its distance across the path is an accuracy, not a
  completeness matter: the area and centroid metrics measure it).
* Execution time H runs from pen-down to completion; the length error is eq. (21) of 000 over
  the pen-down stretches; ``undrawn_m`` is the part of the figure the ink does not cover (pen-up
  gaps, and what is left at the start and the end; `study.tasks.metrics`).
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.protocols.schema import WritingSpec
from study.sim.sources import WrenchSource
from study.subjects.params import SubjectParams
from study.subjects.path_table import PathTable
from study.subjects.subject import Subject
from study.tasks.metrics import TaskMetrics, advance_progress, path_metrics
from study.tasks.path import Piece, PlanarPath, arc_grid
from study.tasks.program import parse_program
from study.tasks.registry import TaskKind, register
from study.tasks.table import Table
from study.tasks.task import TrialTask

if TYPE_CHECKING:
    from study.robots.plant import Plant
    from study.trial_spec import TrialSpec

FloatArray = NDArray[np.float64]

SAMPLE_SPACING_M = 0.001
"""Spacing of the reference samples the pen's progress and the metrics are measured on [m]."""

APPROACH_CLEARANCE_M = 0.02
"""Height above the paper at which a subject carries the pen to its start point [m] (a writer
lifts the pen clear of the sheet to move it; 1 cm, five times the initial gap of the protocols)."""

END_REACH_M = 0.01
"""How far from the figure's end point (across the path, as anywhere on the figure) the pen may
pass and still close the figure; how far along the path it may stop short is ``completion_tol_m``
[m]."""


class LoopFrom:
    """A closed `PlanarPath` traversed once starting at arc length ``s0`` (the subject's start)."""

    def __init__(self, path: PlanarPath, s0_m: float) -> None:
        self.base = path
        self.s0 = float(s0_m) % path.length
        self._length = path.length

    @property
    def length(self) -> float:
        return self._length

    @property
    def table(self) -> PathTable:
        """This traversal as a segment table (the compiled kernels of `study.subjects.path_table`)."""
        return self.base.table.looped(self.s0)

    def _s(self, s: float) -> float:
        s = min(max(s, 0.0), self._length)
        return (self.s0 + s) % self._length if s < self._length else self.s0

    def point(self, s: float) -> FloatArray:
        return self.base.point(self._s(s))

    def tangent(self, s: float) -> FloatArray:
        return self.base.tangent(self._s(s) if s < self._length else self.s0 - 1e-9)

    def curvature(self, s: float) -> float:
        return self.base.curvature(self._s(s))

    def via_s(self) -> list[float]:
        """Sharp corners in this traversal's arc length, plus both ends (the subject stops there)."""
        corners = sorted((c - self.s0) % self._length for c in (*self.base.corner_s, 0.0))
        inner = [c for c in corners if 1e-6 < c < self._length - 1e-6]
        return [0.0, *inner, self._length]

    def sample_s(self, ds_m: float = 0.001) -> FloatArray:
        """Arc lengths at most ``ds_m`` apart with every sharp corner and both ends (`arc_grid`)."""
        return arc_grid(self._length, self.via_s(), ds_m)

    def sample(self, ds_m: float = 0.001) -> FloatArray:
        """The points at `sample_s`, (k, 3)."""
        return np.array([self.point(s) for s in self.sample_s(ds_m)])


class _SubjectWithPress(WrenchSource):
    """The subject's arm force plus the steady downward push that keeps the marker on the paper,
    from the end of the subject's approach (the pen carried in the air is not pressed)."""

    def __init__(self, subject: Subject, press_n: float) -> None:
        self.subject = subject
        self.press = np.array([0.0, 0.0, -press_n])

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        self.subject.reset(x0, dt_s)

    def wrench(self, t_s: float, x: FloatArray, v: FloatArray) -> FloatArray:
        f = self.subject.wrench(t_s, x, v)
        return f if self.subject.approaching else f + self.press


class WritingTask(TrialTask):
    """One writing trial of one subject.

    Args:
        pieces: The figure (closed).
        pen_start_m: Initial pen-tip position (3,) [m] (the robot at q_i).
        origin_offset_m: The figure's origin (its first point before the heading's rotation) in
            x, y relative to the initial pen tip, and the paper's height relative to it in z [m]
            (negative: below); the same for every subject.
        start_fraction: Where on the figure the subject starts, as a fraction of its length.
        params: The subject.
        rng: The trial's generator.
        repetition: Index of the trial of this subject and condition (training effect).
        heading_deg: Orientation of the figure on the table.
        scale: Scale of the figure.
        press_force_n, pen_down_tol_m, completion_tol_m, friction: See `WritingSpec`.
        law: Time law of the subject's hand target.
        hand: Hand model of the subject.
    """

    has_goal = True  # trace the whole figure (a trial out of time is a timeout)

    def __init__(
        self,
        pieces: Sequence[Piece],
        pen_start_m: FloatArray,
        origin_offset_m: Sequence[float],
        start_fraction: float,
        params: SubjectParams,
        rng: np.random.Generator,
        repetition: int = 0,
        heading_deg: float = 0.0,
        scale: float = 1.0,
        press_force_n: float = 2.0,
        pen_down_tol_m: float = 0.0005,
        completion_tol_m: float = 0.002,
        friction: float = 0.2,
        law: str = "min_jerk",
        hand: str = "grip",
    ) -> None:
        super().__init__()
        from study.tasks.path import scaled

        pen = np.asarray(pen_start_m, dtype=float)
        offset = np.asarray(origin_offset_m, dtype=float)
        if offset.shape != (3,):
            raise ValueError(f"origin_offset_m must be (x, y, z), got {origin_offset_m!r}")
        z_paper = float(pen[2] + offset[2])
        figure = PlanarPath(tuple(pen[:2] + offset[:2]), heading_deg, scaled(pieces, scale), z_paper)
        if not figure.is_closed(1e-4):
            raise ValueError("the writing figure must be a closed path (end at its start)")
        self.figure = figure
        self.path = LoopFrom(figure, (start_fraction % 1.0) * figure.length)
        self.table = Table(z_paper, friction=friction)
        self.pen_down_tol_m = pen_down_tol_m
        self.subject = Subject(
            params,
            self.path,  # type: ignore[arg-type]
            rng,
            repetition=repetition,
            law=law,
            hand=hand,  # type: ignore[arg-type]
            view_normal=(0.0, 0.0, 1.0),
            start_when=self.on_paper,
            approach_clearance_m=APPROACH_CLEARANCE_M,
        )
        self.source = _SubjectWithPress(self.subject, press_force_n)
        self.completion_tol_m = completion_tol_m
        self.samples_s = self.path.sample_s(SAMPLE_SPACING_M)
        self.samples = np.array([self.path.point(s) for s in self.samples_s])
        self._samples_xy = self.samples[:, :2]  # a view, taken once (not per step)
        self._progress_i = 0
        self._pen_down = False
        self._was_down = False

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        super().reset(x0, dt_s)
        self._progress_i = 0
        self._pen_down = False
        self._was_down = False
        self._approaching = self.subject.approaching
        self._touched = False
        self.event(0.0, "start", f"subject {self.subject.params.subject_id}")
        if self._approaching:
            gap_m = float(np.hypot(*(self.path.point(0.0)[:2] - np.asarray(x0, dtype=float)[:2])))
            self.event(0.0, "approach", f"to the start point {100.0 * gap_m:.1f} cm away, pen lifted")

    def environment(self, t_s: float, x: FloatArray, v: FloatArray) -> FloatArray:
        return self.table.force(x, v)

    def on_paper(self, x: FloatArray) -> bool:
        """The pen at ``x`` touches the paper (within ``pen_down_tol_m``)."""
        return self.table.in_contact(x, self.pen_down_tol_m)

    def update(self, t_s: float, x: FloatArray, v: FloatArray) -> bool:
        down = self.on_paper(x)
        if self._approaching:
            if not self.subject.approaching:
                self._approaching = False
                self.event(t_s, "press", "pen over the start point")
            else:
                if down and not self._touched:
                    self._touched = True
                    self.event(t_s, "touch", "pen on the paper during the approach")
                return False
        if down and not self._pen_down:
            self._pen_down = True
            self.event(t_s, "pen_down")
        elif down != self._was_down and self._pen_down:
            self.event(t_s, "pen_down" if down else "pen_up", "again" if down else "")
        self._was_down = down
        if not self._pen_down:
            return False
        # progress: closest sample ahead of the last one (`advance_progress`)
        self._progress_i = advance_progress(self._samples_xy, self._progress_i, x)
        if down and self.traced(x):
            self.event(t_s, "complete")
            return True
        return False

    def traced(self, x: FloatArray) -> bool:
        """The pen at ``x`` has gone round the whole figure: its progress is within
        ``completion_tol_m`` of the end (in arc length) and it is within `END_REACH_M` of the end
        point (in the plane)."""
        left_m = self.path.length - float(self.samples_s[self._progress_i])
        if not left_m <= self.completion_tol_m + 1e-12:  # checked first: the distance costs ~3 us
            return False
        return float(np.hypot(*(x[:2] - self.samples[-1, :2]))) <= END_REACH_M

    def reference_point(self) -> FloatArray:
        """The point of the figure the pen has reached (its progress along the path)."""
        return self.samples[self._progress_i]

    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        if frame.empty:
            return {}
        pen = frame["z_m"].to_numpy() <= self.table.z_m + self.pen_down_tol_m
        done = self.event_time("complete")
        m = path_metrics(frame, self.samples[:, :2], self.event_time("pen_down"), done, pen)
        return {**m.as_dict(), "task_completed": float(done == done)}


def start_fraction(subject_id: str) -> float:
    """Where on a closed figure a subject likes to start (fixed per subject, 000 Section VII-B)."""
    return float(np.random.default_rng(zlib.crc32(subject_id.encode())).random())


def build(spec: TrialSpec, plant: Plant, rng: np.random.Generator) -> WritingTask:
    """The writing task of ``[writing]`` for this trial's subject (the default subject for a
    scripted run), its figure placed where the pen is at the start."""
    proto = spec.protocol
    w = spec.table("writing")
    subject = spec.subject or SubjectParams()
    x0, _ = plant.tool_state()
    return WritingTask(
        parse_program(w.path),
        x0,
        w.origin_offset_m,
        start_fraction(subject.subject_id),
        subject,
        rng,
        repetition=spec.repetition + (0 if spec.training else proto.subjects.training_repetitions),
        heading_deg=w.heading_deg,
        scale=w.scale,
        press_force_n=w.press_force_n,
        pen_down_tol_m=w.pen_down_tol_m,
        completion_tol_m=w.completion_tol_m,
        friction=w.friction,
        law=proto.subjects.time_law,
        hand=proto.subjects.hand,
    )


WRITING_SECTIONS = ("error_vs_time", "force", "paths", "damping", "force_time", "dci")
"""The report sections of a writing run (`study.analysis.sections.SECTIONS`): all by default."""

TASK = register(
    TaskKind(
        name="writing",
        build=build,
        description="a subject writes the figure of [writing] on a horizontal sheet (000 Section VII)",
        table="writing",
        spec_type=WritingSpec,
        metrics=(*(f.name for f in dataclasses.fields(TaskMetrics)), "task_completed"),
        events=("start", "approach", "press", "touch", "pen_down", "pen_up", "complete"),
        analysis_plan="writing-task",
        report_sections=WRITING_SECTIONS,
        report_default=WRITING_SECTIONS,
    )
)
