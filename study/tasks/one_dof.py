"""The 1-DOF study of 000 Section VI: the spring-intent operator drives the ideal impedance.

f = k (x_d - x) with x_d a raised-cosine time law (0.2 m in 4 s, k = 200 N/m) along x; the point
plant renders lambda(v) xdd + D(v) xd = f exactly. The seed's finding (Figs. 6-7): with the low
damping D = 5 N s/m, force and velocity oscillate and change sign when the velocity returns to
zero, worse with the high mass (5.6 kg); the variable damping of eq. (20) and D = 60 N s/m come
to rest smoothly. The metrics quantify exactly that, after the reference has stopped.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from study.protocols.schema import OneDofSpec
from study.subjects.spring_intent import SpringIntent
from study.tasks.metrics import work_done
from study.tasks.registry import TaskKind, register
from study.tasks.task import TrialTask

if TYPE_CHECKING:
    from study.robots.plant import Plant
    from study.trial_spec import TrialSpec


class OneDofTask(TrialTask):
    """Spring-intent operator along x (Section VI of 000)."""

    def __init__(
        self, displacement_m: float, motion_time_s: float, stiffness_n_per_m: float, law: str
    ) -> None:
        super().__init__()
        self.motion_time_s = motion_time_s
        self.displacement_m = displacement_m
        self.source = SpringIntent(
            stiffness_n_per_m=np.array([stiffness_n_per_m, 0.0, 0.0]),
            displacement_m=np.array([displacement_m, 0.0, 0.0]),
            duration_s=motion_time_s,
            law=law,
        )

    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        """Force and velocity along x; ``settle_*`` after the reference has stopped."""
        if frame.empty:
            return {}
        t = frame["t_s"].to_numpy()
        f = frame["fx_n"].to_numpy()
        v = frame["vx_m_s"].to_numpy()
        x = frame["x_m"].to_numpy() - frame["x_m"].iloc[0]
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
        after = t >= self.motion_time_s
        fa, va = f[after], v[after]
        big = np.abs(fa) > 0.02 * max(np.abs(f).max(), 1e-9)  # ignore sign flips of a vanishing force
        flips = int(np.count_nonzero(np.diff(np.sign(fa[big])) != 0)) if big.any() else 0
        zero = np.zeros((len(f), 2))
        return {
            "time_s": float(t[-1]),
            "mean_force_n": float(np.abs(f).mean()),
            "max_force_n": float(np.abs(f).max()),
            "max_speed_m_s": float(np.abs(v).max()),
            "work_j": work_done(np.column_stack([f, zero]), np.column_stack([v, zero]), dt),
            "final_error_m": float(abs(self.displacement_m - x[-1])),
            "settle_force_sign_changes": float(flips),
            "settle_max_abs_force_n": float(np.abs(fa).max()) if len(fa) else float("nan"),
            "settle_min_velocity_m_s": float(va.min()) if len(va) else float("nan"),
        }


def build(spec: TrialSpec, plant: Plant, rng: np.random.Generator) -> OneDofTask:
    """The spring-intent operator of ``[one_dof]`` (the plant and generator are not used)."""
    o = spec.table("one_dof")
    return OneDofTask(o.displacement_m, o.motion_time_s, o.stiffness_n_per_m, o.time_law)


TASK = register(
    TaskKind(
        name="one-dof",
        build=build,
        description="a spring-intent operator moves the ideal impedance 0.2 m along x (000 Section VI)",
        table="one_dof",
        spec_type=OneDofSpec,
        metrics=(
            "time_s", "mean_force_n", "max_force_n", "max_speed_m_s", "work_j", "final_error_m",
            "settle_force_sign_changes", "settle_max_abs_force_n", "settle_min_velocity_m_s",
        ),  # fmt: skip
        analysis_plan="one-dof",
        report_sections=("one_dof_response", "force_time", "force"),
        report_default=("one_dof_response",),
    )
)
