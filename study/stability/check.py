"""The stability check of a protocol before its trials run (issue 10 §5; 001 Sections 4, 5.2).

Per condition and per axis x, y of the base (001 Section 4: two independent loops), the minimum
admittance damping of the circle criterion (`study.stability.circle.min_damping`) for:

* the arm of the subjects the protocol enrols: the envelope of their sectors (eq. (3) of 001:
  smallest alpha, largest beta) at the condition's posture along the axis, over the hand range of
  `study.stability.posture_sector` (half the guidance path along the axis around the posture);
  the cohort of the protocol (its ``subjects.n`` first subjects, as a run draws them) or the
  scripted subject `SubjectParams()` for ``subjects.source = "scripted"``;
* the condition's virtual mass along the axis (``controller.mass_kg``);
* the reaction delay tau: the subjects' longest involuntary delay;
* the posture: ``controller.design_posture``, or the 001 Table 2 posture ``robot.q0_deg`` is.

The design setting the protocols use (`design_settings`): the rigid-equivalent robot (G of 001
Fig. 5, no M_r, K_r) with the first-order Pade delay of the seed. Measured (docs/acceptance.md,
"Disturbance and the design"): with the flexible Smart Six the minimum at 25-50 kg is set by the
robot's two-mass mode near 740 rad/s and depends on omega_r tau modulo 2 pi (scripted subject at
P3, 50 kg, x: 203 N s/m rigid, 884 flexible with Pade-1, 205 flexible with the exact delay),
while the simulated flexible robot stays stable at 61 N s/m (0.3 of the rigid value); at 2 kg the
flexibility adds 3-9 %. A delay range (``delay_min_s``) changes nothing for the rigid robot (the
longest delay is the worst there).

The damping a condition uses is its ``damping_ns_per_m``, or ``damping_fraction_of_minimum``
times the minimum per axis x, y, and on z (which the design of 001 does not cover) the larger of
the two (as the protocols' Table 6 dampings did). A condition whose damping is below the minimum
on an axis (margin = used / minimum < 1) is refused (`BelowMinimumError`) unless it is marked
``below_minimum = "deliberate"``.

The check applies to protocols whose robot is the Smart Six under admittance control in a task
with the human arm on the handle (`design_tasks`: the kinds declared with ``stability_design``);
`DesignNotApplicableError` says why another protocol is not covered.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from study.protocols.schema import Condition, ControllerSpec, Protocol
from study.stability.errors import StabilityDesignError
from study.subjects.params import SubjectParams
from study.tasks import registry

if TYPE_CHECKING:  # the design machinery is imported when a protocol is checked (issue 13)
    from study.stability.tables import DesignSettings, GainRow

DESIGN_ROBOTS = ("smartsix",)
"""Robots the design of 001 applies to (M_r, K_r and the postures of 001 Table 2)."""
DESIGN_KIND = "admittance"
"""The controller the design is for: the admittance filter 1 / (M s^2 + D s) of 001 Section 4."""
DESIGN_AXES = ("x", "y")
"""Axes of the design (001 Section 4, Table 6)."""
POSTURE_TOLERANCE_DEG = 0.01
"""robot.q0_deg matches a Table 2 posture when every joint is within this [deg]."""


@functools.cache
def design_settings() -> DesignSettings:
    """The protocols' design setting: rigid-equivalent robot, Pade-1 delay (see the module
    docstring); ``delay_s`` is replaced by the subjects' longest delay.

    A function, not a constant, so that importing this module (every `study run` does, for
    `guard`) does not import `study.stability.tables` and the design machinery under it (circle
    criterion, robot flexibility, delay models: ~40 ms of each start, issue 13); they are
    imported when a protocol the design covers is checked."""
    from study.stability.tables import DesignSettings

    return DesignSettings(delay="pade1", flexible=False)


class DesignNotApplicableError(StabilityDesignError):
    """The protocol (or condition) is outside what the stability design covers."""


class BelowMinimumError(StabilityDesignError):
    """A condition's damping is below the design minimum and is not marked deliberate."""


@dataclass(frozen=True)
class AxisCheck:
    """One axis of one condition.

    Attributes:
        axis: ``x`` or ``y``.
        mass_kg: Virtual mass M along the axis.
        damping_ns_per_m: The damping the condition uses.
        min_damping_ns_per_m: The design minimum (NaN when the criterion finds none).
        margin: damping / minimum (>= 1: at or above the minimum).
        alpha_n_per_m, beta_n_per_m: The cohort envelope's sector there.
        delay_s: Reaction delay the minimum is for.
        note: Why the minimum is missing, if it is.
    """

    axis: str
    mass_kg: float
    damping_ns_per_m: float
    min_damping_ns_per_m: float
    margin: float
    alpha_n_per_m: float
    beta_n_per_m: float
    delay_s: float
    note: str = ""


@dataclass(frozen=True)
class ConditionCheck:
    """The design check of one condition.

    Attributes:
        condition: Condition name.
        posture: The 001 Table 2 posture of the design.
        fraction_of_minimum: ``damping_fraction_of_minimum`` (None: a damping in N s/m was given).
        below_minimum: ``refuse`` or ``deliberate`` (the condition's mark).
        damping_ns_per_m: The damping per axis x, y, z the condition runs with.
        axes: The checks of x and y.
    """

    condition: str
    posture: str
    fraction_of_minimum: float | None
    below_minimum: str
    damping_ns_per_m: tuple[float, float, float]
    axes: tuple[AxisCheck, ...]

    @property
    def margin(self) -> float:
        """The smallest margin over the axes (NaN if a minimum is missing)."""
        margins = [a.margin for a in self.axes]
        return math.nan if any(math.isnan(m) for m in margins) else min(margins)

    @property
    def below(self) -> bool:
        """Below the minimum on some axis (a missing minimum counts as below: nothing is stable)."""
        m = self.margin
        return math.isnan(m) or m < 1.0

    @property
    def status(self) -> str:
        """``ok``, ``below (deliberate)`` or ``below (refused)``."""
        if not self.below:
            return "ok"
        return "below (deliberate)" if self.below_minimum == "deliberate" else "below (refused)"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN as None)."""
        out = dataclasses.asdict(self)
        out["margin"], out["status"] = self.margin, self.status
        return _nan_to_none(out)


def _nan_to_none(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_nan_to_none(v) for v in value]
    return value


def applies(protocol: Protocol) -> bool:
    """Whether the design covers ``protocol`` (robot, task and every condition's controller).

    Asks `_first_gap` only: `check_applicable`'s message names every design task, which imports
    every task module (~50 ms of each `study run`, issue 13)."""
    return _first_gap(protocol) is None


def uses_design(protocol: Protocol) -> bool:
    """Whether some condition takes its damping from the design."""
    return any(c.controller.damping_fraction_of_minimum is not None for c in protocol.conditions)


def design_tasks() -> tuple[str, ...]:
    """Tasks with the arm of 001 Section 3 on the handle (the loop the circle criterion is
    about): the registered kinds declared with ``stability_design`` (`TaskKind`), in registry
    order (linear-guidance, circular-guidance, disturbance)."""
    return tuple(kind.name for kind in registry.all_kinds() if kind.stability_design)


def check_applicable(protocol: Protocol) -> None:
    """Raise `DesignNotApplicableError` naming the file, key and what the design covers."""
    gap = _first_gap(protocol)
    if gap is None:
        return
    what, key = gap
    covers = (
        f"the stability design of 001 applies to robot.name = {' or '.join(map(repr, DESIGN_ROBOTS))} "
        f"with controller.kind = {DESIGN_KIND!r} and constant damping, in the tasks "
        f"{', '.join(design_tasks())}"
    )
    joined = f"{what}; {covers}" if key == "controller.mass_kg" else f"{what}: {covers}"
    raise DesignNotApplicableError(f"{protocol.source_path}: {joined}", key=key)


def _first_gap(protocol: Protocol) -> tuple[str, str] | None:
    """What puts ``protocol`` outside the design, first found, and its key; None: covered."""
    if protocol.robot.name not in DESIGN_ROBOTS:
        return f"robot.name = {protocol.robot.name!r}", "robot.name"
    if not registry.get(protocol.meta.task).stability_design:
        return f"protocol.task = {protocol.meta.task!r}", "task"
    for c in protocol.conditions:
        spec = c.controller
        if spec.kind != DESIGN_KIND:
            return f"conditions.{c.name}.kind = {spec.kind!r}", "controller.kind"
        if spec.damping_law != "constant":
            return f"conditions.{c.name}.damping_law = {spec.damping_law!r}", "controller.damping_law"
        if spec.mass_scale_alpha is not None or spec.mass_law != "constant":
            return (
                f"conditions.{c.name}: the design needs the virtual mass in controller.mass_kg "
                "(mass_scale_alpha and mass_law are for the LWR4 of 000)",
                "controller.mass_kg",
            )
    return None


def design_posture(protocol: Protocol, condition: Condition) -> str:
    """The condition's posture: ``design_posture``, or the Table 2 posture robot.q0_deg is."""
    if condition.controller.design_posture is not None:
        return condition.controller.design_posture
    from study.robots.smartsix import table2_postures

    robot = protocol.spec(condition, "robot")
    q0 = np.asarray(robot.q0_deg, dtype=float)
    for name, q in table2_postures().items():
        if q0.shape == q.shape and np.all(np.abs(q0 - np.degrees(q)) <= POSTURE_TOLERANCE_DEG):
            return name
    raise DesignNotApplicableError(
        f"{protocol.source_path}: conditions.{condition.name}: robot.q0_deg = {list(robot.q0_deg)} is "
        "none of the postures P1..P5 of 001 Table 2 (study.robots.smartsix.table2_postures, "
        f"within {POSTURE_TOLERANCE_DEG} deg); set controller.design_posture to one of P1, P2, P3, P4, P5",
        key="controller.design_posture",
    )


def design_subjects(subjects: Sequence[SubjectParams] | None) -> list[SubjectParams]:
    """The subjects the design must hold for (a scripted run: the scripted subject)."""
    return list(subjects) if subjects else [SubjectParams()]


def _minimum(
    robot: str,
    posture: str,
    mass_kg: float,
    axis: str,
    subjects: list[SubjectParams],
    settings: DesignSettings,
) -> tuple[GainRow, float]:
    """(design row, delay) for one axis: tau = the subjects' longest involuntary delay."""
    from study.stability.tables import posture_min_damping

    tau = max(p.stiffness_delay_model("par").tau_s for p in subjects)
    if settings.flexible and settings.delay_min_s is not None:
        raise StabilityDesignError("delay ranges are set by the subjects here", key="delay_min_s")
    row = posture_min_damping(
        robot, posture, mass_kg, axis, subjects, delay_s=tau, delay=settings.delay, flexible=settings.flexible
    )
    return row, tau


def check_condition(
    protocol: Protocol,
    condition: Condition,
    subjects: Sequence[SubjectParams] | None,
    settings: DesignSettings | None = None,
) -> ConditionCheck:
    """The design check of one condition (its damping resolved when it is a fraction);
    ``settings`` None: `design_settings`."""
    settings = design_settings() if settings is None else settings
    spec = condition.controller
    posture = design_posture(protocol, condition)
    people = design_subjects(subjects)
    frac = spec.damping_fraction_of_minimum
    rows = []
    for i, axis in enumerate(DESIGN_AXES):
        row, tau = _minimum(protocol.robot.name, posture, float(spec.mass_kg[i]), axis, people, settings)
        rows.append((row, tau))
    if frac is not None:
        if any(math.isnan(r.min_damping_ns_per_m) for r, _ in rows):
            notes = "; ".join(r.note for r, _ in rows if r.note)
            raise StabilityDesignError(
                f"{protocol.source_path}: conditions.{condition.name}.damping_fraction_of_minimum: the "
                f"design finds no stabilising damping at {posture} ({notes}); give damping_ns_per_m",
                key="controller.damping_fraction_of_minimum",
            )
        dx, dy = (frac * r.min_damping_ns_per_m for r, _ in rows)
        used = (dx, dy, max(dx, dy))
    else:
        used = (
            float(spec.damping_ns_per_m[0]),
            float(spec.damping_ns_per_m[1]),
            float(spec.damping_ns_per_m[2]),
        )
    axes = tuple(
        AxisCheck(
            axis,
            float(spec.mass_kg[i]),
            used[i],
            row.min_damping_ns_per_m,
            used[i] / row.min_damping_ns_per_m if row.min_damping_ns_per_m > 0 else math.nan,
            row.alpha_n_per_m,
            row.beta_n_per_m,
            tau,
            row.note,
        )
        for i, (axis, (row, tau)) in enumerate(zip(DESIGN_AXES, rows, strict=True))
    )
    return ConditionCheck(condition.name, posture, frac, spec.below_minimum, used, axes)


def check_protocol(
    protocol: Protocol,
    subjects: Sequence[SubjectParams] | None,
    settings: DesignSettings | None = None,
) -> list[ConditionCheck]:
    """The design check of every condition (raises `DesignNotApplicableError` if not covered);
    ``settings`` None: `design_settings`."""
    check_applicable(protocol)
    return [check_condition(protocol, c, subjects, settings) for c in protocol.conditions]


def resolve(protocol: Protocol, checks: Sequence[ConditionCheck]) -> Protocol:
    """``protocol`` with each condition's damping_ns_per_m set to the damping its check used."""
    by_name = {c.condition: c for c in checks}
    conditions = tuple(
        dataclasses.replace(c, controller=_with_damping(c.controller, by_name[c.name].damping_ns_per_m))
        if c.name in by_name and c.controller.damping_fraction_of_minimum is not None
        else c
        for c in protocol.conditions
    )
    return dataclasses.replace(protocol, conditions=conditions)


def _with_damping(spec: ControllerSpec, d: tuple[float, float, float]) -> ControllerSpec:
    return dataclasses.replace(spec, damping_ns_per_m=(round(d[0], 6), round(d[1], 6), round(d[2], 6)))


def refuse_below(protocol: Protocol, checks: Sequence[ConditionCheck]) -> None:
    """Raise `BelowMinimumError` naming every condition below its minimum that is not deliberate."""
    bad = [c for c in checks if c.status == "below (refused)"]
    if not bad:
        return
    parts = [
        f"conditions.{c.condition} (margin {c.margin:.3g}: "
        + ", ".join(f"D_{a.axis} {a.damping_ns_per_m:.4g} < {a.min_damping_ns_per_m:.4g} N s/m"
                    for a in c.axes if not a.margin >= 1.0)
        + ")"
        for c in bad
    ]  # fmt: skip
    raise BelowMinimumError(
        f"{protocol.source_path}: damping below the stability design's minimum in "
        + "; ".join(parts)
        + '; raise the damping, or mark the condition below_minimum = "deliberate" to run it as a test '
        "(it is then flagged in the schedule, the run sheet and the report); see `study check`",
        key="controller.below_minimum",
    )


def guard(
    protocol: Protocol, subjects: Sequence[SubjectParams] | None
) -> tuple[Protocol, list[ConditionCheck]]:
    """For plan and run: resolve the design's dampings and refuse a condition below its minimum.

    A protocol the design does not cover runs as it is (no checks) unless it asks for a damping
    from the design, which is then an error.
    """
    if not applies(protocol):
        if uses_design(protocol):
            check_applicable(protocol)  # raises, saying why
        return protocol, []
    checks = check_protocol(protocol, subjects)
    refuse_below(protocol, checks)
    return resolve(protocol, checks), checks


def resolve_design(protocol: Protocol, subjects: Sequence[SubjectParams] | None) -> Protocol:
    """``protocol`` with the design's dampings resolved (unchanged if no condition asks for one)."""
    if not uses_design(protocol):
        return protocol
    return resolve(protocol, check_protocol(protocol, subjects))


def design_record(
    checks: Sequence[ConditionCheck], settings: DesignSettings | None = None
) -> dict[str, Any]:
    """The checks and the design setting (None: `design_settings`) as a JSON-ready record
    (manifest, study folder)."""
    settings = design_settings() if settings is None else settings
    return {
        "settings": {"delay": settings.delay, "flexible": settings.flexible, "delay_s": "subjects' longest"},
        "conditions": [c.as_dict() for c in checks],
    }


def design_table(checks: Sequence[ConditionCheck]) -> pd.DataFrame:
    """One row per condition and axis: posture, mass, damping used, minimum, margin, sector, status."""
    rows = [
        {
            "condition": c.condition,
            "posture": c.posture,
            "axis": a.axis,
            "mass_kg": a.mass_kg,
            "fraction_of_minimum": c.fraction_of_minimum,
            "damping_ns_per_m": a.damping_ns_per_m,
            "min_damping_ns_per_m": a.min_damping_ns_per_m,
            "margin": a.margin,
            "alpha_n_per_m": a.alpha_n_per_m,
            "beta_n_per_m": a.beta_n_per_m,
            "delay_s": a.delay_s,
            "below_minimum": c.below_minimum if c.below else "",
            "status": c.status,
        }
        for c in checks
        for a in c.axes
    ]
    return pd.DataFrame(rows)


def check_table_text(checks: Sequence[ConditionCheck]) -> str:
    """The checks as a fixed-width table (one row per condition and axis), headers with units
    (margin = D used / D min, dimensionless)."""
    head = (
        f"{'condition':<14} {'posture':<7} {'axis':<4} {'M [kg]':>7} {'D used [N s/m]':>14} "
        f"{'D min [N s/m]':>13} {'margin [-]':>10} {'sector [N/m]':>14} {'tau [s]':>7}  status"
    )
    lines = [head, "-" * len(head)]
    for c in checks:
        for a in c.axes:
            used = f"{a.damping_ns_per_m:.1f}" + ("*" if c.fraction_of_minimum is not None else "")
            lines.append(
                f"{c.condition:<14} {c.posture:<7} {a.axis:<4} {a.mass_kg:>7.1f} {used:>14} "
                f"{a.min_damping_ns_per_m:>13.1f} {a.margin:>10.3f} "
                f"{f'{a.alpha_n_per_m:.0f}..{a.beta_n_per_m:.0f}':>14} {a.delay_s:>7.3f}  "
                + ("ok" if a.margin >= 1.0 else c.status)
                + (f" ({a.note})" if a.note else "")
            )
    if any(c.fraction_of_minimum is not None for c in checks):
        lines.append("* damping_fraction_of_minimum x the minimum (z: the larger of x and y)")
    return "\n".join(lines)
