"""Progress of a study: integer trial counts per session, condition code and status, and totals.

``done`` counts the finished trials (any status of `study.studies.catalog.FINISHED`: completed,
unstable, limit, failed, ...); ``running`` the trials claimed by a run; the rest are pending.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from study.studies.catalog import FINISHED, STATUSES


@dataclass(frozen=True)
class ProgressCount:
    """Trials of one session and condition code in one status."""

    session: str
    condition: str
    status: str
    trials: int


@dataclass(frozen=True)
class Progress:
    """A study's trial counts (from `Catalog.progress`) and their totals."""

    counts: tuple[ProgressCount, ...]

    @property
    def by_status(self) -> dict[str, int]:
        """Trials per status, in the catalog's status order (only statuses that occur)."""
        totals: dict[str, int] = {}
        for c in self.counts:
            totals[c.status] = totals.get(c.status, 0) + c.trials
        known = [s for s in STATUSES if s in totals]
        return {s: totals[s] for s in [*known, *sorted(set(totals) - set(known))]}

    @property
    def total(self) -> int:
        return sum(c.trials for c in self.counts)

    @property
    def done(self) -> int:
        return sum(n for s, n in self.by_status.items() if s in FINISHED)

    @property
    def running(self) -> int:
        return self.by_status.get("running", 0)

    @property
    def pending(self) -> int:
        return self.by_status.get("pending", 0)

    def line(self) -> str:
        """E.g. ``12 of 45 done (10 completed, 2 limit), 2 running, 31 pending``."""
        finished = [f"{n} {s}" for s, n in self.by_status.items() if s in FINISHED]
        detail = f" ({', '.join(finished)})" if finished else ""
        return f"{self.done} of {self.total} done{detail}, {self.running} running, {self.pending} pending"

    def totals(self) -> dict[str, object]:
        """The totals for machine-readable output (integers)."""
        return {
            "trials": self.total,
            "done": self.done,
            "running": self.running,
            "pending": self.pending,
            "by_status": self.by_status,
        }


def progress(rows: Iterable[tuple[str, str, str, int]]) -> Progress:
    """`Progress` of (session, condition code, status, count) rows (`Catalog.progress`)."""
    counts = []
    for session, condition, status, n in rows:
        if int(n) != n or n < 0:
            raise ValueError(f"a trial count is a non-negative integer, got {n!r}")
        counts.append(ProgressCount(str(session), str(condition), str(status), int(n)))
    return Progress(tuple(counts))
