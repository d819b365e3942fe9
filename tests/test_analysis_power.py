"""Sample sizes against Cohen's (1988) tables and the normal approximation."""

from __future__ import annotations

import math

import pytest
from scipy import stats

from study.analysis.power import required_n


def test_cohen_medium_effect_needs_64_per_group() -> None:
    est = required_n(0.5, alpha=0.05, power=0.8)
    assert est.n_required == 64  # Cohen (1988), Table 2.4.1: d = 0.5, power 0.80, two-sided 0.05
    assert est.n_exact == pytest.approx(63.77, abs=0.01)


def test_large_effects_approach_the_normal_approximation() -> None:
    z = stats.norm.ppf(0.975) + stats.norm.ppf(0.8)
    for d in (0.3, 0.2):
        assert required_n(d).n_exact == pytest.approx(2 * (z / d) ** 2, rel=0.02)
    paired = required_n(0.5, design="paired")
    assert paired.n_exact == pytest.approx((z / 0.5) ** 2 + 2.0, rel=0.05)
    assert math.isclose(required_n(-0.5).n_exact, required_n(0.5).n_exact)


def test_zero_effect_is_refused() -> None:
    with pytest.raises(ValueError, match="non-zero"):
        required_n(0.0)


def test_pilot_effect_from_completed_trials_only() -> None:
    import numpy as np
    import pandas as pd

    from study.analysis.power import pilot_comparison

    rng = np.random.default_rng(3)
    rows = []
    for s in range(6):
        for cond, mu in (("var", 0.015), ("lconst", 0.030)):
            for rep in range(2):
                trial = {"trial_id": f"S{s}-{cond}-r{rep}", "subject": f"S{s}", "condition": cond}
                rows.append(
                    {**trial, "training": False, "status": "completed", "e": mu + rng.normal(0, 0.004)}
                )
    table = pd.DataFrame(rows)
    table.loc[table["trial_id"] == "S0-var-r0", ["status", "e"]] = ["limit", 0.5]  # cut short, far off
    table.loc[table["trial_id"].isin(["S1-lconst-r0", "S1-lconst-r1"]), ["status", "e"]] = ["unstable", 0.0]
    pilot = pilot_comparison(table, "e", "var", "lconst")
    done = table[table["status"] == "completed"]
    xa = done[done["condition"] == "var"].groupby("subject")["e"].mean()
    xb = done[done["condition"] == "lconst"].groupby("subject")["e"].mean()
    n1, n2 = len(xa), len(xb)
    pooled = math.sqrt(((n1 - 1) * xa.var() + (n2 - 1) * xb.var()) / (n1 + n2 - 2))
    g = (xa.mean() - xb.mean()) / pooled * (1 - 3 / (4 * (n1 + n2 - 2) - 1))  # Hedges (1981)
    assert (pilot.comparison.n_a, pilot.comparison.n_b) == (6, 5)
    assert pilot.comparison.effect == pytest.approx(g, rel=1e-12)
    assert pilot.comparison.p == pytest.approx(stats.ttest_ind(xa, xb).pvalue, rel=1e-12)
    assert pilot.n_left_out == {"var": 1, "lconst": 2} and pilot.n_measured == {"var": 12, "lconst": 12}
