"""How the trials of a run ended: per-status counts with short causes, overall and per condition.

Input: a results table (``results.csv`` of `study run`, columns ``status`` and ``reason``; a
``condition`` column for `status_table`). A trial counts as finished its task only with status
``completed``; every other status string (``unstable``, ``limit``, ``timeout``, ``failed`` or one
added later) is a trial left out of the statistics, and is counted here under its own name.

Causes. The monitor's and the engine's reasons carry measured values ("joint limit: joint 6 at
120.4 deg", "force limit: 258.6 N > 150.0 N", "vibration index 9.12 > 8.0 for 0.3 s"); `cause`
reduces them to the short cause a reader groups by ("joint 6", "force limit", "vibration").
"""

from __future__ import annotations

import re
from collections import Counter

import pandas as pd

#: Statuses in the order they are reported (others follow, sorted by name).
STATUS_ORDER = ("completed", "unstable", "limit", "timeout", "failed")

#: (pattern on the reason, short cause): first match wins. Reasons of `study.control.safety`
#: (`SafetyMonitor._verdict`), `study.sim.engine.run_loop` and `study.robots.plant`.
_CAUSES: tuple[tuple[re.Pattern[str], str], ...] = tuple(
    (re.compile(p, re.IGNORECASE), c)
    for p, c in (
        (r"^(speed|force) limit hit while vibrating", "vibration"),
        (r"^joint limit: (joint \d+)", r"\1"),
        (r"^speed limit", "speed limit"),
        (r"^force limit", "force limit"),
        (r"^vibration index", "vibration"),
        (r"^growing oscillation", "growing oscillation"),
        (r"^divergence|^simulation diverged", "divergence"),
        (r"^time-?out\b", ""),  # the engine's timeout reason: the status says it all
        (r"^([A-Za-z_]\w*(Error|Exception|Interrupt))\b", r"\1"),
    )
)


def cause(reason: object) -> str:
    """The short cause of a reason string ("" for none).

    Known reasons map to a fixed cause (see ``_CAUSES``); any other reason to its text before
    the first colon, without numbers, parenthesised details or a dangling preposition, at most
    40 characters.
    """
    if not isinstance(reason, str) or not reason.strip():
        return ""
    text = reason.strip()
    for pattern, short in _CAUSES:
        m = pattern.search(text)
        if m:
            return m.expand(short)
    head = re.sub(r"\([^)]*\)", "", text.split(":", 1)[0])  # no parenthesised details
    head = re.sub(r"[-+]?\d[\d.,eE+-]*\s*\w{0,3}", "", head)  # drop measured values and units
    head = re.sub(r"\s+", " ", head).strip(" ,;=<>()")
    head = re.sub(r"(\s+(in|at|of|after|by|for|to|from|than|t|=|>|<))+$", "", head)
    return head[:40] if head else text[:40]


def _statuses(results: pd.DataFrame) -> pd.Series:
    if "status" not in results:
        raise KeyError(f"results have no 'status' column; columns: {', '.join(map(str, results.columns))}")
    return results["status"].fillna("unknown").astype(str)


def _reasons(results: pd.DataFrame) -> pd.Series:
    if "reason" not in results:
        return pd.Series([""] * len(results), index=results.index)
    return results["reason"]


def ordered_statuses(statuses: object) -> list[str]:
    """The standard statuses first (`STATUS_ORDER`), then any other status string, sorted."""
    seen = {str(s) for s in statuses}  # type: ignore[attr-defined]
    return [s for s in STATUS_ORDER if s in seen] + sorted(seen - set(STATUS_ORDER))


def _causes_text(causes: Counter[str]) -> str:
    """``joint 6`` for one cause, ``3x joint 6, 1x force limit`` for several (most frequent
    first); trials without a reason are not listed."""
    items = [(c, n) for c, n in causes.most_common() if c]
    if len(items) == 1 and sum(causes.values()) == items[0][1]:
        return items[0][0]
    return ", ".join(f"{n}x {c}" for c, n in items)


def status_summary(results: pd.DataFrame) -> str:
    """One line over every trial of a results table (measured and training), e.g.
    ``41 completed, 4 limit (joint 6), 1 timeout``; ``no trials`` for an empty table."""
    if len(results) == 0:
        return "no trials"
    status = _statuses(results)
    causes = [cause(r) for r in _reasons(results)]
    parts = []
    for s in ordered_statuses(status):
        mask = (status == s).to_numpy()
        n = int(mask.sum())
        text = (
            ""
            if s == "completed"
            else _causes_text(Counter(c for c, m in zip(causes, mask, strict=True) if m))
        )
        parts.append(f"{n} {s}" + (f" ({text})" if text else ""))
    return ", ".join(parts)


def _is_training(results: pd.DataFrame) -> pd.Series:
    if "training" not in results:
        return pd.Series(False, index=results.index)
    return results["training"].astype(str).str.lower().isin(["true", "1"])


def status_table(results: pd.DataFrame, *, include_training: bool = False) -> pd.DataFrame:
    """Trials by condition and status, with the causes of those that did not complete.

    Measured trials only unless ``include_training``. Columns: ``condition``, one count column
    per status (the five of `STATUS_ORDER` always, then any other status present), ``total``
    and ``causes`` (``status: cause`` counts, ``; ``-separated, "" when every trial completed).
    One row per condition in order of first appearance, and a last row ``all``.
    """
    rows = results if include_training else results[~_is_training(results)]
    if "condition" not in rows:
        raise KeyError(f"results have no 'condition' column; columns: {', '.join(map(str, rows.columns))}")
    status = _statuses(rows)
    columns = [*STATUS_ORDER, *[s for s in ordered_statuses(status) if s not in STATUS_ORDER]]
    reasons = _reasons(rows)
    out = []
    groups = [
        (str(c), rows.index[rows["condition"].astype(str) == str(c)])
        for c in dict.fromkeys(rows["condition"])
    ]
    for name, idx in [*groups, ("all", rows.index)]:
        counts = status.loc[idx].value_counts()
        record: dict[str, object] = {"condition": name}
        record.update({s: int(counts.get(s, 0)) for s in columns})
        record["total"] = len(idx)
        record["causes"] = _causes_by_status(status.loc[idx], reasons.loc[idx])
        out.append(record)
    return pd.DataFrame(out, columns=["condition", *columns, "total", "causes"])


def _causes_by_status(status: pd.Series, reasons: pd.Series) -> str:
    """``limit: joint 6; timeout`` for the trials that did not complete."""
    parts = []
    for s in ordered_statuses(status):
        if s != "completed":
            text = _causes_text(Counter(cause(r) for r in reasons[status == s]))
            parts.append(f"{s}: {text}" if text else s)
    return "; ".join(parts)


def left_out(results: pd.DataFrame) -> pd.DataFrame:
    """The measured trials the statistics leave out (status other than ``completed``).

    Columns: ``trial_id``, ``subject``, ``condition``, ``status``, ``cause``, ``reason`` (those
    of them the results have), in the table's order.
    """
    rows = results[~_is_training(results)]
    rows = rows[_statuses(rows) != "completed"]
    cols = [c for c in ("trial_id", "subject", "condition", "status") if c in rows]
    table = rows[cols].copy()
    table["cause"] = [cause(r) for r in _reasons(rows)]
    table["reason"] = _reasons(rows).astype(object).fillna("").astype(str).to_numpy()
    return table.reset_index(drop=True)


def missing_subjects(results: pd.DataFrame) -> pd.DataFrame:
    """Subject x condition pairs without a completed measured trial (the statistics have no value
    for them), over every subject and condition with a measured trial.

    Columns: ``subject``, ``condition``, ``n_measured`` (0: the subject has no measured trial
    in that condition) and ``statuses`` (e.g. ``2 limit (joint 6)``, or ``no measured trial``).
    """
    rows = results[~_is_training(results)]
    status = _statuses(rows)
    out = []
    for subject in dict.fromkeys(rows["subject"]):
        for condition in dict.fromkeys(rows["condition"]):
            mask = (rows["subject"] == subject) & (rows["condition"] == condition)
            if (status[mask] == "completed").any():
                continue
            text = status_summary(rows[mask]) if mask.any() else "no measured trial"
            out.append((str(subject), str(condition), int(mask.sum()), text))
    return pd.DataFrame(out, columns=["subject", "condition", "n_measured", "statuses"])
