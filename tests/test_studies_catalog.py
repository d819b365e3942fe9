"""The study catalog: transactions, claiming, recovery after a crash, refusal of foreign files."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from study.studies.catalog import Catalog, CatalogError


def _catalog(tmp_path: Path) -> Catalog:
    cat = Catalog.create(tmp_path / "catalog.sqlite", {"seed": "1", "protocol_sha256": "abc"})
    cat.add_subject("S01", "synthetic", {"k": 1.0})
    cat.add_schedule(
        [("S01-s1", "S01", 1, ["C1", "C2"])],
        [
            {
                "trial_id": f"t{i}",
                "ordinal": i,
                "session_id": "S01-s1",
                "subject": "S01",
                "condition_code": c,
                "block": i,
                "repetition": 0,
                "training": i == 0,
            }
            for i, c in enumerate(["C1", "C1", "C2"])
        ],  # fmt: skip
    )
    return cat


def test_claim_finish_and_progress(tmp_path: Path) -> None:
    cat = _catalog(tmp_path)
    assert [t.trial_id for t in cat.trials("pending")] == ["t0", "t1", "t2"]
    cat.claim("t0")
    with pytest.raises(CatalogError, match="not pending"):
        cat.claim("t0")
    cat.finish("t0", "completed", 1.5, "trials/t0.mcap", "ff", {"time_s": 12.0})
    done = cat.trials("completed")
    assert len(done) == 1 and done[0].metrics == {"time_s": 12.0} and done[0].attempts == 1
    assert ("S01-s1", "C1", "completed", 1) in cat.progress()
    with pytest.raises(ValueError, match="not one of"):
        cat.finish("t1", "great", 0.0, None, None, {})


def test_recover_makes_interrupted_trials_pending_again(tmp_path: Path) -> None:
    cat = _catalog(tmp_path)
    cat.claim("t1")
    cat.close()  # the run dies here
    again = Catalog.open(tmp_path / "catalog.sqlite")
    assert again.recover() == ["t1"]
    record = next(t for t in again.trials() if t.trial_id == "t1")
    assert record.status == "pending" and record.attempts == 1


def test_a_failed_transaction_changes_nothing(tmp_path: Path) -> None:
    cat = _catalog(tmp_path)
    with pytest.raises(sqlite3.IntegrityError):
        row = {"trial_id": "t9", "ordinal": 0, "session_id": "S01-s1", "subject": "S01"}
        cat.add_schedule(
            [], [{**row, "condition_code": "C1", "block": 0, "repetition": 0, "training": False}]
        )
    assert len(cat.trials()) == 3


def test_missing_corrupted_and_foreign_catalogs_are_refused(tmp_path: Path) -> None:
    with pytest.raises(CatalogError, match="not a study folder"):
        Catalog.open(tmp_path / "nope.sqlite")
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(CatalogError, match="not a readable study catalog"):
        Catalog.open(junk)
    foreign = tmp_path / "foreign.sqlite"
    db = sqlite3.connect(foreign)
    db.executescript("CREATE TABLE meta (key TEXT, value TEXT); CREATE TABLE trials (x);"
                     "INSERT INTO meta VALUES ('format', 'other/9');")  # fmt: skip
    db.commit()
    db.close()
    with pytest.raises(CatalogError, match="foreign catalog"):
        Catalog.open(foreign)
    with pytest.raises(CatalogError, match="already exists"):
        Catalog.create(foreign, {})


def test_a_catalog_planned_before_the_timeout_status_takes_it_and_keeps_its_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import study.studies.catalog as catalog

    old_trials = catalog._TRIALS.replace(" 'timeout',", "")  # the trial table of the first format
    assert old_trials != catalog._TRIALS
    monkeypatch.setattr(catalog, "_SCHEMA", catalog._SCHEMA.replace(catalog._TRIALS, old_trials))
    cat = _catalog(tmp_path)
    cat.claim("t0")
    cat.finish("t0", "completed", 1.5, "trials/t0.mcap", "ab", {"x": 1.0})
    cat.claim("t1")
    with pytest.raises(sqlite3.IntegrityError):  # the old table refuses the new status
        cat.finish("t1", "timeout", 2.0, None, None, {})
    cat.close()
    monkeypatch.undo()
    before = sqlite3.connect(tmp_path / "catalog.sqlite").execute("SELECT * FROM trials").fetchall()
    cat = Catalog.open(tmp_path / "catalog.sqlite")  # rebuilt in place
    after = sqlite3.connect(tmp_path / "catalog.sqlite").execute("SELECT * FROM trials").fetchall()
    assert after == before  # every row and column as it was
    cat.finish("t1", "timeout", 2.0, None, None, {})
    assert [t.status for t in cat.trials()] == ["completed", "timeout", "pending"]
    cat.close()
    again = Catalog.open(tmp_path / "catalog.sqlite")  # nothing left to rebuild
    assert [t.status for t in again.trials()] == ["completed", "timeout", "pending"]
    again.close()
