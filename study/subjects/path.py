"""The task-path protocol the subjects follow, and a polyline path.

A path is parametrised by its arc length ``s`` in [0, length] [m]. The task layer builds lines,
arcs and letters; the subjects only need the four members of `Path`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from study.subjects import path_table
from study.subjects.path_table import PathTable, line_row

FloatArray = NDArray[np.float64]


@runtime_checkable
class Path(Protocol):
    """A 3-D path in the base frame, parametrised by arc length ``s`` [m]."""

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        ...

    def point(self, s: float) -> FloatArray:
        """Position (3,) [m] at arc length ``s``."""
        ...

    def tangent(self, s: float) -> FloatArray:
        """Unit tangent (3,) at ``s``."""
        ...

    def curvature(self, s: float) -> float:
        """Curvature [1/m] at ``s`` (0 on straight parts)."""
        ...


class PolylinePath:
    """Straight segments through via points; the corners are where a subject stops.

    Args:
        points: Via points (n, 3) [m], base frame, n >= 2, consecutive points distinct.
    """

    def __init__(self, points: ArrayLike) -> None:
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
            raise ValueError(f"a polyline needs an (n>=2, 3) array of points, got shape {p.shape}")
        seg = np.diff(p, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        if (lengths <= 0).any():
            raise ValueError("consecutive polyline points must be distinct")
        self.points = p
        dirs = seg / lengths[:, None]  # (n-1, 3)
        self.corner_s = np.concatenate([[0.0], np.cumsum(lengths)])  # (n,)
        rows = [line_row(self.corner_s[i], lengths[i], p[i], dirs[i]) for i in range(len(dirs))]
        self.table = PathTable(np.array(rows), float(self.corner_s[-1]))

    @property
    def length(self) -> float:
        return self.table.length_m

    def point(self, s: float) -> FloatArray:
        return self.table.point(s)

    def tangent(self, s: float) -> FloatArray:
        return self.table.tangent(s)

    def curvature(self, s: float) -> float:
        return 0.0

    def via_s(self) -> Sequence[float]:
        """Arc lengths of the via points (the corners, where the subject comes to rest)."""
        return [float(v) for v in self.corner_s]


def off_path(
    path: Path,
    x: FloatArray,
    s_foot_m: float,
    s_max_m: float,
    look_ahead_m: float,
    view_normal: FloatArray | None,
) -> tuple[float, FloatArray]:
    """The foot of the perpendicular from ``x`` (3,) on ``path`` tracked from the last foot
    ``s_foot_m`` (`study.subjects.path_table.off_path`), never beyond ``s_max_m``, and the offset
    (3,) of ``x`` from it across the path, without its component along the unit ``view_normal``
    (None: in 3-D). A path with a segment table (``path.table``, every path of `study.tasks.path`
    and `PolylinePath`) runs the compiled kernel; a path given only by the `Path` protocol (e.g.
    a still point) takes the same steps through its methods."""
    n = _NO_VIEW if view_normal is None else np.ascontiguousarray(view_normal, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    t = getattr(path, "table", None)
    if isinstance(t, PathTable):
        s, off = path_table.off_path(
            t.segments, t.length_m, t.loop_start_m, x, s_foot_m, s_max_m, look_ahead_m, n
        )
        return float(s), off
    best, best_d, best_n = s_foot_m, np.zeros(3), math.inf
    for s0 in (s_foot_m, min(s_foot_m + look_ahead_m, s_max_m), s_max_m):
        d = x - path.point(s0)
        s = min(max(s0 + float(d @ path.tangent(s0)), 0.0), s_max_m)
        d = x - path.point(s)
        dd = float(d @ d)
        if dd < best_n:
            best, best_d, best_n = s, d, dd
    tb = path.tangent(best)
    off = best_d - float(best_d @ tb) * tb
    return best, off - float(off @ n) * n


_NO_VIEW = np.zeros(3)


def as_path(path: Path | ArrayLike) -> Path:
    """A `Path` from a path object or a sequence of 3-D via points."""
    if isinstance(path, Path):
        return path
    return PolylinePath(path)
