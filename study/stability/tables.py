"""Gain tables and damping charts of 001 Section 5.2: Table 6 and Fig. 29.

Table 6: the minimum admittance damping D_x, D_y (circle criterion, `study.stability.circle.
min_damping`) for each posture P1..P5 of 001 Table 2 and virtual mass M, with the robot's
equivalent end-effector mass and stiffness at that posture (`study.stability.flexibility`) in the
two-mass G_F of 001 Section 4, the arm's sector at that posture, and the reaction delay tau.

Fig. 29: the minimum damping along one axis over a grid of tool-point positions in a horizontal
plane of the workspace (the guidance plane of 001 Table 2, z = 1.06 m, by default), with the
handle orientation of the hands-on postures, the arm's sector held fixed (001: "for each motion
along the x-axis at a given and constant height, and starting from a particular robot
configuration"): what changes from point to point is the robot, M_r and K_r.

Where the sector comes from (`study.stability.posture_sector`): see that module.

Speed of the chart. One exact minimum damping costs tens of milliseconds, the inverse kinematics
and M_r, K_r of a point about 2 ms. D_min depends on the point only through (M_r, K_r) (M, tau
and the sector are fixed over a chart), which vary little and smoothly over the workspace, so
D_min is computed exactly on a lattice of (M_r, K_r) spanning the chart's points and
interpolated bilinearly; points in lattice cells whose corners do not share the tangency (their
tangency frequencies differ by more than `BRANCH_RATIO`, i.e. the closest approach jumps between
the low-frequency arc and the robot's resonance) are computed exactly. The error of the rest is
measured on randomly chosen points computed exactly (`ChartResult.check_max_rel_error`), and
``exact=True`` computes every point exactly. Rows of the grid (inverse kinematics with
continuation along the row) and lattice nodes run in a process pool (`study.pool.run_in_pool`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from study.robots import smartsix
from study.stability.checkpoint import Checkpoint, KeptResults
from study.stability.circle import min_damping
from study.stability.errors import StabilityDesignError
from study.stability.flexibility import AXES, LinkModel, RobotDesignModel

FloatArray = NDArray[np.float64]

#: 001 Table 6: (path table, posture, M [kg], D_x [N s/m], D_y [N s/m]) as printed.
SEED_TABLE6: tuple[tuple[str, str, float, float, float], ...] = (
    ("1-3-5", "P1", 2.0, 174.0, 35.0),
    ("1-3-5", "P1", 25.0, 266.0, 60.0),
    ("1-3-5", "P1", 50.0, 705.0, 85.0),
    ("1-3-5", "P3", 2.0, 111.0, 23.0),
    ("1-3-5", "P3", 25.0, 177.0, 42.0),
    ("1-3-5", "P3", 50.0, 352.0, 56.0),
    ("1-3-5", "P5", 2.0, 87.0, 40.0),
    ("1-3-5", "P5", 25.0, 139.0, 74.0),
    ("1-3-5", "P5", 50.0, 290.0, 98.0),
    ("2-3-4", "P2", 2.0, 58.0, 30.0),
    ("2-3-4", "P2", 25.0, 88.0, 54.0),
    ("2-3-4", "P2", 50.0, 193.0, 71.0),
    ("2-3-4", "P3", 2.0, 49.0, 28.0),
    ("2-3-4", "P3", 25.0, 72.0, 41.0),
    ("2-3-4", "P3", 50.0, 160.0, 67.0),
    ("2-3-4", "P4", 2.0, 54.0, 42.0),
    ("2-3-4", "P4", 25.0, 51.0, 77.0),
    ("2-3-4", "P4", 50.0, 179.0, 102.0),
)
SEED_DELAY_S = 0.1
"""Reaction delay of 001 Section 5.1 (Fig. 14: 100 ms) used for Table 6 unless told otherwise."""

IK_MAX_ITER = 60
"""Newton iterations of a chart point's inverse kinematics (from its neighbour it takes 3-6)."""

BRANCH_RATIO = 2.0
"""Lattice cells whose corners' tangency frequencies differ by more than this are computed exactly."""


@dataclass(frozen=True)
class AxisSector:
    """The arm's sector along one axis at one posture: alpha x^2 <= x F_h <= beta x^2 (001 eq. (3)).

    Attributes:
        alpha_n_per_m, beta_n_per_m: Sector bounds.
        range_m: The coordinate range of the arm's stiffness model it holds on (x_min, x_max).
        source: Where it comes from (cohort file and subjects, or given).
    """

    alpha_n_per_m: float
    beta_n_per_m: float
    range_m: tuple[float, float] = (math.nan, math.nan)
    source: str = ""


@dataclass(frozen=True)
class DesignSettings:
    """What a minimum damping depends on besides mass, robot and sector.

    Attributes:
        delay_s: Reaction delay tau [s].
        delay: Delay model for `min_damping` (``pade1``, ``padeN``, ``exact``).
        link_model: Robot link compliance model (``hinge`` as simulated, ``beam`` as in 001).
        flexible: Include the robot's M_r, K_r (two-mass G_F); False: the rigid G of 001 Fig. 5.
        delay_min_s: Shortest delay of a range [delay_min_s, delay_s] the damping must hold for
            (None: the single delay delay_s). With the robot's lightly damped two-mass mode at
            about 740 rad/s, any range wider than 2 pi / 740 = 8.5 ms covers every phase there.
    """

    delay_s: float = SEED_DELAY_S
    delay: str = "pade1"
    link_model: LinkModel = "hinge"
    flexible: bool = True
    delay_min_s: float | None = None


@dataclass(frozen=True)
class GainRow:
    """One posture, one virtual mass: the minimum dampings per axis and what they came from."""

    posture: str
    mass_kg: float
    axis: str
    robot_mass_kg: float
    robot_stiffness_n_per_m: float
    alpha_n_per_m: float
    beta_n_per_m: float
    min_damping_ns_per_m: float
    max_damping_ns_per_m: float
    tangency_frequency_rad_s: float
    note: str = ""


def axis_damping(
    mass_kg: float,
    sector: AxisSector,
    settings: DesignSettings,
    robot_mass_kg: float | None,
    robot_stiffness_n_per_m: float | None,
) -> tuple[float, float, float, str]:
    """(D_min, D_max [N s/m], tangency omega [rad/s], note) for one axis.

    D_max is the largest admissible damping above D_min (NaN when every larger D is admissible:
    with a soft robot too much damping pins the filter and leaves the robot's resonance
    undamped). When `min_damping` finds no admissible damping (or fails), D_min is NaN and the
    note says why, so that a table or chart still shows every other entry.
    """
    flex = settings.flexible and robot_mass_kg is not None and math.isfinite(robot_mass_kg)
    try:
        md = min_damping(
            mass_kg,
            settings.delay_s,
            sector.alpha_n_per_m,
            sector.beta_n_per_m,
            settings.delay,
            robot_mass_kg if flex else None,
            robot_stiffness_n_per_m if flex else None,
            settings.delay_min_s,
        )
    except StabilityDesignError as exc:
        if exc.key in ("sector",) and 0.0 < sector.alpha_n_per_m < sector.beta_n_per_m:
            return math.nan, math.nan, math.nan, str(exc)
        raise
    except ValueError as exc:  # a failure inside the search (reported, not hidden)
        return math.nan, math.nan, math.nan, f"min_damping failed: {exc}"
    d_max = math.nan if md.max_damping_ns_per_m is None else float(md.max_damping_ns_per_m)
    return md.min_damping_ns_per_m, d_max, md.tangency_frequency_rad_s, ""


def gain_rows(
    design: RobotDesignModel,
    postures: Sequence[str],
    masses_kg: Sequence[float],
    sectors: Callable[[str, str], AxisSector],
    settings: DesignSettings,
    axes: Sequence[str] = ("x", "y"),
) -> list[GainRow]:
    """Table 6: the minimum damping for every posture x mass x axis.

    Args:
        design: The robot (M_r, K_r at each posture).
        postures: Posture names (``P1`` .. ``P5``).
        masses_kg: Virtual masses M.
        sectors: ``sectors(posture, axis)`` gives the arm's sector there.
        settings: Delay and robot model.
        axes: Axes of the table (001: x and y).
    """
    rows = []
    for posture in postures:
        flex = design.at_posture(posture, settings.link_model)
        for axis in axes:
            m_r, k_r = flex.axis(axis)
            sector = sectors(posture, axis)
            for mass in masses_kg:
                d, d_max, w, note = axis_damping(mass, sector, settings, m_r, k_r)
                rows.append(
                    GainRow(
                        posture,
                        float(mass),
                        axis,
                        m_r,
                        k_r,
                        sector.alpha_n_per_m,
                        sector.beta_n_per_m,
                        d,
                        d_max,
                        w,
                        note,
                    )
                )
    return rows


def posture_min_damping(
    robot: str,
    posture: str,
    mass_kg: float,
    axis: str,
    subjects: Sequence[Any],
    half_range_m: float | None = None,
    delay_s: float | None = None,
    delay: str = "pade1",
    flexible: bool = True,
) -> GainRow:
    """The design's minimum damping for one condition: ``subjects`` (`SubjectParams`, e.g.
    `posture_sector.load_subjects(*posture_sector.default_cohort())`) at a Table 2 posture, virtual
    mass M along ``axis``, the flexible robot of the posture (``flexible=False``: the rigid G of
    001 Fig. 5; the row still carries M_r, K_r); tau = the subjects' longest involuntary delay
    unless ``delay_s``. For the stability check before trials (`study.stability.check`)."""
    from study.stability.posture_sector import cohort_posture_sector

    s = cohort_posture_sector(list(subjects), posture, axis, half_range_m)
    sector = AxisSector(s.alpha_n_per_m, s.beta_n_per_m, (s.x_min_m, s.x_max_m), s.label)
    tau = s.delay_s if delay_s is None else delay_s
    settings = DesignSettings(delay_s=tau, delay=delay, flexible=flexible)
    return gain_rows(_design(robot), [posture], [mass_kg], lambda p, a: sector, settings, axes=(axis,))[0]


def seed_table6() -> pd.DataFrame:
    """001 Table 6 as a frame: path, posture, mass_kg, seed_dx_ns_per_m, seed_dy_ns_per_m."""
    return pd.DataFrame(
        SEED_TABLE6, columns=["seed_path", "posture", "mass_kg", "seed_dx_ns_per_m", "seed_dy_ns_per_m"]
    )


def gain_table(rows: Iterable[GainRow]) -> pd.DataFrame:
    """Table 6 beside 001's: one row per posture and mass (a posture on both of 001's paths, P3,
    appears once per path with the same computed values), D_x, D_y and their sources."""
    long = pd.DataFrame([r.__dict__ for r in rows])
    if long.empty:
        raise StabilityDesignError("no postures or masses to tabulate", key="postures")
    wide = long.pivot_table(
        index=["posture", "mass_kg"],
        columns="axis",
        values=[
            "min_damping_ns_per_m",
            "max_damping_ns_per_m",
            "tangency_frequency_rad_s",
            "alpha_n_per_m",
            "beta_n_per_m",
            "robot_mass_kg",
            "robot_stiffness_n_per_m",
            "note",
        ],
        aggfunc="first",
        dropna=False,
    )
    wide.columns = [f"{name}_{axis}" for name, axis in wide.columns]
    wide = wide.reset_index().rename(
        columns={"min_damping_ns_per_m_x": "dx_ns_per_m", "min_damping_ns_per_m_y": "dy_ns_per_m"}
    )
    table = seed_table6().merge(wide, on=["posture", "mass_kg"], how="right")
    for ax in ("x", "y"):
        ours, seed = f"d{ax}_ns_per_m", f"seed_d{ax}_ns_per_m"
        if ours in table:
            table[f"d{ax}_over_seed"] = table[ours] / table[seed]
    table["seed_path"] = table["seed_path"].fillna("-")
    order = {p: i for i, p in enumerate(["1-3-5", "2-3-4", "-"])}
    table = table.sort_values(
        by=["seed_path", "posture", "mass_kg"], key=lambda s: s.map(order) if s.name == "seed_path" else s
    )
    return table.reset_index(drop=True)


def _fmt(v: float, digits: int = 0) -> str:
    return "-" if v is None or not math.isfinite(float(v)) else f"{float(v):.{digits}f}"


def gain_table_markdown(table: pd.DataFrame, caption: str) -> str:
    """Table 6 as Markdown, ours beside 001's, with the sectors and the robot per posture."""
    lines = [
        "| 001 path | posture | M [kg] | D_x [N s/m] | 001 D_x | D_y [N s/m] | 001 D_y | "
        "sector x [N/m] | sector y [N/m] | M_r,x / M_r,y [kg] | K_r,x / K_r,y [kN/m] |",
        "|---|---|---:|---:|---:|---:|---:|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        sx = f"{_fmt(r.get('alpha_n_per_m_x'))}..{_fmt(r.get('beta_n_per_m_x'))}"
        sy = f"{_fmt(r.get('alpha_n_per_m_y'))}..{_fmt(r.get('beta_n_per_m_y'))}"
        mr = f"{_fmt(r.get('robot_mass_kg_x'), 2)} / {_fmt(r.get('robot_mass_kg_y'), 2)}"
        kx, ky = r.get("robot_stiffness_n_per_m_x", math.nan), r.get("robot_stiffness_n_per_m_y", math.nan)
        kr = f"{_fmt(kx / 1e3)} / {_fmt(ky / 1e3)}"
        lines.append(
            f"| {r['seed_path']} | {r['posture']} | {_fmt(r['mass_kg'])} | {_fmt(r.get('dx_ns_per_m'))} | "
            f"{_fmt(r['seed_dx_ns_per_m'])} | {_fmt(r.get('dy_ns_per_m'))} | {_fmt(r['seed_dy_ns_per_m'])} | "
            f"{sx} | {sy} | {mr} | {kr} |"
        )
    notes = []
    for _, r in table.iterrows():
        for ax in ("x", "y"):
            note = r.get(f"note_{ax}")
            if isinstance(note, str) and note:
                notes.append(f"- {r['posture']}, M = {_fmt(r['mass_kg'])} kg, D_{ax}: {note}")
    tail = ("\n\nNo value (-):\n" + "\n".join(dict.fromkeys(notes))) if notes else ""
    return f"{caption}\n\n" + "\n".join(lines) + tail + "\n"


def write_gain_table(table: pd.DataFrame, out_dir: Path, caption: str) -> tuple[Path, Path]:
    """Write ``table6.csv`` and ``table6.md`` into ``out_dir`` (created); returns both paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    csv, md = out_dir / "table6.csv", out_dir / "table6.md"
    tmp_csv, tmp_md = csv.with_suffix(".csv.tmp"), md.with_suffix(".md.tmp")
    table.to_csv(tmp_csv, index=False, float_format="%.6g")
    tmp_md.write_text(gain_table_markdown(table, caption))
    tmp_csv.replace(csv)
    tmp_md.replace(md)
    return csv, md


# ----------------------------------------------------------------------------- Fig. 29 chart


@dataclass(frozen=True)
class ChartGrid:
    """A grid of tool-point positions in a horizontal plane of the workspace.

    Attributes:
        x_m, y_m: Ranges (min, max) [m] in the base frame.
        z_m: Height of the plane [m].
        n_x, n_y: Points per side.
    """

    x_m: tuple[float, float] = (0.70, 1.20)
    y_m: tuple[float, float] = (-0.20, 0.40)
    z_m: float = 1.06
    n_x: int = 100
    n_y: int = 100

    def __post_init__(self) -> None:
        if self.n_x < 2 or self.n_y < 2:
            raise StabilityDesignError(
                f"chart grid needs >= 2 points per side, got {self.n_x} x {self.n_y}", key="n"
            )
        if not (self.x_m[0] < self.x_m[1] and self.y_m[0] < self.y_m[1]):
            raise StabilityDesignError(
                f"chart ranges need min < max, got x {self.x_m}, y {self.y_m}", key="range"
            )

    def xs(self) -> FloatArray:
        return np.linspace(self.x_m[0], self.x_m[1], self.n_x)

    def ys(self) -> FloatArray:
        return np.linspace(self.y_m[0], self.y_m[1], self.n_y)


@dataclass(frozen=True)
class _RowTask:
    robot: str
    x_m: float
    ys_m: tuple[float, ...]
    z_m: float
    link_model: str


def _row_flexibility(task: _RowTask) -> FloatArray:
    """(n_y, 6) M_r (x, y, z), K_r (x, y, z) along one grid row; NaN where the handle pose is not
    reachable within the joint limits (or the IK does not converge in `IK_MAX_ITER`). Inverse
    kinematics continues along the row both ways from the point nearest to P3 (seeded with the P3
    posture), each point from the last one solved."""
    design = _design(task.robot)
    q_p3 = smartsix.table2_postures()["P3"]
    p3 = smartsix.TABLE2_POSITIONS_M["P3"]
    R = smartsix.handle_orientation()
    ys = np.asarray(task.ys_m)
    out = np.full((ys.size, 6), np.nan)
    start = int(np.argmin(np.abs(ys - p3[1])))
    link_model: LinkModel = "beam" if task.link_model == "beam" else "hinge"
    for order in (range(start, ys.size), range(start - 1, -1, -1)):
        q = q_p3  # the last solved posture seeds the next point (an unreachable one keeps it)
        for j in order:
            target = np.array([task.x_m, ys[j], task.z_m])
            try:
                q = smartsix.solve_ik(target, R, q_seed=q, max_iter=IK_MAX_ITER)
            except RuntimeError:
                continue
            f = design.at(q, link_model)
            out[j, :3] = f.mass_kg
            out[j, 3:] = f.stiffness_n_per_m
    return out


_DESIGNS: dict[str, RobotDesignModel] = {}


def _design(robot: str) -> RobotDesignModel:
    if robot not in _DESIGNS:
        _DESIGNS[robot] = RobotDesignModel(robot)
    return _DESIGNS[robot]


@dataclass(frozen=True)
class _DampingTask:
    mass_kg: float
    sector: AxisSector
    settings: DesignSettings
    robot_mass_kg: float
    robot_stiffness_n_per_m: float


def _damping_task(task: _DampingTask) -> tuple[float, float]:
    d, _, w, _ = axis_damping(
        task.mass_kg, task.sector, task.settings, task.robot_mass_kg, task.robot_stiffness_n_per_m
    )
    return d, w


def _imap(fn: Callable[[Any], Any], items: list[Any], jobs: int) -> Iterator[tuple[int, Any]]:
    """(index, fn(item)) as the items finish; in a process pool when jobs > 1."""
    if jobs <= 1 or len(items) <= 1:
        for i, it in enumerate(items):
            yield i, fn(it)
        return
    from study.pool import Retrying, WorkerDied, run_in_pool

    done = run_in_pool(_indexed_call, [(fn, i, it) for i, it in enumerate(items)], jobs)
    try:
        for _, res in done:
            if isinstance(res, WorkerDied):
                raise RuntimeError(f"chart worker died: {res.reason}")
            if isinstance(res, Retrying):
                continue
            yield res[0], res[1]
    finally:
        done.close()


@dataclass
class _ChartMaps:
    """The chart's two pure computations, each result kept in a checkpoint as it finishes (and
    reused from it): a grid row's M_r, K_r (keyed by its x) and a minimum damping (keyed by
    M_r, K_r; M, the sector and the settings are the checkpoint's request)."""

    kept: KeptResults
    jobs: int

    def rows(self, tasks: list[_RowTask]) -> list[FloatArray]:
        return self.kept.map(
            "rows",
            lambda items: _imap(_row_flexibility, items, self.jobs),
            tasks,
            [repr(t.x_m) for t in tasks],
            encode=lambda a: a.tolist(),
            decode=lambda v: np.array(v, dtype=float),
        )

    def dampings(self, tasks: list[_DampingTask]) -> list[tuple[float, float]]:
        return self.kept.map(
            "damp",
            lambda items: _imap(_damping_task, items, self.jobs),
            tasks,
            [f"{t.robot_mass_kg!r},{t.robot_stiffness_n_per_m!r}" for t in tasks],
            encode=list,
            decode=tuple,
        )


def _indexed_call(item: tuple[Callable[[Any], Any], int, Any]) -> tuple[int, Any]:
    fn, i, arg = item
    return i, fn(arg)


@dataclass
class ChartResult:
    """The damping chart of Fig. 29: one row per grid point.

    Attributes:
        frame: Columns x_m, y_m, z_m, reachable, robot_mass_kg, robot_stiffness_n_per_m,
            min_damping_ns_per_m, exact (computed by `min_damping` itself, not interpolated).
        mass_kg, axis, sector, settings: What the chart is for.
        lattice_nodes: Exact minimum dampings on the (M_r, K_r) lattice.
        exact_points: Grid points computed exactly (lattice cells across a tangency branch).
        check_max_rel_error: Largest relative error of the interpolated points on the check sample.
        check_points: Size of that sample.
        elapsed_s: Wall time of the computation.
        reused_results: Rows and minimum dampings taken from the checkpoint of an earlier run.
    """

    frame: pd.DataFrame
    mass_kg: float
    axis: str
    sector: AxisSector
    settings: DesignSettings
    lattice_nodes: int = 0
    exact_points: int = 0
    check_max_rel_error: float = math.nan
    check_points: int = 0
    elapsed_s: float = math.nan
    timings_s: dict[str, float] = field(default_factory=dict)
    reused_results: int = 0


def damping_chart(
    robot: str,
    mass_kg: float,
    axis: str,
    sector: AxisSector,
    settings: DesignSettings,
    grid: ChartGrid,
    rng: np.random.Generator,
    jobs: int = 2,
    lattice_n: int = 9,
    check_points: int = 40,
    exact: bool = False,
    checkpoint: Path | None = None,
) -> ChartResult:
    """Minimum damping along ``axis`` over ``grid`` (001 Fig. 29); see the module docstring.

    Args:
        robot: Robot name.
        mass_kg: Virtual mass M [kg].
        axis: ``x`` or ``y`` (the direction of motion the damping is for).
        sector: The arm's sector along that axis (fixed over the chart).
        settings: Delay and robot model.
        grid: The plane and its points.
        rng: Generator for the choice of the check points.
        jobs: Worker processes.
        lattice_n: Lattice nodes per side in (M_r, K_r).
        check_points: Interpolated points recomputed exactly to measure the interpolation error.
        exact: Compute every point exactly (no lattice).
        checkpoint: Folder of a `study.stability.checkpoint.Checkpoint` opened for this chart's
            request: every row and minimum damping is kept there as it finishes and reused from
            it (a killed chart run again computes only the rest; None: nothing kept).
    """
    if axis not in ("x", "y"):
        raise StabilityDesignError(f"chart axis must be x or y, got {axis!r}", key="axis")
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    j = AXES.index(axis)
    xs, ys = grid.xs(), grid.ys()
    tasks = [
        _RowTask(robot, float(x), tuple(float(y) for y in ys), grid.z_m, settings.link_model) for x in xs
    ]
    maps = _ChartMaps(KeptResults(Checkpoint(checkpoint) if checkpoint is not None else None), jobs)
    rows = maps.rows(tasks)
    flex = np.stack(rows)  # (n_x, n_y, 6)
    timings["kinematics_s"] = time.perf_counter() - t0
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    m_r, k_r = flex[:, :, j].ravel(), flex[:, :, 3 + j].ravel()
    ok = np.isfinite(m_r) & np.isfinite(k_r)
    if not ok.any():
        raise StabilityDesignError(
            "no point of the chart grid is reachable with the handle orientation", key="range"
        )
    d = np.full(m_r.size, np.nan)
    is_exact = np.zeros(m_r.size, dtype=bool)
    t1 = time.perf_counter()
    lattice_nodes = 0
    if exact or not settings.flexible:
        idx = np.flatnonzero(ok)
        if not settings.flexible:  # one value for the whole chart
            ((d0, _),) = maps.dampings([_DampingTask(mass_kg, sector, settings, math.nan, math.nan)])
            d[idx] = d0
        else:
            out = maps.dampings(
                [_DampingTask(mass_kg, sector, settings, float(m_r[i]), float(k_r[i])) for i in idx]
            )
            d[idx] = [o[0] for o in out]
        is_exact[idx] = True
    else:
        lattice_nodes = _interpolate(
            d, is_exact, m_r, k_r, ok, mass_kg, sector, settings, maps.dampings, lattice_n
        )
    timings["damping_s"] = time.perf_counter() - t1
    check_err, n_check = math.nan, 0
    interp = np.flatnonzero(ok & ~is_exact)
    if interp.size and check_points > 0:
        pick = rng.choice(interp, size=min(check_points, interp.size), replace=False)
        out = maps.dampings(
            [_DampingTask(mass_kg, sector, settings, float(m_r[i]), float(k_r[i])) for i in pick]
        )
        truth = np.array([o[0] for o in out])
        check_err = float(np.nanmax(np.abs(d[pick] / truth - 1.0)))
        n_check = int(pick.size)
    timings["check_s"] = time.perf_counter() - t1 - timings["damping_s"]
    frame = pd.DataFrame(
        {
            "x_m": X.ravel(),
            "y_m": Y.ravel(),
            "z_m": grid.z_m,
            "reachable": ok,
            "robot_mass_kg": m_r,
            "robot_stiffness_n_per_m": k_r,
            "min_damping_ns_per_m": d,
            "exact": is_exact,
        }
    )
    return ChartResult(
        frame=frame,
        mass_kg=float(mass_kg),
        axis=axis,
        sector=sector,
        settings=settings,
        lattice_nodes=lattice_nodes,
        exact_points=int(is_exact.sum()),
        check_max_rel_error=check_err,
        check_points=n_check,
        elapsed_s=time.perf_counter() - t0,
        timings_s=timings,
        reused_results=maps.kept.reused,
    )


def _interpolate(
    d: FloatArray,
    is_exact: NDArray[np.bool_],
    m_r: FloatArray,
    k_r: FloatArray,
    ok: NDArray[np.bool_],
    mass_kg: float,
    sector: AxisSector,
    settings: DesignSettings,
    dampings: Callable[[list[_DampingTask]], list[tuple[float, float]]],
    lattice_n: int,
) -> int:
    """Fill ``d`` (in place) by bilinear interpolation on an exact (M_r, K_r) lattice; points in
    cells that straddle a tangency branch are computed exactly. Returns the lattice size."""
    n = max(int(lattice_n), 2)
    lo_m, hi_m = float(m_r[ok].min()), float(m_r[ok].max())
    lo_k, hi_k = float(k_r[ok].min()), float(k_r[ok].max())
    pad_m, pad_k = 1e-9 * max(hi_m, 1.0), 1e-9 * max(hi_k, 1.0)
    gm = np.linspace(lo_m - pad_m, hi_m + pad_m, n)
    gk = np.linspace(lo_k - pad_k, hi_k + pad_k, n)
    nodes = [_DampingTask(mass_kg, sector, settings, float(a), float(b)) for a in gm for b in gk]
    out = dampings(nodes)
    D = np.array([o[0] for o in out]).reshape(n, n)
    W = np.array([o[1] for o in out]).reshape(n, n)
    idx = np.flatnonzero(ok)
    im = np.clip(np.searchsorted(gm, m_r[idx]) - 1, 0, n - 2)
    ik = np.clip(np.searchsorted(gk, k_r[idx]) - 1, 0, n - 2)
    tm = (m_r[idx] - gm[im]) / (gm[im + 1] - gm[im])
    tk = (k_r[idx] - gk[ik]) / (gk[ik + 1] - gk[ik])
    corners_d = np.stack([D[im, ik], D[im + 1, ik], D[im, ik + 1], D[im + 1, ik + 1]])
    corners_w = np.stack([W[im, ik], W[im + 1, ik], W[im, ik + 1], W[im + 1, ik + 1]])
    d[idx] = (
        corners_d[0] * (1 - tm) * (1 - tk)
        + corners_d[1] * tm * (1 - tk)
        + corners_d[2] * (1 - tm) * tk
        + corners_d[3] * tm * tk
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = corners_w.max(axis=0) / corners_w.min(axis=0)
    branchy = ~np.isfinite(ratio) | (ratio > BRANCH_RATIO) | ~np.isfinite(corners_d).all(axis=0)
    redo = idx[branchy]
    if redo.size:
        res = dampings([_DampingTask(mass_kg, sector, settings, float(m_r[i]), float(k_r[i])) for i in redo])
        d[redo] = [r[0] for r in res]
        is_exact[redo] = True
    return n * n


def chart_caption(result: ChartResult) -> str:
    """Caption of the Fig. 29 chart: what is drawn, for which arm, delay and robot model."""
    s, st = result.sector, result.settings
    how = (
        "every point computed exactly"
        if result.exact_points == int(result.frame["reachable"].sum())
        else (
            f"interpolated on a {result.lattice_nodes}-node (M_r, K_r) lattice of exact values, "
            f"{result.exact_points} points across a tangency branch exact; max error "
            f"{100 * result.check_max_rel_error:.2f} % on {result.check_points} exact checks"
        )
    )
    robot = f"two-mass G_F with M_r, K_r ({st.link_model} links)" if st.flexible else "rigid G"
    tau = f"{st.delay_s:.3g} s" if st.delay_min_s is None else f"{st.delay_min_s:.3g}..{st.delay_s:.3g} s"
    return (
        f"Minimum admittance damping D_{result.axis} (circle criterion, 001 Sec. 4) over the plane "
        f"z = {result.frame['z_m'].iloc[0]:.2f} m, handle forward-down; M = {result.mass_kg:g} kg, "
        f"sector {s.alpha_n_per_m:.0f}..{s.beta_n_per_m:.0f} N/m ({s.source}), tau = "
        f"{tau} ({st.delay}), {robot}; {how}. Blank: not reachable."
    )


def write_chart(result: ChartResult, out_dir: Path, stem: str | None = None) -> tuple[Path, Path]:
    """Write the chart as CSV and PNG (Fig. 29) into ``out_dir``; returns (csv, png)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    stem = stem or f"fig29_d{result.axis}_m{result.mass_kg:g}kg"
    csv, png = out_dir / f"{stem}.csv", out_dir / f"{stem}.png"
    tmp = csv.with_suffix(".csv.tmp")
    result.frame.to_csv(tmp, index=False, float_format="%.6g")
    tmp.replace(csv)
    f = result.frame
    xs, ys = np.unique(f["x_m"]), np.unique(f["y_m"])
    Z = f["min_damping_ns_per_m"].to_numpy().reshape(xs.size, ys.size)
    fig, ax = plt.subplots(figsize=(7.0, 6.2))
    mesh = ax.pcolormesh(ys, xs, Z, shading="nearest", cmap="viridis")
    cs = ax.contour(ys, xs, Z, levels=8, colors="white", linewidths=0.6)
    spread = float(np.nanmax(Z) - np.nanmin(Z)) if np.isfinite(Z).any() else 0.0
    ax.clabel(cs, fmt="%.0f" if spread >= 20 else ("%.1f" if spread >= 2 else "%.2f"), fontsize=7)
    for name, p in smartsix.TABLE2_POSITIONS_M.items():
        ax.plot(p[1], p[0], "o", color="red", ms=4)
        ax.annotate(name, (p[1], p[0]), textcoords="offset points", xytext=(4, 4), color="red", fontsize=8)
    ax.set_xlabel("y [m] (base frame)")
    ax.set_ylabel("x [m] (base frame)")
    ax.set_aspect("equal")
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(f"minimum damping D_{result.axis} [N s/m]")
    ax.set_title(f"Fig. 29: minimum D_{result.axis}, M = {result.mass_kg:g} kg, z = {f['z_m'].iloc[0]:.2f} m")
    import textwrap

    fig.text(0.02, 0.01, "\n".join(textwrap.wrap(chart_caption(result), 120)), fontsize=6.5, va="bottom")
    fig.subplots_adjust(bottom=0.2)
    tmp_png = png.with_suffix(".tmp.png")
    fig.savefig(tmp_png, dpi=130)
    plt.close(fig)
    tmp_png.replace(png)
    return csv, png


def bench_chart(n: int = 100, jobs: int = 2, mass_kg: float = 25.0) -> ChartResult:
    """The benchmark of issue 10 §4: an n x n Fig. 29 chart (default 10 000 points) on ``jobs``
    workers, the guidance cohort's sector along x, tau of its subjects, flexible Smart Six.
    ``ChartResult.elapsed_s`` is the wall time (pool start-up included)."""
    from study.stability.posture_sector import cohort_path_sector, default_cohort, load_subjects

    path, n_subjects = default_cohort()
    s = cohort_path_sector(load_subjects(path, n_subjects), "x")
    sector = AxisSector(s.alpha_n_per_m, s.beta_n_per_m, (s.x_min_m, s.x_max_m), path.name)
    return damping_chart(
        "smartsix",
        mass_kg,
        "x",
        sector,
        DesignSettings(delay_s=s.delay_s),
        ChartGrid(n_x=n, n_y=n),
        np.random.default_rng(0),
        jobs=jobs,
    )
