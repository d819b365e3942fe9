"""What a reproduction item is, and the readers its evaluations share (issue 14 §4)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from study.reproduce.verdict import Evaluation

Folders = dict[str, Path]


@dataclass(frozen=True)
class Quote:
    """A passage of the seed: its line in the seed text and the words."""

    line: int
    text: str


@dataclass(frozen=True)
class Item:
    """A table or figure of a seed: its name as the seed names it, the experiments it reads, the
    paper's values (quoted), the tolerance in words and the function that judges our results."""

    name: str
    what: str
    experiments: tuple[str, ...]
    quotes: tuple[Quote, ...]
    tolerance: str
    evaluate: Callable[[Folders], Evaluation]
    figures: tuple[str, ...] = field(default=())  # experiment-relative PNG paths shown beside it


def measured(folder: Path) -> pd.DataFrame:
    """The measured (non-training) trials of a run's results.csv."""
    table = pd.read_csv(folder / "results.csv", keep_default_na=True)
    return table[~table["training"].astype(bool)] if "training" in table else table


def completed(folder: Path) -> pd.DataFrame:
    """The measured trials that ran to their end."""
    t = measured(folder)
    return t[t["status"] == "completed"]


def condition_mean(folder: Path, metric: str) -> dict[str, float]:
    """Per condition, the mean over subjects of the per-subject mean of ``metric`` (completed
    trials), as 000 plots the big markers of Figs. 12, 13, 15."""
    t = completed(folder)
    if t.empty:
        return {}
    per_subject = t.groupby(["condition", "subject"], sort=False)[metric].mean()
    return {str(c): float(v) for c, v in per_subject.groupby(level=0, sort=False).mean().items()}


def completion_rate(folder: Path) -> dict[str, float]:
    """Per condition, the share of measured trials that ran to their end."""
    t = measured(folder)
    return {str(c): float((g["status"] == "completed").mean()) for c, g in t.groupby("condition", sort=False)}


def log_column_stats(folder: Path, condition: str, column: str) -> tuple[float, float, float, int]:
    """min, mean, max of ``column`` over the logs of the completed trials of ``condition``, and
    the number of logs read (the per-step series of `study.logs`)."""
    from study.logs import read_trial_log, to_recorder_frame

    rows = completed(folder)
    rows = rows[rows["condition"] == condition]
    values: list[np.ndarray] = []
    for trial_id in rows["trial_id"]:
        log = folder / "trials" / f"{trial_id}.mcap"
        if not log.exists():
            continue
        frame = to_recorder_frame(read_trial_log(log))
        if column == "force_norm_n":
            series = np.sqrt((frame[["fx_n", "fy_n", "fz_n"]] ** 2).sum(axis=1)).to_numpy()
        else:
            series = frame[column].to_numpy(dtype=float)
        values.append(series[np.isfinite(series)])
    if not values:
        return (np.nan, np.nan, np.nan, 0)
    means = [float(v.mean()) for v in values if v.size]
    both = np.concatenate(values)
    return (float(both.min()), float(np.mean(means)), float(both.max()), len(values))
