"""The sector of a human arm, eq. (3) of 001: alpha x^2 <= x F_h(x, t) <= beta x^2 on [x_min, x_max].

With F_h = K_h(x, sigma) x and K_h = b1 x^2 + b2 x + b3 + a sigma (eq. (2) of 001 in the Lur'e
form of Section 4), eq. (3) holds for x != 0 iff alpha <= K_h(x, sigma) <= beta, so the tightest
sector over x in [x_min, x_max] and sigma in [0, 1] is the range of the quadratic K_h (its end
points and, inside the range, its vertex -b2 / (2 b1)) widened by a sigma (K_h is linear in sigma).

A subject of a cohort (`study.subjects.SubjectParams`) is simulated with its quadratic clipped
to +/- ``stiffness_range_m`` (beyond it the stiffness stays at the edge value) and floored at
`study.subjects.arm.STIFFNESS_FLOOR_N_PER_M`; `subject_sector` applies the same two rules, so the
sector is that of the arm the simulation uses. For a cohort, `cohort_sectors` gives one sector
per sampled subject and two envelopes: of the sample (the smallest alpha and largest beta), and
of every subject the cohort can enrol (when the cohort bounds b1, b2, b3 and a: K_h is affine in
them, so its extremes over the box of their bounds are at the box's corners).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from study.stability.errors import StabilityDesignError
from study.subjects.arm import STIFFNESS_FLOOR_N_PER_M
from study.subjects.cohort import CohortSpec, sample_cohort
from study.subjects.params import AXES, SubjectParams
from study.subjects.stiffness_delay import StiffnessDelayModel


@dataclass(frozen=True)
class Sector:
    """The tightest sector (alpha, beta) of eq. (3) of 001 for one arm model.

    Attributes:
        alpha_n_per_m: Lower bound alpha = min K_h [N/m].
        beta_n_per_m: Upper bound beta = max K_h [N/m].
        x_min_m: Lower end of the range of x [m].
        x_max_m: Upper end of the range of x [m].
        alpha_at_x_m: x where K_h reaches alpha (at sigma = 0 when a >= 0) [m].
        beta_at_x_m: x where K_h reaches beta (at sigma = 1 when a >= 0) [m].
        delay_s: The arm's involuntary reaction delay tau [s] (NaN when not known); for an envelope
            the longest.
        delay_min_s: The shortest delay the sector stands for [s] (= delay_s for one arm); with
            delay_s the range to give `study.stability.circle.min_damping` as delay_min_s.
        label: Subject id, "arm", "sample envelope" or "cohort envelope".
    """

    alpha_n_per_m: float
    beta_n_per_m: float
    x_min_m: float
    x_max_m: float
    alpha_at_x_m: float
    beta_at_x_m: float
    delay_s: float = math.nan
    label: str = "arm"
    delay_min_s: float = math.nan

    def __post_init__(self) -> None:
        if math.isnan(self.delay_min_s) and not math.isnan(self.delay_s):
            object.__setattr__(self, "delay_min_s", self.delay_s)

    def as_dict(self) -> dict[str, Any]:
        """The fields as a JSON-ready dict (NaN as None)."""
        return {
            k: (None if isinstance(v, float) and math.isnan(v) else v)
            for k, v in dataclasses.asdict(self).items()
        }


def check_range(x_min_m: float, x_max_m: float) -> tuple[float, float]:
    """Validate x_min < 0 < x_max (eq. (3) of 001 asks the range to contain the equilibrium)."""
    lo, hi = float(x_min_m), float(x_max_m)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < 0.0 < hi):
        raise StabilityDesignError(
            f"range x_min = {lo!r}, x_max = {hi!r} m: need x_min < 0 < x_max", key="range"
        )
    return lo, hi


def arm_sector(
    model: StiffnessDelayModel,
    x_min_m: float,
    x_max_m: float,
    clip_m: float | None = None,
    floor_n_per_m: float | None = None,
    label: str = "arm",
) -> Sector:
    """Tightest (alpha, beta) of eq. (3) of 001 over x in [x_min, x_max], sigma in [0, 1].

    Args:
        model: b1, b2, b3, a (and tau) of eq. (2) of 001.
        x_min_m: Lower end of the range [m] (< 0).
        x_max_m: Upper end of the range [m] (> 0).
        clip_m: The quadratic is evaluated at x clipped to +/- clip_m (None: not clipped).
        floor_n_per_m: The postural stiffness is at least this (None: no floor).
        label: Name carried by the result.
    """
    lo, hi = check_range(x_min_m, x_max_m)
    if clip_m is not None:
        lo, hi = max(lo, -clip_m), min(hi, clip_m)
    xs = [lo, hi]
    b1, b2 = model.b1_n_per_m3, model.b2_n_per_m2
    if b1 != 0.0 and lo < -b2 / (2.0 * b1) < hi:
        xs.append(-b2 / (2.0 * b1))
    k = [model.stiffness(x) for x in xs]
    if floor_n_per_m is not None:
        k = [max(v, floor_n_per_m) for v in k]
    i_lo, i_hi = min(range(len(k)), key=k.__getitem__), max(range(len(k)), key=k.__getitem__)
    a_lo, a_hi = sorted((0.0, model.a_n_per_m))
    return Sector(
        alpha_n_per_m=k[i_lo] + a_lo,
        beta_n_per_m=k[i_hi] + a_hi,
        x_min_m=float(x_min_m),
        x_max_m=float(x_max_m),
        alpha_at_x_m=xs[i_lo],
        beta_at_x_m=xs[i_hi],
        delay_s=model.tau_s,
        label=label,
    )


def check_arm_sector(model: StiffnessDelayModel, sector: Sector) -> Sector:
    """``sector`` of ``model`` if it is a sector the circle criterion can use, 0 < alpha < beta.

    Raises:
        StabilityDesignError (key ``arm``): a < 0 (co-contraction can only add stiffness, eq. (2)
            of 001), alpha <= 0 (the stiffness K_h is not positive everywhere on the range), or
            alpha = beta (a constant stiffness: no sector of positive width).
    """
    allowed = (
        "allowed: a >= 0 and K_h(x, 0) = b1 x^2 + b2 x + b3 > 0 for every x of the range, "
        "not constant (0 < alpha < beta)"
    )
    if not model.a_n_per_m >= 0.0:
        raise StabilityDesignError(
            f"a = {model.a_n_per_m:g} N/m: co-contraction only adds stiffness; {allowed}", key="arm"
        )
    if not sector.alpha_n_per_m > 0.0:
        raise StabilityDesignError(
            f"K_h = b1 x^2 + b2 x + b3 falls to alpha = {sector.alpha_n_per_m:.4g} N/m at x = "
            f"{sector.alpha_at_x_m:.4g} m of the range [{sector.x_min_m:g}, {sector.x_max_m:g}] m; "
            f"{allowed}",
            key="arm",
        )
    if not sector.alpha_n_per_m < sector.beta_n_per_m:
        raise StabilityDesignError(
            f"alpha = beta = {sector.alpha_n_per_m:.4g} N/m (a constant stiffness); {allowed}", key="arm"
        )
    return sector


def subject_sector(params: SubjectParams, x_min_m: float, x_max_m: float, axis: str = "par") -> Sector:
    """The sector of one subject's arm along principal axis ``axis`` (par, lat, vert), with the
    clipping and floor the simulated arm uses; tau = the subject's involuntary delay."""
    return arm_sector(
        params.stiffness_delay_model(_axis(axis)),
        x_min_m,
        x_max_m,
        clip_m=params.stiffness_range_m,
        floor_n_per_m=STIFFNESS_FLOOR_N_PER_M,
        label=params.subject_id,
    )


def envelope(sectors: Sequence[Sector], label: str = "sample envelope") -> Sector:
    """The sector holding every one of ``sectors``: smallest alpha, largest beta, longest delay."""
    if not sectors:
        raise StabilityDesignError("no sectors to envelope", key="cohort")
    lo = min(sectors, key=lambda s: s.alpha_n_per_m)
    hi = max(sectors, key=lambda s: s.beta_n_per_m)
    delays = [s.delay_s for s in sectors if not math.isnan(s.delay_s)]
    shortest = [s.delay_min_s for s in sectors if not math.isnan(s.delay_min_s)]
    return Sector(
        lo.alpha_n_per_m,
        hi.beta_n_per_m,
        lo.x_min_m,
        lo.x_max_m,
        lo.alpha_at_x_m,
        hi.beta_at_x_m,
        max(delays) if delays else math.nan,
        label,
        min(shortest) if shortest else math.nan,
    )


@dataclass(frozen=True)
class CohortSectors:
    """Sectors of a cohort along one axis.

    Attributes:
        subjects: One sector per sampled subject.
        sample: Envelope of the sampled subjects.
        cohort: Envelope of every subject the cohort's bounds allow (None when b1, b2, b3, a or the
            delay are not all bounded in the cohort file).
        axis: Principal axis (par, lat, vert).
    """

    subjects: tuple[Sector, ...]
    sample: Sector
    cohort: Sector | None
    axis: str


def cohort_sectors(
    spec: CohortSpec, n: int, x_min_m: float, x_max_m: float, axis: str = "par"
) -> CohortSectors:
    """Per-subject sectors of ``n`` subjects drawn from ``spec`` and the two envelopes."""
    axis = _axis(axis)
    check_range(x_min_m, x_max_m)
    subjects = tuple(subject_sector(p, x_min_m, x_max_m, axis) for p in sample_cohort(spec, n))
    return CohortSectors(subjects, envelope(subjects), support_envelope(spec, x_min_m, x_max_m, axis), axis)


def support_envelope(spec: CohortSpec, x_min_m: float, x_max_m: float, axis: str = "par") -> Sector | None:
    """The sector of every subject ``spec`` can draw along ``axis``: K_h is affine in (b1, b2, b3,
    a), so over the box of their [low, high] bounds its extremes are at the 16 corners; the clip
    range at its upper bound (the widest domain); tau over its [low, high]. None if any is unbounded."""
    axis = _axis(axis)
    names = (
        f"k_{axis}_b1_n_per_m3",
        f"k_{axis}_b2_n_per_m2",
        f"k_{axis}_b3_n_per_m",
        f"kcont_{axis}_n_per_m",
    )
    bounds = [_bounds(spec, name) for name in (*names, "stiffness_range_m", "involuntary_delay_s")]
    if any(b is None for b in bounds):
        return None
    box = [b for b in bounds[:4] if b is not None]
    clip_bounds, tau_bounds = (b for b in bounds[4:] if b is not None)
    corners = [
        arm_sector(
            StiffnessDelayModel(b1, b2, b3, a, tau_bounds[1]),
            x_min_m,
            x_max_m,
            clip_bounds[1],
            STIFFNESS_FLOOR_N_PER_M,
        )
        for b1, b2, b3, a in itertools.product(*box)
    ]
    return dataclasses.replace(envelope(corners, "cohort envelope"), delay_min_s=tau_bounds[0])


def _bounds(spec: CohortSpec, name: str) -> tuple[float, float] | None:
    d = spec.distribution(name)
    if d is None:
        v = float(getattr(SubjectParams(), name))
        return v, v
    if d.kind == "fixed":
        return d.arg("value"), d.arg("value")
    lo, hi = d.arg("low", -math.inf), d.arg("high", math.inf)
    if d.kind == "lognormal" and not math.isfinite(lo):
        lo = 0.0
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else None


def _axis(axis: str) -> str:
    if axis not in AXES:
        raise StabilityDesignError(f"axis = {axis!r} is not one of: {', '.join(AXES)}", key="axis")
    return axis
