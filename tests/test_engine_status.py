"""How a trial ends: a task with a goal completes when it reaches it and times out when the
duration runs out first; a task without one completes at its duration (issue 9 section 2).

Reference: the point plant under the ideal impedance M xdd + D xd = F with a constant force F
from rest, whose position x(t) = (F / D) (t - tau (1 - exp(-t / tau))), tau = M / D, is solved
for the time t* it passes the goal by scipy's brentq, not by the engine.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from study.control.ideal import IdealImpedanceController
from study.control.laws import ImpedanceLaw
from study.robots.point import PointPlant
from study.sim.engine import run_loop
from study.sim.sources import ConstantForce
from study.tasks.task import FloatArray, TrialTask

MASS_KG, DAMPING_NS_PER_M, FORCE_N, GOAL_M, DT_S = 2.0, 4.0, 1.0, 0.01, 0.001


def _x_m(t_s: float) -> float:
    tau = MASS_KG / DAMPING_NS_PER_M
    return FORCE_N / DAMPING_NS_PER_M * (t_s - tau * (1.0 - math.exp(-t_s / tau)))


T_GOAL_S = float(brentq(lambda t: _x_m(t) - GOAL_M, 1e-6, 10.0))  # about 0.214 s
SHORT_S = round((T_GOAL_S - 0.01) / DT_S) * DT_S  # whole periods, 10 ms before the goal


class _Reach(TrialTask):
    """Push the point GOAL_M along x (with a goal), or just push it (without one)."""

    def __init__(self, has_goal: bool) -> None:
        super().__init__()
        self.has_goal = has_goal
        self.source = ConstantForce(np.array([FORCE_N, 0.0, 0.0]))

    def update(self, t_s: float, x: FloatArray, v: FloatArray) -> bool:
        if self.has_goal and x[0] >= GOAL_M:
            self.event(t_s, "complete")
            return True
        return False

    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        return {}


def _run(duration_s: float, has_goal: bool = True) -> tuple[str, float, list[tuple[float, str]]]:
    plant = PointPlant(DT_S)
    plant.reset(np.zeros(3))
    law = ImpedanceLaw(damping_ns_per_m=(DAMPING_NS_PER_M,) * 3, mass_kg=(MASS_KG,) * 3)
    task = _Reach(has_goal)
    res = run_loop(plant, IdealImpedanceController(law, plant.mass_kg), task.source, duration_s, task=task)
    task.end(res.t_end_s, res.status, res.reason)  # as study.runner.run_trial does
    return res.status, res.t_end_s, [(e.t_s, e.name) for e in task.events]


def test_goal_reached_inside_the_duration_completes_at_the_goal_time() -> None:
    status, t_end, events = _run(T_GOAL_S + 0.01)
    assert status == "completed"
    assert t_end == pytest.approx(T_GOAL_S, abs=2 * DT_S)  # Euler discretisation: within 2 periods
    assert [n for _, n in events] == ["complete"]


def test_goal_not_reached_by_the_end_is_a_timeout_with_its_event() -> None:
    status, t_end, events = _run(SHORT_S)  # just outside: the goal is 10 ms after the end
    assert status == "timeout"
    assert t_end == pytest.approx(SHORT_S, abs=1e-9)
    assert events == [(pytest.approx(SHORT_S, abs=1e-9), "timeout")]


def test_goal_reached_at_the_very_last_period_is_not_a_timeout() -> None:
    # the loop looks at the task before each period and once more after the last one: a
    # duration ending exactly when the goal is reached completes, one period less times out
    _, t_goal, _ = _run(T_GOAL_S + 0.05)
    status, _, events = _run(t_goal)
    assert status == "completed" and events[-1][1] == "complete"
    status, _, events = _run(t_goal - DT_S)
    assert status == "timeout" and events[-1][1] == "timeout"


def test_task_without_goal_completes_at_its_duration_with_an_end_event() -> None:
    status, t_end, events = _run(SHORT_S, has_goal=False)
    assert status == "completed"
    assert events == [(pytest.approx(SHORT_S, abs=1e-9), "end")]
