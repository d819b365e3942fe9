"""``study stability region``: the stability region of 000 (Section V, Figs. 2, 3, 9) by bisection.

Merged into the ``study stability`` group by `study.cli` (an unnamed sub-app: its command joins
the group). The procedure is `study.stability.region`; the figures `study.stability.region_figures`.

Output folder (``--out DIR``):
    region.csv        one row per (axis, D): alpha_min, mass and T there, the bracket, the status
                      (`study.stability.region.REGION_COLUMNS`)
    evaluations.csv   every probe trial: axis, D, alpha, stable, status, reason, mass, peak index
    bounds.csv        per axis and alpha (0.01 steps): minimum and maximum allowed D (Fig. 2),
                      from alpha_min(D) interpolated between the measured dampings
    damping_ranges.csv  with --bounds-alphas: the same bounds by bisection on D at those alphas
                      (`study.stability.region.RANGE_COLUMNS`)
    region.json       the request, the robot's Lambda(q0) and the comparison with 000
    fig2_damping_bounds.png, fig3_region_T_D.png, fig9_axes.png, figures.md (captions with n)

``--from-grid RUN`` draws the same figures (and region.csv) from a grid run of the probe
(`study run protocols/stability-probe.toml`): per D, alpha_min is the smallest grid alpha above
which every cell is stable (`study.stability.region.region_table_from_grid`).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import numpy as np
import pandas as pd
import typer

from study.stability.cli_options import created_words

if TYPE_CHECKING:
    from study.stability.checkpoint import Checkpoint
    from study.stability.region import Boundary, DampingRange, RegionRequest

app = typer.Typer(rich_markup_mode=None)

DEFAULT_PROTOCOL = Path(__file__).resolve().parent.parent.parent / "protocols" / "stability-probe.toml"
"""The shipped stability-probe protocol (found from any working directory)."""

POSTURES = ("q0", "qi")
"""Named postures of 000 (LWR4): q0 of Section V, q_i of Section VII."""


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _floats(text: str, option: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        _fail(f"{option} takes comma-separated numbers, got {text!r}")
        raise AssertionError from None  # unreachable: _fail exits
    if not values or not all(math.isfinite(v) for v in values):
        _fail(f"{option} takes finite comma-separated numbers, got {text!r}")
    return values


def _posture(name: str | None) -> tuple[float, ...] | None:
    from study.robots import lwr4

    if name is None:
        return None
    if name not in POSTURES:
        _fail(f"--posture must be one of {', '.join(POSTURES)} (000's LWR4 postures), got {name!r}")
    return lwr4.Q0_DEG if name == "q0" else lwr4.QI_DEG


def _write(path: Path, text: str) -> None:
    """Write to a temporary name beside ``path``, then rename (never a half-written file)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _g(value: object) -> str:
    return "none" if value is None else f"{value:.4g}"


def seed_comparison(table: pd.DataFrame) -> dict[str, object]:
    """Per axis: the alpha above which every measured D is stable and the one below which none is
    (000 Fig. 2: 0.25 and about 0.1), over the measured D range. With one damping there is no
    statement over D: both are None and ``at_one_damping`` holds that damping's bracket."""
    out: dict[str, object] = {}
    for axis, t in table.groupby("axis"):
        alpha = t["alpha_min"]
        over_d = t["damping_ns_per_m"].nunique() >= 2
        entry: dict[str, object] = {
            "dampings_ns_per_m": [float(d) for d in sorted(t["damping_ns_per_m"].unique())],
            "every_d_stable_above_alpha": float(alpha.max()) if over_d and alpha.notna().all() else None,
            "no_d_stable_below_alpha": float(alpha.min()) if over_d and alpha.notna().any() else None,
            "seed_every_d_stable_above_alpha": 0.25,
            "seed_no_d_stable_below_alpha": 0.1,
        }
        if not over_d:
            r = t.iloc[0]
            entry["at_one_damping"] = {
                "damping_ns_per_m": float(r["damping_ns_per_m"]),
                "alpha_min": None if pd.isna(r["alpha_min"]) else float(r["alpha_min"]),
                "alpha_unstable": None if pd.isna(r["alpha_unstable"]) else float(r["alpha_unstable"]),
            }
        out[str(axis)] = entry
    return out


def comparison_lines(table: pd.DataFrame) -> list[str]:
    """The console lines of `seed_comparison`: over the measured D range, or one damping's bracket
    (no boundary over D claimed)."""
    lines = []
    for axis, c in seed_comparison(table).items():
        assert isinstance(c, dict)
        ds = c["dampings_ns_per_m"]
        assert isinstance(ds, list)
        one = c.get("at_one_damping")
        if isinstance(one, dict):
            lines.append(
                f"axis {axis}: one damping, D = {one['damping_ns_per_m']:g} N s/m: smallest stable alpha "
                f"{_g(one['alpha_min'])}, largest unstable alpha tested {_g(one['alpha_unstable'])}; no "
                "boundary over D from one damping (000 compares D in [5, 60] N s/m: give --dampings with "
                "two or more)"
            )
            continue
        t = table[table["axis"] == axis]
        floor = t.loc[t["status"] == "stable_at_lower_bound", "alpha_min"]
        low = c["no_d_stable_below_alpha"]
        below = (
            f"some D stable down to alpha = {_g(low)}, the smallest searched (--alpha-lo)"
            if low is not None and len(floor) and float(floor.min()) == low
            else f"none stable below alpha = {_g(low)}"
        )
        lines.append(
            f"axis {axis}: every measured D ({min(ds):g}..{max(ds):g} N s/m, {len(ds)} dampings) stable from "
            f"alpha = {_g(c['every_d_stable_above_alpha'])} (000: 0.25); {below} (000: none below about 0.1)"
        )
    return lines


@app.command("region")
def region_command(
    protocol: Annotated[
        str,
        typer.Argument(help="A stability-probe protocol: a name or a .toml file (default: the shipped one)"),
    ] = str(DEFAULT_PROTOCOL),
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Output folder (must not hold region.csv; run again into the same folder to resume "
            "a stopped run from its probe-trials/)",
        ),
    ] = None,
    axes: Annotated[str, typer.Option("--axes", help="Shaking axes, comma-separated: x, y, z")] = "z",
    dampings: Annotated[
        str, typer.Option("--dampings", help="Dampings D [N s/m], comma-separated")
    ] = "5,10,20,40,60",
    posture: Annotated[
        str | None,
        typer.Option("--posture", help="q0 (000 Section V) or qi (Section VII); default: the protocol's"),
    ] = None,
    mass: Annotated[
        str,
        typer.Option(
            "--mass",
            help="isotropic: lambda = alpha lambda_bar on every axis (Figs. 2, 3); "
            "axis: only the shaken axis at alpha times its natural mass (Fig. 9)",
        ),
    ] = "isotropic",
    tol: Annotated[float, typer.Option("--tol", help="Bisection tolerance on alpha")] = 0.01,
    alpha_lo: Annotated[float, typer.Option("--alpha-lo", help="Smallest alpha searched")] = 0.01,
    hardware_off: Annotated[
        str | None,
        typer.Option(
            "--hardware-off", help="Hardware effects switched off, comma-separated (see --help-effects)"
        ),
    ] = None,
    from_grid: Annotated[
        Path | None,
        typer.Option("--from-grid", help="Draw the figures from a grid run (study run) folder instead"),
    ] = None,
    help_effects: Annotated[
        bool, typer.Option("--help-effects", help="List the hardware effects and exit")
    ] = False,
    bounds_alphas: Annotated[
        str | None,
        typer.Option(
            "--bounds-alphas",
            help="Also bisect on D at these alphas for the minimum and maximum allowed D (Fig. 2)",
        ),
    ] = None,
    d_tol: Annotated[float, typer.Option("--d-tol", help="Tolerance of the bisection on D [N s/m]")] = 1.0,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="Override a protocol field: KEY=VALUE, repeatable")
    ] = None,
    subject: Annotated[
        list[str] | None,
        typer.Option(
            "--subject", help="A field of the shaking subject: KEY=VALUE, e.g. grip_damping_ns_per_m=10"
        ),
    ] = None,
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="Parallel worker processes")] = 1,
) -> None:
    """The smallest stable alpha per damping D and shaking axis (000 Section V: lower alpha from 1
    until the shaking operator makes the robot vibrate), by bisection; Figs. 2, 3 and 9.

    Every probe trial's verdict is kept in OUT/probe-trials/ as it finishes and region-partial.csv
    holds the searches finished so far: a stopped run (Ctrl-C, kill -9) run again with the same
    options and --out reuses them and runs only the rest."""
    from study.protocols import ProtocolError
    from study.protocols_cli import resolve_protocol
    from study.runner import RunError
    from study.stability.region import EFFECTS, RegionError, RegionRequest, run_region, subject_with

    if help_effects:
        for name, what in EFFECTS.items():
            typer.echo(f"{name:>14}: {what}")
        return
    if from_grid is not None:
        _from_grid(from_grid, out or from_grid / "region")
        return
    if out is None:
        _fail("--out DIR is required (the folder for region.csv and the figures)")
        return
    created = _check_out(out)
    try:
        protocol_path = resolve_protocol(protocol)
    except ProtocolError as exc:
        _fail(f"{exc} (PROTOCOL)")
        return
    alphas = _floats(bounds_alphas, "--bounds-alphas") if bounds_alphas else ()
    if any(not 0.0 < a <= 1.0 for a in alphas) or d_tol <= 0:
        _fail(f"--bounds-alphas take alphas in (0, 1] and --d-tol > 0, got {bounds_alphas!r}, {d_tol:g}")
    try:
        operator = subject_with(subject or [])
    except RegionError as exc:
        _fail(str(exc))
        return
    request = RegionRequest(
        protocol_path=protocol_path,
        overrides=tuple(set_ or ()),
        axes=tuple(a.strip() for a in axes.split(",") if a.strip()),
        dampings_ns_per_m=_floats(dampings, "--dampings"),
        q0_deg=_posture(posture),
        mass_mode=mass,
        alpha_lo=alpha_lo,
        tol=tol,
        hardware_off=tuple(e.strip() for e in (hardware_off or "").split(",") if e.strip()),
        subject=operator,
    )
    try:
        request.check()
        n = len(request.axes) * len(request.dampings_ns_per_m)
        start = time.perf_counter()
        done: list[Boundary] = []
        for axis in request.axes:  # a bad --set fails here, before anything is written
            request.protocol(axis)
        trials = _open_trials(out, request)

        def shown(b: Boundary) -> None:
            done.append(b)
            _write_partial(out, done)
            row = b.row()
            typer.echo(
                f"[{len(done)}/{n}] axis {row['axis']} D {row['damping_ns_per_m']:g} N s/m: alpha_min "
                f"{row['alpha_min']:.4g} (bracket ({row['alpha_unstable']:.4g}, {row['alpha_min']:.4g}], "
                f"{row['status']}), {row['evaluations']} trials, {row['wall_s']:.0f} s "
                f"[{time.perf_counter() - start:.0f} s elapsed]",
                err=True,
            )

        per = math.ceil(math.log2((1 - alpha_lo) / tol)) + 2
        typer.echo(f"{n} searches (axes {','.join(request.axes)} x {len(request.dampings_ns_per_m)} D), "
                   f"at most {per} probe trials each", err=True)  # fmt: skip
        boundaries = run_region(request, jobs=jobs, progress=shown, checkpoint=trials.folder)
        ranges = _ranges(boundaries, alphas, d_tol, jobs) if alphas else []
    except (ProtocolError, RegionError, RunError) as exc:
        _fail(str(exc))
        return
    _save(out, request, boundaries, ranges, created)
    (out / PARTIAL).unlink(missing_ok=True)
    trials.remove()


PARTIAL = "region-partial.csv"
"""The searches finished so far (region.csv's columns), rewritten after each (removed at the end)."""
TRIALS = "probe-trials"
"""Subfolder of --out keeping one file per probe trial as it finishes (removed at the end)."""


def _check_out(out: Path) -> Path | None:
    """Exit 2 unless ``--out`` can be the output folder; the folder it will create (None: exists)."""
    from study.stability.cli_options import missing_folders, output_error

    message = output_error(out, "--out", folder=True)
    if message is not None:
        _fail(message)
    if (out / "region.csv").exists():
        _fail(f"{out}/region.csv exists; choose another --out folder (nothing was changed)")
    return missing_folders(out, folder=True)


def _open_trials(out: Path, request: RegionRequest) -> Checkpoint:
    """The checkpoint of probe trials in OUT/probe-trials (reused when it is this request's)."""
    from study.stability.checkpoint import Checkpoint, CheckpointError

    folder = out / TRIALS
    existed = folder.is_dir()
    try:
        trials = Checkpoint.open(folder, request.fingerprint())
    except CheckpointError as exc:
        _fail(f"--out {out}: {exc}; choose another --out folder (nothing was changed)")
        raise AssertionError from None  # unreachable: _fail exits
    if existed and len(trials):
        typer.echo(
            f"resuming: {len(trials)} probe trials of an earlier run of this request in {folder} are "
            "reused (only the rest run)",
            err=True,
        )
    return trials


def _write_partial(out: Path, boundaries: list[Boundary]) -> None:
    """region-partial.csv: the searches finished so far, in the order they finished."""
    from study.stability.region_tables import region_table

    _write(out / PARTIAL, region_table(boundaries).to_csv(index=False, float_format="%.6g"))


def _from_grid(run: Path, out: Path) -> None:
    """region.csv and Figs. 2, 3, 9 of a grid run: its results.csv, and its protocol as the run's
    manifest.json names it (file and overrides; the resolved protocol.toml of a grid run lists
    the generated conditions, whose names, a0.05-d5, its loader refuses)."""
    from study.protocols import ProtocolError, load_protocol
    from study.stability.bisection import RegionError
    from study.stability.region_tables import region_table_from_grid

    results_csv, manifest_json = run / "results.csv", run / "manifest.json"
    for f in (results_csv, manifest_json):
        if not f.is_file():
            _fail(f"{f} not found (--from-grid takes the folder of a `study run` of a stability probe)")
    created = _check_out(out)
    try:
        manifest = json.loads(manifest_json.read_text())
        source = Path(str(manifest["protocol_file"]))
        proto = load_protocol(source, [str(o) for o in manifest.get("overrides", [])])
        if proto.meta.task != "stability-probe":
            raise RegionError(f"{source}: protocol.task is {proto.meta.task!r}, not 'stability-probe'")
        table = region_table_from_grid(pd.read_csv(results_csv), proto)
    except (ProtocolError, RegionError, KeyError, ValueError) as exc:
        _fail(f"--from-grid {run}: {exc}")
        return
    out.mkdir(parents=True, exist_ok=True)
    drawn = _figures(out, table, None)
    _write(out / "region.csv", table.to_csv(index=False, float_format="%.6g"))
    typer.echo(
        table[["axis", "damping_ns_per_m", "alpha_unstable", "alpha_min", "status"]].to_string(index=False)
    )
    for line in comparison_lines(table):
        typer.echo(line)
    typer.echo(f"wrote {out}/region.csv, figures.md{drawn}{created_words(created)} (from the grid of {run})")


def _figures(out: Path, table: pd.DataFrame, ranges: pd.DataFrame | None) -> str:
    """Figs. 2, 3, 9 and figures.md (or, when they cannot be drawn, figures.md saying why and a
    console line); the words for the "wrote" line."""
    from study.stability.region_figures import region_figures, skipped_reason

    reason = skipped_reason(table)
    if reason is not None:
        typer.echo(reason, err=True)
        _write(out / "figures.md", f"{reason}.\n")
        return " (no figures)"
    figures = region_figures(table, out, ranges)
    _write(
        out / "figures.md",
        "\n\n".join(f"![{f.path.stem}]({f.path.name})\n\n*{f.caption}*" for f in figures) + "\n",
    )
    return f" and {len(figures)} figures"


def _ranges(
    boundaries: list[Boundary], alphas: tuple[float, ...], tol: float, jobs: int
) -> list[DampingRange]:
    """The bisection on D at each alpha of ``--bounds-alphas``, with progress."""
    from study.stability.region import run_damping_ranges
    from study.stability.region_tables import region_table

    n = len(alphas) * len({b.case.axis for b in boundaries})
    typer.echo(f"{n} searches on D at fixed alpha (tolerance {tol:g} N s/m)", err=True)
    done = [0]

    def shown(r: DampingRange) -> None:
        done[0] += 1
        row = r.row()
        typer.echo(
            f"[{done[0]}/{n}] axis {r.axis} alpha {r.alpha:g}: D from {row['d_min_ns_per_m']:.4g} to "
            f"{row['d_max_ns_per_m']:.4g} N s/m, {row['evaluations']} trials",
            err=True,
        )

    cases = [b.case for b in boundaries]
    return run_damping_ranges(cases, region_table(boundaries), alphas, tol, jobs, shown)


def _save(
    out: Path,
    request: RegionRequest,
    boundaries: list[Boundary],
    ranges: list[DampingRange],
    created: Path | None = None,
) -> None:
    from study.stability.region import subject_text
    from study.stability.region_tables import RANGE_COLUMNS, damping_bounds, evaluations_table, region_table

    table = region_table(boundaries)
    out.mkdir(parents=True, exist_ok=True)
    alphas = np.round(np.arange(0.01, 1.0001, 0.01), 2)
    bounds = pd.concat([damping_bounds(table, a, alphas) for a in table["axis"].unique()])
    _write(out / "evaluations.csv", evaluations_table(boundaries).to_csv(index=False, float_format="%.6g"))
    _write(out / "bounds.csv", bounds.to_csv(index=False, float_format="%.6g"))
    measured = pd.DataFrame([r.row() for r in ranges], columns=list(RANGE_COLUMNS))
    if ranges:
        _write(out / "damping_ranges.csv", measured.to_csv(index=False, float_format="%.6g"))
    first = boundaries[0].case
    summary = {
        "protocol": str(request.protocol_path),
        "overrides": list(request.overrides),
        "axes": list(request.axes),
        "dampings_ns_per_m": list(request.dampings_ns_per_m),
        "q0_deg": list(first.protocol.robot.q0_deg),
        "mass_mode": request.mass_mode,
        "tol": request.tol,
        "alpha_lo": request.alpha_lo,
        "hardware_off": list(request.hardware_off),
        "subject": subject_text(request.subject),
        "lambda_q0_kg": [list(r) for r in first.inertia.lambda_kg],
        "lambda_bar_kg": first.inertia.lambda_bar_kg,
        "axis_mass_kg": list(first.inertia.axis_mass_kg),
        "axis_alignment": list(first.inertia.axis_alignment),
        "comparison_with_000": seed_comparison(table),
        "probe_trials": int(table["evaluations"].sum()),
    }
    _write(out / "region.json", json.dumps(summary, indent=2))
    _write(out / "region.csv", table.to_csv(index=False, float_format="%.6g"))  # before the figures
    drawn = _figures(out, table, measured if ranges else None)
    cols = ["axis", "damping_ns_per_m", "alpha_unstable", "alpha_min", "mass_kg", "time_constant_s", "status"]
    typer.echo(table[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    for line in comparison_lines(table):
        typer.echo(line)
    typer.echo(
        f"wrote {out}/region.csv, evaluations.csv, bounds.csv, region.json, figures.md{drawn}"
        f"{created_words(created)}"
    )
