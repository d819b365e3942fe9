"""Messages of fixed layout, serialised once by ``mcap_ros2`` and then filled in place.

Within one trial every per-step message has the same layout: its strings (frame id, joint
names, law name) and array lengths do not change, only its numbers do. `MessageTemplate`
serialises the message once with ``mcap_ros2``'s encoder for the registered schema, with a
distinct marker in every numeric slot, and records where each marker landed; the writer then
only overwrites those bytes (`study.logs.blocks.fill_records`), and its messages are byte for
byte what the encoder writes for the same values (`tests/test_logs_writer.py` checks this).
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Callable
from typing import Any

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic
from numpy.typing import NDArray

from study.logs.exceptions import LogFormatError

FloatArray = NDArray[np.float64]

SEC_MARKER = 0x5EC0A5A5
NANOSEC_MARKER = 0x2A5A5A5B

#: Builds the message (nested dicts) from its float slots and the stamp (sec, nanosec).
MessageBuilder = Callable[[list[float], int, int], dict[str, Any]]


def float_marker(j: int) -> float:
    """A finite float64 whose 8 bytes identify slot j and are unlikely anywhere else."""
    return float(
        struct.unpack("<d", bytes([0x5A, 0xA5, j & 0xFF, (j >> 8) & 0xFF, 0x3C, 0xC3, 0x71, 0x41]))[0]
    )


@functools.cache
def encoder(type_name: str, schema: str) -> Callable[[Any], bytes]:
    """The ``mcap_ros2`` CDR encoder of ``type_name`` for the schema text ``schema`` (built once
    per process and schema: parsing the definitions cost ~5 ms of every trial's log)."""
    encoders = serialize_dynamic(type_name, schema)
    if type_name not in encoders:
        raise LogFormatError(f"schema of {type_name!r} defines {sorted(encoders)}, not the type itself")
    return encoders[type_name]


def _find_once(data: bytes, pattern: bytes, what: str) -> int:
    at = data.find(pattern)
    if at < 0 or data.find(pattern, at + 1) >= 0:
        raise LogFormatError(
            f"cannot locate {what} in the serialised template (found {data.count(pattern)}x)"
        )
    return at


class MessageTemplate:
    """One message type of fixed layout with ``n_slots`` float64 slots and a header stamp.

    Attributes:
        data: The serialised message (CDR with its 4-byte encapsulation header) with every slot
            and the stamp zeroed.
        float_at: Byte position of each slot in ``data``, (n_slots,).
        stamp_at: Byte position of ``header.stamp.sec`` (``nanosec`` follows at + 4).
    """

    def __init__(self, type_name: str, schema: str, n_slots: int, build: MessageBuilder) -> None:
        self.type_name = type_name
        self.n_slots = n_slots
        self.encode = encoder(type_name, schema)
        self.build = build
        data = self.encode(build([float_marker(j) for j in range(n_slots)], SEC_MARKER, NANOSEC_MARKER))
        starts = [_find_once(data, struct.pack("<d", float_marker(j)), f"slot {j}") for j in range(n_slots)]
        sec = _find_once(data, struct.pack("<i", SEC_MARKER), "stamp.sec")
        if _find_once(data, struct.pack("<I", NANOSEC_MARKER), "stamp.nanosec") != sec + 4:
            raise LogFormatError(f"{type_name}: stamp.nanosec does not follow stamp.sec")
        self.float_at = np.asarray(starts, dtype=np.int64)
        self.stamp_at = sec
        template = bytearray(data)
        for at in [*starts, sec, sec + 4]:
            width = 8 if at in starts else 4
            template[at : at + width] = bytes(width)
        self.data = bytes(template)
        self.size = len(data)

    def serialise(self, values: FloatArray, stamp_ns: int) -> bytes:
        """One message through the ``mcap_ros2`` encoder (what the writer's bytes must equal)."""
        sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
        return self.encode(self.build([float(v) for v in values], sec, nsec))
