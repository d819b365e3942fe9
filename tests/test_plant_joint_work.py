"""The elastic torque plant's fused sub-step (`TorquePlant._joint_work`, `_transmission_rows`)
against the plain numpy transmission of `ArmPlant._advance` (the elastic joint of the module
docstring, tau_J = K (theta - q) + D (dtheta - dq), B ddtheta = tau_m - tau_J, with the LWR torque
loop tau_m = tau_d + k_T (tau_d - tau_J)), including a reset and a rebound ``theta`` in between."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from study.robots import lwr4
from study.robots.plant import ArmPlant, TorquePlant

Q0 = np.deg2rad([0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0])


def _plant() -> TorquePlant:
    plant = TorquePlant(lwr4.description(), lwr4.default_hardware(), 0.001, 4, np.random.default_rng(0))
    assert plant.hw.elastic_joints
    plant.reset(Q0)
    return plant


def _numpy_step(plant: TorquePlant, command: np.ndarray, force: np.ndarray) -> None:
    """One control period through the base class's numpy sub-steps (the reference)."""
    plant._f_applied = force
    ArmPlant._apply_and_advance(plant, command, force)


def _state(plant: TorquePlant) -> np.ndarray:
    d = plant.mj_data
    return np.concatenate([d.qpos, d.qvel, plant.theta, plant.dtheta, plant.tau_joint])


def test_fused_substeps_follow_the_numpy_transmission() -> None:
    fused, ref = _plant(), _plant()
    rng = np.random.default_rng(3)
    hold = fused.tau_joint.copy()
    for k in range(200):
        command = hold + rng.normal(0.0, 0.05, hold.shape)
        force = rng.normal(0.0, 2.0, 3)
        fused._apply_and_advance(command, force)
        _numpy_step(ref, command, force)
        if k == 80:  # theta rebound from outside (as reset does): the work rows follow it
            fused.theta = fused.theta + 1e-3
            ref.theta = ref.theta + 1e-3
        if k == 150:
            fused.reset(Q0)
            ref.reset(Q0)
        np.testing.assert_allclose(_state(fused), _state(ref), rtol=1e-9, atol=1e-12)
    assert np.abs(fused.dtheta).max() > 1e-3  # the rotors moved


def test_tau_joint_is_a_fresh_array_each_period() -> None:
    plant = _plant()
    first = plant.tau_joint
    plant.step(first.copy(), np.zeros(3))
    kept = plant.tau_joint.copy()
    held = plant.tau_joint
    plant.step(first.copy() + 1.0, np.zeros(3))
    assert plant.tau_joint is not held
    np.testing.assert_array_equal(held, kept)  # a reading taken earlier is not overwritten


def test_native_period_equals_the_bindings_loop_bit_for_bit() -> None:
    """The control period in one kernel calling MuJoCo's C ``mj_step`` (`study.robots.mj_native`)
    leaves the same state, to the last bit, as the Python loop over the binding's
    ``mujoco.mj_step`` (including a reset in between)."""
    from study.robots import mj_native

    if not mj_native.AVAILABLE:
        pytest.skip("MuJoCo's C mj_step is not reachable from numba with these bindings")
    native, loop = _plant(), _plant()
    loop.native_step = False
    assert native.native_step
    rng = np.random.default_rng(11)
    hold = native.tau_joint.copy()
    for k in range(300):  # a joint PD about Q0, a noisy command and a random push at the tool
        q, dq = native.sense().q, native.sense().dq
        command = hold - 50.0 * (q - Q0) - 5.0 * dq + rng.normal(0.0, 0.1, hold.shape)
        force = rng.normal(0.0, 2.0, 3)
        native.step(command, force)
        loop.step(command, force)
        if k == 200:
            native.reset(Q0)
            loop.reset(Q0)
        assert _state(native).tobytes() == _state(loop).tobytes(), f"period {k}"
    assert native.time_s == loop.time_s > 0.09  # no divergence and reset by MuJoCo
    assert not native.mj_data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
    assert np.abs(native.mj_data.qvel).max() > 1e-3  # the arm moved
