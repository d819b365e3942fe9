"""Tests of `study.robots.equilibrium`: the static state a plant starts from."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from study.robots.equilibrium import passive_hinges, settle_at_rest

MASS_KG, LENGTH_M, G = 2.0, 0.8, 9.81

# An actuated hinge about y at the origin; on it a passive spring hinge (also about y) and a point
# mass at LENGTH_M along x, with a force sensor at the hinge. Horizontal at q = 0: gravity bends
# the spring by phi with k phi = m g L cos(phi), and the arm joint holds -m g L cos(phi).
_MJCF = f"""
<mujoco>
  <option gravity="0 0 -{G}" timestep="0.001"/>
  <worldbody>
    <body name="arm">
      <joint name="arm" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-3"/>
      <body name="tip">
        <joint name="bend" type="hinge" axis="0 1 0" stiffness="{{k}}"/>
        <site name="root"/>
        <inertial pos="{LENGTH_M} 0 0" mass="{MASS_KG}" diaginertia="1e-4 1e-4 1e-4"/>
      </body>
    </body>
  </worldbody>
  <sensor><force site="root"/></sensor>
</mujoco>
"""


def _model(k: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(_MJCF.replace("{k}", repr(k)))
    return model, mujoco.MjData(model)


@pytest.mark.parametrize("k", [50.0, 1e3, 1e6])
def test_bending_hinge_settles_at_the_analytic_static_deflection(k: float) -> None:
    """phi from k phi = m g L cos(phi) (scipy brentq), holding torque m g L cos(phi)."""
    model, data = _model(k)
    arm = np.array([0], dtype=np.int64)
    gravity = settle_at_rest(model, data, arm)
    phi = brentq(lambda p: k * p - MASS_KG * G * LENGTH_M * np.cos(p), 0.0, np.pi / 2, xtol=1e-15)
    assert data.qpos[1] == pytest.approx(phi, rel=1e-9, abs=1e-14)
    # A positive angle about +y turns +x towards -z, as gravity does: the joint holds it back.
    assert gravity[0] == pytest.approx(-MASS_KG * G * LENGTH_M * np.cos(phi), rel=1e-9)
    np.testing.assert_allclose(data.qacc, 0.0, atol=1e-9)  # at rest
    # The sensor between the arm and the tip carries the tip's weight (a free fall would read 0).
    assert np.linalg.norm(data.sensordata) == pytest.approx(MASS_KG * G, rel=1e-9)


def test_stays_at_rest_when_stepped() -> None:
    model, data = _model(1e3)
    arm = np.array([0], dtype=np.int64)
    settle_at_rest(model, data, arm)
    q = data.qpos.copy()
    for _ in range(200):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.qpos, q, atol=1e-10)


def test_passive_hinges_exclude_the_arm_joints() -> None:
    model, _ = _model(1e3)
    qadr, vadr, stiffness = passive_hinges(model, np.array([0], dtype=np.int64))
    assert list(qadr) == [1] and list(vadr) == [1]
    assert list(stiffness) == [1e3]


def test_a_hinge_too_soft_to_hold_its_link_is_reported() -> None:
    """k = 2 N m/rad against m g L = 15.7 N m: phi = m g L cos(phi) / k no longer contracts."""
    model, data = _model(2.0)
    with pytest.raises(RuntimeError, match="did not converge"):
        settle_at_rest(model, data, np.array([0], dtype=np.int64), max_iter=30)
