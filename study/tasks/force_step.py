"""The force-step probe: a constant force on the tool, the rendered impedance's step response.

A fixed-time task (no goal): its events are ``start``, ``force_on`` at the first control period
the force acts (the protocol's ``force.start_s``, to within one period) and the generic ``end``
at the protocol's duration (`study.tasks.task.TrialTask.end`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from study.protocols.errors import FieldError
from study.protocols.schema import ForceSpec
from study.sim.sources import ConstantForce
from study.tasks.metrics import FORCE, VEL, columns, work_done
from study.tasks.registry import TaskKind, register
from study.tasks.task import FloatArray, TrialTask

if TYPE_CHECKING:
    from study.protocols.schema import Protocol
    from study.robots.plant import Plant
    from study.trial_spec import TrialSpec


class ForceStepTask(TrialTask):
    """A constant force ``force_n`` (base frame) from ``start_s`` on."""

    def __init__(self, force_n: tuple[float, float, float], start_s: float) -> None:
        super().__init__()
        self.step = ConstantForce(np.asarray(force_n, dtype=float), start_s)
        self.source = self.step
        self.start_s = start_s
        self._on = False

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        super().reset(x0, dt_s)
        self._on = False
        self.event(0.0, "start", f"force {_newton(self.step.force_n)} from {self.start_s:g} s")

    def update(self, t_s: float, x: FloatArray, v: FloatArray) -> bool:
        """Log ``force_on`` at the first period the source applies the force (never ends the trial)."""
        if not self._on and t_s >= self.step.start_s:  # the test of `ConstantForce.wrench`
            self._on = True
            self.event(t_s, "force_on", f"{_newton(self.step.force_n)}")
        return False

    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        if frame.empty:
            return {}
        f = columns(frame, FORCE)
        v = columns(frame, VEL)
        fn = np.linalg.norm(f, axis=1)
        tail = np.linalg.norm(v[-max(len(v) // 10, 1) :], axis=1)
        dt = float(np.median(np.diff(frame["t_s"]))) if len(frame) > 1 else 0.0
        return {
            "mean_force_n": float(fn.mean()),
            "max_force_n": float(fn.max()),
            "work_j": work_done(f, v, dt),
            "final_speed_m_s": float(tail.mean()),
        }


def _newton(force_n: FloatArray) -> str:
    return "(" + ", ".join(f"{float(f):g}" for f in force_n) + ") N"


def build(spec: TrialSpec, plant: Plant, rng: np.random.Generator) -> ForceStepTask:
    """The force step of ``[force]`` (the plant and generator are not used)."""
    force = spec.table("force")
    return ForceStepTask(force.newton, force.start_s)


def check_starts_within_trial(protocol: Protocol) -> None:
    """The force step starts within the trial: ``force.start_s < protocol.duration_s``."""
    start_s, duration_s = protocol.force.start_s, protocol.meta.duration_s
    if start_s >= duration_s:
        raise FieldError("force.start_s", f"= {start_s:g} must be < protocol.duration_s = {duration_s:g}")


TASK = register(
    TaskKind(
        name="force-step",
        build=build,
        description="a constant force on the tool: the step response of the rendered impedance",
        table="force",
        spec_type=ForceSpec,
        metrics=("mean_force_n", "max_force_n", "work_j", "final_speed_m_s"),
        events=("start", "force_on"),
        analysis_plan="force-step",
        report_sections=("step_response", "force_time"),
        report_default=("step_response",),
        check=check_starts_within_trial,
    )
)
