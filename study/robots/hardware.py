"""Hardware effects of a simulated arm: what makes a simulated robot behave like a real one.

Every effect can be switched off; `HardwareEffects.ideal(n)` is the rigid, frictionless, exactly
modelled robot with instantaneous, unlimited, noise-free actuation. The stability boundary of
Section V of seed 000 exists only because of these effects (elastic transmissions, delay,
unmodelled dynamics), so the defaults of each robot are realistic rather than ideal.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HardwareEffects:
    """Switchable non-idealities of a joint-actuated arm (arrays are per joint).

    Attributes:
        elastic_joints: Model each transmission as a spring-damper between a motor rotor and the
            link (harmonic drive), with the motor inertia integrated by the plant.
        joint_stiffness_nm_per_rad: Transmission stiffness K.
        joint_damping_nms_per_rad: Transmission damping (in parallel with K).
        motor_inertia_kgm2: Rotor inertia reflected through the gear, B = N^2 J_m.
        torque_loop_gain: Proportional gain of the joint-torque loop around the motor (as on the
            LWR: the loop scales the apparent motor inertia by 1 / (1 + gain)); 0 = open loop.
        viscous_nms_per_rad: Viscous friction at the joint output.
        coulomb_nm: Coulomb friction at the joint output (MuJoCo friction loss).
        torque_limits: Saturate commanded torques at the description's torque limits.
        delay_steps: Actuation delay in control periods (1 = the command computed at step k is
            applied during step k + 1).
        torque_noise_nm: Standard deviation of the joint-torque sensor noise.
        inertia_error_rel: Relative error between the plant's inertial parameters and those of the
            control model (drawn once per trial from the trial's generator).
    """

    elastic_joints: bool
    joint_stiffness_nm_per_rad: tuple[float, ...]
    joint_damping_nms_per_rad: tuple[float, ...]
    motor_inertia_kgm2: tuple[float, ...]
    torque_loop_gain: float
    viscous_nms_per_rad: tuple[float, ...]
    coulomb_nm: tuple[float, ...]
    torque_limits: bool
    delay_steps: int
    torque_noise_nm: float
    inertia_error_rel: float

    def __post_init__(self) -> None:
        n = len(self.joint_stiffness_nm_per_rad)
        for name in (
            "joint_damping_nms_per_rad",
            "motor_inertia_kgm2",
            "viscous_nms_per_rad",
            "coulomb_nm",
        ):
            if len(getattr(self, name)) != n:
                raise ValueError(f"hardware.{name} needs {n} values, got {len(getattr(self, name))}")
        if self.delay_steps < 0:
            raise ValueError(f"hardware.delay_steps must be >= 0, got {self.delay_steps}")
        if self.torque_noise_nm < 0 or self.inertia_error_rel < 0:
            raise ValueError("hardware noise and inertia error must be >= 0")
        if self.elastic_joints and (
            min(self.joint_stiffness_nm_per_rad) <= 0 or min(self.motor_inertia_kgm2) <= 0
        ):
            raise ValueError("elastic joints need positive stiffness and motor inertia")

    @classmethod
    def ideal(cls, n: int) -> HardwareEffects:
        """The ideal rigid robot: every effect off."""
        zeros = (0.0,) * n
        return cls(
            elastic_joints=False,
            joint_stiffness_nm_per_rad=(1.0,) * n,
            joint_damping_nms_per_rad=zeros,
            motor_inertia_kgm2=(1.0,) * n,
            torque_loop_gain=0.0,
            viscous_nms_per_rad=zeros,
            coulomb_nm=zeros,
            torque_limits=False,
            delay_steps=0,
            torque_noise_nm=0.0,
            inertia_error_rel=0.0,
        )

    @property
    def n(self) -> int:
        return len(self.joint_stiffness_nm_per_rad)

    def rigid(self) -> HardwareEffects:
        """Same limits, but no elasticity, friction, delay, noise or model error."""
        return replace(HardwareEffects.ideal(self.n), torque_limits=self.torque_limits)

    def array(self, name: str) -> FloatArray:
        return np.asarray(getattr(self, name), dtype=float)
