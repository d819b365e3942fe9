"""Numba compiling from nothing, shared out between a pool's workers (issue 13: the cold demo).

A fresh install has no numba cache: every worker of a pool compiles the kernels of a trial
before its first step (about 50 s of CPU on the writing task, 27 s of it the impedance
controller's `_control_step`), and with two workers both compile the same kernels at the same
time. Two things here make each kernel compiled once, by one worker, while the others compile
other kernels:

* `compile_once`: every cached kernel a worker compiles is compiled under an exclusive lock
  (``flock``) on a file beside the kernel's numba cache index. A worker that needs a kernel
  another one is compiling waits for that lock and then loads the kernel from the cache.
* `warm_up`: before its first trial each worker compiles the kernels the run's trials will call
  (`hints`: known signatures, largest first), skipping any whose lock another worker holds, so
  that one worker takes `_control_step` while the other compiles the rest.

Neither changes what is computed: a kernel loaded from the cache is the machine code the same
compilation produced. With a warm cache the warm-up only loads, from the cache, the kernels the
first trial would load. The hints are the kernels' argument types written out (`KernelHint`);
a hint whose types no longer match the call costs one needless compilation, never a wrong result
(tests/test_warmup.py checks them against a real trial's kernels).
"""

from __future__ import annotations

import contextlib
import fcntl
import importlib
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from study.tasks import registry

if TYPE_CHECKING:
    from study.trial_spec import TrialSpec

LOCK_SUFFIX = ".compile-lock"
"""Appended to a kernel's numba index file (``<name>.nbi``) to name its compile lock."""

_TYPE_CODES = {"f": "float64", "i": "int64", "u": "uint8", "b": "boolean"}


@dataclass(frozen=True)
class KernelHint:
    """A kernel and the argument types of its call: ``args`` is a space-separated list of codes,
    ``f`` / ``i`` / ``u`` / ``b`` a float64 / int64 / uint8 / bool scalar, followed by a digit for a
    C-contiguous array of that many dimensions (``f2``: a 2-d float64 array)."""

    module: str
    name: str
    args: str
    part_of: KernelHint | None = None
    """The kernel that calls this one, if the hint is for the caller's sake: skipped once the
    caller is in the cache (its cached code holds this one's)."""

    def dispatcher(self) -> Any:
        """The kernel's numba dispatcher (imports its module)."""
        return getattr(importlib.import_module(self.module), self.name)

    def arg_types(self) -> tuple[Any, ...]:
        """The numba types of ``args``."""
        return tuple(_numba_type(code) for code in self.args.split())

    def compile(self) -> None:
        """Compile the kernel for these types, or load it from the cache."""
        self.dispatcher().compile(self.arg_types())


def _numba_type(code: str) -> Any:
    """The numba type of one code of `KernelHint.args`."""
    from numba import types

    scalar = getattr(types, _TYPE_CODES[code[0]])
    if len(code) == 1:
        return scalar
    return types.Array(scalar, int(code[1:]), "C")


OBSERVER_ARGS = "b f2 f2 f2 f2 f2 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 f f f1 f f1 f f1 f"


def _hints(
    module: str, *kernels: tuple[str, str], part_of: KernelHint | None = None
) -> tuple[KernelHint, ...]:
    return tuple(KernelHint(module, name, args, part_of) for name, args in kernels)


IMPEDANCE = _hints("study.control.impedance", ("_control_step", "f2 f1 f1 f1 f1 f1 f1 f1 f1 f1 f1 f2 f1 f1"))
"""The impedance controller's step (27 s of the writing trial's ~50 s of compiling, its parts
included)."""

IMPEDANCE_PARTS = (
    *_hints("study.robots.model", ("model_pass", "f2 f1 f1"), part_of=IMPEDANCE[0]),
    *_hints(
        "study.control.impedance",
        ("_observer_and_torque", OBSERVER_ARGS),
        ("operational_terms", "f2 f2 f"),
        part_of=IMPEDANCE[0],
    ),
    *_hints("study.control.manipulability", ("manipulability_gradient", "f2 f3"), part_of=IMPEDANCE[0]),
)
"""The four largest kernels `_control_step` calls (19 of its 27 s): compiled first, by whichever
workers are free, so that the worker compiling `_control_step` then loads them from the cache."""

def _elastic_plant_hints() -> tuple[KernelHint, ...]:
    """The torque plant's period in one kernel calling MuJoCo's C step where the plants use it
    (`study.robots.mj_native.AVAILABLE`), else the Python loop's two kernels."""
    from study.robots import mj_native

    period = (
        (("_elastic_period", "i1 f1 f1 f1 b f2 f1 f1 f1 f1 f1 f1 f1 i2 f f i"),)
        if mj_native.AVAILABLE
        else (("_elastic_command", "f1 f1 f1 b f1 f1 f1 f1 f1"), ("_transmission_rows", "f2 f1 f1 f1 i2 f f"))
    )
    rest = (("_site_velocity", "f2 f1 f1 f1 i1 f1"), ("_finite", "f1 f1"))
    return _hints("study.robots.plant", *period, *rest)


ELASTIC_PLANT = _elastic_plant_hints()
"""The torque plant with elastic joints (the LWR4 under the impedance controller)."""

WRITING_SUBJECT = (
    *_hints("study.subjects.subject", ("subject_step", "f1 f1 f2 f2 f1 f1 f2 f1 f1 f1 f1 f1 f f b")),
    *_hints("study.subjects.path_table", ("point", "f2 f f f")),
    *_hints("study.subjects.arm", ("frame_into", "f1 f1 f2")),
    *_hints("study.subjects.subject", ("in_view_into", "f1 f1 f1")),
)
"""The synthetic subject on the writing task (10 s, most of it `subject_step`)."""

APPEND_ROW_ARGS = "f2 i f f1 f1 f1 f1 f2 f1 f1 f1 f1 f1 f1 f f f f1 f f2 f1"

EVERY_TRIAL = (
    *_hints(
        "study.logs.blocks",
        ("fill_records", "f2 i i i u1 i1 i1 i1 i1 i1 u2"),
        ("append_row", APPEND_ROW_ARGS),
    ),
    *_hints("study.control.safety", ("_check_kernel", "f1 f1 f1 f1 f1 f1 f1 f1 f1 f2 f3 f3 f1 f")),
    *_hints("study.control.safety", ("_sos_step", "f2 f3 f1")),
    *_hints("study.logs.writer", ("_place_records", "u1 u2 i1 u2 i1 u2 i1")),
)
"""The log writer and the safety monitor (every trial)."""


def _impedance_arm(spec: TrialSpec) -> bool:
    return bool(spec.table("robot").name != "point" and spec.condition.controller.kind == "impedance")


def _elastic_arm(spec: TrialSpec) -> bool:
    return _impedance_arm(spec) and not spec.table("robot").rigid


def _writing_subject(spec: TrialSpec) -> bool:
    return spec.protocol.meta.task == "writing" and spec.subject is not None


HINT_GROUPS: tuple[tuple[Callable[[TrialSpec], bool], tuple[KernelHint, ...]], ...] = (
    (_impedance_arm, IMPEDANCE_PARTS),
    (_writing_subject, WRITING_SUBJECT),
    (_impedance_arm, IMPEDANCE),
    (_elastic_arm, ELASTIC_PLANT),
    (lambda spec: True, EVERY_TRIAL),
)
"""Each group of hints with the trials that call its kernels, in the order they are warmed up
(largest first: the first worker takes `_control_step`, the others what is left)."""


def hints(specs: Iterable[TrialSpec]) -> tuple[KernelHint, ...]:
    """The kernels the trials ``specs`` call whose signatures are known, largest groups first."""
    specs = list(specs)
    return tuple(h for needed, group in HINT_GROUPS if any(needed(s) for s in specs) for h in group)


def index_path(dispatcher: Any) -> str | None:
    """The numba cache index file (``.nbi``) of a kernel, None if it is not cached."""
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    index = getattr(cache_file, "_index_path", None)  # numba's caching has no public accessor
    return index if isinstance(index, str) else None


def lock_path(dispatcher: Any) -> str | None:
    """The compile lock file of a cached kernel (beside its numba index), None if not cached."""
    index = index_path(dispatcher)
    return f"{index}{LOCK_SUFFIX}" if index else None


def in_cache(hint: KernelHint) -> bool:
    """Whether numba's cache has an index for the kernel no older than its source file (numba
    discards an index older than the source)."""
    dispatcher = hint.dispatcher()
    index = index_path(dispatcher)
    if index is None:
        return False
    try:
        return os.path.getmtime(index) >= os.path.getmtime(dispatcher.py_func.__code__.co_filename)
    except OSError:
        return False


_HELD: set[str] = set()
"""The compile locks this process holds (a kernel compiled within its own compilation, as a
recursive one is, must not wait for itself: ``flock`` locks of two opens of a file exclude each
other even in one process)."""


@contextlib.contextmanager
def kernel_lock(path: str | None, blocking: bool = True) -> Iterator[bool]:
    """Hold the exclusive lock ``path`` (True), or, with ``blocking`` False and the lock held by
    another process, do not wait (False). No path, or a lock this process holds already: True."""
    if path is None or path in _HELD:
        yield True
        return
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        _HELD.add(path)
        try:
            yield True
        finally:
            _HELD.discard(path)
    finally:
        os.close(fd)  # releases the lock


def compile_once() -> None:
    """From now on this process compiles each cached kernel under its lock (`kernel_lock`), so
    that it waits for a kernel another process is compiling and loads it from the cache."""
    from numba.core.dispatcher import Dispatcher

    if getattr(Dispatcher.compile, "_compile_once", False):
        return
    plain = Dispatcher.compile

    def compile(self: Any, sig: Any) -> Any:
        with kernel_lock(lock_path(self)):
            return plain(self, sig)  # first looks in memory, then in the cache

    compile._compile_once = True  # type: ignore[attr-defined]
    Dispatcher.compile = compile  # type: ignore[method-assign]


def warm_up(kernels: Iterable[KernelHint]) -> list[KernelHint]:
    """Compile (or load) each of ``kernels`` in turn, skipping those another process is compiling
    (the trial then waits for them, `compile_once`) and the parts of a kernel already in the
    cache. Returns the kernels another process held.

    A hint that fails to compile is reported on stderr and skipped: the trial compiles what it
    calls on its own, so a stale hint costs time, not the run.
    """
    compile_once()
    skipped = []
    for hint in kernels:
        try:
            if hint.part_of is not None and in_cache(hint.part_of):
                continue  # loading the caller loads this one's code with it
            with kernel_lock(lock_path(hint.dispatcher()), blocking=False) as mine:
                if mine:
                    hint.compile()  # compile_once finds the lock held by this process
                else:
                    skipped.append(hint)
        except Exception as exc:  # noqa: BLE001 - a warm-up must not fail the run
            print(f"study: warm-up of {hint.module}.{hint.name} skipped: {exc}", file=sys.stderr)
    return skipped


def load_cached(kernels: Iterable[KernelHint] | None = None) -> list[KernelHint]:
    """Load from numba's cache each of ``kernels`` (default: every hint of `HINT_GROUPS`) whose
    index is there and fresh (`in_cache`), compiling none of the others: what the fork server of
    a trial pool runs once, before it forks the workers (`study.worker_preload`). Returns the
    kernels loaded. (A hint whose types are not in a fresh index is compiled, as in `warm_up`:
    tests/test_warmup.py keeps the hints equal to a trial's calls.)"""
    if kernels is None:
        kernels = [h for _, group in HINT_GROUPS for h in group]
    cached = []
    for hint in kernels:
        try:
            if in_cache(hint):
                cached.append(hint)
        except Exception as exc:  # noqa: BLE001 - loading ahead must not fail the run
            print(f"study: preload of {hint.module}.{hint.name} skipped: {exc}", file=sys.stderr)
    held = warm_up(cached)
    return [h for h in cached if h not in held]


@dataclass(frozen=True)
class PoolWarmUp:
    """What each pool worker of a run runs before its first trial (picklable): `warm_up` of
    ``kernels``; and ``preload``, the modules the pool's fork server is to import once for all
    its workers (the runner passes them to `study.pool.run_in_pool`).

    ``preload`` names the trials' task modules and the modules of the hinted kernels (the
    controller, the subject model, the log writer): `study.runner` imports them only when a
    trial needs them (issue 13: a `study run` imports what its trials run), so the fork server,
    which imports the runner, would otherwise leave each worker to import them again.
    """

    kernels: tuple[KernelHint, ...]
    preload: tuple[str, ...] = ()

    def __call__(self) -> list[KernelHint]:
        return warm_up(self.kernels)


def pool_warm_up(specs: Iterable[TrialSpec]) -> PoolWarmUp:
    """What each pool worker of a run of ``specs`` runs before its first trial, and what its fork
    server preloads (`PoolWarmUp`)."""
    specs = list(specs)
    kernels = hints(specs)
    tasks = [registry.BUILTIN[t] for t in (s.protocol.meta.task for s in specs) if t in registry.BUILTIN]
    return PoolWarmUp(kernels, tuple(dict.fromkeys([*tasks, *(h.module for h in kernels)])))


__all__ = [
    "EVERY_TRIAL",
    "IMPEDANCE",
    "IMPEDANCE_PARTS",
    "HINT_GROUPS",
    "KernelHint",
    "PoolWarmUp",
    "compile_once",
    "hints",
    "in_cache",
    "index_path",
    "kernel_lock",
    "load_cached",
    "lock_path",
    "pool_warm_up",
    "warm_up",
]
