"""Participants and pseudonyms: personal data live only in ``STUDY/participants.json``.

Real participants are registered under a pseudonym (``P01``, ``P02``, ...); synthetic subjects
keep their cohort pseudonyms (``S01``, ...). Only pseudonyms reach the catalog, logs, results and
reports; `export_key` is the one way to link a pseudonym to a person. The registry is written
atomically with owner-only permissions.

In a simulation pilot a registered participant is played by a synthetic stand-in (`stand_in`):
one subject drawn from the study's frozen cohort with a generator seeded by the cohort seed and
the pseudonym, so the same participant gets the same stand-in on every run and resume, and
nothing of the person (name, age, height, handedness) enters the draw.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from study.subjects.cohort import CohortSpec, sample_cohort
from study.subjects.params import SubjectParams

REGISTRY = "participants.json"

Handedness = Literal["right", "left", "ambidextrous"]


@dataclass(frozen=True)
class Participant:
    """A real participant's personal data (never written outside the registry)."""

    pseudonym: str
    name: str
    age_years: float
    height_m: float
    handedness: Handedness


def _load(folder: Path) -> list[dict[str, object]]:
    path = Path(folder) / REGISTRY
    if not path.exists():
        return []
    return list(json.loads(path.read_text(encoding="utf-8"))["participants"])


def _save(folder: Path, entries: list[dict[str, object]]) -> None:
    path = Path(folder) / REGISTRY
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump({"participants": entries}, f, indent=2)
    os.replace(tmp, path)


def add_participant(folder: Path, name: str, age_years: float, height_m: float, handedness: str) -> str:
    """Register a participant; returns the new pseudonym."""
    if not name.strip():
        raise ValueError("a participant needs a name")
    if not 0 < age_years < 130:
        raise ValueError(f"age must be in (0, 130) years, got {age_years}")
    if not 0.5 < height_m < 2.6:
        raise ValueError(f"height must be in (0.5, 2.6) m, got {height_m}")
    if handedness not in ("right", "left", "ambidextrous"):
        raise ValueError(f"handedness {handedness!r} is not one of: right, left, ambidextrous")
    entries = _load(folder)
    pseudonym = next_pseudonym(folder)
    hand: Handedness = handedness  # type: ignore[assignment]  # checked just above
    entries.append(asdict(Participant(pseudonym, name.strip(), float(age_years), float(height_m), hand)))
    _save(folder, entries)
    return pseudonym


def next_pseudonym(folder: Path) -> str:
    """The pseudonym the next registered participant gets (``P01``, ``P02``, ...)."""
    return f"P{len(_load(folder)) + 1:02d}"


def export_key(folder: Path) -> list[Participant]:
    """The pseudonym-to-person key (the only function that reveals identities)."""
    return [Participant(**e) for e in _load(folder)]  # type: ignore[arg-type]


def pseudonyms(folder: Path) -> list[str]:
    """Registered pseudonyms, without personal data."""
    return [str(e["pseudonym"]) for e in _load(folder)]


def stand_in(cohort: CohortSpec, pseudonym: str) -> SubjectParams:
    """The synthetic subject that plays participant ``pseudonym`` in a simulation: one draw from
    ``cohort`` with a generator seeded by (cohort seed, CRC-32 of the pseudonym), named by the
    pseudonym. Personal data play no part, so the simulated trials reveal nothing of the person."""
    if not pseudonym:
        raise ValueError("a stand-in needs a pseudonym")
    rng = np.random.default_rng(np.random.SeedSequence([cohort.seed, zlib.crc32(pseudonym.encode())]))
    return dataclasses.replace(sample_cohort(cohort, 1, rng)[0], subject_id=pseudonym)
