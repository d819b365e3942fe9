"""Human effort and stability under a force disturbance, 001 Section 5.4 (Table 7, Fig. 28).

The hand moves sinusoidally (amplitude ``amplitude_m`` along x at ``frequency_hz``, around the
start) and guides the Smart Six handle under the admittance filter 1 / (M s^2 + D s), for
dampings at fractions of a reference (conditions ``d100``, ``d75``, ... generated from
[disturbance]); after ``start_s`` a force of ``force_n`` along x acts on the handle for
``pulse_s`` (the environment, not the human). The human is the arm model of 001 Section 3 along
each base axis (`SinusoidalArm`):

    f_i = K_i(xi_i(t - tau), sigma) (x_t,i(t - tau) - x_i(t - tau)) + D_i (v_t,i - v_i),
    K_i(xi, sigma) = b1 xi^2 + b2 xi + b3 + a sigma   (eq. (2) of 001),  D_i = delta_i sqrt(K_i)

(the damping term only when `HAND_DAMPING`), with xi = x - x_0 (the Table 4 quadratics
re-centred on the start), the subject's principal axes par / lat / vert taken along base
x / y / z (the seated subject of 001 faces the robot along x), tau the involuntary delay.
sigma is the subject's base co-contraction.

Metrics (001 Table 7): F_max, the largest human force (the disturbance excluded), and W, the
positive work of the human (`study.tasks.metrics.work_done`), over the trial and before the
disturbance (``f_max_before_n``, ``work_before_j``); ``f_max_nominal_n`` and ``work_nominal_j``,
the effort of moving the admittance filter exactly along the hand's sinusoid (`nominal_effort`:
what 001 Table 7 prints, with its two columns swapped; docs/acceptance.md, "Disturbance and the
design"); the response to the disturbance
is scored by ``response_growth``, the ratio of the peak tool speed deviation from the hand
target's speed in the second over the first ``RESPONSE_WINDOW_S`` after the pulse (< 1: damped,
> 1: diverging, Fig. 28(d)).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.protocols.schema import Condition, ControllerSpec, DisturbanceSpec, condition_label
from study.robots.plant import Plant
from study.sim.sources import WrenchSource
from study.subjects.delay import DelayLine
from study.subjects.params import AXES, SubjectParams
from study.subjects.stiffness_delay import StiffnessDelayModel
from study.tasks.metrics import work_done
from study.tasks.registry import TaskKind, register
from study.tasks.task import TrialTask

if TYPE_CHECKING:
    from study.trial_spec import TrialSpec

FloatArray = NDArray[np.float64]

MOTION_AXIS = np.array([1.0, 0.0, 0.0])
"""Direction of the hand motion and of the disturbance (base frame)."""
HAND_DAMPING = False
"""Whether the arm adds its damping delta sqrt(K). False: eq. (2) of 001 alone, the worst case
the stability analysis of 001 Section 4 (and so the reference minimum damping) is made for; with
damping the simulated loop stays stable well below the reference (see the issue-3 report)."""
RESPONSE_WINDOW_S = 1.5
"""Length of each of the two windows after the disturbance compared by ``response_growth`` [s]."""


class SinusoidalArm(WrenchSource):
    """The arm of 001 Section 3 along x, y, z following a sinusoidal hand target.

    Args:
        models: Eq. (2) of 001 per base axis (coordinate from the start position).
        delta_sqrt_kg: Damping weights delta per axis (D = delta sqrt(K)); zeros: stiffness only.
        sigma: Co-contraction index in [0, 1].
        amplitude_m: Amplitude of the target along ``axis`` [m].
        frequency_hz: Frequency of the target [Hz].
        axis: Direction of the target motion (3,).
    """

    def __init__(
        self,
        models: tuple[StiffnessDelayModel, StiffnessDelayModel, StiffnessDelayModel],
        delta_sqrt_kg: FloatArray,
        sigma: float,
        amplitude_m: float,
        frequency_hz: float,
        axis: FloatArray = MOTION_AXIS,
    ) -> None:
        self.models = models
        self.delta = np.asarray(delta_sqrt_kg, dtype=float)
        self.sigma = sigma
        self.amplitude_m = amplitude_m
        self.w = 2.0 * math.pi * frequency_hz
        self.axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        self.reset(np.zeros(3), 1e-3)

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        self.x0 = np.asarray(x0, dtype=float).copy()
        self._delay = DelayLine(6, DelayLine.steps(self.models[0].tau_s, dt_s), np.zeros(6))

    def target(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """Hand target position and velocity, (3,) each."""
        a, w = self.amplitude_m, self.w
        return self.x0 + a * math.sin(w * t_s) * self.axis, a * w * math.cos(w * t_s) * self.axis

    def wrench(self, t_s: float, x: FloatArray, v: FloatArray) -> FloatArray:
        x_t, v_t = self.target(t_s)
        seen = self._delay.push(np.concatenate([x - self.x0, x_t - x]))
        k = np.array([m.stiffness(float(seen[i]), self.sigma) for i, m in enumerate(self.models)])
        k = np.maximum(k, 0.0)
        return k * seen[3:] + self.delta * np.sqrt(k) * (v_t - v)


def subject_arm(params: SubjectParams, d: DisturbanceSpec, damping: bool = HAND_DAMPING) -> SinusoidalArm:
    """The subject's eq. (2) models along its principal axes, laid on base x, y, z (with its
    damping weights delta when ``damping``)."""
    par, lat, vert = (params.stiffness_delay_model(a) for a in AXES)
    delta = np.array([getattr(params, f"delta_{a}_sqrt_kg") if damping else 0.0 for a in AXES])
    return SinusoidalArm((par, lat, vert), delta, params.cocontraction_base, d.amplitude_m, d.frequency_hz)


def nominal_effort(
    mass_kg: float, damping_ns_per_m: float, amplitude_m: float, frequency_hz: float, duration_s: float
) -> tuple[float, float]:
    """(F_max [N], W [J]) of the admittance filter M xdd + D xd = F moved exactly along the hand's
    x = A sin(w t) for t in [0, T]: F = M a + D v, so F_max = A w sqrt(D^2 + M^2 w^2) (T >= a
    quarter period) and W = int F v dt = M (v(T)^2 - v(0)^2) / 2 + D A^2 w^2 (T / 2 + sin(2 w T) / (4 w)).

    With M = 1 kg, A = 0.1 m, 0.25 Hz and T = 12 s this gives 001 Table 7 to the printed digit,
    F_max in its W column and W in its F_max column (6.445 N and 6.070 J at D = 41 N s/m).
    """
    w = 2.0 * math.pi * frequency_hz
    v0, v_end = amplitude_m * w, amplitude_m * w * math.cos(w * duration_s)
    f_max = amplitude_m * w * math.hypot(damping_ns_per_m, mass_kg * w)
    work = 0.5 * mass_kg * (v_end**2 - v0**2) + damping_ns_per_m * (amplitude_m * w) ** 2 * (
        duration_s / 2.0 + math.sin(2.0 * w * duration_s) / (4.0 * w)
    )
    return f_max, work


class DisturbanceTask(TrialTask):
    """Sinusoidal guidance with a force pulse on the handle (001 Section 5.4)."""

    def __init__(
        self,
        arm: SinusoidalArm,
        d: DisturbanceSpec,
        damping_ns_per_m: float,
        mass_kg: float = math.nan,
        duration_s: float = math.nan,
    ) -> None:
        super().__init__()
        self.source = arm
        self.d = d
        self.damping = damping_ns_per_m
        self.mass_kg = mass_kg
        self.duration_s = duration_s
        self._push = d.force_n * MOTION_AXIS
        self._zero = np.zeros(3)
        self._announced = False  # (the engine resets the source, not the task)

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        super().reset(x0, dt_s)
        self.event(0.0, "start", f"D {self.damping:g} N s/m")
        self._announced = False

    def environment(self, t_s: float, x: FloatArray, v: FloatArray) -> FloatArray:
        if self.d.start_s <= t_s < self.d.start_s + self.d.pulse_s:
            if not self._announced:
                self.event(t_s, "disturbance", f"{self.d.force_n:g} N for {self.d.pulse_s:g} s")
                self._announced = True
            return self._push
        return self._zero

    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        """F_max [N], W [J] (001 Table 7), the response growth and the peak deviation."""
        bad = next((e for e in self.events if e.name in ("unstable", "limit", "failed")), None)
        out: dict[str, float] = {"damping_ns_per_m": self.damping, "stable": float(bad is None)}
        out["f_max_nominal_n"], out["work_nominal_j"] = nominal_effort(
            self.mass_kg, self.damping, self.d.amplitude_m, self.d.frequency_hz, self.duration_s
        )
        if frame.empty:
            return out
        t = frame["t_s"].to_numpy()
        f = frame[["fx_n", "fy_n", "fz_n"]].to_numpy()
        v = frame[["vx_m_s", "vy_m_s", "vz_m_s"]].to_numpy()
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
        fn = np.linalg.norm(f, axis=1)
        out["f_max_n"] = float(fn.max())
        out["f_max_before_n"] = (
            float(fn[t < self.d.start_s].max()) if (t < self.d.start_s).any() else math.nan
        )
        out["work_before_j"] = work_done(f[t < self.d.start_s], v[t < self.d.start_s], dt)
        out["max_force_n"] = out["f_max_n"]
        out["mean_force_n"] = float(fn.mean())
        out["work_j"] = work_done(f, v, dt)
        arm = self.source
        assert isinstance(arm, SinusoidalArm)
        v_t = np.array([arm.target(float(s))[1] for s in t])
        dev = np.linalg.norm(v - v_t, axis=1)
        t1 = self.d.start_s + self.d.pulse_s
        first = dev[(t >= t1) & (t < t1 + RESPONSE_WINDOW_S)]
        second = dev[(t >= t1 + RESPONSE_WINDOW_S) & (t < t1 + 2 * RESPONSE_WINDOW_S)]
        out["peak_deviation_m_s"] = float(first.max()) if len(first) else math.nan
        full = len(second) and t[-1] >= t1 + 2 * RESPONSE_WINDOW_S - 2 * dt
        out["response_growth"] = float(second.max() / first.max()) if full and first.max() > 0 else math.nan
        return out


def build(spec: TrialSpec, plant: Plant, rng: np.random.Generator) -> DisturbanceTask:
    """The disturbance task of one damping condition."""
    c = spec.condition.controller
    if c.kind != "admittance":
        raise ValueError(f"the disturbance task needs controller.kind = 'admittance', got {c.kind!r}")
    d = spec.table("disturbance")
    arm = subject_arm(spec.subject or SubjectParams(), d)
    return DisturbanceTask(
        arm, d, float(c.damping_ns_per_m[0]), float(c.mass_kg[0]), spec.protocol.meta.duration_s
    )


def damping_fractions(base: ControllerSpec, dist: DisturbanceSpec) -> tuple[Condition, ...]:
    """The conditions of a disturbance file that lists none: one per damping fraction, named
    ``d<percent>``; damping = fraction x reference, or the fraction of the design minimum
    (``damping_fraction_of_minimum``) when there is no reference (001 Section 5.4)."""
    out = []
    for frac in dist.fractions:
        if dist.reference_damping_ns_per_m is None:
            spec = dataclasses.replace(base, damping_fraction_of_minimum=frac)
        else:
            d = frac * dist.reference_damping_ns_per_m
            spec = dataclasses.replace(base, damping_ns_per_m=(d, d, d))
        out.append(Condition(f"d{condition_label(100 * frac)}", spec))
    return tuple(out)


TASK = register(
    TaskKind(
        name="disturbance",
        build=build,
        description="the arm on the handle, a force pulse on the admittance at one damping (001 Section 5.4)",
        table="disturbance",
        spec_type=DisturbanceSpec,
        metrics=(
            "damping_ns_per_m", "stable", "f_max_nominal_n", "work_nominal_j", "f_max_n", "f_max_before_n",
            "work_before_j", "max_force_n", "mean_force_n", "work_j", "peak_deviation_m_s",
            "response_growth",
        ),  # fmt: skip
        events=("start", "disturbance"),
        analysis_plan="disturbance",
        report_sections=("table7", "fig28", "force_time"),
        report_default=("table7", "fig28"),
        conditions=damping_fractions,
        stability_design=True,
    )
)
