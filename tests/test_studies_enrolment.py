"""Enrolment after planning: later participants continue the Latin square, are scheduled and run;
`study plan --set`; integer `study status` with totals; the balance report."""

from __future__ import annotations

import itertools
import json
import os
import sqlite3
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats
from typer.testing import CliRunner

from study.cli import app
from study.studies.catalog import Catalog
from study.studies.enrolment import balance_of, enrol_participant, enrolled_orders, schedule_registered
from study.studies.folder import StudyError, open_study, plan_study, run_study
from study.studies.lock import StudyBusyError, StudyLock
from study.studies.registry import add_participant, pseudonyms, stand_in
from study.subjects.cohort import load_cohort

ROOT = Path(__file__).resolve().parent.parent
cli = CliRunner()


def _writing(tmp_path: Path, duration_s: float = 0.3) -> Path:
    """The writing task (3 conditions, cohort subjects), trials cut to ``duration_s``."""
    text = (ROOT / "protocols" / "writing-task.toml").read_text()
    text = text.replace("duration_s = 45.0", f"duration_s = {duration_s}")
    text = text.replace(
        'cohort = "subjects/default.toml"', f'cohort = "{ROOT / "subjects" / "default.toml"}"'
    )
    path = tmp_path / "writing-task.toml"
    path.write_text(text)
    return path


def _one_dof(tmp_path: Path) -> Path:
    """The 1-DOF study (8 conditions, scripted operator), trials of 0.3 s."""
    path = tmp_path / "one-dof.toml"
    path.write_text(
        (ROOT / "protocols" / "one-dof.toml").read_text().replace("duration_s = 7.0", "duration_s = 0.3")
    )
    return path


def _enrol(study: Path, n: int) -> list[str]:
    return [enrol_participant(study, f"Person {i}", 30.0, 1.7, "right").pseudonym for i in range(n)]


def _orders(study: Path) -> list[tuple[str, ...]]:
    cat = Catalog.open(study / "catalog.sqlite")
    try:
        return [order for _, order in enrolled_orders(cat)]
    finally:
        cat.close()


def _williams_property(orders: list[tuple[str, ...]], per_cell: int) -> None:
    """The two properties of a full pass of a Williams design, counted here from the orders."""
    codes = sorted(orders[0])
    for pos in range(len(codes)):
        column = [o[pos] for o in orders]
        assert all(column.count(c) == per_cell for c in codes), (pos, column)
    follows = {pair: 0 for pair in itertools.permutations(codes, 2)}
    for o in orders:
        for a, b in itertools.pairwise(o):
            follows[(a, b)] += 1
    assert set(follows.values()) == {per_cell}, follows


def test_participants_added_after_planning_complete_the_even_square(tmp_path: Path) -> None:
    # 8 conditions: an 8-row square; the planned scripted subject is row 1, seven participants follow
    study = plan_study(_one_dof(tmp_path), tmp_path / "study", seed=4)
    assert len(_orders(study)) == 1
    assert _enrol(study, 7) == [f"P{i:02d}" for i in range(1, 8)]
    orders = _orders(study)
    assert len(orders) == 8 and len(set(orders)) == 8  # eight distinct rows
    _williams_property(orders, per_cell=1)  # each code once per position, each pair follows once
    cat = Catalog.open(study / "catalog.sqlite")
    b = balance_of(cat)
    records = cat.trials()
    cat.close()
    assert b.complete and b.positions_balanced and b.carryover_balanced and b.missing == 0
    # trials scheduled as the planned ones: one block per code, ordinals continue, ids blinded
    assert [t.ordinal for t in records] == list(range(64))
    assert all(t.trial_id == f"{t.subject}-{t.condition_code}-r00" for t in records)
    sheet = pd.read_csv(study / "schedule.csv")
    assert list(sheet["trial_id"]) == [t.trial_id for t in records]


def test_a_later_participant_gets_the_row_a_planned_subject_would_have(tmp_path: Path) -> None:
    # odd count (3 conditions): the square and its mirror, 6 rows; n-th enrolled = n-th planned
    proto = _writing(tmp_path)
    planned = plan_study(proto, tmp_path / "planned", seed=11, overrides=["subjects.n=6"])
    later = plan_study(proto, tmp_path / "later", seed=11, overrides=["subjects.n=1"])
    _enrol(later, 5)
    assert _orders(later) == _orders(planned)
    _williams_property(_orders(later), per_cell=2)
    cat = Catalog.open(later / "catalog.sqlite")
    assert cat.meta()["blinding_key"] == Catalog.open(planned / "catalog.sqlite").meta()["blinding_key"]
    b = balance_of(cat)
    cat.close()
    assert b.n_rows == 6 and b.complete


def test_the_balance_report_before_and_after_a_full_pass(tmp_path: Path) -> None:
    study = plan_study(_writing(tmp_path), tmp_path / "study", seed=2, overrides=["subjects.n=1"])
    _enrol(study, 4)  # 5 of 6: one short of a full pass
    text = cli.invoke(app, ["schedule", str(study), "--balance"])
    assert text.exit_code == 0, text.output
    assert "enrolled subjects: 5" in text.output and "6 rows" in text.output
    assert "not a multiple of the square's 6 rows: 1 more enrolment(s)" in text.output
    assert "positions balanced: no" in text.output
    _enrol(study, 1)  # just complete
    text = cli.invoke(app, ["schedule", str(study), "--balance"]).output
    assert (
        "6 enrolled = 1 full pass(es)" in text and "positions balanced: yes; carry-over balanced: yes" in text
    )
    _enrol(study, 1)  # just past: the next pass starts
    text = cli.invoke(app, ["schedule", str(study), "--balance"]).output
    assert "5 more enrolment(s)" in text


def test_a_later_participant_runs_with_a_stand_in_from_the_cohort(tmp_path: Path) -> None:
    proto = _writing(tmp_path)
    study = plan_study(
        proto, tmp_path / "study", seed=3,
        overrides=["subjects.n=1", "protocol.repetitions=1", "subjects.training_repetitions=0"],
    )  # fmt: skip
    added = cli.invoke(app, ["subjects", "add", str(study), "--name", "Ada Lovelace", "--age", "36",
                             "--height-m", "1.65", "--handedness", "left"])  # fmt: skip
    assert added.exit_code == 0, added.output
    assert added.stdout.strip() == "P01"
    assert "row 2 of the 6-row Latin square" in added.output and "3 trials scheduled" in added.output
    table = run_study(study)
    assert len(table) == 6 and (table["status"] != "failed").all(), table[["trial_id", "status", "reason"]]
    mine = table[table["subject"] == "P01"]
    assert len(mine) == 3 and set(mine["condition"]) == {"C1", "C2", "C3"}
    assert all((study / "trials" / f"{t}.mcap").exists() for t in mine["trial_id"])
    cat = Catalog.open(study / "catalog.sqlite")
    assert all(t.status != "pending" for t in cat.trials())
    cat.close()
    for path in study.rglob("*"):
        if path.is_file() and path.name != "participants.json":
            assert b"Lovelace" not in path.read_bytes(), path


def test_stand_ins_are_fixed_per_pseudonym_and_drawn_from_the_cohort(tmp_path: Path) -> None:
    cohort = tmp_path / "cohort.toml"
    cohort.write_text(
        '[cohort]\nname = "t"\nseed = 5\n[parameters]\n'
        'k_par_b3_n_per_m = { dist = "uniform", low = 300.0, high = 400.0 }\n'
    )
    spec = load_cohort(cohort)
    assert stand_in(spec, "P01") == stand_in(spec, "P01") and stand_in(spec, "P01").subject_id == "P01"
    values = [stand_in(spec, f"P{i:03d}").k_par_b3_n_per_m for i in range(1, 301)]
    assert min(values) >= 300.0 and max(values) <= 400.0
    assert stats.kstest(values, stats.uniform(300.0, 100.0).cdf).pvalue > 0.01  # the cohort's law
    with pytest.raises(ValueError):
        stand_in(spec, "")


def test_an_enrolment_that_cannot_continue_the_schedule_registers_nobody(tmp_path: Path) -> None:
    study = plan_study(_one_dof(tmp_path), tmp_path / "study", seed=4)
    db = sqlite3.connect(study / "catalog.sqlite")
    with db:
        key = json.loads(db.execute("SELECT value FROM meta WHERE key = 'blinding_key'").fetchone()[0])
        swapped = dict(zip(key, reversed(list(key.values())), strict=True))
        db.execute("UPDATE meta SET value = ? WHERE key = 'blinding_key'", (json.dumps(swapped),))
    db.close()
    with pytest.raises(StudyError, match="cannot be continued"):
        enrol_participant(study, "X Y", 30.0, 1.7, "right")
    assert pseudonyms(study) == []
    bad = cli.invoke(app, ["subjects", "add", str(study), "--name", "X", "--age", "30", "--height-m", "1.7",
                           "--handedness", "right"])  # fmt: skip
    assert bad.exit_code == 2 and "cannot be continued" in bad.output


def test_enrolment_waits_for_no_run_and_heals_an_interrupted_one(tmp_path: Path) -> None:
    study = plan_study(_one_dof(tmp_path), tmp_path / "study", seed=4)
    with StudyLock(study), pytest.raises(StudyBusyError):
        enrol_participant(study, "X Y", 30.0, 1.7, "right")
    assert pseudonyms(study) == []
    # registered and in the catalog but never scheduled (what `subjects add` did before enrolment)
    pseudonym = add_participant(study, "Old Style", 40.0, 1.8, "left")
    cat, _, _ = open_study(study)
    cat.add_subject(pseudonym, "participant", {})
    cat.close()
    healed = schedule_registered(study)
    assert [(e.pseudonym, e.row, e.n_rows, e.n_trials) for e in healed] == [("P01", 2, 8, 8)]
    assert schedule_registered(study) == []  # idempotent
    assert len(_orders(study)) == 2


def test_plan_set_freezes_the_overrides_and_bad_keys_exit_2(tmp_path: Path) -> None:
    proto = _writing(tmp_path)
    study = tmp_path / "study"
    ok = cli.invoke(app, ["plan", str(proto), "--out", str(study), "--set", "subjects.n=2",
                          "--set", "protocol.repetitions=1"])  # fmt: skip
    assert ok.exit_code == 0, ok.output
    assert (study / "protocol.toml").read_bytes() == proto.read_bytes()  # the file itself is unchanged
    cat, frozen, subjects = open_study(study)  # the hash still checks
    trials = cat.trials()
    assert json.loads(cat.meta()["overrides"]) == ["subjects.n=2", "protocol.repetitions=1"]
    cat.close()
    assert frozen.subjects.n == 2 and frozen.meta.repetitions == 1 and subjects is not None
    assert sorted({t.subject for t in trials}) == ["S01", "S02"]  # the file says n = 5
    assert len(trials) == 2 * 3 * (1 + 1)  # 2 subjects x 3 conditions x (1 training + 1 measured)
    assert cli.invoke(app, ["status", str(study)]).exit_code == 0
    for bad, named in [("subjects.bogus=1", "subjects.bogus"), ("subjects.n=0", "subjects.n")]:
        out = tmp_path / f"bad-{named}"
        result = cli.invoke(app, ["plan", str(proto), "--out", str(out), "--set", bad])
        assert result.exit_code == 2 and named in result.output and str(proto) in result.output, result.output
        assert not out.exists()  # nothing left behind
    unknown = cli.invoke(app, ["plan", str(proto), "--out", str(tmp_path / "u"), "--set", "subjects.bogus=1"])
    assert "valid keys of [subjects]" in unknown.output and "n, hand" in unknown.output
    just_in = cli.invoke(app, ["plan", str(proto), "--out", str(tmp_path / "n1"), "--set", "subjects.n=1"])
    assert just_in.exit_code == 0, just_in.output


def test_status_prints_integer_counts_and_the_totals(tmp_path: Path) -> None:
    study = plan_study(_one_dof(tmp_path), tmp_path / "study", seed=4)
    cat = Catalog.open(study / "catalog.sqlite")
    ids = [t.trial_id for t in cat.trials()]
    for tid, status in [(ids[0], "completed"), (ids[1], "completed"), (ids[2], "limit")]:
        cat.claim(tid)
        cat.finish(tid, status, 0.1, None, None, {})
    cat.claim(ids[3])  # left running
    cat.close()
    # the truth, counted straight from the database
    db = sqlite3.connect(study / "catalog.sqlite")
    truth = dict(db.execute("SELECT status, count(*) FROM trials GROUP BY status").fetchall())
    db.close()
    assert truth == {"completed": 2, "limit": 1, "running": 1, "pending": 4}
    text = cli.invoke(app, ["status", str(study)])
    assert text.exit_code == 0, text.output
    lines = text.output.strip().splitlines()
    note = lines.pop()  # no run holds the lock: the running trial was left by a stopped run
    assert note.startswith("no run holds") and "1 trial(s) marked running" in note
    assert lines[-1] == "3 of 8 done (2 completed, 1 limit), 1 running, 4 pending"
    assert ".0" not in text.output  # integers, not pivot_table's floats
    assert lines[0].split() == ["pending", "running", "completed", "limit"]  # the catalog's order
    rows = [line.split() for line in lines[2:-1]]
    assert [r[:2] for r in rows] == [["scripted-s1", f"C{i}"] for i in range(1, 9)]
    cells = [[int(v) for v in r[2:]] for r in rows]  # int() refuses "1.0"
    assert [sum(col) for col in zip(*cells, strict=True)] == [4, 1, 2, 1]
    from study.studies.lock import StudyLock

    with StudyLock(study):  # a live run holds the lock: its running trial is its own
        held = cli.invoke(app, ["status", str(study)]).output.strip().splitlines()
    assert held[-1] == f"being run by pid {os.getpid()}"
    data = json.loads(cli.invoke(app, ["status", str(study), "--json"]).output)
    assert all(isinstance(r["trials"], int) for r in data["progress"])
    assert data["totals"] == {"trials": 8, "done": 3, "running": 1, "pending": 4, "by_status": truth}
