"""The runner: trials are deterministic for a seed, independent of batching, and bad trials are
reported, not raised."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.protocols import load_protocol
from study.runner import resolve_cohort, run_protocol, run_trial, sample_subjects, trials

ROOT = Path(__file__).resolve().parent.parent
FORCE_STEP = ROOT / "protocols" / "force-step.toml"
GUIDANCE = ROOT / "protocols" / "linear-guidance.toml"
SHORT = ["duration_s=0.3", "protocol.repetitions=2"]


def _series(overrides: list[str]) -> list[pd.DataFrame]:
    proto = load_protocol(FORCE_STEP, [*SHORT, *overrides])
    return [run_trial(spec).frame for spec in trials(proto)]


def test_same_seed_same_numbers_and_repetitions_differ() -> None:
    a = _series(["protocol.seed=3"])
    b = _series(["protocol.seed=3"])
    c = _series(["protocol.seed=4"])
    for x, y in zip(a, b, strict=True):
        pd.testing.assert_frame_equal(x, y)
    # hardware noise and model error are drawn per trial: repetitions and seeds differ
    assert not np.allclose(a[0]["fx_hat_n"], a[1]["fx_hat_n"])
    assert not np.allclose(a[0]["fx_hat_n"], c[0]["fx_hat_n"])


def test_results_do_not_depend_on_jobs(tmp_path: Path) -> None:
    proto = load_protocol(FORCE_STEP, [*SHORT, "logging.csv=true"])
    serial = run_protocol(proto, tmp_path / "serial", jobs=1)
    parallel = run_protocol(proto, tmp_path / "parallel", jobs=2)
    cols = ["trial_id", "status", "steps", "final_speed_m_s", "max_force_n", "work_j"]
    pd.testing.assert_frame_equal(serial[cols], parallel[cols])
    for tid in serial["trial_id"]:
        pd.testing.assert_frame_equal(
            pd.read_csv(tmp_path / "serial" / "trials" / f"{tid}.csv"),
            pd.read_csv(tmp_path / "parallel" / "trials" / f"{tid}.csv"),
        )


def test_an_unbuildable_trial_is_reported_as_failed() -> None:
    # a posture far outside the workspace limits is rejected by the protocol layer; a failure
    # while building (here: an observer gain too high for the control period) must be a row
    proto = load_protocol(FORCE_STEP, ["duration_s=0.3", "controller.observer_gain_per_s=5000"])
    out = run_trial(next(trials(proto)))
    assert out.row["status"] == "failed" and "too high" in str(out.row["reason"])
    assert out.frame.empty


def test_force_step_logs_the_force_switching_on_and_the_end(tmp_path: Path) -> None:
    # reference: the protocol's force.start_s and duration_s; the force column of the series
    proto = load_protocol(FORCE_STEP, ["duration_s=0.5", "logging.csv=true"])
    start_s, newton = proto.force.start_s, np.array(proto.force.newton)
    run_protocol(proto, tmp_path / "run")
    events = pd.read_csv(next((tmp_path / "run" / "trials").glob("*.events.csv")))
    assert list(events["name"]) == ["start", "force_on", "end"]
    t = events.set_index("name")["t_s"]
    dt = 1.0 / proto.robot.control_rate_hz
    assert start_s <= t["force_on"] < start_s + dt  # the first control period at or after start_s
    assert t["end"] == pytest.approx(proto.meta.duration_s, abs=dt / 2)
    frame = pd.read_csv(next((tmp_path / "run" / "trials").glob("*-r00.csv")))
    force = frame[["fx_n", "fy_n", "fz_n"]].to_numpy()
    assert np.abs(force[frame["t_s"] < t["force_on"]]).max() == 0.0
    after = force[frame["t_s"] >= t["force_on"]]
    assert len(after) > 0 and (after == newton).all()


def test_guidance_out_of_time_is_a_timeout_with_its_event() -> None:
    # 2 s cannot be enough: the P1-P3-P5 line is 1.2 m long (P3 -> P5 -> P1 -> P3) and no
    # subject of the cohort plans faster than 0.3 m/s (preferred_peak_speed_m_s high bound)
    proto = load_protocol(GUIDANCE, ["subjects.n=1", "duration_s=2"])
    spec = next(s for s in trials(proto, sample_subjects(proto, resolve_cohort(proto))))
    assert proto.meta.duration_s < 1.2 / 0.3
    out = run_trial(spec)
    assert out.row["status"] == "timeout" and "duration_s = 2 s" in str(out.row["reason"])
    assert out.events["name"].iloc[-1] == "timeout"
    assert out.events["t_s"].iloc[-1] == pytest.approx(2.0)
    assert np.isnan(float(out.row["time_s"]))  # type: ignore[arg-type]


def test_the_manifest_revision_says_when_the_checkout_differs_from_its_commit(tmp_path: Path) -> None:
    import subprocess

    from study.runner import _git_revision

    def git(*args: str) -> None:
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "a.txt").write_text("one\n")
    git("add", "a.txt")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    rev = ["git", "-C", str(tmp_path), "rev-parse", "HEAD"]
    head = subprocess.run(rev, capture_output=True, text=True).stdout
    assert _git_revision(tmp_path) == head.strip()
    (tmp_path / "a.txt").write_text("two\n")
    assert _git_revision(tmp_path) == head.strip() + " (with uncommitted changes)"
    git("add", "a.txt")  # staged, not committed: still not the commit
    assert _git_revision(tmp_path) == head.strip() + " (with uncommitted changes)"
    (tmp_path / "b.txt").write_text("untracked\n")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "two")
    head = subprocess.run(rev, capture_output=True, text=True).stdout
    assert _git_revision(tmp_path) == head.strip()  # an untracked file is not a change


def test_the_manifest_revision_is_unknown_without_a_commit(tmp_path: Path) -> None:
    import subprocess

    from study.runner import _git_revision

    assert _git_revision(tmp_path / "none") == "unknown"  # no such folder
    subprocess.run(["git", "-C", str(tmp_path), "init", "-q"], check=True)
    assert _git_revision(tmp_path) == "unknown"  # a repository without a commit


def test_a_relative_cohort_is_found_the_same_way_from_any_working_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A copy of writing-task.toml elsewhere names subjects/default.toml: it resolves to this
    checkout's file whatever the working directory; a cohort beside the copy wins; a missing one
    names every place looked in."""
    from study.protocols.loader import load_protocol
    from study.runner import RunError, resolve_cohort

    root = Path(__file__).resolve().parent.parent
    copy = tmp_path / "mine" / "writing.toml"
    copy.parent.mkdir()
    copy.write_text((root / "protocols" / "writing-task.toml").read_text())
    for cwd in (tmp_path, root):
        monkeypatch.chdir(cwd)
        assert resolve_cohort(load_protocol(copy)) == root / "subjects" / "default.toml"
    (copy.parent / "subjects").mkdir()
    mine = copy.parent / "subjects" / "default.toml"
    mine.write_text((root / "subjects" / "default.toml").read_text())
    assert resolve_cohort(load_protocol(copy)) == mine
    with pytest.raises(RunError, match="looked for") as err:
        resolve_cohort(load_protocol(copy, ["subjects.cohort=nowhere/x.toml"]))
    for place in (copy.parent, tmp_path, root):  # beside, the folder above, the checkout (= cwd here)
        assert str(place / "nowhere" / "x.toml") in str(err.value)
