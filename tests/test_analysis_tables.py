"""Comparison tables from a results table: t-tests per plan, Table I layout, summaries."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from study.analysis.plan import AnalysisPlan, PlanError, load_plan, parse_plan
from study.analysis.tables import adjust, samples, summaries, table_i, ttests


def _results() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for s in range(5):
        for cond, mu_t, mu_e in (("var", 10.0, 0.015), ("hconst", 12.0, 0.015), ("lconst", 10.0, 0.035)):
            for rep in range(2):
                rows.append({"trial_id": f"S{s}-{cond}-r{rep}", "subject": f"S{s}", "condition": cond,
                             "training": False, "status": "completed", "time_s": mu_t + rng.normal(0, 0.5),
                             "length_error_m": mu_e + rng.normal(0, 0.003)})  # fmt: skip
            train = {"trial_id": f"S{s}-{cond}-t0", "subject": f"S{s}", "condition": cond, "training": True,
                     "status": "completed"}  # fmt: skip
            rows.append({**train, "time_s": 99.0, "length_error_m": 9.0})
    return pd.DataFrame(rows)


PLAN = parse_plan(
    {
        "analysis": {
            "metrics": ["time_s", "length_error_m"],
            "comparisons": [["var", "hconst"], ["var", "lconst"]],
        }
    }
)


def test_subject_level_student_tests_match_scipy_on_per_subject_means() -> None:
    res = _results()
    table = ttests(res, PLAN)
    assert len(table) == 4 and set(table["unit"]) == {"subject"}
    row = table[(table["b"] == "hconst") & (table["metric"] == "time_s")].iloc[0]
    m = res[~res["training"]]
    xa = m[m["condition"] == "var"].groupby("subject")["time_s"].mean()
    xb = m[m["condition"] == "hconst"].groupby("subject")["time_s"].mean()
    ref = stats.ttest_ind(xa, xb)
    assert row["p"] == pytest.approx(ref.pvalue) and row["t"] == pytest.approx(ref.statistic)
    assert row["n_a"] == 5 and row["h"] == 1  # training trials (99 s) excluded
    md = table_i(table)
    assert "var vs hconst" in md and "h = 1, var < hconst" in md and "n = 5, 5" in md


def test_corrections_match_statsmodels() -> None:
    from statsmodels.stats.multitest import multipletests

    p = np.array([0.01, 0.04, 0.03, 0.2])
    for method in ("bonferroni", "holm"):
        np.testing.assert_allclose(adjust(p, method), multipletests(p, method=method)[1])
    np.testing.assert_allclose(adjust(p, "none"), p)


def test_summaries_per_subject_and_condition() -> None:
    per_subject, per_condition = summaries(_results(), ("time_s",))
    assert len(per_subject) == 15 and set(per_condition["condition"]) == {"var", "hconst", "lconst"}
    assert (per_condition["time_s_n"] == 5).all()


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        (
            {"analysis": {"metrics": ["t"], "comparisons": [["a", "b"]], "test": "z"}},
            "student, welch, paired",
        ),
        ({"analysis": {"metrics": [], "comparisons": [["a", "b"]]}}, "metrics"),
        ({"analysis": {"metrics": ["t"], "comparisons": [["a"]]}}, "pairs"),
        (
            {"analysis": {"metrics": ["t"], "comparisons": [["a", "b"]], "bogus": 1}},
            "unknown key analysis.bogus",
        ),
        ({"plan": {}}, "exactly one table"),
        (
            {"analysis": {"metrics": ["t"], "comparisons": [["a", "b"]], "trials": "some"}},
            "analysis.trials = 'some' is not one of: completed, all",
        ),
        (
            {"analysis": {"metrics": ["t"], "comparisons": [["a", "b"]], "trials_by_metric": {"u": "all"}}},
            "trials_by_metric.u: 'u' is not a metric of the plan; metrics: t",
        ),
        (
            {"analysis": {"metrics": ["t"], "comparisons": [["a", "b"]], "trials_by_metric": {"t": "most"}}},
            "trials_by_metric.t = 'most' is not one of: completed, all",
        ),
        (
            {"analysis": {"metrics": ["t"], "comparisons": [["a", "b"]], "trials_by_metric": "all"}},
            "must be a table",
        ),
        (
            {"analysis": {"metrics": ["completion"], "comparisons": [["a", "b"]]}},
            'trials_by_metric.completion = "all"',
        ),
    ],
)
def test_bad_plans(doc: dict[str, object], needle: str) -> None:
    with pytest.raises(PlanError, match=re.escape(needle)):
        parse_plan(doc)  # type: ignore[arg-type]


def test_plan_file_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text('[analysis]\nmetrics = ["t"]\ncomparisons = [["a", "b"]]\ntrials = "stopped"\n')
    with pytest.raises(PlanError, match=re.escape(f"{path}: analysis.trials = 'stopped'")):
        load_plan(path)


# Stopped trials carry values far from the completed ones: any of them in a statistic moves it.
STOPPED = {"limit": (40.0, 0.2), "unstable": (3.0, 0.9), "timeout": (45.0, 0.5), "failed": (np.nan, np.nan)}


def _with_stopped() -> pd.DataFrame:
    """_results() with stopped trials: S0 loses one var trial (limit), S1 both lconst trials
    (unstable, timeout: no completed lconst trial), S2 one hconst trial (failed)."""
    res = _results()
    changes = {
        "S0-var-r0": "limit",
        "S1-lconst-r0": "unstable",
        "S1-lconst-r1": "timeout",
        "S2-hconst-r1": "failed",
    }
    for trial, status in changes.items():
        i = res.index[res["trial_id"] == trial][0]
        res.loc[i, ["status", "time_s", "length_error_m"]] = [status, *STOPPED[status]]
        res.loc[i, "reason"] = f"{status} reason"
    return res


def _completed_by_hand(res: pd.DataFrame) -> pd.DataFrame:
    return res[(res["training"] == False) & (res["status"] == "completed")]  # noqa: E712


def _plan(**kw: object) -> AnalysisPlan:
    doc = {
        "metrics": ["time_s", "length_error_m"],
        "comparisons": [["var", "hconst"], ["var", "lconst"]],
        **kw,
    }
    return parse_plan({"analysis": doc})


@pytest.mark.parametrize("metric", ["time_s", "length_error_m"])
def test_student_per_subject_tests_use_completed_trials_only(metric: str) -> None:
    res = _with_stopped()
    table = ttests(res, _plan()).set_index(["b", "metric"])
    done = _completed_by_hand(res)
    for b in ("hconst", "lconst"):
        xa = done[done["condition"] == "var"].groupby("subject")[metric].mean()
        xb = done[done["condition"] == b].groupby("subject")[metric].mean()
        ref = stats.ttest_ind(xa, xb)
        row = table.loc[(b, metric)]
        assert row["p"] == pytest.approx(ref.pvalue, rel=1e-12) and row["t"] == pytest.approx(ref.statistic)
        assert (row["n_a"], row["n_b"]) == (5, 5 if b == "hconst" else 4)  # S1 has no completed lconst
    assert (
        table.loc[("lconst", metric), "left_out_b"] == 2 and table.loc[("hconst", metric), "left_out_b"] == 1
    )
    assert table.loc[("hconst", metric), "left_out_a"] == 1
    # the same tests over every measured trial differ: the fixture can tell the two apart
    every = res[res["training"] == False]  # noqa: E712
    xa = every[every["condition"] == "var"].groupby("subject")[metric].mean()
    xb = every[every["condition"] == "lconst"].groupby("subject")[metric].mean()
    assert table.loc[("lconst", metric), "p"] != pytest.approx(stats.ttest_ind(xa, xb).pvalue, rel=1e-3)


def test_paired_and_trial_level_tests_use_completed_trials_only() -> None:
    res = _with_stopped()
    done = _completed_by_hand(res)
    paired = ttests(res, _plan(test="paired")).set_index(["b", "metric"]).loc[("lconst", "time_s")]
    xa = done[done["condition"] == "var"].groupby("subject")["time_s"].mean()
    xb = done[done["condition"] == "lconst"].groupby("subject")["time_s"].mean()
    common = xa.index.intersection(xb.index)  # S1 has no completed lconst trial: no pair
    ref = stats.ttest_rel(xa[common], xb[common])
    assert paired["p"] == pytest.approx(ref.pvalue, rel=1e-12) and paired["n_a"] == 4 == len(common)
    assert paired["left_out_a"] == 3  # var: S0's limit trial, and S1's two trials without a partner
    trial = ttests(res, _plan(unit="trial")).set_index(["b", "metric"]).loc[("hconst", "length_error_m")]
    ya = done[done["condition"] == "var"]["length_error_m"]
    yb = done[done["condition"] == "hconst"]["length_error_m"]
    ref = stats.ttest_ind(ya, yb)
    assert trial["p"] == pytest.approx(ref.pvalue, rel=1e-12) and (trial["n_a"], trial["n_b"]) == (9, 9)


def test_a_plan_may_use_every_trial_explicitly() -> None:
    res = _with_stopped()
    table = ttests(res, _plan(trials_by_metric={"length_error_m": "all"})).set_index(["b", "metric"])
    every = res[res["training"] == False]  # noqa: E712
    xa = every[every["condition"] == "var"].groupby("subject")["length_error_m"].mean()
    xb = every[every["condition"] == "lconst"].groupby("subject")["length_error_m"].mean()
    row = table.loc[("lconst", "length_error_m")]
    assert row["trials"] == "all" and row["p"] == pytest.approx(stats.ttest_ind(xa, xb).pvalue, rel=1e-12)
    assert table.loc[("lconst", "time_s"), "trials"] == "completed"  # the other metric keeps the default


def test_completion_rate_counts_a_stopped_trial_as_a_failure() -> None:
    res = _with_stopped()
    plan = parse_plan({"analysis": {"metrics": ["completion"], "comparisons": [["var", "lconst"]],
                                    "trials_by_metric": {"completion": "all"}}})  # fmt: skip
    row = ttests(res, plan).iloc[0]
    every = res[res["training"] == False].assign(ok=lambda d: (d["status"] == "completed").astype(float))  # noqa: E712
    rate = {c: every[every["condition"] == c].groupby("subject")["ok"].mean() for c in ("var", "lconst")}
    assert rate["lconst"]["S1"] == 0.0 and rate["var"]["S0"] == 0.5
    ref = stats.ttest_ind(rate["var"], rate["lconst"])
    assert row["p"] == pytest.approx(ref.pvalue, rel=1e-12) and (row["n_a"], row["n_b"]) == (5, 5)
    assert row["mean_a"] == pytest.approx(0.9) and row["mean_b"] == pytest.approx(0.8)


def test_one_completed_trial_is_a_value_none_is_not() -> None:
    res = _with_stopped()
    var = samples(res, "var", "time_s", "subject")
    done = _completed_by_hand(res)
    only = done[(done["subject"] == "S0") & (done["condition"] == "var")]["time_s"]
    assert len(only) == 1 and var["S0"] == pytest.approx(only.iloc[0])  # just inside: 1 completed trial
    assert "S1" not in samples(res, "lconst", "time_s", "subject").index  # just outside: none


def test_untestable_comparison_is_reported_not_raised() -> None:
    res = _with_stopped()
    res = res[~((res["condition"] == "lconst") & (res["subject"].isin(["S0", "S2", "S3"])))]
    table = ttests(res, _plan(correction="holm")).set_index(["b", "metric"])
    row = table.loc[("lconst", "time_s")]
    assert (row["n_a"], row["n_b"]) == (5, 1) and pd.isna(row["p"]) and pd.isna(row["h"])
    tested = table.loc[[("hconst", "time_s"), ("hconst", "length_error_m")], "p"].to_numpy()
    from statsmodels.stats.multitest import multipletests

    np.testing.assert_allclose(
        table.loc[[("hconst", "time_s"), ("hconst", "length_error_m")], "p_adjusted"],
        multipletests(tested, method="holm")[1],
    )  # the family is the two comparisons that could be tested
    assert "not tested: fewer than 2 values (n = 5, 1)" in table_i(table.reset_index())


def test_summaries_count_and_keep_subjects_without_completed_trials() -> None:
    res = _with_stopped()
    per_subject, per_condition = summaries(res, ("time_s", "length_error_m"))
    s1 = per_subject.set_index(["subject", "condition"]).loc[("S1", "lconst")]
    assert (s1["n_measured"], s1["n_completed"]) == (2, 0) and np.isnan(s1["time_s"])
    s0 = per_subject.set_index(["subject", "condition"]).loc[("S0", "var")]
    assert s0["time_s"] == pytest.approx(res.set_index("trial_id").loc["S0-var-r1", "time_s"])
    pc = per_condition.set_index("condition")
    assert pc.loc["lconst", "time_s_n"] == 4 and pc.loc["lconst", "n_subjects"] == 5
    done = _completed_by_hand(res)
    ref = done[done["condition"] == "lconst"].groupby("subject")["time_s"].mean()
    assert pc.loc["lconst", "time_s_mean"] == pytest.approx(ref.mean())
    assert pc.loc["lconst", "time_s_std"] == pytest.approx(ref.std(ddof=1))


def test_table_i_cells() -> None:
    base = {"a": "var", "metric": "time_s", "n_a": 5, "n_b": 4, "mean_a": 1.0, "mean_b": 2.0}
    rows = [
        {**base, "b": "hconst", "p_adjusted": 0.0062, "h": 1},  # 000 Table I prints p = 0.0062
        {**base, "b": "lconst", "p_adjusted": 0.0001, "h": 1},  # just at the print limit
        {**base, "b": "zconst", "p_adjusted": 0.000099, "h": 1},  # just below it
        {**base, "b": "xconst", "p_adjusted": 0.051, "h": 0},
    ]
    md = table_i(pd.DataFrame(rows))
    assert "| h = 1, var < hconst (p = 0.0062; n = 5, 4) |" in md
    assert "h = 1, var < lconst (p = 0.0001; n = 5, 4)" in md
    assert "h = 1, var < zconst (p < 0.0001; n = 5, 4)" in md
    assert "| h = 0 (p = 0.0510; n = 5, 4) |" in md


def test_the_writing_plans_commented_completion_example_parses(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parent.parent
    text = (root / "analysis" / "writing-task.toml").read_text()
    assert (
        'trials = "completed"' in text
        and load_plan(root / "analysis" / "writing-task.toml").trials == "completed"
    )
    lines = text.replace('metrics = ["time_s", "length_error_m"]\n', "").splitlines()
    example = [ln.removeprefix("#   ") for ln in lines if ln.startswith("#   ")]  # the commented example
    body = [ln for ln in lines if not ln.startswith("#")]
    path = tmp_path / "plan.toml"
    path.write_text("\n".join(body + example) + "\n")
    plan = load_plan(path)
    assert plan.metrics == ("time_s", "length_error_m", "completion")
    assert plan.trials_for("completion") == "all" and plan.trials_for("time_s") == "completed"


def test_no_spread_is_not_tested_and_one_constant_group_still_is() -> None:
    """A completion rate of 1 in every subject of both conditions: t is undefined (0 / 0), so the
    comparison is reported as not tested; with one subject of b at 0.5 scipy's test applies."""
    res = _results()
    res["flag"] = 1.0
    plan = parse_plan({"analysis": {"metrics": ["flag"], "comparisons": [["var", "hconst"]]}})
    row = ttests(res, plan).iloc[0]
    assert pd.isna(row["p"]) and pd.isna(row["h"]) and (row["n_a"], row["n_b"]) == (5, 5)
    assert "not tested: no spread (var 1, hconst 1; n = 5, 5)" in table_i(ttests(res, plan))
    res.loc[(res["condition"] == "hconst") & (res["subject"] == "S0"), "flag"] = 0.5  # just some spread
    row = ttests(res, plan).iloc[0]
    b = res[(res["condition"] == "hconst") & ~res["training"]].groupby("subject")["flag"].mean()
    assert row["p"] == pytest.approx(stats.ttest_ind(np.ones(5), b).pvalue, rel=1e-9)
    paired = parse_plan(
        {"analysis": {"metrics": ["flag"], "comparisons": [["var", "hconst"]], "test": "paired"}}
    )
    res["flag"] = np.where(res["condition"] == "var", 2.0, 1.0)  # every difference 1: d_z undefined
    assert pd.isna(ttests(res, paired).iloc[0]["p"])


def test_sections_key_is_validated() -> None:
    assert parse_plan({"analysis": {"metrics": ["t"]}}).sections is None  # the task's defaults
    assert parse_plan({"analysis": {"metrics": ["t"], "sections": []}}).sections == ()
    assert parse_plan({"analysis": {"metrics": ["t"], "sections": ["region"]}}).sections == ("region",)
    with pytest.raises(
        PlanError, match=r"analysis.sections has 'Region', which is not one of: error_vs_time"
    ):
        parse_plan({"analysis": {"metrics": ["t"], "sections": ["Region"]}})
    with pytest.raises(PlanError, match="analysis.sections must be a list of section names; allowed: "):
        parse_plan({"analysis": {"metrics": ["t"], "sections": "region"}})
    assert parse_plan({"analysis": {"metrics": ["t"]}}).comparisons == ()  # described, not tested
