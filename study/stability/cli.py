"""``study stability``: the stability design of seed 001 (mounted by `study.cli`).

* ``min-damping``: the minimum admittance damping by the circle criterion (001 Section 4, Fig. 5).
* ``sector``: the sector (alpha, beta) of eq. (3) of an arm model or a cohort (001 Fig. 4).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer

from study.stability.cli_options import (
    DelayMinOption,
    DelayOption,
    created_words,
    delay_error,
    missing_folders,
    output_error,
)

app = typer.Typer(
    rich_markup_mode=None,
    help="Stability design of seed 001: minimum admittance damping.",
    no_args_is_help=True,
)

_OPTION = {
    "mass_kg": "--mass-kg",
    "delay_s": "--delay-s",
    "delay": "--delay",
    "sector": "--sector",
    "robot_mass_kg": "--robot-mass-kg",
    "robot_stiffness_n_per_m": "--robot-stiffness-n-per-m",
    "range": "--range-m",
    "axis": "--axis",
    "cohort": "--cohort",
    "delay_min_s": "--delay-min-s",
    "arm": "--arm",
}


@app.callback()
def _group() -> None:
    """Stability design of seed 001: minimum admittance damping by the circle criterion."""


def _fail(message: str) -> NoReturn:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


def _floats(text: str, option: str, count: int, meaning: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        _fail(f"{option} = {text!r}: expected {meaning} ({count} comma-separated numbers)")
    return values


def _check_plot(plot: Path | None) -> Path | None:
    """Exit 2 unless ``--plot`` can be written as a PNG; the folder its writing will create."""
    if plot is None:
        return None
    if plot.suffix.lower() != ".png":
        _fail(f"--plot {plot}: the figure is written as PNG; give a FILE.png")
    message = output_error(plot, "--plot", folder=False)
    if message is not None:
        _fail(message)
    return missing_folders(plot, folder=False)


@app.command("min-damping")
def min_damping_command(
    mass_kg: Annotated[float, typer.Option("--mass-kg", help="Virtual (admittance) mass M in kg, > 0")],
    delay_s: Annotated[float, typer.Option("--delay-s", help="Human reaction delay tau in s, >= 0")],
    sector: Annotated[str, typer.Option("--sector", help="ALPHA,BETA in N/m of eq. (3), 0 < ALPHA < BETA")],
    delay: DelayOption = "pade1",
    robot_mass_kg: Annotated[
        float | None, typer.Option("--robot-mass-kg", help="Robot equivalent mass M_r in kg (flexible robot)")
    ] = None,
    robot_stiffness: Annotated[
        float | None,
        typer.Option("--robot-stiffness-n-per-m", help="Robot equivalent stiffness K_r in N/m (with M_r)"),
    ] = None,
    delay_min_s: DelayMinOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object")] = False,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="Write 001 Fig. 5 (Nyquist plot) as PNG")
    ] = None,
) -> None:
    """Minimum admittance damping D by the circle criterion (001 Section 4, Fig. 5)."""
    from study.stability.circle import min_damping
    from study.stability.errors import StabilityDesignError

    alpha, beta = _floats(sector, "--sector", 2, "ALPHA,BETA in N/m with 0 < ALPHA < BETA")
    if (robot_mass_kg is None) != (robot_stiffness is None):
        _fail("--robot-mass-kg and --robot-stiffness-n-per-m go together (both or neither)")
    created = _check_plot(plot)
    message = delay_error(delay, delay_s, delay_min_s)
    if message is not None:
        _fail(message)
    args = (mass_kg, delay_s, alpha, beta, delay, robot_mass_kg, robot_stiffness, delay_min_s)
    try:
        result = min_damping(*args)
    except StabilityDesignError as exc:
        if exc.key != "sector" or not 0.0 < alpha < beta:
            _fail(f"{_OPTION.get(exc.key, exc.key)}: {exc}")
        from study.stability.infeasible import explain

        why = explain(*args)
        _fail(f"{_OPTION[why.cause]}: {why.text()}")
    if plot is not None:
        from study.stability.figures import nyquist_figure, save

        save(nyquist_figure(result), plot)
    if as_json:
        typer.echo(json.dumps(result.as_dict()))
        return
    robot = (
        "rigid robot"
        if robot_mass_kg is None
        else f"M_r = {robot_mass_kg:g} kg, K_r = {robot_stiffness:g} N/m"
    )
    taus = f"{delay_s:g} s" if delay_min_s is None else f"{delay_min_s:g}..{delay_s:g} s"
    typer.echo(
        f"M = {mass_kg:g} kg, tau = {taus} ({delay}), sector [{alpha:g}, {beta:g}] N/m, {robot}\n"
        f"minimum damping D = {result.min_damping_ns_per_m:.3f} N s/m "
        f"(Nyquist plot tangent to the disk at omega = {result.tangency_frequency_rad_s:.3f} rad/s)"
    )
    if result.max_damping_ns_per_m is not None:
        typer.echo(f"maximum damping D = {result.max_damping_ns_per_m:.3f} N s/m (the robot's mode alone)")
    if plot is not None:
        typer.echo(f"wrote {plot}{created_words(created)}")


@app.command("sector")
def sector_command(
    range_m: Annotated[str, typer.Option("--range-m", help="XMIN,XMAX in m with XMIN < 0 < XMAX")],
    cohort: Annotated[Path | None, typer.Option("--cohort", help="Cohort file (TOML)")] = None,
    arm: Annotated[str | None, typer.Option("--arm", help="b1,b2,b3,a of eq. (2) of 001")] = None,
    axis: Annotated[
        str, typer.Option("--axis", help="Principal axis of a cohort's arm: par, lat, vert")
    ] = "par",
    n: Annotated[int, typer.Option("--n", min=1, help="Subjects drawn from the cohort")] = 10,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write 001 Fig. 4 (the sector) as PNG")] = None,
) -> None:
    """Tightest sector (alpha, beta) of eq. (3) of 001 for sigma in [0, 1] over the range (Fig. 4)."""
    from study.stability.errors import StabilityDesignError
    from study.stability.sector import arm_sector, check_arm_sector, check_range, cohort_sectors
    from study.subjects.cohort import CohortError, load_cohort, sample_cohort
    from study.subjects.stiffness_delay import StiffnessDelayModel

    if (cohort is None) == (arm is None):
        _fail("give exactly one of --cohort FILE or --arm b1,b2,b3,a")
    x_min, x_max = _floats(range_m, "--range-m", 2, "XMIN,XMAX in m with XMIN < 0 < XMAX")
    created = _check_plot(plot)
    try:
        check_range(x_min, x_max)
        if arm is not None:
            b1, b2, b3, a = _floats(arm, "--arm", 4, "b1,b2,b3,a in N/m^3, N/m^2, N/m, N/m")
            model = StiffnessDelayModel(b1, b2, b3, a, tau_s=math.nan)
            one = check_arm_sector(model, arm_sector(model, x_min, x_max))
            doc: dict[str, Any] = {"arm": one.as_dict()}
            rows: list[dict[str, Any] | None] = [doc["arm"]]
            models: list[tuple[str, StiffnessDelayModel, float | None]] = [("arm", model, None)]
            sectors = [one]
            title = f"Arm b1 = {b1:g}, b2 = {b2:g}, b3 = {b3:g}, a = {a:g}"
        else:
            assert cohort is not None
            spec = load_cohort(cohort)
            cs = cohort_sectors(spec, n, x_min, x_max, axis)
            doc = {
                "cohort": spec.name,
                "axis": cs.axis,
                "n": n,
                "subjects": [s.as_dict() for s in cs.subjects],
                "sample_envelope": cs.sample.as_dict(),
                "cohort_envelope": None if cs.cohort is None else cs.cohort.as_dict(),
            }
            rows = [*doc["subjects"], doc["sample_envelope"], doc["cohort_envelope"]]
            params = sample_cohort(spec, n)
            models = [(p.subject_id, p.stiffness_delay_model(axis), p.stiffness_range_m) for p in params]
            sectors = [cs.sample] + ([cs.cohort] if cs.cohort is not None else [])
            title = f"Cohort {spec.name!r} ({cohort}), axis {axis}, n = {n}"
    except (StabilityDesignError, CohortError) as exc:
        key = getattr(exc, "key", "")
        name = _OPTION.get(key, "--cohort" if isinstance(exc, CohortError) else key)
        _fail(f"{name} {arm}: {exc}" if key == "arm" else f"{name}: {exc}")
    if plot is not None:
        from study.stability.figures import save, sector_figure

        save(sector_figure(models, sectors, x_min, x_max, title), plot)
    if as_json:
        typer.echo(json.dumps(doc))
        return
    typer.echo(title)
    head = f"{'alpha [N/m]':>12s} {'at x [m]':>9s} {'beta [N/m]':>12s} {'at x [m]':>9s} {'tau [s]':>12s}"
    typer.echo(f"{'':16s} {head}")
    for r in rows:
        if r is None:
            typer.echo(
                "cohort envelope: not bounded (a distribution of b1, b2, b3, a or the delay has no low/high)"
            )
            continue
        tau = "" if r["delay_s"] is None else f"{r['delay_s']:.3f}"
        if r.get("delay_min_s") is not None and r["delay_min_s"] != r["delay_s"]:
            tau = f"{r['delay_min_s']:.3f}..{tau}"
        typer.echo(
            f"{r['label']:16s} {r['alpha_n_per_m']:12.2f} {r['alpha_at_x_m']:9.4f} "
            f"{r['beta_n_per_m']:12.2f} {r['beta_at_x_m']:9.4f} {tau:>12s}"
        )
    if plot is not None:
        typer.echo(f"wrote {plot}{created_words(created)}")
