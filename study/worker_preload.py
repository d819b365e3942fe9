"""Imported by the fork server of a run's trial pool (`study.run_libraries.TRIAL_POOL_PRELOAD`): what
every worker would otherwise do itself before its first trial, done once before the workers are
forked, so that each starts with it in memory (issue 13: a study's start).

* the run's libraries and numba's registries, the heap frozen (`study.run_libraries`);
* every hinted kernel that numba's cache holds, loaded from the cache (`study.warmup.
  load_cached`): ~0.4 s of the writing task's. A kernel not in the cache is left to the
  workers, which compile it under its lock while the others compile other kernels
  (`study.warmup.warm_up`): nothing is compiled here, where it would hold up every worker.

Measured on the writing-task study at ``--jobs 2``: each worker spent 1.4-1.5 s on these before
its first trial (docs/performance.md).
"""

from __future__ import annotations

import gc

from study.run_libraries import import_run_libraries
from study.warmup import load_cached


def _prepare() -> None:
    import_run_libraries()
    enabled = gc.isenabled()
    gc.disable()
    try:
        load_cached()
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


_prepare()
