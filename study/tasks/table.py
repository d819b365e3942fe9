"""The writing surface: a horizontal table the pen touches, as an environment force.

A unilateral spring-damper normal to the plane z = z_table (paper on a desk) plus Coulomb friction
of the marker on the paper, smoothed near zero speed. It is an environment, not the subject: its
force is applied to the tool but is not part of the force the human exerts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from study.fp_order import hypot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Table:
    """Horizontal contact plane.

    Attributes:
        z_m: Height of the paper [m].
        stiffness_n_per_m: Contact stiffness (desk, paper and felt tip).
        damping_ns_per_m: Contact damping (acts only while in contact).
        friction: Coulomb coefficient of the marker on the paper.
        slip_speed_m_s: Speed below which friction is scaled down linearly (smoothing).
    """

    z_m: float
    stiffness_n_per_m: float = 2.0e4
    damping_ns_per_m: float = 100.0
    friction: float = 0.2
    slip_speed_m_s: float = 0.005

    def __post_init__(self) -> None:
        if self.stiffness_n_per_m <= 0 or self.damping_ns_per_m < 0 or self.friction < 0:
            raise ValueError("table stiffness must be > 0, damping and friction >= 0")

    def force(self, x: FloatArray, v: FloatArray) -> FloatArray:
        """Force of the table on the pen tip at x [m] moving at v [m/s], (3,) [N]: the normal
        force max(k depth - d v_z, 0) while in contact, and the friction -mu N min(|v_xy| /
        v_slip, 1) v_xy / |v_xy| (`table_force`, one compiled call per control step)."""
        out = np.zeros(3)
        table_force(
            self.z_m, self.stiffness_n_per_m, self.damping_ns_per_m, self.friction, self.slip_speed_m_s,
            x, v, out,
        )  # fmt: skip
        return out

    def in_contact(self, x: FloatArray, tol_m: float = 0.0005) -> bool:
        """Pen on the paper (within ``tol_m`` of the surface or pressed into it)."""
        return float(x[2]) <= self.z_m + tol_m


@njit(cache=True)
def table_force(
    z_m: float, stiffness: float, damping: float, friction: float, slip_speed: float,
    x: FloatArray, v: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """`Table.force` into ``out`` (3,), left as it is (zero) out of contact; the speed in the
    plane as CPython's ``math.hypot`` computes it (`study.fp_order.hypot`)."""
    depth = z_m - x[2]
    if depth <= 0.0:
        return
    normal = max(stiffness * depth - damping * v[2], 0.0)
    speed = hypot(v[0], v[1])
    out[2] = normal
    if speed > 0.0 and friction > 0.0:
        scale = friction * normal * min(speed / slip_speed, 1.0) / speed
        out[0] = -scale * v[0]
        out[1] = -scale * v[1]
