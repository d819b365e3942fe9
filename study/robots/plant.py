"""The simulated robot: MuJoCo rigid-body physics plus the hardware effects of `HardwareEffects`.

`Plant` is what the closed-loop engine sees: `sense()` returns what the robot's sensors report,
`step(command, wrench)` advances one control period under a command and the operator's force at
the tool point. Two peers implement it: `TorquePlant` (a torque-controlled arm such as the LWR4:
the command is a joint torque) and `PositionPlant` in `study.robots.position_plant` (an industrial
arm whose joint position loop runs inside the plant: the command is a joint position reference).
Both share `ArmPlant`, which owns the MuJoCo model and the elastic transmissions.

Elastic joints (harmonic drives): each joint has a motor rotor (position theta, reflected inertia
B) coupled to the link by a spring-damper; the link feels tau_J = K (theta - q) + D (dtheta - dq),
which is also what the joint-torque sensor measures. The motor state is integrated by the plant
(semi-implicit Euler at the physics sub-step) and tau_J enters MuJoCo as a generalised force.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np
from numba import njit
from numpy.typing import NDArray

from study.fp_order import matvec3
from study.robots import mj_native
from study.robots.description import RobotDescription, to_mjcf
from study.robots.equilibrium import settle_at_rest
from study.robots.hardware import HardwareEffects

FloatArray = NDArray[np.float64]
CommandKind = Literal["torque", "position"]


class PlantError(RuntimeError):
    """The physics produced a non-finite state (the simulation diverged)."""


@dataclass
class Sensors:
    """What the robot reports at the start of a control period (base frame, SI).

    Attributes:
        t_s: Simulated time.
        q: Joint positions (link side), (n,).
        dq: Joint velocities, (n,).
        tau_meas: Joint-torque sensor reading, (n,) (noisy if configured).
        wrench_ft: Force/torque sensor at the flange, [f; tau] in the base frame, (6,), acting
            on the robot by the tool and operator (tool gravity compensated); zeros when absent.
        f_applied: The force truly applied at the tool point during the coming period, (3,):
            what an ideal force sensor reads. The engine fills it from the wrench source; the
            plant leaves zeros (a real robot has no such reading).
    """

    t_s: float
    q: FloatArray
    dq: FloatArray
    tau_meas: FloatArray
    wrench_ft: FloatArray
    f_applied: FloatArray


class Plant(ABC):
    """A simulated arm driven at a fixed control period."""

    command_kind: CommandKind
    control_dt_s: float
    n: int
    desc: RobotDescription

    @abstractmethod
    def reset(self, q0: FloatArray) -> None:
        """Put the robot at rest at q0 (motors at equilibrium with gravity)."""

    @abstractmethod
    def sense(self) -> Sensors:
        """Sensor readings now."""

    @abstractmethod
    def step(self, command: FloatArray, wrench_tool: FloatArray) -> None:
        """Advance one control period.

        Args:
            command: Joint torques [N m] or joint position references [rad], (n,).
            wrench_tool: Force applied by the operator at the tool point, base frame [N], (3,).
        """

    @abstractmethod
    def tool_state(self) -> tuple[FloatArray, FloatArray]:
        """True tool-point position [m] and linear velocity [m/s] (base frame)."""

    @property
    @abstractmethod
    def time_s(self) -> float:
        """Simulated time."""

    def tool_rotation(self) -> FloatArray:
        """Orientation of the tool frame in the base frame, (3, 3) (identity: a point plant)."""
        return np.eye(3)


class ArmPlant(Plant):
    """MuJoCo arm with elastic transmissions, friction, delay, limits and sensor noise.

    Subclasses define `_actuate(command)`, which returns the motor torque (elastic joints) or the
    link torque (rigid joints) for the current physics sub-step.
    """

    def __init__(
        self,
        desc: RobotDescription,
        hardware: HardwareEffects,
        control_dt_s: float,
        substeps: int,
        rng: np.random.Generator,
        flexible_links: bool = True,
    ) -> None:
        if hardware.n != desc.nq:
            raise ValueError(f"hardware effects for {hardware.n} joints, robot has {desc.nq}")
        if control_dt_s <= 0 or substeps < 1:
            raise ValueError("control_dt_s must be > 0 and substeps >= 1")
        self.desc = desc
        self.hw = hardware
        self.n = desc.nq
        self.control_dt_s = control_dt_s
        self.substeps = substeps
        self.h = control_dt_s / substeps
        self.rng = rng
        self.mj_model = mujoco.MjModel.from_xml_string(
            to_mjcf(desc, timestep_s=self.h, flexible_links=flexible_links)
        )
        self.mj_data = mujoco.MjData(self.mj_model)
        ids = [mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in desc.joint_names]
        self.qadr = np.array([self.mj_model.jnt_qposadr[i] for i in ids])
        self.vadr = np.array([self.mj_model.jnt_dofadr[i] for i in ids])
        # Plain slices when the arm's joints are contiguous in MuJoCo (no flexible links): views
        # instead of fancy-indexed copies in the hot path.
        self.qidx: slice | NDArray[np.int64] = self.qadr
        self.vidx: slice | NDArray[np.int64] = self.vadr
        if np.array_equal(self.qadr, np.arange(self.qadr[0], self.qadr[0] + self.n)):
            self.qidx = slice(int(self.qadr[0]), int(self.qadr[0]) + self.n)
        if np.array_equal(self.vadr, np.arange(self.vadr[0], self.vadr[0] + self.n)):
            self.vidx = slice(int(self.vadr[0]), int(self.vadr[0]) + self.n)
        self.tool_site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, desc.tool.name)
        self.tool_body = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_BODY, "tool")
        self.flange_site = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, "flange")
        self._ft_force_adr = self.mj_model.sensor_adr[
            mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")
        ]
        self._ft_torque_adr = self.mj_model.sensor_adr[
            mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")
        ]
        self.mj_model.dof_damping[self.vadr] = hardware.array("viscous_nms_per_rad")
        self.mj_model.dof_frictionloss[self.vadr] = hardware.array("coulomb_nm")
        self.K = hardware.array("joint_stiffness_nm_per_rad")
        self.D = hardware.array("joint_damping_nms_per_rad")
        self.B = hardware.array("motor_inertia_kgm2")
        self.tau_max = desc.torque_max
        self.theta = np.zeros(self.n)
        self.dtheta = np.zeros(self.n)
        self.tau_joint = np.zeros(self.n)
        self._queue: deque[FloatArray] = deque()
        self._jac = np.zeros((3, self.mj_model.nv))
        self._f_applied = np.zeros(3)
        # Cached views into MjData (attribute access builds a new array object each time, about
        # a microsecond; the buffers themselves never move).
        d = self.mj_data
        self._qpos, self._qvel, self._qfrc = d.qpos, d.qvel, d.qfrc_applied
        self._tool_x = d.site_xpos[self.tool_site]
        self._tool_R = d.site_xmat[self.tool_site]  # row-major 3 x 3, a view
        self._tool_R33 = self._tool_R.reshape(3, 3)  # the same memory as a (3, 3) view
        self._tool_com = d.xipos[self.tool_body]
        self._tool_xfrc = d.xfrc_applied[self.tool_body]
        self._sat_lo, self._sat_hi = -self.tau_max, self.tau_max
        # The degrees of freedom that move the tool (for `tool_state`), and MuJoCo's motion axes.
        chain: list[int] = []
        body = self.tool_body
        while body > 0:
            start, count = self.mj_model.body_dofadr[body], self.mj_model.body_dofnum[body]
            chain.extend(range(start, start + count))
            body = self.mj_model.body_parentid[body]
        self._tool_dofs = np.array(sorted(chain), dtype=np.int64)
        self._cdof = d.cdof
        # Views of the arm's joints in qpos / qvel when they are contiguous (None: fancy index).
        self._q_arm = self._qpos[self.qidx] if isinstance(self.qidx, slice) else None
        self._dq_arm = self._qvel[self.vidx] if isinstance(self.vidx, slice) else None
        self._tool_root_com = d.subtree_com[self.mj_model.body_rootid[self.tool_body]]
        self.ft_sensor = True  # read the flange F/T sensor in sense(); off saves ~10 us per step
        self._flange_R = d.site_xmat[self.flange_site]  # row-major 3 x 3, a view
        self._flange_x = d.site_xpos[self.flange_site]
        self._sensordata = d.sensordata
        self._tool_weight = np.array([0.0, 0.0, -desc.tool.mass_kg * desc.gravity_m_s2])

    # ----------------------------------------------------------------- state
    @property
    def time_s(self) -> float:
        return float(self.mj_data.time)

    @property
    def q(self) -> FloatArray:
        return self.mj_data.qpos[self.qadr].copy()

    @property
    def dq(self) -> FloatArray:
        return self.mj_data.qvel[self.vadr].copy()

    def reset(self, q0: FloatArray) -> None:
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (self.n,):
            raise ValueError(f"q0 needs {self.n} joint angles, got {q0.shape}")
        mujoco.mj_resetData(self.mj_model, self.mj_data)
        self._f_applied = np.zeros(3)
        self.mj_data.qpos[self.qadr] = q0
        # At rest: bending hinges deflected, joints holding the weight, sensors forwarded so.
        gravity = settle_at_rest(self.mj_model, self.mj_data, self.vadr)
        self.tau_joint = gravity
        self.theta = q0 + (gravity / self.K if self.hw.elastic_joints else 0.0)
        self.dtheta = np.zeros(self.n)
        self._queue = deque(gravity.copy() for _ in range(self.hw.delay_steps))
        self._hold = self._initial_command(q0, gravity)
        self._reset_actuator(q0, gravity)

    def _initial_command(self, q0: FloatArray, gravity: FloatArray) -> FloatArray:
        """Command assumed in the delay line before the first step (gravity holding torque)."""
        return gravity

    def _reset_actuator(self, q0: FloatArray, gravity: FloatArray) -> None:  # noqa: B027
        """Hook for subclasses with controller state inside the plant."""

    def sense(self) -> Sensors:
        d = self.mj_data
        noise = self.hw.torque_noise_nm
        tau = self.tau_joint + self.rng.normal(0.0, noise, self.n) if noise > 0 else self.tau_joint.copy()
        return Sensors(
            float(d.time),
            self._q_arm.copy() if self._q_arm is not None else self._qpos[self.qadr],
            self._dq_arm.copy() if self._dq_arm is not None else self._qvel[self.vadr],
            tau,
            self._ft_wrench() if self.ft_sensor else np.zeros(6),
            np.zeros(3),
        )

    def _ft_wrench(self) -> FloatArray:
        """F/T reading at the flange site, rotated to the base frame, tool gravity removed.

        MuJoCo's force and torque sensors report, in the site frame, the interaction wrench
        between the site's body (the tool) and its parent. We rotate it to the base frame, turn it
        into the wrench that tool and operator exert on the robot, and remove the tool's static
        weight, as an F/T sensor's tool-gravity compensation does (`_ft_kernel`).
        """
        out = np.empty(6)
        _ft_kernel(
            self._flange_R, self._sensordata, self._ft_force_adr, self._ft_torque_adr, self._tool_com,
            self._flange_x, self._tool_weight, out,
        )  # fmt: skip
        return out

    def tool_state(self) -> tuple[FloatArray, FloatArray]:
        """Tool point and its velocity, from the kinematics of MuJoCo's last step (the site
        Jacobian of `mj_jacSite`, evaluated in numba) and the current joint velocities."""
        v = np.empty(3)
        _site_velocity(self._cdof, self._tool_root_com, self._tool_x, self._qvel, self._tool_dofs, v)
        return self._tool_x.copy(), v

    def tool_rotation(self) -> FloatArray:
        return self._tool_R33.copy()

    # ------------------------------------------------------------------ step
    def step(self, command: FloatArray, wrench_tool: FloatArray) -> None:
        command = np.asarray(command, dtype=float)
        if self.hw.delay_steps > 0:
            self._queue.append(command.copy())
            applied = self._queue.popleft()
        else:
            applied = command
        self._f_applied = np.asarray(wrench_tool, dtype=float)
        self._apply_and_advance(applied, self._f_applied)
        if not _finite(self._qpos, self._qvel):
            raise PlantError(f"simulation diverged at t = {self.time_s:.4f} s (non-finite joint state)")

    def _apply_and_advance(self, applied: FloatArray, force: FloatArray) -> None:
        """Apply the operator's force at the tool point and integrate one control period."""
        self._apply_tool_force(force)
        self._advance(applied)

    def _advance(self, applied: FloatArray) -> None:
        """Integrate one control period under the applied command (sub-steps of MuJoCo)."""
        m, d = self.mj_model, self.mj_data
        for _ in range(self.substeps):
            q = d.qpos[self.qadr]
            dq = d.qvel[self.vadr]
            if self.hw.elastic_joints:
                self.tau_joint = self.K * (self.theta - q) + self.D * (self.dtheta - dq)
                tau_motor = self._actuate(applied)
                ddtheta = (tau_motor - self.tau_joint) / self.B
                self.dtheta = self.dtheta + self.h * ddtheta
                self.theta = self.theta + self.h * self.dtheta
            else:
                self.tau_joint = self._actuate(applied)
            d.qfrc_applied[self.vadr] = self.tau_joint
            mujoco.mj_step(m, d)

    def _apply_tool_force(self, force: FloatArray) -> None:
        _tool_wrench(self._tool_x, self._tool_com, force, self._tool_xfrc)

    def _saturate(self, tau: FloatArray) -> FloatArray:
        if self.hw.torque_limits:
            return np.minimum(np.maximum(tau, self._sat_lo), self._sat_hi)
        return tau

    @abstractmethod
    def _actuate(self, command: FloatArray) -> FloatArray:
        """Motor torque (elastic joints) or link torque (rigid joints) for this sub-step."""


class TorquePlant(ArmPlant):
    """A torque-controlled arm (LWR4): the command is the desired joint torque.

    With elastic joints, the joint-torque loop of the LWR drives the motor with
    tau_m = tau_d + k_T (tau_d - tau_J) (A. Albu-Schaeffer et al., IJRR 2007), so the transmission
    and the shaped motor inertia B / (1 + k_T) stay between the command and the link.
    """

    command_kind: CommandKind = "torque"

    def __init__(
        self,
        desc: RobotDescription,
        hardware: HardwareEffects,
        control_dt_s: float,
        substeps: int,
        rng: np.random.Generator,
        flexible_links: bool = True,
    ) -> None:
        """As `ArmPlant`; with rigid joints each drive's inertia rides on its joint.

        The rigid equivalent of the torque-controlled elastic joint keeps the part of the rotor
        that the torque loop leaves on the link, `Link.drive_inertia_kgm2` = B / (1 + k_T), as
        MuJoCo armature, and its joint-torque sensor sits behind the drive (at the gear output, as
        on the LWR): it measures tau_J = tau_d - B / (1 + k_T) qdd.
        """
        super().__init__(desc, hardware, control_dt_s, substeps, rng, flexible_links)
        self._drive = np.zeros(self.n) if hardware.elastic_joints else desc.drive_inertia
        self.mj_model.dof_armature[self.vadr] = self._drive
        self._qacc = self.mj_data.qacc
        self._work: FloatArray | None = None
        self._theta_row: FloatArray | None = None
        self._dtheta_row: FloatArray | None = None
        self._adr = np.stack([self.qadr, self.vadr]).astype(np.int64)
        self.native_step = mj_native.AVAILABLE
        """Run a control period's elastic sub-steps in one kernel calling MuJoCo's C ``mj_step``
        (`study.robots.mj_native`); False: the binding's ``mujoco.mj_step`` in a Python loop
        (the same physics, bit for bit)."""
        self._mj_addresses = np.array([self.mj_model._address, self.mj_data._address], dtype=np.int64)

    def _actuate(self, command: FloatArray) -> FloatArray:
        tau_d = self._saturate(command)
        if not self.hw.elastic_joints:
            return tau_d
        return tau_d + self.hw.torque_loop_gain * (tau_d - self.tau_joint)

    def _apply_and_advance(self, applied: FloatArray, force: FloatArray) -> None:
        """`ArmPlant._apply_and_advance` with the tool force, the transmission and the torque loop
        fused in numba calls (one per physics sub-step)."""
        m, d = self.mj_model, self.mj_data
        if not self.hw.elastic_joints:
            tau_joint = np.empty(self.n)
            _rigid_torque(
                applied, self._sat_lo, self._sat_hi, self.hw.torque_limits, self.vadr, tau_joint,
                self._qfrc, self._tool_x, self._tool_com, force, self._tool_xfrc,
            )  # fmt: skip
            mujoco.mj_step(m, d, self.substeps)
            self.tau_joint = tau_joint - self._drive * self._qacc[self.vidx]  # behind the drive
            return
        work = self._joint_work()
        gain, h = self.hw.torque_loop_gain, self.h
        qpos, qvel, qfrc, adr = self._qpos, self._qvel, self._qfrc, self._adr
        if self.native_step:  # the same sub-steps in one compiled call (`study.robots.mj_native`)
            _elastic_period(
                self._mj_addresses, applied, self._sat_lo, self._sat_hi, self.hw.torque_limits, work,
                self._tool_x, self._tool_com, force, self._tool_xfrc, qpos, qvel, qfrc, adr, gain, h,
                self.substeps,
            )  # fmt: skip
        else:
            _elastic_command(
                applied, self._sat_lo, self._sat_hi, self.hw.torque_limits, work[_TAU_D], self._tool_x,
                self._tool_com, force, self._tool_xfrc,
            )  # fmt: skip
            for _ in range(self.substeps):
                _transmission_rows(work, qpos, qvel, qfrc, adr, gain, h)
                mujoco.mj_step(m, d)
        self.tau_joint = work[_TAU_J].copy()

    def _joint_work(self) -> FloatArray:
        """The rows `_transmission_rows` works on (K, D, B, theta, dtheta, tau_d, tau_J): one
        array instead of seven arguments per sub-step (each argument costs ~55 ns of numba's
        dispatch). ``theta`` and ``dtheta`` are views of it; rebuilt when they were rebound (reset)."""
        work = self._work
        if work is None or self.theta is not self._theta_row or self.dtheta is not self._dtheta_row:
            work = np.empty((7, self.n))
            work[0], work[1], work[2] = self.K, self.D, self.B
            work[_THETA], work[_DTHETA] = self.theta, self.dtheta
            self._work, self._theta_row, self._dtheta_row = work, work[_THETA], work[_DTHETA]
            self.theta, self.dtheta = self._theta_row, self._dtheta_row
            self._adr = np.stack([self.qadr, self.vadr]).astype(np.int64)
        return work


@njit(cache=True)
def _tool_wrench(p: FloatArray, com: FloatArray, force: FloatArray, xfrc: FloatArray) -> None:
    """Force at the tool point as MuJoCo's body wrench at the tool's centre of mass (in place)."""
    r0, r1, r2 = p[0] - com[0], p[1] - com[1], p[2] - com[2]
    xfrc[0], xfrc[1], xfrc[2] = force[0], force[1], force[2]
    xfrc[3] = r1 * force[2] - r2 * force[1]
    xfrc[4] = r2 * force[0] - r0 * force[2]
    xfrc[5] = r0 * force[1] - r1 * force[0]


@njit(cache=True)
def _transmission_substep(
    K: FloatArray, D: FloatArray, B: FloatArray, theta: FloatArray, dtheta: FloatArray,
    qpos: FloatArray, qvel: FloatArray, qfrc: FloatArray, qadr: NDArray[np.int64],
    vadr: NDArray[np.int64], tau_d: FloatArray, gain: float, h: float, tau_joint: FloatArray,
) -> None:  # fmt: skip
    """Elastic joint with the LWR torque loop, one semi-implicit Euler sub-step (in place).

    tau_J = K (theta - q) + D (dtheta - dq);  B ddtheta = tau_d + k_T (tau_d - tau_J) - tau_J.
    The joint torque tau_J goes to MuJoCo's qfrc_applied.
    """
    for i in range(theta.shape[0]):
        tj = K[i] * (theta[i] - qpos[qadr[i]]) + D[i] * (dtheta[i] - qvel[vadr[i]])
        tau_joint[i] = tj
        qfrc[vadr[i]] = tj
        tm = tau_d[i] + gain * (tau_d[i] - tj)
        dtheta[i] += h * (tm - tj) / B[i]
        theta[i] += h * dtheta[i]


_THETA, _DTHETA, _TAU_D, _TAU_J = 3, 4, 5, 6
"""Rows of `TorquePlant._joint_work` (0-2: K, D, B)."""


@njit(cache=True)
def _transmission_rows(
    work: FloatArray, qpos: FloatArray, qvel: FloatArray, qfrc: FloatArray, adr: NDArray[np.int64],
    gain: float, h: float,
) -> None:  # fmt: skip
    """`_transmission_substep` on the rows of ``work`` (K, D, B, theta, dtheta, tau_d, tau_J) and
    ``adr`` (qadr, vadr): the same arithmetic in the same order."""
    _transmission_substep(
        work[0], work[1], work[2], work[3], work[4], qpos, qvel, qfrc, adr[0], adr[1], work[5], gain, h,
        work[6],
    )


@njit(cache=True)
def _elastic_period(
    mj: NDArray[np.int64], command: FloatArray, lo: FloatArray, hi: FloatArray, limits: bool,
    work: FloatArray, p: FloatArray, com: FloatArray, force: FloatArray, xfrc: FloatArray,
    qpos: FloatArray, qvel: FloatArray, qfrc: FloatArray, adr: NDArray[np.int64], gain: float,
    h: float, substeps: int,
) -> None:  # fmt: skip
    """One control period of the elastic joints: `_elastic_command`, then per physics sub-step
    `_transmission_rows` and MuJoCo's ``mj_step`` on the model and data at the addresses
    ``mj`` (mjModel*, mjData*), as the Python loop of `TorquePlant._apply_and_advance` does."""
    _elastic_command(command, lo, hi, limits, work[_TAU_D], p, com, force, xfrc)
    for _ in range(substeps):
        _transmission_rows(work, qpos, qvel, qfrc, adr, gain, h)
        mj_native.mj_step(mj[0], mj[1])


@njit(cache=True)
def _rigid_torque(
    command: FloatArray, lo: FloatArray, hi: FloatArray, limits: bool, vadr: NDArray[np.int64],
    tau_joint: FloatArray, qfrc: FloatArray, p: FloatArray, com: FloatArray, force: FloatArray,
    xfrc: FloatArray,
) -> None:  # fmt: skip
    """Rigid joints: the (saturated) command is the link torque, written to MuJoCo's qfrc, and
    the operator's force goes to the tool body (see `_tool_wrench`)."""
    _tool_wrench(p, com, force, xfrc)
    _saturate_into(command, lo, hi, limits, tau_joint)
    for i in range(command.shape[0]):
        qfrc[vadr[i]] = tau_joint[i]


@njit(cache=True)
def _elastic_command(
    command: FloatArray, lo: FloatArray, hi: FloatArray, limits: bool, tau_d: FloatArray, p: FloatArray,
    com: FloatArray, force: FloatArray, xfrc: FloatArray,
) -> None:  # fmt: skip
    """Elastic joints, once per control period: the (saturated) command into ``tau_d`` and the
    operator's force to the tool body (see `_tool_wrench`)."""
    _tool_wrench(p, com, force, xfrc)
    _saturate_into(command, lo, hi, limits, tau_d)


@njit(cache=True)
def _saturate_into(
    command: FloatArray, lo: FloatArray, hi: FloatArray, limits: bool, out: FloatArray
) -> None:
    """out = command clipped to [lo, hi] if ``limits`` (NaN stays NaN, as with np.clip)."""
    for i in range(command.shape[0]):
        t = command[i]
        if limits:
            if t < lo[i]:
                t = lo[i]
            elif t > hi[i]:
                t = hi[i]
        out[i] = t


@njit(cache=True)
def _ft_kernel(
    R9: FloatArray, sensordata: FloatArray, force_adr: int, torque_adr: int, com: FloatArray,
    flange: FloatArray, weight: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """[f; tau] (6,) on the robot at the flange, base frame, the tool's weight removed:
    f = -R f_site - w, tau = -R tau_site - (c - p_flange) x w (R row-major in ``R9``; the
    products in numpy's order, `study.fp_order.matvec3`)."""
    R = R9.reshape((3, 3))
    f = np.empty(3)
    t = np.empty(3)
    matvec3(R, sensordata[force_adr : force_adr + 3], f)
    matvec3(R, sensordata[torque_adr : torque_adr + 3], t)
    r0, r1, r2 = com[0] - flange[0], com[1] - flange[1], com[2] - flange[2]
    w0, w1, w2 = weight[0], weight[1], weight[2]
    c0, c1, c2 = r1 * w2 - r2 * w1, r2 * w0 - r0 * w2, r0 * w1 - r1 * w0
    for i in range(3):
        out[i] = -f[i] - weight[i]
    out[3], out[4], out[5] = -t[0] - c0, -t[1] - c1, -t[2] - c2


@njit(cache=True)
def _finite(a: FloatArray, b: FloatArray) -> bool:
    """Whether every entry of a and b is finite."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i]
    for i in range(b.shape[0]):
        s += b[i]
    return bool(np.isfinite(s))


@njit(cache=True)
def _site_velocity(
    cdof: FloatArray, root_com: FloatArray, p: FloatArray, qvel: FloatArray, dofs: NDArray[np.int64],
    v: FloatArray,
) -> None:  # fmt: skip
    """v = J(p) qvel with MuJoCo's `mj_jac` columns cdof_lin + cdof_ang x (p - subtree com)."""
    r0, r1, r2 = p[0] - root_com[0], p[1] - root_com[1], p[2] - root_com[2]
    v0 = v1 = v2 = 0.0
    for j in dofs:
        a0, a1, a2 = cdof[j, 0], cdof[j, 1], cdof[j, 2]
        w = qvel[j]
        v0 += (cdof[j, 3] + a1 * r2 - a2 * r1) * w
        v1 += (cdof[j, 4] + a2 * r0 - a0 * r2) * w
        v2 += (cdof[j, 5] + a0 * r1 - a1 * r0) * w
    v[0], v[1], v[2] = v0, v1, v2
