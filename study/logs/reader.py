"""Reading a trial log back: one pandas DataFrame per topic, the metadata, and whether it is complete.

The file is read front to back with the ``mcap`` package's `StreamReader`, so a log whose writer
was killed reads up to its last complete chunk (chunk CRCs are checked). Messages are decoded by
``mcap_ros2``'s decoders; a channel whose messages all share one layout (every per-step topic of
this format) is decoded once and then read column-wise with numpy, the same bytes the decoder
would read (`tests/test_logs_reader.py` checks the two agree).

Columns (``docs/log-format.md``): ``t_s`` (header stamp [s]), then every field by its path,
``pose.position.x``, arrays element-wise (``damping[0]``), and the arrays of
``sensor_msgs/msg/JointState`` by joint name (``position.a1``).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from study.logs.exceptions import LogFormatError
from study.logs.metadata import END_RECORD, TRIAL_RECORD, TrialLogMetadata
from study.logs.templates import NANOSEC_MARKER, SEC_MARKER, encoder, float_marker
from study.sim.recorder import COLUMNS

#: What a truncated file raises at its end (short record, bad CRC, cut compressed frame).
_TRUNCATION_ERRORS = (McapError, zstandard.ZstdError, struct.error, EOFError, ValueError, RuntimeError)


@dataclass(frozen=True)
class TrialLog:
    """A trial log read back.

    Attributes:
        path: The file.
        topics: One DataFrame per topic present in the file (also for topics without messages).
        metadata: The ``trial`` record (None if the file has none).
        end: The ``trial_end`` record (empty if the writer did not close the file).
        complete: The writer closed the file after a finished trial: footer present and
            ``trial_end`` says ``complete``. A killed or interrupted trial is never complete.
        truncation: Why reading stopped early (empty for a file read to its footer).
        types: ROS 2 type of each topic.
    """

    path: Path
    topics: dict[str, pd.DataFrame]
    metadata: TrialLogMetadata | None
    end: dict[str, str] = field(default_factory=dict)
    complete: bool = False
    truncation: str = ""
    types: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, topic: str) -> pd.DataFrame:
        if topic not in self.topics:
            raise KeyError(f"no topic {topic!r} in {self.path}; topics: {sorted(self.topics)}")
        return self.topics[topic]


def read_trial_log(path: str | Path, validate_crcs: bool = True) -> TrialLog:
    """Read a trial log (complete or cut short) into one DataFrame per topic.

    Raises:
        LogFormatError: The file is not an MCAP file of ``ros2msg`` / CDR channels.
    """
    path = Path(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: dict[int, list[Message]] = {}
    records: dict[str, dict[str, str]] = {}
    footer = False
    truncation = ""
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=validate_crcs).records:
                if isinstance(record, Message):
                    messages.setdefault(record.channel_id, []).append(record)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    records[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    footer = True
        except _TRUNCATION_ERRORS as exc:
            if not channels:
                raise LogFormatError(f"{path} is not a readable MCAP trial log: {exc}") from exc
            truncation = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    factory = DecoderFactory()
    topics, types = {}, {}
    for channel in channels.values():
        schema = schemas.get(channel.schema_id)
        if schema is None or channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
            raise LogFormatError(f"{path}: channel {channel.topic!r} is not ros2msg/CDR")
        topics[channel.topic] = decode_channel(schema, messages.get(channel.id, []), factory)
        types[channel.topic] = schema.name
    end = records.get(END_RECORD, {})
    meta = TrialLogMetadata.from_record(records[TRIAL_RECORD]) if TRIAL_RECORD in records else None
    return TrialLog(
        path=path,
        topics=topics,
        metadata=meta,
        end=end,
        complete=footer and not truncation and end.get("complete") == "true",
        truncation=truncation,
        types=types,
    )


# -- decoding --------------------------------------------------------------------------------
def _fields(msg: Any) -> Iterable[tuple[str, Any]]:
    return ((name, getattr(msg, name)) for name in msg.__slots__)


def _is_message(value: Any) -> bool:
    return hasattr(value, "__slots__") and not isinstance(value, (str, bytes))


def flatten(msg: Any, joint_names: bool = False) -> dict[str, Any]:
    """A decoded message as ``{column: value}`` (header -> ``t_s``; see the module docstring)."""
    out: dict[str, Any] = {}
    labels = list(msg.name) if joint_names else None

    def walk(prefix: str, value: Any) -> None:
        if prefix == "header":
            out["t_s"] = value.stamp.sec + value.stamp.nanosec * 1e-9
        elif _is_message(value):
            for name, v in _fields(value):
                walk(f"{prefix}.{name}" if prefix else name, v)
        elif isinstance(value, (list, tuple, bytes, np.ndarray)) and not (
            labels is not None and prefix == "name"
        ):
            names = labels if labels is not None and len(labels) == len(value) else range(len(value))
            for label, v in zip(names, value, strict=True):
                walk(f"{prefix}.{label}" if labels is not None else f"{prefix}[{label}]", v)
        elif not (labels is not None and prefix == "name"):
            out[prefix] = value

    walk("", msg)
    return out


def _to_plain(value: Any) -> Any:
    """A decoded message as nested dicts and lists (what the encoder takes)."""
    if _is_message(value):
        return {name: _to_plain(v) for name, v in _fields(value)}
    if isinstance(value, (list, tuple)):
        return [_to_plain(v) for v in value]
    return value


def _marked(plain: Any, counter: list[int]) -> Any:
    """``plain`` with every float replaced by a distinct marker."""
    if isinstance(plain, dict):
        return {k: _marked(v, counter) for k, v in plain.items()}
    if isinstance(plain, list):
        return [_marked(v, counter) for v in plain]
    if isinstance(plain, float):
        counter[0] += 1
        return float_marker(counter[0] - 1)
    return plain


def _fast_columns(schema: Schema, first: Any, data: np.ndarray) -> dict[str, np.ndarray] | None:
    """Float columns and stamps of equal-layout messages (N, L), or None if the layout differs."""
    plain = _to_plain(first)
    if "header" not in plain:
        return None
    counter = [0]
    marked_plain = _marked(plain, counter)
    marked_plain["header"]["stamp"] = {"sec": SEC_MARKER, "nanosec": NANOSEC_MARKER}
    marked = encoder(schema.name, schema.data.decode())(marked_plain)
    if len(marked) != data.shape[1]:
        return None
    starts = [marked.find(struct.pack("<d", float_marker(j))) for j in range(counter[0])]
    sec = marked.find(struct.pack("<i", SEC_MARKER))
    if min(starts, default=0) < 0 or sec < 0 or len(set(starts)) != len(starts):
        return None
    slot = np.zeros(data.shape[1], dtype=bool)
    idx = (np.asarray(starts, dtype=np.intp)[:, None] + np.arange(8)).ravel()
    slot[idx] = True
    slot[sec : sec + 8] = True
    if not (data[:, ~slot] == data[0, ~slot]).all():
        return None
    floats = np.ascontiguousarray(data[:, idx]).view("<f8").reshape(len(data), -1)
    stamp = np.ascontiguousarray(data[:, sec : sec + 8]).view("<u4").reshape(len(data), 2)
    return {"floats": floats, "t_s": stamp[:, 0] + stamp[:, 1] * 1e-9}


def decode_channel(schema: Schema, messages: list[Message], factory: DecoderFactory) -> pd.DataFrame:
    """The messages of one channel as a DataFrame (columns as in the module docstring)."""
    decoder = factory.decoder_for("cdr", schema)
    if decoder is None:
        raise LogFormatError(f"no ros2msg decoder for schema {schema.name!r}")
    joint = schema.name == "sensor_msgs/msg/JointState"
    if not messages:  # the columns of a default message, no rows
        empty = flatten(decoder(encoder(schema.name, schema.data.decode())({})), joint)
        return pd.DataFrame({name: pd.Series(dtype=type(v)) for name, v in empty.items()})
    first = decoder(messages[0].data)
    sizes = {len(m.data) for m in messages}
    if len(sizes) == 1:
        data = np.frombuffer(b"".join(m.data for m in messages), dtype=np.uint8).reshape(len(messages), -1)
        fast = _fast_columns(schema, first, data)
        if fast is not None:
            flat = flatten(first, joint)
            columns: dict[str, Any] = {"t_s": fast["t_s"]}
            j = 0
            for name, value in flat.items():
                if name == "t_s":
                    continue
                if isinstance(value, float):
                    columns[name] = fast["floats"][:, j]
                    j += 1
                else:
                    columns[name] = [value] * len(messages)
            return pd.DataFrame(columns)
    return pd.DataFrame([flatten(decoder(m.data), joint) for m in messages])


# -- the runner's time series ------------------------------------------------------------------
def to_recorder_frame(log: TrialLog) -> pd.DataFrame:
    """The trial's time series in the runner's columns (`study.sim.recorder.COLUMNS`).

    What `TrialTask.metrics` takes, rebuilt from the log alone (at the logged rate).
    """
    pose, twist = log["/tool/pose"], log["/tool/twist"]
    applied, ctrl = log["/tool/wrench/applied"], log["/controller/state"]
    n = min(len(pose), len(twist), len(applied), len(ctrl))
    estimated = held(log["/tool/wrench/estimated"], pose["t_s"].to_numpy(dtype=float)[:n])
    src = {
        "t_s": pose["t_s"],
        "x_m": pose["pose.position.x"],
        "y_m": pose["pose.position.y"],
        "z_m": pose["pose.position.z"],
        "vx_m_s": twist["twist.linear.x"],
        "vy_m_s": twist["twist.linear.y"],
        "vz_m_s": twist["twist.linear.z"],
        "fx_n": applied["wrench.force.x"],
        "fy_n": applied["wrench.force.y"],
        "fz_n": applied["wrench.force.z"],
        "fx_hat_n": estimated["wrench.force.x"],
        "fy_hat_n": estimated["wrench.force.y"],
        "fz_hat_n": estimated["wrench.force.z"],
        "dci": ctrl["dci"],
        "manipulability": ctrl["manipulability"],
        "dx_ns_per_m": ctrl["damping[0]"],
        "dy_ns_per_m": ctrl["damping[1]"],
        "dz_ns_per_m": ctrl["damping[2]"],
        "mx_kg": ctrl["mass[0]"],
        "my_kg": ctrl["mass[1]"],
        "mz_kg": ctrl["mass[2]"],
        "vibration_index": ctrl["vibration_index"],
    }
    return pd.DataFrame({c: np.asarray(src[c], dtype=float)[:n] for c in COLUMNS})


def held(topic: pd.DataFrame, t_s: np.ndarray) -> pd.DataFrame:
    """``topic``'s rows at the times ``t_s``: at each, its last message at or before it (a topic
    logged at a lower rate, `TrialLogWriter`'s slow topics, held between its messages; NaN before
    its first one)."""
    t = topic["t_s"].to_numpy(dtype=float)
    t_s = np.asarray(t_s, dtype=float)
    if len(t) == 0:
        return pd.DataFrame({c: np.full(len(t_s), np.nan) for c in topic.columns})
    i = np.searchsorted(t, t_s, side="right") - 1
    out = topic.iloc[np.maximum(i, 0)].reset_index(drop=True)
    out.loc[i < 0, :] = np.nan
    out["t_s"] = t_s
    return out
