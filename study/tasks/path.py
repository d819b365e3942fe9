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

from study.subjects import path_table
from study.subjects.path_table import LENGTH, S0, PathTable, arc_row, line_row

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


class PlanarPath:
    """A path of lines and arcs on the horizontal plane z = plane_z_m (base frame).

    The pieces become a segment table (`study.subjects.path_table.PathTable`, ``table``): the
    arc-length breakpoints and each segment's start, heading, radius and centre, evaluated by
    compiled kernels.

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
        rows: list[FloatArray] = []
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
                direction = np.array([math.cos(heading), math.sin(heading)])
                row = line_row(s, piece.length_m, np.r_[pos, self.plane_z_m], np.r_[direction, 0.0])
                pos = pos + piece.length_m * direction
            else:
                sweep = math.radians(piece.sweep_deg)
                length = piece.radius_m * abs(sweep)
                row = arc_row(
                    s, length, pos.copy(), self.plane_z_m, heading, piece.radius_m, math.copysign(1.0, sweep)
                )
                pos = _arc_end(row)
                heading += sweep
            rows.append(row)
            s += float(row[LENGTH])
        self.table = PathTable(np.array(rows), s)
        self.corner_s = tuple(c for c in corners if 0.0 < c < s)
        self._length = s

    # -------------------------------------------------------------- Path protocol
    @property
    def length(self) -> float:
        return self._length

    def point(self, s: float) -> FloatArray:
        return self.table.point(s)

    def tangent(self, s: float) -> FloatArray:
        return self.table.tangent(s)

    def curvature(self, s: float) -> float:
        return self.table.curvature(s)

    # ---------------------------------------------------------------- task helpers
    @property
    def end(self) -> FloatArray:
        return self.point(self._length)

    def is_closed(self, tol_m: float = 1e-6) -> bool:
        return float(np.linalg.norm(self.point(0.0) - self.end)) < tol_m

    def sample(self, ds_m: float = 0.001) -> FloatArray:
        """Points at most ``ds_m`` apart along the path, on every sharp corner and both ends,
        (k, 3) (at the arc lengths `arc_grid` gives)."""
        return self.table.points(arc_grid(self._length, self.corner_s, ds_m))

    def project(self, x: FloatArray, ds_m: float = 0.001) -> tuple[float, float]:
        """Arc length of the closest sample (``ds_m`` apart) to x (in the plane) and the distance
        to it [m]."""
        s = arc_grid(self._length, self.corner_s, ds_m)
        pts = self.table.points(s)
        d = np.linalg.norm(pts[:, :2] - np.asarray(x, dtype=float)[:2], axis=1)
        i = int(np.argmin(d))
        return float(s[i]), float(d[i])


def _arc_end(row: FloatArray) -> FloatArray:
    """End point (2,) of the arc of table row ``row`` (the kernel, at u = its length)."""
    alone = row.copy()
    alone[S0] = 0.0
    return path_table.point(alone[None, :], float(alone[LENGTH]), -1.0, float(alone[LENGTH]))[:2]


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
