"""The elastic joints of the LWR4 plant: frequency and damping of each joint's motor mode.

Reference: with the link held still, the motor of an elastic joint under the torque loop of
`TorquePlant` obeys B/(1 + k_T) theta'' + D theta' + K theta = 0, whose poles (eigenvalues of the
companion matrix) give the natural frequency and damping ratio; the plant's transmission kernel,
integrated at the LWR4's 0.25 ms sub-step, must show that frequency and the logarithmic decrement
of that ratio. Joints 1-4 of the default LWR4 ring at 43.6 Hz with zeta ~ 0.07: the "45 Hz
vibration" of the hconst writing trials (docs/acceptance.md, writing trials lost to the robot).
"""

from __future__ import annotations

import numpy as np
import pytest

from study.robots import lwr4
from study.robots.plant import _transmission_substep


def _mode(k: float, b: float, gain: float, d: float) -> tuple[float, float]:
    """(natural frequency [Hz], damping ratio) of the motor mode from its poles."""
    b_eff = b / (1.0 + gain)
    s = np.linalg.eigvals(np.array([[0.0, 1.0], [-k / b_eff, -d / b_eff]]))[0]
    return float(abs(s) / (2 * np.pi)), float(-s.real / abs(s))


def _free_vibration(joint: int) -> tuple[float, float]:
    """(frequency [Hz], damping ratio) measured on the kernel's free vibration, link held."""
    hw = lwr4.default_hardware()
    K = np.array([hw.joint_stiffness_nm_per_rad[joint]])
    D = np.array([hw.joint_damping_nms_per_rad[joint]])
    B = np.array([hw.motor_inertia_kgm2[joint]])
    theta, dtheta = np.array([1e-3]), np.zeros(1)
    qpos, qvel, qfrc = np.zeros(1), np.zeros(1), np.zeros(1)
    idx = np.zeros(1, dtype=np.int64)
    tau_d, tau_j = np.zeros(1), np.zeros(1)
    h, gain = 0.00025, hw.torque_loop_gain
    x = np.empty(4000)
    for i in range(x.size):
        _transmission_substep(K, D, B, theta, dtheta, qpos, qvel, qfrc, idx, idx, tau_d, gain, h, tau_j)
        x[i] = theta[0]
    peaks = [i for i in range(1, x.size - 1) if x[i - 1] < x[i] >= x[i + 1] and x[i] > 0]
    delta = np.log(x[peaks[0]] / x[peaks[1]])
    zeta = delta / np.sqrt(4 * np.pi**2 + delta**2)
    f_damped = 1.0 / ((peaks[1] - peaks[0]) * h)
    return f_damped / np.sqrt(1 - zeta**2), zeta


@pytest.mark.parametrize("joint", range(7))
def test_transmission_rings_at_its_analytic_frequency_and_damping(joint: int) -> None:
    hw = lwr4.default_hardware()
    f_ref, zeta_ref = _mode(
        hw.joint_stiffness_nm_per_rad[joint],
        hw.motor_inertia_kgm2[joint],
        hw.torque_loop_gain,
        hw.joint_damping_nms_per_rad[joint],
    )
    f, zeta = _free_vibration(joint)
    assert f == pytest.approx(f_ref, rel=0.02)
    assert zeta == pytest.approx(zeta_ref, rel=0.03)
    if joint < 4:  # the big joints: the 45 Hz of the hconst vibration, lightly damped
        assert 43.0 < f_ref < 44.5 and zeta_ref < 0.08
