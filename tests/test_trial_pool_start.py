"""`study run --jobs N` starts its trial pool's fork server early only for a run of several trials
(`study.cli._start_trial_pool`): the early count must agree with the runner's trials."""

from __future__ import annotations

from pathlib import Path

import pytest

from study.cli import _trials_at_most
from study.protocols import load_protocol
from study.runner import resolve_cohort, sample_subjects, trials

ROOT = Path(__file__).resolve().parent.parent
PROTOCOLS = sorted((ROOT / "protocols").glob("*.toml"))


ONE_EACH = ["subjects.n=1", "subjects.training_repetitions=0", "protocol.repetitions=1"]


@pytest.mark.parametrize("path", PROTOCOLS, ids=[p.stem for p in PROTOCOLS])
@pytest.mark.parametrize("overrides", [[], ONE_EACH, ["protocol.repetitions=2"]], ids=["as-is", "one", "two"])
def test_the_early_count_is_the_runners_number_of_trials(path: Path, overrides: list[str]) -> None:
    proto = load_protocol(path, overrides)
    runner = len(list(trials(proto, sample_subjects(proto, resolve_cohort(proto)))))
    assert _trials_at_most(path, overrides) == runner


def test_a_protocol_that_does_not_load_counts_no_trial(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[protocol]\nname = 'x'\ntask = 'no-such-task'\n")
    assert _trials_at_most(bad, []) == 0
    assert _trials_at_most(tmp_path / "missing.toml", []) == 0
