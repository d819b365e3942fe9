"""Study schedules: training first, counterbalanced blocks, blinded codes, deterministic."""

from __future__ import annotations

from study.studies.schedule import build_schedule


def test_schedule_blocks_and_counterbalancing() -> None:
    conds = ["var", "hconst", "lconst"]
    subjects = [f"S{i:02d}" for i in range(1, 7)]
    sched = build_schedule(conds, subjects, repetitions=2, training_repetitions=1, seed=3)
    assert sorted(sched.key.values()) == sorted(conds) and set(sched.key) == {"C1", "C2", "C3"}
    assert len(sched.trials) == 6 * (3 * 1 + 3 * 2)
    assert [t.ordinal for t in sched.trials] == list(range(len(sched.trials)))
    for session, subject, _, order in sched.sessions:
        mine = [t for t in sched.trials if t.session_id == session]
        assert all(t.subject == subject for t in mine)
        assert [t.training for t in mine] == [True] * 3 + [False] * 6  # training block first
        measured = [t.condition_code for t in mine if not t.training]
        assert measured == [c for c in order for _ in range(2)]
    # six subjects = two full passes of the 3-condition Williams design: balanced positions
    for pos in range(3):
        assert sorted(order[pos] for *_, order in sched.sessions) == sorted(["C1", "C2", "C3"] * 2)
    # nothing a subject or operator sees names a condition
    assert all(c not in t.trial_id for t in sched.trials for c in conds)


def test_same_seed_same_schedule() -> None:
    a = build_schedule(["a", "b"], ["S01", "S02"], 1, 0, seed=5)
    b = build_schedule(["a", "b"], ["S01", "S02"], 1, 0, seed=5)
    assert a == b
    keys = {tuple(build_schedule(["a", "b", "c"], ["S01"], 1, 0, seed=s).key.items()) for s in range(20)}
    assert len(keys) > 1  # the code assignment really depends on the seed


def test_breaks_precede_every_block_but_a_sessions_first() -> None:
    sched = build_schedule(
        ["a", "b"], ["S01", "S02"], repetitions=2, training_repetitions=1, seed=0, break_s=120.0
    )
    for session, *_ in sched.sessions:
        mine = [t for t in sched.trials if t.session_id == session]
        firsts = [t for i, t in enumerate(mine) if i == 0 or mine[i - 1].block != t.block]
        assert firsts[0].break_before_s == 0.0 and all(t.break_before_s == 120.0 for t in firsts[1:])
        assert sum(t.break_before_s > 0 for t in mine) == len(firsts) - 1


def test_a_schedule_grows_at_its_end_only() -> None:
    import pytest

    conds = ["var", "hconst", "lconst"]
    planned = build_schedule(conds, ["S01", "S02"], 2, 1, seed=8, break_s=60.0)
    grown = build_schedule(conds, ["S01", "S02", "P01", "P02"], 2, 1, seed=8, break_s=60.0)
    assert grown.key == planned.key
    assert grown.trials[: len(planned.trials)] == planned.trials  # the planned part is unchanged
    assert grown.sessions[:2] == planned.sessions
    tail = grown.only(["P01", "P02"])
    assert [t.ordinal for t in tail.trials] == list(range(len(planned.trials), len(grown.trials)))
    assert [s[1] for s in tail.sessions] == ["P01", "P02"] and [s[2] for s in tail.sessions] == [3, 4]
    assert len(tail.trials) == 2 * 9 and {t.subject for t in tail.trials} == {"P01", "P02"}
    with pytest.raises(ValueError, match="enrolled once"):
        build_schedule(conds, ["S01", "S01"], 1, 0, seed=8)
