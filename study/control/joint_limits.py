"""Joint-limit avoidance in the null space: a potential that grows inside an activation zone.

Gradient projection of a joint-range function is the classic way to keep a redundant arm off its
joint limits (A. Liegeois, "Automatic supervisory control of the configuration and behavior of
multibody mechanisms", IEEE Trans. SMC 7(12), 1977): the gradient of a function of q is added to
the secondary task and projected into the null space of the main task, where it moves the joints
without moving the tool. Liegeois' function, sum ((q_i - qbar_i) / range_i)^2, pulls every joint
towards the middle of its range all the time, which would fight the DCI of 000 eq. (18) at every
posture; the usual variant (e.g. Chan and Dubey, IEEE TRA 11(2), 1995, who weight by the
gradient only when moving towards a limit; Marchand, Chaumette and Rizzo, IROS 1996, an
activation threshold) lets the term act only near a limit. Here, per joint, with the activation
bounds q_lo = q_min + rho and q_hi = q_max - rho (rho = the margin):

    V(q) = 1/2 k sum_i [ max(0, q_i - q_hi_i)^2 + max(0, q_lo_i - q_i)^2 ]
    tau_jl = -dV/dq = -k [ max(0, q_i - q_hi_i) - max(0, q_lo_i - q_i) ]

V and its gradient are continuous (C^1), zero outside the zones, so the DCI or manipulability
task is untouched at postures away from the limits; inside a zone the torque grows linearly to
k rho at the limit and beyond. `study.control.impedance` adds tau_jl to the (saturated)
secondary-task input u of eq. (10) of 000, so it passes through the same null-space projector
(I - J^T Jdyn^T) and exerts no force at the tool.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class JointLimitAvoidance:
    """The joint-limit term of the null-space task.

    Attributes:
        enabled: Whether the term acts.
        margin_rad: Width rho of the activation zone inside each limit.
        stiffness_nm_per_rad: k of the potential; the torque at the limit is k rho.
    """

    enabled: bool = True
    margin_rad: float = math.radians(15.0)
    stiffness_nm_per_rad: float = 20.0

    def __post_init__(self) -> None:
        if not self.margin_rad > 0:
            raise ValueError(f"joint-limit margin_rad must be > 0, got {self.margin_rad}")
        if self.stiffness_nm_per_rad < 0:
            raise ValueError(
                f"joint-limit stiffness_nm_per_rad must be >= 0, got {self.stiffness_nm_per_rad}"
            )

    def bounds(self, q_min_rad: FloatArray, q_max_rad: FloatArray) -> FloatArray:
        """Activation bounds [q_lo; q_hi], (2, n): the limits moved inwards by the margin.

        A joint whose range is narrower than two margins gets both bounds at its middle (the
        term then centres it). Infinite limits give infinite bounds (never active).
        """
        lo = np.asarray(q_min_rad, dtype=float)
        hi = np.asarray(q_max_rad, dtype=float)
        if lo.shape != hi.shape or np.any(hi < lo):
            raise ValueError("joint limits need q_min <= q_max, one pair per joint")
        q_lo, q_hi = lo + self.margin_rad, hi - self.margin_rad
        narrow = q_lo > q_hi
        with np.errstate(invalid="ignore"):  # inf - inf for unlimited joints, never narrow
            mid = 0.5 * (lo + hi)
        q_lo = np.where(narrow, mid, q_lo)
        q_hi = np.where(narrow, mid, q_hi)
        return np.ascontiguousarray(np.vstack([q_lo, q_hi]))


@njit(cache=True)
def joint_limit_potential(q: FloatArray, bounds: FloatArray, k: float) -> float:
    """V(q) of the module docstring [J], for activation bounds (2, n) and stiffness k."""
    v = 0.0
    for i in range(q.shape[0]):
        over = q[i] - bounds[1, i]
        under = bounds[0, i] - q[i]
        if over > 0.0:
            v += over * over
        if under > 0.0:
            v += under * under
    return 0.5 * k * v


@njit(cache=True)
def joint_limit_torque(q: FloatArray, bounds: FloatArray, k: float) -> FloatArray:
    """tau_jl = -dV/dq (n,) [N m]: pushes each joint in a zone back towards its inner bound."""
    tau = np.zeros(q.shape[0])
    for i in range(q.shape[0]):
        over = q[i] - bounds[1, i]
        under = bounds[0, i] - q[i]
        if over > 0.0:
            tau[i] -= k * over
        if under > 0.0:
            tau[i] += k * under
    return tau
