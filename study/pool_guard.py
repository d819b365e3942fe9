"""Imported first by the fork server of `study.pool`: the fork server dies with its runner.

The fork server is a fresh interpreter that imports the task's module before it serves; it
notices the death of its runner only once it serves. Importing this module first asks the
kernel for SIGKILL when the runner dies, so not even a fork server busy importing outlives a
``kill -9`` of the runner. Only a process whose parent is the runner named by
``PHRI_STUDY_RUNNER_PID`` is affected.
"""

from __future__ import annotations

import os
import signal

from study.pool import RUNNER_ENV, set_parent_death_signal


def guard() -> None:
    runner = int(os.environ.get(RUNNER_ENV, "0") or 0)
    if runner and os.getppid() == runner:
        set_parent_death_signal(signal.SIGKILL)
        if os.getppid() != runner:  # the runner died before the signal was armed
            os._exit(70)


guard()
