"""Why no admittance damping satisfies the circle criterion (001 Section 4), and what would.

`study.stability.circle.admissible_dampings` raises when no damping makes Z_T strictly positive
real. With a flexible robot that is almost always the robot's doing: a large damping pins the
virtual mass M and leaves the two-mass mode M_r, K_r (001 Section 4, G_F) undamped against the
delayed arm, so the admissible interval [D_min, D_max] closes as K_r falls. `explain` says which
input is at fault by trying the same arm and delay on a rigid robot, and finds by bisection the
nearest change that opens the interval again: the smallest K_r (at the same M_r), and the
largest upper sector bound beta (at the same alpha).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from study.stability.circle import admissible_dampings, check_sector, linear_part
from study.stability.errors import StabilityDesignError

_REL_TOL = 1e-3
"""Relative width the bisections stop at."""
_MAX_STIFFNESS_N_PER_M = 1e12
"""Largest K_r tried (beyond it the robot is rigid for any arm)."""


@dataclass(frozen=True)
class Infeasibility:
    """What makes a minimum-damping problem infeasible and what would make it feasible.

    Attributes:
        cause: The input at fault: ``robot_stiffness_n_per_m`` (the robot is too soft; a rigid
            robot has a minimum damping) or ``sector`` (even a rigid robot has none).
        rigid_min_damping_ns_per_m: D_min of the same arm and delay on a rigid robot (None: none).
        min_robot_stiffness_n_per_m: Smallest K_r found with an admissible damping at the same
            M_r (None: not flexible, or none up to `_MAX_STIFFNESS_N_PER_M`).
        max_beta_n_per_m: Largest beta found with an admissible damping at the same alpha (None:
            not even just above alpha).
        robot_mass_kg, robot_stiffness_n_per_m, alpha_n_per_m, beta_n_per_m: The inputs.
    """

    cause: str
    rigid_min_damping_ns_per_m: float | None
    min_robot_stiffness_n_per_m: float | None
    max_beta_n_per_m: float | None
    robot_mass_kg: float | None
    robot_stiffness_n_per_m: float | None
    alpha_n_per_m: float
    beta_n_per_m: float

    def text(self) -> str:
        """One paragraph for the console: the cause, then the fixes."""
        fixes = []
        if self.min_robot_stiffness_n_per_m is not None:
            fixes.append(
                f"a robot stiffness K_r >= {self.min_robot_stiffness_n_per_m:.4g} N/m at M_r = "
                f"{self.robot_mass_kg:g} kg (--robot-stiffness-n-per-m)"
            )
        if self.max_beta_n_per_m is not None:
            fixes.append(
                f"an arm no stiffer than beta = {self.max_beta_n_per_m:.4g} N/m at alpha = "
                f"{self.alpha_n_per_m:g} N/m (--sector)"
            )
        fix = "; ".join(fixes) if fixes else "none found by changing K_r or beta alone"
        if self.cause == "robot_stiffness_n_per_m":
            head = (
                f"no damping satisfies the circle criterion: the robot is too soft (K_r = "
                f"{self.robot_stiffness_n_per_m:g} N/m, M_r = {self.robot_mass_kg:g} kg) for the arm "
                f"[{self.alpha_n_per_m:g}, {self.beta_n_per_m:g}] N/m; a rigid robot needs D >= "
                f"{self.rigid_min_damping_ns_per_m:.4g} N s/m, but with this K_r the dampings the arm "
                "needs leave the robot's own mode (M_r, K_r) too lightly damped: the admissible "
                "interval [D_min, D_max] is empty"
            )
        else:
            head = (
                f"no damping satisfies the circle criterion even on a rigid robot for the arm "
                f"[{self.alpha_n_per_m:g}, {self.beta_n_per_m:g}] N/m and this delay"
            )
        return f"{head}. What would make it feasible: {fix}"


def feasible(
    mass_kg: float,
    delay_s: float,
    alpha_n_per_m: float,
    beta_n_per_m: float,
    delay: str = "pade1",
    robot_mass_kg: float | None = None,
    robot_stiffness_n_per_m: float | None = None,
    delay_min_s: float | None = None,
) -> bool:
    """True when some damping makes Z_T strictly positive real (`admissible_dampings` succeeds)."""
    loop = linear_part(mass_kg, delay_s, delay, robot_mass_kg, robot_stiffness_n_per_m, delay_min_s)
    try:
        admissible_dampings(loop, check_sector(alpha_n_per_m, beta_n_per_m))
    except StabilityDesignError:
        return False
    return True


def _threshold(ok: Callable[[float], bool], bad: float, good: float) -> float:
    """The point between ``bad`` (not ok) and ``good`` (ok) where ``ok`` turns, to `_REL_TOL`
    (geometric bisection; returns the ok side)."""
    while abs(good - bad) > _REL_TOL * max(abs(good), abs(bad)):
        mid = math.sqrt(bad * good)
        if ok(mid):
            good = mid
        else:
            bad = mid
    return good


def explain(
    mass_kg: float,
    delay_s: float,
    alpha_n_per_m: float,
    beta_n_per_m: float,
    delay: str = "pade1",
    robot_mass_kg: float | None = None,
    robot_stiffness_n_per_m: float | None = None,
    delay_min_s: float | None = None,
) -> Infeasibility:
    """The cause of an infeasible minimum damping and the nearest K_r and beta that remove it.

    Call it when `study.stability.circle.min_damping` raised for a valid input (the arguments are
    those of `min_damping`). The thresholds are bisections of `feasible` from the given value to
    the first feasible one found by doubling K_r (up to `_MAX_STIFFNESS_N_PER_M`) or from just
    above alpha up to beta.
    """
    rigid = linear_part(mass_kg, delay_s, delay, None, None, delay_min_s)
    sector = check_sector(alpha_n_per_m, beta_n_per_m)
    try:
        rigid_d: float | None = admissible_dampings(rigid, sector).low_ns_per_m
    except StabilityDesignError:
        rigid_d = None

    def with_k(k: float) -> bool:
        return feasible(mass_kg, delay_s, alpha_n_per_m, beta_n_per_m, delay, robot_mass_kg, k, delay_min_s)

    def with_beta(b: float) -> bool:
        return feasible(
            mass_kg, delay_s, alpha_n_per_m, b, delay, robot_mass_kg, robot_stiffness_n_per_m, delay_min_s
        )

    k_min = None
    if robot_mass_kg is not None and robot_stiffness_n_per_m is not None:
        k = float(robot_stiffness_n_per_m)
        while k < _MAX_STIFFNESS_N_PER_M and not with_k(2.0 * k):
            k *= 2.0
        if k < _MAX_STIFFNESS_N_PER_M:
            k_min = _threshold(with_k, k, 2.0 * k)
    low = alpha_n_per_m * (1.0 + 10 * _REL_TOL)
    beta_max = _threshold(with_beta, beta_n_per_m, low) if low < beta_n_per_m and with_beta(low) else None
    cause = "robot_stiffness_n_per_m" if rigid_d is not None and robot_mass_kg is not None else "sector"
    return Infeasibility(
        cause=cause,
        rigid_min_damping_ns_per_m=rigid_d,
        min_robot_stiffness_n_per_m=k_min,
        max_beta_n_per_m=beta_max,
        robot_mass_kg=robot_mass_kg,
        robot_stiffness_n_per_m=robot_stiffness_n_per_m,
        alpha_n_per_m=float(alpha_n_per_m),
        beta_n_per_m=float(beta_n_per_m),
    )
