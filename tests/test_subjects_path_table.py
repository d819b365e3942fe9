"""Path segment tables and their compiled kernels, against analytic geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.subjects.path import PolylinePath, off_path
from study.subjects.path_table import locate
from study.tasks.metrics import distances_to_polyline
from study.tasks.path import Piece, PlanarPath
from study.tasks.writing import LoopFrom

UP = np.array([0.0, 0.0, 1.0])


def _square() -> PlanarPath:
    """Unit-free 0.1 m square from (0, 0) heading +x, on z = 0.5."""
    p = [Piece("line", length_m=0.1), Piece("corner", turn_deg=90.0)] * 3 + [Piece("line", length_m=0.1)]
    return PlanarPath((0.0, 0.0), 0.0, p, 0.5)


@pytest.mark.parametrize(("s", "segment"), [(0.1 - 1e-12, 0), (0.1, 1), (0.2 + 1e-12, 2), (0.4, 3)])
def test_locate_switches_segment_exactly_at_the_breakpoint(s: float, segment: int) -> None:
    assert locate(_square().table.segments, s) == segment


def test_points_and_tangents_on_both_sides_of_a_corner() -> None:
    sq = _square()
    eps = 1e-9
    np.testing.assert_allclose(sq.point(0.1 - eps), [0.1 - eps, 0.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(sq.tangent(0.1 - eps), [1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(sq.point(0.1 + eps), [0.1, eps, 0.5], atol=1e-15)
    np.testing.assert_allclose(sq.tangent(0.1 + eps), [0.0, 1.0, 0.0], atol=1e-15)
    # clamped beyond both ends
    np.testing.assert_allclose(sq.point(-1.0), [0.0, 0.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(sq.point(9.0), [0.0, 0.0, 0.5], atol=1e-15)


def test_arc_points_lie_on_the_circle_at_the_swept_angle() -> None:
    r = 0.05
    arc = PlanarPath((0.0, 0.0), 0.0, [Piece("arc", radius_m=r, sweep_deg=-90.0)], 0.0)  # clockwise
    centre = np.array([0.0, -r])
    for s in np.linspace(0.0, arc.length, 9):
        phi = math.pi / 2 - s / r  # angle of the point about the centre
        np.testing.assert_allclose(
            arc.point(s)[:2], centre + r * np.array([math.cos(phi), math.sin(phi)]), atol=1e-15
        )
        np.testing.assert_allclose(arc.tangent(s)[:2], [math.sin(phi), -math.cos(phi)], atol=1e-15)
    np.testing.assert_allclose(
        arc.table.points(np.array([0.0, arc.length])), [[0, 0, 0], [r, -r, 0]], atol=1e-15
    )


def test_polyline_in_3d_and_its_vertices() -> None:
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.4, 0.0, 0.3]])
    path = PolylinePath(pts)
    assert path.length == pytest.approx(0.7)
    np.testing.assert_allclose(path.point(0.3), pts[1], atol=1e-15)
    np.testing.assert_allclose(path.point(0.5), [0.2, 0.0, 0.3], atol=1e-15)
    np.testing.assert_allclose(path.tangent(0.3 - 1e-12), [0, 0, 1])
    np.testing.assert_allclose(path.tangent(0.3), [1, 0, 0])


def test_loop_traversal_wraps_round_the_closed_figure() -> None:
    loop = LoopFrom(_square(), 0.35)
    assert loop.table.loop_start_m == pytest.approx(0.35)
    np.testing.assert_allclose(loop.table.point(0.0), [0.0, 0.05, 0.5], atol=1e-15)  # down the last side
    np.testing.assert_allclose(loop.table.point(0.1), [0.05, 0.0, 0.5], atol=1e-15)  # wrapped onto the first
    np.testing.assert_allclose(loop.table.point(loop.length), [0.0, 0.05, 0.5], atol=1e-15)
    # the tangent at the end is the direction arriving at the start point (down the last side)
    np.testing.assert_allclose(loop.table.tangent(loop.length), [0.0, -1.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("height", [0.0, 0.02])
def test_offset_across_a_line_is_the_perpendicular_distance_seen_from_above(height: float) -> None:
    sq = _square()
    x = np.array([0.04, 0.003, 0.5 + height])  # 3 mm to the left of the first side
    s, off = off_path(sq, x, 0.0, 0.1, 0.002, UP)
    assert s == pytest.approx(0.04, abs=1e-15)  # one projection step from 0 on a line is exact
    np.testing.assert_allclose(off, [0.0, 0.003, 0.0], atol=1e-15)
    _, off3 = off_path(sq, x, 0.0, 0.1, 0.002, None)  # judged in 3-D: the height counts
    np.testing.assert_allclose(off3, [0.0, 0.003, height], atol=1e-15)


@pytest.mark.parametrize(("s_max", "foot"), [(0.03, 0.03), (0.05, 0.04)])
def test_the_foot_never_passes_the_plan(s_max: float, foot: float) -> None:
    s, off = off_path(_square(), np.array([0.04, 0.0, 0.5]), 0.0, s_max, 0.002, UP)
    assert s == pytest.approx(foot, abs=1e-15)
    np.testing.assert_allclose(off, 0.0, atol=1e-15)  # what is left is along the path


def test_past_a_corner_the_foot_is_found_from_the_plan() -> None:
    sq = _square()
    x = np.array([0.101, 0.06, 0.5])  # 1 mm right of the second side, beyond the corner at s = 0.1
    s, off = off_path(sq, x, 0.08, 0.17, 0.002, UP)
    assert s == pytest.approx(0.16, abs=1e-12)
    np.testing.assert_allclose(off, [0.001, 0.0, 0.0], atol=1e-12)


def test_offset_from_an_arc_is_radial() -> None:
    r = 0.05
    arc = PlanarPath((0.0, 0.0), 0.0, [Piece("arc", radius_m=r, sweep_deg=180.0)], 0.0)  # centre (0, r)
    phi = math.radians(-60.0)  # a point 2 mm outside the circle at -60 deg about the centre
    x = np.array([0.0, r, 0.0]) + (r + 0.002) * np.array([math.cos(phi), math.sin(phi), 0.0])
    s = 0.0
    for _ in range(30):  # one projection step per call converges onto the foot
        s, off = off_path(arc, x, s, arc.length, 0.002, UP)
    assert s == pytest.approx(r * math.radians(30.0), rel=1e-9)
    np.testing.assert_allclose(off, 0.002 * np.array([math.cos(phi), math.sin(phi), 0.0]), atol=1e-9)


def test_distances_to_a_square_polyline() -> None:
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    pts = np.array([[0.5, 0.2], [2.0, 2.0], [0.5, -0.3], [1.0 + 1e-9, 0.5], [0.5, 0.5]])
    expected = [0.2, math.sqrt(2.0), 0.3, 1e-9, 0.5]
    np.testing.assert_allclose(distances_to_polyline(pts, sq), expected, rtol=1e-9, atol=1e-15)
    # a degenerate segment (a repeated point) is its point
    np.testing.assert_allclose(distances_to_polyline(np.array([[3.0, 4.0]]), np.zeros((2, 2))), [5.0])


def _nearest_segment_numpy(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Every point against every segment with numpy (the reference: no boxes, no skipping)."""
    a, ab = poly[:-1], poly[1:] - poly[:-1]
    denom = (ab**2).sum(axis=1)
    out = []
    for px, py in points:
        t = ((px - a[:, 0]) * ab[:, 0] + (py - a[:, 1]) * ab[:, 1]) / np.where(denom > 0, denom, 1.0)
        t = np.minimum(np.maximum(t, 0.0), 1.0)
        dx, dy = a[:, 0] + t * ab[:, 0] - px, a[:, 1] + t * ab[:, 1] - py
        out.append(math.sqrt((dx * dx + dy * dy).min()))
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_distances_skip_only_boxes_that_cannot_hold_the_nearest_segment(seed: int) -> None:
    """The bounding-box search returns, to the last bit, the minimum over every segment: a closed
    wiggly figure of 701 samples with repeated points, and pen points on it, near it (a
    pen's noise), far from it and on the far side of it from the previous point."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 2.0 * math.pi, 701)
    r = 0.08 + 0.01 * np.sin(5.0 * s) + rng.normal(0.0, 1e-4, s.size)
    poly = np.column_stack([r * np.cos(s), 0.5 * r * np.sin(s)])
    poly[[100, 101, 400]] = poly[[99, 100, 399]]  # zero-length segments
    on = poly[rng.integers(0, len(poly), 300)]
    pts = np.concatenate([on + rng.normal(0.0, 2e-3, on.shape), on, rng.normal(0.0, 0.3, (200, 2)), -on[:50]])
    got = distances_to_polyline(pts, poly)
    assert got.tobytes() == _nearest_segment_numpy(pts, poly).tobytes()
    assert got.min() == 0.0 and got.max() > 0.3
