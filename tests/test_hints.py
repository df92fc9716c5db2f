"""Hints: contact points, free-space slices and points, prefix. Pure and engine-independent."""

from __future__ import annotations

from fractions import Fraction as F

import pytest

from benchmark.checker import check_path, parse_path
from benchmark.geometry.numbers import format_decimal
from benchmark.geometry.polygon import Polygon, contains_point
from benchmark.hints.collision import contact_point, strictly_inside
from benchmark.hints.free_space import free_space_hint, line_interval
from benchmark.problems.suites import all_ids, get_problem

SQUARE = Polygon.from_vertices([(0, 0), (2, 0), (2, 2), (0, 2)])


# --- edge cases -------------------------------------------------------------------------------
def test_touching_a_vertex_prints_the_vertex_exactly():
    assert contact_point((F(-1), F(1)), (F(1), F(-1)), SQUARE) == (F(0), F(0))


def test_waypoint_on_an_edge_prints_the_waypoint():
    assert contact_point((F(-1), F(1)), (F(0), F(1)), SQUARE) == (F(0), F(1))


def test_crossing_prints_the_short_interior_midpoint():
    # Overlap from x=0 to x=2 on y=1: midpoint (1, 1), no decimals needed.
    assert contact_point((F(-1), F(1)), (F(3), F(1)), SQUARE) == (F(1), F(1))


def test_contact_rounding_stays_in_the_interior():
    # Midpoint (0.15, 0.15): rounding to 0 decimals would give the corner (0, 0).
    p = contact_point((F(-1, 10), F(-1, 10)), (F(4, 10), F(4, 10)), SQUARE)
    assert strictly_inside(SQUARE, p)
    assert p == (F("0.2"), F("0.2"))


def test_segment_along_an_edge_prints_a_boundary_point():
    p = contact_point((F(0), F(-1)), (F(0), F(3)), SQUARE)
    assert contains_point(SQUARE, p) and p[0] == 0


def test_contact_point_requires_a_hit():
    with pytest.raises(ValueError):
        contact_point((F(5), F(5)), (F(6), F(6)), SQUARE)


# --- free space: known answers ----------------------------------------------------------------
def test_random_suite_single_slice_is_at_x_10():
    p = get_problem("rand-k1-00")
    hint = free_space_hint(p, 1)
    assert hint.axis == "x" and [line.value for line in hint.lines] == [10]


def test_three_slices_are_evenly_spaced_between_the_centres():
    hint = free_space_hint(get_problem("rand-k1-00"), 3)
    assert [line.value for line in hint.lines] == [F("5.5"), 10, F("14.5")]


def test_thirds_are_rounded_to_printable_lines():
    hint = free_space_hint(get_problem("easy"), 2)  # cx 0.5 -> 4.5: 1.8333..., 3.1666...
    assert [line.value for line in hint.lines] == [F("1.833333"), F("3.166667")]


def test_equal_x_centres_slice_horizontally():
    from tests.shapes import make_problem

    p = make_problem(init=[(0, 0), (1, 0), (1, 1), (0, 1)], goal=[(0, 8), (1, 8), (1, 9), (0, 9)],
                     obstacles=[[(-2, 4), (3, 4), (3, 5), (-2, 5)]],
                     workspace=[(-3, -1), (4, -1), (4, 10), (-3, 10)])
    hint = free_space_hint(p, 1)
    assert hint.axis == "y"
    assert hint.lines[0].value == F("4.5")
    assert hint.lines[0].points == ((F("-2.5"), F("4.5")), (F("3.5"), F("4.5")))


def test_line_interval_of_a_polygon():
    assert line_interval(SQUARE, 0, F(1)) == (F(0), F(2))
    assert line_interval(SQUARE, 0, F(2)) == (F(0), F(2))  # along a vertical edge
    assert line_interval(SQUARE, 0, F(3)) is None


# --- properties over every shipped problem ----------------------------------------------------
@pytest.mark.parametrize("problem_id", all_ids())
def test_free_space_points_are_free_and_inside_the_workspace(problem_id):
    p = get_problem(problem_id)
    for line in free_space_hint(p, 3).lines:
        for pt in line.points:
            v = check_path(p, (pt,))
            assert not v.collisions, (problem_id, pt)
            assert not v.outside_workspace, (problem_id, pt)


@pytest.mark.parametrize("problem_id", ["easy", "maze", "canyon", "spiral", "curve"])
def test_contact_points_lie_in_their_obstacle(problem_id):
    p = get_problem(problem_id)
    xs = [v[0] for v in p.workspace.vertices]
    ys = [v[1] for v in p.workspace.vertices]
    lo_x, hi_x, lo_y, hi_y = (format_decimal(v) for v in (min(xs), max(xs), min(ys), max(ys)))
    path = parse_path([[lo_x, lo_y], [hi_x, hi_y], [lo_x, hi_y], [hi_x, lo_y]], allow_strings=True)
    v = check_path(p, path)
    for c in v.collisions:
        for h in c.hits:
            a, b = path[c.segment], path[c.segment + 1]
            assert contains_point(p.obstacles[h.obstacle], contact_point(a, b, p.obstacles[h.obstacle]))
