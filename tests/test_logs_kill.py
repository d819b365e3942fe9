"""A writer killed mid-trial (SIGKILL) leaves a file whose complete records still read."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from study.logs import TrialLogMetadata, TrialLogWriter, read_trial_log
from study.logs.writer import SLOW_DECIMATION

WRITER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from study.logs import TrialLogMetadata, TrialLogWriter

    meta = TrialLogMetadata("killed", "writing-task", "var", "S02", 3, "lwr4")
    w = TrialLogWriter(sys.argv[1], meta, [f"a{i + 1}" for i in range(7)], law="impedance")
    w.event(0.0, "start")
    R, k = np.eye(3), 0
    while True:  # until killed
        q = np.full(7, float(k))
        x = np.array([k, 2.0 * k, 3.0 * k])
        w.append(k * 1e-3, q, q, q, x, R, x, x, x, x, x, x, float(k), 0.1, 0.0, x, 0.5, R, x)
        k += 1
    """
)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL")
def test_killed_writer_leaves_a_readable_prefix(tmp_path: Path) -> None:
    other = tmp_path / "finished.mcap"
    with TrialLogWriter(other, TrialLogMetadata("finished", "p", "c", "s", 0, "lwr4"), ["a1"]) as w:
        w.append(0.0, *[np.zeros(1)] * 3, np.zeros(3), np.eye(3), *[np.zeros(3)] * 6, 0.0, 0.0, 0.0)
    before = other.read_bytes()
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)])
    try:
        deadline = time.monotonic() + 60
        while not (path.exists() and path.stat().st_size > 250_000) and time.monotonic() < deadline:
            time.sleep(0.05)
            assert proc.poll() is None, "writer exited early"
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL

    # The mcap package's stream reader, without summary, up to the first broken record.
    decode = {}
    factory = DecoderFactory()
    schemas, channels, steps = {}, {}, []
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if type(record).__name__ == "Schema":
                    schemas[record.id] = record  # type: ignore[attr-defined]
                elif type(record).__name__ == "Channel":
                    channels[record.id] = record  # type: ignore[attr-defined]
                    decode[record.id] = factory.decoder_for("cdr", schemas[record.schema_id])  # type: ignore[attr-defined]
                elif isinstance(record, Message) and channels[record.channel_id].topic == "/joint_states":
                    steps.append(decode[record.channel_id](record.data))  # type: ignore[misc]
        except McapError:
            pass
    d = SLOW_DECIMATION
    assert len(steps) > 5
    for k, msg in enumerate(steps):  # a slow topic: one step in d (the writer's default, 50)
        assert msg.position == [float(d * k)] * 7

    log = read_trial_log(path)
    assert not log.complete and log.end == {} and log.truncation
    assert log.metadata is not None and log.metadata.trial_id == "killed"
    n = len(log["/tool/pose"])
    assert len(log["/joint_states"]) == len(steps) == -(-n // d)
    slow = log.metadata.slow_topics.split()
    for topic in log.topics:  # whole steps only: every per-step topic has the same prefix
        if topic != "/task/events":
            assert len(log[topic]) == (-(-n // d) if topic in slow else n), topic
    np.testing.assert_array_equal(log["/tool/pose"]["pose.position.y"], 2.0 * np.arange(n))
    np.testing.assert_allclose(log["/controller/state"]["t_s"], np.arange(n) * 1e-3, atol=1e-12)
    assert log["/task/events"]["name"].tolist() == ["start"]
    assert other.read_bytes() == before
    assert read_trial_log(other).complete
