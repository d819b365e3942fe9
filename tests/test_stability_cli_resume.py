"""`study stability chart` and `study stability region` keep results as they finish (kill -9).

References: a chart killed with SIGKILL mid-run and run again reuses what the killed run kept
(the count of kept results, read from the files before the rerun) and its points equal
`min_damping` computed directly at their M_r, K_r; a region killed mid-run and run again gives
the region.csv of an uninterrupted run (slow); a checkpoint's reuse is seen by a verdict the
simulation would not give (a made-up 'unstable' at alpha = 1, where the probe is stable) and by
a counting function; a probe trial that fails is an error, not a vibration.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from study.cli import app
from study.stability import region as rg
from study.stability.checkpoint import Checkpoint, CheckpointError, KeptResults
from study.stability.circle import min_damping

ROOT = Path(__file__).resolve().parent.parent
PROBE = ROOT / "protocols" / "stability-probe.toml"
STUDY = shutil.which("study") or "study"


def _kill_when(command: list[str], ready: object, timeout_s: float = 120.0) -> None:
    """Run ``command``, SIGKILL it as soon as ``ready()`` is true; it must not have ended."""
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    deadline = time.monotonic() + timeout_s
    try:
        while not ready():  # type: ignore[operator]
            assert proc.poll() is None, "the run ended before it could be killed: make it longer"
            assert time.monotonic() < deadline, "nothing was kept in time"
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(30)
    assert proc.returncode == -signal.SIGKILL


# ------------------------------------------------------------------------- checkpoints
def test_checkpoint_keeps_results_and_refuses_another_request(tmp_path: Path) -> None:
    request = {"a": 1, "sector": [float("nan"), 2.0]}
    kept = Checkpoint.open(tmp_path / "c", request)
    kept.put("z-d20-a1", {"stable": True})
    (tmp_path / "c" / ".z-d20-a0.5.json.123.tmp").write_text('{"key": "z-d2')  # a write cut by kill -9
    again = Checkpoint.open(tmp_path / "c", {"sector": [float("nan"), 2.0], "a": 1})  # NaN == NaN
    assert again.items() == {"z-d20-a1": {"stable": True}} and len(again) == 1
    assert again.get("z-d20-a0.5") is None
    with pytest.raises(CheckpointError, match=r"differs in: a\)$"):
        Checkpoint.open(tmp_path / "c", {"a": 2, "sector": [float("nan"), 2.0]})


def test_kept_results_are_not_computed_again(tmp_path: Path) -> None:
    calls: list[int] = []

    def imap(items: list[int]):  # type: ignore[no-untyped-def]
        for i, x in enumerate(items):
            calls.append(x)
            yield i, x * x

    first = KeptResults(Checkpoint.open(tmp_path / "k", {}), flush_items=2)
    assert first.map("sq", imap, [1, 2, 3], ["1", "2", "3"]) == [1, 4, 9]
    second = KeptResults(Checkpoint(tmp_path / "k"))
    assert second.kept() == 3
    assert second.map("sq", imap, [3, 4, 1], ["3", "4", "1"]) == [9, 16, 1]
    assert calls == [1, 2, 3, 4] and second.reused == 2


# ------------------------------------------------------------------------------- chart
CHART = ["stability", "chart", "--sector", "80,300", "--delay-s", "0.1", "--mass-kg", "2", "--n", "20",
         "--exact", "--jobs", "1"]  # fmt: skip


def _chunks(out: Path, phase: str) -> list[Path]:
    return [p for p in out.glob(f"chart-partial-*/{phase}-*.json")]


def test_chart_killed_mid_run_resumes_from_what_it_kept(tmp_path: Path) -> None:
    out = tmp_path / "chart"
    _kill_when([STUDY, *CHART, "--out", str(out)], lambda: bool(_chunks(out, "damp")))
    assert not list(out.glob("fig29*.csv"))  # killed before the end
    kept = sum(len(json.loads(p.read_text())["value"]["items"]) for p in _chunks(out, "damp"))
    assert 0 < kept < 400
    res = CliRunner().invoke(app, [*CHART, "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "resuming" in res.output
    reused = int(res.output.split(" results reused")[0].rsplit("; ", 1)[1])
    assert kept + 20 <= reused <= 400 + 20  # every kept damping (once per point), the 20 rows of M_r, K_r
    frame = pd.read_csv(out / "fig29_dx_m2kg.csv")
    assert len(frame) == 400 and frame["min_damping_ns_per_m"].notna().all()
    for _, r in frame.iloc[[0, 101, 277, 399]].iterrows():
        md = min_damping(2.0, 0.1, 80.0, 300.0, "pade1", r["robot_mass_kg"], r["robot_stiffness_n_per_m"])
        assert r["min_damping_ns_per_m"] == pytest.approx(md.min_damping_ns_per_m, rel=1e-5)
    assert not list(out.glob("chart-partial-*"))  # removed once the chart is written


# ------------------------------------------------------------------------------ region
def _case(tmp_path: Path) -> rg.ProbeCase:
    request = rg.RegionRequest(PROBE, overrides=("protocol.duration_s=1",), dampings_ns_per_m=(60.0,))
    Checkpoint.open(tmp_path / "trials", request.fingerprint())
    (case,) = request.cases(tmp_path / "trials")
    return case


def test_region_replays_the_verdicts_it_kept(tmp_path: Path) -> None:
    case = _case(tmp_path)
    made_up = rg.Evaluation(1.0, 60.0, False, "unstable", "made up", 4.1, 9.0, 0.5, 3.0)
    Checkpoint(tmp_path / "trials").put(rg.evaluation_key("z", 60.0, 1.0), made_up.__dict__)
    b = rg.find_boundary(case, 0.05, 1.0, 0.3)  # alpha = 1 is tested first: its verdict is kept
    assert b.evaluations == (made_up,) and b.bisection.status == "unstable_at_upper_bound"
    assert b.wall_s == 3.0


def test_a_failed_probe_trial_stops_the_search(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    case = _case(tmp_path)

    class Failed:
        row = {"status": "failed", "reason": "ZeroDivisionError: boom"}

    monkeypatch.setattr(rg, "run_trial", lambda spec: Failed())
    with pytest.raises(rg.RegionError, match="failed .ZeroDivisionError: boom.: a fault of the simulation"):
        rg.find_boundary(case, 0.05, 1.0, 0.3)
    assert len(Checkpoint(tmp_path / "trials")) == 0  # no verdict kept


def test_region_refuses_the_trials_of_another_request(tmp_path: Path) -> None:
    out = tmp_path / "r"
    other = rg.RegionRequest(PROBE, overrides=("protocol.duration_s=2",))
    Checkpoint.open(out / "probe-trials", other.fingerprint())
    res = CliRunner().invoke(
        app, ["stability", "region", "--set", "protocol.duration_s=1", "--out", str(out)]
    )
    assert res.exit_code == 2
    assert "holds the results of another request (it differs in: overrides)" in res.output


REGION = ["stability", "region", "--dampings", "20,60", "--tol", "0.3", "--alpha-lo", "0.05",
          "--set", "protocol.duration_s=1"]  # fmt: skip


@pytest.mark.slow
def test_region_killed_mid_run_gives_the_uninterrupted_result(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    trials = out / "probe-trials"
    _kill_when(
        [STUDY, *REGION, "--out", str(out)],
        lambda: len([p for p in trials.glob("*.json") if p.name != "request.json"]) >= 2,
        timeout_s=600,
    )
    assert not (out / "region.csv").exists()
    kept = len([p for p in trials.glob("*.json") if p.name != "request.json"])
    resumed = CliRunner().invoke(app, [*REGION, "--out", str(out)])
    assert resumed.exit_code == 0, resumed.output
    assert f"resuming: {kept} probe trials" in resumed.output
    plain = CliRunner().invoke(app, [*REGION, "--out", str(tmp_path / "plain")])
    assert plain.exit_code == 0, plain.output
    a = pd.read_csv(out / "region.csv").drop(columns="wall_s")
    b = pd.read_csv(tmp_path / "plain" / "region.csv").drop(columns="wall_s")
    pd.testing.assert_frame_equal(a, b)
    assert not trials.exists() and not (out / "region-partial.csv").exists()
