"""Sub-commands of `study` imported only when they run (issue 13: startup).

`study run` of a 1 s trial must start in well under a second and a half; importing every
sub-command's module up front (python-control and matplotlib through the stability commands,
scipy.signal and pandas through `identify`) cost about 2 s of it. A `LazyGroup` knows each lazy
sub-command by its name and a loader; `study --help` still lists them all (it loads them to read
their help), while `study run ...` imports none of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import typer
from typer import _click as click  # Typer 0.29 carries its own click
from typer.core import TyperGroup


@dataclass(frozen=True)
class LazyCommand:
    """A sub-command loaded on first use.

    Attributes:
        load: Returns the sub-command: a `typer.Typer` (a group of commands) or a function
            written for ``typer.Typer.command``.
        help: The group's help line (as given to ``add_typer``); unused for a function, whose
            docstring is its help.
    """

    load: Callable[[], Any]
    help: str | None = None


def build_command(name: str, target: Any, help_text: str | None, settings: dict[str, Any]) -> click.Command:
    """The click command Typer would have built for ``target`` registered under ``name`` on a
    Typer created with ``settings`` (so the help is formatted as for an eager sub-command)."""
    parent = typer.Typer(**settings)
    if isinstance(target, typer.Typer):
        parent.add_typer(target, name=name, help=help_text)
    else:
        parent.command(name=name)(target)
    group = typer.main.get_group(parent)
    return group.commands[name]


class LazyGroup(TyperGroup):
    """A Typer group whose `lazy` sub-commands are imported when they are asked for.

    Subclass it with a `lazy` table (name -> `LazyCommand`, in the order `--help` lists them,
    after the eager commands) and `settings` (the keyword arguments of the parent Typer).
    """

    lazy: ClassVar[dict[str, LazyCommand]] = {}
    settings: ClassVar[dict[str, Any]] = {}

    def list_commands(self, ctx: click.Context) -> list[str]:
        """The eager commands in their order of creation, then the lazy ones."""
        return [n for n in self.commands if n not in self.lazy] + list(self.lazy)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """The command ``cmd_name``, importing its module the first time (None if unknown)."""
        if cmd_name not in self.commands and cmd_name in self.lazy:
            entry = self.lazy[cmd_name]
            self.commands[cmd_name] = build_command(cmd_name, entry.load(), entry.help, self.settings)
        return self.commands.get(cmd_name)
