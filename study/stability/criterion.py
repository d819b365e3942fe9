"""The circle criterion of 001 Section 4 at one damping: the disk margin and the stability of Z_T.

With the arm in the sector alpha x^2 <= x F_h <= beta x^2 (eq. (3) of 001, 0 < alpha < beta) and
the linear part G(s) = e^(-s tau) G_F(s) (`study.stability.loop`), pole shifting gives
G_T = G / (1 + alpha G), and the loop is absolutely stable if

    Z_T(s) = 1 + (beta - alpha) G_T(s) = (1 + beta G(s)) / (1 + alpha G(s))

is strictly positive real: Z_T asymptotically stable, and Re Z_T(j omega) > 0 for all omega, i.e.
the Nyquist plot of G(j omega) outside the disk through -1/alpha and -1/beta. Writing g = G(j omega),

    Re Z_T = (1 + (alpha + beta) Re g + alpha beta |g|^2) / |1 + alpha g|^2,

so the disk condition is `disk_margin` f(omega, D) = 1 + (alpha + beta) Re g + alpha beta |g|^2 > 0
(f / (alpha beta) = |g - c|^2 - r^2 with c the disk's centre and r its radius).

Stability of Z_T (its poles are the closed loop of G with the linear gain alpha):
* Padé delay: the roots of den_F den_E + alpha num_F num_E, all in Re s < 0.
* exact delay: Z_T has no finite-dimensional form, so the Nyquist argument is used. G has no
  poles in Re s > 0 (the admittance's pole at s = 0 is indented on the right, where G ~ 1/(D s)
  stays in the right half-plane), so the closed loop with gain alpha has as many unstable poles
  as the clockwise encirclements of -1/alpha: twice the signed crossings of the real axis to the
  left of -1/alpha for omega > 0 (upward +1, downward -1). This is `z_t_stable`.

For a delay known only within [tau_min, tau], `margin` is the disk margin at the worst delay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from study.stability.delay import delay_model
from study.stability.errors import StabilityDesignError
from study.stability.grid import omega_grid
from study.stability.loop import LinearPart


@dataclass(frozen=True)
class CircleCheck:
    """The circle criterion at one damping.

    Attributes:
        damping_ns_per_m: D [N s/m].
        disk_margin: min over omega of f = 1 + (alpha + beta) Re G + alpha beta |G|^2 (> 0: outside).
        closest_frequency_rad_s: omega of that minimum [rad/s].
        z_t_stable: Z_T asymptotically stable (closed loop of G with gain alpha).
    """

    damping_ns_per_m: float
    disk_margin: float
    closest_frequency_rad_s: float
    z_t_stable: bool

    @property
    def spr(self) -> bool:
        """Z_T strictly positive real: the loop is absolutely stable in the sector."""
        return self.z_t_stable and self.disk_margin > 0.0


def disk(alpha_n_per_m: float, beta_n_per_m: float) -> tuple[float, float]:
    """(centre, radius) [m/N] of the disk through -1/alpha and -1/beta on the real axis."""
    a, b = 1.0 / alpha_n_per_m, 1.0 / beta_n_per_m
    return -(a + b) / 2.0, (a - b) / 2.0


def disk_margin(g: NDArray[np.complex128], alpha_n_per_m: float, beta_n_per_m: float) -> NDArray[np.float64]:
    """f = 1 + (alpha + beta) Re g + alpha beta |g|^2: > 0 iff g is outside the disk (f = alpha beta
    (|g - c|^2 - r^2)); f / |1 + alpha g|^2 = Re Z_T."""
    a, b = alpha_n_per_m, beta_n_per_m
    return 1.0 + (a + b) * g.real + a * b * (g.real**2 + g.imag**2)


def margin(
    loop: LinearPart,
    omega_rad_s: NDArray[np.float64],
    damping_ns_per_m: ArrayLike,
    sector: tuple[float, float],
) -> NDArray[np.float64]:
    """`disk_margin` of G(j omega; D), or, for a delay known only to lie in [tau_min, tau], its
    minimum over that range: at fixed omega the delay turns G_F(j omega) along an arc of phases
    [arg G_F + phi(omega tau), arg G_F + phi(omega tau_min)] (phi = `DelayModel.phase`), and
    f = 1 + (alpha + beta) |G_F| cos(theta) + alpha beta |G_F|^2 is least where cos is: -1 if the
    arc holds pi (mod 2 pi), else at the nearer end."""
    a, b = sector
    if not loop.delay.uncertain:
        return disk_margin(loop.response(omega_rad_s, damping_ns_per_m), a, b)
    gf = loop.admittance_response(omega_rad_s, damping_ns_per_m)
    mag, psi = np.abs(gf), np.angle(gf)
    w = np.asarray(omega_rad_s, dtype=float)
    lo = psi + loop.delay.phase(w * loop.delay.delay_s)
    hi = psi + loop.delay.phase(w * float(loop.delay.delay_min_s or 0.0))
    k = np.ceil((lo - np.pi) / (2.0 * np.pi))
    c = np.where(np.pi + 2.0 * np.pi * k <= hi, -1.0, np.minimum(np.cos(lo), np.cos(hi)))
    return np.asarray(1.0 + (a + b) * mag * c + a * b * mag * mag, dtype=float)


def linear_part(
    mass_kg: float,
    delay_s: float,
    delay: str = "pade1",
    robot_mass_kg: float | None = None,
    robot_stiffness_n_per_m: float | None = None,
    delay_min_s: float | None = None,
) -> LinearPart:
    """The `LinearPart` G of 001 Section 4 (validated inputs)."""
    return LinearPart(
        mass_kg, delay_model(delay, delay_s, delay_min_s), robot_mass_kg, robot_stiffness_n_per_m
    )


def check_sector(alpha_n_per_m: float, beta_n_per_m: float) -> tuple[float, float]:
    """Validate 0 < alpha < beta (finite), the sector the circle criterion needs here.

    alpha > 0 is needed: with alpha <= 0 the shifted G_T keeps the admittance's integrator.
    """
    a, b = float(alpha_n_per_m), float(beta_n_per_m)
    if not (math.isfinite(a) and math.isfinite(b) and 0.0 < a < b):
        raise StabilityDesignError(
            f"sector alpha = {a!r}, beta = {b!r} N/m: need 0 < alpha < beta (finite)", key="sector"
        )
    return a, b


def closest_approach(
    loop: LinearPart, damping_ns_per_m: float, sector: tuple[float, float]
) -> tuple[float, float]:
    """(min over omega of `disk_margin`, its omega [rad/s]) at damping D: the grid minimum and every
    local grid minimum close to it, refined by a bounded scalar minimiser."""
    a, b = sector
    w = omega_grid(loop, damping_ns_per_m, sector)
    from scipy.optimize import minimize_scalar  # scipy.optimize: imported on use (startup)

    f = margin(loop, w, damping_ns_per_m, sector)
    i_min = int(np.argmin(f))
    interior = np.flatnonzero((f[1:-1] <= f[:-2]) & (f[1:-1] <= f[2:])) + 1
    spread = max(abs(float(f[i_min])), 1e-3)
    candidates = [int(i) for i in interior if f[i] <= f[i_min] + spread] or [i_min]
    best_f, best_w = float(f[i_min]), float(w[i_min])
    for i in candidates:
        lo, hi = float(w[max(i - 1, 0)]), float(w[min(i + 1, w.size - 1)])
        r = minimize_scalar(
            (lambda x: _worst_margin_at(loop, x, damping_ns_per_m, a, b))
            if loop.delay.uncertain
            else (lambda x: _margin_at(loop.response_at(x, damping_ns_per_m), a, b)),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-10 * hi},
        )
        if r.fun < best_f:
            best_f, best_w = float(r.fun), float(r.x)
    return best_f, best_w


def z_t_stable(loop: LinearPart, damping_ns_per_m: float, alpha_n_per_m: float) -> bool:
    """Z_T asymptotically stable: roots for a Padé delay, the Nyquist argument for the exact one."""
    if not loop.delay.exact:
        return bool(np.all(loop.closed_loop_poles(damping_ns_per_m, alpha_n_per_m).real < 0.0))
    return nyquist_unstable_poles(loop, damping_ns_per_m, alpha_n_per_m) == 0


def nyquist_unstable_poles(loop: LinearPart, damping_ns_per_m: float, gain_n_per_m: float) -> int:
    """Closed-loop poles of 1 + k G in Re s > 0 by the Nyquist argument (G has none itself):
    2 x the signed crossings of the real axis left of -1/k, omega > 0 (upward counts +1)."""
    w = omega_grid(loop, damping_ns_per_m, (gain_n_per_m, gain_n_per_m))
    return int(encirclements(loop.response(w, damping_ns_per_m), gain_n_per_m))


def encirclements(g: NDArray[np.complex128], gain_n_per_m: float) -> NDArray[np.int64]:
    """Clockwise encirclements of -1/k by the Nyquist plot of G (both branches) from G(j omega)
    sampled along the last axis for omega > 0: 2 x (upward - downward crossings of the real axis
    left of -1/k). One count per row."""
    im, re = g.imag, g.real
    change = np.signbit(im[..., :-1]) != np.signbit(im[..., 1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(change, im[..., :-1] / (im[..., :-1] - im[..., 1:]), 0.0)
    re_cross = re[..., :-1] + t * (re[..., 1:] - re[..., :-1])
    left = change & (re_cross < -1.0 / gain_n_per_m)
    up = np.where(im[..., 1:] > im[..., :-1], 1, -1)
    return np.asarray(2 * np.sum(np.where(left, up, 0), axis=-1), dtype=np.int64)


def circle_check(loop: LinearPart, damping_ns_per_m: float, sector: tuple[float, float]) -> CircleCheck:
    """The circle criterion of 001 Section 4 at damping D."""
    margin, w = closest_approach(loop, damping_ns_per_m, sector)
    return CircleCheck(damping_ns_per_m, margin, w, z_t_stable(loop, damping_ns_per_m, sector[0]))


def worst_delay_point(loop: LinearPart, omega_rad_s: float, damping_ns_per_m: float) -> complex:
    """G(j omega) at the delay of the range that brings it closest to the disk (least cos theta)."""
    gf = loop.admittance_response_at(omega_rad_s, damping_ns_per_m)
    psi = math.atan2(gf.imag, gf.real)
    lo = psi + loop.delay.phase_at(omega_rad_s * loop.delay.delay_s)
    hi = psi + loop.delay.phase_at(omega_rad_s * float(loop.delay.delay_min_s or 0.0))
    k = math.ceil((lo - math.pi) / (2.0 * math.pi))
    theta = math.pi if math.pi + 2.0 * math.pi * k <= hi else (lo if math.cos(lo) < math.cos(hi) else hi)
    return abs(gf) * complex(math.cos(theta), math.sin(theta))


def _margin_at(g: complex, a: float, b: float) -> float:
    """`disk_margin` of one complex value."""
    return 1.0 + (a + b) * g.real + a * b * (g.real * g.real + g.imag * g.imag)


def _worst_margin_at(
    loop: LinearPart, omega_rad_s: float, damping_ns_per_m: float, a: float, b: float
) -> float:
    """`margin` over a delay range at one frequency (scalar arithmetic)."""
    g = worst_delay_point(loop, omega_rad_s, damping_ns_per_m)
    return _margin_at(g, a, b)
