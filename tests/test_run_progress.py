"""The progress of `study run`: the time left from the plain rate, lines every 10 % or 30 s."""

from __future__ import annotations

import io
import math

import pytest

from study.run_progress import RunProgress, duration_text, remaining_s


def test_time_left_is_the_plain_rate_times_the_trials_left() -> None:
    assert remaining_s(3, 12, 90.0) == pytest.approx(90.0 / 3 * 9)  # 30 s a trial, 9 left
    assert remaining_s(12, 12, 90.0) == 0.0
    assert math.isnan(remaining_s(0, 12, 5.0))  # nothing finished: unknown, not 0 or inf
    assert duration_text(42.4) == "42 s" and duration_text(185) == "3 min 05 s"
    assert duration_text(7800) == "2 h 10 min" and duration_text(math.nan) == "?"


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_off_a_terminal_a_line_every_tenth_or_thirty_seconds_and_at_the_end() -> None:
    clock, out = Clock(), io.StringIO()
    shown = RunProgress("writing-task", out, tty=False, clock=clock)
    shown.start(20, total=25)
    assert out.getvalue().splitlines() == ["writing-task: 20 trials to run (5 done before)"]
    lines = []
    for k in range(1, 21):
        clock.t += 5.0 if k != 7 else 40.0  # trial 7 takes 40 s: a line although 35 % is no step
        shown.advance({"trial_id": f"t{k}", "status": "limit" if k == 4 else "completed", "reason": ""})
        lines.append(len(out.getvalue().splitlines()) - 1)
    # Steps of 10 % = 2 trials: lines after trials 2, 4, 6, ..., 20, plus trial 7's 30 s.
    new_line_after = [k for k, (a, b) in enumerate(zip([0, *lines], lines, strict=False), start=1) if b > a]
    assert new_line_after == [2, 4, 6, 7, 8, 10, 12, 14, 16, 18, 20]
    text = out.getvalue().splitlines()
    # After trial 10: 10 of 20, 5 x 9 + 40 = 85 s elapsed, 8.5 s a trial, 10 left -> 85 s.
    assert "writing-task: 10 of 20 trials (50 %), 1 min 25 s elapsed, about 1 min 25 s left" in text[6]
    assert text[6].endswith("9 completed, 1 limit")
    assert text[-1].startswith("writing-task: 20 of 20 trials (100 %)") and "done" in text[-1]


def test_the_thirty_seconds_just_inside_and_just_outside() -> None:
    clock, out = Clock(), io.StringIO()
    shown = RunProgress("p", out, tty=False, clock=clock, every_fraction=0.5, every_s=30.0)
    shown.start(8)  # the first line, at t0
    clock.t += 29.9
    shown.advance({"status": "completed"})  # 12.5 %, 29.9 s after the last line: none
    assert len(out.getvalue().splitlines()) == 1
    clock.t += 0.1
    shown.advance({"status": "completed"})  # 25 %, 30.0 s after it: a line for the time
    assert len(out.getvalue().splitlines()) == 2
    shown.advance({"status": "completed"})  # 37.5 %, 0 s: none
    assert len(out.getvalue().splitlines()) == 2
    shown.advance({"status": "completed"})  # 50 %: a line for the step
    assert len(out.getvalue().splitlines()) == 3
