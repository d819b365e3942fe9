"""Balanced Latin squares: each condition once per position, carry-over balanced (Williams)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from study.studies.latin import carryover_counts, counterbalanced_orders, williams_rows


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 7, 8])
def test_williams_square_is_latin_and_carryover_balanced(n: int) -> None:
    rows = williams_rows(n)
    assert len(rows) == (n if n % 2 == 0 else 2 * n)
    for row in rows:
        assert sorted(row) == list(range(n))
    for pos in range(n):
        column = [row[pos] for row in rows]
        assert all(column.count(c) == len(rows) // n for c in range(n))
    pairs = carryover_counts([[str(c) for c in row] for row in rows])
    expected = 1 if n % 2 == 0 else 2
    for a, b in itertools.permutations(range(n), 2):
        assert pairs.get((str(a), str(b)), 0) == expected


def test_orders_are_randomised_by_the_seed_and_balanced_over_a_full_cycle() -> None:
    conds = ["var", "hconst", "lconst"]
    a = counterbalanced_orders(conds, 6, np.random.default_rng(1))
    b = counterbalanced_orders(conds, 6, np.random.default_rng(1))
    c = counterbalanced_orders(conds, 6, np.random.default_rng(2))
    assert a == b and a != c
    for pos in range(3):
        assert sorted(order[pos] for order in a) == sorted(conds * 2)


def test_one_condition() -> None:
    assert williams_rows(1) == [[0]]
    with pytest.raises(ValueError):
        williams_rows(0)


def test_the_square_continues_row_by_row_as_the_original_draw() -> None:
    from study.studies.latin import counterbalancing, square_rows

    conds = ["a", "b", "c", "d"]
    # the draws as they were before enrolment existed: labels, then rows, then subject s -> s mod k
    rng = np.random.default_rng(9)
    labels = [conds[i] for i in rng.permutation(4)]
    rows = williams_rows(4)
    order = rng.permutation(len(rows))
    reference = [[labels[c] for c in rows[order[s % len(rows)]]] for s in range(11)]
    scheme = counterbalancing(conds, np.random.default_rng(9))
    assert [scheme.order(s) for s in range(11)] == reference
    assert counterbalanced_orders(conds, 11, np.random.default_rng(9)) == reference
    assert scheme.n_rows == square_rows(4) == 4 and square_rows(3) == 6 and square_rows(1) == 1
    assert scheme.order(4) == scheme.order(0) and scheme.order(3) != scheme.order(0)
    with pytest.raises(ValueError):
        scheme.order(-1)


@pytest.mark.parametrize(("n_subjects", "complete", "missing"), [(3, False, 1), (4, True, 0), (5, False, 3)])
def test_balance_at_and_around_a_full_pass(n_subjects: int, complete: bool, missing: int) -> None:
    from study.studies.latin import balance

    conds = ["a", "b", "c", "d"]
    orders = counterbalanced_orders(conds, n_subjects, np.random.default_rng(0))
    b = balance(orders, 4)
    assert (b.complete, b.missing, b.n_subjects) == (complete, missing, n_subjects)
    # counted here: how often each condition sits in each position
    for c in conds:
        assert b.positions[c] == [sum(o[p] == c for o in orders) for p in range(4)]
    assert b.positions_balanced == complete and b.carryover_balanced == complete
    assert sum(b.carryover.values()) == 3 * n_subjects


def test_balance_of_hand_made_orders() -> None:
    from study.studies.latin import balance, position_counts

    assert balance([["x", "y"], ["y", "x"]], 2).positions_balanced
    one = balance([["x", "y"]], 2)
    assert not one.complete and one.missing == 1 and not one.positions_balanced and not one.carryover_balanced
    assert position_counts([]) == {} and not balance([], 2).complete
    with pytest.raises(ValueError):
        position_counts([["x", "y"], ["x"]])
    with pytest.raises(ValueError):
        balance([["x"]], 0)
