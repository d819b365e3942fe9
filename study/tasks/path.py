"""Task paths as data: straight lines, circular arcs and sharp corners on a plane.

A path is written like a pen plotter's program: a start point and heading on the plane
z = ``plane_z_m``, then a sequence of pieces, each a straight ``line`` of a length, an ``arc`` of a
radius and signed sweep (tangent-continuous, positive = counter-clockwise), or a ``corner`` that
turns the heading in place by a signed angle (a sharp corner, seed 000 Section VII: "long
straight-line segments, sharp corners, and smooth circular arcs"). The result implements the
`study.subjects.path.Path` protocol (arc-length parametrisation) and adds what the task layer
needs: corner locations, dense sampling and projection of a point onto the path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Piece:
    """One piece of a path: ``line`` (length_m), ``arc`` (radius_m, sweep_deg) or ``corner`` (turn_deg)."""

    kind: str
    length_m: float = 0.0
    radius_m: float = 0.0
    sweep_deg: float = 0.0
    turn_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("line", "arc", "corner"):
            raise ValueError(f"path piece {self.kind!r} is not one of: line, arc, corner")
        if self.kind == "line" and self.length_m <= 0:
            raise ValueError(f"a line needs length_m > 0, got {self.length_m}")
        if self.kind == "arc" and (self.radius_m <= 0 or self.sweep_deg == 0):
            raise ValueError("an arc needs radius_m > 0 and a non-zero sweep_deg")


@dataclass(frozen=True)
class _Segment:
    s0: float
    length: float
    start: FloatArray  # (2,)
    heading: float  # rad, at the segment start
    radius: float  # 0 for lines
    sign: float  # +1 counter-clockwise, -1 clockwise (arcs)


class PlanarPath:
    """A path of lines and arcs on the horizontal plane z = plane_z_m (base frame).

    Args:
        start_m: Start point on the plane, (x, y) [m].
        heading_deg: Initial direction of travel, from the x axis [deg].
        pieces: Lines, arcs and corners, in order.
        plane_z_m: Height of the plane [m].
    """

    def __init__(
        self, start_m: Sequence[float], heading_deg: float, pieces: Sequence[Piece], plane_z_m: float
    ) -> None:
        if not any(p.kind != "corner" for p in pieces):
            raise ValueError("a path needs at least one line or arc")
        self.plane_z_m = float(plane_z_m)
        self.pieces = tuple(pieces)
        segments: list[_Segment] = []
        corners: list[float] = []
        pos = np.asarray(start_m, dtype=float)[:2].copy()
        heading = math.radians(heading_deg)
        s = 0.0
        for piece in pieces:
            if piece.kind == "corner":
                heading += math.radians(piece.turn_deg)
                corners.append(s)
                continue
            if piece.kind == "line":
                seg = _Segment(s, piece.length_m, pos.copy(), heading, 0.0, 1.0)
                pos = pos + piece.length_m * np.array([math.cos(heading), math.sin(heading)])
            else:
                sweep = math.radians(piece.sweep_deg)
                length = piece.radius_m * abs(sweep)
                seg = _Segment(s, length, pos.copy(), heading, piece.radius_m, math.copysign(1.0, sweep))
                pos = self._arc_point(seg, length)
                heading += sweep
            segments.append(seg)
            s += seg.length
        self._segments = tuple(segments)
        self._s0 = np.array([g.s0 for g in segments])
        self.corner_s = tuple(c for c in corners if 0.0 < c < s)
        self._length = s

    @staticmethod
    def _arc_point(seg: _Segment, u: float) -> FloatArray:
        """Point at distance u along an arc segment (2,)."""
        c = seg.start + seg.sign * seg.radius * np.array([-math.sin(seg.heading), math.cos(seg.heading)])
        phi = seg.heading - seg.sign * math.pi / 2 + seg.sign * u / seg.radius
        return c + seg.radius * np.array([math.cos(phi), math.sin(phi)])

    # -------------------------------------------------------------- Path protocol
    @property
    def length(self) -> float:
        return self._length

    def _locate(self, s: float) -> tuple[_Segment, float]:
        s = min(max(s, 0.0), self._length)
        i = int(np.searchsorted(self._s0, s, side="right")) - 1
        seg = self._segments[max(i, 0)]
        return seg, s - seg.s0

    def point(self, s: float) -> FloatArray:
        seg, u = self._locate(s)
        if seg.radius == 0.0:
            xy = seg.start + u * np.array([math.cos(seg.heading), math.sin(seg.heading)])
        else:
            xy = self._arc_point(seg, u)
        return np.array([xy[0], xy[1], self.plane_z_m])

    def tangent(self, s: float) -> FloatArray:
        seg, u = self._locate(s)
        h = seg.heading + (seg.sign * u / seg.radius if seg.radius else 0.0)
        return np.array([math.cos(h), math.sin(h), 0.0])

    def curvature(self, s: float) -> float:
        seg, _ = self._locate(s)
        return 1.0 / seg.radius if seg.radius else 0.0

    # ---------------------------------------------------------------- task helpers
    @property
    def end(self) -> FloatArray:
        return self.point(self._length)

    def is_closed(self, tol_m: float = 1e-6) -> bool:
        return float(np.linalg.norm(self.point(0.0) - self.end)) < tol_m

    def sample(self, ds_m: float = 0.001) -> FloatArray:
        """Points at most ``ds_m`` apart along the path, on every sharp corner and both ends,
        (k, 3) (at the arc lengths `arc_grid` gives)."""
        return np.array([self.point(s) for s in arc_grid(self._length, self.corner_s, ds_m)])

    def project(self, x: FloatArray, ds_m: float = 0.001) -> tuple[float, float]:
        """Arc length of the closest sample (``ds_m`` apart) to x (in the plane) and the distance
        to it [m]."""
        s = arc_grid(self._length, self.corner_s, ds_m)
        pts = np.array([self.point(u) for u in s])
        d = np.linalg.norm(pts[:, :2] - np.asarray(x, dtype=float)[:2], axis=1)
        i = int(np.argmin(d))
        return float(s[i]), float(d[i])


#: The default closed writing figure, in a 0.20 m x 0.15 m box (lengths at scale 1).
WRITING_PIECES = (
    Piece("line", length_m=0.20),
    Piece("corner", turn_deg=90.0),
    Piece("line", length_m=0.05),
    Piece("arc", radius_m=0.05, sweep_deg=90.0),
    Piece("line", length_m=0.05),
    Piece("corner", turn_deg=-90.0),
    Piece("line", length_m=0.05),
    Piece("corner", turn_deg=90.0),
    Piece("line", length_m=0.05),
    Piece("arc", radius_m=0.05, sweep_deg=90.0),
    Piece("line", length_m=0.10),
)


def arc_grid(length_m: float, breaks_s: Sequence[float], ds_m: float = 0.001) -> FloatArray:
    """Arc lengths from 0 to ``length_m`` at most ``ds_m`` apart, evenly spaced between
    consecutive ``breaks_s`` (sharp corners), which are all on the grid: a polyline through these
    points is exactly as long as the path's lines (and within (ds/R)^2 / 24 of its arcs of radius
    R), whereas one through uniform samples cuts every corner."""
    if ds_m <= 0:
        raise ValueError(f"sample spacing must be > 0, got {ds_m}")
    edges = sorted({0.0, float(length_m), *(float(b) for b in breaks_s if 0.0 < b < length_m)})
    parts = [
        np.linspace(a, b, max(int(math.ceil((b - a) / ds_m - 1e-9)), 1) + 1)[:-1]
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
    return np.r_[np.concatenate(parts), float(length_m)]


def scaled(pieces: Sequence[Piece], scale: float) -> tuple[Piece, ...]:
    """Pieces with every length and radius multiplied by ``scale`` (angles kept)."""
    if scale <= 0:
        raise ValueError(f"path scale must be > 0, got {scale}")
    return tuple(
        Piece(p.kind, p.length_m * scale, p.radius_m * scale, p.sweep_deg, p.turn_deg) for p in pieces
    )


def writing_path(start_m: Sequence[float], plane_z_m: float, scale: float = 1.0) -> PlanarPath:
    """The default writing figure of seed 000 Section VII: long straight strokes, four sharp
    corners (three inside, one where the loop closes) and two smooth quarter circles; closed,
    0.657 m long at scale 1, so a subject may start anywhere on it (Section VII-B)."""
    return PlanarPath(start_m, 0.0, scaled(WRITING_PIECES, scale), plane_z_m)
