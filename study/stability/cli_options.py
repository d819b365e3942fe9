"""Options shared by the ``study stability`` commands: one definition of the delay options and of
what they allow, and the checks of output paths made before any computation.

The delay's bounds are those of the model (`study.stability.delay.delay_model`: tau >= 0, the
shortest delay of a range in [0, tau], a Pade order 1..10 or the exact delay); `delay_error`
words a violation with the option's name, the same in ``min-damping``, ``gains`` and ``chart``.

Output paths follow `study run --out`: missing parent folders are created (and the command says
which); a path that cannot be written (a parent that is a file, a file where a folder is needed
or the reverse, no write permission) is refused with exit 2 before anything is computed
(`output_error`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from study.stability.delay import DELAY_CHOICES, delay_model
from study.stability.errors import StabilityDesignError

DelayOption = Annotated[
    str, typer.Option("--delay", help="Delay model: pade1 (001's), padeN (N = 1..10) or exact")
]
DelayMinOption = Annotated[
    float | None,
    typer.Option(
        "--delay-min-s",
        help="Shortest delay [s], 0 <= this <= --delay-s: the damping holds for every delay in between",
    ),
]
DelayRangeOption = Annotated[
    bool, typer.Option("--delay-range", help="Hold for the subjects' delays (shortest..longest)")
]

_DELAY_OPTION = {"delay": "--delay", "delay_s": "--delay-s", "delay_min_s": "--delay-min-s"}


def delay_error(delay: str, delay_s: float, delay_min_s: float | None) -> str | None:
    """The message for delay options the model refuses (None: accepted).

    Args:
        delay: ``--delay`` (pade1, padeN, exact).
        delay_s: ``--delay-s`` (or the default it stands for) [s].
        delay_min_s: ``--delay-min-s`` [s] (None: one delay).
    """
    try:
        delay_model(delay, delay_s, delay_min_s)
    except StabilityDesignError as exc:
        if exc.key == "delay":
            return f"--delay must be one of {DELAY_CHOICES}, got {delay!r}"
        if exc.key == "delay_s":
            return f"--delay-s must be a number >= 0 s, got {delay_s!r}"
        if exc.key == "delay_min_s":
            return (
                f"--delay-min-s must be a number in [0, {delay_s:g}] s (0 <= --delay-min-s <= --delay-s "
                f"= {delay_s:g} s), got {delay_min_s!r}"
            )
        return f"{_DELAY_OPTION.get(exc.key, exc.key)}: {exc}"
    return None


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists ('.' for a relative path whose first part is
    missing)."""
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def output_error(path: Path, option: str, folder: bool) -> str | None:
    """Why ``path`` cannot be written as ``option`` (a folder when ``folder``, else a file), or None.

    Checked before computing, so a long run does not end in a traceback. A missing parent is not
    an error (it is created, as `study run --out` does), but an ancestor that is a file is.
    """
    base = _first_existing(path)
    if base == path:
        if folder and not path.is_dir():
            return f"{option} {path}: is a file, not a folder"
        if not folder and path.is_dir():
            return f"{option} {path}: is a folder; give a file name"
        target = path if folder else path.parent
        if not os.access(target, os.W_OK):
            return f"{option} {path}: {target} is not writable"
        return None
    if not base.is_dir():
        return f"{option} {path}: {base} is a file, not a folder"
    if not os.access(base, os.W_OK):
        return f"{option} {path}: cannot create folders in {base} (not writable)"
    return None


def missing_folders(path: Path, folder: bool) -> Path | None:
    """The outermost folder that writing ``path`` will create (None: its folder exists)."""
    target = path if folder else path.parent
    if target.exists():
        return None
    top = target
    while not top.parent.exists():
        top = top.parent
    return top


def created_words(created: Path | None) -> str:
    """`` (created the folder X)`` for a "wrote" line, or ``""``."""
    return "" if created is None else f" (created the folder {created})"
