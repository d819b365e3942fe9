"""An append-only MCAP file that takes whole chunks: the writer side of the trial log.

The ``mcap`` package's `Writer` builds one Python record object per message (about 4 us each,
eight messages a control step), which alone would cost more than the control loop. Here the
caller hands over a chunk's message records already laid out (`study.logs.writer` builds them
a block of steps at a time with numpy), and this class frames them: Chunk and Message Index
records, then on `finish` the summary (schemas, channels, statistics, chunk and metadata
indexes, summary offsets) and the footer with its CRC. Every other record is serialised by the
``mcap`` package's own record classes.

Crash safety: the file is unbuffered; each chunk, with its message indexes, reaches the
operating system in one write as soon as it is complete, so a killed process leaves the header,
the schemas, the channels, the ``trial`` metadata and every finished chunk.
"""

from __future__ import annotations

import contextlib
import os
import struct
import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from numpy.typing import NDArray

from study.logs.exceptions import LogWriteError

MAGIC = bytes([0x89, ord("M"), ord("C"), ord("A"), ord("P"), ord("0"), 0x0D, 0x0A])
_RECORD_HEADER = struct.Struct("<BQ")
_MESSAGE_INDEX_HEADER = struct.Struct("<BQHI")


def _encode(*records: McapRecord) -> bytes:
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return bytes(builder.end())


def message_index(channel_id: int, log_time_ns: NDArray[np.int64], offsets: NDArray[np.int64]) -> bytes:
    """A Message Index record: (log time, offset in the chunk's records) per message."""
    pairs = np.empty((len(log_time_ns), 2), dtype="<u8")
    pairs[:, 0] = log_time_ns
    pairs[:, 1] = offsets
    size = 16 * len(pairs)
    return _MESSAGE_INDEX_HEADER.pack(Opcode.MESSAGE_INDEX, 2 + 4 + size, channel_id, size) + pairs.tobytes()


class McapFile:
    """An MCAP file written chunk by chunk.

    Args:
        path: Destination (created or truncated).
        profile: Header profile (``ros2``).
        library: Header library string.
        compression_level: zstd level of the chunks (0 for uncompressed chunks).
        message_indexes: Write a Message Index record per channel after each chunk (optional in
            MCAP: readers without them scan the chunk; 16 bytes per message).
    """

    def __init__(
        self,
        path: str | Path,
        profile: str,
        library: str,
        compression_level: int = 1,
        message_indexes: bool = True,
    ) -> None:
        self.path = Path(path)
        self.message_indexes = message_indexes
        self._file = open(self.path, "wb", buffering=0)  # noqa: SIM115 (closed in finish/abort)
        self._offset = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = defaultdict(int)
        self._start_ns: int | None = None
        self._end_ns = 0
        self._compressor = zstandard.ZstdCompressor(level=compression_level) if compression_level else None
        self.closed = False
        self._write(MAGIC + _encode(Header(profile=profile, library=library)))

    def _write(self, data: bytes | memoryview) -> None:
        if self.closed:
            raise LogWriteError(f"{self.path} is closed")
        self._file.write(data)
        self._offset += len(data)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write(_encode(schema))
        return schema.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=metadata,
        )
        self._channels.append(channel)
        self._write(_encode(channel))
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        record = _encode(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=self._offset, length=len(record), name=name))
        self._write(record)

    def add_chunk(
        self,
        records: bytes,
        index: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]],
    ) -> None:
        """Write one chunk and (if ``message_indexes``) its message indexes.

        Args:
            records: The chunk's Message records, back to back.
            index: Per channel id, the log times [ns] and offsets in ``records`` of its messages.
        """
        index = {ch: (t, off) for ch, (t, off) in index.items() if len(t)}
        if not index:
            return
        start = int(min(t.min() for t, _ in index.values()))
        end = int(max(t.max() for t, _ in index.values()))
        data = self._compressor.compress(records) if self._compressor is not None else records
        chunk = _encode(
            Chunk(
                compression="zstd" if self._compressor is not None else "",
                data=data,
                message_start_time=start,
                message_end_time=end,
                uncompressed_crc=zlib.crc32(records),
                uncompressed_size=len(records),
            )
        )
        chunk_offset = self._offset
        index_offsets = {}
        pieces = [chunk]
        at = chunk_offset + len(chunk)
        for channel_id in sorted(index):
            t, off = index[channel_id]
            self._counts[channel_id] += len(t)
            if not self.message_indexes:
                continue
            piece = message_index(channel_id, t, off)
            index_offsets[channel_id] = at
            at += len(piece)
            pieces.append(piece)
        self._write(b"".join(pieces))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=chunk_offset,
                chunk_length=len(chunk),
                message_index_offsets=index_offsets,
                message_index_length=at - chunk_offset - len(chunk),
                compression="zstd" if self._compressor is not None else "",
                compressed_size=len(data),
                uncompressed_size=len(records),
            )
        )
        self._start_ns = start if self._start_ns is None else min(self._start_ns, start)
        self._end_ns = max(self._end_ns, end)

    def finish(self) -> None:
        """Write the data end, the summary and the footer, and close the file."""
        self._write(_encode(DataEnd(data_section_crc=0)))
        summary_start = self._offset
        groups: list[tuple[Opcode, list[McapRecord]]] = [
            (Opcode.SCHEMA, list(self._schemas)),
            (Opcode.CHANNEL, list(self._channels)),
            (Opcode.STATISTICS, [self._statistics()]),
            (Opcode.CHUNK_INDEX, list(self._chunk_indexes)),
            (Opcode.METADATA_INDEX, list(self._metadata_indexes)),
        ]
        summary = b""
        offsets = []
        for opcode, records in groups:
            if not records:
                continue
            data = _encode(*records)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode, group_start=summary_start + len(summary), group_length=len(data)
                )
            )
            summary += data
        summary_offset_start = summary_start + len(summary)
        summary += _encode(*offsets)
        footer_head = _RECORD_HEADER.pack(Opcode.FOOTER, 8 + 8 + 4) + struct.pack(
            "<QQ", summary_start, summary_offset_start
        )
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        footer = _encode(
            Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc)
        )
        self._write(summary + footer + MAGIC)
        self._close()

    def _statistics(self) -> Statistics:
        return Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts={ch.id: self._counts.get(ch.id, 0) for ch in self._channels},
            chunk_count=len(self._chunk_indexes),
            message_count=sum(self._counts.values()),
            message_end_time=self._end_ns,
            message_start_time=self._start_ns or 0,
            metadata_count=len(self._metadata_indexes),
            schema_count=len(self._schemas),
        )

    def abort(self) -> None:
        """Close without a summary (the file stays readable up to its last chunk)."""
        if not self.closed:
            self._close()

    def _close(self) -> None:
        with contextlib.suppress(OSError):  # e.g. a pipe
            os.fsync(self._file.fileno())
        self._file.close()
        self.closed = True
