"""`TrialLogWriter`: one MCAP file per trial, written incrementally at a low cost per step.

A step's numbers are copied into a row of a preallocated block. When the block holds about one
chunk (``chunk_size`` bytes of messages), it is turned into the Message records of every
per-step topic at once (`study.logs.templates`), the events of the block are put in place, and
the chunk goes to disk. A killed process therefore loses at most the steps of one block;
`close` writes the ``trial_end`` metadata, the summary and the footer. Topics and their fields
are documented in ``docs/log-format.md``.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numba import njit
from numpy.typing import ArrayLike, NDArray

import study
from study.logs.blocks import PAYLOAD_AT, Columns, append_row, fill_records
from study.logs.exceptions import LogWriteError
from study.logs.mcap_file import McapFile
from study.logs.metadata import END_RECORD, TRIAL_RECORD, TrialLogMetadata
from study.logs.schemas import (
    CONTROLLER_STATE,
    JOINT_STATES,
    OFFERED_QOS_PROFILES,
    SUBJECT_STATE,
    TASK_EVENTS,
    TASK_REFERENCE,
    TOOL_POSE,
    TOOL_TWIST,
    WRENCH_APPLIED,
    WRENCH_ESTIMATED,
    Topic,
    schema_text,
)
from study.logs.templates import MessageTemplate, encoder

if TYPE_CHECKING:  # the types of `append_step` only (importing them loads the control and subject layers)
    from study.control.controller import ControlOutput
    from study.subjects.subject import SubjectState

FloatArray = NDArray[np.float64]
_MESSAGE_HEADER = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish time
_NAN3 = np.full(3, np.nan)
_NAN33 = np.full((3, 3), np.nan)


SLOW_DECIMATION = 50
"""Default: the slow topics (`TrialLogWriter`) on one logged step in 50 (20 Hz at 1 kHz).

With the message indexes rosbags needs (16 uncompressed bytes per message) the four 1 kHz fast
topics take 210-235 kB per simulated second; the slow topics at 20 Hz and the reference written on
change keep a writing trial's log under the 250 kB/s of issue 13 (243 kB/s for the variable-damping
trial; docs/log-format.md, "The `[logging]` protocol table")."""

CHUNK_SIZE = 256 * 1024
"""Default uncompressed chunk size [bytes]: ~400 steps of a 7-joint arm, what a killed process
loses at most (larger chunks compress no better: docs/log-format.md)."""

COMPRESSION_LEVEL = 3
"""Default zstd level of the chunks (3: 1.3 kB/s smaller than 1 for +0.6 us per step)."""


@dataclass(frozen=True)
class _RowLayout:
    """The records of some topics in one block row: channels, the row's bytes with every number
    zero, where each float64 goes and from which block column, each record's start and stamp."""

    channels: list[int]
    template: NDArray[np.uint8]
    float_pos: NDArray[np.int64]
    float_src: NDArray[np.int64]
    record_at: NDArray[np.int64]
    stamp_at: NDArray[np.int64]
    row_bytes: int


def _header(frame_id: str, sec: int, nanosec: int) -> dict[str, Any]:
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id}


def _xyz(v: Sequence[float]) -> dict[str, float]:
    return {"x": v[0], "y": v[1], "z": v[2]}


@functools.lru_cache(maxsize=256)
def _message_template(topic: Topic, names: tuple[str, ...], law: str) -> MessageTemplate:
    """The byte template of one per-step topic's message for these joint names and control law
    (built once per process: the ``mcap_ros2`` encoding of a marked message, ~0.25 ms each)."""
    n = len(names)
    builders = {
        JOINT_STATES.name: (
            3 * n,
            lambda v, s, ns: {
                "header": _header(JOINT_STATES.frame_id, s, ns),
                "name": names,
                "position": v[:n],
                "velocity": v[n : 2 * n],
                "effort": v[2 * n :],
            },
        ),
        TOOL_POSE.name: (
            7,
            lambda v, s, ns: {
                "header": _header(TOOL_POSE.frame_id, s, ns),
                "pose": {
                    "position": _xyz(v[:3]),
                    "orientation": {"x": v[3], "y": v[4], "z": v[5], "w": v[6]},
                },
            },
        ),
        TOOL_TWIST.name: (
            6,
            lambda v, s, ns: {
                "header": _header(TOOL_TWIST.frame_id, s, ns),
                "twist": {"linear": _xyz(v[:3]), "angular": _xyz(v[3:])},
            },
        ),
        WRENCH_APPLIED.name: (
            3,
            lambda v, s, ns: {
                "header": _header(WRENCH_APPLIED.frame_id, s, ns),
                "wrench": {"force": _xyz(v), "torque": _xyz([0.0, 0.0, 0.0])},
            },
        ),
        WRENCH_ESTIMATED.name: (
            3,
            lambda v, s, ns: {
                "header": _header(WRENCH_ESTIMATED.frame_id, s, ns),
                "wrench": {"force": _xyz(v), "torque": _xyz([0.0, 0.0, 0.0])},
            },
        ),
        CONTROLLER_STATE.name: (
            9,
            lambda v, s, ns: {
                "header": _header(CONTROLLER_STATE.frame_id, s, ns),
                "law": law,
                "damping": v[:3],
                "mass": v[3:6],
                "dci": v[6],
                "manipulability": v[7],
                "vibration_index": v[8],
            },
        ),
        SUBJECT_STATE.name: (
            13,
            lambda v, s, ns: {
                "header": _header(SUBJECT_STATE.frame_id, s, ns),
                "hand_target": _xyz(v[:3]),
                "sigma": v[3],
                "stiffness": v[4:],
            },
        ),
        TASK_REFERENCE.name: (
            3,
            lambda v, s, ns: {"header": _header(TASK_REFERENCE.frame_id, s, ns), "point": _xyz(v)},
        ),
    }
    n_slots, build = builders[topic.name]
    return MessageTemplate(topic.type, schema_text(topic.type), n_slots, build)


class TrialLogWriter:
    """Writes the log of one trial to ``path`` (``DIR/trials/<trial_id>.mcap``).

    Args:
        path: Destination file (created or truncated; no other file is touched).
        metadata: The ``trial`` record (written at once, so a killed trial's log has it).
        joint_names: Names of the robot's joints, (n,).
        decimation: Log one control step in ``decimation`` (events are always logged).
        law: Name of the control law for ``/controller/state`` (`set_law` changes it).
        subject: Write ``/subject/state`` (False for a scripted operator without a state).
        reference: Write ``/task/reference`` (False for a task without a reference path).
        chunk_size: Target uncompressed chunk size [bytes]; a killed process loses at most one.
        compression_level: zstd level of the chunks (0: uncompressed).
        slow_decimation: The slow topics on one logged step in N (`SLOW_DECIMATION`).
        message_indexes: Write a Message Index per channel after each chunk (rosbags' rosbag2
            reader finds no message without them; 16 bytes per message).

    Use as a context manager, or call `close` in a ``finally``: leaving the ``with`` block
    normally closes the log as complete, leaving it by an exception closes it as incomplete.
    """

    def __init__(
        self,
        path: str | Path,
        metadata: TrialLogMetadata,
        joint_names: Sequence[str],
        decimation: int = 1,
        law: str = "",
        subject: bool = True,
        reference: bool = True,
        chunk_size: int = CHUNK_SIZE,
        compression_level: int = COMPRESSION_LEVEL,
        slow_decimation: int = SLOW_DECIMATION,
        message_indexes: bool = True,
    ) -> None:
        if decimation < 1:
            raise LogWriteError(f"decimation must be >= 1, got {decimation}")
        if slow_decimation < 1:
            raise LogWriteError(f"slow_decimation must be >= 1, got {slow_decimation}")
        self.path = Path(path)
        self.metadata = metadata
        self.joint_names = [str(n) for n in joint_names]
        self.n = len(self.joint_names)
        self.decimation = int(decimation)
        self.cols = Columns(self.n)
        self._law = str(law)
        self.slow_decimation = int(slow_decimation)
        self._fast_topics: list[Topic] = [TOOL_POSE, TOOL_TWIST, WRENCH_APPLIED, CONTROLLER_STATE]
        self._change_topics: list[Topic] = [TASK_REFERENCE] if reference else []
        self._slow_topics: list[Topic] = [JOINT_STATES, WRENCH_ESTIMATED]
        if subject:
            self._slow_topics.append(SUBJECT_STATE)
        self._step_topics = [*self._fast_topics, *self._change_topics, *self._slow_topics]
        self._file = McapFile(
            self.path, "ros2", f"phri-study/{study.__version__}", compression_level, message_indexes
        )
        self._channel: dict[str, int] = {}
        self._schemas: dict[str, str] = {}
        for topic in [*self._step_topics, TASK_EVENTS]:
            text = schema_text(topic.type)
            schema_id = self._file.add_schema(topic.type, "ros2msg", text.encode())
            self._schemas[topic.type] = text
            self._channel[topic.name] = self._file.add_channel(
                topic.name, "cdr", schema_id, {"offered_qos_profiles": OFFERED_QOS_PROFILES}
            )
        self._file.add_metadata(
            TRIAL_RECORD,
            {
                **metadata.record(),
                "decimation": str(self.decimation),
                "slow_decimation": str(self.slow_decimation),
                "slow_topics": " ".join(t.name for t in self._slow_topics),
                "on_change_topics": " ".join(t.name for t in self._change_topics),
            },
        )
        self._encode_event = encoder(TASK_EVENTS.type, self._schemas[TASK_EVENTS.type])
        self._build_templates()
        per_row = self._fast.row_bytes + self._slow.row_bytes / self.slow_decimation
        self._block_rows = max(1, int(chunk_size // per_row))
        self._block = np.full((self._block_rows, self.cols.width), np.nan)
        self._k = 0  # rows in the block
        self._step = 0  # steps seen (logged or not)
        self._events: list[tuple[int, int, bytes]] = []  # (row, log time, record) in the block
        self._last_reference: FloatArray | None = None  # the reference of the last logged row
        self._sequence = dict.fromkeys(self._channel.values(), 0)
        self.steps_logged = 0
        self.events_logged = 0

    # -- templates -------------------------------------------------------------------------
    def _build_templates(self) -> None:
        sources = {
            JOINT_STATES.name: ("q", "dq", "tau"),
            TOOL_POSE.name: ("x", "quaternion"),
            TOOL_TWIST.name: ("v", "w"),
            WRENCH_APPLIED.name: ("f_applied",),
            WRENCH_ESTIMATED.name: ("f_estimated",),
            CONTROLLER_STATE.name: ("damping", "mass", "dci", "manipulability", "vibration_index"),
            SUBJECT_STATE.name: ("hand_target", "sigma", "stiffness"),
            TASK_REFERENCE.name: ("reference",),
        }
        names = tuple(self.joint_names)
        self.templates: dict[str, MessageTemplate] = {
            topic.name: _message_template(topic, names, self._law) for topic in self._step_topics
        }
        self._fast = self._layout(self._fast_topics, sources)
        self._slow = self._layout(self._slow_topics, sources)
        self._change = self._layout(self._change_topics, sources)

    def _layout(self, topics: Sequence[Topic], sources: Mapping[str, tuple[str, ...]]) -> _RowLayout:
        """The records of ``topics`` for one block row, back to back, with where the numbers go."""
        heads, float_pos, float_src, record_at, stamp_at = [], [], [], [], []
        at = 0
        for topic in topics:
            tpl = self.templates[topic.name]
            heads.append(
                _MESSAGE_HEADER.pack(0x05, 22 + tpl.size, self._channel[topic.name], 0, 0, 0) + tpl.data
            )
            src = self.cols.index(*sources[topic.name])
            if len(src) != tpl.n_slots:
                raise LogWriteError(f"{topic.name}: {tpl.n_slots} slots but {len(src)} source columns")
            float_pos += [at + PAYLOAD_AT + int(p) for p in tpl.float_at]
            float_src += src
            record_at.append(at)
            stamp_at.append(at + PAYLOAD_AT + tpl.stamp_at)
            at += len(heads[-1])
        return _RowLayout(
            [self._channel[t.name] for t in topics],
            np.frombuffer(b"".join(heads), dtype=np.uint8).copy(),
            np.asarray(float_pos, dtype=np.int64),
            np.asarray(float_src, dtype=np.int64),
            np.asarray(record_at, dtype=np.int64),
            np.asarray(stamp_at, dtype=np.int64),
            at,
        )

    def set_law(self, law: str) -> None:
        """Name of the control law from the next logged step on."""
        if law != self._law:
            self._flush()
            self._law = str(law)
            self._build_templates()

    # -- appending -------------------------------------------------------------------------
    def append(
        self,
        t_s: float,
        q: FloatArray,
        dq: FloatArray,
        tau: FloatArray,
        x: FloatArray,
        R: FloatArray | None,
        v: FloatArray,
        w: FloatArray | None,
        f_applied: FloatArray,
        f_estimated: FloatArray,
        damping: FloatArray,
        mass: FloatArray,
        dci: float,
        manipulability: float,
        vibration_index: float,
        hand_target: FloatArray | None = None,
        sigma: float = float("nan"),
        stiffness: FloatArray | None = None,
        reference: FloatArray | None = None,
    ) -> None:
        """One control step (base frame, SI units).

        Args:
            t_s: Simulated time [s].
            q, dq, tau: Joint positions [rad], velocities [rad/s], torques [N m], (n,).
            x, R: Tool point position [m], (3,), and orientation, (3, 3) (None: NaN).
            v, w: Tool linear [m/s] and angular [rad/s] velocity, (3,) (w None: NaN).
            f_applied: True force of the subject or script on the tool [N], (3,).
            f_estimated: The controller's estimate of the external force [N], (3,).
            damping, mass: Per-axis damping [N s/m] and desired mass [kg], (3,).
            dci, manipulability: omega(q) and m(q) (NaN when not computed).
            vibration_index: The safety monitor's vibration index.
            hand_target, sigma, stiffness: Subject state: hand target [m] (3,), co-contraction,
                arm stiffness [N/m] (3, 3); None / NaN when unknown.
            reference: The task's reference point [m], (3,) (None: NaN).

        Arrays must be float64 numpy arrays (one numba call copies them into the block).
        """
        step = self._step
        self._step = step + 1
        if step % self.decimation:
            return
        append_row(
            self._block,
            self._k,
            t_s,
            q,
            dq,
            tau,
            x,
            _NAN33 if R is None else R,
            v,
            _NAN3 if w is None else w,
            f_applied,
            f_estimated,
            damping,
            mass,
            dci,
            manipulability,
            vibration_index,
            _NAN3 if hand_target is None else hand_target,
            sigma,
            _NAN33 if stiffness is None else stiffness,
            _NAN3 if reference is None else reference,
        )
        self._k += 1
        if self._k == self._block_rows:
            self._flush()

    def append_step(
        self,
        t_s: float,
        q: FloatArray,
        dq: FloatArray,
        tau: FloatArray,
        x: FloatArray,
        R: FloatArray | None,
        v: FloatArray,
        w: FloatArray | None,
        f_applied: FloatArray,
        out: ControlOutput,
        vibration_index: float,
        subject: SubjectState | None = None,
        reference: FloatArray | None = None,
    ) -> None:
        """`append` from the engine's objects: the `ControlOutput` and the `SubjectState`."""
        self.append(
            t_s,
            q,
            dq,
            tau,
            x,
            R,
            v,
            w,
            f_applied,
            out.force_estimate_n,
            out.damping_ns_per_m,
            out.mass_kg,
            out.dci,
            out.manipulability,
            vibration_index,
            None if subject is None else subject.hand_target_m,
            float("nan") if subject is None else subject.sigma,
            None if subject is None else subject.stiffness_n_per_m,
            reference,
        )

    def extend(self, columns: Mapping[str, ArrayLike]) -> None:
        """Many steps at once (the rows of a recorded time series), decimated like `append`.

        Args:
            columns: ``t_s`` (N,) and any of ``q``, ``dq``, ``tau`` (N, n), ``x``, ``v``, ``w``,
                ``f_applied``, ``f_estimated``, ``damping``, ``mass``, ``hand_target``,
                ``reference`` (N, 3), ``R``, ``stiffness`` (N, 3, 3), ``dci``,
                ``manipulability``, ``vibration_index``, ``sigma`` (N,); missing ones are NaN.
        """
        t = np.asarray(columns["t_s"], dtype=float)
        N = len(t)
        known = [name for name, _ in Columns.WIDTHS if name != "quaternion"]
        unknown = set(columns) - set(known)
        if unknown:
            raise LogWriteError(f"unknown columns {sorted(unknown)}; known: {known}")
        rows = np.full((N, self.cols.width), np.nan)
        for name, values in columns.items():
            sl = self.cols.slices[name]
            rows[:, sl] = np.asarray(values, dtype=float).reshape(N, sl.stop - sl.start)
        self.extend_rows(rows)

    def extend_rows(self, rows: FloatArray) -> None:
        """Many steps at once as rows of the block's layout (``self.cols``, `Columns`; the
        quaternion columns are not read), decimated like `append`; copied into the block, so
        ``rows`` may be a view the caller goes on writing after the call."""
        first = (-self._step) % self.decimation
        self._step += len(rows)
        rows = rows[first :: self.decimation]
        while len(rows):
            take = min(len(rows), self._block_rows - self._k)
            self._block[self._k : self._k + take] = rows[:take]
            self._k += take
            rows = rows[take:]
            if self._k == self._block_rows:
                self._flush()

    def event(self, t_s: float, name: str, detail: str = "") -> None:
        """A task event at simulated time ``t_s``, placed after the steps appended so far."""
        t_ns = max(int(round(t_s * 1e9)), 0)
        sec, nsec = divmod(t_ns, 1_000_000_000)
        data = self._encode_event(
            {"header": _header(TASK_EVENTS.frame_id, sec, nsec), "name": str(name), "detail": str(detail)}
        )
        channel = self._channel[TASK_EVENTS.name]
        seq = self._sequence[channel]
        self._sequence[channel] = seq + 1
        record = _MESSAGE_HEADER.pack(0x05, 22 + len(data), channel, seq, t_ns, t_ns) + data
        self._events.append((self._k, t_ns, record))
        self.events_logged += 1

    # -- flushing --------------------------------------------------------------------------
    def _flush(self) -> None:
        """Turn the block and its events into one chunk and write it: every row's fast topics,
        the slow topics on every ``slow_decimation``-th logged row (from the first), and the
        on-change topics (``/task/reference``) on the first row and every row whose reference
        differs from the row before (NaN equal to NaN)."""
        B = self._k
        if B == 0 and not self._events:
            return
        full = np.flatnonzero((self.steps_logged + np.arange(B)) % self.slow_decimation == 0)
        changed = self._changed_rows(B)
        fast = self._records(self._fast, self._block[:B])
        slow = self._records(self._slow, self._block[full])
        change = self._records(self._change, self._block[changed])
        is_full = np.zeros(B, dtype=np.int64)
        is_full[full] = 1
        is_changed = np.zeros(B, dtype=np.int64)
        is_changed[changed] = 1
        sizes = self._fast.row_bytes + self._slow.row_bytes * is_full + self._change.row_bytes * is_changed
        row_at = np.concatenate([[0], np.cumsum(sizes)])
        recs = np.empty(int(row_at[-1]), dtype=np.uint8)
        slow_at = row_at[full] + self._fast.row_bytes
        change_at = row_at[changed] + self._fast.row_bytes + self._slow.row_bytes * is_full[changed]
        _place_records(recs, fast, row_at[:B], slow, slow_at, change, change_at)
        t = self._block[:B, 0] * 1e9
        stamp_ns = np.round(np.where(t > 0, t, 0.0)).astype(np.int64)
        # The events of the block slot in before the row they precede.
        ev_rows = np.array([r for r, _, _ in self._events], dtype=np.int64)
        ev_sizes = np.array([len(rec) for _, _, rec in self._events], dtype=np.int64)
        shift = np.concatenate([[0], np.cumsum(ev_sizes)])[
            np.searchsorted(ev_rows, np.arange(B), side="right")
        ]
        index = {
            ch: (stamp_ns, row_at[:B] + shift + at)
            for ch, at in zip(self._fast.channels, self._fast.record_at, strict=True)
        }
        index.update(
            {
                ch: (stamp_ns[full], slow_at + shift[full] + at)
                for ch, at in zip(self._slow.channels, self._slow.record_at, strict=True)
            }
        )
        index.update(
            {
                ch: (stamp_ns[changed], change_at + shift[changed] + at)
                for ch, at in zip(self._change.channels, self._change.record_at, strict=True)
            }
        )
        if self._events:
            pieces: list[bytes] = []
            ev_at = []
            prev = pos = 0
            for r, _, rec in self._events:
                cut = int(row_at[r])
                pieces += [recs[prev:cut].tobytes(), rec]
                ev_at.append(pos + cut - prev)
                pos += cut - prev + len(rec)
                prev = cut
            pieces.append(recs[prev:].tobytes())
            body = b"".join(pieces)
            ev_t = np.array([t_ns for _, t_ns, _ in self._events], dtype=np.int64)
            index[self._channel[TASK_EVENTS.name]] = (ev_t, np.array(ev_at, dtype=np.int64))
        else:
            body = recs.tobytes()
        self._file.add_chunk(body, index)
        self.steps_logged += B
        self._k = 0
        self._events = []

    def _changed_rows(self, B: int) -> NDArray[np.int64]:
        """The block rows whose reference differs from the row before (the first logged row
        always counts as changed); remembers the block's last reference for the next block."""
        if not self._change_topics or B == 0:
            return np.zeros(0, dtype=np.int64)
        ref = self._block[:B, self.cols.slices["reference"]]
        before = np.empty_like(ref)
        before[1:] = ref[:-1]
        before[0] = np.nan if self._last_reference is None else self._last_reference
        same = np.all((ref == before) | (np.isnan(ref) & np.isnan(before)), axis=1)
        if self._last_reference is None:
            same[0] = False
        self._last_reference = ref[-1].copy()
        return np.flatnonzero(~same)

    def _records(self, layout: _RowLayout, rows: FloatArray) -> NDArray[np.uint8]:
        """The Message records (len(rows), layout.row_bytes) of ``layout``'s topics for ``rows``
        (numbered on from each channel's sequence so far)."""
        out = np.empty((len(rows), layout.row_bytes), dtype=np.uint8)
        if not len(rows) or not layout.channels:
            return out
        seq0 = np.array([self._sequence[ch] for ch in layout.channels], dtype=np.int64)
        cols = self.cols.slices
        fill_records(
            np.ascontiguousarray(rows),
            len(rows),
            cols["R"].start,
            cols["quaternion"].start,
            layout.template,
            layout.float_pos,
            layout.float_src,
            layout.record_at,
            layout.stamp_at,
            seq0,
            out,
        )
        for ch in layout.channels:
            self._sequence[ch] += len(rows)
        return out

    # -- closing ---------------------------------------------------------------------------
    def close(self, complete: bool = True, status: str = "", reason: str = "") -> None:
        """Write what is buffered, the ``trial_end`` record, the summary and the footer.

        Args:
            complete: The trial ran to its end (``False``: it was interrupted; the runner must
                not take the log for a finished trial).
            status, reason: The trial's status and its reason, recorded in ``trial_end``.
        """
        if self._file.closed:
            return
        try:
            self._flush()
            self._file.add_metadata(
                END_RECORD,
                {
                    "complete": "true" if complete else "false",
                    "status": status,
                    "reason": reason,
                    "steps": str(self._step),
                    "steps_logged": str(self.steps_logged),
                    "events": str(self.events_logged),
                },
            )
            self._file.finish()
        finally:
            self._file.abort()

    @property
    def closed(self) -> bool:
        return self._file.closed

    def __enter__(self) -> TrialLogWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close(complete=exc_type is None, reason="" if exc is None else f"{type(exc).__name__}: {exc}")


@njit(cache=True)
def _place_records(
    recs: NDArray[np.uint8], fast: NDArray[np.uint8], fast_at: NDArray[np.int64], slow: NDArray[np.uint8],
    slow_at: NDArray[np.int64], change: NDArray[np.uint8], change_at: NDArray[np.int64],
) -> None:  # fmt: skip
    """``recs[at[i] : at[i] + width] = records[i]`` for the fast, slow and on-change records of
    a block (the bytes numpy's fancy-indexed scatter wrote, without its (rows, width) index
    arrays: ~2 us per logged step)."""
    for records, at in ((fast, fast_at), (slow, slow_at), (change, change_at)):
        width = records.shape[1]
        for i in range(at.shape[0]):
            a = at[i]
            for j in range(width):
                recs[a + j] = records[i, j]


def write_trial_log(
    path: str | Path,
    frame: pd.DataFrame,
    events: pd.DataFrame | Sequence[Any],
    metadata: TrialLogMetadata,
    joint_names: Sequence[str],
    law: str = "",
    joints: dict[str, ArrayLike] | None = None,
    extra: dict[str, ArrayLike] | None = None,
    complete: bool = True,
    status: str = "",
    reason: str = "",
) -> Path:
    """Write the log of a trial from its recorded time series, after the trial.

    Args:
        path: Destination ``.mcap``.
        frame: The runner's time series (columns `study.sim.recorder.COLUMNS`).
        events: Events, a DataFrame (``t_s``, ``name``, ``detail``) or `study.tasks.task.Event`s.
        metadata: The ``trial`` record (its ``decimation`` decimates the rows).
        joint_names: Joint names, (n,).
        law: Control law name.
        joints: ``q``, ``dq``, ``tau`` (N, n) (the `Recorder`'s joint logs; missing: NaN).
        extra: Further `TrialLogWriter.extend` columns (``R``, ``w``, ``hand_target``, ``sigma``,
            ``stiffness``, ``reference``); ``/subject/state`` and ``/task/reference`` are written
            only when their columns are given.
        complete, status, reason: As in `TrialLogWriter.close`.
    """
    extra = dict(extra or {})
    columns: dict[str, ArrayLike] = {**dict(joints or {}), **extra}
    f = frame
    columns.update(
        t_s=f["t_s"],
        x=f[["x_m", "y_m", "z_m"]],
        v=f[["vx_m_s", "vy_m_s", "vz_m_s"]],
        f_applied=f[["fx_n", "fy_n", "fz_n"]],
        f_estimated=f[["fx_hat_n", "fy_hat_n", "fz_hat_n"]],
        damping=f[["dx_ns_per_m", "dy_ns_per_m", "dz_ns_per_m"]],
        mass=f[["mx_kg", "my_kg", "mz_kg"]],
        dci=f["dci"],
        manipulability=f["manipulability"],
        vibration_index=f["vibration_index"],
    )
    if isinstance(events, pd.DataFrame):
        ev = list(zip(events["t_s"], events["name"], events["detail"].fillna(""), strict=True))
    else:
        ev = [(e.t_s, e.name, e.detail) for e in events]
    ev.sort(key=lambda e: float(e[0]))
    t = np.asarray(f["t_s"], dtype=float)
    writer = TrialLogWriter(
        path,
        metadata,
        joint_names,
        decimation=metadata.decimation,
        slow_decimation=metadata.slow_decimation,
        law=law,
        subject="hand_target" in extra or "sigma" in extra,
        reference="reference" in extra,
    )
    try:
        done = 0
        for t_ev, name, detail in [*ev, (np.inf, "", "")]:
            upto = int(np.searchsorted(t, float(t_ev), side="left")) if np.isfinite(t_ev) else len(t)
            if upto > done:
                writer.extend({k: np.asarray(v)[done:upto] for k, v in columns.items()})
                done = upto
            if np.isfinite(t_ev):
                writer.event(float(t_ev), str(name), str(detail))
    except BaseException:
        writer.close(complete=False, status=status, reason=reason)
        raise
    writer.close(complete=complete, status=status, reason=reason)
    return writer.path
