"""``study stability robot | gains | chart``: the robot side of the stability design of 001.

Merged into the ``study stability`` group by `study.cli` (an unnamed sub-app: its commands join
the group). ``robot`` prints M_r and K_r per axis (001 Section 4, `study.stability.flexibility`);
``gains`` regenerates Table 6 and ``chart`` Fig. 29 (001 Section 5.2, `study.stability.tables`).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from study.stability.checkpoint import Checkpoint, fingerprint_hash
from study.stability.cli_options import (
    DelayMinOption,
    DelayOption,
    DelayRangeOption,
    created_words,
    delay_error,
    missing_folders,
    output_error,
)
from study.stability.flexibility import (
    AXES,
    LINK_MODELS,
    ROBOTS,
    FlexibilityError,
    LinkModel,
    RobotDesignModel,
    RobotFlexibility,
    robot_postures,
)

app = typer.Typer(rich_markup_mode=None)


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _chart_checkpoint(out: Path, request: dict[str, Any]) -> Checkpoint:
    """OUT/chart-partial-<hash of the request>/: a chart's rows and dampings as they finish (a
    stopped chart run again with the same options resumes from it; removed when it is written)."""
    folder = out / f"chart-partial-{fingerprint_hash(request)}"
    existed = folder.is_dir()
    kept = Checkpoint.open(folder, request)
    if existed and len(kept):
        typer.echo(f"resuming: the results of an earlier run of this chart in {folder} are reused", err=True)
    return kept


def _discard(kept: Checkpoint, created: Path | None) -> None:
    """Remove a checkpoint, and the folders this run created if they are left empty."""
    kept.remove()
    folder = kept.folder.parent
    while created is not None and folder.is_dir() and not any(folder.iterdir()):
        folder.rmdir()
        if folder == created:
            break
        folder = folder.parent


def _check_out(out: Path) -> Path | None:
    """Exit 2 unless ``--out`` can be a folder; the folder writing it will create (None: exists)."""
    message = output_error(out, "--out", folder=True)
    if message is not None:
        _fail(message)
    return missing_folders(out, folder=True)


def _floats(text: str, option: str, count: int | None = None) -> list[float]:
    """Comma-separated numbers of an option, or exit 2 naming the option."""
    try:
        values = [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        _fail(f"{option} takes comma-separated numbers, got {text!r}")
        raise AssertionError from None  # unreachable: _fail exits
    if count is not None and len(values) != count:
        _fail(f"{option} takes {count} comma-separated numbers, got {len(values)} in {text!r}")
    if not all(math.isfinite(v) for v in values):
        _fail(f"{option} takes finite numbers, got {text!r}")
    return values


def _link_model(text: str) -> LinkModel:
    if text not in LINK_MODELS:
        _fail(f"--link-model must be one of {', '.join(LINK_MODELS)}, got {text!r}")
    return "hinge" if text == "hinge" else "beam"


def _flexibility_text(f: RobotFlexibility) -> str:
    q = ", ".join(f"{math.degrees(v):.3f}" for v in f.q_rad)
    x = ", ".join(f"{v:.4f}" for v in f.tool_position_m)
    lines = [
        f"{f.robot} at {f.posture}: q = [{q}] deg, tool point ({x}) m, link model {f.link_model}",
        f"{'axis':>4} {'M_r [kg]':>9} {'K_r [N/m]':>11} {'K_r joints [N/m]':>17} "
        f"{'f = sqrt(K_r/M_r)/2pi [Hz]':>27}",
    ]
    for j, axis in enumerate(AXES):
        w = f.natural_frequency_rad_s()[j]
        lines.append(
            f"{axis:>4} {f.mass_kg[j]:9.3f} {f.stiffness_n_per_m[j]:11.4g} "
            f"{f.joint_stiffness_n_per_m[j]:17.4g} {w / (2 * math.pi):27.1f}"
        )
    lines.append(
        "M_r = 1/(e_j' J B^-1 J' e_j), K_r = 1/(e_j' (C_J + C_L) e_j) (001 Section 4); K_r joints: C_J alone."
    )
    return "\n".join(lines)


@app.command("robot")
def robot_command(
    robot: Annotated[str, typer.Argument(help=f"Robot: {', '.join(ROBOTS)}")],
    posture: Annotated[
        str | None, typer.Option("--posture", help="Named posture: P1..P5 of 001 Table 2")
    ] = None,
    q_deg: Annotated[
        str | None, typer.Option("--q-deg", help="Joint angles [deg], comma-separated (DH signs)")
    ] = None,
    link_model: Annotated[
        str, typer.Option("--link-model", help="hinge (as simulated) or beam (001's Euler-Bernoulli)")
    ] = "hinge",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object")] = False,
) -> None:
    """Equivalent end-effector mass M_r and stiffness K_r per axis (001 Section 4)."""
    if (posture is None) == (q_deg is None):
        _fail("give exactly one of --posture P1..P5 or --q-deg Q1,...,Q6")
    model = _link_model(link_model)
    try:
        design = RobotDesignModel(robot)
        if posture is not None and posture not in robot_postures(robot):
            _fail(f"--posture must be one of {', '.join(robot_postures(robot))}, got {posture!r}")
        if posture is not None:
            flex = design.at_posture(posture, model)
        else:
            assert q_deg is not None
            q = np.radians(_floats(q_deg, "--q-deg", design.desc.nq))
            lo, hi = design.desc.q_min, design.desc.q_max
            outside = [i + 1 for i in range(design.desc.nq) if not lo[i] <= q[i] <= hi[i]]
            if outside:
                ranges = ", ".join(
                    f"q{i}: {math.degrees(lo[i - 1]):.0f}..{math.degrees(hi[i - 1]):.0f}" for i in outside
                )
                _fail(f"--q-deg outside the joint limits of {robot} ({ranges} deg)")
            flex = design.at(q, model)
    except FlexibilityError as exc:
        _fail(str(exc))
        return
    if as_json:
        typer.echo(json.dumps(flex.to_dict(), indent=2))
    else:
        typer.echo(_flexibility_text(flex))


# ----------------------------------------------------------------------------- Table 6, Fig. 29


def _settings(
    delay_s: float | None,
    delay: str,
    link_model: str,
    rigid: bool,
    default_delay_s: float,
    delay_min_s: float | None = None,
) -> Any:
    from study.stability.tables import DesignSettings

    tau = default_delay_s if delay_s is None else delay_s
    message = delay_error(delay, tau, delay_min_s)
    if message is not None:
        _fail(message)
    return DesignSettings(
        delay_s=tau,
        delay=delay,
        link_model=_link_model(link_model),
        flexible=not rigid,
        delay_min_s=delay_min_s,
    )


def _subjects(cohort: Path | None, n: int | None) -> tuple[Path, list[Any]]:
    from study.stability.errors import StabilityDesignError
    from study.stability.posture_sector import default_cohort, load_subjects

    path, n_default = default_cohort()
    if cohort is not None:
        path = cohort
    if not path.is_file():
        _fail(f"cohort file not found: {path}")
    try:
        return path, load_subjects(path, n_default if n is None else n)
    except StabilityDesignError as exc:
        _fail(str(exc))
        raise AssertionError from None


def _sector_pair(text: str | None, option: str) -> tuple[float, float] | None:
    if text is None:
        return None
    a, b = _floats(text, option, 2)
    if not 0.0 < a < b:
        _fail(f"{option} needs 0 < ALPHA < BETA [N/m], got {text!r}")
    return a, b


@app.command("gains")
def gains_command(
    robot: Annotated[str, typer.Option("--robot", help=f"Robot: {', '.join(ROBOTS)}")] = "smartsix",
    masses: Annotated[
        str, typer.Option("--masses", help="Virtual masses M [kg], comma-separated")
    ] = "2,25,50",
    postures: Annotated[str, typer.Option("--postures", help="Postures of 001 Table 2")] = "P1,P2,P3,P4,P5",
    arm: Annotated[
        str, typer.Option("--arm", help="cohort (the cohort's subjects) or table4 (001 Table 4, per path)")
    ] = "cohort",
    cohort: Annotated[
        Path | None, typer.Option("--cohort", help="Cohort file (default: protocols/linear-guidance.toml's)")
    ] = None,
    subjects: Annotated[
        int | None, typer.Option("--subjects", min=1, help="Subjects drawn (default: the protocol's n)")
    ] = None,
    half_range_m: Annotated[
        str | None, typer.Option("--half-range-m", help="HX,HY: hand range around a posture [m] (0.15,0.10)")
    ] = None,
    delay_s: Annotated[
        float | None, typer.Option("--delay-s", help="Reaction delay [s] (cohort: its longest; table4: 0.1)")
    ] = None,
    delay: DelayOption = "pade1",
    delay_min_s: DelayMinOption = None,
    delay_range: DelayRangeOption = False,
    link_model: Annotated[str, typer.Option("--link-model", help="hinge (as simulated) or beam")] = "hinge",
    rigid: Annotated[
        bool, typer.Option("--rigid", help="Leave the robot's flexibility out (001 Fig. 5's G)")
    ] = False,
    out: Annotated[Path, typer.Option("--out", help="Output folder")] = Path("logs/stability/table6"),
) -> None:
    """001 Table 6: minimum dampings D_x, D_y per posture and virtual mass, beside the seed's.

    Writes table6.csv and table6.md into --out and prints the Markdown table.
    """
    from study.stability.errors import StabilityDesignError
    from study.stability.flexibility import robot_postures
    from study.stability.posture_sector import DEFAULT_HALF_RANGE_M
    from study.stability.tables import write_gain_table

    created = _check_out(out)
    mass_list = _floats(masses, "--masses")
    if not mass_list or min(mass_list) <= 0.0:
        _fail(f"--masses takes masses > 0 kg, got {masses!r}")
    names = [p.strip() for p in postures.split(",") if p.strip()]
    if arm not in ("cohort", "table4"):
        _fail(f"--arm must be one of cohort, table4, got {arm!r}")
    if arm == "table4" and (cohort is not None or subjects is not None):
        _fail("--cohort and --subjects go with --arm cohort, not --arm table4")
    h = dict(DEFAULT_HALF_RANGE_M)
    if half_range_m is not None:
        hx, hy = _floats(half_range_m, "--half-range-m", 2)
        if hx <= 0.0 or hy <= 0.0:
            _fail(f"--half-range-m needs two ranges > 0 m, got {half_range_m!r}")
        h = {"x": hx, "y": hy}
    try:
        design = RobotDesignModel(robot)
        known = list(robot_postures(robot))
        if not names or any(p not in known for p in names):
            _fail(f"--postures must be among {', '.join(known)}, got {postures!r}")
        if delay_range and delay_min_s is not None:
            _fail("give --delay-range (the subjects' delays) or --delay-min-s, not both")
        if arm == "cohort":
            table, caption = _cohort_table(
                design, names, mass_list, h, cohort, subjects, delay_s, delay, link_model, rigid,
                delay_min_s, delay_range,
            )  # fmt: skip
        else:
            if delay_range:
                _fail("--delay-range goes with --arm cohort (001 Table 4 has one delay, 0.1 s)")
            table, caption = _table4_table(
                design, names, mass_list, h, delay_s, delay, link_model, rigid, delay_min_s
            )
    except StabilityDesignError as exc:
        _fail(str(exc))
        return
    csv, md = write_gain_table(table, out, caption)
    typer.echo(md.read_text())
    typer.echo(f"wrote {csv} and {md}{created_words(created)}")


def _tau_words(settings: Any) -> str:
    if settings.delay_min_s is None:
        return f"{settings.delay_s:.3g} s"
    return f"every delay in {settings.delay_min_s:.3g}..{settings.delay_s:.3g} s"


def _robot_words(settings: Any) -> str:
    return f"M_r, K_r of the posture ({settings.link_model} links)" if settings.flexible else "rigid"


def _axis_sector(sector: Any, source: str) -> Any:
    from study.stability.tables import AxisSector

    return AxisSector(sector.alpha_n_per_m, sector.beta_n_per_m, (sector.x_min_m, sector.x_max_m), source)


def _cohort_table(
    design: RobotDesignModel,
    names: list[str],
    masses: list[float],
    h: dict[str, float],
    cohort: Path | None,
    subjects: int | None,
    delay_s: float | None,
    delay: str,
    link_model: str,
    rigid: bool,
    delay_min_s: float | None = None,
    delay_range: bool = False,
) -> tuple[Any, str]:
    """Table 6 with the envelope of a cohort's subjects at each posture."""
    from study.stability.posture_sector import cohort_posture_sector
    from study.stability.tables import gain_rows, gain_table

    path, subs = _subjects(cohort, subjects)
    sectors = {(p, a): cohort_posture_sector(subs, p, a, h[a]) for p in names for a in ("x", "y")}
    shortest = min(s.delay_min_s for s in sectors.values()) if delay_range else delay_min_s
    settings = _settings(
        delay_s, delay, link_model, rigid, max(s.delay_s for s in sectors.values()), shortest
    )
    source = f"{path.name}, {len(subs)} subjects"
    rows = gain_rows(design, names, masses, lambda p, a: _axis_sector(sectors[(p, a)], source), settings)
    caption = (
        f"Table 6 (001 Section 5.2) for the {design.robot}: minimum admittance damping by the circle "
        f"criterion; arm: envelope of {len(subs)} subjects of {path.name} (x: par, y: lat), hand within "
        f"{h['x']:g} m (x) / {h['y']:g} m (y) of the posture; tau = {_tau_words(settings)} "
        f"({settings.delay}); "
        f"robot: {_robot_words(settings)}. 001's values beside ours; P3 is on both of 001's paths (one "
        "computation here)."
    )
    return gain_table(rows), caption


def _table4_table(
    design: RobotDesignModel,
    names: list[str],
    masses: list[float],
    h: dict[str, float],
    delay_s: float | None,
    delay: str,
    link_model: str,
    rigid: bool,
    delay_min_s: float | None = None,
) -> tuple[Any, str]:
    """Table 6 with 001 Table 4's arm per path: each path's rows beside the seed's same path."""
    import pandas as pd

    from study.stability.posture_sector import PATHS, table4_posture_sector
    from study.stability.tables import gain_rows, gain_table

    settings = _settings(delay_s, delay, link_model, rigid, 0.1, delay_min_s)
    parts = []
    for path_name, on_path in PATHS.items():
        here = [p for p in names if p in on_path]
        if not here:
            continue

        def sectors(p: str, a: str, pn: str = path_name) -> Any:
            return _axis_sector(table4_posture_sector(pn, p, a, h[a], settings.delay_s), f"001 Table 4, {pn}")

        part = gain_table(gain_rows(design, here, masses, sectors, settings))
        parts.append(part[part["seed_path"].isin([path_name, "-"])])
    caption = (
        f"Table 6 (001 Section 5.2) for the {design.robot} with 001 Table 4's average arm per path "
        f"(unclipped), hand within {h['x']:g} m (x) / {h['y']:g} m (y) of the posture; tau = "
        f"{_tau_words(settings)} ({settings.delay}); robot: {_robot_words(settings)}."
    )
    return pd.concat(parts, ignore_index=True), caption


@app.command("chart")
def chart_command(
    out: Annotated[Path, typer.Option("--out", help="Output folder (CSV + PNG)")],
    robot: Annotated[str, typer.Option("--robot", help=f"Robot: {', '.join(ROBOTS)}")] = "smartsix",
    mass_kg: Annotated[float, typer.Option("--mass-kg", help="Virtual mass M [kg]")] = 25.0,
    axis: Annotated[str, typer.Option("--axis", help="Direction of motion: x (001 Fig. 29) or y")] = "x",
    cohort: Annotated[
        Path | None, typer.Option("--cohort", help="Cohort file (default: protocols/linear-guidance.toml's)")
    ] = None,
    subjects: Annotated[int | None, typer.Option("--subjects", min=1, help="Subjects drawn")] = None,
    sector: Annotated[
        str | None, typer.Option("--sector", help="ALPHA,BETA [N/m] instead of the cohort's")
    ] = None,
    x_m: Annotated[str, typer.Option("--x-m", help="XMIN,XMAX of the grid [m]")] = "0.70,1.20",
    y_m: Annotated[str, typer.Option("--y-m", help="YMIN,YMAX of the grid [m]")] = "-0.20,0.40",
    z_m: Annotated[float, typer.Option("--z-m", help="Height of the plane [m] (001 Table 2: 1.06)")] = 1.06,
    n: Annotated[int, typer.Option("--n", min=2, help="Points per side (n x n grid)")] = 100,
    delay_s: Annotated[float | None, typer.Option("--delay-s", help="Reaction delay [s]")] = None,
    delay: DelayOption = "pade1",
    delay_min_s: DelayMinOption = None,
    delay_range: DelayRangeOption = False,
    link_model: Annotated[str, typer.Option("--link-model", help="hinge or beam")] = "hinge",
    rigid: Annotated[bool, typer.Option("--rigid", help="Leave the robot's flexibility out")] = False,
    exact: Annotated[bool, typer.Option("--exact", help="Every point by min_damping (slow)")] = False,
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="Worker processes")] = 2,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the interpolation check points")] = 0,
) -> None:
    """001 Fig. 29: minimum damping over a grid of the guidance plane, as CSV and PNG.

    The sector is the cohort's over the whole guidance path along the axis (x: P1..P5, y: P2..P4),
    fixed over the chart; the robot's M_r, K_r change from point to point.
    """
    from study.stability.errors import StabilityDesignError
    from study.stability.posture_sector import cohort_path_sector
    from study.stability.tables import AxisSector, ChartGrid, chart_caption, damping_chart, write_chart

    created = _check_out(out)
    if axis not in ("x", "y"):
        _fail(f"--axis must be one of x, y, got {axis!r}")
    if not (math.isfinite(mass_kg) and mass_kg > 0.0):
        _fail(f"--mass-kg must be a number > 0, got {mass_kg!r}")
    xr, yr = _floats(x_m, "--x-m", 2), _floats(y_m, "--y-m", 2)
    for name, (lo, hi) in (("--x-m", xr), ("--y-m", yr)):
        if not lo < hi:
            _fail(f"{name} takes MIN,MAX with MIN < MAX [m], got {lo:g},{hi:g}")
    pair = _sector_pair(sector, "--sector")
    try:
        RobotDesignModel(robot)
        grid = ChartGrid((xr[0], xr[1]), (yr[0], yr[1]), z_m, n, n)
        if pair is not None:
            if cohort is not None or subjects is not None:
                _fail("--sector replaces --cohort/--subjects: give one or the other")
            if delay_range:
                _fail("--delay-range needs the cohort's subjects, not --sector (use --delay-min-s)")
            axis_sector = AxisSector(pair[0], pair[1], (math.nan, math.nan), "given")
            tau_default, shortest = 0.1, delay_min_s
        else:
            path, subs = _subjects(cohort, subjects)
            s = cohort_path_sector(subs, axis)
            axis_sector = AxisSector(
                s.alpha_n_per_m, s.beta_n_per_m, (s.x_min_m, s.x_max_m), f"{path.name}, {len(subs)} subjects"
            )
            tau_default = s.delay_s
            shortest = s.delay_min_s if delay_range else delay_min_s
        if delay_range and delay_min_s is not None:
            _fail("give --delay-range (the subjects' delays) or --delay-min-s, not both")
        settings = _settings(delay_s, delay, link_model, rigid, tau_default, shortest)
        request = {
            "robot": robot, "mass_kg": mass_kg, "axis": axis, "sector": dataclasses.asdict(axis_sector),
            "settings": dataclasses.asdict(settings), "grid": dataclasses.asdict(grid), "seed": seed,
            "exact": exact,
        }  # fmt: skip
        kept = _chart_checkpoint(out, request)
        try:
            result = damping_chart(
                robot,
                mass_kg,
                axis,
                axis_sector,
                settings,
                grid,
                np.random.default_rng(seed),
                jobs=jobs,
                exact=exact,
                checkpoint=kept.folder,
            )
        except StabilityDesignError:
            _discard(kept, created)  # a deterministic failure: nothing worth resuming
            raise
    except StabilityDesignError as exc:
        where = " (--x-m, --y-m, --z-m)" if exc.key == "range" else ""
        _fail(f"{exc}{where}")
        return
    csv, png = write_chart(result, out)
    kept.remove()
    d = result.frame["min_damping_ns_per_m"]
    typer.echo(chart_caption(result))
    typer.echo(
        f"D_{axis}: {d.min():.1f} .. {d.max():.1f} N s/m over {int(result.frame['reachable'].sum())} "
        f"reachable points of {len(result.frame)}; {result.elapsed_s:.1f} s "
        f"(kinematics {result.timings_s['kinematics_s']:.1f} s, jobs {jobs})"
        + (f"; {result.reused_results} results reused from {kept.folder}" if result.reused_results else "")
    )
    typer.echo(f"wrote {csv} and {png}{created_words(created)}")
