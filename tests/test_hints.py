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


# --- known answers for every field, found missing by mutation testing --------------------------

from shapes import make_path, make_problem  # noqa: E402

from benchmark.hints.collision import collision_hint  # noqa: E402
from benchmark.hints.decimals import MAX_DECIMALS, shortest_point, shortest_value  # noqa: E402
from benchmark.hints.free_space import free_points_on_line  # noqa: E402


def test_collision_hint_every_field():
    problem = make_problem(obstacles=[[(2, -1), (3, -1), (3, 3), (2, 3)], [(5, 0), (6, 0), (6, 1)]],
                           init=[(0, 0), (1, 0), (1, 1), (0, 1)], goal=[(8, 0), (9, 0), (9, 1), (8, 1)],
                           workspace=[(-1, -2), (10, -2), (10, 4), (-1, 4)])
    path = make_path(("-0.5", "0.5"), (4, "0.5"), (7, "0.5"), (12, "0.5"))
    hint = collision_hint(problem, path, check_path(problem, path))
    assert (hint.starts_in_init, hint.ends_in_goal) == (False, False)
    assert (hint.first, hint.last) == (path[0], path[-1])
    assert [(s.number, s.a, s.b) for s in hint.segments] == [(1, path[0], path[1]),
                                                             (2, path[1], path[2])]
    assert [[(h.obstacle, h.contact) for h in s.hits] for s in hint.segments] == [
        [(1, (F("2.5"), F("0.5")))], [(2, (F("5.8"), F("0.5")))]]
    assert [(o.number, o.point) for o in hint.outside] == [(4, path[3])]


def test_collision_hint_of_a_single_waypoint():
    problem = make_problem(obstacles=[[(2, -1), (3, -1), (3, 3), (2, 3)]])
    path = make_path(("2.5", 0))
    [segment] = collision_hint(problem, path, check_path(problem, path)).segments
    assert (segment.number, segment.a, segment.b) == (1, path[0], path[0])
    assert segment.hits[0].contact == path[0]


def test_a_crossing_contact_avoids_a_rounded_edge_point():
    # The overlap's midpoint (1, 0.5) rounds at 0 decimals to (1, 0), on the bottom edge,
    # although the segment crosses the interior: the contact keeps one decimal.
    assert contact_point((F(-1), F(1, 2)), (F(3), F(1, 2)), SQUARE) == (F(1), F("0.5"))


@pytest.mark.parametrize("value, ok, expected", [
    (F(1, 3), lambda v: abs(v - F(1, 3)) < F(1, 10**4), F("0.3333")),  # 4 decimals needed
    (F(1, 3), lambda v: abs(v - F(1, 3)) < F(1, 10**6), F("0.333333")),  # the most allowed
    (F(1, 3), lambda v: abs(v - F(1, 3)) < F(1, 10**7), None),  # 7 would be needed: none
    (F(1, 3), lambda v: v == F(1, 3), None),  # never printable exactly
    (F("0.12345678"), lambda v: v == F("0.12345678"), F("0.12345678")),  # exact, 8 decimals
    (F(5, 2), lambda v: 2 < v < 3, F("2.5")),
])
def test_shortest_value_known_answers(value, ok, expected):
    assert MAX_DECIMALS == 6
    assert shortest_value(value, ok) == expected


@pytest.mark.parametrize("point, ok, expected", [
    ((F(1, 3), F(2, 3)), lambda p: abs(p[0] - F(1, 3)) < F(1, 100) and p[1] > F(1, 2),
     (F("0.33"), F("0.67"))),
    ((F(1, 3), F(7, 2)), lambda p: p[1] == F(7, 2) and abs(p[0] - F(1, 3)) < F(1, 10**6),
     (F("0.333333"), F("3.5"))),
    ((F(1, 3), F(1, 3)), lambda p: abs(p[0] - F(1, 3)) < F(1, 10**7), None),
    ((F("0.12345678"), F(2)), lambda p: p == (F("0.12345678"), F(2)), (F("0.12345678"), F(2))),
    ((F(1, 3), F(2)), lambda p: p == (F(1, 3), F(2)), None),
])
def test_shortest_point_known_answers(point, ok, expected):
    assert shortest_point(point, ok) == expected


SLICE_PROBLEM = dict(
    init=[(0, 0), (1, 0), (1, 3), (0, 3)],  # x-centre 0.5, y-centre 1.5
    goal=[(10, 0), (11, 0), (11, 1), (10, 1)],  # x-centre 10.5: slices at 23/6 and 43/6
    workspace=[(-1, -5), (12, -5), (12, 5), (-1, 5)],
    obstacles=[
        # on x = 3.833333: blocked [-1, 1], [1, 2] (touching: no gap), [2, 2.7222223333...]
        # (a slanted edge, y = 2 + (6 - x) / 3) and [2.7222229, 4]: a gap with no 6-decimal
        # point and a non-terminating midpoint, so no point; then [5, 7], past the top
        [(3, -1), (4, -1), (4, 1), (3, 1)], [(3, 1), (4, 1), (4, 2), (3, 2)],
        [(3, 2), (6, 2), (3, 3)], [(3, "2.7222229"), (4, "2.7222229"), (4, 4), (3, 4)],
        [(3, 5), (4, 5), (4, 7), (3, 7)],
        # on x = 7.166667: a box whose left edge lies on the line, a slanted edge, a cap
        [("7.166667", -1), (8, -1), (8, 0), ("7.166667", 0)], [(6, 1), (9, 1), (6, 4)],
        [(7, "4.5"), (8, "4.5"), (8, 6), (7, 6)],
    ],
)


def test_free_space_known_answers_on_every_kind_of_gap():
    problem = make_problem(**SLICE_PROBLEM)
    hint = free_space_hint(problem, 2)
    assert hint.axis == "x"
    assert [line.value for line in hint.lines] == [F("3.833333"), F("7.166667")]
    first, second = (line.points for line in hint.lines)
    c1, c2 = F("3.833333"), F("7.166667")
    # -5..-1 -> -3; 4..5 -> 4.5 (4 would be the gap's own end, so one decimal is needed)
    assert first == ((c1, F(-3)), (c1, F("4.5")))
    # -5..-1 -> -3; 0..1 -> 0.5; the hypotenuse y = 10 - x meets the line at 2.833333, and the
    # gap up to the cap at 4.5 has its midpoint 3.6666665, which rounds to 4, inside it
    assert second == ((c2, F(-3)), (c2, F("0.5")), (c2, F(4)))
    assert line_interval(problem.obstacles[6], 0, c2) == (F(1), F(10) - c2)
    assert line_interval(problem.obstacles[5], 0, c2) == (F(-1), F(0))
    assert line_interval(problem.obstacles[2], 0, c1) == (F(2), 2 + (6 - c1) / 3)


def test_free_space_slices_horizontally_with_y_points():
    problem = make_problem(init=[(0, 0), (1, 0), (1, 1), (0, 1)], goal=[(0, 9), (1, 9), (1, 10), (0, 10)],
                           workspace=[(-5, -1), (5, -1), (5, 11), (-5, 11)])
    hint = free_space_hint(problem, 1)
    assert hint.axis == "y" and [line.value for line in hint.lines] == [F(5)]
    assert hint.lines[0].points == ((F(0), F(5)),)
    assert free_points_on_line(problem, 1, F(20)) == ()  # a line that misses the workspace
