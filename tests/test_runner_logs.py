"""The runner streams each trial's MCAP log: a killed trial leaves a readable prefix under a
temporary name, never a file that could pass for a finished trial."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from study.logs import read_trial_log

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = """
import sys
from pathlib import Path
from study.protocols import load_protocol
from study.runner import run_trial, trials
proto = load_protocol(sys.argv[1], ["duration_s=300", "force.newton=0,0,0"])
run_trial(next(trials(proto)), log_path=Path(sys.argv[2]))
"""


def test_killed_trial_leaves_a_readable_prefix_and_no_final_log(tmp_path: Path) -> None:
    final = tmp_path / "trial.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(ROOT / "protocols" / "force-step.toml"), str(final)],
        cwd=tmp_path,
    )
    try:
        deadline = time.time() + 120
        tmp: list[Path] = []
        while time.time() < deadline:
            tmp = [p for p in tmp_path.glob(".trial.mcap.*.tmp") if p.stat().st_size > 200_000]
            if tmp or proc.poll() is not None:
                break
            time.sleep(0.05)
        assert tmp, "the trial never streamed a chunk"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not final.exists()  # never under the final name
    log = read_trial_log(tmp[0])
    assert not log.complete
    joints = log.topics["/joint_states"]
    assert len(joints) > 20  # >= 200 kB of steps, /joint_states on one in logging.slow_decimation = 50
    t = joints["t_s"].to_numpy() if "t_s" in joints else joints.iloc[:, 0].to_numpy()
    assert (t[1:] > t[:-1]).all()  # a clean prefix of whole steps
