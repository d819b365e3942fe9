"""Task metrics against hand-computed values on synthetic drawings (issue 9 item 4: pen-up gaps
leave no ink, the undrawn part of the figure)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from study.sim.recorder import COLUMNS
from study.tasks.metrics import (
    curve_centroid,
    deviation_area,
    path_metrics,
    polyline_length,
    progress_indices,
    undrawn_length,
    work_done,
)


def _square(side: float, n: int = 400, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    t = np.linspace(0, 4, n + 1)
    pts = []
    for u in t:
        k, f = int(min(u, 3.999999)), u - int(min(u, 3.999999))
        corners = [(0, 0), (side, 0), (side, side), (0, side), (0, 0)]
        a, b = np.array(corners[k]), np.array(corners[k + 1])
        pts.append(a + f * (b - a))
    return np.array(pts) + np.array(offset)


def _frame(xy: np.ndarray, dt: float = 0.01, force: float = 2.0) -> pd.DataFrame:
    n = len(xy)
    data = np.zeros((n, len(COLUMNS)))
    df = pd.DataFrame(data, columns=list(COLUMNS))
    df["t_s"] = np.arange(n) * dt
    df["x_m"], df["y_m"] = xy[:, 0], xy[:, 1]
    v = np.gradient(xy, dt, axis=0)
    df["vx_m_s"], df["vy_m_s"] = v[:, 0], v[:, 1]
    df["fx_n"] = force
    return df


def test_length_and_centroid_of_a_square() -> None:
    sq = _square(0.1)
    assert polyline_length(sq) == pytest.approx(0.4)
    np.testing.assert_allclose(curve_centroid(sq), [0.05, 0.05], atol=1e-12)


def test_area_between_a_path_and_a_shifted_copy() -> None:
    ref = _square(0.1)
    shifted = _square(0.1, offset=(0.0, 0.002))
    # every point of the shifted square is 2 mm from the reference on the horizontal sides and
    # at most 2 mm (0 on the vertical ones, which overlap the reference): area = 2 * 0.1 * 0.002
    assert deviation_area(shifted, ref) == pytest.approx(2 * 0.1 * 0.002, rel=0.02)
    assert deviation_area(ref, ref) == pytest.approx(0.0, abs=1e-12)


def test_work_is_the_positive_power_integral() -> None:
    f = np.array([[1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]])
    v = np.array([[0.5, 0, 0], [-0.5, 0, 0], [0.5, 0, 0]])
    assert work_done(f, v, 0.1) == pytest.approx(0.05)


def test_path_metrics_of_a_drawing() -> None:
    ref = _square(0.1)
    drawn = _square(0.1, offset=(0.0, 0.002))
    drawn = np.vstack([drawn, drawn[-1] + [[0.0, 0.01]]])  # a 1 cm overshoot at the end
    frame = _frame(drawn)
    m = path_metrics(frame, ref, t_pen_down_s=0.0, t_complete_s=float(frame["t_s"].iloc[-1]))
    assert m.reference_length_m == pytest.approx(0.4)
    assert m.path_length_m == pytest.approx(0.41)
    assert m.length_error_m == pytest.approx(0.01)
    assert m.time_s == pytest.approx(frame["t_s"].iloc[-1])
    assert m.mean_force_n == pytest.approx(2.0) and m.max_force_n == pytest.approx(2.0)
    assert m.centroid_offset_m == pytest.approx(0.002, abs=5e-4)


def test_no_pen_down_gives_nan_scores() -> None:
    m = path_metrics(_frame(_square(0.1)), _square(0.1), float("nan"), float("nan"))
    assert np.isnan(m.time_s) and np.isnan(m.length_error_m) and m.reference_length_m == pytest.approx(0.4)


def _line(a: tuple[float, float], b: tuple[float, float], n: int) -> np.ndarray:
    """n + 1 points from a to b."""
    return np.linspace(a, b, n + 1)


def test_a_pen_up_gap_adds_nothing_to_the_drawn_length() -> None:
    # 0.1 m drawn along x, the pen lifted and carried 0.2 m further, 0.05 m drawn: l_e = 0.15 m
    # (joined across the gap it would be 0.35 m)
    pts = np.vstack([_line((0, 0), (0.1, 0), 10), _line((0.3, 0), (0.35, 0), 5)])
    down = np.ones(len(pts), dtype=bool)
    assert polyline_length(pts, down) == pytest.approx(0.35)  # no gap in the mask: one stroke
    down[10] = False  # pen up at the last point of the first stroke: its last 1 cm step is lost too
    assert polyline_length(pts, down) == pytest.approx(0.09 + 0.05)
    down[10] = True
    down[11] = False  # pen up at the first point of the second stroke: the 0.2 m jump and 1 cm lost
    assert polyline_length(pts, down) == pytest.approx(0.1 + 0.04)
    assert polyline_length(pts, np.zeros(len(pts), dtype=bool)) == 0.0
    with pytest.raises(ValueError, match="pen_down has 3 flags for 17 points"):
        polyline_length(pts, down[:3])


def test_a_single_pen_up_row_breaks_the_stroke_on_both_sides() -> None:
    pts = _line((0, 0), (0.1, 0), 100)  # 1 mm steps
    down = np.ones(101, dtype=bool)
    down[50] = False
    assert polyline_length(pts, down) == pytest.approx(0.098)  # steps 49-50 and 50-51 lost


def test_centroid_and_area_of_the_pen_down_stretches_only() -> None:
    # two strokes on y = 0 ([0, 0.1] and [0.3, 0.4]) and a pen-up excursion to y = 0.05 between
    strokes = [_line((0, 0), (0.1, 0), 10), _line((0.2, 0.05), (0.2, 0.05), 0), _line((0.3, 0), (0.4, 0), 10)]
    pts = np.vstack(strokes)
    down = np.ones(len(pts), dtype=bool)
    down[11] = False
    np.testing.assert_allclose(curve_centroid(pts, down), [0.2, 0.0], atol=1e-12)  # (0.05 + 0.35) / 2
    reference = np.array([[0.0, 0.0], [0.4, 0.0]])
    assert deviation_area(pts, reference, down) == pytest.approx(0.0, abs=1e-15)
    assert deviation_area(pts, reference) > 1e-3  # joined, the excursion is 0.05 m off the line
    assert np.isnan(curve_centroid(pts, np.zeros(len(pts), dtype=bool))).all()


def test_progress_along_a_figure_never_goes_back_and_keeps_start_and_end_apart() -> None:
    ref = _square(0.1, n=400)  # 1 mm samples, closed: the start and end samples coincide
    track = ref[::3] + [0.0, 0.0005]
    idx = progress_indices(ref, track)
    assert (np.diff(idx) >= 0).all()
    assert idx[0] == 0 and idx[-1] == 399  # track's last point is sample 399 (3 * 133), 1 mm short
    wobble = np.array([[0.0, 0.0], [0.002, 0.0], [0.0, 0.001], [0.001, 0.0]])  # near start and end
    assert progress_indices(ref, wobble).max() <= 2


@pytest.mark.parametrize(("short_mm", "inside"), [(1.0, True), (3.0, False)])
def test_undrawn_part_is_the_gap_at_the_end_and_the_pen_up_stretches(short_mm: float, inside: bool) -> None:
    ref = _square(0.1, n=400)
    stop = 400 - int(short_mm)  # samples are 1 mm apart
    track = ref[: stop + 1]
    assert undrawn_length(ref, track) == pytest.approx(short_mm * 1e-3, abs=1e-12)
    assert (undrawn_length(ref, track) <= 0.002) == inside  # the writing task's completion tolerance
    down = np.ones(len(track), dtype=bool)
    down[100:151] = False  # the pen lifted over samples 100-150: steps 99-151 leave no ink (52 mm)
    assert undrawn_length(ref, track, down) == pytest.approx((short_mm + 52.0) * 1e-3, abs=1e-12)
    assert undrawn_length(ref, track[:0]) == pytest.approx(0.4)


def test_path_metrics_with_a_pen_up_gap() -> None:
    ref = _square(0.1, n=400)  # 1 mm samples
    end = 4.0  # 401 rows, 0.01 s apart
    down = np.ones(len(ref), dtype=bool)
    down[200:251] = False  # lifted for 5 cm on the top side: 52 steps of 1 mm leave no ink
    m = path_metrics(_frame(ref), ref, 0.0, end, down)
    assert m.path_length_m == pytest.approx(0.4 - 0.052)
    assert m.length_error_m == pytest.approx(0.052)
    assert m.undrawn_m == pytest.approx(0.052, abs=1e-12)
    assert m.area_error_m2 == pytest.approx(0.0, abs=1e-15)
    full = path_metrics(_frame(ref), ref, 0.0, end, np.ones(len(ref), dtype=bool))
    assert full.undrawn_m == pytest.approx(0.0, abs=1e-12)
    assert full.length_error_m == pytest.approx(0.0, abs=1e-12)
    # 2 mm above the reference, the area counts only the inked part of the two sides along x
    # (the vertical sides run on the reference): 2 mm times (0.2 m - 5.2 cm)
    shifted = path_metrics(_frame(ref + [0.0, 0.002]), ref, 0.0, end, down)
    assert shifted.area_error_m2 == pytest.approx(0.002 * (0.2 - 0.052), rel=0.03)


def test_no_pen_down_leaves_the_whole_figure_undrawn() -> None:
    m = path_metrics(_frame(_square(0.1)), _square(0.1), float("nan"), float("nan"))
    assert m.undrawn_m == pytest.approx(0.4)
