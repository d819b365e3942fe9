"""Task metrics from a trial's time series, seed 000 Section VII-B and seed 001 Section 5.4.

Everything here reads the documented per-trial columns (tool point and human force in the base
frame, SI units), so a trial logged on a real robot is scored by the same code.

* execution time H: from pen-down to completion (000 Section VII-B);
* length error e = |l_d - l_e|, eq. (21) of 000, with l_e the length of the ink: the sum of the
  pen-down stretches only (a move with the pen lifted draws nothing, so it adds nothing to l_e);
* the undrawn part of the figure: the arc length of the reference that no pen-down stretch
  traced (pen-up gaps and whatever is left at the end), from the pen's progress along the figure;
* area between the reference and the drawn path (integral of the distance to the reference along
  the pen-down stretches) and the offset of the two centroids (the "more accurate measures" of
  000);
* contact-force norm (mean, max) and the work W done by the human (integral of the positive part
  of F . v, 001 Table 7);
* an oscillation indicator: the 95th percentile of the vibration index while the tool is slow
  (vibrations near zero velocity, 001 Fig. 27).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

POS = ["x_m", "y_m", "z_m"]
VEL = ["vx_m_s", "vy_m_s", "vz_m_s"]
FORCE = ["fx_n", "fy_n", "fz_n"]


@dataclass(frozen=True)
class TaskMetrics:
    """Scores of one trial (nan where a metric does not apply, e.g. no pen-down)."""

    time_s: float
    length_error_m: float
    path_length_m: float
    reference_length_m: float
    undrawn_m: float
    area_error_m2: float
    centroid_offset_m: float
    mean_force_n: float
    max_force_n: float
    work_j: float
    oscillation_index: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


PROGRESS_WINDOW = 40
"""How many reference samples ahead of the last progress point the pen's progress may move in
one row (40 samples of 1 mm: far more than the pen moves in a control period, few enough to keep
the figure's self-approaches, e.g. its start and end, apart)."""


def drawn_steps(points: FloatArray, pen_down: NDArray[np.bool_] | None = None) -> FloatArray:
    """Length of each step k -> k + 1 of a polyline (k, d), (k - 1,) [m]; zero for a step that
    does not have the pen down at both ends (it leaves no ink). ``pen_down`` None: every step."""
    if len(points) < 2:
        return np.zeros(0)
    ds = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if pen_down is None:
        return ds
    if len(pen_down) != len(points):
        raise ValueError(f"pen_down has {len(pen_down)} flags for {len(points)} points")
    down = np.asarray(pen_down, dtype=bool)
    return np.where(down[1:] & down[:-1], ds, 0.0)


def polyline_length(points: FloatArray, pen_down: NDArray[np.bool_] | None = None) -> float:
    """Length of a polyline (k, d) [m]: with ``pen_down``, of its pen-down stretches only (l_e of
    eq. (21) of 000: the points on either side of a pen-up gap are not joined)."""
    return float(drawn_steps(points, pen_down).sum())


def curve_centroid(points: FloatArray, pen_down: NDArray[np.bool_] | None = None) -> FloatArray:
    """Length-weighted centroid of a polyline (k, d) (with ``pen_down``: of its pen-down
    stretches); the mean of the pen-down points if they draw no length, nan if there are none."""
    keep = np.ones(len(points), dtype=bool) if pen_down is None else np.asarray(pen_down, dtype=bool)
    w = drawn_steps(points, pen_down)
    if w.sum() == 0:
        return points[keep].mean(axis=0) if keep.any() else np.full(points.shape[1], np.nan)
    mids = 0.5 * (points[1:] + points[:-1])
    return (mids * w[:, None]).sum(axis=0) / w.sum()


def deviation_area(
    drawn: FloatArray, reference: FloatArray, pen_down: NDArray[np.bool_] | None = None
) -> float:
    """Integral over the drawn polyline (with ``pen_down``: its pen-down stretches) of its
    distance to the reference polyline [m^2] (2-D)."""
    ds = drawn_steps(drawn, pen_down)
    if not ds.any():
        return 0.0
    d = distances_to_polyline(drawn, reference)
    return float((0.5 * (d[1:] + d[:-1]) * ds).sum())


def advance_progress(samples_xy: FloatArray, i0: int, p_xy: FloatArray, window: int = PROGRESS_WINDOW) -> int:
    """The pen's progress along a sampled reference (k, 2): the index of the sample closest to
    ``p_xy`` among the ``window`` samples from ``i0`` on (never backwards)."""
    return int(_advance(samples_xy, i0, float(p_xy[0]), float(p_xy[1]), window))


def progress_indices(samples_xy: FloatArray, xy: FloatArray, start: int = 0) -> NDArray[np.int_]:
    """`advance_progress` over a pen track (n, 2) from sample ``start``: one index per row (n,)."""
    return _progress(samples_xy, np.asarray(xy, dtype=float), start, PROGRESS_WINDOW)


@njit(cache=True)
def _advance(samples_xy: FloatArray, i0: int, x: float, y: float, window: int) -> int:
    best, best_d = i0, math.inf
    for i in range(i0, min(i0 + window, samples_xy.shape[0])):
        dx, dy = samples_xy[i, 0] - x, samples_xy[i, 1] - y
        d = dx**2 + dy**2
        if d < best_d:
            best, best_d = i, d
    return best


@njit(cache=True)
def _progress(samples_xy: FloatArray, xy: FloatArray, start: int, window: int) -> NDArray[np.int_]:
    out = np.empty(xy.shape[0], dtype=np.int64)
    i = start
    for k in range(xy.shape[0]):
        i = _advance(samples_xy, i, xy[k, 0], xy[k, 1], window)
        out[k] = i
    return out


def undrawn_length(
    samples_xy: FloatArray, xy: FloatArray, pen_down: NDArray[np.bool_] | None = None
) -> float:
    """Arc length of the reference (k, 2) that the pen track (n, 2) did not trace with the pen
    down [m]: the reference length minus the progress made over pen-down steps (pen-up gaps,
    and the part before the first and after the last pen-down point, count as undrawn)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(samples_xy, axis=0), axis=1))])
    if len(xy) == 0:
        return float(s[-1])
    ds = np.diff(s[progress_indices(samples_xy, xy)])
    if pen_down is not None:
        down = np.asarray(pen_down, dtype=bool)
        ds = ds[down[1:] & down[:-1]]
    return float(s[-1] - ds.sum())


def distances_to_polyline(points: FloatArray, poly: FloatArray) -> FloatArray:
    """Distance (k,) [m] of each point (k, 2) to the polyline (m, 2) (the nearest of its segments;
    a segment of zero length is its point)."""
    return _distances(np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(poly, dtype=float))


BLOCK_SEGMENTS = 16
"""Segments per bounding box of `_distances` (a box farther than the nearest segment found so
far is skipped whole)."""


@njit(cache=True)
def _segment_d2(px: float, py: float, poly: FloatArray, j: int) -> float:
    """Squared distance of (px, py) to segment j of ``poly`` (a segment of zero length is its point)."""
    ax, ay = poly[j, 0], poly[j, 1]
    abx, aby = poly[j + 1, 0] - ax, poly[j + 1, 1] - ay
    denom = abx * abx + aby * aby
    t = ((px - ax) * abx + (py - ay) * aby) / (denom if denom > 0 else 1.0)
    t = min(max(t, 0.0), 1.0)
    dx, dy = ax + t * abx - px, ay + t * aby - py
    return dx * dx + dy * dy


@njit(cache=True)
def _block_boxes(poly: FloatArray) -> FloatArray:
    """(x_min, x_max, y_min, y_max) of the points of each block of `BLOCK_SEGMENTS` segments."""
    m = poly.shape[0] - 1
    nb = (m + BLOCK_SEGMENTS - 1) // BLOCK_SEGMENTS
    box = np.empty((nb, 4))
    for b in range(nb):
        lo, hi = b * BLOCK_SEGMENTS, min((b + 1) * BLOCK_SEGMENTS, m)
        box[b, 0] = box[b, 1] = poly[lo, 0]
        box[b, 2] = box[b, 3] = poly[lo, 1]
        for j in range(lo + 1, hi + 1):
            box[b, 0] = min(box[b, 0], poly[j, 0])
            box[b, 1] = max(box[b, 1], poly[j, 0])
            box[b, 2] = min(box[b, 2], poly[j, 1])
            box[b, 3] = max(box[b, 3], poly[j, 1])
    return box


BOX_MARGIN_M = 1e-9
"""A box is skipped only when it is this much farther than the nearest segment found: the
rounding of a segment's computed point (~1e-16 m) cannot bring a skipped segment nearer."""


@njit(cache=True)
def _distances(points: FloatArray, poly: FloatArray) -> FloatArray:
    """The nearest segment's distance for each point: the minimum of `_segment_d2` over every
    segment (the same numbers as the plain double loop), with the blocks whose bounding box is
    farther than the best so far (plus `BOX_MARGIN_M`) skipped, starting from the previous
    point's nearest block."""
    out = np.empty(points.shape[0])
    m = poly.shape[0] - 1
    if m < 1:
        out[:] = math.inf
        return out
    box = _block_boxes(poly)
    nb = box.shape[0]
    start = 0
    for k in range(points.shape[0]):
        px, py = points[k, 0], points[k, 1]
        best = math.inf
        best_block = start
        for i in range(nb):
            b = (start + i) % nb
            gx = max(box[b, 0] - px, 0.0, px - box[b, 1])
            gy = max(box[b, 2] - py, 0.0, py - box[b, 3])
            gap = math.sqrt(gx * gx + gy * gy) - BOX_MARGIN_M
            if gap > 0.0 and gap * gap > best:
                continue
            for j in range(b * BLOCK_SEGMENTS, min((b + 1) * BLOCK_SEGMENTS, m)):
                d = _segment_d2(px, py, poly, j)
                if d < best:
                    best = d
                    best_block = b
        start = best_block
        out[k] = math.sqrt(best)
    return out


def work_done(force: FloatArray, velocity: FloatArray, dt_s: float) -> float:
    """W = integral of max(F . v, 0) dt [J], the positive work of the human on the tool."""
    power = np.einsum("ij,ij->i", force, velocity)
    return float(np.clip(power, 0.0, None).sum() * dt_s)


def _segment(frame: pd.DataFrame, t_start: float, t_end: float) -> pd.DataFrame:
    t = frame["t_s"].to_numpy()
    return frame[(t >= t_start) & (t <= t_end)]


def columns(frame: pd.DataFrame, names: list[str], rows: NDArray[np.bool_] | None = None) -> FloatArray:
    """The float columns ``names`` of ``frame`` (their rows ``rows``), (k, len(names)), read column
    by column: pandas 3 builds an index of the names for a list selection (~0.4 ms for three
    columns, against ~0.05 ms), and a row mask copies every column of the frame."""
    picked = [frame[c].to_numpy(dtype=float) for c in names]
    return np.column_stack(picked if rows is None else [c[rows] for c in picked])


def path_metrics(
    frame: pd.DataFrame,
    reference_xy: FloatArray,
    t_pen_down_s: float,
    t_complete_s: float,
    pen_down: NDArray[np.bool_] | None = None,
    slow_speed_m_s: float = 0.02,
) -> TaskMetrics:
    """Metrics of a drawing trial between pen-down and completion.

    Args:
        frame: Trial time series (columns of `study.sim.recorder.COLUMNS`).
        reference_xy: The reference path sampled densely on its plane, in the order it is
            traced, (k, 2) [m].
        t_pen_down_s: Time the pen touched the paper (nan: never).
        t_complete_s: Time the path was completed (nan: never; the trial end is used).
        pen_down: Per-row pen contact flags (None: every row of the segment counts).
        slow_speed_m_s: Speed under which the oscillation indicator looks for vibrations.
    """
    l_d = polyline_length(reference_xy)
    if not math.isfinite(t_pen_down_s) or frame.empty:
        nan = float("nan")
        return TaskMetrics(nan, nan, nan, l_d, l_d, nan, nan, nan, nan, nan, nan)
    t = frame["t_s"].to_numpy()
    end = t_complete_s if math.isfinite(t_complete_s) else float(t[-1])
    rows = (t >= t_pen_down_s) & (t <= end)
    xy = columns(frame, ["x_m", "y_m"], rows)
    down = None if pen_down is None else np.asarray(pen_down, dtype=bool)[rows]
    l_e = polyline_length(xy, down)
    inked = np.ones(len(xy), dtype=bool) if down is None else down
    f = columns(frame, FORCE, rows)
    v = columns(frame, VEL, rows)
    fn = np.linalg.norm(f, axis=1) if len(f) else np.zeros(1)
    dt = float(np.median(np.diff(t))) if len(frame) > 1 else 0.0
    speed = np.linalg.norm(v, axis=1) if len(v) else np.zeros(1)
    vib = frame["vibration_index"].to_numpy()[rows] if "vibration_index" in frame else np.zeros(len(xy))
    slow = vib[speed < slow_speed_m_s] if len(vib) else vib
    return TaskMetrics(
        time_s=(end - t_pen_down_s) if math.isfinite(t_complete_s) else float("nan"),
        length_error_m=abs(l_d - l_e),
        path_length_m=l_e,
        reference_length_m=l_d,
        undrawn_m=undrawn_length(reference_xy, xy, down),
        area_error_m2=deviation_area(xy, reference_xy, down),
        centroid_offset_m=float(np.linalg.norm(curve_centroid(xy, down) - curve_centroid(reference_xy)))
        if inked.any()
        else float("nan"),
        mean_force_n=float(fn.mean()),
        max_force_n=float(fn.max()),
        work_j=work_done(f, v, dt),
        oscillation_index=float(np.percentile(slow, 95)) if len(slow) else 0.0,
    )
