"""Two-group comparisons as seed 000 Table I reports them: h and p of a t-test, plus effect sizes.

`compare` runs one of three tests on two samples:

* ``student``: two-sample t-test with pooled variance, as MATLAB's ``ttest2``: h = 1 when the
  null hypothesis of equal means is rejected at ``alpha``;
* ``welch``: unequal variances (Welch-Satterthwaite degrees of freedom);
* ``paired``: paired by subject (the samples must be aligned); Table I of 000 by default, its
  design being within subjects (``analysis/writing-task.toml``).

Effect size: Hedges' g (Cohen's d with the small-sample correction J = 1 - 3 / (4 df - 1)) for
the two-sample tests, the mean difference over the SD of the differences (d_z) for the paired one,
with a confidence interval from the noncentral t distribution (inverted numerically).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize, stats

TestName = Literal["student", "welch", "paired"]


@dataclass(frozen=True)
class Comparison:
    """One comparison of a metric between groups a and b.

    Attributes:
        test: ``student``, ``welch`` or ``paired``.
        n_a, n_b: Sample sizes (pairs for ``paired``).
        mean_a, mean_b: Sample means.
        t: t statistic of a - b.
        df: Degrees of freedom.
        p: Two-sided p value.
        h: 1 if p < alpha (the means differ significantly), else 0, as MATLAB's ttest2.
        effect: Hedges' g (two-sample) or d_z (paired).
        effect_low, effect_high: Confidence interval of the effect at 1 - alpha.
    """

    test: str
    n_a: int
    n_b: int
    mean_a: float
    mean_b: float
    t: float
    df: float
    p: float
    h: int
    effect: float
    effect_low: float
    effect_high: float

    def as_dict(self) -> dict[str, float | int | str]:
        return asdict(self)


def compare(a: ArrayLike, b: ArrayLike, test: TestName = "student", alpha: float = 0.05) -> Comparison:
    """Compare two samples (NaNs dropped; for ``paired``, pairs with a NaN are dropped)."""
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if test == "paired":
        if x.shape != y.shape:
            raise ValueError(f"a paired test needs aligned samples, got {x.shape} and {y.shape}")
        keep = np.isfinite(x) & np.isfinite(y)
        x, y = x[keep], y[keep]
    else:
        x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if test not in ("student", "welch", "paired"):
        raise ValueError(f"test {test!r} is not one of: student, welch, paired")
    if len(x) < 2 or len(y) < 2:
        raise ValueError(f"each group needs at least 2 values, got {len(x)} and {len(y)}")
    if test == "paired":
        res = stats.ttest_rel(x, y)
        df = float(len(x) - 1)
        diff = x - y
        sd = float(np.std(diff, ddof=1))
        effect = float(np.mean(diff) / sd) if sd > 0 else math.copysign(math.inf, float(np.mean(diff)))
        nc_scale = math.sqrt(len(x))
    else:
        res = stats.ttest_ind(x, y, equal_var=test == "student")
        n1, n2 = len(x), len(y)
        df = float(n1 + n2 - 2) if test == "student" else _welch_df(x, y)
        pooled = math.sqrt(((n1 - 1) * np.var(x, ddof=1) + (n2 - 1) * np.var(y, ddof=1)) / (n1 + n2 - 2))
        d = float((np.mean(x) - np.mean(y)) / pooled) if pooled > 0 else math.inf
        effect = d * (1.0 - 3.0 / (4.0 * (n1 + n2 - 2) - 1.0))
        nc_scale = math.sqrt(n1 * n2 / (n1 + n2))
    t = float(res.statistic)
    p = float(res.pvalue)
    lo, hi = _effect_interval(t, df, nc_scale, alpha)
    if test != "paired":  # the interval of d, corrected like g
        j = 1.0 - 3.0 / (4.0 * (len(x) + len(y) - 2) - 1.0)
        lo, hi = lo * j, hi * j
    return Comparison(
        test, len(x), len(y), float(np.mean(x)), float(np.mean(y)), t, df, p, int(p < alpha), effect, lo, hi
    )


def _welch_df(x: np.ndarray, y: np.ndarray) -> float:
    vx, vy = np.var(x, ddof=1) / len(x), np.var(y, ddof=1) / len(y)
    return float((vx + vy) ** 2 / (vx**2 / (len(x) - 1) + vy**2 / (len(y) - 1)))


def _effect_interval(t: float, df: float, scale: float, alpha: float) -> tuple[float, float]:
    """CI of the standardised effect: the noncentrality nc with P(T <= t | nc) = 1 - alpha/2 and
    alpha/2, divided by ``scale`` (nc = effect * scale)."""
    if not math.isfinite(t):
        return float("nan"), float("nan")

    def cdf(nc: float) -> float:
        value = float(stats.nct.cdf(t, df, nc))
        if math.isfinite(value):
            return value
        return 0.0 if nc > t else 1.0  # the far tails, where scipy's series gives up

    def bound(q: float) -> float:
        lo, hi = t - 1.0, t + 1.0
        while cdf(lo) - q < 0:
            lo -= 2.0 * (t - lo)
        while cdf(hi) - q > 0:
            hi += 2.0 * (hi - t)
        return float(optimize.brentq(lambda nc: cdf(nc) - q, lo, hi, xtol=1e-12)) / scale

    return bound(1.0 - alpha / 2.0), bound(alpha / 2.0)
