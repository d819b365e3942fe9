"""The stability region of seed 000 found as the seed found it (Section V, Figs. 2, 3; Section VII-A, Fig. 9).

000 Section V: "setting a value of damping D in the interval [5, 60] N s/m and reducing the value
of alpha, starting from alpha = 1, until vibrations can be felt by an operator shaking the end
effector", the operator "so as to produce large variations of the stiffness of the human arm".
Here the operator is the shaking hand of `study.tasks.stability_probe` (co-contraction swept
0 -> 1 -> 0, so the arm stiffness spans its range) and one evaluation is one probe trial: stable
when it runs its duration, unstable when the safety monitor stops it for vibration or growth.
For each (D, shaking axis) the smallest stable alpha is found by bisection on alpha
(`bisect_threshold`) instead of the seed's descending scan: same answer for a region that is
stable above one threshold, in ~log2(1 / tol) trials instead of 1 / tol.

Two mass modes:

* ``isotropic`` (Section V, Figs. 2 and 3): Lambda_d = lambda I, lambda = alpha lambda_bar,
  lambda_bar the largest eigenvalue of Lambda(q0) (`desired_mass_from_alpha`).
* ``axis`` (Section VII-A, Fig. 9): the shaken axis j gets alpha mu_j and the other two their
  natural mass mu_k, mu the eigenvalues of Lambda(q0) assigned to the base axes their
  eigenvectors align with (`axis_masses`; the seed's constant-mass curves of Fig. 9,
  diag(0.0328, 0.0548, 0.8138) kg, are 0.276 times its eigenvalues of Lambda(q_i) in this order).
  Only the shaken axis is lowered so that its boundary is not another axis's.

Every evaluation of one request runs with the same trial generator (condition index 0), so the
5 % inertia error of the control model and the sensor noise are one draw: one robot, as the seed's
one LWR4. The upper damping bound of Fig. 2 comes from the same evaluations (`damping_bounds`:
the D range where alpha_min(D), interpolated linearly between the measured dampings, lies at or
below alpha, `study.stability.region_tables.damping_bounds`) or, at fixed alpha, by bisection
on D (`damping_range`).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from functools import partial
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.protocols import Condition, Protocol, load_protocol
from study.robots.hardware import HardwareEffects
from study.runner import TrialSpec, build_plant_and_controller, run_trial
from study.stability.bisection import Bisection, Interval, RegionError, bisect_threshold, interval_bisection
from study.stability.region_tables import alpha_min_curve
from study.subjects.params import SubjectParams
from study.tasks.stability_probe import AXES

FloatArray = NDArray[np.float64]
R = TypeVar("R")
MassMode = Literal["isotropic", "axis"]
MASS_MODES: tuple[str, ...] = ("isotropic", "axis")

EFFECTS: dict[str, str] = {
    "elastic": "elastic joints (harmonic-drive spring and motor inertia; the torque loop with them)",
    "torque_loop": "the joint-torque loop (gain 0: the full motor inertia behind the spring)",
    "delay": "the one-sample actuation delay",
    "friction": "viscous and Coulomb joint friction",
    "noise": "joint-torque sensor noise",
    "model_error": "the 5 % inertial-parameter error of the control model",
    "torque_limits": "torque saturation",
}
"""Hardware effects `switch_off` can remove, with what each is (`study.robots.hardware`)."""


# ------------------------------------------------------------------------ hardware effects
def switch_off(hw: HardwareEffects, effects: Sequence[str]) -> HardwareEffects:
    """``hw`` with each named effect of `EFFECTS` removed.

    Raises:
        RegionError: An effect name not in `EFFECTS`.
    """
    unknown = [e for e in effects if e not in EFFECTS]
    if unknown:
        raise RegionError(f"unknown hardware effect {', '.join(unknown)}; known: {', '.join(EFFECTS)}")
    zeros = (0.0,) * hw.n
    changes: dict[str, object] = {}
    for e in effects:
        if e == "elastic":
            changes["elastic_joints"] = False
        elif e == "torque_loop":
            changes["torque_loop_gain"] = 0.0
        elif e == "delay":
            changes["delay_steps"] = 0
        elif e == "friction":
            changes.update(viscous_nms_per_rad=zeros, coulomb_nm=zeros)
        elif e == "noise":
            changes["torque_noise_nm"] = 0.0
        elif e == "model_error":
            changes["inertia_error_rel"] = 0.0
        else:
            changes["torque_limits"] = False
    return replace(hw, **changes)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- the masses
def axis_masses(lambda_kg: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Natural mass along each base axis: the eigenvalue of Lambda whose eigenvector the axis
    aligns with (the assignment of eigenvectors to axes with the largest product of |cosines|).

    Args:
        lambda_kg: Apparent inertia Lambda(q), (3, 3), base frame.

    Returns:
        mu (3,) [kg] for x, y, z, and the |cosine| between each axis and its eigenvector (3,).
    """
    w, V = np.linalg.eigh(lambda_kg)
    best = max(
        itertools.permutations(range(3)), key=lambda p: float(np.prod([abs(V[j, p[j]]) for j in range(3)]))
    )
    return np.array([w[best[j]] for j in range(3)]), np.array([abs(V[j, best[j]]) for j in range(3)])


@dataclass(frozen=True)
class Inertia:
    """The robot's apparent inertia where the region is probed, as the controller's model sees it.

    Attributes:
        lambda_kg: Lambda(q0), (3, 3) nested tuples [kg], base frame, tool point.
        lambda_bar_kg: Its largest eigenvalue (the lambda_bar of 000 Section V).
        axis_mass_kg: mu along x, y, z (`axis_masses`).
        axis_alignment: |cosine| between each axis and its eigenvector.
    """

    lambda_kg: tuple[tuple[float, ...], ...]
    lambda_bar_kg: float
    axis_mass_kg: tuple[float, float, float]
    axis_alignment: tuple[float, float, float]


def probe_inertia(protocol: Protocol, hardware_off: Sequence[str] = ()) -> Inertia:
    """Lambda(q0) of the control model a probe trial of ``protocol`` builds (same generator, so
    the same inertial-parameter error as every evaluation of a region)."""
    spec = _trial(protocol, Condition("inertia", protocol.controller), hardware_off)
    _, controller = build_plant_and_controller(spec, np.random.default_rng(spec.seed_sequence))
    q0 = np.deg2rad(np.asarray(protocol.robot.q0_deg, dtype=float))
    lam = controller.model.apparent_inertia(q0)  # type: ignore[attr-defined]
    mu, cos = axis_masses(lam)
    return Inertia(
        tuple(tuple(float(v) for v in row) for row in lam),
        float(np.linalg.eigvalsh(lam)[-1]),
        (float(mu[0]), float(mu[1]), float(mu[2])),
        (float(cos[0]), float(cos[1]), float(cos[2])),
    )


# --------------------------------------------------------------------------- evaluations
@dataclass(frozen=True)
class ProbeCase:
    """One (damping, axis) of a region: the protocol (posture and shaking axis set), the mass mode.

    Attributes:
        protocol: A stability-probe protocol with ``stability_probe.shake_axis`` = ``axis``.
        axis: Shaking axis, ``x``, ``y`` or ``z``.
        damping_ns_per_m: D on every axis.
        mass_mode: ``isotropic`` or ``axis`` (module docstring).
        inertia: The robot's Lambda(q0) (`probe_inertia`).
        hardware_off: Effects of `EFFECTS` switched off.
        subject: The shaking operator (None: the default `SubjectParams`).
        checkpoint: Folder each probe trial's verdict is kept in as it finishes, and reused from
            (`study.stability.checkpoint`; None: nothing kept).
    """

    protocol: Protocol
    axis: str
    damping_ns_per_m: float
    mass_mode: str
    inertia: Inertia
    hardware_off: tuple[str, ...] = ()
    subject: SubjectParams | None = None
    checkpoint: Path | None = None

    def condition(self, alpha: float) -> Condition:
        """The controller of one evaluation at inertia scale ``alpha``."""
        d = self.damping_ns_per_m
        base = replace(self.protocol.controller, damping_law="constant", damping_ns_per_m=(d, d, d))
        name = f"{self.axis}-a{alpha:.6g}-d{d:g}"
        if self.mass_mode == "isotropic":
            return Condition(name, replace(base, mass_scale_alpha=alpha))
        m = list(self.inertia.axis_mass_kg)
        m[AXES[self.axis]] *= alpha
        mass = (m[0], m[1], m[2])
        return Condition(name, replace(base, mass_scale_alpha=None, mass_law="constant", mass_kg=mass))

    def natural_mass_kg(self) -> float:
        """The mass alpha scales along the shaken axis: lambda_bar (isotropic) or mu_axis."""
        if self.mass_mode == "isotropic":
            return self.inertia.lambda_bar_kg
        return self.inertia.axis_mass_kg[AXES[self.axis]]

    def spec(self, alpha: float) -> TrialSpec:
        """The probe trial at ``alpha``."""
        return _trial(self.protocol, self.condition(alpha), self.hardware_off, self.subject)


def _trial(
    protocol: Protocol,
    condition: Condition,
    hardware_off: Sequence[str],
    subject: SubjectParams | None = None,
) -> TrialSpec:
    """A probe trial; condition index 0 for all, so every evaluation draws the same robot."""
    edit = partial(switch_off, effects=tuple(hardware_off)) if hardware_off else None
    return TrialSpec(protocol, condition, 0, subject, 0, 0, False, hardware_edit=edit)


@dataclass(frozen=True)
class Evaluation:
    """One probe trial of a region search.

    Attributes:
        alpha: Inertia scale factor.
        damping_ns_per_m: D.
        stable: The trial ran its duration (status ``completed``).
        status, reason: The trial's status and the safety monitor's reason.
        mass_kg: Desired mass along the shaken axis.
        peak_vibration_index: Largest vibration index of the trial.
        unstable_t_s: When the trial was stopped (NaN: stable).
        wall_s: Wall time of the trial [s] (when it ran, also if its verdict is reused).
    """

    alpha: float
    damping_ns_per_m: float
    stable: bool
    status: str
    reason: str
    mass_kg: float
    peak_vibration_index: float
    unstable_t_s: float
    wall_s: float = math.nan


def evaluation_key(axis: str, damping_ns_per_m: float, alpha: float) -> str:
    """The name a probe trial's verdict is kept under in a checkpoint."""
    return f"{axis}-d{damping_ns_per_m:.9g}-a{alpha:.9g}"


def evaluate(case: ProbeCase, alpha: float, damping_ns_per_m: float | None = None) -> Evaluation:
    """Run the probe trial of ``case`` at ``alpha`` (and ``damping_ns_per_m``, default the case's),
    or reuse its verdict from ``case.checkpoint``; a new verdict is kept there before returning.

    Raises:
        RegionError: The trial failed (status ``failed``: an exception in the simulation, not a
            vibration); nothing about stability can be read from it, so the search stops.
    """
    if damping_ns_per_m is not None:
        case = replace(case, damping_ns_per_m=damping_ns_per_m)
    from study.stability.checkpoint import Checkpoint

    store = Checkpoint(case.checkpoint) if case.checkpoint is not None else None
    key = evaluation_key(case.axis, case.damping_ns_per_m, alpha)
    kept = store.get(key) if store is not None else None
    if kept is not None:
        return Evaluation(**kept)
    start = time.perf_counter()
    row = run_trial(case.spec(alpha)).row
    if row["status"] == "failed":
        raise RegionError(
            f"the probe trial of axis {case.axis}, D {case.damping_ns_per_m:g} N s/m, alpha {alpha:g} "
            f"failed ({row['reason']}): a fault of the simulation, not a vibration; the search stops"
        )

    def num(key: str) -> float:
        value = row.get(key, math.nan)
        return float(value) if isinstance(value, int | float) else math.nan

    result = Evaluation(
        alpha=alpha,
        damping_ns_per_m=case.damping_ns_per_m,
        stable=row["status"] == "completed",
        status=str(row["status"]),
        reason=str(row["reason"] or ""),
        mass_kg=num("mass_kg"),
        peak_vibration_index=num("peak_vibration_index"),
        unstable_t_s=num("unstable_t_s"),
        wall_s=time.perf_counter() - start,
    )
    if store is not None:
        store.put(key, asdict(result))
    return result


@dataclass(frozen=True)
class Boundary:
    """The smallest stable alpha of one (damping, axis).

    Attributes:
        case: What was probed.
        bisection: The bracket (largest unstable, smallest stable alpha).
        evaluations: Every probe trial, in order.
        wall_s: Wall time of the search: the sum of its trials' (also of those reused from a
            checkpoint, so a resumed search reports what it cost).
    """

    case: ProbeCase
    bisection: Bisection
    evaluations: tuple[Evaluation, ...]
    wall_s: float

    def row(self) -> dict[str, object]:
        """One line of region.csv (see `REGION_COLUMNS`)."""
        b, c = self.bisection, self.case
        at_min = next((e for e in self.evaluations if e.stable and e.alpha == b.stable), None)
        mass = at_min.mass_kg if at_min is not None else math.nan
        return {
            "axis": c.axis,
            "damping_ns_per_m": c.damping_ns_per_m,
            "alpha_min": b.stable,
            "mass_kg": mass,
            "time_constant_s": mass / c.damping_ns_per_m,
            "alpha_unstable": b.unstable,
            "status": b.status,
            "natural_mass_kg": c.natural_mass_kg(),
            "mass_mode": c.mass_mode,
            "q0_deg": " ".join(f"{q:g}" for q in c.protocol.robot.q0_deg),
            "hardware_off": ",".join(c.hardware_off) or "none",
            "subject": subject_text(c.subject),
            "evaluations": len(self.evaluations),
            "wall_s": self.wall_s,
        }


def subject_text(subject: SubjectParams | None) -> str:
    """The fields of ``subject`` that differ from `SubjectParams()` (``default``: none)."""
    if subject is None:
        return "default"
    base = SubjectParams()
    diff = [
        f"{f.name}={getattr(subject, f.name):g}"
        for f in fields(SubjectParams)
        if isinstance(getattr(base, f.name), float) and getattr(subject, f.name) != getattr(base, f.name)
    ]
    return " ".join(diff) or "default"


def subject_with(settings: Sequence[str]) -> SubjectParams | None:
    """The default subject with ``KEY=VALUE`` numeric fields changed (None: no change).

    Raises:
        RegionError: Not KEY=VALUE, an unknown or non-numeric field, or a value not a number.
    """
    if not settings:
        return None
    numeric = [f.name for f in fields(SubjectParams) if isinstance(getattr(SubjectParams(), f.name), float)]
    changes: dict[str, float] = {}
    for item in settings:
        key, sep, text = item.partition("=")
        if not sep or key.strip() not in numeric:
            raise RegionError(f"--subject {item!r}: use KEY=VALUE with KEY one of {', '.join(numeric)}")
        try:
            changes[key.strip()] = float(text)
        except ValueError:
            raise RegionError(f"--subject {item!r}: {text!r} is not a number") from None
    try:
        return replace(SubjectParams(), **changes)  # type: ignore[arg-type]
    except ValueError as exc:
        raise RegionError(f"--subject: {exc}") from None


def find_boundary(
    case: ProbeCase, alpha_lo: float = 0.01, alpha_hi: float = 1.0, tol: float = 0.01
) -> Boundary:
    """Smallest stable alpha in [alpha_lo, alpha_hi] of one (damping, axis), by bisection (the
    verdicts kept in ``case.checkpoint`` replayed: the bisection is deterministic)."""
    runs: list[Evaluation] = []

    def stable(alpha: float) -> bool:
        runs.append(evaluate(case, alpha))
        return runs[-1].stable

    bis = bisect_threshold(stable, alpha_lo, alpha_hi, tol)
    return Boundary(case, bis, tuple(runs), float(sum(e.wall_s for e in runs)))


def _find(item: tuple[ProbeCase, float, float, float]) -> Boundary:
    """`find_boundary` of one pool item (module level, so worker processes can run it)."""
    case, lo, hi, tol = item
    return find_boundary(case, lo, hi, tol)


# ------------------------------------------------------------------------------ requests
@dataclass(frozen=True)
class RegionRequest:
    """What `study stability region` runs.

    Attributes:
        protocol_path: A stability-probe protocol file.
        overrides: ``--set`` strings applied to it.
        axes: Shaking axes.
        dampings_ns_per_m: The dampings D.
        q0_deg: Posture (None: the protocol's robot.q0_deg).
        mass_mode: ``isotropic`` or ``axis``.
        alpha_lo, alpha_hi, tol: Bisection range and tolerance on alpha.
        hardware_off: Effects of `EFFECTS` switched off.
        subject: The shaking operator (None: the default `SubjectParams`, see `subject_with`).
    """

    protocol_path: Path
    overrides: tuple[str, ...] = ()
    axes: tuple[str, ...] = ("z",)
    dampings_ns_per_m: tuple[float, ...] = (5.0, 10.0, 20.0, 40.0, 60.0)
    q0_deg: tuple[float, ...] | None = None
    mass_mode: str = "isotropic"
    alpha_lo: float = 0.01
    alpha_hi: float = 1.0
    tol: float = 0.01
    hardware_off: tuple[str, ...] = field(default=())
    subject: SubjectParams | None = None

    def check(self) -> None:
        """Raise `RegionError` naming the option and its allowed values."""
        bad_axes = [a for a in self.axes if a not in AXES]
        if bad_axes or not self.axes:
            raise RegionError(f"--axes: {','.join(bad_axes) or 'none'} not allowed; use x, y, z")
        if self.mass_mode not in MASS_MODES:
            raise RegionError(f"--mass {self.mass_mode!r} not allowed; use {' or '.join(MASS_MODES)}")
        if not self.dampings_ns_per_m or min(self.dampings_ns_per_m) <= 0:
            raise RegionError(f"--dampings must be positive N s/m, got {self.dampings_ns_per_m}")
        if not 0.0 < self.alpha_lo < self.alpha_hi <= 1.0:
            raise RegionError(
                f"--alpha-lo must lie in (0, {self.alpha_hi:g}) (the search runs from it up to alpha = "
                f"{self.alpha_hi:g}), got {self.alpha_lo:g}"
            )
        if not 0.0 < self.tol < self.alpha_hi - self.alpha_lo:
            raise RegionError(f"--tol must lie in (0, {self.alpha_hi - self.alpha_lo:g}), got {self.tol}")
        unknown = [e for e in self.hardware_off if e not in EFFECTS]
        if unknown:
            raise RegionError(f"--hardware-off: unknown {', '.join(unknown)}; known: {', '.join(EFFECTS)}")

    def protocol(self, axis: str) -> Protocol:
        """The protocol with the posture and this shaking axis (after the ``--set`` overrides)."""
        extra = [f"stability_probe.shake_axis={axis}"]
        if self.q0_deg is not None:
            extra.append("robot.q0_deg=" + ",".join(f"{q:g}" for q in self.q0_deg))
        proto = load_protocol(self.protocol_path, [*self.overrides, *extra])
        if proto.meta.task != "stability-probe":
            raise RegionError(
                f"{self.protocol_path}: protocol.task is {proto.meta.task!r}; "
                "a region needs 'stability-probe'"
            )
        return proto

    def fingerprint(self) -> dict[str, object]:
        """What a probe trial's verdict depends on besides (axis, D, alpha): the protocol file's
        content, the overrides, posture, mass mode, effects off and operator (a checkpoint is
        reused only for the same; the dampings, tolerance and alpha range only choose trials)."""
        from study.stability.checkpoint import file_hash

        return {
            "protocol": str(self.protocol_path),
            "protocol_sha256": file_hash(self.protocol_path),
            "overrides": list(self.overrides),
            "q0_deg": None if self.q0_deg is None else list(self.q0_deg),
            "mass_mode": self.mass_mode,
            "hardware_off": list(self.hardware_off),
            "subject": None if self.subject is None else asdict(self.subject),
        }

    def cases(self, checkpoint: Path | None = None) -> list[ProbeCase]:
        """One `ProbeCase` per (axis, damping), axis by axis (keeping verdicts in ``checkpoint``)."""
        self.check()
        out: list[ProbeCase] = []
        for axis in self.axes:
            proto = self.protocol(axis)
            inertia = probe_inertia(proto, self.hardware_off)
            for d in self.dampings_ns_per_m:
                out.append(
                    ProbeCase(
                        proto,
                        axis,
                        float(d),
                        self.mass_mode,
                        inertia,
                        tuple(self.hardware_off),
                        self.subject,
                        checkpoint,
                    )
                )
        return out


def run_region(
    request: RegionRequest,
    jobs: int = 1,
    progress: Callable[[Boundary], None] | None = None,
    checkpoint: Path | None = None,
) -> list[Boundary]:
    """The boundary of every (axis, damping) of ``request``, in the request's order.

    With ``jobs > 1`` each (axis, damping) search runs in a worker of `study.pool`; a search
    whose worker dies twice raises RuntimeError naming it. With ``checkpoint`` (a folder opened
    by `study.stability.checkpoint.Checkpoint.open` for ``request.fingerprint()``) every probe
    trial's verdict is kept as it finishes and reused when the request runs again.
    """
    items = [(c, request.alpha_lo, request.alpha_hi, request.tol) for c in request.cases(checkpoint)]
    found: dict[int, Boundary] = {}
    for i, b in _run(_find, items, jobs):
        found[i] = b
        if progress is not None:
            progress(b)
    return [found[i] for i in range(len(items))]


def run_damping_ranges(
    cases: Sequence[ProbeCase],
    table: pd.DataFrame,
    alphas: Sequence[float],
    tol_ns_per_m: float = 1.0,
    jobs: int = 1,
    progress: Callable[[DampingRange], None] | None = None,
) -> list[DampingRange]:
    """`damping_range` per (axis of ``cases``, alpha), after a region (``table``) of those axes."""
    first = {c.axis: c for c in reversed(cases)}
    items = [
        (first[axis], float(a), table, tol_ns_per_m)
        for axis in dict.fromkeys(c.axis for c in cases)
        for a in alphas
    ]
    found: dict[int, DampingRange] = {}
    for i, r in _run(_range, items, jobs):
        found[i] = r
        if progress is not None:
            progress(r)
    return [found[i] for i in range(len(items))]


def _range(item: tuple[ProbeCase, float, pd.DataFrame, float]) -> DampingRange:
    """`damping_range` of one pool item (module level, so worker processes can run it)."""
    case, alpha, table, tol = item
    return damping_range(case, alpha, table, tol)


def _run(fn: Callable[[Any], R], items: list[Any], jobs: int) -> Iterator[tuple[int, R]]:
    """(index, fn(item)) as the items finish, in ``jobs`` workers of `study.pool` when > 1; an
    item whose worker dies twice raises RuntimeError naming its case."""
    if jobs <= 1 or len(items) <= 1:
        for i, item in enumerate(items):
            yield i, fn(item)
        return
    from study.pool import Retrying, WorkerDied, run_in_pool

    index = {id(item): i for i, item in enumerate(items)}
    done = run_in_pool(fn, items, jobs)
    try:
        for item, result in done:
            if isinstance(result, Retrying):
                continue
            if isinstance(result, WorkerDied):
                case = item[0]
                raise RuntimeError(f"the search of axis {case.axis} ({item[1:2]}): {result.reason}")
            yield index[id(item)], result
    finally:
        done.close()


@dataclass(frozen=True)
class DampingRange:
    """The allowed dampings at one alpha and axis, by bisection on D (000 Fig. 2).

    Attributes:
        axis, alpha: What was probed.
        start_ns_per_m: The measured D with the smallest alpha_min (<= alpha), where the search
            starts (NaN: no measured D is stable at this alpha; nothing was searched).
        interval: The ends found (None when nothing was searched).
        wall_s: Wall time of the search.
    """

    axis: str
    alpha: float
    start_ns_per_m: float
    interval: Interval | None
    wall_s: float

    def row(self) -> dict[str, object]:
        """One line of damping_ranges.csv (see `RANGE_COLUMNS`)."""
        iv = self.interval
        nan = math.nan
        return {
            "axis": self.axis,
            "alpha": self.alpha,
            "d_min_ns_per_m": iv.low_in if iv else nan,
            "d_min_unstable_ns_per_m": iv.low_out if iv else nan,
            "d_max_ns_per_m": iv.high_in if iv else nan,
            "d_max_unstable_ns_per_m": iv.high_out if iv else nan,
            "start_ns_per_m": self.start_ns_per_m,
            "evaluations": len(iv.tested) if iv else 0,
            "wall_s": self.wall_s,
        }


def damping_range(
    case: ProbeCase, alpha: float, table: pd.DataFrame, tol_ns_per_m: float = 1.0
) -> DampingRange:
    """Smallest and largest stable D at ``alpha`` within the dampings of ``table`` (a region of the
    same axis), from the measured D with the smallest alpha_min, by bisection on D."""
    start = time.perf_counter()
    d, a = alpha_min_curve(table, case.axis)
    if a.min() > alpha:
        return DampingRange(case.axis, alpha, math.nan, None, 0.0)
    inside = float(d[int(np.argmin(a))])
    iv = interval_bisection(
        lambda x: evaluate(case, alpha, x).stable, inside, float(d[0]), float(d[-1]), tol_ns_per_m
    )
    return DampingRange(case.axis, alpha, inside, iv, time.perf_counter() - start)
