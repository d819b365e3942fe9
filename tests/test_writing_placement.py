"""Issue 9 item 3: one sheet at one place for every subject, and each subject's approach.

Seed 000 Section VII-B: the path is drawn on a paper sheet on the desk, q_i is "chosen to
facilitate the execution of the writing task", and each subject looks for "the best fitting
starting point of the path"; H runs from the time "the drawing tool touches the paper on the
desk to start writing". So the figure lies where the protocol's ``[writing] origin_offset_m``
puts it (x, y from the pen tip at q_i), for everybody; each subject first carries the pen, lifted,
to its own start point and presses it down there. Before the fix the figure was moved under each
subject's start point, so S02's (start at 0.29 of the figure) reached 19 cm beyond q_i, where the
robot's apparent inertia is largest, and vibrated at 45 Hz in writing-redundancy.

References computed here, not by the code under test: the figure's box from its pieces (a 0.20 m
line, then 0.05 + 0.05 (arc radius) + 0.05 m up: 0.20 m x 0.15 m from its origin), its length
0.5 + 0.05 pi m, the start point of S02 on the first line (origin + (f L, 0)), the offsets read
from the TOML files with tomllib.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.protocols.loader import load_protocol
from study.runner import run_trial, sample_subjects, trials
from study.subjects.params import SubjectParams
from study.tasks.path import WRITING_PIECES
from study.tasks.writing import APPROACH_CLEARANCE_M, WritingTask, start_fraction

ROOT = Path(__file__).resolve().parent.parent
COHORT = ROOT / "subjects" / "default.toml"
PROTOCOLS = ("writing-task", "writing-laws", "writing-redundancy")
FIGURE_LENGTH_M = 0.5 + 0.05 * math.pi  # lines 0.2 + 4 x 0.05 + 0.1, two quarter arcs of R = 0.05
PEN_M = np.array([-0.54, 0.005, 0.30])  # about where q_i holds the pen tip


def _offset(name: str) -> np.ndarray:
    """The protocol file's ``[writing] origin_offset_m``, read without the project's loader."""
    return np.array(
        tomllib.loads((ROOT / "protocols" / f"{name}.toml").read_text())["writing"]["origin_offset_m"]
    )


def _task(subject_id: str, offset: np.ndarray) -> WritingTask:
    return WritingTask(
        WRITING_PIECES,
        PEN_M,
        tuple(offset),
        start_fraction(subject_id),
        SubjectParams(subject_id=subject_id),
        np.random.default_rng(0),
    )


@pytest.mark.parametrize("name", PROTOCOLS)
def test_the_figure_lies_at_the_protocols_place_for_every_subject(name: str) -> None:
    offset = _offset(name)
    origin = PEN_M[:2] + offset[:2]
    figures = []
    for sid in ("S01", "S02", "S03", "S04", "S05"):
        task = _task(sid, offset)
        pts = task.figure.sample(0.001)
        np.testing.assert_allclose(pts[:, :2].min(axis=0), origin, atol=1e-9)
        np.testing.assert_allclose(pts[:, :2].max(axis=0), origin + [0.20, 0.15], atol=1e-9)
        np.testing.assert_allclose(pts[:, 2], PEN_M[2] + offset[2], atol=1e-12)
        assert task.path.length == pytest.approx(FIGURE_LENGTH_M, abs=1e-12)
        figures.append(pts)
    for pts in figures[1:]:
        np.testing.assert_array_equal(pts, figures[0])
    # the protocols' choice: the sheet centred under the pen at q_i, the paper 2 mm below it
    np.testing.assert_allclose(origin + [0.10, 0.075], PEN_M[:2], atol=1e-12)
    assert offset[2] == -0.002


def test_each_subject_starts_at_its_own_point_of_the_one_figure() -> None:
    offset = _offset("writing-task")
    f = start_fraction("S02")
    assert f * FIGURE_LENGTH_M < 0.20  # on the first line, along +x from the origin
    s02 = _task("S02", offset).path.point(0.0)
    np.testing.assert_allclose(s02[:2], PEN_M[:2] + offset[:2] + [f * FIGURE_LENGTH_M, 0.0], atol=1e-12)
    assert np.hypot(*(s02[:2] - PEN_M[:2])) > 0.1  # not under the pen: the subject must carry it there
    s05 = _task("S05", offset).path.point(0.0)
    assert np.hypot(*(s05[:2] - s02[:2])) > 0.15


def _start_from_origin(subject_id: str) -> np.ndarray:
    """A subject's start point relative to the figure's origin, from the figure's geometry: S02
    starts on the first line (+x from the origin), S05 on the last one (0.1 m down the y axis to
    the origin)."""
    s = start_fraction(subject_id) * FIGURE_LENGTH_M
    if subject_id == "S02":
        assert s < 0.2
        return np.array([s, 0.0])
    assert subject_id == "S05" and FIGURE_LENGTH_M - s < 0.1
    return np.array([0.0, FIGURE_LENGTH_M - s])


def _spec(protocol: str, trial_id: str, overrides: list[str]):  # type: ignore[no-untyped-def]
    proto = load_protocol(ROOT / "protocols" / f"{protocol}.toml", overrides)
    return next(s for s in trials(proto, sample_subjects(proto, COHORT)) if s.trial_id == trial_id)


def _events(events: pd.DataFrame) -> dict[str, float]:
    """First time of each event."""
    first: dict[str, float] = {}
    for t, name in zip(events["t_s"], events["name"], strict=True):
        first.setdefault(str(name), float(t))
    return first


def _first_seconds(trial_id: str):  # type: ignore[no-untyped-def]
    """The first 5 s of a writing-task trial of the default cohort, its first events, the pen
    at pen-down (x, y) and the subject's start point."""
    spec = _spec("writing-task", trial_id, ["subjects.n=5", "protocol.duration_s=5"])
    out = run_trial(spec)
    ev = _events(out.events)
    t = out.frame["t_s"].to_numpy()
    pen0 = out.frame[["x_m", "y_m", "z_m"]].iloc[0].to_numpy()
    start = pen0[:2] + _offset("writing-task")[:2] + _start_from_origin(spec.subject_id)
    down = out.frame[["x_m", "y_m"]].to_numpy()[np.searchsorted(t, ev["pen_down"])]
    return spec, out, ev, down, start


@pytest.mark.parametrize("trial_id", ["S02-lconst-r00", "S05-lconst-r00"])
def test_the_pen_is_carried_lifted_and_put_down_at_the_subjects_start_point(trial_id: str) -> None:
    """The first 5 s of a writing-task trial of the default cohort: until ``press`` the pen is in
    the air (never within the pen-down tolerance of the paper) and lifted to about the clearance;
    then the first contact (``pen_down``) is near the subject's start point (within 2 cm here,
    1 cm in the landing test below)."""
    spec, out, ev, down, start = _first_seconds(trial_id)
    assert ev["approach"] == 0.0
    assert "touch" not in ev
    assert 0.0 < ev["press"] < ev["pen_down"] < 5.0
    f = out.frame
    t = f["t_s"].to_numpy()
    pen0 = f[["x_m", "y_m", "z_m"]].iloc[0].to_numpy()
    paper = pen0[2] - 0.002
    carried = f[t < ev["press"]]
    assert carried["z_m"].min() > paper + spec.table("writing").pen_down_tol_m
    assert carried["z_m"].max() > paper + 0.75 * APPROACH_CLEARANCE_M
    assert np.hypot(*(start - pen0[:2])) > 0.1
    assert np.hypot(*(down - start)) < 0.02, (down, start)


@pytest.mark.parametrize("trial_id", ["S02-lconst-r00", "S05-lconst-r00"])
def test_the_pen_lands_within_a_centimetre_of_the_start_point(trial_id: str) -> None:
    """The first contact within 1 cm of the start point: the subject lowers the pen once it sees
    it at rest over the point (issue 12 §3; without that wait the carried pen, passing the point
    at 20-60 mm/s on the matched arm, landed 14-16 mm off), on the residual tared at rest."""
    _, _, _, down, start = _first_seconds(trial_id)
    assert np.hypot(*(down - start)) < 0.01, (down, start)


def test_s02_in_writing_redundancy_completes_on_the_one_sheet_and_h_runs_from_pen_down() -> None:
    """S02-const-man-r00 of the default cohort (lambda = 1.1 kg, D = 60 N s/m, manipulability
    task) stopped at 45 Hz with the figure moved under S02's start point (the slow test below); on
    the one sheet it completes, and its H is the time from the pen-down to the completion, not
    from the start of the trial (the approach comes first)."""
    out = run_trial(_spec("writing-redundancy", "S02-const-man-r00", []))
    assert out.row["status"] == "completed", out.row["reason"]
    assert out.row["task_completed"] == 1.0
    ev = _events(out.events)
    assert 0.5 < ev["press"] < ev["pen_down"]
    assert out.row["time_s"] == pytest.approx(ev["complete"] - ev["pen_down"], abs=1e-9)


@pytest.mark.slow
def test_s02_in_writing_redundancy_vibrated_with_the_figure_under_its_start_point() -> None:
    """The placement before the fix, reproduced by an origin offset that puts S02's start point
    under the pen (no approach then): on the robot the vibration was found on (the gaz2014
    inertial set) the same trial stops at the 45 Hz joint vibration. On today's default robot
    (ficuciello2015 with the drive inertia in the projector, since 329dc50) the old placement
    completes too, with a vibration index below 4 (measured 2.57; this test had not been rerun
    since that change and failed until it was split so, on 2026-12-25)."""
    old = [float(v) for v in -_start_from_origin("S02")] + [-0.002]
    offset = f"writing.origin_offset_m={old}"
    spec = _spec("writing-redundancy", "S02-const-man-r00", [offset, "robot.inertial_set=gaz2014"])
    assert spec.table("writing").origin_offset_m == pytest.approx(old)
    before = run_trial(spec)
    assert before.row["status"] == "unstable", before.row["reason"]
    assert "vibration" in str(before.row["reason"])
    today = run_trial(_spec("writing-redundancy", "S02-const-man-r00", [offset]))
    assert today.row["status"] == "completed", today.row["reason"]
    assert float(today.row["max_vibration_index"]) < 4.0
