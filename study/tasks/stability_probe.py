"""The stability-region experiment of 000 Section V: shake the tool, feel for vibrations.

Near q0 = [0 0 0 -90 0 -45 0] deg of the LWR4, with the isotropic impedance lambda = alpha
lambda_max(Lambda(q0)), D (one condition per (alpha, D) cell, generated from [stability_probe]),
an operator shakes the end effector "so as to produce large variations of the stiffness of the
human arm" (000 Section V). The shaking hand (`ShakingHand`):

* hand target x_t(t) = x_0 + A sin(2 pi f t) u, u the base-frame axis ``shake_axis`` (z, the
  vertical, by default: the most critical direction of 000 Section V, the lowest ratio of desired
  to apparent mass; x and y for the per-axis regions of 000 Fig. 9), A = ``shake_amplitude_m``,
  f = ``shake_frequency_hz``;
* co-contraction sigma(t) = (1 - cos(2 pi t / T)) / 2, sweeping 0 -> 1 -> 0 every
  T = ``cocontraction_period_s``, so the arm stiffness K_h(sigma) of 001 Section 3 (the subject's
  `ArmImpedance`) spans its whole range;
* force on the hand mass K_h (x_t - x_h) + D_h (v_t - v_h), the share ``reflex_fraction`` of the
  elastic term through the involuntary delay (eq. (2) of 001), the hand mass on the grip spring
  (as `study.subjects.subject.Subject` with ``hand="grip"``).

A cell is stable when the trial runs its duration (status ``completed``) and unstable when the
safety monitor stops it for vibration or growing oscillation (status ``unstable``); the metrics
add the peak vibration index and the high-frequency content of the tool velocity.

The desired mass is either isotropic, lambda = alpha lambda_max(Lambda(q0)) (conditions with
``mass_scale_alpha``, Section V), or any constant diagonal ``mass_kg`` (the per-axis regions of
Section VII-A, built by `study.stability.region`; ``alpha`` is then NaN in the metrics).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.protocols.schema import Condition, ControllerSpec, ProbeSpec, condition_label
from study.robots.plant import Plant
from study.sim.sources import WrenchSource
from study.subjects.arm import principal_frame
from study.subjects.delay import DelayLine
from study.subjects.params import SubjectParams
from study.tasks.registry import TaskKind, register
from study.tasks.task import TrialTask

if TYPE_CHECKING:
    from study.trial_spec import TrialSpec

FloatArray = NDArray[np.float64]

AXES: dict[str, int] = {"x": 0, "y": 1, "z": 2}
"""Index of each base-frame axis the hand may shake along (``stability_probe.shake_axis``)."""
SHAKE_DIRECTION = np.array([0.0, 0.0, 1.0])
"""Default direction of the shaking [unit vector, base frame]: vertical (000 Section V)."""
HIGH_BAND_HZ = 5.0
"""Tool motion above this frequency counts as vibration in `ProbeTask.metrics` [Hz]."""


def cocontraction(t_s: float, period_s: float) -> float:
    """sigma(t) = (1 - cos(2 pi t / T)) / 2: 0 -> 1 -> 0 once per period."""
    return 0.5 * (1.0 - math.cos(2.0 * math.pi * t_s / period_s))


class ShakingHand(WrenchSource):
    """An operator shaking the tool with a sweeping co-contraction (see the module docstring).

    Args:
        params: The subject (arm impedance, delays, hand mass, grip).
        probe: The [stability_probe] table (amplitude, frequency, co-contraction period).
        direction: Shaking direction (3,), unit.
    """

    def __init__(
        self, params: SubjectParams, probe: ProbeSpec, direction: FloatArray = SHAKE_DIRECTION
    ) -> None:
        self.params = params
        self.probe = probe
        self.u = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        self.arm = params.arm()
        self.reset(np.zeros(3), 1e-3)

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        p = self.params
        self.dt = dt_s
        self.x0 = np.asarray(x0, dtype=float).copy()
        self.shoulder = self.x0 + p.shoulder_offset_m
        self.R_ref = principal_frame(self.x0, self.shoulder)
        self.x_h, self.v_h = self.x0.copy(), np.zeros(3)
        self._reflex = DelayLine(3, DelayLine.steps(p.involuntary_delay_s, dt_s))
        self.sigma = 0.0
        self.K = np.zeros((3, 3))
        self.D = np.zeros((3, 3))

    def target(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        """Hand target position (3,) [m] and velocity (3,) [m/s]."""
        w = 2.0 * math.pi * self.probe.shake_frequency_hz
        a = self.probe.shake_amplitude_m
        return self.x0 + a * math.sin(w * t_s) * self.u, a * w * math.cos(w * t_s) * self.u

    def wrench(self, t_s: float, x: FloatArray, v: FloatArray) -> FloatArray:
        p, dt = self.params, self.dt
        self.sigma = cocontraction(t_s, self.probe.cocontraction_period_s)
        self.K, self.D, _ = self.arm.matrices(self.x_h, self.shoulder, self.R_ref, self.x0, self.sigma)
        x_t, v_t = self.target(t_s)
        elastic = self.K @ (x_t - self.x_h)
        rho = p.reflex_fraction
        f = (1.0 - rho) * elastic + rho * self._reflex.push(elastic) + self.D @ (v_t - self.v_h)
        grip = p.grip_stiffness_n_per_m * (self.x_h - x) + p.grip_damping_ns_per_m * (self.v_h - v)
        self.v_h += (dt / p.hand_mass_kg) * (f - grip)
        self.x_h += dt * self.v_h
        return grip


def high_band_rms(frame: pd.DataFrame, band_hz: float = HIGH_BAND_HZ) -> float:
    """RMS of the tool velocity above ``band_hz`` [m/s] (fourth-order Butterworth, zero phase)."""
    from scipy.signal import butter, sosfiltfilt

    t = frame["t_s"].to_numpy()
    v = frame[["vx_m_s", "vy_m_s", "vz_m_s"]].to_numpy()
    if len(t) < 64:
        return math.nan
    dt = float(np.median(np.diff(t)))
    sos = butter(4, band_hz * 2.0 * dt, btype="highpass", output="sos")
    hp = sosfiltfilt(sos, v, axis=0)
    return float(np.sqrt(np.mean(np.sum(hp**2, axis=1))))


class ProbeTask(TrialTask):
    """One cell of the stability grid: the shaking operator for the trial's duration."""

    def __init__(self, hand: ShakingHand, alpha: float, damping_ns_per_m: float, axis: str = "z") -> None:
        super().__init__()
        self.source = hand
        self.alpha = alpha
        self.damping = damping_ns_per_m
        self.axis = axis

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        super().reset(x0, dt_s)
        self.event(0.0, "start", f"alpha {self.alpha:g}, D {self.damping:g} N s/m, shaking along {self.axis}")

    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        """stable (1/0), when it went unstable, desired mass along the shaken axis, peak vibration
        index, vibration RMS, force."""
        bad = next((e for e in self.events if e.name in ("unstable", "limit", "failed")), None)
        out: dict[str, float] = {
            "alpha": self.alpha,
            "damping_ns_per_m": self.damping,
            "stable": 0.0 if bad is not None else 1.0,
            "unstable_t_s": bad.t_s if bad is not None else math.nan,
        }
        if frame.empty:
            return out
        f = np.linalg.norm(frame[["fx_n", "fy_n", "fz_n"]].to_numpy(), axis=1)
        out["mass_kg"] = float(frame[f"m{self.axis}_kg"].iloc[0])
        out["peak_vibration_index"] = float(frame["vibration_index"].max())
        out["vibration_rms_m_s"] = high_band_rms(frame)
        out["max_force_n"] = float(f.max())
        out["mean_force_n"] = float(f.mean())
        return out


def build(spec: TrialSpec, plant: Plant, rng: np.random.Generator) -> ProbeTask:
    """The probe task of one (alpha, D) cell, shaking along ``stability_probe.shake_axis``."""
    c = spec.condition.controller
    if c.kind != "impedance" or (c.mass_scale_alpha is None and c.mass_law != "constant"):
        raise ValueError(
            "the stability probe needs controller.kind = 'impedance' and conditions with "
            "mass_scale_alpha (generated from [stability_probe] when the file lists no conditions) "
            "or a constant mass_kg"
        )
    probe = spec.table("stability_probe")
    axis = probe.shake_axis
    u = np.zeros(3)
    u[AXES[axis]] = 1.0
    hand = ShakingHand(spec.subject or SubjectParams(), probe, u)
    alpha = math.nan if c.mass_scale_alpha is None else c.mass_scale_alpha
    return ProbeTask(hand, alpha, float(c.damping_ns_per_m[AXES[axis]]), axis)


def probe_grid(base: ControllerSpec, probe: ProbeSpec) -> tuple[Condition, ...]:
    """The conditions of a probe file that lists none: the grid alphas x dampings, named
    ``a<alpha>-d<D>`` (mass_scale_alpha and damping_ns_per_m set, 000 Section V)."""
    return tuple(
        Condition(
            f"a{condition_label(a)}-d{condition_label(d)}",
            dataclasses.replace(base, mass_scale_alpha=a, damping_ns_per_m=(d, d, d)),
        )
        for a in probe.alphas
        for d in probe.dampings_ns_per_m
    )


TASK = register(
    TaskKind(
        name="stability-probe",
        build=build,
        description="a co-contracting hand shakes the LWR4 impedance at one (alpha, D) cell (000 Section V)",
        table="stability_probe",
        spec_type=ProbeSpec,
        metrics=(
            "alpha", "damping_ns_per_m", "stable", "unstable_t_s", "mass_kg", "peak_vibration_index",
            "vibration_rms_m_s", "max_force_n", "mean_force_n",
        ),  # fmt: skip
        events=("start",),
        analysis_plan="stability-probe",
        report_sections=("probe_grid", "region", "force_time"),
        report_default=("probe_grid", "region"),
        conditions=probe_grid,
    )
)
