"""What logging costs per control step, for `study bench`."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from study.logs.metadata import TrialLogMetadata
from study.logs.writer import TrialLogWriter


def log_cost_per_step_us(steps: int = 5000, n_joints: int = 7, blocks: int = 5) -> float:
    """Median over ``blocks`` runs of the wall time per `TrialLogWriter.append` [us], chunks,
    compression and disk writes included (every topic, a 7-joint arm, decimation 1, the slow
    topics at the writer's default `SLOW_DECIMATION`, its default message indexes). Closing
    (summary, footer, fsync: a few ms once per trial) is not included."""
    rng = np.random.default_rng(0)
    q, x = rng.normal(size=n_joints), rng.normal(size=3)
    R, K = np.eye(3), 300.0 * np.eye(3)
    meta = TrialLogMetadata("bench", "bench", "bench", "bench", 0, "lwr4")
    names = [f"a{i + 1}" for i in range(n_joints)]
    costs = []
    with tempfile.TemporaryDirectory() as tmp:
        for b in range(blocks + 1):
            writer = TrialLogWriter(Path(tmp) / f"{b}.mcap", meta, names, law="impedance")
            start = time.perf_counter()
            for k in range(steps):
                writer.append(k * 1e-3, q, q, q, x, R, x, x, x, x, x, x, 0.5, 0.1, 0.0, x, 0.3, K, x)
            costs.append((time.perf_counter() - start) / steps * 1e6)
            writer.close()
    return float(np.median(costs[1:]))  # the first run loads the numba caches
