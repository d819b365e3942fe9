"""The minimum admittance damping by the circle criterion of 001 Section 4 (Fig. 5).

The criterion at one damping is `study.stability.criterion` (disk margin, Z_T's stability). The
minimum damping is the smallest D above which both conditions hold. Between two dampings where
the plot stays outside the disk, the stability of Z_T cannot change (a change would need the plot
to pass through -1/alpha, which is on the disk), so the search (`admissible_dampings`) is: a
logarithmic scan of D for the first admissible damping, then the tangency of 001 Fig. 5(d) solved
as f = 0, df/d omega = 0 (`scipy.optimize.root`), or `scipy.optimize.brentq` on
h(D) = min_omega f(omega, D), the inner minimum located on `omega_grid` and refined by
`scipy.optimize.minimize_scalar`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from study.stability.criterion import (
    CircleCheck,
    check_sector,
    circle_check,
    closest_approach,
    disk,
    disk_margin,
    encirclements,
    linear_part,
    margin,
    nyquist_unstable_poles,
    worst_delay_point,
    z_t_stable,
)
from study.stability.errors import StabilityDesignError
from study.stability.grid import omega_grid
from study.stability.loop import LinearPart

__all__ = [
    "FIG5_CASE",
    "CircleCheck",
    "DampingRange",
    "MinDamping",
    "admissible_dampings",
    "check_sector",
    "circle_check",
    "closest_approach",
    "damping_scale_ns_per_m",
    "disk",
    "disk_margin",
    "encirclements",
    "fig5_min_damping",
    "linear_part",
    "margin",
    "min_damping",
    "minimum_damping",
    "nyquist_unstable_poles",
    "z_t_stable",
]

SCAN_POINTS_PER_DECADE = 4
_REL_TOL = 1e-9


@dataclass(frozen=True)
class MinDamping:
    """The minimum admittance damping of 001 Section 4 for one direction.

    Attributes:
        min_damping_ns_per_m: Smallest D [N s/m] for which Z_T is strictly positive real.
        tangency_frequency_rad_s: omega [rad/s] where the Nyquist plot of G touches the disk at D.
        tangency_point_re: Re G(j omega) at the tangency [m/N].
        tangency_point_im: Im G(j omega) at the tangency [m/N].
        delay: Delay model used ("pade1", ..., "exact").
        mass_kg: Virtual mass M [kg].
        delay_s: Reaction delay tau [s].
        alpha_n_per_m: Lower sector bound alpha [N/m].
        beta_n_per_m: Upper sector bound beta [N/m].
        robot_mass_kg: Robot equivalent mass M_r [kg] (None: rigid robot).
        robot_stiffness_n_per_m: Robot equivalent stiffness K_r [N/m] (None: rigid robot).
        max_damping_ns_per_m: Largest admissible D above the minimum [N s/m], None when every
            damping above it is admissible (see `DampingRange`).
        delay_min_s: Shortest delay of the range the damping holds for [s] (None: delay_s only).
    """

    min_damping_ns_per_m: float
    tangency_frequency_rad_s: float
    tangency_point_re: float
    tangency_point_im: float
    delay: str
    mass_kg: float
    delay_s: float
    alpha_n_per_m: float
    beta_n_per_m: float
    robot_mass_kg: float | None = None
    robot_stiffness_n_per_m: float | None = None
    max_damping_ns_per_m: float | None = None
    delay_min_s: float | None = None

    def as_dict(self) -> dict[str, Any]:
        """The fields as a JSON-ready dict."""
        return dataclasses.asdict(self)


def damping_scale_ns_per_m(loop: LinearPart, sector: tuple[float, float]) -> float:
    """A damping of the loop's order: 2 sqrt(M beta) + (alpha + beta) tau (critical damping of the
    virtual mass on the stiffest arm, plus what the delay adds)."""
    return 2.0 * math.sqrt(loop.mass_kg * sector[1]) + (sector[0] + sector[1]) * loop.delay.delay_s


@dataclass(frozen=True)
class DampingRange:
    """The dampings for which Z_T is strictly positive real (one interval, found by a scan).

    Attributes:
        low_ns_per_m: Smallest such D [N s/m] (the minimum damping).
        low_frequency_rad_s: omega [rad/s] where the plot touches the disk at ``low``.
        high_ns_per_m: Largest such D [N s/m], or None when every scanned damping above ``low`` is
            admissible (with a flexible robot a large D pins the virtual mass, and the robot's
            undamped mode M_r, K_r alone meets the delayed arm).
        high_frequency_rad_s: omega [rad/s] of the tangency at ``high`` (None with it).
    """

    low_ns_per_m: float
    low_frequency_rad_s: float
    high_ns_per_m: float | None = None
    high_frequency_rad_s: float | None = None


def admissible_dampings(loop: LinearPart, sector: tuple[float, float]) -> DampingRange:
    """The lowest interval of D where Z_T is strictly positive real, for ``loop`` and (alpha, beta).

    1. Scan D logarithmically (`SCAN_POINTS_PER_DECADE`, 1e-4 to 1e2 times
       `damping_scale_ns_per_m`) on one `omega_grid` serving all scanned dampings: disk margin and
       Nyquist encirclements of -1/alpha. The first admissible damping and the one before bracket
       D_min; the first inadmissible one after it (if any) brackets D_max.
    2. In a bracket, solve the tangency f = 0, df/d omega = 0 for (omega, D) with
       `scipy.optimize.root`, from the closest approach at the inadmissible end.
    3. Accept it if it lies in the bracket and the refined global minimum of f at D is zero (no
       other part of the plot inside the disk); otherwise `scipy.optimize.brentq` on
       h(D) = min_omega f. Z_T must be stable on the admissible side (else bisect the criterion).

    Raises:
        StabilityDesignError: No scanned damping is admissible, or the lowest one already is.
    """
    sector = check_sector(*sector)
    scale = damping_scale_ns_per_m(loop, sector)
    ds = scale * np.logspace(-4.0, 2.0, 6 * SCAN_POINTS_PER_DECADE + 1)
    w = omega_grid(loop, [float(d) for d in ds], sector)
    g = loop.response(w[None, :], ds[:, None])
    f = margin(loop, w[None, :], ds[:, None], sector) if loop.delay.uncertain else disk_margin(g, *sector)
    least = f.min(axis=1)
    unencircled = encirclements(g, sector[0]) == 0
    ok = (least > 0.0) & unencircled
    good = np.flatnonzero(ok)
    if good.size == 0:
        return _between_scan_points(loop, sector, ds, w, f, np.where(unencircled, least, -np.inf))
    j = int(good[0])
    if j == 0:
        raise StabilityDesignError(
            f"every damping down to {ds[0]:.3g} N s/m satisfies the circle criterion", key="sector"
        )

    def edge(i_out: int, i_in: int) -> tuple[float, float]:
        w_out = float(w[int(np.argmin(f[i_out]))])
        return _boundary(loop, sector, float(ds[i_out]), float(ds[i_in]), w_out, float(least[i_out]))

    low = edge(j - 1, j)
    after = np.flatnonzero(~ok[j:])
    if after.size == 0:
        return DampingRange(*low)
    k = j + int(after[0])
    return DampingRange(*low, *edge(k, k - 1))


def _between_scan_points(
    loop: LinearPart,
    sector: tuple[float, float],
    ds: NDArray[np.float64],
    w: NDArray[np.float64],
    f: NDArray[np.float64],
    least: NDArray[np.float64],
) -> DampingRange:
    """The admissible interval when it is narrower than the scan's step (with a soft robot it
    closes as K_r falls): the largest refined margin h(D) = min_omega f around the scanned damping
    closest to admissible (``least``: -inf where the plot encircles -1/alpha), by
    `scipy.optimize.minimize_scalar`; if positive with Z_T stable there, both ends are solved
    from it as in `admissible_dampings`.

    Raises:
        StabilityDesignError: No damping satisfies the criterion.
    """
    i = int(np.argmax(least))
    from scipy.optimize import minimize_scalar  # scipy.optimize: imported on use (startup)

    lo, hi = max(i - 1, 0), min(i + 1, ds.size - 1)
    if np.isfinite(least[i]) and lo < i < hi:
        r = minimize_scalar(
            lambda x: -closest_approach(loop, math.exp(x), sector)[0],
            bounds=(math.log(ds[lo]), math.log(ds[hi])),
            method="bounded",
            options={"xatol": 1e-6},
        )
        d_in = math.exp(float(r.x))
        if -float(r.fun) > 0.0 and z_t_stable(loop, d_in, sector[0]):

            def edge(i_out: int) -> tuple[float, float]:
                w_out = float(w[int(np.argmin(f[i_out]))])
                h_out = float(np.min(f[i_out]))
                return _boundary(loop, sector, float(ds[i_out]), d_in, w_out, h_out)

            return DampingRange(*edge(lo), *edge(hi))
    raise StabilityDesignError(
        f"no damping in {ds[0]:.3g}..{ds[-1]:.3g} N s/m satisfies the circle criterion", key="sector"
    )


def minimum_damping(loop: LinearPart, sector: tuple[float, float]) -> tuple[float, float]:
    """(D_min [N s/m], tangency omega [rad/s]): the low end of `admissible_dampings`."""
    r = admissible_dampings(loop, sector)
    return r.low_ns_per_m, r.low_frequency_rad_s


def _boundary(
    loop: LinearPart, sector: tuple[float, float], d_out: float, d_in: float, w_out: float, h_out: float
) -> tuple[float, float]:
    """(D, omega) of the transition between inadmissible ``d_out`` and admissible ``d_in``.

    The scan judged ``d_in`` on its shared grid; the refined closest approach may still find the
    plot inside the disk there (a shallow dip between grid points). Then the bracket moves on in
    the admissible direction, by `_BRACKET_STEP`, until the refined margin is positive."""
    d_out, d_in, w_out, h_out = _refined_bracket(loop, sector, d_out, d_in, w_out, h_out)
    if h_out > 0.0:  # unstable at d_out although outside the disk: the plot crossed it in between
        d_out, w_out = _inside_disk(loop, sector, d_out, d_in)
    found = None
    if d_out != d_in:
        if not loop.delay.uncertain:  # the worst-delay margin has kinks: no smooth tangency system
            found = _tangency(loop, sector, min(d_out, d_in), max(d_out, d_in), w_out)
        if found is None:
            h = lambda d: closest_approach(loop, d, sector)[0]  # noqa: E731
            from scipy.optimize import brentq

            d = float(brentq(h, d_out, d_in, xtol=_REL_TOL * max(d_out, d_in)))
            found = d, closest_approach(loop, d, sector)[1]
    inward = 1e-6 if d_in > d_out else -1e-6
    if found is None or not z_t_stable(loop, found[0] * (1.0 + inward), sector[0]):
        d = _bisect(lambda x: _feasible(loop, x, sector), d_out, d_in)
        found = d, closest_approach(loop, d, sector)[1]
    return found


_BRACKET_STEP = 1.25
"""Factor the admissible end of a bracket moves by when the refined margin is not positive there."""
_BRACKET_MOVES = 60


def _refined_bracket(
    loop: LinearPart, sector: tuple[float, float], d_out: float, d_in: float, w_out: float, h_out: float
) -> tuple[float, float, float, float]:
    """(d_out, d_in, omega at d_out, h at d_out) with the refined h(d_in) > 0 (see `_boundary`)."""
    step = _BRACKET_STEP if d_in > d_out else 1.0 / _BRACKET_STEP
    for _ in range(_BRACKET_MOVES):
        h_in, w_in = closest_approach(loop, d_in, sector)
        if h_in > 0.0:
            return d_out, d_in, w_out, h_out
        d_out, w_out, h_out = d_in, w_in, h_in
        d_in *= step
    raise StabilityDesignError(
        f"the refined search found the Nyquist plot inside the disk up to D = {d_in:.4g} N s/m",
        key="sector",
    )


def _inside_disk(
    loop: LinearPart, sector: tuple[float, float], d_out: float, d_in: float
) -> tuple[float, float]:
    """A damping between d_out and d_in whose plot enters the disk (h < 0) and its omega, found by
    minimising h(D) = min_omega f; (d_in, omega) when there is none (then feasibility is bisected)."""
    lo, hi = sorted((math.log(d_out), math.log(d_in)))
    from scipy.optimize import minimize_scalar

    r = minimize_scalar(
        lambda x: closest_approach(loop, math.exp(x), sector)[0],
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-6},
    )
    d = math.exp(float(r.x))
    h, w = closest_approach(loop, d, sector)
    return (d, w) if h < 0.0 else (d_in, w)


def _tangency(
    loop: LinearPart, sector: tuple[float, float], d_lo: float, d_hi: float, w0: float
) -> tuple[float, float] | None:
    """(D, omega) with f = 0 and omega df/d omega = 0 in log variables, or None if the solution is
    outside [d_lo, d_hi] or not the global closest approach."""
    a, b = sector

    def equations(x: NDArray[np.float64]) -> list[float]:
        wv, dv = math.exp(x[0]), math.exp(x[1])
        g = loop.response_at(wv, dv)
        dg = loop.response_derivative_at(wv, dv)
        f = 1.0 + (a + b) * g.real + a * b * abs(g) ** 2
        df = (a + b) * dg.real + 2.0 * a * b * (g.conjugate() * dg).real
        return [f, wv * df]

    from scipy.optimize import root

    sol = root(equations, [math.log(w0), 0.5 * math.log(d_lo * d_hi)], method="hybr", options={"xtol": 1e-12})
    if not sol.success:
        return None
    w, d = (math.exp(float(v)) for v in sol.x)
    if not d_lo * (1.0 - 1e-9) <= d <= d_hi * (1.0 + 1e-9):
        return None
    if closest_approach(loop, d, sector)[0] < -1e-9:
        return None
    return d, w


def min_damping(
    mass_kg: float,
    delay_s: float,
    alpha_n_per_m: float,
    beta_n_per_m: float,
    delay: str = "pade1",
    robot_mass_kg: float | None = None,
    robot_stiffness_n_per_m: float | None = None,
    delay_min_s: float | None = None,
) -> MinDamping:
    """Minimum admittance damping of 001 Section 4 (Fig. 5), rigid or with robot flexibility.

    With ``delay_min_s`` the damping holds for every delay in [delay_min_s, delay_s] (a cohort's
    reaction times): the disk condition for the worst delay at each frequency (`margin`), Z_T's
    stability at delay_s (it cannot change across the range while the plot avoids the disk). With a
    lightly damped robot mode this matters: the minimum for one delay depends on omega_r tau
    modulo 2 pi.

    Args:
        mass_kg: Virtual mass M of the admittance filter [kg].
        delay_s: Human reaction delay tau [s].
        alpha_n_per_m: Lower sector bound alpha of eq. (3) [N/m] (> 0).
        beta_n_per_m: Upper sector bound beta [N/m] (> alpha).
        delay: "pade1" (001's choice), "padeN" for N in 1..10, or "exact".
        robot_mass_kg: Robot equivalent end-effector mass M_r [kg] (with the stiffness, or None).
        robot_stiffness_n_per_m: Robot equivalent end-effector stiffness K_r [N/m].
        delay_min_s: Shortest delay of a range [s] (None: the delay is delay_s).

    Raises:
        StabilityDesignError: An input out of range (the message names it and what is allowed).
    """
    loop = linear_part(mass_kg, delay_s, delay, robot_mass_kg, robot_stiffness_n_per_m, delay_min_s)
    sector = check_sector(alpha_n_per_m, beta_n_per_m)
    found = admissible_dampings(loop, sector)
    d_min, w = found.low_ns_per_m, found.low_frequency_rad_s
    g = worst_delay_point(loop, w, d_min) if loop.delay.uncertain else loop.response_at(w, d_min)
    return MinDamping(
        min_damping_ns_per_m=d_min,
        tangency_frequency_rad_s=w,
        tangency_point_re=g.real,
        tangency_point_im=g.imag,
        delay=delay,
        mass_kg=float(mass_kg),
        delay_s=float(delay_s),
        alpha_n_per_m=sector[0],
        beta_n_per_m=sector[1],
        robot_mass_kg=None if robot_mass_kg is None else float(robot_mass_kg),
        robot_stiffness_n_per_m=None if robot_stiffness_n_per_m is None else float(robot_stiffness_n_per_m),
        max_damping_ns_per_m=found.high_ns_per_m,
        delay_min_s=None if delay_min_s is None else float(delay_min_s),
    )


FIG5_CASE = {"mass_kg": 2.0, "delay_s": 0.1, "alpha_n_per_m": 80.0, "beta_n_per_m": 300.0}
"""001 Fig. 5: virtual mass 2 kg, reaction delay 0.1 s, sector [80, 300] N/m (001 reads 32 N s/m)."""


def fig5_min_damping(delay: str = "pade1") -> MinDamping:
    """The minimum damping of 001 Fig. 5's case: the function `study bench` times (one search)."""
    return min_damping(**FIG5_CASE, delay=delay)


def _feasible(loop: LinearPart, damping_ns_per_m: float, sector: tuple[float, float]) -> bool:
    """Disk avoided on the grid and Z_T stable (the grid test only: used to bracket)."""
    w = omega_grid(loop, damping_ns_per_m, sector)
    if float(np.min(margin(loop, w, damping_ns_per_m, sector))) <= 0.0:
        return False
    return z_t_stable(loop, damping_ns_per_m, sector[0])


def _bisect(feasible: Any, d_out: float, d_in: float) -> float:
    """The admissible end of [d_out, d_in] shrunk to relative width `_REL_TOL` around the change."""
    while abs(d_in - d_out) > _REL_TOL * max(d_in, d_out):
        mid = 0.5 * (d_out + d_in)
        d_out, d_in = (d_out, mid) if feasible(mid) else (mid, d_in)
    return d_in
