"""What a trial log records about its trial: the MCAP metadata records ``trial`` and ``trial_end``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields

import study
from study.logs.exceptions import LogFormatError

#: Robots a log can name (``study.robots.<name>.description()`` rebuilds them for replay).
ROBOTS = ("lwr4", "smartsix", "point")

TRIAL_RECORD = "trial"
END_RECORD = "trial_end"


@dataclass(frozen=True)
class TrialLogMetadata:
    """The ``trial`` metadata record, written first so that even a killed trial's log has it.

    Attributes:
        trial_id: Trial identifier (the file name without ``.mcap``).
        protocol: Protocol name.
        condition: Condition code.
        subject: Subject pseudonym (or the scripted operator's name).
        seed: Protocol seed.
        robot: Robot name, one of `ROBOTS`.
        control_dt_s: Control period [s].
        decimation: One step in ``decimation`` is logged.
        slow_decimation: The ``slow_topics`` are on one logged step in ``slow_decimation``
            (from the first), the other per-step topics on every logged step.
        slow_topics: Names of the slow topics, separated by spaces.
        on_change_topics: Topics written on the first logged step and then only on a step where
            their value changed (``/task/reference``); empty in logs before issue 13's.
        software_version: Version of the ``study`` package that wrote the log.
        extra: Further string entries (repetition, training, ...), kept as they are.
    """

    trial_id: str
    protocol: str
    condition: str
    subject: str
    seed: int
    robot: str
    control_dt_s: float = 0.001
    decimation: int = 1
    slow_decimation: int = 1
    slow_topics: str = ""
    on_change_topics: str = ""
    software_version: str = study.__version__
    extra: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.robot not in ROBOTS:
            raise LogFormatError(f"robot must be one of {ROBOTS}, got {self.robot!r}")
        if self.decimation < 1:
            raise LogFormatError(f"decimation must be >= 1, got {self.decimation}")
        if self.slow_decimation < 1:
            raise LogFormatError(f"slow_decimation must be >= 1, got {self.slow_decimation}")
        if not self.control_dt_s > 0:
            raise LogFormatError(f"control_dt_s must be > 0, got {self.control_dt_s}")

    def record(self) -> dict[str, str]:
        """The metadata record's string map."""
        out = {f.name: str(getattr(self, f.name)) for f in fields(self) if f.name != "extra"}
        out.update({str(k): str(v) for k, v in self.extra.items()})
        return out

    @classmethod
    def from_record(cls, data: Mapping[str, str]) -> TrialLogMetadata:
        """Parse a ``trial`` record (unknown keys go to ``extra``).

        Raises:
            LogFormatError: A required key is missing or a value does not parse.
        """
        names = {f.name for f in fields(cls)} - {"extra"}
        required = ("trial_id", "protocol", "condition", "subject", "seed", "robot")
        missing = [k for k in required if k not in data]
        if missing:
            raise LogFormatError(f"trial metadata lacks {missing}; it has {sorted(data)}")
        try:
            return cls(
                trial_id=data["trial_id"],
                protocol=data["protocol"],
                condition=data["condition"],
                subject=data["subject"],
                seed=int(data["seed"]),
                robot=data["robot"],
                control_dt_s=float(data.get("control_dt_s", 0.001)),
                decimation=int(data.get("decimation", 1)),
                slow_decimation=int(data.get("slow_decimation", 1)),
                slow_topics=data.get("slow_topics", ""),
                on_change_topics=data.get("on_change_topics", ""),
                software_version=data.get("software_version", ""),
                extra={k: v for k, v in data.items() if k not in names},
            )
        except ValueError as exc:
            raise LogFormatError(f"bad trial metadata: {exc}") from exc
