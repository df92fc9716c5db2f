"""A disc-shaped robot of radius r (issue 31): exact clearance, its z3 twin, and the problem
file's `radius`. Edge cases first, then known answers, then properties.

Oracles: the z3 engine in nonlinear real arithmetic (a different question: a pair of points
within r, no distance formula), an independent 50-digit Decimal computation of each
reported clearance (square roots and a golden-section search, not the exact engine's
vertex candidates), and the geometry's own symmetries.
"""

from __future__ import annotations

import json
from decimal import Decimal, localcontext
from fractions import Fraction

import pytest
from engines import ENGINES
from hypothesis import assume, given
from hypothesis import strategies as st
from shapes import box, make_path, make_problem, map_problem
from strategies import decimals, paths, problems

from benchmark.checker import check_path
from benchmark.checker.clearance import pair_clearance
from benchmark.checker.verdict import segments_of, without_witnesses
from benchmark.errors import BadInputError, ProblemFileError
from benchmark.geometry.numbers import sqrt_floor, sqrt_rounded
from benchmark.geometry.polygon import Point, contains_point
from benchmark.problems.io import dump_problem, problem_from_dict, problem_to_dict
from benchmark.problems.model import Problem

F = Fraction
RADII = (F("0.1"), F("0.25"), F("0.5"), F(1))


def with_radius(problem: Problem, radius: Fraction | str) -> Problem:
    data = problem_to_dict(problem)
    data["radius"] = F(radius)
    return problem_from_dict(data, "<radius problem>")


# One square obstacle [2, 3]^2 in the workspace [-10, 10]^2, start [0, 1]^2, goal [4, 5]^2.
SQUARE = make_problem([box(2, 2, 3, 3)])


def verdicts(problem: Problem, path, radius) -> list:
    """The verdict of every engine the tests run."""
    return [check_path(problem, path, engine=e, radius=F(radius)) for e in ENGINES]


# --- edge cases ---------------------------------------------------------------------------

def test_radius_zero_is_the_point_robot_byte_for_byte():
    path = make_path((1, 1), (2.5, 1.5), (4.5, 4.5))
    point = check_path(SQUARE, path)
    assert json.dumps(check_path(SQUARE, path, radius=F(0)).to_json()) == json.dumps(
        point.to_json())
    assert "radius" not in point.to_json()
    assert all("clearance" not in h for c in point.to_json()["collisions"] for h in c["hits"])


def test_a_segment_parallel_to_an_edge_at_exactly_r_touches():
    # y = 1.75 runs 0.25 below the obstacle's bottom edge y = 2.
    path = make_path((1, 1), (1, "1.75"), (4, "1.75"), ("4.5", "4.5"))
    for v in verdicts(SQUARE, path, "0.25"):
        assert not v.valid and v.colliding_pairs() == [(1, 0)]
    for v in verdicts(SQUARE, path, "0.2499"):
        assert v.colliding_pairs() == [] and v.valid
    hit = check_path(SQUARE, path, radius=F("0.25")).collisions[0].hits[0]
    assert hit.clearance_sq == F(1, 16)


def test_a_segment_passing_a_vertex_at_exactly_r_touches():
    # The segment from (3.7, 3.1) to (2.9, 3.7) is perpendicular to (0.3, 0.4) at (3.3, 3.4),
    # which is exactly 0.5 from the corner (3, 3) (a 3-4-5 triangle); the rest of the square
    # is farther.
    path = make_path(("3.7", "3.1"), ("2.9", "3.7"))
    for v in verdicts(SQUARE, path, "0.5"):
        assert v.colliding_pairs() == [(0, 0)]
    for v in verdicts(SQUARE, path, "0.4999"):
        assert v.colliding_pairs() == []
    hit = check_path(SQUARE, path, radius=F("0.5")).collisions[0].hits[0]
    assert hit.clearance_sq == F(1, 4) and hit.nearest == (F(3), F(3))
    assert hit.witness == (F("3.3"), F("3.4"))


def test_a_zero_length_segment_is_the_disc_at_that_point():
    # A repeated waypoint 0.5 from the corner (2, 2): the zero-length segment touches at r = 0.5.
    path = make_path(("1.7", "1.6"), ("1.7", "1.6"))
    for v in verdicts(SQUARE, path, "0.5"):
        assert v.colliding_pairs() == [(0, 0)]
    for v in verdicts(SQUARE, path, "0.49"):
        assert v.colliding_pairs() == []


CORRIDOR = make_problem([box(-5, 2, 5, 3), box(-5, 0, 5, "0.9")], init=box(-9, 1, -8, 2),
                        goal=box(8, 1, 9, 2))


def test_a_disc_as_wide_as_the_corridor_touches_both_walls():
    # The walls leave y in (0.9, 2): a corridor 1.1 wide. A disc of 0.55 along its centre line
    # touches both walls (no margin at all), one of 0.5499 passes.
    path = make_path((-8.5, "1.45"), ("8.5", "1.45"))
    for v in verdicts(CORRIDOR, path, "0.55"):
        assert not v.valid and v.colliding_pairs() == [(0, 0), (0, 1)]
    for v in verdicts(CORRIDOR, path, "0.5499"):
        assert v.valid


def test_a_radius_larger_than_the_workspace_allows_puts_every_waypoint_outside():
    path = make_path(("0.5", "0.5"), ("4.5", "4.5"))
    for v in verdicts(SQUARE, path, "10.5"):  # the workspace is [-10, 10]^2: 20 wide
        assert v.outside_workspace == (0, 1) and v.prefix == () and not v.valid


def test_corner_clearance_is_the_distance_to_the_vertex():
    # The line y = x + 1.5 passes the corner (2, 3) at |2 - 3 + 1.5| / sqrt 2 = 0.5 / sqrt 2,
    # closest at (1.75, 3.25).
    path = make_path((0, "1.5"), ("3.5", 5))
    hit = check_path(SQUARE, path, radius=F("0.5")).collisions[0].hits[0]
    assert hit.clearance_sq == F(1, 8)
    assert hit.nearest == (F(2), F(3))
    assert hit.witness == (F("1.75"), F("3.25"))
    # sqrt(1/8) = 0.35355...: 0.35 is below it (clear), 0.36 above it (collides).
    assert check_path(SQUARE, path, radius=F("0.35")).colliding_pairs() == []
    assert check_path(SQUARE, path, radius=F("0.36")).colliding_pairs() == [(0, 0)]


def test_a_crossing_segment_has_clearance_zero():
    path = make_path(("0.5", "0.5"), ("4.5", "4.5"))
    hit = check_path(SQUARE, path, radius=F("0.1")).collisions[0].hits[0]
    assert hit.clearance_sq == 0 and hit.nearest == hit.witness


def test_the_disc_must_stay_inside_the_workspace():
    # Workspace [-10, 10]^2: a waypoint at x = 9.75 keeps a disc of 0.25 inside (a touch of
    # the boundary from inside is allowed: the workspace is closed), 9.76 does not.
    start, goal = make_path(("0.5", "0.5"))[0], make_path(("4.5", "4.5"))[0]
    for x, inside in (("9.75", True), ("9.76", False)):
        path = (start, make_path((x, "0.5"))[0], make_path((x, "4.5"))[0], goal)
        for v in verdicts(SQUARE, path, "0.25"):
            assert (v.outside_workspace == ()) is inside, (x, v)


def test_workspace_off_ignores_the_disc_at_the_boundary():
    path = make_path(("0.5", "0.5"), ("9.9", "0.5"), ("9.9", "4.5"), ("4.5", "4.5"))
    assert check_path(SQUARE, path, radius=F(1), workspace_check=False).valid


def test_a_single_waypoint_near_an_obstacle_collides():
    problem = make_problem([box(2, 2, 3, 3)], init=box(0, 0, 2, 2))
    path = make_path(("1.9", "1.9"))
    for v in verdicts(problem, path, "0.2"):
        assert v.colliding_pairs() == [(0, 0)] and v.prefix == ()
    assert check_path(problem, path, radius=F("0.1")).colliding_pairs() == []


def test_a_start_whose_disc_touches_an_obstacle_has_no_prefix():
    problem = make_problem([box(2, 2, 3, 3)], init=box(0, 0, 2, 3))
    path = make_path(("1.9", "2.5"), ("1.9", "-1"), ("4.5", "-1"), ("4.5", "4.5"))
    v = check_path(problem, path, radius=F("0.1"))
    assert v.prefix == ()  # the disc at (1.9, 2.5) touches x = 2
    assert check_path(problem, path, radius=F("0.09")).prefix != ()


@pytest.mark.parametrize("first, back", [(("2.5", "1.75"), ("2.5", 0)), (("2.5", 0), ("2.5", "1.75"))])
def test_a_segment_ending_exactly_r_outside_an_edge_touches(first, back):
    # One end 0.25 below the bottom edge y = 2, right under it, the other farther away: the
    # edge line alone does not separate the segment from the obstacle by more than r.
    path = make_path(first, back)
    for v in verdicts(SQUARE, path, "0.25"):
        assert v.colliding_pairs() == [(0, 0)]
    for v in verdicts(SQUARE, path, "0.2499"):
        assert v.colliding_pairs() == []


@pytest.mark.parametrize("corner", [("9.75", "0.5"), ("-9.75", "0.5"), ("0.5", "9.75"),
                                    ("0.5", "-9.75")])
def test_a_disc_touching_each_side_of_the_workspace_from_inside_is_inside(corner):
    start, goal = make_path(("0.5", "0.5"))[0], make_path(("4.5", "4.5"))[0]
    path = (start, make_path(corner)[0], goal)
    for v in verdicts(SQUARE, path, "0.25"):
        assert v.outside_workspace == ()
    for v in verdicts(SQUARE, path, "0.2501"):
        assert v.outside_workspace == (1,)


# A triangular workspace whose long side lies on 3x + 4y = 60 (unit normal (3, 4) / 5, so a
# distance to it is a terminating decimal): not axis-aligned, so each edge line is tested.
TRIANGLE = make_problem([box(2, 2, 3, 3)], workspace=[(0, 0), (20, 0), (0, 15)])


@pytest.mark.parametrize("waypoint, inside", [
    (("10.5", "6.5"), True),    # (60 - 31.5 - 26) / 5 = 0.5 from the long side: a touch
    (("10.5", "6.6"), False),   # 0.42 from it
    (("10.5", "6.4"), True),
    (("0.5", "5"), True),       # 0.5 from the side x = 0
    (("0.4", "5"), False),
])
def test_the_disc_must_stay_inside_a_slanted_workspace(waypoint, inside):
    path = make_path(("0.75", "0.75"), waypoint, ("4.5", "4.5"))
    for v in verdicts(TRIANGLE, path, "0.5"):
        assert (v.outside_workspace == ()) is inside, (waypoint, v.outside_workspace)


@pytest.mark.parametrize("obstacle, radius, start, collides", [
    (box(-3, 0, -2, 1), "2", (0, "0.5"), True),      # exactly r right of the obstacle
    (box(3, 0, 4, 1), "2", (1, "0.5"), True),        # exactly r left of it
    (box(0, 3, 1, 4), "2", ("0.5", 1), True),        # exactly r below it
    (box(0, -4, 1, -3), "3", ("0.5", 0), True),      # exactly r above it
    (box(-5, -5, 5, 5), "0.1", ("0.5", "0.5"), True),  # deep inside, far from every edge
    (box(-5, "0.2", 5, 9), "0.1", ("0.5", "0.5"), True),  # inside, 0.3 above its bottom edge
    (box(2, 2, 3, 3), "1.2", ("0.9", "0.9"), False),  # in the box grown by r, 1.55 away
])
def test_the_start_disc_decides_the_first_waypoint(obstacle, radius, start, collides):
    problem = make_problem([obstacle])
    path = make_path(start, ("0.5", "-6"), ("-6", "-6"))
    for v in verdicts(problem, path, radius):
        assert (v.prefix == ()) is collides, (start, v.prefix)


@pytest.mark.parametrize("path", [((1, 2), ("2.5", 2)), (("2.5", 2), (1, 2))])
def test_a_segment_along_an_edge_touches_with_the_point_engines_witness(path):
    # It runs along the bottom edge over [2, 2.5]: clearance 0, and the witness is the point
    # engine's (the overlap's midpoint), whichever side of the segment's line the square is.
    path = make_path(*path)
    hit = check_path(SQUARE, path, radius=F("0.1")).collisions[0].hits[0]
    point_hit = check_path(SQUARE, path).collisions[0].hits[0]
    assert hit.clearance_sq == 0 and hit.witness == point_hit.witness == (F("2.25"), F(2))
    assert hit.nearest == hit.witness


def test_a_vertex_one_unit_beside_the_segments_line_is_measured_not_met():
    # The segment (0, 0)-(41, 40) passes the vertex (1, 1) at 1 / sqrt(41^2 + 40^2): 41 * 1 -
    # 40 * 1 = 1, the smallest non-zero side value at scale 1, and no edge line of the
    # triangle separates the segment from it, so only the segment's line tells it is clear.
    # (r = 1 keeps the scale at 1: a radius of 0.1 would scale every side value by 100.)
    problem = make_problem([[(1, 1), (0, 10), (-5, 5)]])
    path = make_path((0, 0), (41, 40))
    hit = check_path(problem, path, radius=F(1)).collisions[0].hits[0]
    assert hit.clearance_sq == F(1, 41 * 41 + 40 * 40) and hit.nearest == (F(1), F(1))
    for v in verdicts(problem, path, "0.1"):
        assert v.colliding_pairs() == [(0, 0)]
    for v in verdicts(problem, path, "0.0174"):  # sqrt(1/3281) = 0.017458...
        assert v.colliding_pairs() == []


def test_a_negative_radius_is_bad_input():
    with pytest.raises(BadInputError, match=">= 0"):
        check_path(SQUARE, make_path((1, 1)), radius=F(-1, 10))


def test_the_problem_file_keeps_the_radius_and_omits_zero():
    text = dump_problem(with_radius(SQUARE, "0.25"))
    assert '"radius": 0.25' in text
    assert "radius" not in dump_problem(SQUARE)
    assert with_radius(SQUARE, "0.25").geometry_hash() != SQUARE.geometry_hash()
    assert with_radius(SQUARE, 0).geometry_hash() == SQUARE.geometry_hash()
    assert with_radius(SQUARE, 0) == SQUARE


@pytest.mark.parametrize("raw, message", [
    (-0.5, "negative"), ("-0.5", "negative"), (True, "number"), ([1], "number"),
    ("abc", "radius"), (F(1, 3), "terminating"), (10**7, "radius"),
])
def test_a_bad_radius_in_a_problem_file_is_refused(raw, message):
    data = problem_to_dict(SQUARE)
    data["radius"] = raw
    if isinstance(raw, float):
        data["radius"] = Decimal(str(raw))
    with pytest.raises(ProblemFileError, match=message):
        problem_from_dict(data, "p.json")


def test_the_problem_radius_is_used_and_the_argument_overrides_it():
    problem = with_radius(SQUARE, "0.25")
    path = make_path((1, 1), (1, "1.75"), (4, "1.75"), ("4.5", "4.5"))
    assert check_path(problem, path).radius == F("0.25")
    assert not check_path(problem, path).valid
    assert check_path(problem, path, radius=F(0)).valid


def test_the_verdict_json_names_clearance_and_closest_pair():
    path = make_path((0, "1.5"), ("3.5", 5))
    hit = check_path(SQUARE, path, radius=F("0.5")).to_json()["collisions"][0]["hits"][0]
    assert hit == {"obstacle": 0, "witness": ["1.75", "3.25"], "clearance_sq": "0.125",
                   "clearance": "0.3536", "nearest": ["2", "3"]}


# --- known answers ------------------------------------------------------------------------

@pytest.mark.parametrize("value, places, expected", [
    (F(0), 4, "0"), (F(1, 4), 4, "0.5"), (F(2), 4, "1.4142"), (F(1, 8), 4, "0.3536"),
    (F(2), 0, "1"), (F(9, 4), 0, "2"),  # 1.5 rounds half to even: 2
    (F(25, 4), 0, "2"),  # 2.5 -> 2 (even)
    (F(49, 4), 0, "4"),  # 3.5 -> 4
    (F(10**40 + 1), 2, "100000000000000000000"),
])
def test_sqrt_rounded_known_answers(value, places, expected):
    assert sqrt_rounded(value, places) == F(expected)


CLEARANCE_TABLE = [
    # path, radius, expected squared clearance of (segment 0, obstacle 0) or None (clear)
    ([(1, "1.5"), (4, "1.5")], "0.5", F(1, 4)),      # parallel to the bottom edge
    ([(1, "1.5"), (4, "1.5")], "0.49", None),
    ([("3.5", 0), ("3.5", 5)], "0.5", F(1, 4)),      # parallel to the right edge
    ([(4, 1), (4, 4)], "1", F(1)),                    # the right edge, at 1
    ([(4, 4), (5, 5)], "1.5", F(2)),                  # diagonal, nearest the corner (3, 3)
    ([(4, 4), (5, 5)], "1.4142", None),              # sqrt 2 = 1.41421... > 1.4142
    ([(0, 4), (1, 3)], "1", F(1)),                    # the endpoint (1, 3) to the left edge
    ([(0, 4), (1, 3)], "0.99", None),
]


PAIR_TABLE = [
    # segment, obstacle, (squared distance, point of the segment, point of the obstacle); where
    # several pairs are closest, the first candidate in the documented order wins (per vertex
    # i: vertex i against the segment, then end a, then end b, against edge i -> i+1).
    ((1, "1.75"), (4, "1.75"), box(2, 2, 3, 3), ("1/16", (2, "1.75"), (2, 2))),  # two vertices
    (("2.5", "1.75"), ("1.5", "1.75"), box(2, 2, 3, 3), ("1/16", (2, "1.75"), (2, 2))),  # a, edge 0
    (("1.5", "1.75"), ("2.5", "1.75"), box(2, 2, 3, 3), ("1/16", (2, "1.75"), (2, 2))),  # b, edge 0
    ((0, 0), (1, 1), [(1, 0), (2, -1), (2, 0)], ("1/2", ("0.5", "0.5"), (1, 0))),  # t = 1 of dd = 2
    (("1.5", "2.2"), ("1.5", "2.8"), box(2, 2, 3, 3), ("1/4", ("1.5", "2.2"), (2, "2.2"))),
    (("3.5", "3.5"), ("3.5", "3.5"), box(2, 2, 3, 3), ("1/2", ("3.5", "3.5"), (3, 3))),  # a point
]


@pytest.mark.parametrize("a, b, obstacle, expected", PAIR_TABLE)
def test_pair_clearance_known_answers(a, b, obstacle, expected):
    polygon = make_problem([obstacle]).obstacles[0]
    (pa,), (pb,) = make_path(a), make_path(b)
    sq, on_segment, on_obstacle = pair_clearance(pa, pb, polygon)
    want_sq, want_segment, want_obstacle = expected
    assert sq == F(want_sq)
    assert on_segment == make_path(want_segment)[0]
    assert on_obstacle == make_path(want_obstacle)[0]


def test_sqrt_floor_of_zero_is_zero():
    assert sqrt_floor(F(0), 4) == 0 and sqrt_floor(F(1, 10**10), 4) == 0
    assert sqrt_floor(F(2), 4) == F("1.4142")


@pytest.mark.parametrize("points, radius, expected", CLEARANCE_TABLE)
def test_clearance_known_answers(points, radius, expected):
    path = make_path(*points)
    for v in verdicts(SQUARE, path, radius):
        assert (v.colliding_pairs() == [(0, 0)]) is (expected is not None), v
    hits = check_path(SQUARE, path, radius=F(radius)).collisions
    if expected is not None:
        assert hits[0].hits[0].clearance_sq == expected


# --- properties ---------------------------------------------------------------------------

def same_shape(v, w) -> bool:
    """The same verdict up to where it is: every field but the points, and every clearance."""
    return (v.valid, v.starts_in_init, v.ends_in_goal, v.colliding_pairs(), v.outside_workspace,
            len(v.prefix), [h.clearance_sq for c in v.collisions for h in c.hits]) == (
        w.valid, w.starts_in_init, w.ends_in_goal, w.colliding_pairs(), w.outside_workspace,
        len(w.prefix), [h.clearance_sq for c in w.collisions for h in c.hits])


radii = st.one_of(st.sampled_from(RADII), decimals(0, 2, 2).filter(lambda r: r > 0))


def _decimal_point_segment(p, a, b) -> Decimal:
    """|p - [a, b]| by projection, in Decimal (the caller sets the precision)."""
    px, py, ax, ay, bx, by = (Decimal(c.numerator) / Decimal(c.denominator)
                              for c in (*p, *a, *b))
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    t = Decimal(0) if dd == 0 else max(Decimal(0), min(Decimal(1),
                                                       ((px - ax) * dx + (py - ay) * dy) / dd))
    qx, qy = ax + t * dx, ay + t * dy
    return ((px - qx) ** 2 + (py - qy) ** 2).sqrt()


def _decimal_distance(a: Point, b: Point, polygon) -> Decimal:
    """The distance from segment [a, b] to the polygon's boundary, by a golden-section search
    of the (convex) distance along the segment, refined by the endpoint candidates: a
    computation that shares no formula with the exact engine's."""
    edges = polygon.edges

    def at(t: Decimal) -> Decimal:
        p = (Fraction(a[0]) + Fraction(t) * (b[0] - a[0]), Fraction(a[1]) + Fraction(t) * (b[1] - a[1]))
        return min(_decimal_point_segment(p, v, w) for v, w in edges)

    lo, hi = Decimal(0), Decimal(1)
    g = (Decimal(5).sqrt() - 1) / 2
    for _ in range(120):
        m1, m2 = hi - g * (hi - lo), lo + g * (hi - lo)
        if at(m1) <= at(m2):
            hi = m2
        else:
            lo = m1
    return min(at(lo), at(Decimal(0)), at(Decimal(1)))


@given(problems(max_obstacles=3), st.data(), radii)
def test_exact_and_z3_agree_for_a_disc(problem, data, radius):
    path = data.draw(paths(problem, max_waypoints=4))
    if "z3" not in ENGINES:
        pytest.skip("the z3 engine is off (HINTBENCH_TEST_ENGINES)")
    exact_v = check_path(problem, path, radius=radius)
    z3_v = check_path(problem, path, radius=radius, engine="z3")
    assert without_witnesses(exact_v) == without_witnesses(z3_v)
    segs = segments_of(path)
    for c in z3_v.collisions:  # z3's pairs are real pairs within r
        a, b = segs[c.segment]
        for h in c.hits:
            assert h.nearest is not None
            assert contains_point(problem.obstacles[h.obstacle], h.nearest)
            d = (h.witness[0] - h.nearest[0]) ** 2 + (h.witness[1] - h.nearest[1]) ** 2
            assert d <= radius * radius


@given(problems(max_obstacles=3), st.data(), radii, decimals(-3, 3, 1), decimals(0, 3, 1))
def test_a_segment_at_exactly_r_from_a_vertex_touches(problem, data, radius, below, above):
    """A vertical segment at x = (the rightmost vertex's x) + r touches that obstacle at exactly
    r (the obstacle lies in x <= that x), whatever the random obstacle: both engines must call
    it a collision with clearance r, and a radius a millionth smaller must not."""
    assume(problem.obstacles)
    j = data.draw(st.integers(0, len(problem.obstacles) - 1))
    vx, vy = max(problem.obstacles[j].vertices)
    x = vx + radius
    path = ((x, vy + below - 3), (x, vy + below + above + F(1, 10)))
    if not (path[0][1] <= vy <= path[1][1]):
        path = ((x, vy - 1), (x, vy + 1))
    for engine in ENGINES:
        touch = check_path(problem, path, radius=radius, engine=engine)
        assert (0, j) in touch.colliding_pairs(), engine
        clear = check_path(problem, path, radius=radius - F(1, 10**6), engine=engine)
        assert (0, j) not in clear.colliding_pairs(), engine
    hit = next(h for h in check_path(problem, path, radius=radius).collisions[0].hits
               if h.obstacle == j)
    assert hit.clearance_sq == radius * radius


@given(problems(max_obstacles=4), st.data(), radii, radii)
def test_validity_is_monotone_in_the_radius(problem, data, r1, r2):
    path = data.draw(paths(problem))
    small, big = min(r1, r2), max(r1, r2)
    v_small, v_big = check_path(problem, path, radius=small), check_path(problem, path, radius=big)
    if v_big.valid:
        assert v_small.valid and check_path(problem, path).valid
    assert set(v_small.colliding_pairs()) <= set(v_big.colliding_pairs())
    assert set(v_small.outside_workspace) <= set(v_big.outside_workspace)


@given(problems(max_obstacles=4), st.data(), radii, decimals(-50, 50, 3), decimals(-50, 50, 3))
def test_verdicts_are_invariant_under_translation(problem, data, radius, ox, oy):
    path = data.draw(paths(problem))
    moved = map_problem(problem, lambda p: (p[0] + ox, p[1] + oy))
    moved_path = tuple((x + ox, y + oy) for x, y in path)
    v, w = check_path(problem, path, radius=radius), check_path(moved, moved_path, radius=radius)
    assert same_shape(v, w)


@given(problems(max_obstacles=4), st.data(), radii, st.integers(1, 3))
def test_verdicts_are_invariant_under_quarter_turns(problem, data, radius, turns):
    path = data.draw(paths(problem))

    def turn(p: Point) -> Point:
        x, y = p
        for _ in range(turns):
            x, y = -y, x
        return (x, y)

    turned = map_problem(problem, turn)
    v = check_path(problem, path, radius=radius)
    w = check_path(turned, tuple(turn(p) for p in path), radius=radius)
    assert same_shape(v, w)


@given(problems(max_obstacles=3), st.data())
def test_reported_clearance_matches_a_50_digit_computation(problem, data):
    assume(problem.obstacles)
    path = data.draw(paths(problem, max_waypoints=3))
    # A radius beyond the whole scene makes every (segment, obstacle) pair a hit, so every
    # pair's clearance is reported.
    verdict = check_path(problem, path, radius=F(100))
    segs = segments_of(path)
    pairs = [(c.segment, h) for c in verdict.collisions for h in c.hits if h.clearance_sq]
    assume(pairs)
    with localcontext() as ctx:
        ctx.prec = 50
        for s, hit in pairs:
            a, b = segs[s]
            independent = _decimal_distance(a, b, problem.obstacles[hit.obstacle])
            rounded = Decimal(str(sqrt_rounded(hit.clearance_sq, 4).numerator)) / Decimal(
                sqrt_rounded(hit.clearance_sq, 4).denominator)
            # The search converges to ~1e-24 here; the rounding is at most half a unit of 1e-4.
            assert abs(independent - rounded) <= Decimal("0.00005") + Decimal("1e-20"), (
                s, hit, independent)
            # The witnesses are a pair at exactly the reported distance, in their sets.
            w, q = hit.witness, hit.nearest
            assert (w[0] - q[0]) ** 2 + (w[1] - q[1]) ** 2 == hit.clearance_sq
            assert contains_point(problem.obstacles[hit.obstacle], q)


@given(st.fractions(min_value=0, max_value=10**6).map(lambda f: f.limit_denominator(10**6)),
       st.integers(0, 8))
def test_sqrt_rounded_is_within_half_a_unit(value, places):
    with localcontext() as ctx:
        ctx.prec = 60
        root = (Decimal(value.numerator) / Decimal(value.denominator)).sqrt()
        got = sqrt_rounded(value, places)
        assert abs(Decimal(got.numerator) / Decimal(got.denominator) - root) <= (
            Decimal(1) / Decimal(10**places) / 2)


# --- the command line ---------------------------------------------------------------------

EASY_PATH = "[[0.5, 0.5], [1.5, 1.5], [3.5, 1.5], [4.5, 4.5]]"


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    from benchmark.cli import main

    try:
        main(list(args))
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_check_radius_names_the_clearance_in_words(capsys):
    code, out, _ = run_cli(capsys, "check", "easy", "--path", EASY_PATH, "--radius", "0.5")
    assert code == 0 and "INVALID" in out and "a disc robot of radius 0.5" in out
    assert ("segment 1 passes 0.5 (at (1.5, 1.5), nearest (1.5, 2)) from obstacle 2; "
            "the robot needs more than 0.5") in out
    code, out, _ = run_cli(capsys, "check", "easy", "--path", EASY_PATH, "--radius", "0.25")
    assert code == 0 and "VALID" in out and "INVALID" not in out


@pytest.mark.parametrize("bad", ["-1", "abc", "1e7"])
def test_check_refuses_a_bad_radius(capsys, bad):
    code, _, err = run_cli(capsys, "check", "easy", "--path", EASY_PATH, "--radius", bad)
    assert code == 2 and "--radius" in err and "Traceback" not in err


def test_batch_radius_gives_the_single_check_json(capsys, tmp_path):
    lines = tmp_path / "paths.jsonl"
    lines.write_text(json.dumps({"problem": "easy", "path": json.loads(EASY_PATH)}) + "\n")
    code, out, _ = run_cli(capsys, "check", "--paths-file", str(lines), "--json",
                           "--radius", "0.5")
    assert code == 0
    _, single, _ = run_cli(capsys, "check", "easy", "--path", EASY_PATH, "--radius", "0.5",
                           "--json")
    assert json.loads(out) == json.loads(single)
    assert json.loads(out)["radius"] == "0.5"


@pytest.mark.parametrize("bad, message", [(0.25, "exact number"), (True, "exact number"),
                                          ("0.25", "exact number"), (F(1, 3), "terminating"),
                                          (F(-1, 4), ">= 0")])
def test_a_bad_override_radius_is_bad_input_not_a_traceback(bad, message):
    for engine in ENGINES:
        with pytest.raises(BadInputError, match=message):
            check_path(SQUARE, make_path((1, 1)), radius=bad, engine=engine)
