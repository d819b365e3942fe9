"""From a results table to the statistics a paper reports: t-tests, Table I, summaries.

Input: the long-format ``results.csv`` of `study run` (one row per trial; training trials are
always excluded; conditions are names, already unblinded). Only the measured trials that ran to
their end (status ``completed``) enter the statistics, unless the plan says otherwise for a
metric (`AnalysisPlan.trials_for`); the trials left out are counted in every table (and listed
by `study.analysis.status`). Output: DataFrames with documented columns, and the Table I layout
of seed 000 in Markdown.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from study.analysis.plan import COMPLETION, AnalysisPlan, Trials
from study.analysis.ttests import compare

#: Columns of ttests.csv: the comparison (a, b, metric, test, unit, and ``trials``, the measured
#: trials used: ``completed`` or ``all``), the samples (``n_a``, ``n_b``: subjects or trials, pairs
#: for a paired test; ``left_out_a``, ``left_out_b``: measured trials of the condition not used,
#: because they did not complete or, for a paired test, have no partner), then the statistics.
TTEST_COLUMNS = (
    "a", "b", "metric", "test", "unit", "trials", "n_a", "n_b", "left_out_a", "left_out_b", "mean_a",
    "mean_b", "t", "df", "p", "p_adjusted", "h", "effect", "effect_low", "effect_high",
)  # fmt: skip


#: Columns a results table needs to be analysed (``status`` tells which trials completed).
REQUIRED_COLUMNS = ("trial_id", "subject", "condition", "training", "status")


def measured(results: pd.DataFrame) -> pd.DataFrame:
    """Measured trials only (training excluded), whatever their status (metrics may be NaN);
    with the derived metric ``completion`` (1 for status ``completed``, else 0)."""
    missing = [c for c in REQUIRED_COLUMNS if c not in results]
    if missing:
        raise KeyError(
            f"results have no {', '.join(missing)} column(s) (needed: {', '.join(REQUIRED_COLUMNS)}); "
            f"columns: {', '.join(map(str, results.columns))}"
        )
    training = results["training"].astype(str).str.lower().isin(["true", "1"])
    rows = results[~training].copy()
    rows[COMPLETION] = (rows["status"] == "completed").astype(float)
    return rows


def completed(results: pd.DataFrame) -> pd.DataFrame:
    """Measured trials that ran to their end (status ``completed``): what the statistics use."""
    rows = measured(results)
    return rows[rows[COMPLETION] == 1.0]


def analysed(results: pd.DataFrame, trials: Trials = "completed") -> pd.DataFrame:
    """The measured trials a metric is computed over: ``completed`` ones, or ``all``."""
    if trials not in ("completed", "all"):
        raise ValueError(f"trials = {trials!r} is not one of: completed, all")
    return completed(results) if trials == "completed" else measured(results)


def samples(
    results: pd.DataFrame, condition: str, metric: str, unit: str, trials: Trials = "completed"
) -> pd.Series:
    """Values of ``metric`` for a condition over its completed measured trials (or ``all``): one
    per trial (indexed by trial id), or the per-subject means (indexed by subject; a subject with
    no such trial has no value)."""
    rows = analysed(results, trials)
    if metric not in rows:
        raise KeyError(f"metric {metric!r} is not a results column; columns: {', '.join(results.columns)}")
    if not pd.api.types.is_numeric_dtype(rows[metric]) or pd.api.types.is_bool_dtype(rows[metric]):
        numeric = [c for c in results.columns if pd.api.types.is_float_dtype(results[c])]
        raise ValueError(f"metric {metric!r} is not a numeric column; numeric columns: {', '.join(numeric)}")
    known = list(dict.fromkeys(results["condition"].astype(str)))
    if condition not in known:
        raise KeyError(f"condition {condition!r} is not in the results; conditions: {', '.join(known)}")
    rows = rows[rows["condition"] == condition]
    if unit == "subject":
        return rows.groupby("subject")[metric].mean().dropna()
    return rows.set_index("trial_id")[metric].dropna()


def _left_out(
    results: pd.DataFrame, condition: str, metric: str, used: pd.Series, unit: str, trials: Trials
) -> int:
    """Measured trials of ``condition`` that are not behind the values ``used`` of ``metric``
    (indexed by subject or trial id): not completed, without a value, or without a pair."""
    rows = measured(results)
    n_measured = int((rows["condition"] == condition).sum())
    kept = analysed(results, trials)
    kept = kept[(kept["condition"] == condition) & kept[metric].notna()]
    key = "subject" if unit == "subject" else "trial_id"
    return n_measured - int(kept[key].isin(used.index).sum())


def ttests(results: pd.DataFrame, plan: AnalysisPlan) -> pd.DataFrame:
    """Every comparison x metric of the plan (columns `TTEST_COLUMNS`)."""
    known = set(results["condition"])
    rows = []
    for a, b in plan.comparisons:
        for name in (a, b):
            if name not in known:
                names = ", ".join(sorted(known))
                raise KeyError(f"condition {name!r} of the plan is not in the results; conditions: {names}")
        for metric in plan.metrics:
            trials = plan.trials_for(metric)
            xa, xb = (samples(results, c, metric, plan.unit, trials) for c in (a, b))
            if plan.test == "paired":
                both = pd.concat([xa, xb], axis=1, keys=["a", "b"]).dropna()
                xa, xb = both["a"], both["b"]
            if len(xa) >= 2 and len(xb) >= 2 and not _no_spread(xa, xb, plan.test):
                stats = compare(xa.to_numpy(), xb.to_numpy(), plan.test, plan.alpha).as_dict()
            else:  # too few completed values, or all equal: reported with its n, statistics empty
                stats = {
                    **dict.fromkeys(("t", "df", "p", "effect", "effect_low", "effect_high"), float("nan")),
                    "test": plan.test,
                }
                stats.update(n_a=len(xa), n_b=len(xb), mean_a=_mean(xa), mean_b=_mean(xb))
            left = {x: _left_out(results, x, metric, s, plan.unit, trials) for x, s in ((a, xa), (b, xb))}
            rows.append({"a": a, "b": b, "metric": metric, "unit": plan.unit, "trials": trials,
                         "left_out_a": left[a], "left_out_b": left[b], **stats})  # fmt: skip
    table = pd.DataFrame(rows, columns=[c for c in TTEST_COLUMNS if c not in ("p_adjusted", "h")])
    table["p_adjusted"] = adjust(table["p"].to_numpy(dtype=float), plan.correction)
    h = (table["p_adjusted"] < plan.alpha).astype("Int64")
    table["h"] = h.where(table["p_adjusted"].notna(), pd.NA)
    return table[list(TTEST_COLUMNS)]


def _no_spread(xa: pd.Series, xb: pd.Series, test: str) -> bool:
    """True when the t statistic is undefined: every value of both groups the same (two-sample),
    or every difference the same (paired), e.g. a completion rate of 1 everywhere."""
    if test == "paired":
        return bool(np.ptp(xa.to_numpy() - xb.to_numpy()) == 0)
    return bool(np.ptp(xa.to_numpy()) == 0 and np.ptp(xb.to_numpy()) == 0)


def _mean(x: pd.Series) -> float:
    return float(x.mean()) if len(x) else float("nan")


def adjust(p: np.ndarray, method: str) -> np.ndarray:
    """Multiple-comparison correction (statsmodels' multipletests): none, bonferroni, holm.

    The family is the comparisons that could be tested: NaN p values (too few values) stay NaN
    and do not count."""
    out = np.array(p, dtype=float)
    ok = np.isfinite(out)
    if method == "none" or not ok.any():
        return out
    from statsmodels.stats.multitest import multipletests

    out[ok] = multipletests(out[ok], method=method)[1]
    return out


def table_i_frame(ttest_table: pd.DataFrame, names: dict[str, str] | None = None) -> pd.DataFrame:
    """The layout of Table I of 000: one column per comparison (``a vs b``), one row per metric
    (its name, or ``names[metric]``), each cell ``h = 1, a < b (p = 0.0062; n = 5, 4)`` (the
    direction shown only when h = 1; n of a and b, subjects or trials as the plan's unit, or
    ``n = 4 pairs`` for the paired test;
    ``p < 0.0001`` below that), or ``not tested`` when a group has fewer than 2 values or no
    value differs from another (every value equal: t undefined)."""
    pairs = list(dict.fromkeys(zip(ttest_table["a"], ttest_table["b"], strict=True)))
    metrics = list(dict.fromkeys(ttest_table["metric"]))
    rows = []
    for metric in metrics:
        record = {"metric": (names or {}).get(metric, metric)}
        for a, b in pairs:
            r = ttest_table[
                (ttest_table["a"] == a) & (ttest_table["b"] == b) & (ttest_table["metric"] == metric)
            ].iloc[0]
            order = f", {a} < {b}" if r["mean_a"] < r["mean_b"] else f", {b} < {a}"
            paired = r.get("test") == "paired"
            n = f"n = {int(r['n_a'])} pairs" if paired else f"n = {int(r['n_a'])}, {int(r['n_b'])}"
            if pd.isna(r["h"]) and min(r["n_a"], r["n_b"]) < 2:
                cell = f"not tested: fewer than 2 values ({n})"
            elif pd.isna(r["h"]):
                means = f"{a} {r['mean_a']:.4g}, {b} {r['mean_b']:.4g}"
                cell = f"not tested: no spread ({means}; {n})"
            else:
                p = r["p_adjusted"]
                p_text = "p < 0.0001" if p < 1e-4 else f"p = {p:.4f}"
                cell = f"h = {int(r['h'])}{order if r['h'] else ''} ({p_text}; {n})"
            record[f"{a} vs {b}"] = cell
        rows.append(record)
    return pd.DataFrame(rows, columns=["metric", *[f"{a} vs {b}" for a, b in pairs]])


def table_i(ttest_table: pd.DataFrame) -> str:
    """`table_i_frame` in Markdown (metric names as in results.csv; "" for no comparison)."""
    if ttest_table.empty:
        return ""
    frame = table_i_frame(ttest_table)
    head = "| | " + " | ".join(frame.columns[1:]) + " |"
    lines = [head, "|---" * len(frame.columns) + "|"]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def summaries(
    results: pd.DataFrame, metrics: tuple[str, ...], plan: AnalysisPlan | None = None
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per-subject-and-condition means, and per-condition mean, SD and n of those means.

    Each metric over the trials the plan gives it (`AnalysisPlan.trials_for`; completed ones
    without a plan). Per subject: every subject x condition with a measured trial, with
    ``n_measured`` and ``n_completed`` trials (a subject with no completed trial keeps its row,
    metrics NaN). Per condition: ``<metric>_mean``, ``_std`` and ``_n`` (subjects with a value),
    and ``n_subjects``, the subjects with a measured trial.
    """
    rows = measured(results)
    keys = ["subject", "condition"]
    per_subject = rows.groupby(keys, sort=False).agg(
        n_measured=(COMPLETION, "size"), n_completed=(COMPLETION, "sum")
    )
    per_subject["n_completed"] = per_subject["n_completed"].astype(int)
    for metric in metrics:
        trials = plan.trials_for(metric) if plan is not None else "completed"
        used = analysed(results, trials)
        if metric not in used:
            raise KeyError(
                f"metric {metric!r} is not a results column; columns: {', '.join(results.columns)}"
            )
        per_subject[metric] = used.groupby(keys)[metric].mean()
    per_subject = per_subject.reset_index()
    per_condition = per_subject.groupby("condition", sort=False)[list(metrics)].agg(["mean", "std", "count"])
    per_condition.columns = [f"{m}_{'n' if s == 'count' else s}" for m, s in per_condition.columns]
    per_condition.insert(0, "n_subjects", per_subject.groupby("condition", sort=False).size())
    return per_subject, per_condition.reset_index()
