"""Analysis plans (``analysis/*.toml``): which conditions are compared, on what, with which test.

Which trials enter the statistics. By default only the measured trials that ran to their end
(status ``completed``): a trial stopped by a safety limit, unstable, timed out or failed has
truncated or missing metrics and is left out (and listed by the report). A plan may say
otherwise, explicitly, for all its metrics (``trials = "all"``) or per metric
(``[analysis.trials_by_metric]``, e.g. ``completion = "all"``). The derived metric
``completion`` (1 for a completed trial, 0 for any other status; its per-subject mean is the
completion rate) counts a stopped trial as a failure, so it is only valid over all trials.

What is compared. ``metrics`` are tabulated per condition and per subject; ``comparisons`` (pairs
of conditions, optional: a plan of a one-subject protocol describes without testing) are tested
on each metric, the Table I layout of 000. ``sections`` name the task's figures and seed tables
(`study.analysis.sections.SECTIONS`; default: the task kind's, `task_report`). The format is
documented, key by key, in ``docs/analysis-plans.md``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from study.analysis.sections import SECTIONS

Test = Literal["student", "welch", "paired"]
Unit = Literal["subject", "trial"]
Correction = Literal["none", "bonferroni", "holm"]
Trials = Literal["completed", "all"]

TRIALS: tuple[Trials, ...] = ("completed", "all")
#: Derived metric: 1 for a completed trial, 0 otherwise (not a results.csv column).
COMPLETION = "completion"

_KEYS = (
    "name", "description", "test", "unit", "alpha", "correction", "metrics", "comparisons", "trials",
    "trials_by_metric", "sections",
)  # fmt: skip


class PlanError(ValueError):
    """A malformed analysis plan (the message names the file, key and allowed values)."""


@dataclass(frozen=True)
class AnalysisPlan:
    """A validated analysis plan."""

    name: str
    test: Test
    unit: Unit
    alpha: float
    correction: Correction
    metrics: tuple[str, ...]
    comparisons: tuple[tuple[str, str], ...]
    description: str = ""
    path: Path | None = None
    trials: Trials = "completed"
    trials_by_metric: tuple[tuple[str, Trials], ...] = ()
    sections: tuple[str, ...] | None = None
    """Named report sections (`study.analysis.sections.SECTIONS`); None: the task kind's defaults."""

    def trials_for(self, metric: str) -> Trials:
        """Which measured trials ``metric`` is computed over: ``completed`` or ``all``."""
        return dict(self.trials_by_metric).get(metric, self.trials)


def load_plan(path: Path | str) -> AnalysisPlan:
    """Read and validate an analysis plan."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PlanError(f"analysis plan not found: {path}") from None
    except tomllib.TOMLDecodeError as e:
        raise PlanError(f"{path}: invalid TOML: {e}") from None
    return parse_plan(doc, path)


def parse_plan(doc: dict[str, Any], path: Path | None = None) -> AnalysisPlan:
    where = str(path) if path else "<plan>"
    if set(doc) != {"analysis"}:
        raise PlanError(
            f"{where}: a plan has exactly one table, [analysis] (found: {', '.join(doc) or 'none'})"
        )
    a = doc["analysis"]
    for key in a:
        if key not in _KEYS:
            raise PlanError(f"{where}: unknown key analysis.{key}; valid keys: {', '.join(_KEYS)}")

    def choice(key: str, allowed: tuple[str, ...], default: str) -> str:
        value = a.get(key, default)
        if value not in allowed:
            raise PlanError(f"{where}: analysis.{key} = {value!r} is not one of: {', '.join(allowed)}")
        return str(value)

    alpha = a.get("alpha", 0.05)
    if not isinstance(alpha, float | int) or not 0 < alpha < 1:
        raise PlanError(f"{where}: analysis.alpha = {alpha!r} is not a number in (0, 1)")
    metrics = a.get("metrics")
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise PlanError(f"{where}: analysis.metrics must be a non-empty list of results.csv column names")
    comps = a.get("comparisons", [])
    if not isinstance(comps, list) or not all(
        isinstance(c, list) and len(c) == 2 and all(isinstance(x, str) for x in c) for c in comps
    ):
        raise PlanError(
            f'{where}: analysis.comparisons must be a list of condition pairs, e.g. [["var", "hconst"]] '
            "(or [] to describe without testing)"
        )
    sections = _sections(a.get("sections"), where)
    trials = choice("trials", TRIALS, "completed")
    by_metric = _trials_by_metric(a.get("trials_by_metric", {}), metrics, where)
    for metric in metrics:
        if metric == COMPLETION and dict(by_metric).get(metric, trials) != "all":
            raise PlanError(
                f"{where}: analysis.metrics has {COMPLETION!r}, which counts a stopped trial as a "
                f"failure, so it needs every measured trial: set analysis.trials_by_metric.{COMPLETION}"
                ' = "all" (or analysis.trials = "all")'
            )
    return AnalysisPlan(
        name=str(a.get("name", path.stem if path else "plan")),
        test=choice("test", ("student", "welch", "paired"), "student"),  # type: ignore[arg-type]
        unit=choice("unit", ("subject", "trial"), "subject"),  # type: ignore[arg-type]
        alpha=float(alpha),
        correction=choice("correction", ("none", "bonferroni", "holm"), "none"),  # type: ignore[arg-type]
        metrics=tuple(metrics),
        comparisons=tuple((c[0], c[1]) for c in comps),
        description=str(a.get("description", "")),
        path=path,
        trials=trials,  # type: ignore[arg-type]
        trials_by_metric=by_metric,
        sections=sections,
    )


def _sections(value: object, where: str) -> tuple[str, ...] | None:
    """Validate ``analysis.sections``: a list of `SECTIONS` names (None when the key is absent)."""
    if value is None:
        return None
    allowed = ", ".join(SECTIONS)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise PlanError(f"{where}: analysis.sections must be a list of section names; allowed: {allowed}")
    for name in value:
        if name not in SECTIONS:
            raise PlanError(f"{where}: analysis.sections has {name!r}, which is not one of: {allowed}")
    return tuple(value)


def _trials_by_metric(table: object, metrics: list[str], where: str) -> tuple[tuple[str, Trials], ...]:
    """Validate ``[analysis.trials_by_metric]``: metric names of the plan -> completed | all."""
    if not isinstance(table, dict):
        raise PlanError(
            f'{where}: analysis.trials_by_metric must be a table of metric = "completed" | "all", '
            f"got {table!r}"
        )
    out = []
    for metric, value in table.items():
        if metric not in metrics:
            raise PlanError(
                f"{where}: analysis.trials_by_metric.{metric}: {metric!r} is not a metric of the plan; "
                f"metrics: {', '.join(metrics)}"
            )
        if value not in TRIALS:
            raise PlanError(
                f"{where}: analysis.trials_by_metric.{metric} = {value!r} is not one of: {', '.join(TRIALS)}"
            )
        out.append((str(metric), value))
    return tuple(out)
