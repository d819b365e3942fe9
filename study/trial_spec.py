"""What one trial is: protocol, condition, subject, repetition; its id and its seed.

`TrialSpec` sits below the tasks and the runner: the runner makes one per trial
(`study.runner.trials`), ships it to a worker, and the task of the trial reads its protocol
table through it (`TrialSpec.table`); the task modules import it from here, never the runner.
A trial is fully determined by its spec: its generator is seeded from (protocol seed, subject
index, condition index, repetition, training), or for a trial of a planned study from the study
seed and the trial's blinded id, so it gives the same numbers alone, in a batch or in another
process.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from study.protocols import Condition, Protocol
from study.robots.hardware import HardwareEffects
from study.subjects.params import SubjectParams


@dataclass(frozen=True)
class TrialSpec:
    """Everything one trial needs; picklable, so it can be shipped to a worker process."""

    protocol: Protocol
    condition: Condition
    condition_index: int
    subject: SubjectParams | None
    subject_index: int
    repetition: int
    training: bool
    scheduled_id: str | None = None
    condition_code: str | None = None
    hardware_edit: Callable[[HardwareEffects], HardwareEffects] | None = None
    """Changes the robot's default hardware effects (e.g. one switched off to find which sets the
    stability boundary, `study.stability.region`); a picklable module-level function or partial."""

    @property
    def subject_id(self) -> str:
        return self.subject.subject_id if self.subject is not None else "scripted"

    @property
    def trial_id(self) -> str:
        """``<subject>-<condition>-r<rep>`` (``-t<rep>`` for training), or the study schedule's
        blinded id (``<subject>-<code>-r<rep>``) for a trial of a planned study."""
        if self.scheduled_id is not None:
            return self.scheduled_id
        kind = "t" if self.training else "r"
        return f"{self.subject_id}-{self.condition.name}-{kind}{self.repetition:02d}"

    def table(self, name: str) -> Any:
        """Protocol table ``name`` (TOML name) as this trial's condition sees it."""
        return self.protocol.spec(self.condition, name)

    @property
    def seed_sequence(self) -> np.random.SeedSequence:
        m = self.protocol.meta
        if self.scheduled_id is not None:  # a planned study: the study seed and the trial's id
            return np.random.SeedSequence([m.seed, zlib.crc32(self.scheduled_id.encode())])
        return np.random.SeedSequence(
            [m.seed, self.subject_index, self.condition_index, self.repetition, int(self.training)]
        )
