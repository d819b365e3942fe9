"""`study reproduce 000|001 [--quick] [--out DIR] [--docs FILE]` (issue 14 §4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from study.reproduce.experiments import ExperimentError
from study.reproduce.run import SEEDS, reproduce

CHECKOUT = Path(__file__).resolve().parents[2]
"""The checkout the experiments run in (their protocol paths are relative to it)."""


def reproduce_command(
    seed: Annotated[str, typer.Argument(help="The seed: 000 (Ficuciello 2015) or 001 (Bascetta, Ferretti)")],
    quick: Annotated[bool, typer.Option("--quick", help="Reduced cohorts (a few minutes), for CI")] = False,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Output folder (default: logs/reproduce-SEED, with --quick logs/reproduce-SEED-quick)",
        ),
    ] = None,
    docs: Annotated[
        Path | None,
        typer.Option(
            "--docs",
            help="Also write the Markdown record of a full run into this file, e.g. docs/reproduction.md "
            "(its other seed's part kept); not with --quick",
        ),
    ] = None,
) -> None:
    """Run every experiment of a seed on synthetic cohorts and write record.md and record.html
    (figures inline): each table and figure of the seed beside the paper's values, with a computed
    verdict. A folder of a stopped reproduction is resumed (finished experiments are reused)."""
    if seed not in SEEDS:
        typer.echo(f"error: seed {seed!r} is not one of: {', '.join(SEEDS)}", err=True)
        raise typer.Exit(2)
    folder = (out or Path(f"logs/reproduce-{seed}{'-quick' if quick else ''}")).resolve()
    if folder.exists() and not folder.is_dir():
        typer.echo(f"error: --out {folder} is a file: give a folder path", err=True)
        raise typer.Exit(2)
    _check_docs(docs, quick)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        judged = reproduce(
            seed, folder, quick, lambda s: typer.echo(s, err=True), CHECKOUT, docs and docs.resolve()
        )
    except ExperimentError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    for j in judged:
        typer.echo(f"{j.item.name:9s} {j.verdict}")
    typer.echo(f"wrote {folder}/record.md and {folder}/record.html" + (f" and {docs}" if docs else ""))


def _check_docs(docs: Path | None, quick: bool) -> None:
    """Exit 2 before anything runs when --docs cannot take the record: a quick record there
    would replace the full one; a folder, or a file in a folder that does not exist."""
    if docs is None:
        return
    if quick:
        typer.echo("error: --docs takes the record of a full run only (drop --quick, or --docs)", err=True)
        raise typer.Exit(2)
    if docs.is_dir():
        typer.echo(
            f"error: --docs {docs} is a folder: give the Markdown file, e.g. docs/reproduction.md", err=True
        )
        raise typer.Exit(2)
    if not docs.parent.is_dir():
        typer.echo(f"error: --docs {docs}: the folder {docs.parent} does not exist", err=True)
        raise typer.Exit(2)
