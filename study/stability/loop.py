"""The linear part of the Lur'e loop of 001 Fig. 3: admittance filter, robot flexibility, delay.

Rigid robot (001 Section 4): G(s) = e^(-s tau) / (M s^2 + D s).

Flexible robot (001 Section 4, second half): the admittance mass M with damping D drives, through
the robot's equivalent end-effector stiffness K_r, the equivalent mass M_r the hand holds:

    M x1'' + D x1' + K_r (x1 - x2) = 0,   M_r x2'' + K_r (x2 - x1) = -F_h,

    G_F(s) = (M s^2 + D s + K_r) / ((M s^2 + D s + K_r)(M_r s^2 + K_r) - K_r^2),

and G = G_F e^(-s tau). Both are affine in D in numerator and denominator,
G = (P0 + D P1) / (Q0 + D Q1) E(s), which is how they are stored: a damping sweep evaluates the
four polynomials once per frequency grid. The frequency response is evaluated with `numpy.polyval`
on the same coefficients python-control would hold (`transfer_functions` builds the
`control.TransferFunction` objects); building one TransferFunction costs more than the whole
frequency sweep of a minimum-damping search, which is why the search does not go through them.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from study.stability.delay import ComplexArray, DelayModel
from study.stability.errors import StabilityDesignError

if TYPE_CHECKING:  # python-control costs ~1 s of startup: imported where the objects are built
    import control

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LinearPart:
    """G(s; D) of 001 Section 4 for a given virtual mass, robot and delay; D is the free parameter.

    Attributes:
        mass_kg: Virtual (admittance) mass M [kg].
        delay: The reaction delay model.
        robot_mass_kg: Equivalent end-effector mass M_r [kg] (None: rigid robot).
        robot_stiffness_n_per_m: Equivalent end-effector stiffness K_r [N/m] (None: rigid robot).
    """

    mass_kg: float
    delay: DelayModel
    robot_mass_kg: float | None = None
    robot_stiffness_n_per_m: float | None = None

    def __post_init__(self) -> None:
        _positive("mass_kg", self.mass_kg)
        if (self.robot_mass_kg is None) != (self.robot_stiffness_n_per_m is None):
            raise StabilityDesignError(
                "robot flexibility needs both robot_mass_kg and robot_stiffness_n_per_m (or neither)",
                key="robot_mass_kg",
            )
        if self.robot_mass_kg is not None:
            _positive("robot_mass_kg", self.robot_mass_kg)
            _positive("robot_stiffness_n_per_m", float(self.robot_stiffness_n_per_m or 0.0))

    @property
    def flexible(self) -> bool:
        """True when the robot's equivalent mass and stiffness are part of the loop."""
        return self.robot_mass_kg is not None

    def polynomials(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(P0, P1, Q0, Q1), descending powers of s, with G_F = (P0 + D P1) / (Q0 + D Q1)."""
        return self._polynomials

    @cached_property
    def _polynomials(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        m = self.mass_kg
        if not self.flexible:
            return np.array([1.0]), np.array([0.0]), np.array([m, 0.0, 0.0]), np.array([1.0, 0.0])
        mr, k = float(self.robot_mass_kg or 0.0), float(self.robot_stiffness_n_per_m or 0.0)
        p0 = np.array([m, 0.0, k])
        q0 = np.asarray(np.polysub(np.polymul(p0, [mr, 0.0, k]), [k * k]), dtype=float)
        return p0, np.array([1.0, 0.0]), q0, np.array([mr, 0.0, k, 0.0])

    def admittance(self, damping_ns_per_m: float) -> tuple[FloatArray, FloatArray]:
        """(numerator, denominator) of G_F (rigid or flexible) at damping D, descending powers."""
        p0, p1, q0, q1 = self.polynomials()
        num = np.asarray(np.polyadd(p0, damping_ns_per_m * p1), dtype=float)
        return num, np.asarray(np.polyadd(q0, damping_ns_per_m * q1), dtype=float)

    def admittance_response(self, omega_rad_s: ArrayLike, damping_ns_per_m: ArrayLike) -> ComplexArray:
        """G_F(j omega; D) without the delay, broadcast like `response`."""
        s = 1j * np.asarray(omega_rad_s, dtype=float)
        d = np.asarray(damping_ns_per_m, dtype=float)
        p0, p1, q0, q1 = self.polynomials()
        num = np.polyval(p0, s) + d * np.polyval(p1, s)
        return np.asarray(num / (np.polyval(q0, s) + d * np.polyval(q1, s)), dtype=complex)

    def response(self, omega_rad_s: ArrayLike, damping_ns_per_m: ArrayLike) -> ComplexArray:
        """G(j omega; D), broadcast over ``omega`` and ``D`` (e.g. shapes (n,) and (m, 1))."""
        s = 1j * np.asarray(omega_rad_s, dtype=float)
        d = np.asarray(damping_ns_per_m, dtype=float)
        p0, p1, q0, q1 = self.polynomials()
        num = np.polyval(p0, s) + d * np.polyval(p1, s)
        den = np.polyval(q0, s) + d * np.polyval(q1, s)
        return num / den * self.delay.response(s)

    def admittance_response_at(self, omega_rad_s: float, damping_ns_per_m: float) -> complex:
        """G_F(j omega; D) at one frequency, without the delay."""
        s = 1j * omega_rad_s
        p0, p1, q0, q1 = self._coefficients
        num = _horner(p0, s) + damping_ns_per_m * _horner(p1, s)
        return num / (_horner(q0, s) + damping_ns_per_m * _horner(q1, s))

    def response_at(self, omega_rad_s: float, damping_ns_per_m: float) -> complex:
        """G(j omega; D) at one frequency (plain complex arithmetic: ~20 times faster than
        `response` on a scalar, which matters inside root finders)."""
        s = 1j * omega_rad_s
        p0, p1, q0, q1 = self._coefficients
        num = _horner(p0, s) + damping_ns_per_m * _horner(p1, s)
        den = _horner(q0, s) + damping_ns_per_m * _horner(q1, s)
        if self.delay.exact:
            return num / den * cmath.exp(-s * self.delay.delay_s)
        return num / den * _horner(self.delay.num, s) / _horner(self.delay.den, s)

    def response_derivative_at(self, omega_rad_s: float, damping_ns_per_m: float) -> complex:
        """dG(j omega; D) / d omega at one frequency (scalar form of `response_derivative`)."""
        s = 1j * omega_rad_s
        p0, p1, q0, q1 = self._coefficients
        dp0, dp1, dq0, dq1 = self._derivatives
        d = damping_ns_per_m
        n, q = _horner(p0, s) + d * _horner(p1, s), _horner(q0, s) + d * _horner(q1, s)
        dn, dq = _horner(dp0, s) + d * _horner(dp1, s), _horner(dq0, s) + d * _horner(dq1, s)
        if self.delay.exact:
            e = cmath.exp(-s * self.delay.delay_s)
            de = -self.delay.delay_s * e
        else:
            en, ed = _horner(self.delay.num, s), _horner(self.delay.den, s)
            den_n, den_d = self._delay_derivatives
            e = en / ed
            de = (_horner(den_n, s) * ed - en * _horner(den_d, s)) / (ed * ed)
        return 1j * ((dn * e + n * de) / q - n * e * dq / (q * q))

    @cached_property
    def _derivatives(self) -> tuple[tuple[float, ...], ...]:
        return tuple(tuple(float(c) for c in np.polyder(p)) or (0.0,) for p in self._polynomials)

    @cached_property
    def _delay_derivatives(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        d = self.delay
        return tuple(float(c) for c in np.polyder(d.num)) or (0.0,), tuple(
            float(c) for c in np.polyder(d.den)
        ) or (0.0,)

    @cached_property
    def _coefficients(self) -> tuple[tuple[float, ...], ...]:
        return tuple(tuple(float(c) for c in p) for p in self._polynomials)

    def response_derivative(self, omega_rad_s: ArrayLike, damping_ns_per_m: ArrayLike) -> ComplexArray:
        """dG(j omega; D) / d omega = j G'(j omega), same broadcasting as `response`."""
        s = 1j * np.asarray(omega_rad_s, dtype=float)
        d = np.asarray(damping_ns_per_m, dtype=float)
        p0, p1, q0, q1 = self.polynomials()
        n = np.polyval(p0, s) + d * np.polyval(p1, s)
        q = np.polyval(q0, s) + d * np.polyval(q1, s)
        dn = np.polyval(np.polyder(p0), s) + d * (np.polyval(np.polyder(p1), s) if p1.size > 1 else 0.0)
        dq = np.polyval(np.polyder(q0), s) + d * np.polyval(np.polyder(q1), s)
        e, de = self.delay.response(s), self.delay.derivative(s)
        return 1j * ((dn * e + n * de) / q - n * e * dq / (q * q))

    def closed_loop_poles(self, damping_ns_per_m: float, gain_n_per_m: float) -> ComplexArray:
        """Roots of 1 + k G(s) = 0 (Padé delay only): num_F(s) num_E(s) k + den_F(s) den_E(s).

        With k = alpha these are the poles of G_T and of Z_T; with k = beta the zeros of Z_T.

        Raises:
            StabilityDesignError: The exact delay (no finite-dimensional closed loop).
        """
        if self.delay.exact:
            raise StabilityDesignError("the exact delay has no finite set of closed-loop poles", key="delay")
        num, den = self.admittance(damping_ns_per_m)
        char = np.polyadd(np.polymul(den, self.delay.den), gain_n_per_m * np.polymul(num, self.delay.num))
        return np.roots(np.trim_zeros(char, "f")).astype(complex)

    def frequency_scales_rad_s(self, damping_ns_per_m: float, sector: tuple[float, float]) -> FloatArray:
        """The loop's characteristic frequencies [rad/s]: D/M, 1/tau, sqrt(alpha/M), sqrt(beta/M),
        and for a flexible robot sqrt(K_r/M_r), sqrt(K_r (1/M + 1/M_r)) and |poles| of G_F."""
        m = self.mass_kg
        w = [damping_ns_per_m / m, math.sqrt(sector[0] / m), math.sqrt(sector[1] / m)]
        if self.delay.delay_s > 0.0:
            w.append(1.0 / self.delay.delay_s)
        if self.flexible:
            mr, k = float(self.robot_mass_kg or 0.0), float(self.robot_stiffness_n_per_m or 0.0)
            w += [math.sqrt(k / mr), math.sqrt(k * (1.0 / m + 1.0 / mr))]
            w += [float(abs(p)) for p in self.poles(damping_ns_per_m)[0] if abs(p) > 0.0]
        return np.array([x for x in w if x > 0.0 and math.isfinite(x)])

    def poles(self, damping_ns_per_m: ArrayLike) -> ComplexArray:
        """Poles of G_F other than the integrator at s = 0, one row per damping in ``D``: -D/M for a
        rigid robot; for a flexible one the roots of M M_r s^3 + D M_r s^2 + K_r (M + M_r) s + D K_r,
        eigenvalues of the stacked companion matrices (one LAPACK call for a whole scan)."""
        d = np.atleast_1d(np.asarray(damping_ns_per_m, dtype=float))
        m = self.mass_kg
        if not self.flexible:
            return (-d / m)[:, None].astype(complex)
        mr, k = float(self.robot_mass_kg or 0.0), float(self.robot_stiffness_n_per_m or 0.0)
        lead = m * mr
        companion = np.zeros((d.size, 3, 3))
        companion[:, 0, 0] = -d * mr / lead
        companion[:, 0, 1] = -k * (m + mr) / lead
        companion[:, 0, 2] = -d * k / lead
        companion[:, 1, 0] = companion[:, 2, 1] = 1.0
        return np.linalg.eigvals(companion).astype(complex)

    def transfer_functions(
        self, damping_ns_per_m: float, alpha_n_per_m: float, beta_n_per_m: float
    ) -> tuple[control.TransferFunction, control.TransferFunction, control.TransferFunction]:
        """(G, G_T, Z_T) of 001 Section 4 as python-control objects (Padé delay only).

        G_T = G / (1 + alpha G) (pole shifting), Z_T = (1 + beta G) / (1 + alpha G).
        """
        if self.delay.exact:
            raise StabilityDesignError("the exact delay has no finite-dimensional G", key="delay")
        num = np.polymul(self.admittance(damping_ns_per_m)[0], self.delay.num)
        den = np.polymul(self.admittance(damping_ns_per_m)[1], self.delay.den)
        shifted_a = np.polyadd(den, alpha_n_per_m * num)
        shifted_b = np.polyadd(den, beta_n_per_m * num)
        import control

        return control.tf(num, den), control.tf(num, shifted_a), control.tf(shifted_b, shifted_a)


def _horner(coefficients: tuple[float, ...], s: complex) -> complex:
    acc = 0j
    for c in coefficients:
        acc = acc * s + c
    return acc


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise StabilityDesignError(f"{name} = {value!r} must be a finite number > 0", key=name)
