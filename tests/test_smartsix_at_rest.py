"""The Smart Six starts at rest, rigid or not, at any posture (issue 9, section 5).

Built as the runner builds a trial (`build_plant_and_controller` from force-step.toml with
``--set`` overrides), with no force applied: the admittance loop must see a zero F/T reading and
hold the joints still for the first 100 ms. Before the fix the rigid robot stopped at 6 ms with a
force limit of 150-420 N in every Table 2 posture (its links kept their bending hinges, released
undeflected, with the joint loop at the 500 Hz link rate), and every variant read the tool's
weight (9.6 N at P3) on the first sample because the state was forwarded in free fall.

Tolerances. The simulated F/T sensor of the Smart Six is noise-free (what the admittance reads is
the MuJoCo sensor with the tool's weight removed), so the reference is exactly 0 and the
tolerance is numerical. The rigid robot is an exact equilibrium: 1e-6 N and 1e-6 rad/s. The
elastic robot has one true model mismatch: the controller's gravity model (rigid Pinocchio)
ignores the forearm's static bending (g differs by 4e-4 N m on joint 2), which the velocity PI
integrates away; 1 mN and 1e-4 rad/s bound it (measured below 3e-5 N and 3e-6 rad/s over 16
postures). 1 mN is 1/5000 of the 5 N step of force-step.toml; through the admittance damping of
20 N s/m it would drift the reference by 0.05 mm/s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from study.protocols import load_protocol
from study.robots import lwr4, smartsix
from study.robots.plant import TorquePlant
from study.runner import build_plant_and_controller, trials

PROTOCOL = Path(__file__).resolve().parent.parent / "protocols" / "force-step.toml"
STEPS_100_MS = 50  # 500 Hz

_DESC = smartsix.description()
_RNG = np.random.default_rng(20240609)
#: Postures no protocol file uses: uniform inside the joint ranges.
RANDOM_DEG = [np.degrees(_RNG.uniform(_DESC.q_min, _DESC.q_max)) for _ in range(4)]
POSTURES_DEG = {
    **{name: np.degrees(q) for name, q in smartsix.table2_postures().items()},
    "robot-default": np.array([0.0, 0.0, -90.0, 0.0, 90.0, 0.0]),
    **{f"random{i}": q for i, q in enumerate(RANDOM_DEG)},
}


def _run_at_rest(q_deg: np.ndarray, rigid: bool) -> tuple[np.ndarray, np.ndarray]:
    """|F/T force| [N] and max |dq| [rad/s] per control period over the first 100 ms."""
    overrides = [
        "robot.name=smartsix",
        f"robot.rigid={'true' if rigid else 'false'}",
        "controller.kind=admittance",
        "robot.q0_deg=" + ",".join(f"{x:.9g}" for x in q_deg),
        "controller.null_space=none",
        "controller.force_source=sensor",
        "force.newton=0",
    ]
    spec = next(trials(load_protocol(PROTOCOL, overrides)))
    plant, controller = build_plant_and_controller(spec, np.random.default_rng(0))
    sensors = plant.sense()
    controller.reset(sensors)
    force, speed = np.empty(STEPS_100_MS), np.empty(STEPS_100_MS)
    for k in range(STEPS_100_MS):
        sensors = plant.sense()
        force[k] = np.linalg.norm(sensors.wrench_ft[:3])
        speed[k] = np.abs(sensors.dq).max()
        plant.step(controller.step(sensors).command, np.zeros(3))
    np.testing.assert_allclose(plant.sense().q, np.deg2rad(q_deg), atol=1e-7)
    return force, speed


@pytest.mark.parametrize("rigid", [True, False], ids=["rigid", "elastic"])
@pytest.mark.parametrize("posture", list(POSTURES_DEG))
def test_smartsix_starts_at_rest_with_zero_force_reading(posture: str, rigid: bool) -> None:
    force, speed = _run_at_rest(POSTURES_DEG[posture], rigid)
    f_tol, v_tol = (1e-6, 1e-6) if rigid else (1e-3, 1e-4)
    assert force[0] < f_tol  # the very first reading, before any step
    assert force.max() < f_tol
    assert speed.max() < v_tol


def test_rigid_smartsix_has_rigid_links_and_the_joint_loop_rate() -> None:
    """robot.rigid drops the forearm's bending hinges but keeps the 2 kHz joint loop."""
    q = ",".join(f"{x:.9g}" for x in POSTURES_DEG["P3"])
    for rigid, hinges in (("true", 0), ("false", 2)):
        over = [
            "robot.name=smartsix",
            f"robot.rigid={rigid}",
            "controller.kind=admittance",
            f"robot.q0_deg={q}",
        ]
        over += ["controller.null_space=none", "controller.force_source=sensor"]
        plant, _ = build_plant_and_controller(
            next(trials(load_protocol(PROTOCOL, over))), np.random.default_rng(0)
        )
        assert plant.mj_model.nv == 6 + hinges
        assert plant.mj_model.opt.timestep == pytest.approx(0.002 / 4)


def test_lwr4_ft_sensor_reads_zero_at_reset() -> None:
    """The torque plant shares the reset: its flange F/T reads 0 N at rest, not the tool weight."""
    plant = TorquePlant(lwr4.description(), lwr4.default_hardware(), 0.001, 4, np.random.default_rng(0))
    plant.reset(np.deg2rad([0.0, 30.0, 0.0, -60.0, 0.0, 90.0, 0.0]))
    assert np.abs(plant.sense().wrench_ft).max() < 1e-9
