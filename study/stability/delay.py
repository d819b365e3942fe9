"""The human reaction delay e^(-s tau) of 001 Section 4: exact, or a Padé approximation.

001 replaces the delay by its first-order Padé approximation (1 - s tau/2) / (1 + s tau/2) so
that the linear part of the Lur'e loop is finite dimensional (footnote 3 of 001 says higher
orders do not change the minimum damping). Here any order is available ("pade1", "pade3", ...,
coefficients from `control.pade`), and "exact" keeps e^(-j omega tau) in the frequency response.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from study.stability.errors import StabilityDesignError

ComplexArray = NDArray[np.complex128]

MAX_PADE_ORDER = 10
"""Highest Padé order accepted (beyond it the coefficients of `control.pade` lose accuracy)."""

DELAY_CHOICES = "pade1, pade2, ..., pade10, exact"
"""The allowed spellings of a delay model, for messages."""

_PADE = re.compile(r"pade(\d+)")


@dataclass(frozen=True)
class DelayModel:
    """The delay e^(-s tau) or its Padé approximation num(s) / den(s).

    Attributes:
        name: "exact" or "padeN".
        delay_s: tau [s].
        num: Padé numerator, descending powers of s (``(1.0,)`` for "exact").
        den: Padé denominator, descending powers of s (``(1.0,)`` for "exact").
        delay_min_s: When given, the delay is only known to lie in [delay_min_s, delay_s] [s]
            (a cohort's range of reaction times); `response` is at delay_s.
        unit_poles: Poles of the Padé approximation of e^(-s) (tau = 1), for `phase`.
    """

    name: str
    delay_s: float
    num: tuple[float, ...] = (1.0,)
    den: tuple[float, ...] = (1.0,)
    delay_min_s: float | None = None
    unit_poles: tuple[complex, ...] = ()

    @property
    def uncertain(self) -> bool:
        """True when the delay is a range [delay_min_s, delay_s] rather than one value."""
        return self.delay_min_s is not None and self.delay_min_s < self.delay_s

    def phase(self, omega_tau: ArrayLike) -> NDArray[np.float64]:
        """Continuous phase [rad] of E(j omega) as a function of x = omega tau: -x for the exact
        delay; for Padé, whose numerator is den(-s), -2 sum_i atan2(x - Im p_i, -Re p_i) over the
        poles p_i of the tau = 1 approximation. Decreasing in x, so in tau at fixed omega."""
        x = np.asarray(omega_tau, dtype=float)
        if self.exact:
            return -x
        out = np.zeros_like(x)
        for p in self.unit_poles:
            out -= 2.0 * np.arctan2(x - p.imag, -p.real)
        return out

    def phase_at(self, omega_tau: float) -> float:
        """`phase` at one value of omega tau (scalar arithmetic)."""
        if self.exact:
            return -omega_tau
        return -2.0 * sum(math.atan2(omega_tau - p.imag, -p.real) for p in self.unit_poles)

    @property
    def exact(self) -> bool:
        """True for the exact delay (no finite-dimensional model)."""
        return self.name == "exact"

    @property
    def order(self) -> int:
        """Padé order (0 for the exact delay)."""
        return len(self.den) - 1

    def response(self, s: ArrayLike) -> ComplexArray:
        """E(s): e^(-s tau) or num(s) / den(s) at complex ``s`` (any shape)."""
        z = np.asarray(s, dtype=complex)
        if self.exact:
            return np.asarray(np.exp(-z * self.delay_s), dtype=complex)
        return np.asarray(np.polyval(self.num, z) / np.polyval(self.den, z), dtype=complex)

    def derivative(self, s: ArrayLike) -> ComplexArray:
        """dE/ds at complex ``s``."""
        z = np.asarray(s, dtype=complex)
        if self.exact:
            return np.asarray(-self.delay_s * np.exp(-z * self.delay_s), dtype=complex)
        n, d = np.polyval(self.num, z), np.polyval(self.den, z)
        dn, dd = np.polyval(np.polyder(self.num), z), np.polyval(np.polyder(self.den), z)
        return np.asarray((dn * d - n * dd) / (d * d), dtype=complex)


def delay_model(name: str, delay_s: float, delay_min_s: float | None = None) -> DelayModel:
    """Parse ``name`` ("exact", "pade1", "padeN") into a `DelayModel` of delay ``delay_s`` [s]
    (or of a delay anywhere in [``delay_min_s``, ``delay_s``]).

    Raises:
        StabilityDesignError: Unknown name, order outside 1..`MAX_PADE_ORDER`, negative delay,
            delay_min_s outside [0, delay_s].
    """
    if not (np.isfinite(delay_s) and delay_s >= 0.0):
        raise StabilityDesignError(f"delay_s = {delay_s!r} must be a finite number >= 0 [s]", key="delay_s")
    lo = None if delay_min_s is None else float(delay_min_s)
    if lo is not None and not (np.isfinite(lo) and 0.0 <= lo <= delay_s):
        raise StabilityDesignError(
            f"delay_min_s = {delay_min_s!r} must lie in [0, delay_s = {delay_s!r}] [s]", key="delay_min_s"
        )
    if name == "exact":
        return DelayModel("exact", float(delay_s), delay_min_s=lo)
    m = _PADE.fullmatch(name)
    if m is None or not 1 <= int(m.group(1)) <= MAX_PADE_ORDER:
        raise StabilityDesignError(f"delay = {name!r} is not one of: {DELAY_CHOICES}", key="delay")
    import control  # here, not at import: python-control costs ~1 s of startup

    unit = tuple(complex(p) for p in np.roots(control.pade(1.0, int(m.group(1)))[1]))
    if delay_s == 0.0:
        return DelayModel(name, 0.0, delay_min_s=lo, unit_poles=unit)
    num, den = control.pade(float(delay_s), int(m.group(1)))
    return DelayModel(
        name, float(delay_s), tuple(float(c) for c in num), tuple(float(c) for c in den), lo, unit
    )
