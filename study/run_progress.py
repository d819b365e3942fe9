"""What `study run` shows while it runs: trials done, the time left, and the statuses so far.

On a terminal, a progress bar that carries the estimate of the time left. When the output is
not a terminal (a job scheduler's log, ``nohup``, a pipe) a plain line now and then instead of
silence: each time another ``every_fraction`` of the trials is done, or ``every_s`` after the
last line, whichever comes first, and at the end.

The estimate is the plain rate of this run: the wall time elapsed divided by the trials it has
finished, times the trials left (with parallel workers the elapsed wall time already counts
them). Trials finished by an earlier run of a study are not in the rate.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from typing import Any, TextIO


def remaining_s(finished: int, to_run: int, elapsed_s: float) -> float:
    """Estimated time left [s] after ``finished`` of ``to_run`` trials in ``elapsed_s``; NaN if none
    has finished yet."""
    if finished <= 0:
        return math.nan
    return elapsed_s / finished * max(to_run - finished, 0)


def duration_text(seconds: float) -> str:
    """``42 s``, ``3 min 05 s``, ``2 h 10 min``; ``?`` when unknown."""
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


class RunProgress:
    """Progress of one run: call `start`, then `advance` per finished trial, then `close`.

    Args:
        name: What runs (the protocol's name or the study folder).
        stream: Where to write (the console's stderr).
        tty: Draw a bar (True) or print lines now and then (False); default: ``stream.isatty()``.
        every_fraction: Print a line each time this share of the trials is done (no terminal).
        every_s: ... or when this long passed since the last line [s].
        clock: Monotonic time source [s] (tests pass a fake one).
    """

    def __init__(
        self,
        name: str,
        stream: TextIO,
        tty: bool | None = None,
        every_fraction: float = 0.1,
        every_s: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.name = name
        self.stream = stream
        self.tty = stream.isatty() if tty is None else tty
        self.every_fraction = every_fraction
        self.every_s = every_s
        self.clock = clock
        self.to_run = 0
        self.before = 0
        self.finished = 0
        self.statuses: Counter[str] = Counter()
        self._t0 = clock()
        self._last_line_t = self._t0
        self._last_step = 0
        self._bar: Any = None
        self._job: Any = None

    # ---------------------------------------------------------------------------- life cycle
    def start(self, to_run: int, total: int | None = None) -> None:
        """``to_run`` trials will run now (of ``total`` in the study; the rest were done before)."""
        self.to_run = int(to_run)
        self.before = (int(total) - self.to_run) if total is not None else 0
        self._t0 = self._last_line_t = self.clock()
        if self.tty:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

            columns = (
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[left]}"),
            )
            self._bar = Progress(*columns, console=Console(file=self.stream), transient=False)
            self._bar.start()
            self._job = self._bar.add_task(self.name, total=self.to_run, left="")
        else:
            done = f" ({self.before} done before)" if self.before else ""
            self._say(f"{self.name}: {self.to_run} trials to run{done}")

    def advance(self, row: dict[str, object]) -> None:
        """One more trial finished, with its results row."""
        self.finished += 1
        status = str(row.get("status", ""))
        self.statuses[status] += 1
        if self._bar is not None:
            note = "" if status == "completed" else f" [{status}: {row.get('reason', '')}]"
            self._bar.update(
                self._job, advance=1, description=f"{self.name}: {row.get('trial_id', '')}{note}",
                left=self._left_text(),
            )  # fmt: skip
            return
        step = self._step()
        now = self.clock()
        if step > self._last_step or now - self._last_line_t >= self.every_s or self.finished == self.to_run:
            self._last_step = step
            self._say(self.line())

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    # --------------------------------------------------------------------------- the lines
    def elapsed_s(self) -> float:
        return self.clock() - self._t0

    def remaining_s(self) -> float:
        return remaining_s(self.finished, self.to_run, self.elapsed_s())

    def line(self) -> str:
        """E.g. ``writing-task: 12 of 45 trials (27 %), 2 min 10 s elapsed, about 5 min 57 s left;
        11 completed, 1 limit``."""
        pct = 100.0 * self.finished / self.to_run if self.to_run else 100.0
        statuses = ", ".join(f"{n} {s}" for s, n in self.statuses.most_common())
        return (
            f"{self.name}: {self.finished} of {self.to_run} trials ({pct:.0f} %), "
            f"{duration_text(self.elapsed_s())} elapsed, {self._left_text()}"
            + (f"; {statuses}" if statuses else "")
        )

    def _left_text(self) -> str:
        if self.finished >= self.to_run:
            return "done"
        return f"about {duration_text(self.remaining_s())} left"

    def _step(self) -> int:
        if self.to_run <= 0 or self.every_fraction <= 0:
            return 0
        return int(math.floor(self.finished / self.to_run / self.every_fraction + 1e-9))

    def _say(self, text: str) -> None:
        self._last_line_t = self.clock()
        self.stream.write(text + "\n")
        self.stream.flush()
