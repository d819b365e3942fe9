"""Damping of the elastic joints (`study.robots.hardware.transmission_damping`, issue 9 item 3).

References: the damping ratio of the linear motor mode B/(1 + k_T) theta'' + D theta' + K theta = 0
from the eigenvalues of its companion matrix, and the logarithmic decrement of a free vibration
integrated by the plant's own transmission kernel with the link held still.
"""

from __future__ import annotations

import numpy as np
import pytest

from study.robots import lwr4
from study.robots.hardware import transmission_damping
from study.robots.plant import _transmission_substep


def _zeta_from_eigenvalues(k: float, b: float, gain: float, d: float) -> float:
    """zeta = -Re(s) / |s| of the motor mode's poles."""
    b_eff = b / (1.0 + gain)
    s = np.linalg.eigvals(np.array([[0.0, 1.0], [-k / b_eff, -d / b_eff]]))
    return float(-s[0].real / abs(s[0]))


@pytest.mark.parametrize("zeta", [0.0, 0.07, 0.15, 0.5])
def test_damping_gives_the_requested_ratio(zeta: float) -> None:
    hw = lwr4.default_hardware()
    k, b, g = hw.joint_stiffness_nm_per_rad, hw.motor_inertia_kgm2, hw.torque_loop_gain
    d = transmission_damping(k, b, g, zeta)
    for ki, bi, di in zip(k, b, d, strict=True):
        assert _zeta_from_eigenvalues(ki, bi, g, di) == pytest.approx(zeta, abs=1e-12)
    with pytest.raises(ValueError, match="damping_ratio"):
        transmission_damping(k, b, g, -0.01)


def test_lwr4_joint_modes_are_damped_at_0_15() -> None:
    """The default LWR4: every joint's vibration mode at zeta = 0.15 (a bare harmonic drive's
    ~0.07 let a 45 Hz vibration stop hconst writing trials; docs/acceptance.md)."""
    hw = lwr4.default_hardware()
    rows = zip(
        hw.joint_stiffness_nm_per_rad, hw.motor_inertia_kgm2, hw.joint_damping_nms_per_rad, strict=True
    )
    for k, b, d in rows:
        assert _zeta_from_eigenvalues(k, b, hw.torque_loop_gain, d) == pytest.approx(0.15, abs=1e-9)


@pytest.mark.parametrize("joint", [0, 5])
def test_plant_transmission_decays_with_the_ratio(joint: int) -> None:
    """Free vibration of the motor against a held link, integrated by `_transmission_substep`
    at the LWR4's sub-step (0.25 ms): successive peaks decay by exp(-2 pi zeta / sqrt(1 - zeta^2))."""
    hw = lwr4.default_hardware()
    K = np.array([hw.joint_stiffness_nm_per_rad[joint]])
    D = np.array([hw.joint_damping_nms_per_rad[joint]])
    B = np.array([hw.motor_inertia_kgm2[joint]])
    theta, dtheta = np.array([1e-3]), np.zeros(1)
    qpos, qvel, qfrc = np.zeros(1), np.zeros(1), np.zeros(1)
    idx = np.zeros(1, dtype=np.int64)
    tau_d, tau_j = np.zeros(1), np.zeros(1)
    h, gain = 0.00025, hw.torque_loop_gain
    trace = []
    for _ in range(4000):
        _transmission_substep(K, D, B, theta, dtheta, qpos, qvel, qfrc, idx, idx, tau_d, gain, h, tau_j)
        trace.append(theta[0])
    x = np.array(trace)
    peaks = [x[i] for i in range(1, len(x) - 1) if x[i - 1] < x[i] >= x[i + 1] and x[i] > 0]
    delta = np.log(peaks[0] / peaks[1])
    zeta = delta / np.sqrt(4 * np.pi**2 + delta**2)
    assert zeta == pytest.approx(0.15, rel=0.03)
