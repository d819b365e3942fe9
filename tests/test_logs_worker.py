"""The chunks' background writer (`study.logs.mcap_file`): off the caller's thread, in order,
bounded, and its errors raised in the caller."""

from __future__ import annotations

import errno
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from study.logs import TrialLogMetadata, TrialLogWriter, mcap_file, read_trial_log
from study.logs.blocks import Columns
from study.logs.mcap_file import CHUNKS_IN_FLIGHT, McapFile
from study.sim.recorder import COLUMNS

META = TrialLogMetadata("S01-var-1", "writing-task", "var", "S01", 7, "lwr4")
NAMES = [f"a{i + 1}" for i in range(7)]


def _append(w: TrialLogWriter, k: int) -> None:
    q = np.full(7, float(k))
    x = np.array([k, 2.0 * k, 3.0 * k])
    w.append(k * 1e-3, q, q, q, x, np.eye(3), x, x, x, x, x, x, 0.5, 0.1, 0.0, x, 0.3, np.eye(3), x)


def _chunk_writes_fail(monkeypatch: pytest.MonkeyPatch, after: int) -> list[str]:
    """Every write of a chunk (a record starting with the Chunk opcode) after the first
    ``after`` ones fails with ENOSPC; returns the names of the threads that wrote chunks."""
    real = McapFile._write
    threads: list[str] = []

    def write(self: McapFile, data: bytes | memoryview) -> None:
        if bytes(data[:1]) == b"\x06":  # Opcode.CHUNK
            threads.append(threading.current_thread().name)
            if len(threads) > after:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(self, data)

    monkeypatch.setattr(mcap_file.McapFile, "_write", write)
    return threads


def test_a_chunk_write_that_fails_in_the_worker_is_raised_in_the_caller(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    threads = _chunk_writes_fail(monkeypatch, after=2)
    w = TrialLogWriter(tmp_path / "t.mcap", META, NAMES, chunk_size=16 * 1024)
    with pytest.raises(OSError) as raised, w:
        for k in range(5000):  # ~100 chunks: the error is raised by a later add_chunk or by close
            _append(w, k)
    assert raised.value.errno == errno.ENOSPC
    assert threads[:3] and all(name.startswith("mcap-chunks") for name in threads)  # off the caller's thread
    assert len(threads) == 3  # nothing is written after the failed chunk
    assert w.closed


def test_a_failed_chunk_is_raised_by_close_when_no_chunk_follows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _chunk_writes_fail(monkeypatch, after=0)
    w = TrialLogWriter(tmp_path / "t.mcap", META, NAMES)
    _append(w, 0)
    with pytest.raises(OSError, match="No space"):
        w.close()  # the last chunk, handed over by close, fails in the worker
    assert w.closed


def test_chunks_in_flight_are_bounded_and_written_in_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    gate = threading.Event()
    real = McapFile._write_chunk_now

    def slow(self: McapFile, records: bytes, index: mcap_file.ChunkIndexes) -> None:
        gate.wait(10)
        real(self, records, index)

    monkeypatch.setattr(mcap_file.McapFile, "_write_chunk_now", slow)
    f = McapFile(tmp_path / "t.mcap", "ros2", "test")
    stamps = np.zeros(1, dtype=np.int64)
    for k in range(CHUNKS_IN_FLIGHT):
        f.add_chunk(bytes([k]) * 100, {1: (stamps + k, stamps)})
    assert len(f._in_flight) == CHUNKS_IN_FLIGHT  # the worker holds them (the gate is shut)
    gate.set()
    f.add_chunk(b"x" * 100, {1: (stamps + 9, stamps)})  # waits for the oldest
    assert len(f._in_flight) <= CHUNKS_IN_FLIGHT
    f.finish()
    assert [c.message_start_time for c in f._chunk_indexes] == [*range(CHUNKS_IN_FLIGHT), 9]
    offsets = [c.chunk_start_offset for c in f._chunk_indexes]
    assert offsets == sorted(offsets)


def test_a_closed_file_refuses_a_chunk_at_once(tmp_path: Path) -> None:
    f = McapFile(tmp_path / "t.mcap", "ros2", "test")
    f.finish()
    with pytest.raises(mcap_file.LogWriteError, match="t.mcap is closed"):
        f.add_chunk(b"x", {1: (np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))})


def test_the_log_reads_back_after_many_chunks(tmp_path: Path) -> None:
    with TrialLogWriter(tmp_path / "t.mcap", META, NAMES, chunk_size=16 * 1024, slow_decimation=1) as w:
        for k in range(3000):
            _append(w, k)
    log = read_trial_log(tmp_path / "t.mcap")
    assert log.complete
    assert np.array_equal(log["/joint_states"]["position.a1"].to_numpy(), np.arange(3000.0))


def test_the_block_layout_starts_with_the_recorders_columns() -> None:
    """`StreamingRecorder` keeps its rows in the block layout; `data` is its first 22 columns."""
    cols = Columns(7)
    groups = ("t_s", "x", "v", "f_applied", "f_estimated", "dci", "manipulability", "damping", "mass",
              "vibration_index")  # fmt: skip
    assert cols.index(*groups) == list(range(len(COLUMNS)))
