"""The embedded catalog of a study: subjects, sessions, trials, their status, attempts and results.

One SQLite database per study folder (``catalog.sqlite``), in WAL mode, every change in a
transaction, so a process killed at any moment leaves the catalog consistent: a trial is either
pending, running (claimed by a run that may have died: `recover` makes it pending again),
or finished with its status, timing, log checksum and metrics. Condition names never appear in
the trial table: trials carry blinded condition codes, and the key (code -> condition) stays in
the ``meta`` table until the analysis resolves it. Personal data never enter the catalog.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

FORMAT = "phri-study-catalog/1"
"""Value of meta.format: a catalog of another format (or another program) is refused."""

FINISHED = ("completed", "unstable", "limit", "timeout", "failed")
STATUSES = ("pending", "running", *FINISHED)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS subjects (
    pseudonym TEXT PRIMARY KEY,
    kind TEXT NOT NULL CHECK (kind IN ('synthetic', 'participant')),
    params_json TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS sessions (
    session_id TEXT PRIMARY KEY,
    subject TEXT NOT NULL REFERENCES subjects (pseudonym),
    ordinal INTEGER NOT NULL,
    condition_order TEXT NOT NULL
);
"""

#: The trial table (`Catalog.open` rebuilds it in a catalog planned before a status was added).
_TRIALS = """CREATE TABLE IF NOT EXISTS trials (
    trial_id TEXT PRIMARY KEY,
    ordinal INTEGER NOT NULL UNIQUE,
    session_id TEXT NOT NULL REFERENCES sessions (session_id),
    subject TEXT NOT NULL REFERENCES subjects (pseudonym),
    condition_code TEXT NOT NULL,
    block INTEGER NOT NULL,
    repetition INTEGER NOT NULL,
    training INTEGER NOT NULL,
    status TEXT NOT NULL DEFAULT 'pending'
        CHECK (status IN ('pending', 'running', 'completed', 'unstable', 'limit', 'timeout', 'failed')),
    attempts INTEGER NOT NULL DEFAULT 0,
    started_unix REAL,
    finished_unix REAL,
    wall_s REAL,
    log_path TEXT,
    log_sha256 TEXT,
    metrics_json TEXT
);
"""
_SCHEMA += _TRIALS


class CatalogError(RuntimeError):
    """A missing, corrupted or foreign catalog."""


@dataclass(frozen=True)
class TrialRecord:
    """One row of the trial table (blinded: a condition code, not a condition name)."""

    trial_id: str
    ordinal: int
    session_id: str
    subject: str
    condition_code: str
    block: int
    repetition: int
    training: bool
    status: str
    attempts: int
    log_sha256: str | None
    metrics: dict[str, Any] | None


class Catalog:
    """A study's SQLite catalog (open with `Catalog.create` or `Catalog.open`)."""

    def __init__(self, path: Path, connection: sqlite3.Connection) -> None:
        self.path = path
        self._db = connection

    # ------------------------------------------------------------------ life cycle
    @classmethod
    def create(cls, path: Path, meta: Mapping[str, str]) -> Catalog:
        """A new catalog at ``path`` (which must not exist) with the study's metadata."""
        path = Path(path)
        if path.exists():
            raise CatalogError(f"{path} already exists; a study is planned once")
        db = cls._connect(path)
        with db:
            db.executescript(_SCHEMA)
            db.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", [("format", FORMAT), *meta.items()])
        return cls(path, db)

    @classmethod
    def open(cls, path: Path) -> Catalog:
        """An existing catalog; a missing, corrupted or foreign file raises `CatalogError`."""
        path = Path(path)
        if not path.exists():
            raise CatalogError(f"no catalog at {path}: not a study folder (create one with `study plan`)")
        try:
            db = cls._connect(path)
            row = db.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()
            db.execute("SELECT count(*) FROM trials").fetchone()
        except sqlite3.DatabaseError as exc:
            raise CatalogError(f"{path} is not a readable study catalog ({exc})") from None
        if row is None or row[0] != FORMAT:
            found = row[0] if row else "none"
            raise CatalogError(f"{path} is a foreign catalog (format {found!r}, expected {FORMAT!r})")
        cls._accept_every_status(db)
        return cls(path, db)

    @staticmethod
    def _accept_every_status(db: sqlite3.Connection) -> None:
        """Rebuild the trial table of a catalog planned before a status existed (e.g. ``timeout``),
        in one transaction, rows unchanged, so an older study resumes and records every status."""
        query = "SELECT sql FROM sqlite_master WHERE type = 'table' AND name = 'trials'"
        (sql,) = db.execute(query).fetchone()
        if all(f"'{s}'" in sql for s in STATUSES):
            return
        db.execute("BEGIN IMMEDIATE")
        try:
            db.execute("ALTER TABLE trials RENAME TO trials_before")
            db.execute(_TRIALS)
            db.execute("INSERT INTO trials SELECT * FROM trials_before")
            db.execute("DROP TABLE trials_before")
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("COMMIT")

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        db = sqlite3.connect(str(path), timeout=30.0, isolation_level=None)
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=FULL")
        db.execute("PRAGMA foreign_keys=ON")
        return db

    def close(self) -> None:
        self._db.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """BEGIN IMMEDIATE ... COMMIT, rolled back on any error."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield self._db
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    # ------------------------------------------------------------------------ meta
    def meta(self) -> dict[str, str]:
        return dict(self._db.execute("SELECT key, value FROM meta").fetchall())

    # -------------------------------------------------------------------- planning
    def add_subject(self, pseudonym: str, kind: str, params: Mapping[str, Any]) -> None:
        with self.transaction() as db:
            db.execute(
                "INSERT INTO subjects (pseudonym, kind, params_json) VALUES (?, ?, ?)",
                (pseudonym, kind, json.dumps(dict(params), sort_keys=True)),
            )

    def add_schedule(
        self, sessions: Sequence[tuple[str, str, int, Sequence[str]]], trials: Sequence[Mapping[str, Any]]
    ) -> None:
        """Sessions (id, subject, ordinal, condition-code order) and trials (dicts of the columns)."""
        with self.transaction() as db:
            db.executemany(
                "INSERT INTO sessions (session_id, subject, ordinal, condition_order) VALUES (?, ?, ?, ?)",
                [(s, subj, o, json.dumps(list(order))) for s, subj, o, order in sessions],
            )
            db.executemany(
                "INSERT INTO trials (trial_id, ordinal, session_id, subject, condition_code, block, "
                "repetition, training) VALUES (:trial_id, :ordinal, :session_id, :subject, "
                ":condition_code, :block, :repetition, :training)",
                [{**t, "training": int(bool(t["training"]))} for t in trials],
            )

    # --------------------------------------------------------------------- running
    def recover(self) -> list[str]:
        """Trials left ``running`` by a run that died become ``pending`` again (returns their ids)."""
        with self.transaction() as db:
            ids = [r[0] for r in db.execute("SELECT trial_id FROM trials WHERE status = 'running'")]
            db.execute("UPDATE trials SET status = 'pending', started_unix = NULL WHERE status = 'running'")
        return ids

    def claim(self, trial_id: str) -> None:
        """Mark a pending trial running (one more attempt)."""
        with self.transaction() as db:
            cur = db.execute(
                "UPDATE trials SET status = 'running', attempts = attempts + 1, started_unix = ? "
                "WHERE trial_id = ? AND status = 'pending'",
                (time.time(), trial_id),
            )
            if cur.rowcount != 1:
                raise CatalogError(f"trial {trial_id} is not pending; it cannot be claimed")

    def count_attempt(self, trial_id: str) -> None:
        """One more attempt of a running trial (it is run again: its worker process died)."""
        with self.transaction() as db:
            cur = db.execute(
                "UPDATE trials SET attempts = attempts + 1 WHERE trial_id = ? AND status = 'running'",
                (trial_id,),
            )
            if cur.rowcount != 1:
                raise CatalogError(f"trial {trial_id} is not running; no attempt was counted")

    def finish(
        self,
        trial_id: str,
        status: str,
        wall_s: float,
        log_path: str | None,
        log_sha256: str | None,
        metrics: Mapping[str, Any],
    ) -> None:
        """Record a finished trial (status one of `FINISHED`)."""
        if status not in FINISHED:
            raise ValueError(f"status {status!r} is not one of: {', '.join(FINISHED)}")
        with self.transaction() as db:
            cur = db.execute(
                "UPDATE trials SET status = ?, finished_unix = ?, wall_s = ?, log_path = ?, "
                "log_sha256 = ?, metrics_json = ? WHERE trial_id = ? AND status = 'running'",
                (status, time.time(), wall_s, log_path, log_sha256,
                 json.dumps(dict(metrics), default=float), trial_id),
            )  # fmt: skip
            if cur.rowcount != 1:
                raise CatalogError(f"trial {trial_id} was not running; its result was not recorded")

    # --------------------------------------------------------------------- reading
    def trials(self, status: str | None = None) -> list[TrialRecord]:
        """Trials in schedule order, optionally only those with ``status``."""
        query = (
            "SELECT trial_id, ordinal, session_id, subject, condition_code, block, repetition, training, "
            "status, attempts, log_sha256, metrics_json FROM trials"
        )
        args: tuple[str, ...] = ()
        if status is not None:
            query += " WHERE status = ?"
            args = (status,)
        rows = self._db.execute(query + " ORDER BY ordinal", args).fetchall()
        return [
            TrialRecord(
                r[0],
                r[1],
                r[2],
                r[3],
                r[4],
                r[5],
                r[6],
                bool(r[7]),
                r[8],
                r[9],
                r[10],
                json.loads(r[11]) if r[11] else None,
            )  # fmt: skip
            for r in rows
        ]

    def counts(self) -> dict[str, int]:
        """Trials per status (only the statuses that occur)."""
        return {s: int(n) for s, n in self._db.execute("SELECT status, count(*) FROM trials GROUP BY status")}

    def progress(self) -> list[tuple[str, str, str, int]]:
        """(session, condition code, status, count) for a progress table."""
        return self._db.execute(
            "SELECT session_id, condition_code, status, count(*) FROM trials "
            "GROUP BY session_id, condition_code, status ORDER BY session_id, condition_code, status"
        ).fetchall()
