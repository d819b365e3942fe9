"""Enrolment after planning: a participant registered later joins the study's schedule.

A real study enrols people while it runs. `study plan` schedules the planned subjects; each
participant registered afterwards (`enrol_participant`, ``study subjects add``) becomes the next
enrolled subject: the n-th enrolled subject (0-based, planned ones first, then participants in
registration order) takes row ``n mod k`` of the study's randomised balanced Latin square
(`study.studies.latin`, k rows), gets a session with the protocol's training block and blocks,
blinded codes and trial ids as the planned ones, and the trials run with ``study run STUDY``.
The continued schedule is rebuilt from the study seed and checked against the catalog: the
planned part must come out unchanged (same codes, orders, ids, ordinals), else nothing is added.

In a simulation a participant is played by a synthetic stand-in drawn from the frozen cohort
(`study.studies.registry.stand_in`, seeded by the cohort seed and the pseudonym); a study with a
scripted operator runs its scripted operator for them too, under their pseudonym. `balance_of`
reports how balanced the enrolled set is.
"""

from __future__ import annotations

import contextlib
import json
import os
import sqlite3
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from study.protocols import Protocol
from study.studies.catalog import Catalog
from study.studies.folder import StudyError, open_study
from study.studies.latin import Balance, balance, square_rows
from study.studies.lock import StudyLock
from study.studies.registry import add_participant, next_pseudonym, pseudonyms, stand_in
from study.studies.schedule import Schedule, build_schedule
from study.subjects.cohort import load_cohort
from study.subjects.params import SubjectParams

SCHEDULE_CSV = "schedule.csv"

People = dict[str, tuple[int, SubjectParams | None]]
"""Enrolled subjects by pseudonym: (enrolment index, parameters; None for the scripted operator)."""


@dataclass(frozen=True)
class Enrolment:
    """A subject's place in the study: session, Latin-square row (1-based) and trial count."""

    pseudonym: str
    session_id: str
    subject_index: int  # 0-based enrolment position
    row: int  # 1-based row of the randomised square: subject_index mod n_rows + 1
    n_rows: int
    n_trials: int


def enrolled_orders(cat: Catalog) -> list[tuple[str, tuple[str, ...]]]:
    """(subject, condition codes of its measured blocks in order) per session, in enrolment order
    (the catalog's schedule order)."""
    sessions: dict[str, tuple[str, list[str]]] = {}
    for t in cat.trials():
        _, order = sessions.setdefault(t.session_id, (t.subject, []))
        if not t.training and (not order or order[-1] != t.condition_code):
            order.append(t.condition_code)
    return [(subject, tuple(order)) for subject, order in sessions.values()]


def balance_of(cat: Catalog) -> Balance:
    """How balanced the enrolled subjects' condition orders are (positions, carry-over, whether
    the count is a multiple of the square's rows)."""
    key: dict[str, str] = json.loads(cat.meta()["blinding_key"])
    return balance([order for _, order in enrolled_orders(cat)], square_rows(len(key)))


def people_of(folder: Path, subjects: list[SubjectParams] | None) -> People:
    """Every enrolled subject of a study by pseudonym: (enrolment index, parameters).

    ``subjects`` are the planned subjects (`open_study`; None for a scripted operator). Registered
    participants follow in registration order, each played by its stand-in drawn from the frozen
    ``cohort.toml``; in a study without a cohort by the scripted operator's default subject
    (`SubjectParams()`, what the tasks use for ``None``) under the participant's pseudonym, so
    results and logs carry the pseudonym, not ``scripted``.
    """
    planned = list(subjects or [])
    people: People = {s.subject_id: (i, s) for i, s in enumerate(planned)}
    registered = pseudonyms(Path(folder))
    cohort = load_cohort(Path(folder) / "cohort.toml") if subjects is not None and registered else None
    for p in registered:
        who = stand_in(cohort, p) if cohort is not None else SubjectParams(subject_id=p)
        people.setdefault(p, (len(people), who))
    return people


def enrol_participant(
    folder: Path, name: str, age_years: float, height_m: float, handedness: str
) -> Enrolment:
    """Register a participant (`add_participant`) and schedule their session at the next row of
    the Latin square, under the study's run lock (so no run or other enrolment writes meanwhile).

    Raises:
        ValueError: Bad personal data (nothing registered).
        StudyError: Not a study folder, changed inputs, or a schedule that does not continue.
        StudyBusyError: A run or another enrolment holds the study.
    """
    folder = Path(folder)
    with StudyLock(folder):
        cat, proto, planned = open_study(folder)
        try:
            _schedule_registered(folder, cat, proto)  # checks the schedule continues, before registering
            taken = {s.subject_id for s in planned or []}
            if next_pseudonym(folder) in taken:
                raise StudyError(
                    f"{folder}: pseudonym {next_pseudonym(folder)} is already a planned subject's id "
                    "(the cohort's id_prefix); nobody was registered"
                )
            pseudonym = add_participant(folder, name, age_years, height_m, handedness)
            done = {e.pseudonym: e for e in _schedule_registered(folder, cat, proto)}
        finally:
            cat.close()
    return done[pseudonym]


def schedule_registered(folder: Path) -> list[Enrolment]:
    """Schedule every registered participant who has no session yet (e.g. registered by an older
    version, or an enrolment interrupted between the registry and the catalog); idempotent."""
    folder = Path(folder)
    with StudyLock(folder):
        cat, proto, _ = open_study(folder)
        try:
            return _schedule_registered(folder, cat, proto)
        finally:
            cat.close()


def _schedule_registered(folder: Path, cat: Catalog, proto: Protocol) -> list[Enrolment]:
    enrolled = [subject for subject, _ in enrolled_orders(cat)]
    new = [p for p in pseudonyms(folder) if p not in enrolled]
    everyone = [*enrolled, *new]
    full = build_schedule(
        [c.name for c in proto.conditions],
        everyone,
        proto.meta.repetitions,
        proto.subjects.training_repetitions,
        proto.meta.seed,
        proto.subjects.break_s,
    )
    _check_continues(folder, cat, full, enrolled)
    if new:
        for p in new:
            # already in the catalog when registered before enrolment scheduled sessions
            with contextlib.suppress(sqlite3.IntegrityError):
                cat.add_subject(p, "participant", {})  # no personal data in the catalog
        tail = full.only(new)
        cat.add_schedule(list(tail.sessions), [t.__dict__ for t in tail.trials])
    _write_schedule_csv(folder / SCHEDULE_CSV, full)
    k = square_rows(len(full.key))
    counts = pd.Series([t.subject for t in full.trials]).value_counts()
    return [
        Enrolment(p, f"{p}-s1", i, i % k + 1, k, int(counts[p])) for i, p in enumerate(everyone) if p in new
    ]


def _check_continues(folder: Path, cat: Catalog, full: Schedule, enrolled: list[str]) -> None:
    """The rebuilt schedule must reproduce the catalog's (key and every planned trial)."""
    stored: dict[str, str] = json.loads(cat.meta()["blinding_key"])
    rebuilt = [
        (t.trial_id, t.ordinal, t.session_id, t.condition_code, t.block, t.repetition, t.training)
        for t in full.only(enrolled).trials
    ]
    catalog = [
        (t.trial_id, t.ordinal, t.session_id, t.condition_code, t.block, t.repetition, t.training)
        for t in cat.trials()
    ]
    if stored != full.key or rebuilt != catalog:
        raise StudyError(
            f"{folder}: the schedule rebuilt from the study seed differs from the catalog's, so it "
            "cannot be continued; nobody was scheduled (plan a new study for more subjects)"
        )


def _write_schedule_csv(path: Path, full: Schedule) -> None:
    """The whole run sheet, replaced atomically."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pd.DataFrame([t.__dict__ for t in full.trials]).to_csv(tmp, index=False)
    os.replace(tmp, path)
