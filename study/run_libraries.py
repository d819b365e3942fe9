"""A run's libraries, imported once per process with the cyclic garbage collector paused.

`import_run_libraries` imports numpy, numba, MuJoCo, Pinocchio and pandas (through
`study.runner`) and numba's CPU target registries (which the first kernel call would load:
numba.np.*, and scipy.linalg through numba's BLAS check) with the collector paused, then moves
every object they created to the permanent generation (`gc.freeze`), which no collection walks
(issue 13: startup). The ~200 000 objects those imports create live as long as the process, yet
each full collection walked them all: ~0.3 s of CPU of a 1 s trial's `study run` went to
collections during the imports and numba's first dispatch. The collector still runs on
everything created afterwards; the cyclic garbage of the imports is not reclaimed (the peak RSS
of a 1 s trial's run is the same, 350 MB).

Two processes call it: the `study` command before a run (`study.cli`), and the fork server of a
run's pool (`study.worker_preload`), whose workers inherit the imports, the registries and the
frozen heap instead of each paying for them before its first trial.
"""

from __future__ import annotations

import gc
import sys

WORKER_PRELOAD = "study.worker_preload"
"""The module whose import, by the fork server of a pool of trials, prepares its workers."""

TRIAL_POOL_PRELOAD = (WORKER_PRELOAD, "study.runner")
"""What the fork server of a run's trial pool imports (after `study.pool_guard`): the workers'
preparation (`study.worker_preload`), then the module of the trial function
(`study.runner._run_and_save`). Here, in a module that imports nothing, for `study.cli` to start
that fork server before anything else."""


def import_run_libraries() -> None:
    """Import `study.runner` and numba's registries with the collector paused, then `gc.freeze`.
    Idempotent: a second call in one process changes nothing."""
    if "study.runner" in sys.modules:
        return
    enabled = gc.isenabled()
    gc.disable()
    try:
        from numba.core.registry import cpu_target

        import study.runner  # noqa: F401

        cpu_target.target_context.refresh()  # what a dispatcher's first compile (or cache load) runs
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


__all__ = ["TRIAL_POOL_PRELOAD", "WORKER_PRELOAD", "import_run_libraries"]
