"""The schedule of a study: sessions and trials in run order, counterbalanced and blinded.

One session per subject. In each session a training block comes first (every condition, in the
subject's order, ``training_repetitions`` times each), then one block per condition in the
subject's counterbalanced order (balanced Latin square rows, `study.studies.latin`), each with
``repetitions`` trials. Conditions appear under blinded codes (``C1``, ``C2``, ...) assigned in an
order drawn from the study seed, so neither the code nor the file order reveals the condition.

Enrolment goes on after planning: the schedule of a study is a function of its seed and of the
enrolled subjects in enrolment order, and subjects only ever join at the end, so the schedule of
``[*planned, *later]`` starts with the planned one unchanged (same codes, orders, ids, ordinals)
and `Schedule.only` gives the sessions and trials the later subjects add. The n-th enrolled
subject takes row ``n mod k`` of the randomised square, planned or not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from study.studies.latin import counterbalanced_orders


@dataclass(frozen=True)
class ScheduledTrial:
    """One trial of the schedule (blinded)."""

    trial_id: str
    ordinal: int
    session_id: str
    subject: str
    condition_code: str
    block: int
    repetition: int
    training: bool
    break_before_s: float = 0.0


@dataclass(frozen=True)
class Schedule:
    """Sessions (id, subject, ordinal, condition-code order), trials and the blinding key."""

    sessions: tuple[tuple[str, str, int, tuple[str, ...]], ...]
    trials: tuple[ScheduledTrial, ...]
    key: dict[str, str]  # code -> condition name

    def only(self, subjects: Sequence[str]) -> Schedule:
        """The sessions and trials of ``subjects`` (ordinals as in the whole schedule)."""
        keep = set(subjects)
        return Schedule(
            tuple(s for s in self.sessions if s[1] in keep),
            tuple(t for t in self.trials if t.subject in keep),
            self.key,
        )


def blinding_key(conditions: Sequence[str], rng: np.random.Generator) -> dict[str, str]:
    """Codes C1..Cn mapped to the conditions in a random order."""
    order = rng.permutation(len(conditions))
    return {f"C{i + 1}": conditions[j] for i, j in enumerate(order)}


def build_schedule(
    conditions: Sequence[str],
    subjects: Sequence[str],
    repetitions: int,
    training_repetitions: int,
    seed: int,
    break_s: float = 0.0,
) -> Schedule:
    """The study's sessions and trials (deterministic for a seed); ``break_s`` of rest before
    each block but a session's first (recorded on the block's first trial)."""
    if not conditions or not subjects:
        raise ValueError("a schedule needs at least one condition and one subject")
    if len(set(subjects)) != len(subjects):
        raise ValueError(f"a subject is enrolled once; duplicates in {list(subjects)}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5C4ED]))
    key = blinding_key(list(conditions), rng)
    code_of = {name: code for code, name in key.items()}
    orders = counterbalanced_orders([code_of[c] for c in conditions], len(subjects), rng)
    sessions = []
    trials: list[ScheduledTrial] = []
    for s_index, (subject, order) in enumerate(zip(subjects, orders, strict=True)):
        session = f"{subject}-s1"
        sessions.append((session, subject, s_index + 1, tuple(order)))
        block = 0
        for rep in range(training_repetitions):
            for code in order:
                trials.append(_trial(trials, session, subject, code, block, rep, True))
        if training_repetitions:
            block += 1
        for code in order:
            for rep in range(repetitions):
                trials.append(_trial(trials, session, subject, code, block, rep, False))
            block += 1
    trials = [
        ScheduledTrial(**{**t.__dict__, "break_before_s": break_s})
        if i > 0
        and t.block > 0
        and trials[i - 1].block != t.block
        and trials[i - 1].session_id == t.session_id
        else t
        for i, t in enumerate(trials)
    ]
    return Schedule(tuple(sessions), tuple(trials), key)


def _trial(
    done: list[ScheduledTrial], session: str, subject: str, code: str, block: int, rep: int, training: bool
) -> ScheduledTrial:
    kind = "t" if training else "r"
    return ScheduledTrial(
        f"{subject}-{code}-{kind}{rep:02d}", len(done), session, subject, code, block, rep, training
    )
