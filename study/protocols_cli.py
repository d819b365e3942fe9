"""``study protocols``: what protocols there are, and what one runs (mounted by `study.cli`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from study.protocols.errors import ProtocolError
from study.protocols.loader import load_protocol
from study.protocols.summary import ProtocolSummary, summarize

app = typer.Typer(
    rich_markup_mode=None,
    help="The protocols: a list with one line each, or one protocol in words.",
    invoke_without_command=True,
)

PROTOCOLS_DIR = Path(__file__).resolve().parent.parent / "protocols"


def _folder(folder: Path | None) -> Path:
    if folder is not None:
        return folder
    here = Path("protocols")
    return here if here.is_dir() else PROTOCOLS_DIR


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(2)


@app.callback()
def protocols(
    ctx: typer.Context,
    folder: Annotated[Path | None, typer.Option("--dir", help="Folder of protocol files")] = None,
) -> None:
    """List the protocols (name, task, robot, trials, description); `show NAME` for one."""
    if ctx.invoked_subcommand is not None:
        return
    where = _folder(folder)
    files = sorted(where.glob("*.toml"))
    if not files:
        _fail(f"no protocol files (*.toml) in {where}")
    rows = []
    for f in files:
        try:
            s = summarize(load_protocol(f))
        except ProtocolError as exc:
            rows.append((f.stem, "?", "?", "?", f"does not load: {exc}"))
            continue
        rows.append((s.name, s.task, s.robot, str(s.trials), s.description))
    head = ("name", "task", "robot", "trials")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(4)]
    typer.echo("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)) + "  description")
    for r in rows:
        typer.echo("  ".join(c.ljust(w) for c, w in zip(r[:4], widths, strict=True)) + "  " + r[4])


def resolve_protocol(name: str, folder: Path | None = None) -> Path:
    """The protocol file NAME stands for: a ``.toml`` path as given, else ``<folder>/NAME.toml``
    (folder: ``--dir``, else ./protocols when it exists, else the checkout's protocols/).

    `study protocols show`, `study check` and `study stability region` resolve names with it.

    Raises:
        ProtocolError: No such file; the message lists the protocols of the folder.
    """
    path = Path(name)
    if path.suffix == ".toml":
        if path.is_file():
            return path
        raise ProtocolError(f"protocol file not found: {path}", path=path)
    where = _folder(folder)
    candidate = where / f"{name}.toml"
    if candidate.is_file():
        return candidate
    names = ", ".join(sorted(p.stem for p in where.glob("*.toml")))
    raise ProtocolError(f"no protocol {name!r} in {where}; protocols: {names or 'none'}", path=candidate)


def _resolve(name: str, folder: Path | None) -> Path:
    try:
        return resolve_protocol(name, folder)
    except ProtocolError as exc:
        _fail(str(exc))
        raise AssertionError from None  # unreachable


def _print_summary(s: ProtocolSummary) -> None:
    typer.echo(f"{s.name}: {s.description}")
    typer.echo(f"task {s.task} on the {s.robot}")
    typer.echo(f"subjects: {s.subjects}")
    typer.echo(f"conditions ({len(s.conditions)}):")
    width = max(len(n) for n, _ in s.conditions)
    for name, words in s.conditions:
        typer.echo(f"  {name.ljust(width)}  {words}")
    table, keys = s.task_table
    typer.echo(f"[{table}]:")
    for k, v in keys.items():
        typer.echo(f"  {k} = {v}")
    typer.echo(
        f"trials: {s.trials} ({s.measured_trials} measured), at most {s.max_simulated_s:g} s simulated"
    )


@app.command()
def show(
    name: Annotated[str, typer.Argument(help="Protocol name (e.g. writing-task) or a .toml file")],
    folder: Annotated[Path | None, typer.Option("--dir", help="Folder of protocol files")] = None,
    estimate: Annotated[
        bool, typer.Option("--estimate/--no-estimate", help="Time two short trials for a run-time estimate")
    ] = True,
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="Worker processes for the estimate")] = 2,
) -> None:
    """One protocol in words: conditions, task table, subjects, trials and a run-time estimate."""
    path = _resolve(name, folder)
    try:
        s = summarize(load_protocol(path))
    except ProtocolError as exc:
        _fail(str(exc))
    _print_summary(s)
    if not estimate:
        return
    from study.run_estimate import estimate_run_time

    e = estimate_run_time(path)
    typer.echo(
        f"run time (measured here on two short trials: {e.setup_s:.2f} s setup, "
        f"{e.wall_per_sim_s:.2f} s per simulated s): at most {_duration(e.wall_s(jobs))} "
        f"with --jobs {jobs} (every trial to its duration_s)"
    )


def _duration(seconds: float) -> str:
    """A run time in words: seconds below two minutes (``45 s``), else minutes (``3.4 min``)."""
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"
