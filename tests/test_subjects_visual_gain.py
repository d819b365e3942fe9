"""The visual gain a subject adapts to the tool it guides (study.subjects.visual_gain).

References: the stability limit g tau = pi / 2 of the delayed integrator g e^(-s tau) / s
(its phase reaches -180 deg at w = pi / (2 tau), where |L| = g / w), the closed-loop poles
computed by python-control from a Pade approximation of the delays (not by a frequency sweep),
and the sensitivity peak found by scipy's bounded minimisation.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from study.subjects.params import SubjectParams
from study.subjects.visual_gain import GuidedAxis, adapted_visual_gain, tool_following, visual_loop

# an arm so stiff and a tool so light that the tool follows the target: Y_c = 1 up to 100 rad/s
RIGID = GuidedAxis(
    tool_mass_kg=1e-3, tool_damping_ns_per_m=1e3, arm_stiffness_n_per_m=1e9, arm_damping_ns_per_m=0.0
)
TAU_S = 0.2


def _rigid_subject(gain_per_s: float) -> SubjectParams:
    return SubjectParams(
        visual_gain_per_s=gain_per_s, voluntary_delay_s=TAU_S, reflex_fraction=0.0, hand_mass_kg=1e-3
    )


def test_rigid_tool_follows_the_target() -> None:
    w = np.geomspace(0.01, 100.0, 50)
    assert tool_following(RIGID, _rigid_subject(1.0), w) == pytest.approx(np.ones(50), abs=1e-3)


def test_without_margin_the_gain_reaches_the_delayed_integrators_stability_limit() -> None:
    limit = math.pi / (2 * TAU_S)  # 7.85 1/s
    g = adapted_visual_gain(_rigid_subject(10.0), [RIGID], max_sensitivity=1e4)
    assert limit * 0.97 < g <= limit  # the search steps are 10 / 200 = 0.05 1/s


def test_sensitivity_peak_of_two_matches_scipy() -> None:
    # reference: the g at which min_w |1 + g e^(-jw tau) / (jw)| = 1/2, by scipy on the analytic L
    def margin(g: float) -> float:
        res = minimize_scalar(
            lambda w: abs(1 + g * np.exp(-1j * w * TAU_S) / (1j * w)), bounds=(0.1, 20.0), method="bounded"
        )
        return float(res.fun)

    gains = np.linspace(0.05, 7.0, 140)
    g_ref = gains[np.flatnonzero(np.array([margin(g) for g in gains]) < 0.5)[0] - 1]
    g = adapted_visual_gain(_rigid_subject(10.0), [RIGID])
    assert g == pytest.approx(g_ref, abs=0.06)


def test_gain_never_exceeds_the_subjects_own() -> None:
    assert adapted_visual_gain(_rigid_subject(1.0), [RIGID]) == 1.0  # g tau = 0.2: ample margin
    assert adapted_visual_gain(_rigid_subject(0.0), [RIGID]) == 0.0


def _closed_loop_poles(axis: GuidedAxis, p: SubjectParams, g: float) -> np.ndarray:
    s = ct.tf("s")
    reflex = ct.tf(*ct.pade(p.involuntary_delay_s, 6))
    seen = ct.tf(*ct.pade(p.voluntary_delay_s, 6))
    K, rho = axis.arm_stiffness_n_per_m, p.reflex_fraction
    elastic = K * (1 - rho) + K * rho * reflex
    m = axis.tool_mass_kg + p.hand_mass_kg
    b = axis.tool_damping_ns_per_m + axis.arm_damping_ns_per_m
    follow = elastic / (m * s**2 + b * s + elastic)
    return np.asarray(ct.poles(ct.feedback(g * seen * follow / s, 1)))


def test_p234_m25_subject_is_unstable_with_its_own_gain_and_stable_with_the_adapted_one() -> None:
    # subject B01 of the default guidance cohort across P2-P3-P4 (along x) at P3: 001 Table 6
    # gives D_x = 72 N s/m at M = 25 kg; the arm's K_xx = 252 N/m, D_xx = 1.95 sqrt(K)
    p = SubjectParams(
        visual_gain_per_s=2.2, voluntary_delay_s=0.196, involuntary_delay_s=0.122, reflex_fraction=0.667,
        hand_mass_kg=1.47,
    )  # fmt: skip
    axis = GuidedAxis(25.0, 72.0, 252.0, 1.95 * math.sqrt(252.0))
    assert np.max(_closed_loop_poles(axis, p, 2.2).real) > 0.0  # the 0.4 Hz oscillation of the trials
    g = adapted_visual_gain(p, [axis])
    assert 0.3 < g < 2.2
    assert np.max(_closed_loop_poles(axis, p, g).real) < 0.0
    w = np.geomspace(0.01, 100.0, 20000)
    assert np.abs(1 + visual_loop(axis, p, g, w)).min() >= 0.5 - 1e-3  # the sensitivity peak <= 2


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="at least one"):
        adapted_visual_gain(_rigid_subject(1.0), [])
    with pytest.raises(ValueError, match="max_sensitivity"):
        adapted_visual_gain(_rigid_subject(1.0), [RIGID], max_sensitivity=1.0)
