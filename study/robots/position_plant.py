"""An industrial arm with its joint position loop inside the plant (Comau Smart Six, seed 001).

The command of a `PositionPlant` is a joint position reference q_ref (n,), refreshed every control
period (the 2 ms external link of the C4GOpen controller, seed 001 Section 5). At every physics
sub-step a cascaded joint loop of the industrial controller computes the motor torque (seed 001,
Section 2: "the standard control structure applied in motion control systems"):

    theta_ref = q_ref + g(q) / K                        (elastic-deflection compensation)
                (ramped linearly from its previous value over the control period)
    w_ref     = K_p (theta_ref - theta) + k_ff dq_ref   (position P, optional velocity feed-forward)
    tau_m     = K_v [(w_ref - dtheta) + w_i int (w_ref - dtheta) dt] + g(q)    (velocity PI)

saturated at the torque limits (with conditional integration as anti-windup). theta, dtheta are
the motor-side position and velocity (the encoders sit on the motors) when the joints are
elastic, the link-side q, dq otherwise. g(q) is the controller's gravity model, evaluated once per
control period on the link positions.

Tuning. Per joint, with the inertia J_j = B_j + M_jj(q0) seen by the motor at the reset posture,
K_v = J_j w_v and K_p = w_p. With an ideal velocity loop the position loop is K_p / (s + K_p); with
w_v = 4 w_p the cascade is critically damped, w_p w_v / (s^2 + w_v s + w_p w_v), whose -3 dB
bandwidth is about 1.3 w_p. The default w_p = 2 pi 10 rad/s gives a position-loop bandwidth of
about 13 Hz, 10-20 times faster than the human dominant dynamics (below 1 Hz), as seed 001
Section 2 assumes; `tests/test_position_plant.py` measures it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray

from study.robots import mj_native
from study.robots.description import RobotDescription, to_pinocchio
from study.robots.hardware import HardwareEffects
from study.robots.plant import ArmPlant, CommandKind

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PositionLoopParams:
    """Gains of the cascaded joint position loop (same bandwidths on every joint).

    Attributes:
        position_bandwidth_rad_s: Position-loop gain w_p = K_p [1/s].
        velocity_ratio: w_v / w_p, velocity-loop bandwidth over position gain (4 = critically
            damped cascade).
        integral_ratio: w_i / w_v, corner of the velocity PI relative to the velocity bandwidth.
        velocity_feedforward: Gain k_ff on the reference velocity (q_ref_k - q_ref_{k-1}) / T of
            the interpolated reference.
        gravity_feedforward: Add the controller's gravity torques g(q) to the motor torque.
        deflection_compensation: Offset the motor reference by g(q) / K (elastic joints only), so
            that the link, not the motor, reaches q_ref at rest.
    """

    position_bandwidth_rad_s: float = 2.0 * math.pi * 10.0
    velocity_ratio: float = 4.0
    integral_ratio: float = 0.1
    velocity_feedforward: float = 0.0
    gravity_feedforward: bool = True
    deflection_compensation: bool = True

    def __post_init__(self) -> None:
        if self.position_bandwidth_rad_s <= 0 or self.velocity_ratio <= 0:
            raise ValueError("position bandwidth and velocity ratio must be > 0")
        if self.integral_ratio < 0 or self.velocity_feedforward < 0:
            raise ValueError("integral ratio and velocity feed-forward must be >= 0")


class PositionPlant(ArmPlant):
    """A position-controlled industrial arm: the command is the joint position reference [rad].

    Args:
        desc: Robot description.
        hardware: Hardware effects (elastic joints, friction, limits, delay).
        control_dt_s: Period of the external (admittance) loop [s], 0.002 for the C4GOpen link.
        substeps: Physics sub-steps per control period (the joint loop runs at each of them).
        rng: Random generator for sensor noise.
        loop: Joint position-loop gains.
        flexible_links: Include the links' bending hinges in the MuJoCo model.
    """

    command_kind: CommandKind = "position"

    def __init__(
        self,
        desc: RobotDescription,
        hardware: HardwareEffects,
        control_dt_s: float,
        substeps: int,
        rng: np.random.Generator,
        loop: PositionLoopParams | None = None,
        flexible_links: bool = True,
    ) -> None:
        super().__init__(desc, hardware, control_dt_s, substeps, rng, flexible_links)
        self.loop = PositionLoopParams() if loop is None else loop
        self._pin_model = to_pinocchio(desc)
        self._pin_data = self._pin_model.createData()
        n = self.n
        self.Kp = np.full(n, self.loop.position_bandwidth_rad_s)
        self.Kv = np.zeros(n)
        self.Ki = self.loop.integral_ratio * self.loop.velocity_ratio * self.loop.position_bandwidth_rad_s
        self._tau_ff = np.zeros(n)  # gravity feed-forward, per control period
        self._ref = np.zeros(n)  # motor-side position reference, per control period
        self._vff = np.zeros(n)  # velocity feed-forward, per control period
        self._dref = np.zeros(n)  # reference increment per sub-step
        self._integral = np.zeros(n)
        self._tau = np.zeros(n)
        self._M = np.zeros((self.mj_model.nv, self.mj_model.nv))
        self.native_step = mj_native.AVAILABLE
        """Run a control period's sub-steps (joint loop, transmission, MuJoCo) in one kernel
        (`_position_period`, calling MuJoCo's C ``mj_step``); False: the numpy loop of
        `ArmPlant._advance` and `_actuate` (the same numbers, bit for bit)."""
        self._mj_addresses = np.array([self.mj_model._address, self.mj_data._address], dtype=np.int64)
        self._gains = np.array(
            [self.Ki, self.loop.velocity_feedforward / self.h, self.h, float(self.substeps)], dtype=float
        )  # (K_i, k_ff / h, h, substeps) of `_position_period`
        self._no_deflection = np.zeros(n)

    # ------------------------------------------------------------ hooks
    def _initial_command(self, q0: FloatArray, gravity: FloatArray) -> FloatArray:
        """Before the first step the robot holds its reset posture: q_ref = q0."""
        return q0.copy()

    def _reset_actuator(self, q0: FloatArray, gravity: FloatArray) -> None:
        """Tune the loop at q0, start at equilibrium and fill the delay line with q0."""
        # ArmPlant fills the delay line with torques; a position plant holds q0 instead.
        self._queue = deque(q0.copy() for _ in range(self.hw.delay_steps))
        mujoco.mj_fullM(self.mj_model, self.mj_data, self._M)
        inertia = self._M[self.vadr, self.vadr].copy()
        if self.hw.elastic_joints:
            inertia += self.B
        self.Kv = inertia * self.loop.velocity_ratio * self.loop.position_bandwidth_rad_s
        self._vff[:] = 0.0
        self._dref[:] = 0.0
        self._update_feedforward(q0)
        self._ref[:] = q0 + self._deflection
        self._integral[:] = self._holding_integral(q0, gravity)
        self._last_command = None

    def _holding_integral(self, q0: FloatArray, gravity: FloatArray) -> FloatArray:
        """Integrator state that makes the loop's motor torque equal the holding torque at rest.

        At rest (dtheta = 0) the loop delivers tau_m = K_v [K_p (theta_ref - theta) + w_i I] +
        g_model(q0), while the arm needs the gravity torques ``gravity`` of the plant (with the
        links' static deflection). The integrator I delivers the difference, so the robot starts
        in equilibrium: the whole weight when there is no gravity feed-forward, the small
        mismatch between the rigid control model and the deflected plant otherwise. Without an
        integral term (w_i = 0) it stays zero and the P loop settles to the mismatch.
        """
        if self.Ki <= 0.0:
            return np.zeros(self.n)
        theta = self.theta if self.hw.elastic_joints else q0  # set by ArmPlant.reset
        residual = (gravity - self._tau_ff) / self.Kv - self.Kp * (self._ref - theta)
        return np.asarray(residual / self.Ki)

    # ------------------------------------------------------------- step
    def step(self, command: FloatArray, wrench_tool: FloatArray) -> None:
        """Advance one control period tracking the joint position reference ``command`` [rad]."""
        command = np.asarray(command, dtype=float)
        if command.shape != (self.n,):
            raise ValueError(f"position command needs {self.n} joint angles, got {command.shape}")
        self._update_feedforward(self.mj_data.qpos[self.qadr])
        # A fresh array per period: `_actuate` detects a new reference by identity.
        super().step(command.copy(), wrench_tool)

    def _update_feedforward(self, q: FloatArray) -> None:
        """Gravity torques of the controller's model at the link positions q (once per period)."""
        g = pin.computeGeneralizedGravity(self._pin_model, self._pin_data, np.asarray(q))
        self._tau_ff[:] = g if self.loop.gravity_feedforward else 0.0
        self._deflection = (
            g / self.K if (self.hw.elastic_joints and self.loop.deflection_compensation) else 0.0
        )

    def _advance(self, applied: FloatArray) -> None:
        """`ArmPlant._advance` with `_actuate`, in one compiled call per control period when
        `native_step` (the numpy arithmetic element by element, in its order)."""
        if not self.native_step:
            super()._advance(applied)
            return
        new_reference = applied is not self._last_command
        self._last_command = applied
        elastic = self.hw.elastic_joints
        theta = np.array(self.theta, dtype=float)  # fresh arrays per period, as the numpy loop leaves
        dtheta = np.array(self.dtheta, dtype=float)
        tau_joint = np.empty(self.n)
        _position_period(
            self._mj_addresses, applied, self._deflection_array(), new_reference, elastic,
            self.hw.torque_limits, self._gains, self.Kp, self.Kv, self._tau_ff, self.tau_max, self.K, self.D,
            self.B, self._ref, self._dref, self._vff, self._integral, theta, dtheta, tau_joint,
            self._qpos, self._qvel, self._qfrc, self.qadr, self.vadr,
        )  # fmt: skip
        if elastic:
            self.theta, self.dtheta = theta, dtheta
        self.tau_joint = tau_joint

    def _actuate(self, command: FloatArray) -> FloatArray:
        """Motor torque of the cascaded P / PI joint loop for this sub-step [N m] (`_ramp` and
        `_loop_torque`, the kernels `_position_period` runs too)."""
        if command is not self._last_command:
            # New reference this period (step passes the same array to every sub-step): ramp the
            # motor reference linearly to it over the period, as an industrial interpolator does.
            _ramp(command, self._deflection_array(), self._ref, self._dref, self._vff, self._gains)
            self._last_command = command
        if self.hw.elastic_joints:
            pos, vel = self.theta, self.dtheta
        else:
            pos, vel = self.mj_data.qpos[self.qadr], self.mj_data.qvel[self.vadr]
        _joint_torques(
            np.ascontiguousarray(pos, dtype=float), np.ascontiguousarray(vel, dtype=float), self._ref,
            self._dref, self._vff, self._integral, self.Kp, self.Kv, self._tau_ff, self.tau_max,
            self.hw.torque_limits, self._gains, self._tau,
        )  # fmt: skip
        return self._tau

    def _deflection_array(self) -> FloatArray:
        """The deflection compensation g(q) / K as an (n,) array (zeros when there is none)."""
        d = self._deflection
        return d if isinstance(d, np.ndarray) else self._no_deflection

    _last_command: FloatArray | None = None
    _deflection: FloatArray | float = 0.0


@njit(cache=True)
def _position_period(
    mj: NDArray[np.int64], command: FloatArray, deflection: FloatArray, new_reference: bool,
    elastic: bool, limits: bool, gains: FloatArray, Kp: FloatArray, Kv: FloatArray,
    tau_ff: FloatArray, tau_max: FloatArray, K: FloatArray, D: FloatArray, B: FloatArray,
    ref: FloatArray, dref: FloatArray, vff: FloatArray, integral: FloatArray, theta: FloatArray,
    dtheta: FloatArray, tau_joint: FloatArray, qpos: FloatArray, qvel: FloatArray, qfrc: FloatArray,
    qadr: NDArray[np.int64], vadr: NDArray[np.int64],
) -> None:  # fmt: skip
    """One control period of `PositionPlant`: per sub-step the joint loop of `_actuate` (the
    reference ramp on a new command, the P / PI cascade, conditional integration and clipping),
    the elastic transmission of `ArmPlant._advance` (or the rigid joint torque), the torque into
    MuJoCo's qfrc_applied and MuJoCo's ``mj_step`` on the model and data at ``mj``. Every
    operation is the numpy code's, element by element in the same order. ``gains``: (K_i,
    k_ff / h, h, substeps); state arrays updated in place."""
    n = command.shape[0]
    h, substeps = gains[2], int(gains[3])
    for step in range(substeps):
        if new_reference and step == 0:
            _ramp(command, deflection, ref, dref, vff, gains)
        for i in range(n):
            q, dq = qpos[qadr[i]], qvel[vadr[i]]
            if elastic:
                tau_joint[i] = K[i] * (theta[i] - q) + D[i] * (dtheta[i] - dq)
                tau = _loop_torque(
                    i, theta[i], dtheta[i], ref, dref, vff, integral, Kp, Kv, tau_ff, tau_max, limits, gains
                )
                ddtheta = (tau - tau_joint[i]) / B[i]
                dtheta[i] = dtheta[i] + h * ddtheta
                theta[i] = theta[i] + h * dtheta[i]
            else:
                tau_joint[i] = _loop_torque(
                    i, q, dq, ref, dref, vff, integral, Kp, Kv, tau_ff, tau_max, limits, gains
                )
            qfrc[vadr[i]] = tau_joint[i]
        mj_native.mj_step(mj[0], mj[1])


@njit(cache=True)
def _ramp(
    command: FloatArray, deflection: FloatArray, ref: FloatArray, dref: FloatArray, vff: FloatArray,
    gains: FloatArray,
) -> None:  # fmt: skip
    """A new reference: the motor reference's increment per sub-step, ((q_ref + g / K) - ref) /
    substeps, and its velocity feed-forward, the increment times k_ff / h (in place)."""
    for i in range(command.shape[0]):
        dref[i] = ((command[i] + deflection[i]) - ref[i]) / gains[3]
        vff[i] = dref[i] * gains[1]


@njit(cache=True)
def _loop_torque(
    i: int, pos: float, vel: float, ref: FloatArray, dref: FloatArray, vff: FloatArray,
    integral: FloatArray, Kp: FloatArray, Kv: FloatArray, tau_ff: FloatArray, tau_max: FloatArray,
    limits: bool, gains: FloatArray,
) -> float:  # fmt: skip
    """Joint i's motor torque for one sub-step (module docstring): the reference advanced by its
    increment, w_ref = K_p (theta_ref - theta) + k_ff dq_ref, tau = K_v [(w_ref - dtheta) + w_i I]
    + g, the integrator advanced only while unsaturated, tau clipped to the limits (NaN stays
    NaN); ``ref`` and ``integral`` updated in place."""
    Ki, h = gains[0], gains[2]
    ref[i] += dref[i]
    ev = (((ref[i] - pos) * Kp[i]) + vff[i]) - vel
    tau = (((integral[i] * Ki) + ev) * Kv[i]) + tau_ff[i]
    if limits:
        if abs(tau) < tau_max[i]:
            integral[i] += h * ev
        if tau < -tau_max[i]:
            tau = -tau_max[i]
        elif tau > tau_max[i]:
            tau = tau_max[i]
    else:
        integral[i] += h * ev
    return tau


@njit(cache=True)
def _joint_torques(
    pos: FloatArray, vel: FloatArray, ref: FloatArray, dref: FloatArray, vff: FloatArray,
    integral: FloatArray, Kp: FloatArray, Kv: FloatArray, tau_ff: FloatArray, tau_max: FloatArray,
    limits: bool, gains: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """`_loop_torque` of every joint into ``out`` (one sub-step of the Python loop)."""
    for i in range(pos.shape[0]):
        out[i] = _loop_torque(
            i, pos[i], vel[i], ref, dref, vff, integral, Kp, Kv, tau_ff, tau_max, limits, gains
        )
