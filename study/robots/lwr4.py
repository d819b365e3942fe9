"""The KUKA LWR4 (7-DOF, torque controlled) with a pen tool, as used in seed 000.

Kinematics: standard DH with the link lengths of the LWR4 data sheet: 0.31 m base to shoulder,
0.40 m upper arm, 0.39 m forearm, 0.078 m wrist to flange. Joint limits and speed limits are the
data-sheet values (A1..A7: +-170, +-120, +-170, +-120, +-170, +-120, +-170 deg; 110, 110, 128,
128, 204, 184, 184 deg/s); torque limits 176, 176, 100, 100, 100, 38, 38 N m. At q = 0 the joint
axes are z, -y, z, +y, z, -y, z of the base frame, as in KUKA's convention (and in the kuka-isir
``rtt_lwr`` URDF used with the real arm through FRI), so the seed's joint angles apply as printed.

Inertial parameter sets (`INERTIAL_SETS`; docs/robots.md compares them):

* ``gaz2014``: masses, centres of mass and inertias as tabulated by P. Corke's Robotics Toolbox
  (``mdl_LWR``), which cites C. Gaz, F. Flacco, A. De Luca, "Identifying the dynamic model used by
  the KUKA LWR: a reverse engineering approach", IEEE ICRA 2014, pp. 1386-1392; 17.5 kg of moving
  links, with a 0.2 kg, 0.10 m pen. Its apparent inertia at the postures of seed 000 is 1.4-2.2
  times the seed's (largest eigenvalue 5.66 kg at q0 against 4.2456 kg).
* ``ficuciello2015``: the physically consistent set nearest to the CAD mass distribution of the
  kuka-isir ``lwr_description`` (12.4 kg of moving links) that reproduces both apparent-inertia
  matrices seed 000 prints (Section V at q0 in the tool frame, Section VII at q_i in the base
  frame), with the seed's pen and holder; fitted by `study.robots.lwr4_fit`, which writes the
  table below.

`DEFAULT_INERTIAL_SET` is the one place that chooses the set every protocol gets unless it sets
``robot.inertial_set``: ``ficuciello2015`` since issue 12 §3 (every LWR4 protocol is one of seed
000's); ``gaz2014`` stays a named variant.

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
from collections.abc import Sequence
from typing import Final

from study.robots.description import Link, RobotDescription, Tool
from study.robots.hardware import HardwareEffects

_DEG = math.pi / 180.0
_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0)
_SPEED_DEG_S = (110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0)
_TORQUE_NM = (176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0)
#        d [m]  a [m]  alpha [rad]
_DH = (
    (0.0, 0.0, math.pi / 2),
    (0.0, 0.0, -math.pi / 2),
    (0.40, 0.0, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.39, 0.0, math.pi / 2),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.0, 0.0),
)
# Drive: rotor inertia reflected through the gear, B = N^2 J_m [kg m^2], and the gain of the
# joint-torque loop around each motor (`default_hardware`); below the joint resonances the link
# feels B / (1 + k_T) of it (`Link.drive_inertia_kgm2`).
_MOTOR_INERTIA_KGM2 = (0.6, 0.6, 0.4, 0.4, 0.2, 0.08, 0.08)
_TORQUE_LOOP_GAIN = 2.0
_RADII = (0.07, 0.07, 0.065, 0.065, 0.06, 0.055, 0.045)
FLANGE_M: Final = 0.078
"""Wrist centre (DH frame 7) to flange along the last joint axis [m]."""
PEN_RADIUS_M: Final = 0.012

LinkInertia = tuple[float, tuple[float, float, float], tuple[float, float, float, float, float, float]]
"""(mass [kg], centre of mass in DH frame i [m], (xx, yy, zz, xy, xz, yz) about it in DH frame i
[kg m^2]) of one link."""

#  mass   com in DH frame i       (xx, yy, zz, xy, xz, yz) about the com
_GAZ2014: tuple[LinkInertia, ...] = (
    (4.0, (0.0, -0.03, 0.12), (0.0038166, 0.0038166, 0.0036, 0.0, 0.0, 0.0)),
    (4.0, (0.0003, 0.059, 0.042), (0.05, 0.018, 0.044, 0.0, 0.0, 0.0)),
    (3.0, (0.0, 0.03, 0.13), (0.08, 0.075, 0.01, 0.0, 0.0, 0.0)),
    (2.7, (0.0, 0.007, 0.034), (0.03, 0.01, 0.029, 0.0, 0.0, 0.0)),
    (1.7, (0.0001, 0.021, 0.076), (0.02, 0.018, 0.005, 0.0, 0.0, 0.0)),
    (1.8, (0.0, 0.0006, 0.0004), (0.005, 0.0036, 0.0047, 0.0, 0.0, 0.0)),
    (0.3, (0.0, 0.0, 0.02), (0.001, 0.001, 0.001, 0.0, 0.0, 0.0)),
)
_GAZ2014_PEN = Tool(
    name="pen_tip",
    flange_m=FLANGE_M,
    point_m=(0.0, 0.0, 0.10),
    mass_kg=0.2,
    com_m=(0.0, 0.0, 0.05),
    inertia_kgm2=(1.8e-4, 1.8e-4, 2.0e-5, 0.0, 0.0, 0.0),
    radius_m=PEN_RADIUS_M,
)

# ficuciello2015: written by `python -m study.robots.lwr4_fit` (do not edit by hand; the tests
# check that the fit reproduces it).
_FICUCIELLO2015: tuple[LinkInertia, ...] = (
    (2.30349, (-6.29751e-08, -0.0898537, -0.0233501),
     (0.0156081, 0.00442569, 0.0153468, -1.64647e-08, -5.90403e-09, -0.00319169)),
    (2.30475, (1.08763e-06, -0.0326693, 0.0742883),
     (0.0142349, 0.0141709, 0.00426346, 4.38029e-07, 4.60463e-07, 0.00223389)),
    (2.36042, (8.05217e-06, 0.0889397, -0.0249928),
     (0.0156099, 0.00438877, 0.0153934, 9.58549e-07, 5.63223e-07, 0.0029925)),
    (2.36237, (-0.00271558, 0.0304882, 0.0746604),
     (0.0142166, 0.0142014, 0.00424963, -0.000466656, 2.71761e-06, -0.00227518)),
    (1.67929, (-0.00601132, -0.110036, -0.0187557),
     (0.00880054, 0.00160595, 0.0081637, 0.000212287, 0.000167918, -0.0018402)),
    (1.58991, (-0.000168469, 0.00191414, 0.00530357),
     (0.00245798, 0.00161208, 0.00336099, 2.15321e-06, -2.95052e-05, -1.13068e-05)),
    (0.108058, (0.000607262, 0.00275552, 0.0594458),
     (4.16444e-05, 4.14058e-05, 7.00649e-05, 5.98264e-10, -1.04431e-07, -1.23624e-07)),
)  # fmt: skip
_FICUCIELLO2015_PEN_KG = 0.130357
_FICUCIELLO2015_PEN_M = 0.121318

INERTIAL_SETS: Final[tuple[str, ...]] = ("gaz2014", "ficuciello2015")
"""Names accepted by `description` and by the protocol key ``robot.inertial_set``."""
DEFAULT_INERTIAL_SET: Final = "ficuciello2015"
"""The set a protocol gets unless it sets ``robot.inertial_set`` (the one switch)."""

_SOURCES = {
    "gaz2014": "Gaz, Flacco, De Luca, ICRA 2014 (via Corke's mdl_lwr); KUKA LWR4 data sheet",
    "ficuciello2015": (
        "fitted to Lambda(q0), Lambda(q_i) of Ficuciello et al. 2015 (seed 000) from the CAD mass "
        "distribution of kuka-isir lwr_description (study.robots.lwr4_fit); KUKA LWR4 data sheet"
    ),
}

# Reference configurations of seed 000 (degrees at the boundary, radians inside).
Q0_DEG = (0.0, 0.0, 0.0, -90.0, 0.0, -45.0, 0.0)  # Section V, stability tests
QI_DEG = (2.35, 22.8, -1.54, -53.2, -3.1, 101.15, 0.0)  # Section VII, writing task


class UnknownInertialSetError(ValueError):
    """An inertial parameter set the robot does not have (the message names the allowed ones)."""


def pen(mass_kg: float, length_m: float, name: str = "pen_tip") -> Tool:
    """A pen and its holder on the flange as one uniform cylinder of radius `PEN_RADIUS_M`.

    The tool point is the pen tip, ``length_m`` along the flange axis; the centre of mass is
    half way; inertia m (3 r^2 + L^2) / 12 across the axis and m r^2 / 2 along it.
    """
    r = PEN_RADIUS_M
    across = mass_kg * (3.0 * r * r + length_m * length_m) / 12.0
    return Tool(
        name=name,
        flange_m=FLANGE_M,
        point_m=(0.0, 0.0, length_m),
        mass_kg=mass_kg,
        com_m=(0.0, 0.0, 0.5 * length_m),
        inertia_kgm2=(across, across, 0.5 * mass_kg * r * r, 0.0, 0.0, 0.0),
        radius_m=r,
    )


def build(inertias: Sequence[LinkInertia], tool: Tool, source: str) -> RobotDescription:
    """The LWR4 kinematics with the given link inertial parameters and tool."""
    if len(inertias) != len(_DH):
        raise ValueError(f"the LWR4 has {len(_DH)} links, got inertial parameters for {len(inertias)}")
    links = tuple(
        Link(
            name=f"a{i + 1}",
            d_m=d,
            a_m=a,
            alpha_rad=alpha,
            mass_kg=mass,
            com_m=com,
            inertia_kgm2=inertia,
            q_min_rad=-_LIMITS_DEG[i] * _DEG,
            q_max_rad=_LIMITS_DEG[i] * _DEG,
            torque_max_nm=_TORQUE_NM[i],
            velocity_max_rad_s=_SPEED_DEG_S[i] * _DEG,
            radius_m=_RADII[i],
            drive_inertia_kgm2=_MOTOR_INERTIA_KGM2[i] / (1.0 + _TORQUE_LOOP_GAIN),
        )
        for i, ((d, a, alpha), (mass, com, inertia)) in enumerate(zip(_DH, inertias, strict=True))
    )
    return RobotDescription(name="lwr4", base_z_m=0.31, links=links, tool=tool, source=source)


def description(*, inertial_set: str = DEFAULT_INERTIAL_SET) -> RobotDescription:
    """The LWR4 with its pen, with the inertial parameters of ``inertial_set``.

    Raises:
        UnknownInertialSetError: ``inertial_set`` is not one of `INERTIAL_SETS`.
    """
    if inertial_set == "gaz2014":
        return build(_GAZ2014, _GAZ2014_PEN, _SOURCES[inertial_set])
    if inertial_set == "ficuciello2015":
        tool = pen(_FICUCIELLO2015_PEN_KG, _FICUCIELLO2015_PEN_M)
        return build(_FICUCIELLO2015, tool, _SOURCES[inertial_set])
    raise UnknownInertialSetError(
        f"unknown LWR4 inertial set {inertial_set!r}; allowed: {', '.join(INERTIAL_SETS)}"
    )


def default_hardware() -> HardwareEffects:
    """Realistic LWR4 hardware effects (see the module docstring for their sources)."""
    return HardwareEffects(
        elastic_joints=True,
        joint_stiffness_nm_per_rad=(15000.0, 15000.0, 10000.0, 10000.0, 8000.0, 5000.0, 5000.0),
        joint_damping_nms_per_rad=(8.0, 8.0, 5.0, 5.0, 3.0, 2.0, 2.0),
        motor_inertia_kgm2=_MOTOR_INERTIA_KGM2,
        torque_loop_gain=_TORQUE_LOOP_GAIN,
        viscous_nms_per_rad=(0.1, 0.1, 0.08, 0.08, 0.05, 0.03, 0.03),
        coulomb_nm=(0.15, 0.15, 0.1, 0.1, 0.06, 0.04, 0.04),
        torque_limits=True,
        delay_steps=1,
        torque_noise_nm=0.05,
        inertia_error_rel=0.05,
    )
