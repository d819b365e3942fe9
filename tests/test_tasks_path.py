"""Task paths, path programs, the table contact and the writing figure, against geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from study.tasks.path import WRITING_PIECES, Piece, PlanarPath, writing_path
from study.tasks.program import parse_program
from study.tasks.table import Table
from study.tasks.writing import LoopFrom


def test_square_of_lines_and_corners() -> None:
    path = PlanarPath(
        (1.0, 2.0),
        0.0,
        parse_program("line 0.1; corner 90; line 0.1; corner 90; line 0.1; corner 90; line 0.1"),
        0.5,
    )
    assert path.length == pytest.approx(0.4)
    assert path.is_closed()
    np.testing.assert_allclose(path.point(0.15), [1.1, 2.05, 0.5], atol=1e-12)
    np.testing.assert_allclose(path.tangent(0.15), [0.0, 1.0, 0.0], atol=1e-12)
    assert path.corner_s == pytest.approx((0.1, 0.2, 0.3))


def test_arc_geometry_matches_the_circle() -> None:
    r = 0.05
    path = PlanarPath((0.0, 0.0), 90.0, [Piece("arc", radius_m=r, sweep_deg=180.0)], 0.0)
    assert path.length == pytest.approx(math.pi * r)
    # counter-clockwise from heading +y: centre at (-r, 0), ends at (-2r, 0) heading -y
    np.testing.assert_allclose(path.end, [-2 * r, 0.0, 0.0], atol=1e-12)
    for s in np.linspace(0, path.length, 7):
        assert np.linalg.norm(path.point(s)[:2] - [-r, 0.0]) == pytest.approx(r)
        assert path.curvature(s) == pytest.approx(1 / r)
    np.testing.assert_allclose(path.tangent(path.length), [0.0, -1.0, 0.0], atol=1e-9)


def test_writing_figure_is_closed_with_lines_arcs_and_sharp_corners() -> None:
    path = writing_path((0.0, 0.0), 0.6)
    expected = 0.20 + 0.05 + math.pi * 0.05 / 2 + 0.05 + 0.05 + 0.05 + math.pi * 0.05 / 2 + 0.10
    assert path.length == pytest.approx(expected)
    assert path.is_closed()
    assert len(path.corner_s) == 3 and {p.kind for p in WRITING_PIECES} == {"line", "arc", "corner"}
    assert writing_path((0.0, 0.0), 0.6, scale=2.0).length == pytest.approx(2 * expected)


def test_loop_from_starts_anywhere_and_stops_at_the_corners() -> None:
    base = writing_path((0.0, 0.0), 0.6)
    loop = LoopFrom(base, 0.1)
    np.testing.assert_allclose(loop.point(0.0), base.point(0.1))
    np.testing.assert_allclose(loop.point(loop.length), base.point(0.1))
    via = loop.via_s()
    assert via[0] == 0.0 and via[-1] == pytest.approx(base.length)
    # the closing corner (base s = 0) and the three inner ones, shifted by the start
    assert via[1:-1] == pytest.approx(sorted([(c - 0.1) % base.length for c in (*base.corner_s, 0.0)]))


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("line", "takes 1"),
        ("spiral 1", "not one of"),
        ("arc 0.1 x", "not a number"),
        ("corner 90", "at least one"),
    ],
)
def test_bad_path_programs_are_rejected(text: str, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        parse_program(text)


def test_table_contact_force() -> None:
    table = Table(z_m=0.5, stiffness_n_per_m=1e4, damping_ns_per_m=50.0, friction=0.2, slip_speed_m_s=0.01)
    np.testing.assert_allclose(table.force(np.array([0, 0, 0.51]), np.zeros(3)), 0.0)
    f = table.force(np.array([0.0, 0.0, 0.499]), np.array([0.1, 0.0, 0.0]))
    # 1 mm into the table: 10 N up; sliding fast: friction 0.2 x 10 N against the motion
    np.testing.assert_allclose(f, [-2.0, 0.0, 10.0])
    slow = table.force(np.array([0.0, 0.0, 0.499]), np.array([0.0, 0.005, 0.0]))
    np.testing.assert_allclose(slow, [0.0, -1.0, 10.0])  # half the slip speed: half the friction
    assert table.in_contact(np.array([0, 0, 0.5003]), tol_m=0.0005)


def test_table_force_equals_the_formula_bit_for_bit() -> None:
    """The compiled table force is the formula of its docstring in Python floats, to the last bit
    (the speed by `math.hypot`), in and out of contact, pushed or pulled along z, at rest and
    sliding below and above the slip speed."""
    table = Table(z_m=0.3, stiffness_n_per_m=2e4, damping_ns_per_m=100.0, friction=0.2, slip_speed_m_s=0.005)
    rng = np.random.default_rng(5)
    inside = 0
    for _ in range(2000):
        x = np.array([*rng.normal(0.0, 0.1, 2), 0.3 + rng.normal(0.0, 2e-3)])
        v = rng.normal(0.0, 0.01, 3) * rng.choice([0.0, 0.1, 1.0, 10.0])
        depth = 0.3 - float(x[2])
        expected = [0.0, 0.0, 0.0]
        if depth > 0.0:
            inside += 1
            normal = max(2e4 * depth - 100.0 * float(v[2]), 0.0)
            speed = math.hypot(float(v[0]), float(v[1]))
            expected[2] = normal
            if speed > 0.0:
                scale = 0.2 * normal * min(speed / 0.005, 1.0) / speed
                expected[0], expected[1] = -scale * float(v[0]), -scale * float(v[1])
        assert table.force(x, v).tolist() == expected
    assert 500 < inside < 1500
