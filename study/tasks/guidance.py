"""Hands-on guidance of the Smart Six under admittance control, 001 Section 5.3.

The subject guides the handle along one of the paths of 001 Fig. 13, drawn through the positions
of Table 2 at the handle's height:

* ``P1-P3-P5`` (a line along x) and ``P2-P3-P4`` (a line along y): from P3 to one end, to the
  other end and back, ``guidance.cycles`` times (P3 -> P5 -> P1 -> ... -> P3, P3 -> P4 -> P2 ...
  -> P3); the subject comes to rest where it reverses;
* ``circle``: ``guidance.cycles`` counter-clockwise laps of radius ``circle_radius_m`` around P3,
  from P3 - r y (with r = 0.10 m that is P2, and the circle passes through P4).

The robot must start with the handle at the path's first point (P3 for the lines, P2 for the
default circle), which ``robot.q0_deg`` sets (the protocol files give the `table2_postures`
values); a trial that starts elsewhere fails with the posture to use.

A condition may pick the path by the first token of its name (``p135-...``, ``p234-...``,
``circle-...``), so one protocol holds both lines; otherwise ``guidance.path`` is used.

The subject's shoulder and stiffness reference are placed at P3 (001 Section 5.1: the arm model
is identified around the five postures, the Table 4 quadratics re-centred on P3), not at the
path's start.

The subject follows the laser spot the handle projects on the floor (001 Section 5.3): it sees
the handle's horizontal position only (errors along the vertical are not seen), and it adapts
the gain of its visual correction to the virtual tool it guides
(`study.subjects.visual_gain.adapted_visual_gain`, on the horizontal directions across the path
at points along it, the arm relaxed and fully co-contracted): with the writing-task gain of
1-3 1/s the correction loop oscillates across the path against the 25-50 kg virtual masses of
001 (a 0.5 Hz, 40 N oscillation along P2-P3-P4 at D_x = 72 N s/m; docs/acceptance.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace
from typing import TYPE_CHECKING, cast

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.protocols.schema import GuidanceSpec
from study.robots.plant import Plant
from study.robots.smartsix import TABLE2_POSITIONS_M, handle_orientation, solve_ik, table2_postures
from study.subjects.arm import principal_frame
from study.subjects.params import SubjectParams
from study.subjects.path import Path, PolylinePath
from study.subjects.subject import HandMode, Subject
from study.subjects.visual_gain import GuidedAxis, adapted_visual_gain
from study.tasks.metrics import VEL, TaskMetrics, columns, path_metrics
from study.tasks.path import Piece, PlanarPath
from study.tasks.registry import TaskKind, register
from study.tasks.task import TrialTask

if TYPE_CHECKING:
    from study.trial_spec import TrialSpec

FloatArray = NDArray[np.float64]

"""Condition-name prefixes that choose the path (see the module docstring)."""
START_TOLERANCE_M = 0.005
"""Largest distance between the handle at the start and the path's first point [m]."""
COMPLETION_TOLERANCE_M = 0.01
"""The trial is complete when the plan has ended and the handle is this close to its end [m]."""
VIEW_NORMAL = np.array([0.0, 0.0, 1.0])
"""The subject judges the laser spot on the floor: errors along the vertical are not seen."""
ADAPTATION_POINTS = 12
"""Points along the path where the visual gain is checked (`guided_axes`)."""


def point(name: str) -> FloatArray:
    """Position of P1..P5 of 001 Table 2 [m], base frame."""
    return np.asarray(TABLE2_POSITIONS_M[name], dtype=float)


def linear_path(path: str, cycles: int) -> PolylinePath:
    """P3 -> far end -> near end -> ... -> P3 along ``P1-P3-P5`` or ``P2-P3-P4`` (001 Fig. 13)."""
    first, centre, last = (point(n) for n in path.split("-"))
    return PolylinePath(np.array([centre, *([last, first] * cycles), centre]))


def circle_path(radius_m: float, cycles: int) -> PlanarPath:
    """``cycles`` counter-clockwise laps of radius ``radius_m`` around P3, from P3 - r y."""
    p3 = point("P3")
    start = (float(p3[0]), float(p3[1] - radius_m))
    laps = [Piece("arc", radius_m=radius_m, sweep_deg=360.0) for _ in range(cycles)]
    return PlanarPath(start, 0.0, laps, float(p3[2]))


def guidance_path(path: str, g: GuidanceSpec) -> Path:
    """The path ``path`` ("P1-P3-P5", "P2-P3-P4" or "circle") with the [guidance] settings."""
    if path == "circle":
        return circle_path(g.circle_radius_m, g.cycles)
    if path in ("P1-P3-P5", "P2-P3-P4"):
        return linear_path(path, g.cycles)
    raise ValueError(f"unknown guidance path {path!r}; expected one of: P1-P3-P5, P2-P3-P4, circle")


def start_posture_deg(start_m: FloatArray) -> list[float]:
    """q0 [deg] with the handle at ``start_m`` in the hands-on orientation (as `table2_postures`)."""
    q = solve_ik(start_m, handle_orientation(), q_seed=table2_postures()["P3"])
    return [round(float(v), 3) for v in np.degrees(q)]


def _sample(path: Path, ds_m: float = 0.001) -> FloatArray:
    """Points (k, 3) every ``ds_m`` or less along ``path``, its via points (corners) included."""
    n = max(int(math.ceil(path.length / ds_m)), 1)
    s = np.linspace(0.0, path.length, n + 1)
    own = getattr(path, "via_s", None)
    if callable(own):
        s = np.union1d(s, np.clip(np.asarray(own(), dtype=float), 0.0, path.length))
    return np.array([path.point(float(v)) for v in s])


def guided_axes(
    path: Path, params: SubjectParams, tool_mass_kg: FloatArray, tool_damping_ns_per_m: FloatArray
) -> list[GuidedAxis]:
    """The horizontal directions across ``path`` at `ADAPTATION_POINTS` points along it, with the
    virtual tool's mass and damping (3,) per base axis and the subject's arm there (stiffness
    reference P3, as `_Seated`), relaxed and fully co-contracted."""
    arm = params.arm()
    p3 = point("P3")
    shoulder = p3 + params.shoulder_offset_m
    R_ref = principal_frame(p3, shoulder)
    M = np.diag(np.asarray(tool_mass_kg, dtype=float))
    D = np.diag(np.asarray(tool_damping_ns_per_m, dtype=float))
    axes = []
    for s in np.linspace(0.0, path.length, ADAPTATION_POINTS):
        t = path.tangent(float(s))
        n = np.array([-t[1], t[0], 0.0]) / max(math.hypot(t[0], t[1]), 1e-12)
        for sigma in (params.cocontraction_base, 1.0):
            K, Dh, _ = arm.matrices(path.point(float(s)), shoulder, R_ref, p3, sigma)
            axes.append(GuidedAxis(float(n @ M @ n), float(n @ D @ n), float(n @ K @ n), float(n @ Dh @ n)))
    return axes


class _Seated(Subject):
    """A `Subject` whose stiffness reference is P3, where its arm model is centred (001 5.1)."""

    reference_m = point("P3")

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        super().reset(x0, dt_s)
        self.p_ref = self.reference_m.copy()
        self.R_ref = self.arm_frame(self.p_ref)


class GuidanceTask(TrialTask):
    """One hands-on guidance trial along a path of 001 Fig. 13.

    Args:
        path: The task path (starts at the handle).
        params: The subject.
        rng: The trial's generator.
        repetition: Repetition index (training effect).
        law: Time law of the subject's plan.
        hand: Hand model of the subject.
        tool_mass_kg: Virtual mass (3,) of the admittance filter; with ``tool_damping_ns_per_m``
            the subject adapts its visual gain to it (None: the subject's own gain).
        tool_damping_ns_per_m: Virtual damping (3,) of the admittance filter.
    """

    has_goal = True  # reach the end of the path (a trial out of time is a timeout)

    def __init__(
        self,
        path: Path,
        params: SubjectParams,
        rng: np.random.Generator,
        repetition: int = 0,
        law: str = "min_jerk",
        hand: str = "grip",
        tool_mass_kg: FloatArray | None = None,
        tool_damping_ns_per_m: FloatArray | None = None,
    ) -> None:
        super().__init__()
        self.path = path
        self.own_visual_gain_per_s = params.visual_gain_per_s
        if tool_mass_kg is not None and tool_damping_ns_per_m is not None:
            axes = guided_axes(path, params, tool_mass_kg, tool_damping_ns_per_m)
            params = replace(params, visual_gain_per_s=adapted_visual_gain(params, axes))
        shoulder = point("P3") + params.shoulder_offset_m
        hand_mode = cast(HandMode, hand)
        self.subject = _Seated(
            params, path, rng, repetition, law, shoulder_m=shoulder, hand=hand_mode, view_normal=VIEW_NORMAL
        )
        self.source = self.subject
        self.samples = _sample(path)
        self.end_m = path.point(path.length)

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        super().reset(x0, dt_s)
        p = self.subject.params
        self.event(0.0, "start", f"subject {p.subject_id}, visual gain {p.visual_gain_per_s:.3g} 1/s")

    def update(self, t_s: float, x: FloatArray, v: FloatArray) -> bool:
        if self.subject.finished and float(np.linalg.norm(x - self.end_m)) < COMPLETION_TOLERANCE_M:
            self.event(t_s, "complete")
            return True
        return False

    def metrics(self, frame: pd.DataFrame) -> dict[str, float]:
        """`path_metrics` from the start to completion, plus the closest approach to P1..P5."""
        if frame.empty:
            return {}
        out: dict[str, float] = dict(
            path_metrics(frame, self.samples[:, :2], 0.0, self.event_time("complete")).as_dict()
        )
        xy = columns(frame, ["x_m", "y_m"])
        for name in TABLE2_POSITIONS_M:
            out[f"closest_{name}_m"] = float(np.min(np.linalg.norm(xy - point(name)[:2], axis=1)))
        f = columns(frame, ["fx_n", "fy_n"])
        out["max_fx_n"] = float(np.abs(f[:, 0]).max())
        out["max_fy_n"] = float(np.abs(f[:, 1]).max())
        out["max_speed_m_s"] = float(
            np.linalg.norm(columns(frame, VEL), axis=1).max()
        )
        out["visual_gain_per_s"] = self.subject.params.visual_gain_per_s
        return out


def build(spec: TrialSpec, plant: Plant, rng: np.random.Generator) -> GuidanceTask:
    """The guidance task of a trial; the handle must start at the path's first point."""
    proto = spec.protocol
    task = proto.meta.task
    g = spec.table("guidance")
    name = "circle" if task == "circular-guidance" else g.path
    if task == "linear-guidance" and name == "circle":
        raise ValueError("linear-guidance needs guidance.path = P1-P3-P5 or P2-P3-P4 (not circle)")
    path = guidance_path(name, g)
    x0, _ = plant.tool_state()
    start = path.point(0.0)
    if float(np.linalg.norm(x0 - start)) > START_TOLERANCE_M:
        hint = start_posture_deg(start)
        raise ValueError(
            f"the handle starts at {np.round(x0, 3).tolist()} m, not at the first point "
            f"{np.round(start, 3).tolist()} m of path {name}; set robot.q0_deg = {hint} "
            "(study.robots.smartsix.table2_postures)"
        )
    return GuidanceTask(
        path,
        spec.subject or SubjectParams(),
        rng,
        repetition=spec.repetition + (0 if spec.training else proto.subjects.training_repetitions),
        law=proto.subjects.time_law,
        hand=proto.subjects.hand,
        tool_mass_kg=np.asarray(spec.condition.controller.mass_kg, dtype=float),
        tool_damping_ns_per_m=np.asarray(spec.condition.controller.damping_ns_per_m, dtype=float),
    )


REPORT_SECTIONS = ("force", "guidance_paths", "force_time")
"""The report sections of a guidance run (`study.analysis.sections.SECTIONS`)."""
_GUIDANCE_METRICS = (
    *(f.name for f in dataclasses.fields(TaskMetrics)),
    *(f"closest_{name}_m" for name in TABLE2_POSITIONS_M),
    "max_fx_n", "max_fy_n", "max_speed_m_s", "visual_gain_per_s",
)  # fmt: skip
LINEAR = register(
    TaskKind(
        name="linear-guidance",
        build=build,
        description="a subject guides the Smart Six's handle along P1-P3-P5 or P2-P3-P4 (001 Section 5.3)",
        table="guidance",
        spec_type=GuidanceSpec,
        metrics=_GUIDANCE_METRICS,
        events=("start", "complete"),
        analysis_plan="linear-guidance",
        report_sections=REPORT_SECTIONS,
        report_default=REPORT_SECTIONS,
        stability_design=True,
    )
)
CIRCULAR = register(
    TaskKind(
        name="circular-guidance",
        build=build,
        description="a subject guides the Smart Six's handle around a circle about P3 (001 Section 5.3)",
        table="guidance",
        spec_type=GuidanceSpec,
        metrics=_GUIDANCE_METRICS,
        events=("start", "complete"),
        analysis_plan="circular-guidance",
        report_sections=REPORT_SECTIONS,
        report_default=REPORT_SECTIONS,
        stability_design=True,
    )
)
