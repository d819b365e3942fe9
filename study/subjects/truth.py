"""The arm a synthetic subject really has: the truth an identification is measured against.

For a subject, a posture (the hand at rest at ``hand_m``) and a co-contraction level sigma, the
local impedance of 001 eq. (1) in the horizontal x-y plane of the pulses, computed from the
subject's parameters alone (never from simulated data):

* K: the x-y block of K_h = R diag(k) R^T (`study.subjects.arm.ArmImpedance.matrices`), R toward
  the shoulder from the hand, k = b1 xi^2 + b2 xi + b3 + a sigma per principal axis with xi the
  hand's offset from the posture the quadratics are centred on (the seat's reference; 0 when the
  subject is seated for the posture itself). This is the local stiffness dF/dx at rest: the
  derivative of R(x) diag(k(xi(x))) R(x)^T (x_t - x) at x = x_t is -K (the terms in dR/dx and
  dk/dxi multiply x_t - x = 0).
* D: the x-y block of R diag(delta sqrt(k)) R^T.
* M: the hand mass, isotropic.

The truth is the arm (what 001 eq. (1) models and the stability design of 001 Section 4 uses),
not the handle: the grip in series (``grip_stiffness_n_per_m``, ``grip_damping_ns_per_m``) and
the share of the stiffness behind the reflex delay are reported beside it, as properties of the
subject, not folded into K.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from study.subjects.arm import principal_frame
from study.subjects.params import SubjectParams

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ArmTruth:
    """The arm's local impedance in the x-y plane (base frame).

    Attributes:
        K: Stiffness (2, 2) [N/m].
        D: Damping (2, 2) [N s/m].
        M: Hand mass (2, 2) [kg].
        grip_stiffness_n_per_m, grip_damping_ns_per_m: The grip in series with the hand.
        reflex_fraction: Share of K acting through the involuntary delay.
        involuntary_delay_s: That delay [s].
    """

    K: FloatArray
    D: FloatArray
    M: FloatArray
    grip_stiffness_n_per_m: float
    grip_damping_ns_per_m: float
    reflex_fraction: float
    involuntary_delay_s: float


def arm_truth(
    params: SubjectParams,
    hand_m: FloatArray,
    sigma: float,
    shoulder_m: FloatArray | None = None,
    reference_m: FloatArray | None = None,
) -> ArmTruth:
    """The subject's arm at rest with the hand at ``hand_m`` (3,) [m] and co-contraction sigma.

    Args:
        params: The subject.
        hand_m: Hand (= handle) position at rest, base frame [m].
        sigma: Co-contraction level in [0, 1].
        shoulder_m: Shoulder position [m]; default: the reference posture plus the parameters'
            shoulder offset (as `study.subjects.subject.Subject.reset` places it).
        reference_m: The posture the subject's quadratics k(xi) are centred on, xi = R_ref^T
            (hand - reference) (001 eq. (2); the seat of `study.tasks.identification.seat`);
            default: the hand itself (xi = 0, k = b3 + a sigma).
    """
    if not 0.0 <= sigma <= 1.0:
        raise ValueError(f"sigma must lie in [0, 1], got {sigma}")
    hand = np.asarray(hand_m, dtype=float)
    ref = hand if reference_m is None else np.asarray(reference_m, dtype=float)
    shoulder = ref + params.shoulder_offset_m if shoulder_m is None else np.asarray(shoulder_m, dtype=float)
    K, D, _ = params.arm().matrices(hand, shoulder, principal_frame(ref, shoulder), ref, sigma)
    return ArmTruth(
        K=K[:2, :2].copy(),
        D=D[:2, :2].copy(),
        M=params.hand_mass_kg * np.eye(2),
        grip_stiffness_n_per_m=params.grip_stiffness_n_per_m,
        grip_damping_ns_per_m=params.grip_damping_ns_per_m,
        reflex_fraction=params.reflex_fraction,
        involuntary_delay_s=params.involuntary_delay_s,
    )


def principal_stiffness(K: FloatArray) -> tuple[float, float, float]:
    """(k_major, k_minor [N/m], orientation of the major axis [deg] in (-90, 90]) of the symmetric
    part of a 2 x 2 stiffness (001 Section 5.1.2: the ellipse of Fig. 12)."""
    S = 0.5 * (np.asarray(K, dtype=float) + np.asarray(K, dtype=float).T)
    w, V = np.linalg.eigh(S)
    major = V[:, 1]
    angle = math.degrees(math.atan2(float(major[1]), float(major[0])))
    if angle <= -90.0:
        angle += 180.0
    elif angle > 90.0:
        angle -= 180.0
    return float(w[1]), float(w[0]), angle


def angle_difference_deg(a_deg: float, b_deg: float) -> float:
    """|a - b| between two axis orientations (defined modulo 180 deg), in [0, 90]."""
    d = abs(a_deg - b_deg) % 180.0
    return min(d, 180.0 - d)
