"""A synthetic subject: voluntary guidance through the arm impedance of 001 onto the tool.

Each control period `Subject.wrench`:

0. optionally (``approach_clearance_m``, the writing task) first carries the tool from where it
   is to its start point, lifted ``approach_clearance_m`` above it (the pen clear of the paper):
   it lifts the tool to that height, then carries it across, two pieces planned like those of
   the path (same time law, peak speed, pace and delays; it waits at the top of the lift until
   it sees the tool there), ending when it sees the tool at rest over the start point; it keeps the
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

Steps 0-6 are one compiled kernel (`subject_step`) on the subject's state vector (layout
`STATE`), its delay rings, the path's segment table and the plans' pieces; Python around it
draws the motor noise from the trial's generator (in the stream's order: one normal triple per
step), evaluates ``sigma_schedule`` and ``start_when`` (callables of the task) and exposes the
state as attributes (views of the state vector).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from study.fp_order import dot3, matvec3
from study.sim.sources import FloatArray, WrenchSource
from study.subjects.arm import arm_matrices, principal_frame
from study.subjects.delay import DelayLine, delay_push
from study.subjects.guidance import (
    FINISHED,
    HOLDING,
    POWER_LAW_EXPONENT,
    S_M,
    SEGMENT,
    SPEED,
    HandTargetGenerator,
    plan_advance,
)
from study.subjects.params import SubjectParams
from study.subjects.path import Path, PolylinePath, as_path
from study.subjects.path_table import PathTable, curvature, off_path, point_into, tangent_into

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

ERROR_SLOW_EXPONENT = 2.0
FORCE_SLOW_EXPONENT = 4.0
"""The pace's slow-down 1 / ((1 + (e / e_tol)^2) (1 + (|f| / f_comfort)^4)) (step 2)."""

SEEN_WIDTH = 13
"""What the subject perceives through the voluntary delay: tool position (3), its own force
(3), plan point (3) and arc length (1), tool velocity (3)."""


class _Packer:
    """Offsets of consecutive fields packed in one float vector (`size`: its length so far)."""

    def __init__(self) -> None:
        self.size = 0

    def add(self, n: int = 1) -> int:
        """Offset of the next field of ``n`` numbers."""
        i = self.size
        self.size += n
        return i


# The subject's state vector (offsets; numba compiles module constants into the kernel).
_STATE = _Packer()
S_PEN = _STATE.add()  # arc length of the foot of the seen tool [m]
LAG = _STATE.add()  # how far that foot trails the seen plan [m]
DWELL = _STATE.add()  # time waited at a corner (or at the reach's end) [s]
SIGMA_CMD = _STATE.add()  # co-contraction command, low-passed
SIGMA = _STATE.add()  # co-contraction the arm sees (delayed)
PERCEIVED = _STATE.add()  # cross-track error of the seen tool [m]
TREMOR_PHASE = _STATE.add()  # [rad]
COMPLETION = _STATE.add()  # when the plan reached the path's end [s] (nan: not yet)
APPROACH_END = _STATE.add()  # when the reach ended [s] (nan: not yet)
APPROACHING = _STATE.add()  # 1 while carrying the tool to the start
STEP_K = _STATE.add()  # control periods so far
I_SEEN, I_REFLEX, I_SIGMA = _STATE.add(), _STATE.add(), _STATE.add()  # next rows of the three rings
CARRY = _STATE.add()  # the reach's piece that carries the tool across
PLANNED, PLANNED_V = _STATE.add(3), _STATE.add(3)  # the plan's point [m] and velocity [m/s]
TARGET = _STATE.add(3)  # hand target: plan + correction + corner push [m]
CORRECTION, CORNER_PUSH = _STATE.add(3), _STATE.add(3)  # visual correction, corner push [m]
X_H, V_H = _STATE.add(3), _STATE.add(3)  # hand position [m], velocity [m/s]
FORCE = _STATE.add(3)  # force at the tool [N]
NOISE = _STATE.add(3)  # motor noise, unit stationary variance
TREMOR_DIR = _STATE.add(3)  # unit direction of the tremor
SHOULDER, P_REF = _STATE.add(3), _STATE.add(3)  # shoulder, reference hand position [m]
RESIST = _STATE.add(len(RESISTANCE_SPEEDS_M_S))  # learned resistance [N s/m]
K_H, D_H, R_REF, R_NOW = _STATE.add(9), _STATE.add(9), _STATE.add(9), _STATE.add(9)  # (3, 3) row-wise
SEEN = _STATE.add(SEEN_WIDTH)  # the sample seen this period
SCRATCH = _STATE.add(3)
STATE_SIZE = _STATE.size

# The kernel's parameter vector (fixed for a trial).
_PARAMS = _Packer()
P_DT, P_COMFORT, P_ERR_TOL, P_CORNER_SQ = _PARAMS.add(), _PARAMS.add(), _PARAMS.add(), _PARAMS.add()
P_VGAIN, P_MAXC, P_RHO, P_FF = _PARAMS.add(), _PARAMS.add(), _PARAMS.add(), _PARAMS.add()
P_CC_BASE, P_CC_GAIN, P_CC_TAU = _PARAMS.add(), _PARAMS.add(), _PARAMS.add()  # co-contraction
P_NA, P_NB, P_NF, P_NCV, P_NFLOOR = (_PARAMS.add() for _ in range(5))  # motor noise
P_THZ, P_TAMP = _PARAMS.add(), _PARAMS.add()  # tremor
P_GK, P_GD, P_MASS, P_PAYLOAD = _PARAMS.add(), _PARAMS.add(), _PARAMS.add(), _PARAMS.add()  # hand
P_POSTURE = _PARAMS.add()  # control periods between evaluations of K_h and D_h
P_HAS_VIEW, P_VIEW = _PARAMS.add(), _PARAMS.add(3)  # view normal (zeros: none)
P_PATH_LEN, P_TABLE_LEN, P_LOOP = _PARAMS.add(), _PARAMS.add(), _PARAMS.add()  # the path
P_REACH_LEN, P_REACH_PATH_LEN = _PARAMS.add(), _PARAMS.add()  # the reach's path
P_B, P_KCONT, P_DELTA, P_RANGE = _PARAMS.add(9), _PARAMS.add(3), _PARAMS.add(3), _PARAMS.add()  # the arm
P_LAW, P_POWER_GAIN, P_PACE_TAU = _PARAMS.add(), _PARAMS.add(), _PARAMS.add()  # the plan
P_RES_MIN_SQ = _PARAMS.add()  # RESISTANCE_MIN_SPEED_M_S squared
P_EXP_ERR, P_EXP_FORCE, P_EXP_POWER = _PARAMS.add(), _PARAMS.add(), _PARAMS.add()  # exponents (libm pow)
P_N_SEEN, P_N_REFLEX, P_N_SIGMA = _PARAMS.add(), _PARAMS.add(), _PARAMS.add()  # delays [periods]
P_HAS_SCHEDULE = _PARAMS.add()
PARAMS_SIZE = _PARAMS.size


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


_NO_TABLE = np.zeros((1, 13))


class Subject(WrenchSource):
    """A subject guiding the tool along ``path`` (a `Path` with a segment table, ``path.table``,
    or (n, 3) via points).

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
        table = getattr(self.path, "table", None)
        if not isinstance(table, PathTable):
            raise ValueError(
                f"a subject's path needs a segment table (path.table, a PathTable); "
                f"{type(self.path).__name__} has none"
            )
        self._table = table
        self.rng = rng
        self._z = np.empty(3)  # the step's motor-noise draw (read by the kernel, not kept)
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
        st = self._st = np.zeros(STATE_SIZE)
        self._par = np.zeros(PARAMS_SIZE)
        # Views of the state vector, the subject's attributes (read them, never assign them).
        self.planned, self.planned_v = st[PLANNED : PLANNED + 3], st[PLANNED_V : PLANNED_V + 3]
        self.target, self.correction = st[TARGET : TARGET + 3], st[CORRECTION : CORRECTION + 3]
        self.corner_push, self.noise = st[CORNER_PUSH : CORNER_PUSH + 3], st[NOISE : NOISE + 3]
        self.x_h, self.v_h, self.force = st[X_H : X_H + 3], st[V_H : V_H + 3], st[FORCE : FORCE + 3]
        self.K, self.D = st[K_H : K_H + 9].reshape(3, 3), st[D_H : D_H + 9].reshape(3, 3)
        self.resistance_ns_per_m = st[RESIST : RESIST + len(RESISTANCE_SPEEDS_M_S)]
        self._ring = np.zeros((1, SEEN_WIDTH))
        self.reach: HandTargetGenerator | None = None
        self.reset(self.path.point(0.0), 1e-3)

    # -- build -------------------------------------------------------------------------------
    def reset(self, x0: FloatArray, dt_s: float) -> None:
        p, st = self.params, self._st
        self.dt = dt_s
        x0 = np.asarray(x0, dtype=float).copy()
        st[:] = 0.0
        self.p_ref = x0
        self.shoulder = x0 + p.shoulder_offset_m if self._shoulder_given is None else self._shoulder_given
        self.R_ref = self.arm_frame(x0)
        self.plan.reset()
        start = self.path.point(0.0)
        self.reach = self._reach_plan(x0, start)
        st[APPROACHING] = float(self.reach is not None)
        st[APPROACH_END] = math.nan
        planned0 = x0 if self.reach is not None else start
        n_seen = DelayLine.steps(p.voluntary_delay_s, dt_s)
        n_reflex = DelayLine.steps(p.involuntary_delay_s, dt_s)
        n_sigma = DelayLine.steps(p.cocontraction_delay_s, dt_s)
        r0, r1 = max(n_seen, 1), max(n_seen, 1) + max(n_reflex, 1)
        self._ring = np.zeros((r1 + max(n_sigma, 1), SEEN_WIDTH))
        self._ring[:r0] = np.r_[x0, np.zeros(3), planned0, 0.0, np.zeros(3)]
        self._ring[r1:, 0] = p.cocontraction_base
        st[SIGMA_CMD] = st[SIGMA] = p.cocontraction_base
        self.planned[:] = planned0
        self.target[:] = planned0
        self.x_h[:] = x0
        noise_a = dt_s / max(p.motor_noise_time_constant_s, dt_s)
        d = self.rng.normal(size=3)
        st[TREMOR_DIR : TREMOR_DIR + 3] = d / np.linalg.norm(d)
        st[TREMOR_PHASE] = float(self.rng.uniform(0.0, 2.0 * math.pi))
        st[COMPLETION] = math.nan
        self.started = self.start_when is None
        posture_steps = max(1, int(round(self.posture_period_s / dt_s)))
        self._fill_params(dt_s, noise_a, posture_steps, n_seen, n_reflex, n_sigma)
        reach = self.reach
        if reach is None:
            self._reach_tab, self._reach_state, self._reach_pieces = _NO_TABLE, np.zeros(7), np.zeros(4)
        else:
            rt = reach.path.table  # type: ignore[attr-defined]
            self._reach_tab, self._reach_state, self._reach_pieces = rt.segments, reach.state, reach.pieces
            self._par[P_REACH_LEN], self._par[P_REACH_PATH_LEN] = rt.length_m, reach.path.length

    def _fill_params(
        self, dt_s: float, noise_a: float, posture_steps: int, n_seen: int, n_reflex: int, n_sigma: int
    ) -> None:
        """The kernel's parameter vector (`PARAMS`) for this trial."""
        p, q, arm, table = self.params, self._par, self.arm, self._table
        q[:] = 0.0
        q[P_DT], q[P_COMFORT], q[P_ERR_TOL] = dt_s, p.comfort_force_n, p.error_tolerance_m
        q[P_CORNER_SQ], q[P_VGAIN] = p.corner_tolerance_m**2, p.visual_gain_per_s
        q[P_MAXC] = p.max_correction_m
        q[P_CC_BASE], q[P_CC_GAIN] = p.cocontraction_base, p.cocontraction_gain_per_m
        q[P_CC_TAU], q[P_RHO] = p.cocontraction_time_constant_s, p.reflex_fraction
        q[P_FF] = p.feedforward_gain
        q[P_NA], q[P_NB] = noise_a, math.sqrt(2.0 * noise_a - noise_a**2)  # unit stationary variance
        q[P_NF], q[P_NCV], q[P_NFLOOR] = self.noise_factor, p.motor_noise_cv, p.motor_noise_floor_n
        q[P_THZ], q[P_TAMP] = p.tremor_frequency_hz, p.tremor_amplitude_n
        q[P_GK], q[P_GD], q[P_MASS] = p.grip_stiffness_n_per_m, p.grip_damping_ns_per_m, p.hand_mass_kg
        q[P_PAYLOAD], q[P_POSTURE] = float(self.hand == "payload"), posture_steps
        if self._view_n is not None:
            q[P_HAS_VIEW], q[P_VIEW : P_VIEW + 3] = 1.0, self._view_n
        q[P_PATH_LEN], q[P_TABLE_LEN], q[P_LOOP] = self.path.length, table.length_m, table.loop_start_m
        q[P_B : P_B + 9] = np.asarray(arm.b_post, dtype=float).ravel()
        q[P_KCONT : P_KCONT + 3], q[P_DELTA : P_DELTA + 3] = arm.k_cont_n_per_m, arm.delta_sqrt_kg
        q[P_RANGE], q[P_LAW] = arm.range_m, self.plan.law_id
        q[P_POWER_GAIN], q[P_PACE_TAU] = self.plan.power_law_gain, self.plan.tau
        q[P_RES_MIN_SQ] = RESISTANCE_MIN_SPEED_M_S**2
        q[P_EXP_ERR], q[P_EXP_FORCE] = ERROR_SLOW_EXPONENT, FORCE_SLOW_EXPONENT
        q[P_EXP_POWER] = POWER_LAW_EXPONENT
        q[P_N_SEEN], q[P_N_REFLEX], q[P_N_SIGMA] = n_seen, n_reflex, n_sigma
        q[P_HAS_SCHEDULE] = float(self.sigma_schedule is not None)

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
        self._st[CARRY] = len(points) - 2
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
        st = self._st
        if not self.started and not st[APPROACHING] and self.start_when is not None:
            self.started = bool(self.start_when(self._seen_position(x)))
        cmd = float(self.sigma_schedule(t_s)) if self.sigma_schedule is not None else 0.0
        z = self.rng.standard_normal(out=self._z)  # the draws of standard_normal(3), no new array
        subject_step(
            self._par, st, self._ring, self._table.segments, self.plan.state, self.plan.pieces,
            self._reach_tab, self._reach_state, self._reach_pieces,
            np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(v, dtype=float), z, t_s, cmd,
            self.started,
        )  # fmt: skip
        return self.force.copy()

    def _seen_position(self, x: FloatArray) -> FloatArray:
        """The tool position the subject sees at this step (one voluntary delay ago)."""
        n = int(self._par[P_N_SEEN])
        return np.array(x, dtype=float) if n == 0 else self._ring[int(self._st[I_SEEN]), 0:3].copy()

    def feedforward(self, v_plan: FloatArray) -> FloatArray:
        """Force (3,) [N] the subject adds to move the tool at ``v_plan``: ``feedforward_gain``
        times the learned resistance at that speed."""
        out = np.empty(3)
        feedforward_into(self._par, self._st, np.ascontiguousarray(v_plan, dtype=float), out)
        return out

    def _in_view(self, d: FloatArray) -> FloatArray:
        """``d`` (3,) without its component along the view normal (if the subject has one)."""
        out = np.empty(3)
        in_view_into(self._par, np.ascontiguousarray(d, dtype=float), out)
        return out

    # -- inspect -----------------------------------------------------------------------------
    @property
    def p_ref(self) -> FloatArray:
        """Reference hand position (3,) [m] of the postural stiffness quadratics."""
        return self._st[P_REF : P_REF + 3]

    @p_ref.setter
    def p_ref(self, value: FloatArray) -> None:
        self._st[P_REF : P_REF + 3] = value

    @property
    def R_ref(self) -> FloatArray:
        """Principal frame (3, 3) at the reference posture."""
        return self._st[R_REF : R_REF + 9].reshape(3, 3)

    @R_ref.setter
    def R_ref(self, value: FloatArray) -> None:
        self._st[R_REF : R_REF + 9] = np.asarray(value, dtype=float).ravel()

    @property
    def shoulder(self) -> FloatArray:
        """Shoulder position (3,) [m], base frame."""
        return self._st[SHOULDER : SHOULDER + 3]

    @shoulder.setter
    def shoulder(self, value: FloatArray) -> None:
        self._st[SHOULDER : SHOULDER + 3] = value

    @property
    def approaching(self) -> bool:
        """Still carrying the tool to the path's start (step 0)."""
        return bool(self._st[APPROACHING])

    @property
    def approach_end_s(self) -> float:
        """When the reach ended (nan: not yet, or none)."""
        return float(self._st[APPROACH_END])

    @property
    def completion_time_s(self) -> float:
        """When the plan reached the end of the path (nan: not yet)."""
        return float(self._st[COMPLETION])

    @property
    def sigma(self) -> float:
        """Co-contraction index the arm sees (delayed)."""
        return float(self._st[SIGMA])

    @property
    def perceived_error(self) -> float:
        """Cross-track error of the seen tool [m]."""
        return float(self._st[PERCEIVED])

    @property
    def lag_m(self) -> float:
        """How far the foot of the seen tool trails the seen plan along the path [m]."""
        return float(self._st[LAG])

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


# ------------------------------------------------------------------------------------- kernels
@njit(cache=True)
def subject_step(
    par: FloatArray, st: FloatArray, ring: FloatArray, seg: FloatArray, plan: FloatArray,
    pieces: FloatArray, reach_seg: FloatArray, reach: FloatArray, reach_pieces: FloatArray,
    x: FloatArray, v: FloatArray, z: FloatArray, t_s: float, sigma_cmd: float, started: bool,
) -> None:  # fmt: skip
    """One control period of the subject (steps 0-6 of the module), state ``st`` (`STATE`) in
    place; ``z`` the motor noise's standard normal triple, ``sigma_cmd`` the schedule's sigma
    (used when ``par`` says there is one), ``started`` whether the plan may set off."""
    dt = par[P_DT]
    # 1. perceive through the voluntary delay
    u = st[SCRATCH : SCRATCH + 3]
    sample = np.empty(SEEN_WIDTH)
    for i in range(3):
        sample[i], sample[3 + i], sample[6 + i], sample[10 + i] = x[i], st[FORCE + i], st[PLANNED + i], v[i]
    sample[9] = plan[S_M]
    n_seen, n_reflex, n_sigma = int(par[P_N_SEEN]), int(par[P_N_REFLEX]), int(par[P_N_SIGMA])
    r0 = max(n_seen, 1)
    r1 = r0 + max(n_reflex, 1)
    seen = st[SEEN : SEEN + SEEN_WIDTH]
    st[I_SEEN] = delay_push(ring[0:r0], n_seen, int(st[I_SEEN]), sample, seen)
    _learn_resistance(par, st, seen[3:6], seen[10:13])
    if st[APPROACHING] != 0.0:
        e = _reach_step(par, st, seg, reach_seg, reach, reach_pieces, t_s, seen)
    else:
        e = _follow(par, st, seg, plan, pieces, t_s, seen, started)
    for i in range(3):
        st[TARGET + i] = st[PLANNED + i] + st[CORRECTION + i] + st[CORNER_PUSH + i]
    # 3. co-contraction
    cmd = sigma_cmd if par[P_HAS_SCHEDULE] != 0.0 else par[P_CC_BASE] + par[P_CC_GAIN] * e
    cmd = min(max(cmd, 0.0), 1.0)
    st[SIGMA_CMD] += dt / (par[P_CC_TAU] + dt) * (cmd - st[SIGMA_CMD])
    u[0] = st[SIGMA_CMD]
    sig = np.empty(1)
    st[I_SIGMA] = delay_push(ring[r1 : r1 + max(n_sigma, 1)], n_sigma, int(st[I_SIGMA]), u, sig)
    st[SIGMA] = sig[0]
    # 4. the arm force
    payload = par[P_PAYLOAD] != 0.0
    hand = x if payload else st[X_H : X_H + 3]
    hand_v = v if payload else st[V_H : V_H + 3]
    K = st[K_H : K_H + 9].reshape((3, 3))
    D = st[D_H : D_H + 9].reshape((3, 3))
    if int(st[STEP_K]) % int(par[P_POSTURE]) == 0:
        arm_matrices(
            par[P_B : P_B + 9].reshape((3, 3)), par[P_KCONT : P_KCONT + 3], par[P_DELTA : P_DELTA + 3],
            par[P_RANGE], hand, st[SHOULDER : SHOULDER + 3], st[R_REF : R_REF + 9].reshape((3, 3)),
            st[P_REF : P_REF + 3], st[SIGMA], K, D, st[R_NOW : R_NOW + 9].reshape((3, 3)),
        )  # fmt: skip
    st[STEP_K] += 1.0
    gap = np.empty(3)
    for i in range(3):
        gap[i] = st[TARGET + i] - hand[i]
    elastic = np.empty(3)
    matvec3(K, gap, elastic)
    delayed = np.empty(3)
    st[I_REFLEX] = delay_push(ring[r0:r1], n_reflex, int(st[I_REFLEX]), elastic, delayed)
    for i in range(3):
        gap[i] = st[PLANNED_V + i] - hand_v[i]
    damping = np.empty(3)
    matvec3(D, gap, damping)
    rho = par[P_RHO]
    f = np.empty(3)
    for i in range(3):
        f[i] = (1.0 - rho) * elastic[i] + rho * delayed[i] + damping[i]
    ff = np.empty(3)
    feedforward_into(par, st, st[PLANNED_V : PLANNED_V + 3], ff)
    for i in range(3):
        f[i] += ff[i]
    # 5. motor noise and tremor
    a, b = par[P_NA], par[P_NB]
    for i in range(3):
        st[NOISE + i] += a * -st[NOISE + i] + b * z[i]
    f_mag = math.sqrt(dot3(f, f))
    st[TREMOR_PHASE] += 2.0 * math.pi * par[P_THZ] * dt
    scale = par[P_NF] * (par[P_NCV] * f_mag + par[P_NFLOOR])
    tremor = par[P_TAMP] * math.sin(st[TREMOR_PHASE])
    for i in range(3):
        f[i] += scale * st[NOISE + i]
    for i in range(3):
        f[i] += tremor * st[TREMOR_DIR + i]
    # 6. the force at the tool
    if payload:
        for i in range(3):
            st[X_H + i], st[V_H + i], st[FORCE + i] = x[i], v[i], f[i]
        return
    gk, gd, h = par[P_GK], par[P_GD], dt / par[P_MASS]
    for i in range(3):
        grip = gk * (st[X_H + i] - x[i]) + gd * (st[V_H + i] - v[i])
        st[V_H + i] += h * (f[i] - grip)
        st[X_H + i] += dt * st[V_H + i]
        st[FORCE + i] = grip


@njit(cache=True)
def _plan_step(
    seg: FloatArray, table_length: float, loop: float, path_length: float, plan: FloatArray,
    pieces: FloatArray, par: FloatArray, power_gain: float, slow: float, ready: bool, st: FloatArray,
) -> None:  # fmt: skip
    """`HandTargetGenerator.step` on a segment table: the plan and its velocity into the state's
    ``planned`` and ``planned_v``."""
    pos = st[PLANNED : PLANNED + 3]
    vel = st[PLANNED_V : PLANNED_V + 3]
    if plan[FINISHED] != 0.0:
        point_into(seg, table_length, loop, path_length, pos)
        vel[:] = 0.0
        return
    kappa = curvature(seg, table_length, loop, plan[S_M])
    plan_advance(
        plan, pieces, int(par[P_LAW]), power_gain, par[P_EXP_POWER], par[P_PACE_TAU], kappa,
        par[P_DT], slow, ready,
    )  # fmt: skip
    point_into(seg, table_length, loop, plan[S_M], pos)
    tangent_into(seg, table_length, loop, plan[S_M], vel)
    speed = plan[SPEED]
    for i in range(3):
        vel[i] = speed * vel[i]


@njit(cache=True)
def _follow(
    par: FloatArray, st: FloatArray, seg: FloatArray, plan: FloatArray, pieces: FloatArray, t_s: float,
    seen: FloatArray, started: bool,
) -> float:  # fmt: skip
    """Steps 1-2 along the path from what the subject sees (``seen``: the delayed tool
    position, force, plan point and arc length, tool velocity): the foot of the perpendicular
    tracked by one projection step per period from the last one, from `LOOK_AHEAD_M` further on
    and from the seen plan (`study.subjects.path_table.off_path`); the pace slowed by the error and
    the force; waiting at a corner (pushing the pen on by the integral of the seen gap); closing
    the figure at the end (`_close`); the visual correction across the path, clamped. Returns the
    cross-track error it sees [m]."""
    dt, vg, table_length, loop = par[P_DT], par[P_VGAIN], par[P_TABLE_LEN], par[P_LOOP]
    view = par[P_VIEW : P_VIEW + 3]
    best, off = off_path(seg, table_length, loop, seen[0:3], st[S_PEN], seen[9], LOOK_AHEAD_M, view)
    st[S_PEN] = best
    st[LAG] = seen[9] - best
    e = math.sqrt(dot3(off, off))
    st[PERCEIVED] = e
    over = math.sqrt(dot3(seen[3:6], seen[3:6])) / par[P_COMFORT]
    slow = 1.0 / ((1.0 + (e / par[P_ERR_TOL]) ** par[P_EXP_ERR]) * (1.0 + over ** par[P_EXP_FORCE]))
    d = np.empty(3)
    for i in range(3):
        d[i] = st[PLANNED + i] - seen[i]
    to_plan = np.empty(3)
    in_view_into(par, d, to_plan)
    ready = dot3(to_plan, to_plan) < par[P_CORNER_SQ] or st[DWELL] >= MAX_DWELL_S
    if started:
        path_length, gain = par[P_PATH_LEN], par[P_POWER_GAIN]
        _plan_step(seg, table_length, loop, path_length, plan, pieces, par, gain, slow, ready, st)
    if plan[HOLDING] != 0.0:  # push the pen on to the corner (past friction and a weak spring)
        st[DWELL] += dt
        for i in range(3):
            st[CORNER_PUSH + i] += (dt * vg) * to_plan[i]
    elif plan[FINISHED] != 0.0:
        _close(par, st, seg, to_plan)
    else:
        st[DWELL] = 0.0
        st[CORNER_PUSH : CORNER_PUSH + 3] = 0.0
    if plan[FINISHED] != 0.0 and math.isnan(st[COMPLETION]):
        st[COMPLETION] = t_s
    corr = st[CORRECTION : CORRECTION + 3]
    for i in range(3):
        corr[i] -= (dt * vg) * off[i]
    t_plan = np.empty(3)
    tangent_into(seg, table_length, loop, plan[S_M], t_plan)
    along = dot3(corr, t_plan)
    for i in range(3):
        corr[i] -= along * t_plan[i]
    _clamp(corr, par[P_MAXC])
    return e


@njit(cache=True)
def _reach_step(
    par: FloatArray, st: FloatArray, seg: FloatArray, reach_seg: FloatArray, reach: FloatArray,
    reach_pieces: FloatArray, t_s: float, seen: FloatArray,
) -> float:  # fmt: skip
    """Step 0: advance the reach to the start (its pace slowed only by the felt force, as on
    the path). At the top of the lift and at the end it waits until it sees the tool there
    within ``corner_tolerance_m`` (in 3-D at the top, in the view plane at the end) or for
    `MAX_DWELL_S`, pushing it on by the integral of the seen gap as at a corner; at the end it
    also waits to see the tool at rest there (|v_seen| tau_v < ``corner_tolerance_m``: a pen
    passing through the tolerance is not taken as arrived), then the plan turns to the path's
    start, where the tool is lowered. The visual correction acts on
    the seen height only (the pen held clear of the paper against the arm's coupling of
    horizontal and vertical force) and is dropped at the end. Returns the error it judges
    across a path: none."""
    dt, vg = par[P_DT], par[P_VGAIN]
    over = math.sqrt(dot3(seen[3:6], seen[3:6])) / par[P_COMFORT]
    to_plan = np.empty(3)
    for i in range(3):
        to_plan[i] = st[PLANNED + i] - seen[i]
    gap = to_plan.copy()
    if reach[FINISHED] != 0.0:
        in_view_into(par, to_plan, gap)
    there = dot3(gap, gap) < par[P_CORNER_SQ]
    if reach[FINISHED] != 0.0 and there:  # over the start: lower the pen once it is seen at rest
        v_seen = np.empty(3)
        in_view_into(par, seen[10:13], v_seen)
        tau_v = par[P_N_SEEN] * dt  # at the seen speed the pen would not leave the tolerance
        there = dot3(v_seen, v_seen) * tau_v * tau_v < par[P_CORNER_SQ]  # within one delay
    ready = there or st[DWELL] >= MAX_DWELL_S
    slow = 1.0 / (1.0 + over ** par[P_EXP_FORCE])
    _plan_step(
        reach_seg, par[P_REACH_LEN], -1.0, par[P_REACH_PATH_LEN], reach, reach_pieces, par, math.inf,
        slow, ready, st,
    )  # fmt: skip
    st[PERCEIVED] = 0.0
    n = par[P_VIEW : P_VIEW + 3]
    corr = st[CORRECTION : CORRECTION + 3]
    if reach[SEGMENT] == st[CARRY]:  # carrying across: hold the seen height
        c = dt * vg * dot3(to_plan, n)
        for i in range(3):
            corr[i] += c * n[i]
    _clamp(corr, par[P_MAXC])
    if reach[HOLDING] != 0.0 or reach[FINISHED] != 0.0:
        st[DWELL] += dt
        for i in range(3):
            st[CORNER_PUSH + i] += (dt * vg) * to_plan[i]
    else:
        st[DWELL] = 0.0
        st[CORNER_PUSH : CORNER_PUSH + 3] = 0.0
    if reach[FINISHED] != 0.0 and ready:
        st[APPROACHING] = 0.0
        st[APPROACH_END] = t_s
        st[DWELL] = 0.0
        st[CORNER_PUSH : CORNER_PUSH + 3] = 0.0
        corr[:] = 0.0
        point_into(seg, par[P_TABLE_LEN], par[P_LOOP], 0.0, st[PLANNED : PLANNED + 3])
        st[PLANNED_V : PLANNED_V + 3] = 0.0
    return 0.0


@njit(cache=True)
def _close(par: FloatArray, st: FloatArray, seg: FloatArray, to_end: FloatArray) -> None:
    """After the plan's end: push the pen on to the end point along the path's last direction
    (the cross-track error stays the visual correction's), by the integral of the seen gap
    while it is more than `CLOSING_TOLERANCE_M`, at most ``max_correction_m``."""
    t = np.empty(3)
    tangent_into(seg, par[P_TABLE_LEN], par[P_LOOP], par[P_PATH_LEN], t)
    along = dot3(to_end, t)
    push = st[CORNER_PUSH : CORNER_PUSH + 3]
    if abs(along) > CLOSING_TOLERANCE_M:
        c = par[P_DT] * par[P_VGAIN] * along
        for i in range(3):
            push[i] += c * t[i]
    _clamp(push, par[P_MAXC])


@njit(cache=True)
def _clamp(a: FloatArray, max_norm: float) -> None:
    """Scale ``a`` (3,) down to the norm ``max_norm`` if it is longer."""
    c = math.sqrt(dot3(a, a))
    if c > max_norm:
        r = max_norm / c
        for i in range(3):
            a[i] *= r


@njit(cache=True)
def _learn_resistance(par: FloatArray, st: FloatArray, f_seen: FloatArray, v_seen: FloatArray) -> None:
    """Update the felt resistance of the tool, (f . v) / |v|^2 [N s/m], as a function of the
    speed (hat functions on `RESISTANCE_SPEEDS_M_S`, each low-passed over
    `RESISTANCE_TIME_CONSTANT_S`) while the tool moves: the internal model a trained subject
    pushes with (learned velocity-dependent force fields, Shadmehr and Mussa-Ivaldi 1994)."""
    vv = dot3(v_seen, v_seen)
    if vv < par[P_RES_MIN_SQ]:
        return
    d = min(max(dot3(f_seen, v_seen) / vv, 0.0), RESISTANCE_MAX_NS_PER_M)
    i, w = _hat(math.sqrt(vv))
    a = par[P_DT] / RESISTANCE_TIME_CONSTANT_S
    r = RESIST + i
    st[r] += (a * (1.0 - w)) * (d - st[r])
    st[r + 1] += (a * w) * (d - st[r + 1])


@njit(cache=True)
def feedforward_into(par: FloatArray, st: FloatArray, v_plan: FloatArray, out: FloatArray) -> None:
    """The force (3,) [N] the subject adds to move the tool at ``v_plan``: ``feedforward_gain``
    times the learned resistance at that speed, into ``out``."""
    i, w = _hat(math.sqrt(dot3(v_plan, v_plan)))
    c = par[P_FF] * ((1.0 - w) * st[RESIST + i] + w * st[RESIST + i + 1])
    for j in range(3):
        out[j] = c * v_plan[j]


@njit(cache=True)
def in_view_into(par: FloatArray, d: FloatArray, out: FloatArray) -> None:
    """``d`` (3,) without its component along the view normal (if the subject has one)."""
    if par[P_HAS_VIEW] == 0.0:
        for i in range(3):
            out[i] = d[i]
        return
    n = par[P_VIEW : P_VIEW + 3]
    c = dot3(d, n)
    for i in range(3):
        out[i] = d[i] - c * n[i]


@njit(cache=True)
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
