"""Numba's compiling shared out between processes (study.warmup).

References: the kernel's ``flock`` held by another process (a forked child), and the kernels a
real trial calls, read from numba's dispatchers in a fresh interpreter.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import sys
from multiprocessing.process import BaseProcess
from multiprocessing.synchronize import Event
from pathlib import Path

import pytest

from study import warmup
from study.protocols import load_protocol
from study.runner import resolve_cohort, sample_subjects, trials
from study.trial_spec import TrialSpec

ROOT = Path(__file__).resolve().parent.parent
DEMO = ("subjects.n=1", "subjects.training_repetitions=0", "protocol.repetitions=1")
SMALL = warmup.KernelHint("study.robots.plant", "_finite", "f1 f1")
OTHER = warmup.KernelHint("study.control.safety", "_sos_step", "f2 f3 f1")

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="flock, fork")


def _hold(path: str, held: Event, release: Event) -> None:
    """In a child: hold the lock ``path`` until told to let go."""
    with warmup.kernel_lock(path) as mine:
        assert mine
        held.set()
        release.wait(30)


def _held_elsewhere(path: str | None) -> tuple[BaseProcess, Event]:
    ctx = multiprocessing.get_context("fork")
    held, release = ctx.Event(), ctx.Event()
    child = ctx.Process(target=_hold, args=(path, held, release))
    child.start()
    assert held.wait(30)
    return child, release


def _demo_specs(protocol: str = "writing-task") -> list[TrialSpec]:
    overrides = list(DEMO) if protocol == "writing-task" else []
    p = load_protocol(ROOT / "protocols" / f"{protocol}.toml", overrides)
    return list(trials(p, sample_subjects(p, resolve_cohort(p, None))))


def test_a_lock_another_process_holds_is_not_taken_and_is_taken_once_released() -> None:
    path = warmup.lock_path(SMALL.dispatcher())
    assert path is not None and path.endswith(".nbi" + warmup.LOCK_SUFFIX)
    child, release = _held_elsewhere(path)
    with warmup.kernel_lock(path, blocking=False) as mine:
        assert not mine
    release.set()
    child.join(30)
    with warmup.kernel_lock(path, blocking=False) as mine:
        assert mine
        with warmup.kernel_lock(path, blocking=False) as again:  # re-entrant in this process
            assert again


def test_the_warm_up_skips_a_kernel_another_process_compiles_and_compiles_the_others() -> None:
    child, release = _held_elsewhere(warmup.lock_path(OTHER.dispatcher()))
    try:
        skipped = warmup.warm_up([OTHER, SMALL])
    finally:
        release.set()
        child.join(30)
    assert skipped == [OTHER]
    assert SMALL.arg_types() in SMALL.dispatcher().signatures  # compiled or loaded from the cache


def test_a_part_of_a_cached_kernel_is_skipped_and_a_failing_hint_only_reported(
    capsys: pytest.CaptureFixture[str],
) -> None:
    SMALL.compile()  # now in the cache
    assert warmup.in_cache(SMALL)
    part = warmup.KernelHint("study.no_such_module", "kernel", "f1", part_of=SMALL)
    assert warmup.warm_up([part]) == [] and capsys.readouterr().err == ""  # not even imported
    stale = warmup.KernelHint("study.no_such_module", "kernel", "f1")
    assert warmup.warm_up([stale, SMALL]) == []  # the run goes on
    assert "warm-up of study.no_such_module.kernel skipped" in capsys.readouterr().err


def _compile_in_child(go: Event, done: str) -> None:
    go.wait(30)
    warmup.compile_once()
    SMALL.compile()
    Path(done).write_text("compiled")


def test_a_process_waits_for_a_kernel_another_one_is_compiling(tmp_path: Path) -> None:
    done = tmp_path / "done"
    ctx = multiprocessing.get_context("fork")
    go = ctx.Event()
    child = ctx.Process(target=_compile_in_child, args=(go, str(done)))
    child.start()  # before the lock is taken: a forked child would share it
    with warmup.kernel_lock(warmup.lock_path(SMALL.dispatcher())):
        go.set()
        child.join(1.0)
        assert child.is_alive() and not done.exists()  # it cannot compile while the lock is held here
    child.join(60)
    assert child.exitcode == 0 and done.read_text() == "compiled"


def test_the_hints_follow_the_trials_components() -> None:
    writing = set(warmup.hints(_demo_specs()))
    force = set(warmup.hints(_demo_specs("force-step")))
    one_dof = set(warmup.hints(_demo_specs("one-dof")))
    assert set(warmup.WRITING_SUBJECT) <= writing and not set(warmup.WRITING_SUBJECT) & force
    assert set(warmup.IMPEDANCE) <= force and not set(warmup.IMPEDANCE) & one_dof  # the point robot
    assert one_dof == set(warmup.EVERY_TRIAL)
    assert warmup.hints(_demo_specs())[:4] == warmup.IMPEDANCE_PARTS  # the largest first


TRIAL_KERNELS = """
import json, sys
from numba.core.registry import CPUDispatcher
from study.protocols import load_protocol
from study.runner import resolve_cohort, run_trial, sample_subjects, trials
from pathlib import Path
p = load_protocol(sys.argv[2], sys.argv[3:])
run_trial(next(iter(trials(p, sample_subjects(p, resolve_cohort(p, None))))), log_path=Path(sys.argv[1]))
seen = {}
for name, mod in list(sys.modules.items()):
    for attr, v in list(vars(mod).items()) if name.startswith("study") else ():
        if isinstance(v, CPUDispatcher) and v.py_func.__module__ == name and v.signatures:
            seen[f"{name}.{attr}"] = [str(s) for s in v.signatures]
print(json.dumps(seen))
"""


def test_every_hint_is_a_kernel_and_signature_the_demo_trial_calls(tmp_path: Path) -> None:
    """In a fresh interpreter (nothing warmed up): the demo's first trial, then each hint's
    dispatcher must hold an overload of the hint's types."""
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    protocol = str(ROOT / "protocols" / "writing-task.toml")
    args = [sys.executable, "-c", TRIAL_KERNELS, str(tmp_path / "trial.mcap"), protocol, *DEMO]
    out = subprocess.run(args, capture_output=True, text=True, env=env, check=True)
    seen = json.loads(out.stdout.splitlines()[-1])
    top_level = [h for h in warmup.hints(_demo_specs()) if h not in warmup.IMPEDANCE_PARTS]
    for hint in top_level:  # loaded from the cache, a kernel's callees are not seen (test below)
        assert str(hint.arg_types()) in seen.get(f"{hint.module}.{hint.name}", []), hint


CALLEES = """
import json, sys
from study import warmup
warmup.IMPEDANCE[0].compile()
parts = warmup.IMPEDANCE_PARTS
print(json.dumps({f"{h.module}.{h.name}": [str(s) for s in h.dispatcher().signatures] for h in parts}))
"""


@pytest.mark.slow  # numba compiles the impedance controller from nothing: ~30 s of CPU
def test_the_hinted_parts_of_the_control_step_are_the_kernels_and_signatures_it_calls(tmp_path: Path) -> None:
    """With an empty numba cache (NUMBA_CACHE_DIR), compiling `_control_step` compiles its
    callees; each of `IMPEDANCE_PARTS` must be one of them, with the hint's types."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env["PYTHONPATH"] = f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    out = subprocess.run([sys.executable, "-c", CALLEES], capture_output=True, text=True, env=env, check=True)
    seen = json.loads(out.stdout.splitlines()[-1])
    for hint in warmup.IMPEDANCE_PARTS:
        assert str(hint.arg_types()) in seen[f"{hint.module}.{hint.name}"], hint


PROBE = '''
import gc, os, sys

def state(_):
    """What a worker holds before it runs anything of a trial."""
    from study.robots.plant import _finite
    return len(_finite.overloads), "numba.np.arraymath" in sys.modules, gc.get_freeze_count()
'''

DRIVER = """
import json, sys
import probe
from study import warmup
from study.pool import run_in_pool
warmup.KernelHint("study.robots.plant", "_finite", "f1 f1").compile()  # in the cache
from study.run_libraries import TRIAL_POOL_PRELOAD
preload = TRIAL_POOL_PRELOAD if sys.argv[1] == "trial" else None
print(json.dumps([r for _, r in run_in_pool(probe.state, [0, 1], jobs=2, preload=preload)]))
"""


def _worker_states(tmp_path: Path, preload: str) -> list[list[int]]:
    (tmp_path / "probe.py").write_text(PROBE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    out = subprocess.run([sys.executable, "-c", DRIVER, preload], env=env, capture_output=True, text=True,
                         timeout=300, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_the_trial_pools_workers_start_with_the_cached_kernels_loaded_and_the_heap_frozen(
    tmp_path: Path,
) -> None:
    # The fork server of a trial pool (study.worker_preload) loaded the cached kernel once, and
    # numba's registries, before it forked the workers ...
    for loaded, registries, frozen in _worker_states(tmp_path, "trial"):
        assert loaded == 1 and registries and frozen > 100_000
    # ... a plain pool's workers start with neither (each would load them before its first trial).
    for loaded, registries, frozen in _worker_states(tmp_path, "plain"):
        assert loaded == 0 and not registries and frozen == 0


def test_loading_ahead_loads_a_cached_kernel_and_compiles_none(tmp_path: Path) -> None:
    (tmp_path / "fresh_kernel.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef add_one(x):\n    return x + 1.0\n"
    )
    script = (
        "import sys, json\nfrom study import warmup\nimport fresh_kernel\n"
        "hint = warmup.KernelHint('fresh_kernel', 'add_one', 'f')\n"
        "loaded = warmup.load_cached([hint])\n"
        "print(json.dumps([len(loaded), len(fresh_kernel.add_one.overloads)]))\n"
        "if sys.argv[1] == 'compile': hint.compile()\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}

    def run(arg: str) -> list[int]:
        out = subprocess.run([sys.executable, "-c", script, arg], env=env, capture_output=True, text=True,
                             timeout=300, check=True)  # fmt: skip
        return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]

    assert run("compile") == [0, 0]  # not in the cache: left alone (then compiled, so cached)
    assert run("load") == [1, 1]  # in the cache: loaded, in a fresh process


def test_the_pool_warm_up_preloads_the_task_and_the_kernels_modules() -> None:
    """What `study.runner` no longer imports itself (issue 13): the fork server imports it once
    for every worker (`study.pool.run_in_pool`)."""
    writing = warmup.pool_warm_up(_demo_specs())
    force = warmup.pool_warm_up(_demo_specs("force-step"))
    assert writing.kernels == warmup.hints(_demo_specs())
    needed = {"study.tasks.writing", "study.subjects.subject", "study.control.impedance"}
    assert needed <= set(writing.preload)
    assert "study.tasks.force_step" in force.preload and "study.subjects.subject" not in force.preload
    assert len(writing.preload) == len(set(writing.preload))
