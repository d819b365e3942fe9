"""Tests of the industrial joint position loop of `PositionPlant` on the Smart Six."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from study.robots import smartsix
from study.robots.compliance import equivalent_stiffness
from study.robots.model import ControlModel
from study.robots.position_plant import PositionLoopParams, PositionPlant

DT = 0.002


def _plant(elastic: bool, loop: PositionLoopParams | None = None) -> PositionPlant:
    hw = smartsix.default_hardware()
    plant = PositionPlant(
        smartsix.description(flexible_forearm=elastic),
        hw if elastic else hw.rigid(),
        DT,
        4,
        np.random.default_rng(0),
        loop=loop,
        flexible_links=elastic,
    )
    plant.reset(smartsix.table2_postures()["P3"])
    return plant


def _sine_gain(plant: PositionPlant, joint: int, freq_hz: float, amp_rad: float = 1e-3) -> float:
    """|q_j / q_ref_j| at freq_hz from a least-squares fit of the steady sinusoid."""
    q0 = plant.q
    w = 2 * np.pi * freq_hz
    n = int((0.3 + 4 / freq_hz) / DT)
    t = np.arange(n) * DT
    y = np.empty(n)
    zero = np.zeros(3)
    for k in range(n):
        ref = q0.copy()
        ref[joint] += amp_rad * np.sin(w * t[k])
        plant.step(ref, zero)
        y[k] = plant.q[joint] - q0[joint]
    tt = t + DT
    keep = tt > 0.3
    X = np.column_stack([np.sin(w * tt[keep]), np.cos(w * tt[keep]), np.ones(keep.sum())])
    c = np.linalg.lstsq(X, y[keep], rcond=None)[0]
    return float(np.hypot(c[0], c[1]) / amp_rad)


def test_rest_is_an_equilibrium() -> None:
    for elastic in (False, True):
        plant = _plant(elastic)
        q0 = plant.q
        for _ in range(100):
            plant.step(q0, np.zeros(3))
        np.testing.assert_allclose(plant.q, q0, atol=2e-5)


@pytest.mark.parametrize("elastic", [False, True])
def test_step_of_reference_settles(elastic: bool) -> None:
    plant = _plant(elastic)
    q0 = plant.q
    ref = q0 + np.array([0.0, 0.005, -0.005, 0.0, 0.005, 0.0])
    history = []
    for _ in range(200):
        plant.step(ref, np.zeros(3))
        history.append(plant.q - q0)
    err = np.array(history) - (ref - q0)
    assert np.abs(err[100:]).max() < 1e-4  # settled within 2 % after 0.2 s
    assert np.abs(err[:, 1]).max() <= 0.005 * 1.5  # overshoot below 50 %


@pytest.mark.parametrize(("elastic", "joint"), [(False, 0), (False, 1), (False, 2), (True, 1)])
def test_position_loop_bandwidth_is_10_to_20_hz(elastic: bool, joint: int) -> None:
    """-3 dB between 10 and 20 Hz (documented: about 13-18 Hz), 10-20 x human dynamics."""
    assert _sine_gain(_plant(elastic), joint, 2.0) == pytest.approx(1.0, abs=0.03)
    assert _sine_gain(_plant(elastic), joint, 10.0) > 0.707
    assert _sine_gain(_plant(elastic), joint, 25.0) < 0.707


def test_static_tool_deflection_matches_equivalent_stiffness() -> None:
    """With the motors held by the loop, a tool force deflects joints and forearm by C_ee F."""
    plant = _plant(True)
    q0 = plant.q
    x_free = None
    force = np.array([60.0, 0.0, 0.0])
    for f in (np.zeros(3), force):
        for _ in range(600):
            plant.step(q0, f)
        x, _ = plant.tool_state()
        if x_free is None:
            x_free = x
    assert x_free is not None
    dx = plant.tool_state()[0] - x_free
    cm = ControlModel(plant.desc)
    k_r = equivalent_stiffness(cm, q0, plant.K)
    assert dx[0] == pytest.approx(force[0] / k_r[0], rel=0.05)


def test_rejects_wrong_command_shape() -> None:
    plant = _plant(False)
    with pytest.raises(ValueError, match="6 joint angles"):
        plant.step(np.zeros(5), np.zeros(3))


def _period_state(p: PositionPlant) -> np.ndarray:
    d = p.mj_data
    return np.concatenate([d.qpos, d.qvel, p.theta, p.dtheta, p.tau_joint, p._integral, p._ref])


@pytest.mark.parametrize("elastic", [True, False])
@pytest.mark.parametrize("limits", [True, False])
def test_native_period_equals_the_numpy_loop_bit_for_bit(elastic: bool, limits: bool) -> None:
    """The control period in one kernel (`_position_period`, MuJoCo's C ``mj_step``) leaves the
    state of the numpy loop (`ArmPlant._advance` with `_actuate`) to the last bit: elastic and
    rigid joints, with and without the torque limits (references far enough to saturate them),
    a velocity feed-forward, and a reset in between."""
    from study.robots import mj_native

    if not mj_native.AVAILABLE:
        pytest.skip("MuJoCo's C mj_step is not reachable from numba with these bindings")
    loop = PositionLoopParams(velocity_feedforward=0.5)
    native, numpy_loop = _plant(elastic, loop), _plant(elastic, loop)
    for p in (native, numpy_loop):
        p.hw = dataclasses.replace(p.hw, torque_limits=limits)
    numpy_loop.native_step = False
    assert native.native_step
    rng = np.random.default_rng(4)
    q0 = native.q
    saturated = 0
    for k in range(400):
        step = 0.3 if 150 <= k < 170 else 0.0
        ref = q0 + 0.05 * np.sin(0.02 * k) + step + rng.normal(0.0, 1e-4, q0.shape)
        force = rng.normal(0.0, 5.0, 3)
        native.step(ref, force)
        numpy_loop.step(ref, force)
        saturated += int(np.any(np.abs(native.tau_joint) >= native.tau_max * 0.999))
        if k == 300:
            native.reset(q0)
            numpy_loop.reset(q0)
        a, b = (_period_state(p) for p in (native, numpy_loop))
        assert a.tobytes() == b.tobytes(), f"period {k}"
    assert native.time_s == numpy_loop.time_s > 0.19
    if limits:
        assert saturated > 0  # the clipping and the conditional integration ran
