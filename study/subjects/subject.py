"""A synthetic subject: voluntary guidance through the arm impedance of 001 onto the tool.

Each control period `Subject.wrench`:

0. optionally (``approach_clearance_m``, the writing task) first carries the tool from where it
   is to its start point, lifted ``approach_clearance_m`` above it (the pen clear of the paper):
   it lifts the tool to that height, then carries it across, two pieces planned like those of
   the path (same time law, peak speed, pace and delays; it waits at the top of the lift until
   it sees the tool there), ending when it sees the tool over the start point; it keeps the
   tool at that height by the visual correction along ``view_normal`` (the height it sees); there
   is no line to judge during
   the reach, so the error-driven parts below (visual correction, co-contraction above its base)
   stay idle; it then lowers the tool onto the start, and the path begins as without the option;
1. perceives the tool position, its own force and its plan through the voluntary delay (and,
   given ``start_when``, does not set off along the path before it sees the tool ready, e.g. the
   pen on the paper), and
   from the seen tool the two errors a writer sees: how far the pen is off the line under it
   (cross-track, the accuracy of 000) and how far it trails the plan along the path (lag);
2. slows its pace when the cross-track error or its force grows (`HandTargetGenerator`), waits
   at each corner until it sees the pen there (pushing it on by an integral of the seen gap,
   dropped when it goes on), at the end of the path pushes the pen on to the end point the same
   way, along the path (a writer closes the figure; friction would otherwise stall the pen
   millimetres short, where the arm's spring alone no longer moves it), and corrects its hand
   target across the path
   from the cross-track error (an integral visual correction, clamped; never along the path,
   so a correction built on one stroke does not push the pen past the next corner);
3. sets its co-contraction sigma from the cross-track error (or a schedule), low-passed and seen
   by the arm through the co-contraction delay;
4. applies the arm force K (x_t - x_h) + D (v_t - v_h), the share ``reflex_fraction`` of the
   elastic term through the involuntary delay (1: eq. (2) of 001, the whole stiffness delayed);
5. adds motor noise (std = cv |f| + a floor: signal-dependent plus a baseline, low-passed) and
   physiological tremor;
6. returns that force at the tool (``hand="payload"``, the hand mass then belongs to the plant's
   payload), or moves its hand mass with it and returns the grip force (``hand="grip"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from study.sim.sources import FloatArray, WrenchSource
from study.subjects.arm import principal_frame
from study.subjects.delay import DelayLine
from study.subjects.guidance import HandTargetGenerator
from study.subjects.params import SubjectParams
from study.subjects.path import Path, PolylinePath, as_path, off_path

HandMode = Literal["grip", "payload"]

LOOK_AHEAD_M = 0.002
"""How far ahead of the last foot point the cross-track projection also starts [m]."""

RESISTANCE_TIME_CONSTANT_S = 0.5
"""Memory of the felt resistance (the subject's internal model of the robot) [s]."""

RESISTANCE_SPEEDS_M_S = (0.02, 0.05, 0.1, 0.2, 0.3)
"""Speeds at which the subject's internal model holds the resistance of the tool [m/s]."""

RESISTANCE_MIN_SPEED_M_S = 0.02
"""Speed above which the subject judges the tool's resistance [m/s]."""

RESISTANCE_MAX_NS_PER_M = 200.0
"""Largest resistance the subject will believe [N s/m]."""

MAX_DWELL_S = 1.5
"""Longest a subject waits at a corner for the pen before it goes on anyway [s]."""

CLOSING_TOLERANCE_M = 0.001
"""How close along the path the subject must see the pen to the end of the path (the figure
closed: the line meets its start) before it stops pushing it on [m]."""


@dataclass(frozen=True)
class SubjectState:
    """What a subject is doing, for logging (base frame, SI).

    Attributes:
        s_m: Arc length of the planned target along the path.
        planned_m: Planned target on the path (3,).
        hand_target_m: Hand target = plan + visual correction (3,).
        hand_m: Hand position (3,) (the tool's in ``payload`` mode).
        sigma: Co-contraction index the arm sees (delayed) in [0, 1].
        stiffness_n_per_m: K_h (3, 3).
        damping_ns_per_m: D_h (3, 3).
        pace: Pace factor in (0, 1] (1: the plan's own speed).
        perceived_error_m: Distance of the seen (delayed) tool from the path, across it.
        force_n: Force applied at the tool (3,).
        finished: The target has reached the end of the path.
    """

    s_m: float
    planned_m: FloatArray
    hand_target_m: FloatArray
    hand_m: FloatArray
    sigma: float
    stiffness_n_per_m: FloatArray
    damping_ns_per_m: FloatArray
    pace: float
    perceived_error_m: float
    force_n: FloatArray
    finished: bool


class Subject(WrenchSource):
    """A subject guiding the tool along ``path`` (a `Path` or (n, 3) via points).

    Args:
        params: The subject's parameters.
        path: Task path, base frame; the trial should start with the tool at its start.
        rng: Source of every random draw (noise, tremor phase and direction).
        repetition: 0-based repetition of the task (training effect).
        law: Time law of the plan ("min_jerk" or "raised_cosine" of 000).
        via_s: Arc lengths where the subject comes to rest (default: the path's corners).
        shoulder_m: Shoulder position (3,) [m], base frame (default: the hand at reset plus the
            parameters' shoulder offset).
        hand: "grip" (hand mass on a grip spring) or "payload" (rigid grasp, no hand mass here).
        sigma_schedule: Optional sigma(t) in [0, 1] replacing the error-driven co-contraction.
        posture_period_s: How often K_h and D_h are re-evaluated for the current posture and
            sigma [s] (they change at the pace of the arm, not of the control loop).
        view_normal: Direction (3,) the subject does not judge errors along (the writing task:
            the vertical, the drawing is seen from above; None: errors are judged in 3-D).
        start_when: Optional test of the seen (delayed) tool position (3,): the plan stays at the
            path's start until it is True (the writing task: the pen seen on the paper; None: the
            plan starts at once).
        approach_clearance_m: None (default): the tool starts at the path's start. A height [m]:
            the subject first carries the tool from where it is at `reset` to this height above
            the path's start along ``view_normal`` (required), then lowers it there (`approaching`
            until then). No reach when the tool starts within ``corner_tolerance_m`` of the start
            in the view plane.
    """

    def __init__(
        self,
        params: SubjectParams,
        path: Path | ArrayLike,
        rng: np.random.Generator,
        repetition: int = 0,
        law: str = "min_jerk",
        via_s: Sequence[float] | None = None,
        shoulder_m: ArrayLike | None = None,
        hand: HandMode = "grip",
        sigma_schedule: Callable[[float], float] | None = None,
        posture_period_s: float = 0.005,
        view_normal: ArrayLike | None = None,
        start_when: Callable[[FloatArray], bool] | None = None,
        approach_clearance_m: float | None = None,
    ) -> None:
        if hand not in ("grip", "payload"):
            raise ValueError(f"hand must be one of: grip, payload (got {hand!r})")
        if approach_clearance_m is not None and (view_normal is None or not approach_clearance_m >= 0.0):
            raise ValueError("an approach needs view_normal (its 'up') and approach_clearance_m >= 0")
        self.params = params
        self.path = as_path(path)
        self.rng = rng
        self.repetition = repetition
        self.hand = hand
        self.sigma_schedule = sigma_schedule
        self.posture_period_s = posture_period_s
        self.start_when = start_when
        self.approach_clearance_m = approach_clearance_m
        self.law = law
        n = None if view_normal is None else np.asarray(view_normal, dtype=float)
        self._view_n = None if n is None else n / np.linalg.norm(n)
        self._shoulder_given = None if shoulder_m is None else np.asarray(shoulder_m, dtype=float)
        self.arm = params.arm()
        speed_factor, self.noise_factor = params.training_factors(repetition)
        self.peak_speed_m_s = params.preferred_peak_speed_m_s * speed_factor
        self.plan = HandTargetGenerator(
            self.path,
            self.peak_speed_m_s,
            law=law,
            power_law_gain_m23_s=params.power_law_gain_m23_s,
            pace_time_constant_s=params.pace_time_constant_s,
            via_s=via_s,
        )
        self.reset(self.path.point(0.0), 1e-3)

    # -- build -------------------------------------------------------------------------------
    def reset(self, x0: FloatArray, dt_s: float) -> None:
        p = self.params
        self.dt = dt_s
        x0 = np.asarray(x0, dtype=float).copy()
        self.p_ref = x0
        self.shoulder = x0 + p.shoulder_offset_m if self._shoulder_given is None else self._shoulder_given
        self.R_ref = self.arm_frame(x0)
        self.plan.reset()
        start = self.path.point(0.0)
        self.reach = self._reach_plan(x0, start)
        self.approaching = self.reach is not None
        self.approach_end_s = math.nan
        planned0 = x0 if self.reach is not None else start
        self._seen = DelayLine(
            13, DelayLine.steps(p.voluntary_delay_s, dt_s), np.r_[x0, np.zeros(3), planned0, 0.0, np.zeros(3)]
        )
        self.resistance_ns_per_m = np.zeros(len(RESISTANCE_SPEEDS_M_S))
        self._s_pen = 0.0
        self.lag_m = 0.0
        self._dwell_s = 0.0
        self.corner_push = np.zeros(3)
        self._reflex = DelayLine(3, DelayLine.steps(p.involuntary_delay_s, dt_s))
        self._sigma_delay = DelayLine(
            1, DelayLine.steps(p.cocontraction_delay_s, dt_s), np.array([p.cocontraction_base])
        )
        self._sigma_cmd = p.cocontraction_base
        self.sigma = p.cocontraction_base
        self.correction = np.zeros(3)
        self.planned, self.planned_v = planned0.copy(), np.zeros(3)
        self.target = planned0.copy()
        self.x_h, self.v_h = x0.copy(), np.zeros(3)
        self.force = np.zeros(3)
        self.K = np.zeros((3, 3))
        self.D = np.zeros((3, 3))
        self.perceived_error = 0.0
        self.noise = np.zeros(3)
        self._noise_a = dt_s / max(p.motor_noise_time_constant_s, dt_s)
        self._noise_b = math.sqrt(2.0 * self._noise_a - self._noise_a**2)  # unit stationary variance
        d = self.rng.normal(size=3)
        self._tremor_dir = d / np.linalg.norm(d)
        self._tremor_phase = float(self.rng.uniform(0.0, 2.0 * math.pi))
        self.completion_time_s = math.nan
        self.started = self.start_when is None
        self._posture_steps = max(1, int(round(self.posture_period_s / dt_s)))
        self._k = 0
        self._seen_in = np.zeros(13)

    def _reach_plan(self, x0: FloatArray, start: FloatArray) -> HandTargetGenerator | None:
        """The plan of the reach from ``x0`` to ``approach_clearance_m`` above ``start``: up to
        that height (none if ``x0`` is there already), then across, with the path's time law and
        peak speed; or None (no approach asked, or the tool already over the start within
        ``corner_tolerance_m``)."""
        if self.approach_clearance_m is None or self._view_n is None:
            return None
        gap = self._in_view(start - x0)
        if float(gap @ gap) < self.params.corner_tolerance_m**2:
            return None
        above = start + self.approach_clearance_m * self._view_n
        lift = float((above - x0) @ self._view_n)
        top = x0 + max(lift, 0.0) * self._view_n
        points = [x0, top, above] if lift > 1e-6 else [x0, above]
        self._carry_segment = len(points) - 2
        return HandTargetGenerator(
            PolylinePath(np.array(points)),
            self.peak_speed_m_s,
            law=self.law,
            pace_time_constant_s=self.params.pace_time_constant_s,
        )

    def arm_frame(self, hand_m: FloatArray) -> FloatArray:
        """Principal frame R (3, 3) of the stiffness ellipsoid with the hand at ``hand_m``."""
        return principal_frame(hand_m, self.shoulder)

    # -- run ---------------------------------------------------------------------------------
    def wrench(self, t_s: float, x: FloatArray, v: FloatArray) -> FloatArray:
        p, dt = self.params, self.dt
        buf = self._seen_in
        buf[0:3], buf[3:6], buf[6:9], buf[9] = x, self.force, self.planned, self.plan.s_m
        buf[10:13] = v
        seen = self._seen.push(buf)
        self._learn_resistance(seen[3:6], seen[10:13])
        e = self._reach_step(t_s, seen) if self.approaching else self._follow(t_s, seen)
        self.target = self.planned + self.correction + self.corner_push

        if self.sigma_schedule is not None:
            cmd = self.sigma_schedule(t_s)
        else:
            cmd = p.cocontraction_base + p.cocontraction_gain_per_m * e
        cmd = min(max(cmd, 0.0), 1.0)
        self._sigma_cmd += dt / (p.cocontraction_time_constant_s + dt) * (cmd - self._sigma_cmd)
        self.sigma = float(self._sigma_delay.push(np.array([self._sigma_cmd]))[0])

        hand = x if self.hand == "payload" else self.x_h
        hand_v = v if self.hand == "payload" else self.v_h
        if self._k % self._posture_steps == 0:
            self.K, self.D, _ = self.arm.matrices(hand, self.shoulder, self.R_ref, self.p_ref, self.sigma)
        self._k += 1
        elastic = self.K @ (self.target - hand)
        rho = p.reflex_fraction
        f = (1.0 - rho) * elastic + rho * self._reflex.push(elastic) + self.D @ (self.planned_v - hand_v)
        f += self.feedforward(self.planned_v)

        self.noise += self._noise_a * -self.noise + self._noise_b * self.rng.standard_normal(3)
        f_mag = math.sqrt(float(f @ f))
        self._tremor_phase += 2.0 * math.pi * p.tremor_frequency_hz * dt
        f += self.noise_factor * (p.motor_noise_cv * f_mag + p.motor_noise_floor_n) * self.noise
        f += (p.tremor_amplitude_n * math.sin(self._tremor_phase)) * self._tremor_dir

        if self.hand == "payload":
            self.x_h, self.v_h = x, v
            self.force = f
        else:
            grip = p.grip_stiffness_n_per_m * (self.x_h - x) + p.grip_damping_ns_per_m * (self.v_h - v)
            self.v_h += (dt / p.hand_mass_kg) * (f - grip)
            self.x_h += dt * self.v_h
            self.force = grip
        return self.force

    def _follow(self, t_s: float, seen: FloatArray) -> float:
        """Steps 1-2 along the path from what the subject sees (``seen``: the delayed tool
        position, force, plan point and arc length, tool velocity); sets the plan and the visual
        correction and returns the cross-track error it sees [m]."""
        p, dt = self.params, self.dt
        off = self._off_path(seen[0:3], float(seen[9]))
        e = math.sqrt(float(off @ off))
        self.perceived_error = e
        f_seen = math.sqrt(float(seen[3:6] @ seen[3:6]))
        over = f_seen / p.comfort_force_n
        slow = 1.0 / ((1.0 + (e / p.error_tolerance_m) ** 2) * (1.0 + over**4))
        to_plan = self._in_view(self.planned - seen[0:3])
        ready = float(to_plan @ to_plan) < p.corner_tolerance_m**2 or self._dwell_s >= MAX_DWELL_S
        if not self.started and self.start_when is not None:
            self.started = self.start_when(seen[0:3])
        if self.started:
            self.planned, self.planned_v = self.plan.step(dt, slow, ready)
        if self.plan.holding:  # push the pen on to the corner (past friction and a weak spring)
            self._dwell_s += dt
            self.corner_push += (dt * p.visual_gain_per_s) * to_plan
        elif self.plan.finished:
            self._close(to_plan)
        else:
            self._dwell_s = 0.0
            self.corner_push[:] = 0.0
        if self.plan.finished and math.isnan(self.completion_time_s):
            self.completion_time_s = t_s
        self.correction -= (dt * p.visual_gain_per_s) * off
        t_plan = self.path.tangent(self.plan.s_m)
        self.correction -= float(self.correction @ t_plan) * t_plan
        c = math.sqrt(float(self.correction @ self.correction))
        if c > p.max_correction_m:
            self.correction *= p.max_correction_m / c
        return e

    def _reach_step(self, t_s: float, seen: FloatArray) -> float:
        """Step 0: advance the reach to the start (its pace slowed only by the felt force, as on
        the path). At the top of the lift and at the end it waits until it sees the tool there
        within ``corner_tolerance_m`` (in 3-D at the top, in the view plane at the end) or for
        `MAX_DWELL_S`, pushing it on by the integral of the seen gap as at a corner; at the end the
        plan turns to the path's start, where the tool is lowered. The visual correction acts on
        the seen height only (the pen held clear of the paper against the arm's coupling of
        horizontal and vertical force) and is dropped at the end. Returns the error it judges
        across a path: none."""
        reach = self.reach
        assert reach is not None
        p, dt = self.params, self.dt
        over = math.sqrt(float(seen[3:6] @ seen[3:6])) / p.comfort_force_n
        to_plan = self.planned - seen[0:3]
        gap = to_plan if not reach.finished else self._in_view(to_plan)
        there = float(gap @ gap) < p.corner_tolerance_m**2
        ready = there or self._dwell_s >= MAX_DWELL_S
        self.planned, self.planned_v = reach.step(dt, 1.0 / (1.0 + over**4), ready)
        self.perceived_error = 0.0
        n = self._view_n
        assert n is not None
        if reach.segment == self._carry_segment:  # carrying across: hold the seen height
            self.correction += (dt * p.visual_gain_per_s * float(to_plan @ n)) * n
        c = math.sqrt(float(self.correction @ self.correction))
        if c > p.max_correction_m:
            self.correction *= p.max_correction_m / c
        if reach.holding or reach.finished:
            self._dwell_s += dt
            self.corner_push += (dt * p.visual_gain_per_s) * to_plan
        else:
            self._dwell_s = 0.0
            self.corner_push[:] = 0.0
        if reach.finished and ready:
            self.approaching = False
            self.approach_end_s = t_s
            self._dwell_s = 0.0
            self.corner_push[:] = 0.0
            self.correction[:] = 0.0
            self.planned, self.planned_v = self.path.point(0.0), np.zeros(3)
        return 0.0

    def _close(self, to_end: FloatArray) -> None:
        """After the plan's end: push the pen on to the end point along the path's last direction
        (the cross-track error stays the visual correction's), by the integral of the seen gap
        while it is more than `CLOSING_TOLERANCE_M`, at most ``max_correction_m``."""
        t = self.path.tangent(self.path.length)
        along = float(to_end @ t)
        if abs(along) > CLOSING_TOLERANCE_M:
            self.corner_push += (self.dt * self.params.visual_gain_per_s * along) * t
        c = math.sqrt(float(self.corner_push @ self.corner_push))
        if c > self.params.max_correction_m:
            self.corner_push *= self.params.max_correction_m / c

    def _off_path(self, x_seen: FloatArray, s_plan_m: float) -> FloatArray:
        """The seen pen's offset (3,) [m] from the path under it, across the path.

        The foot of the perpendicular is tracked by one projection step per control period from
        the last one, from `LOOK_AHEAD_M` further on and from the seen plan (past a corner the
        first one stalls), keeping the nearest foot, never ahead of the plan; ``lag_m`` is how
        far it trails the plan."""
        best, off = off_path(self.path, x_seen, self._s_pen, s_plan_m, LOOK_AHEAD_M, self._view_n)
        self._s_pen = best
        self.lag_m = s_plan_m - best
        return off

    def _learn_resistance(self, f_seen: FloatArray, v_seen: FloatArray) -> None:
        """Update the felt resistance of the tool, (f . v) / |v|^2 [N s/m], as a function of the
        speed (hat functions on `RESISTANCE_SPEEDS_M_S`, each low-passed over
        `RESISTANCE_TIME_CONSTANT_S`) while the tool moves: the internal model a trained subject
        pushes with (learned velocity-dependent force fields, Shadmehr and Mussa-Ivaldi 1994)."""
        vv = float(v_seen @ v_seen)
        if vv < RESISTANCE_MIN_SPEED_M_S**2:
            return
        d = min(max(float(f_seen @ v_seen) / vv, 0.0), RESISTANCE_MAX_NS_PER_M)
        i, w = _hat(math.sqrt(vv))
        a = self.dt / RESISTANCE_TIME_CONSTANT_S
        r = self.resistance_ns_per_m
        r[i] += (a * (1.0 - w)) * (d - r[i])
        r[i + 1] += (a * w) * (d - r[i + 1])

    def feedforward(self, v_plan: FloatArray) -> FloatArray:
        """Force (3,) [N] the subject adds to move the tool at ``v_plan``: ``feedforward_gain``
        times the learned resistance at that speed."""
        i, w = _hat(math.sqrt(float(v_plan @ v_plan)))
        r = self.resistance_ns_per_m
        return (self.params.feedforward_gain * ((1.0 - w) * r[i] + w * r[i + 1])) * v_plan

    def _in_view(self, d: FloatArray) -> FloatArray:
        """``d`` (3,) without its component along the view normal (if the subject has one)."""
        if self._view_n is None:
            return d
        return d - float(d @ self._view_n) * self._view_n

    # -- inspect -----------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """The hand target has reached the end of the path."""
        return self.plan.finished

    def state(self) -> SubjectState:
        """The subject's internal state after the last `wrench` call (copies)."""
        return SubjectState(
            s_m=self.plan.s_m,
            planned_m=self.planned.copy(),
            hand_target_m=self.target.copy(),
            hand_m=self.x_h.copy(),
            sigma=self.sigma,
            stiffness_n_per_m=self.K.copy(),
            damping_ns_per_m=self.D.copy(),
            pace=self.plan.pace,
            perceived_error_m=self.perceived_error,
            force_n=self.force.copy(),
            finished=self.plan.finished,
        )


def _hat(speed_m_s: float) -> tuple[int, float]:
    """Index i and weight w of ``speed_m_s`` between ``RESISTANCE_SPEEDS_M_S[i]`` and ``[i + 1]``
    (clamped at both ends)."""
    c = RESISTANCE_SPEEDS_M_S
    if speed_m_s <= c[0]:
        return 0, 0.0
    for i in range(len(c) - 1):
        if speed_m_s < c[i + 1]:
            return i, (speed_m_s - c[i]) / (c[i + 1] - c[i])
    return len(c) - 2, 1.0
