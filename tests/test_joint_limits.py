"""The joint-limit term of the null-space task (`study.control.joint_limits`, issue 9 item 3).

References: central differences of the potential V(q) (its torque is -dV/dq), the activation
bounds written out by hand (zero torque just inside them, k * depth just beyond), the null-space
property checked with M and J of the control model (no tool acceleration J M^-1 dtau and no
task force Lambda J M^-1 dtau from the term), and a closed loop on the rigid LWR4 in which
nothing but the term acts: joint 6 leaves its zone while the tool stays put.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.control.impedance import ImpedanceController, ImpedanceParams
from study.control.joint_limits import JointLimitAvoidance, joint_limit_potential, joint_limit_torque
from study.control.laws import ImpedanceLaw
from study.robots import lwr4
from study.robots.description import RobotDescription
from study.robots.model import ControlModel
from study.robots.plant import Sensors
from study.sim.sources import ConstantForce

RHO = math.radians(15.0)
K = 20.0


def _bounds(desc: RobotDescription) -> np.ndarray:
    return JointLimitAvoidance(margin_rad=RHO, stiffness_nm_per_rad=K).bounds(desc.q_min, desc.q_max)


def test_bounds_are_the_limits_moved_in_by_the_margin(lwr4_desc: RobotDescription) -> None:
    b = _bounds(lwr4_desc)
    limits = np.radians([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0])  # LWR4 data sheet
    np.testing.assert_allclose(b[0], -limits + RHO)
    np.testing.assert_allclose(b[1], limits - RHO)
    narrow = JointLimitAvoidance(margin_rad=0.5).bounds(np.array([-0.2, -np.inf]), np.array([0.4, np.inf]))
    np.testing.assert_allclose(narrow[:, 0], [0.1, 0.1])  # narrower than two margins: its middle
    assert narrow[0, 1] == -np.inf and narrow[1, 1] == np.inf
    with pytest.raises(ValueError, match="margin_rad"):
        JointLimitAvoidance(margin_rad=0.0)
    with pytest.raises(ValueError, match="q_min <= q_max"):
        JointLimitAvoidance().bounds(np.array([1.0]), np.array([0.0]))


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_torque_is_minus_the_gradient_of_the_potential(lwr4_desc: RobotDescription, seed: int) -> None:
    """Postures with joints in both zones and in between; central differences of V."""
    b = _bounds(lwr4_desc)
    rng = np.random.default_rng(seed)
    lo, hi = lwr4_desc.q_min, lwr4_desc.q_max
    q = rng.uniform(lo, hi)
    q[:3] = hi[:3] - rng.uniform(0.01, 0.9 * RHO, 3)  # upper zones
    q[3:5] = lo[3:5] + rng.uniform(0.01, 0.9 * RHO, 2)  # lower zones
    tau = joint_limit_torque(q, b, K)
    eps = 1e-7
    num = np.array(
        [
            (joint_limit_potential(q + eps * e, b, K) - joint_limit_potential(q - eps * e, b, K)) / (2 * eps)
            for e in np.eye(7)
        ]
    )
    np.testing.assert_allclose(tau, -num, rtol=1e-6, atol=1e-7)
    assert (tau[:3] < 0).all() and (tau[3:5] > 0).all()  # away from each limit


def test_term_acts_only_beyond_its_activation_bound(lwr4_desc: RobotDescription) -> None:
    b = _bounds(lwr4_desc)
    q6_on = math.radians(120.0) - RHO  # joint 6 of the LWR4: limit 120 deg
    q = np.zeros(7)
    for dq6, expected in ((-1e-4, 0.0), (1e-4, -K * 1e-4), (RHO, -K * RHO), (RHO + 0.01, -K * (RHO + 0.01))):
        q[5] = q6_on + dq6
        tau = joint_limit_torque(q, b, K)
        assert tau[5] == pytest.approx(expected, abs=1e-12)
        assert np.count_nonzero(np.delete(tau, 5)) == 0
    q[5] = -q6_on - 1e-4  # the lower zone pushes up
    assert joint_limit_torque(q, b, K)[5] == pytest.approx(K * 1e-4)
    assert joint_limit_potential(np.zeros(7), b, K) == 0.0


def _torque(model: ControlModel, q: np.ndarray, enabled: bool) -> np.ndarray:
    params = ImpedanceParams(
        law=ImpedanceLaw(damping_ns_per_m=(60.0,) * 3, mass_kg=(1.1,) * 3),
        force_source="ideal",
        null_space="none",
        joint_limits=JointLimitAvoidance(enabled=enabled, margin_rad=RHO, stiffness_nm_per_rad=K),
    )
    ctrl = ImpedanceController(model, params, 0.001, np.random.default_rng(0))
    z = np.zeros(7)
    sensors = Sensors(0.0, q, z, z, np.zeros(6), np.zeros(3))
    ctrl.reset(sensors)
    return np.array(ctrl.step(sensors).command)


def test_the_term_exerts_no_force_at_the_tool(lwr4_model: ControlModel) -> None:
    """The torque the term adds to the impedance controller's command accelerates no tool
    coordinate (J M^-1 dtau = 0) and is no task force (Lambda J M^-1 dtau = 0, eq. (3) of 000),
    M the inertia the torque accelerates: the link side's plus each joint's drive inertia
    B / (1 + k_T), from the hardware's numbers."""
    q = np.radians([2.35, 22.8, -1.54, -53.2, -3.1, 113.0, 0.0])  # joint 6 8 deg into its zone
    dtau = _torque(lwr4_model, q, True) - _torque(lwr4_model, q, False)
    terms = lwr4_model.update(q, np.zeros(7))
    hw = lwr4.default_hardware()
    M = terms.M + np.diag(np.asarray(hw.motor_inertia_kgm2) / (1.0 + hw.torque_loop_gain))
    Minv_dtau = np.linalg.solve(M, dtau)
    tool_acc = terms.J @ Minv_dtau
    force = np.linalg.inv(terms.J @ np.linalg.solve(M, terms.J.T)) @ tool_acc
    assert np.linalg.norm(dtau) > 0.5 * K * math.radians(8.0)  # the term acts...
    assert np.linalg.norm(tool_acc) < 1e-9 * np.linalg.norm(Minv_dtau)  # ...but not at the tool
    assert np.linalg.norm(force) < 1e-9 * np.linalg.norm(dtau)
    assert Minv_dtau[5] < 0  # it decelerates joint 6 away from its limit


@pytest.mark.parametrize("enabled", [True, False])
def test_near_a_limit_the_term_moves_the_joint_away_without_moving_the_tool(
    lwr4_desc: RobotDescription, enabled: bool
) -> None:
    """Rigid LWR4 at rest with joint 6 at 118 deg (2 deg from its limit) and no other input:
    with the term, joint 6 leaves its 15 deg zone in the null space; without it, it stays."""
    from study.robots.plant import TorquePlant
    from study.sim.engine import run_loop
    from study.sim.recorder import Recorder

    q0 = np.radians([2.35, 22.8, -1.54, -53.2, -3.1, 118.0, 0.0])
    params = ImpedanceParams(
        law=ImpedanceLaw(damping_ns_per_m=(60.0,) * 3, mass_kg=(1.1,) * 3),
        force_source="ideal",
        null_space="none",
        joint_limits=JointLimitAvoidance(enabled=enabled),
    )
    plant = TorquePlant(lwr4_desc, lwr4.default_hardware().rigid(), 0.001, 1, np.random.default_rng(0))
    plant.reset(q0)
    ctrl = ImpedanceController(ControlModel(lwr4_desc), params, 0.001, np.random.default_rng(0))
    rec = Recorder(3002, 7)
    res = run_loop(plant, ctrl, ConstantForce(np.zeros(3)), 3.0, recorder=rec)
    assert res.status == "completed", res.reason
    x = np.column_stack([rec.column(c) for c in ("x_m", "y_m", "z_m")])
    drift = float(np.linalg.norm(x - x[0], axis=1).max())
    if enabled:
        assert plant.q[5] < math.radians(120.0) - RHO + math.radians(1.0)  # at the zone's edge
    else:
        assert plant.q[5] == pytest.approx(q0[5], abs=math.radians(0.5))
    assert drift < 1e-3  # the tool stays within a millimetre
