"""The task registry: each task declares what it is in its own module; the runner looks it up here.

A task module ends with one declaration::

    TASK = register(TaskKind(
        name="force-step",            # the protocol's ``protocol.task``
        build=build,                  # (TrialSpec, Plant, Generator) -> TrialTask, one trial
        table="force", spec_type=ForceSpec,   # the protocol table it reads
        metrics=(...), events=(...),  # the results.csv columns and the events it writes
        analysis_plan="force-step",   # analysis/<name>.toml, its default analysis plan
    ))

and the runner (`study.runner`) knows no task by name: it builds a trial's task with
`build_task`, which finds the task of ``protocol.task`` here. Adding a task is one module with
its declaration, and one line in `BUILTIN` (the module that declares each built-in kind, so that
the kinds are known, e.g. to validate a protocol, without importing every task). A kind
registered at run time (a test's toy task, a plug-in) needs no `BUILTIN` line.

This module imports no task and nothing above `study.trial_spec`, so every layer may ask it
which kinds exist (`kinds`): the protocol loader names them when ``protocol.task`` is none of
them.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

if TYPE_CHECKING:
    import numpy as np

    from study.control.controller import Controller
    from study.protocols.schema import Condition, ControllerSpec, Protocol
    from study.robots.model import ControlModel
    from study.robots.plant import Plant
    from study.tasks.task import TrialTask
    from study.trial_spec import TrialSpec

BuildTask = Callable[["TrialSpec", "Plant", "np.random.Generator"], "TrialTask"]
"""Builds the task of one trial: (spec, plant at q0, the trial's generator) -> `TrialTask`."""
BuildController = Callable[["TrialSpec", "ControlModel", float], "Controller"]
"""Builds the controller of a trial whose ``controller.kind`` is ``trajectory`` (the robot moves
the handle along a motion the task programs): (spec, control model, control period [s])."""
GenerateConditions = Callable[["ControllerSpec", Any], "tuple[Condition, ...]"]
"""The conditions a task implies when its protocol file lists none: (the ``[controller]`` spec,
the task's own table) -> conditions (the loader's `generated_conditions`)."""
CheckProtocol = Callable[["Protocol"], None]
"""A rule across the protocol's tables that the task needs (e.g. its force starts within the
trial); raises `study.protocols.errors.FieldError` naming the dotted key."""

BUILTIN: Final[dict[str, str]] = {
    "force-step": "study.tasks.force_step",
    "one-dof": "study.tasks.one_dof",
    "writing": "study.tasks.writing",
    "linear-guidance": "study.tasks.guidance",
    "circular-guidance": "study.tasks.guidance",
    "identification": "study.tasks.identification",
    "stability-probe": "study.tasks.stability_probe",
    "disturbance": "study.tasks.disturbance",
}
"""The built-in kinds and the module that declares each (imported on first use)."""


@dataclass(frozen=True)
class TaskKind:
    """What a task is: a protocol's ``protocol.task`` names one.

    Attributes:
        name: The kind, as ``protocol.task`` writes it.
        build: Builds the task of one trial (`BuildTask`).
        description: One line for the reader (what the task is, after which seed section).
        table: TOML name of the protocol table the task reads its parameters from (None: none).
        spec_type: The schema dataclass of that table (`study.protocols.schema`).
        metrics: The columns its ``metrics`` writes into results.csv (beside the runner's).
        events: The events it logs itself (`TrialTask.end` adds ``end`` and the statuses).
        analysis_plan: Its default analysis plan, ``analysis/<analysis_plan>.toml``.
        report_sections: The report sections its runs can carry (names of
            `study.analysis.sections.SECTIONS`; the report draws them).
        report_default: The sections its report shows when the plan names none.
        controller: Builds its controller when the condition's ``controller.kind`` is
            ``trajectory`` (`BuildController`); None: the task runs no programmed motion.
        conditions: The conditions it implies when the file lists none (`GenerateConditions`);
            None: the protocol's one condition "default".
        check: Its rule across the protocol's tables (`CheckProtocol`), run by
            `Protocol.check` after the tables' own; None: none.
        stability_design: The stability design of 001 covers it (the human arm on the handle of
            the admittance-controlled Smart Six, `study.stability.check.check_applicable`).
    """

    name: str
    build: BuildTask
    description: str = ""
    table: str | None = None
    spec_type: type | None = None
    metrics: tuple[str, ...] = ()
    events: tuple[str, ...] = ()
    analysis_plan: str | None = None
    report_sections: tuple[str, ...] = ()
    report_default: tuple[str, ...] = ()
    controller: BuildController | None = None
    conditions: GenerateConditions | None = None
    check: CheckProtocol | None = None
    stability_design: bool = False

    @property
    def module(self) -> str:
        """The module that declares the task (where its ``build`` lives)."""
        return str(getattr(self.build, "__module__", ""))


class UnknownTaskError(ValueError):
    """``protocol.task`` names no registered task (the message lists the kinds)."""


_REGISTERED: dict[str, TaskKind] = {}


def register(kind: TaskKind) -> TaskKind:
    """Add ``kind`` to the registry and return it (a module's ``TASK = register(...)``).

    The same module may register its kind again (a reload); another module may not take a name.

    Raises:
        ValueError: ``kind.name`` is registered by another module, or is a built-in kind of
            another module (`BUILTIN`); it names a table without its dataclass, or a table
            another registered kind reads with another dataclass.
    """
    owner = BUILTIN.get(kind.name)
    held = _REGISTERED.get(kind.name)
    if owner is not None and owner != kind.module:
        raise ValueError(f"task {kind.name!r} is declared by {owner}, not {kind.module}")
    if held is not None and held.module != kind.module:
        raise ValueError(f"task {kind.name!r} is already registered by {held.module}")
    if kind.table is not None and kind.spec_type is None:
        raise ValueError(f"task {kind.name!r} declares table [{kind.table}] but no spec_type (its dataclass)")
    for other in _REGISTERED.values():
        if other.name != kind.name and other.table == kind.table and other.spec_type is not kind.spec_type:
            raise ValueError(
                f"task {kind.name!r}: table [{kind.table}] is read by task {other.name!r} as "
                f"{getattr(other.spec_type, '__name__', other.spec_type)}, not "
                f"{getattr(kind.spec_type, '__name__', kind.spec_type)}"
            )
    _REGISTERED[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Remove a kind registered at run time (a built-in kind cannot be removed)."""
    if name in BUILTIN:
        raise ValueError(f"task {name!r} is built in ({BUILTIN[name]}); it cannot be unregistered")
    _REGISTERED.pop(name, None)


@contextmanager
def registered(kind: TaskKind) -> Iterator[TaskKind]:
    """``kind`` registered for the duration of a ``with`` block (a test's toy task)."""
    register(kind)
    try:
        yield kind
    finally:
        unregister(kind.name)


def kinds() -> tuple[str, ...]:
    """The names of the registered kinds: the built-in ones, then those registered at run time
    (imports no task module)."""
    return (*BUILTIN, *(n for n in _REGISTERED if n not in BUILTIN))


def get(name: str) -> TaskKind:
    """The task called ``name``, importing its module if it is built in and not yet loaded.

    Raises:
        UnknownTaskError: No such kind (the message lists the registered ones).
    """
    if name not in _REGISTERED and name in BUILTIN:
        importlib.import_module(BUILTIN[name])
        if name not in _REGISTERED:
            raise UnknownTaskError(f"module {BUILTIN[name]} declares no task {name!r} (study.tasks.registry)")
    kind = _REGISTERED.get(name)
    if kind is None:
        raise UnknownTaskError(f"unknown task {name!r}; registered tasks: {', '.join(kinds())}")
    return kind


def runtime_kinds() -> tuple[TaskKind, ...]:
    """The kinds registered at run time (not in `BUILTIN`; imports no task module)."""
    return tuple(k for n, k in _REGISTERED.items() if n not in BUILTIN)


def declared_tables() -> tuple[tuple[str, type], ...]:
    """(TOML name, schema dataclass) of each protocol table a run-time kind declares
    (``TaskKind.table`` and ``spec_type``): the protocol loader validates and builds these
    tables from the declaration, beside the fixed tables of `study.protocols.schema`. The
    built-in kinds' tables are the schema's (tests/test_registry.py holds that)."""
    out: dict[str, type] = {}
    for k in runtime_kinds():
        if k.table is not None and k.spec_type is not None:
            out.setdefault(k.table, k.spec_type)
    return tuple(out.items())


def all_kinds() -> tuple[TaskKind, ...]:
    """Every registered kind, in `kinds` order (imports the built-in modules)."""
    return tuple(get(name) for name in kinds())


def build_task(spec: TrialSpec, plant: Plant, rng: np.random.Generator) -> TrialTask:
    """The task of ``spec``'s protocol for this trial (`TaskKind.build` of ``protocol.task``)."""
    return get(spec.protocol.meta.task).build(spec, plant, rng)
