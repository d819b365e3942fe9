"""Balanced Latin squares for counterbalancing condition order across subjects.

Williams (1949) design: for n conditions the first row is 0, 1, n-1, 2, n-2, 3, ... and row i adds
i (mod n). For even n every condition appears once in every position and immediately precedes
every other condition exactly once (first-order carry-over balance); for odd n the square and its
mirror image (2n rows) together have that property.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


def williams_rows(n: int) -> list[list[int]]:
    """The rows of a balanced Latin square of order n (2n rows for odd n), as condition indices."""
    if n < 1:
        raise ValueError(f"a Latin square needs at least one condition, got {n}")
    first = [0]
    lo, hi = 1, n - 1
    take_lo = True
    while len(first) < n:
        if take_lo:
            first.append(lo)
            lo += 1
        else:
            first.append(hi)
            hi -= 1
        take_lo = not take_lo
    rows = [[(c + i) % n for c in first] for i in range(n)]
    if n % 2 == 1 and n > 1:
        rows += [row[::-1] for row in rows]
    return rows


@dataclass(frozen=True)
class Counterbalancing:
    """A randomised balanced Latin square: which label each square index stands for, and the
    square's rows in the order the enrolled subjects take them.

    The n-th enrolled subject (0-based, planned or registered later) gets row ``n mod k`` of
    ``rows`` (``k`` rows), so enrolment can go on after planning and the square simply continues.
    """

    labels: tuple[str, ...]
    rows: tuple[tuple[int, ...], ...]

    @property
    def n_rows(self) -> int:
        """Subjects of one full pass of the square (n for even n conditions, 2n for odd n)."""
        return len(self.rows)

    def order(self, subject_index: int) -> list[str]:
        """Condition order of the ``subject_index``-th enrolled subject (0-based)."""
        if subject_index < 0:
            raise ValueError(f"a subject index is >= 0, got {subject_index}")
        return [self.labels[c] for c in self.rows[subject_index % self.n_rows]]


def square_rows(n: int) -> int:
    """Rows of the balanced Latin square of ``n`` conditions: n for even n, 2n for odd n > 1."""
    return len(williams_rows(n))


def counterbalancing(conditions: Sequence[str], rng: np.random.Generator) -> Counterbalancing:
    """The Williams square of ``conditions``, labels shuffled onto its indices and rows shuffled
    with ``rng`` (two permutations drawn, labels first)."""
    n = len(conditions)
    labels = tuple(conditions[i] for i in rng.permutation(n))
    rows = williams_rows(n)
    order = rng.permutation(len(rows))
    return Counterbalancing(labels, tuple(tuple(rows[i]) for i in order))


def counterbalanced_orders(
    conditions: Sequence[str], n_subjects: int, rng: np.random.Generator
) -> list[list[str]]:
    """Condition order for each subject: balanced Latin square rows, randomised with ``rng``.

    The labels are shuffled onto the square's indices, the rows are shuffled, and subjects take
    the rows in turn (cycling when there are more subjects than rows), so with a multiple of the
    row count every condition sits equally often in every position.
    """
    scheme = counterbalancing(conditions, rng)
    return [scheme.order(s) for s in range(n_subjects)]


def carryover_counts(orders: Sequence[Sequence[str]]) -> dict[tuple[str, str], int]:
    """How often each condition immediately follows each other one, over all orders."""
    counts: dict[tuple[str, str], int] = {}
    for order in orders:
        for a, b in zip(order[:-1], order[1:], strict=True):
            counts[(a, b)] = counts.get((a, b), 0) + 1
    return counts


def position_counts(orders: Sequence[Sequence[str]]) -> dict[str, list[int]]:
    """How often each condition sits in each position (index 0 = first block), over all orders."""
    if not orders:
        return {}
    width = len(orders[0])
    if any(len(o) != width for o in orders):
        raise ValueError("orders of different lengths cannot be compared position by position")
    labels = sorted({c for o in orders for c in o})
    counts = {c: [0] * width for c in labels}
    for order in orders:
        for pos, c in enumerate(order):
            counts[c][pos] += 1
    return counts


@dataclass(frozen=True)
class Balance:
    """How balanced a set of enrolled condition orders is (a Williams design's two properties).

    ``positions``: condition -> count in each position; ``carryover``: (a, b) -> how often b
    immediately follows a. ``complete``: the enrolled count is a multiple of the square's rows
    (only then are both properties guaranteed); ``missing``: enrolments that complete the pass.
    """

    n_subjects: int
    n_rows: int
    positions: dict[str, list[int]]
    carryover: dict[tuple[str, str], int]

    @property
    def complete(self) -> bool:
        return self.n_subjects > 0 and self.n_subjects % self.n_rows == 0

    @property
    def missing(self) -> int:
        return (-self.n_subjects) % self.n_rows

    @property
    def positions_balanced(self) -> bool:
        """Every condition equally often in every position."""
        values = {v for counts in self.positions.values() for v in counts}
        return len(values) <= 1

    @property
    def carryover_balanced(self) -> bool:
        """Every condition immediately follows every other one equally often."""
        labels = sorted(self.positions)
        values = {self.carryover.get((a, b), 0) for a in labels for b in labels if a != b}
        return len(values) <= 1


def balance(orders: Sequence[Sequence[str]], n_rows: int) -> Balance:
    """The balance of ``orders`` (one per enrolled subject) against a square of ``n_rows`` rows."""
    if n_rows < 1:
        raise ValueError(f"a square has at least one row, got {n_rows}")
    return Balance(len(orders), n_rows, position_counts(orders), carryover_counts(orders))
