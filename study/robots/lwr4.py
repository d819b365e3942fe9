"""The KUKA LWR4 (7-DOF, torque controlled) with a pen tool, as used in seed 000.

Kinematics: standard DH with the link lengths of the LWR4 data sheet: 0.31 m base to shoulder,
0.40 m upper arm, 0.39 m forearm, 0.078 m wrist to flange. Joint limits and speed limits are the
data-sheet values (A1..A7: +-170, +-120, +-170, +-120, +-170, +-120, +-170 deg; 110, 110, 128,
128, 204, 184, 184 deg/s); torque limits 176, 176, 100, 100, 100, 38, 38 N m.

Masses, centres of mass and inertias: the dynamic model of the LWR4 identified by
C. Gaz, F. Flacco, A. De Luca, "Identifying the dynamic model used by the KUKA LWR: a reverse
engineering approach", IEEE ICRA 2014, pp. 1386-1392, in the DH frames and with the numbers
tabulated by P. Corke's Robotics Toolbox (``mdl_lwr``), which cites that paper.

Hardware effects (defaults): harmonic-drive joint stiffness and reflected motor inertia of the
order reported for the DLR/KUKA lightweight arms (A. Albu-Schaeffer, C. Ott, G. Hirzinger, "A
unified passivity-based control framework for position, torque and impedance control of flexible
joint robots", IJRR 26(1), 2007), joint-torque sensor noise of a few hundredths of a N m, a
one-sample actuation delay (the FRI command is applied in the next 1 ms cycle), friction at the
joint output (after the torque sensor, so the residual sees it) of about 0.1 N m, and a 5 % error
on the inertial parameters of the control model.
"""

from __future__ import annotations

import math

from study.robots.description import Link, RobotDescription, Tool
from study.robots.hardware import HardwareEffects

_DEG = math.pi / 180.0
_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0)
_SPEED_DEG_S = (110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0)
_TORQUE_NM = (176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0)
#           d [m]  a   alpha        mass   com in DH frame i       (Ixx, Iyy, Izz) about the com
_ROWS = (
    (0.0, 0.0, math.pi / 2, 4.0, (0.0, -0.03, 0.12), (0.0038166, 0.0038166, 0.0036)),
    (0.0, 0.0, -math.pi / 2, 4.0, (0.0003, 0.059, 0.042), (0.05, 0.018, 0.044)),
    (0.40, 0.0, -math.pi / 2, 3.0, (0.0, 0.03, 0.13), (0.08, 0.075, 0.01)),
    (0.0, 0.0, math.pi / 2, 2.7, (0.0, 0.007, 0.034), (0.03, 0.01, 0.029)),
    (0.39, 0.0, math.pi / 2, 1.7, (0.0001, 0.021, 0.076), (0.02, 0.018, 0.005)),
    (0.0, 0.0, -math.pi / 2, 1.8, (0.0, 0.0006, 0.0004), (0.005, 0.0036, 0.0047)),
    (0.0, 0.0, 0.0, 0.3, (0.0, 0.0, 0.02), (0.001, 0.001, 0.001)),
)
_RADII = (0.07, 0.07, 0.065, 0.065, 0.06, 0.055, 0.045)

# Reference configurations of seed 000 (degrees at the boundary, radians inside).
Q0_DEG = (0.0, 0.0, 0.0, -90.0, 0.0, -45.0, 0.0)  # Section V, stability tests
QI_DEG = (2.35, 22.8, -1.54, -53.2, -3.1, 101.15, 0.0)  # Section VII, writing task


def description() -> RobotDescription:
    """The LWR4 with a 0.2 kg, 0.10 m paint-marker pen on the flange."""
    links = tuple(
        Link(
            name=f"a{i + 1}",
            d_m=d,
            a_m=a,
            alpha_rad=alpha,
            mass_kg=mass,
            com_m=com,
            inertia_kgm2=(*inertia, 0.0, 0.0, 0.0),
            q_min_rad=-_LIMITS_DEG[i] * _DEG,
            q_max_rad=_LIMITS_DEG[i] * _DEG,
            torque_max_nm=_TORQUE_NM[i],
            velocity_max_rad_s=_SPEED_DEG_S[i] * _DEG,
            radius_m=_RADII[i],
        )
        for i, (d, a, alpha, mass, com, inertia) in enumerate(_ROWS)
    )
    pen = Tool(
        name="pen_tip",
        flange_m=0.078,
        point_m=(0.0, 0.0, 0.10),
        mass_kg=0.2,
        com_m=(0.0, 0.0, 0.05),
        inertia_kgm2=(1.8e-4, 1.8e-4, 2.0e-5, 0.0, 0.0, 0.0),
        radius_m=0.012,
    )
    return RobotDescription(
        name="lwr4",
        base_z_m=0.31,
        links=links,
        tool=pen,
        source="Gaz, Flacco, De Luca, ICRA 2014 (via Corke's mdl_lwr); KUKA LWR4 data sheet",
    )


def default_hardware() -> HardwareEffects:
    """Realistic LWR4 hardware effects (see the module docstring for their sources)."""
    return HardwareEffects(
        elastic_joints=True,
        joint_stiffness_nm_per_rad=(15000.0, 15000.0, 10000.0, 10000.0, 8000.0, 5000.0, 5000.0),
        joint_damping_nms_per_rad=(8.0, 8.0, 5.0, 5.0, 3.0, 2.0, 2.0),
        motor_inertia_kgm2=(0.6, 0.6, 0.4, 0.4, 0.2, 0.08, 0.08),
        torque_loop_gain=2.0,
        viscous_nms_per_rad=(0.1, 0.1, 0.08, 0.08, 0.05, 0.03, 0.03),
        coulomb_nm=(0.15, 0.15, 0.1, 0.1, 0.06, 0.04, 0.04),
        torque_limits=True,
        delay_steps=1,
        torque_noise_nm=0.05,
        inertia_error_rel=0.05,
    )
