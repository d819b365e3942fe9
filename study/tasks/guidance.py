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
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.protocols.schema import GuidanceSpec
from study.robots.plant import Plant
from study.robots.smartsix import TABLE2_POSITIONS_M, handle_orientation, solve_ik, table2_postures
from study.subjects.params import SubjectParams
from study.subjects.path import Path, PolylinePath
from study.subjects.subject import Subject
from study.tasks.metrics import path_metrics
from study.tasks.path import Piece, PlanarPath
from study.tasks.task import TrialTask

if TYPE_CHECKING:
    from study.runner import TrialSpec

FloatArray = NDArray[np.float64]

"""Condition-name prefixes that choose the path (see the module docstring)."""
START_TOLERANCE_M = 0.005
"""Largest distance between the handle at the start and the path's first point [m]."""
COMPLETION_TOLERANCE_M = 0.01
"""The trial is complete when the plan has ended and the handle is this close to its end [m]."""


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
    n = max(int(math.ceil(path.length / ds_m)), 1)
    return np.array([path.point(s) for s in np.linspace(0.0, path.length, n + 1)])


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
    ) -> None:
        super().__init__()
        self.path = path
        shoulder = point("P3") + params.shoulder_offset_m
        self.subject = _Seated(params, path, rng, repetition, law, shoulder_m=shoulder, hand=hand)  # type: ignore[arg-type]
        self.source = self.subject
        self.samples = _sample(path)
        self.end_m = path.point(path.length)

    def reset(self, x0: FloatArray, dt_s: float) -> None:
        super().reset(x0, dt_s)
        self.event(0.0, "start", f"subject {self.subject.params.subject_id}")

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
        xy = frame[["x_m", "y_m"]].to_numpy()
        for name in TABLE2_POSITIONS_M:
            out[f"closest_{name}_m"] = float(np.min(np.linalg.norm(xy - point(name)[:2], axis=1)))
        f = frame[["fx_n", "fy_n"]].to_numpy()
        out["max_fx_n"] = float(np.abs(f[:, 0]).max())
        out["max_fy_n"] = float(np.abs(f[:, 1]).max())
        out["max_speed_m_s"] = float(
            np.linalg.norm(frame[["vx_m_s", "vy_m_s", "vz_m_s"]].to_numpy(), axis=1).max()
        )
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
    )
