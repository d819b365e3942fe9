"""The gain of a subject's visual correction, adapted to the tool it guides (crossover model).

A subject corrects the cross-track error e it sees by an integral of it (`Subject`: gain
``visual_gain_per_s`` = g, seen through the voluntary delay tau_v), moving its hand target
across the path; the arm's spring then pulls the tool after the target. Across the path, along
a horizontal unit vector n, with the admittance 1 / (M s^2 + D s) of 001 Section 4 and the arm
of eq. (1)-(2) of 001 (stiffness K, the share rho of it through the involuntary delay tau_r,
damping D_h, hand mass m_h moving with the handle), the tool follows the target as

    Y_c(s) = K E(s) / ((M + m_h) s^2 + (D + D_h) s + K E(s)),   E(s) = 1 - rho + rho e^(-s tau_r)

and the visual loop is L(s) = g e^(-s tau_v) Y_c(s) / s.

An operator closing such a loop adapts its gain to the controlled element so that the loop
stays well damped (McRuer and Jex 1967, the crossover model: near crossover the open loop is
about w_c e^(-s tau) / s with a comfortable phase margin; w_c falls when the element lags).
A fixed integral gain of 1-3 1/s, right for a light tool, is not: against the 25-50 kg
virtual masses of 001 it crosses over near the resonance of the arm's spring with the tool
(0.1-0.6 Hz) and the loop oscillates across the path (`docs/acceptance.md`, Guidance).
Here the subject keeps the largest gain, up to its own ``visual_gain_per_s``, that is below
the loop's stability limit and for which |1 + L(jw)| >= 1 / MAX_SENSITIVITY at every frequency
on every direction it guides along (a sensitivity peak of at most 2: gain margin >= 2, phase
margin >= 29 deg; Astrom and Murray, Feedback Systems, Section 9.3). The arm-and-tool loop
itself (g = 0) must be stable, which the dampings of 001 Table 6 are designed to ensure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from study.subjects.params import SubjectParams

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

MAX_SENSITIVITY = 2.0
"""Largest sensitivity peak max |1 / (1 + L(jw))| the subject's visual loop is allowed."""

OMEGA_RAD_S = np.geomspace(1e-2, 1e2, 4000)
"""Frequencies of the check [rad/s] (|L| falls as 1 / w^3 above the arm's resonance)."""

GAIN_STEPS = 200
"""Gains tried between 0 and the subject's own (the first that fails ends the search)."""


@dataclass(frozen=True)
class GuidedAxis:
    """One horizontal direction across the path, as the visual loop sees it (SI units).

    Attributes:
        tool_mass_kg: Virtual mass M of the admittance filter along the direction.
        tool_damping_ns_per_m: Virtual damping D along the direction.
        arm_stiffness_n_per_m: Arm stiffness K along the direction, n^T K_h n.
        arm_damping_ns_per_m: Arm damping D_h along the direction, n^T D_h n.
    """

    tool_mass_kg: float
    tool_damping_ns_per_m: float
    arm_stiffness_n_per_m: float
    arm_damping_ns_per_m: float


def tool_following(axis: GuidedAxis, params: SubjectParams, omega_rad_s: FloatArray) -> ComplexArray:
    """Y_c(jw): the tool's response to the subject's hand target along ``axis`` (see module)."""
    s = 1j * np.asarray(omega_rad_s, dtype=float)
    rho = params.reflex_fraction
    elastic = axis.arm_stiffness_n_per_m * (1.0 - rho + rho * np.exp(-s * params.involuntary_delay_s))
    mass = axis.tool_mass_kg + params.hand_mass_kg
    damping = axis.tool_damping_ns_per_m + axis.arm_damping_ns_per_m
    return np.asarray(elastic / (mass * s**2 + damping * s + elastic))


def visual_loop(
    axis: GuidedAxis, params: SubjectParams, gain_per_s: float, omega_rad_s: FloatArray
) -> ComplexArray:
    """L(jw) = g e^(-jw tau_v) Y_c(jw) / (jw), the open visual-correction loop along ``axis``."""
    s = 1j * np.asarray(omega_rad_s, dtype=float)
    delay = np.exp(-s * params.voluntary_delay_s)
    return np.asarray(gain_per_s * delay * tool_following(axis, params, omega_rad_s) / s)


def stability_limit_per_s(axis: GuidedAxis, params: SubjectParams) -> float:
    """The gain [1/s] at which the visual loop along ``axis`` becomes unstable (inf: never).

    L = g L_1 with L_1 stable but for the integrator, so as g grows from 0 the first closed-loop
    pole reaches the imaginary axis where -1 / g meets L_1(jw): at the phase crossovers of L_1
    (L_1 real and negative), g_c = 1 / max |L_1| there (the gain margin of L_1)."""
    unit = visual_loop(axis, params, 1.0, OMEGA_RAD_S)
    im = unit.imag
    k = np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (unit.real[:-1] < 0.0))
    if k.size == 0:
        return float("inf")
    f = im[k] / (im[k] - im[k + 1])  # linear interpolation to Im L_1 = 0
    at_crossing = np.abs(unit.real[k] + f * (unit.real[k + 1] - unit.real[k]))
    return float(1.0 / at_crossing.max())


def adapted_visual_gain(
    params: SubjectParams, axes: Sequence[GuidedAxis], max_sensitivity: float = MAX_SENSITIVITY
) -> float:
    """The largest visual gain g <= ``params.visual_gain_per_s`` [1/s] below the stability
    limit of every axis (`stability_limit_per_s`) whose loop, and the loop of every smaller
    gain, keeps |1 + L(jw)| >= 1 / ``max_sensitivity`` along every axis (on a grid of
    `GAIN_STEPS` gains from 0).

    Raises:
        ValueError: no axis, or ``max_sensitivity`` <= 1.
    """
    if not axes:
        raise ValueError("adapted_visual_gain needs at least one guided axis")
    if max_sensitivity <= 1.0:
        raise ValueError(f"max_sensitivity must be > 1, got {max_sensitivity}")
    g_max = params.visual_gain_per_s
    if g_max <= 0.0:
        return 0.0
    gains = np.linspace(0.0, g_max, GAIN_STEPS + 1)[1:]  # (G,)
    ok = gains < min(stability_limit_per_s(a, params) for a in axes)
    for axis in axes:
        unit = visual_loop(axis, params, 1.0, OMEGA_RAD_S)  # (W,) L at g = 1 (L is linear in g)
        ok &= np.abs(1.0 + gains[:, None] * unit[None, :]).min(axis=1) >= 1.0 / max_sensitivity
    failing = np.flatnonzero(~ok)
    if failing.size == 0:
        return float(g_max)
    return float(gains[failing[0] - 1]) if failing[0] > 0 else 0.0
