"""The two engines agree, each agrees with the reference predicates, and verdicts have the
symmetries geometry says they must.

Oracles: the z3 engine (every case, degenerate ones included), the Fraction predicates of
`benchmark.geometry.polygon` (every case), and shapely (float geometry, so only on cases that
keep clear of every degeneracy). Reads: edge cases, known-answer tables, then properties.
"""

from __future__ import annotations

import math
from fractions import Fraction
from unittest import mock

import pytest
from engines import check_every_way
from hypothesis import assume, given
from hypothesis import strategies as st
from shapes import (
    BIG_POLYGON,
    MANY_DECIMALS,
    THIN_SLIVER,
    TRIANGLE,
    box,
    make_path,
    make_problem,
    map_problem,
    simple_problem,
    swap_start_and_goal,
)
from strategies import decimals, degenerate_cases, paths, problems, problems_and_paths

from benchmark.checker import check_path, exact, z3_engine
from benchmark.checker.verdict import PathFacts, assemble_verdict, segments_of, without_witnesses
from benchmark.errors import BadInputError, SolverError
from benchmark.geometry.polygon import (
    Point,
    Polygon,
    contains_point,
    cross,
    segment_intersects_polygon,
)


def on_segment(a: Point, b: Point, p: Point) -> bool:
    """p lies on the closed segment [a, b] (a == b: p is that point)."""
    if cross(a, b, p) != 0:
        return False
    return (min(a[0], b[0]) <= p[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= p[1] <= max(a[1], b[1]))


def assert_witnesses_valid(problem, path, verdict) -> None:
    segs = segments_of(path)
    for c in verdict.collisions:
        a, b = segs[c.segment]
        for h in c.hits:
            assert on_segment(a, b, h.witness), (c.segment, h)
            assert contains_point(problem.obstacles[h.obstacle], h.witness), (c.segment, h)


def reference_verdict(problem, path, workspace_check=True):
    """The verdict from the readable Fraction predicates in benchmark.geometry.polygon."""
    def in_obstacle(p: Point) -> bool:
        return any(contains_point(o, p) for o in problem.obstacles)

    facts = PathFacts(
        starts_in_init=contains_point(problem.init, path[0]),
        ends_in_goal=contains_point(problem.goal, path[-1]),
        inside_workspace=[contains_point(problem.workspace, p) if workspace_check else True
                          for p in path],
        hits=[[(o, (Fraction(0), Fraction(0))) for o, obs in enumerate(problem.obstacles)
               if segment_intersects_polygon(a, b, obs)] for a, b in segments_of(path)],
        first_point_collides=in_obstacle(path[0]),
    )
    return assemble_verdict(path, facts, workspace_check)


def shape_of(verdict):
    """What a moved copy of the problem must reproduce (everything but coordinates)."""
    return (verdict.valid, verdict.starts_in_init, verdict.ends_in_goal, verdict.n_segments,
            verdict.colliding_pairs(), verdict.first_collision, verdict.outside_workspace,
            len(verdict.prefix))


def assert_engines_agree(problem, path, workspace_check=True):
    ex = check_path(problem, path, engine="exact", workspace_check=workspace_check)
    z3v = check_path(problem, path, engine="z3", workspace_check=workspace_check)
    assert without_witnesses(ex) == without_witnesses(z3v)
    assert without_witnesses(ex) == without_witnesses(
        reference_verdict(problem, path, workspace_check))
    assert_witnesses_valid(problem, path, ex)
    assert_witnesses_valid(problem, path, z3v)
    return ex


# --- edge cases ---------------------------------------------------------------------------
def test_z3_unknown_raises_solver_error_never_no_collision():
    problem = simple_problem()
    path = make_path(("0.5", "0.5"), ("4.5", "4.5"))
    with pytest.raises(SolverError, match="could not decide.*not collision-free"):
        z3_engine.path_facts(problem, path, True, rlimit=1)


def test_z3_is_deterministic_witnesses_included():
    problem = make_problem([box(2, 2, 3, 3), TRIANGLE])
    path = make_path(("0.5", "0.5"), (3, 3), ("4.5", "4.5"), (0, 0))
    first = check_path(problem, path, engine="z3").to_json()
    assert all(check_path(problem, path, engine="z3").to_json() == first for _ in range(3))


def test_unknown_engine_is_refused_with_the_choices():
    with pytest.raises(BadInputError, match="exact, z3"):
        check_path(simple_problem(), make_path((0, 0)), engine="float")


def test_big_coordinates_take_the_python_int_fallback_and_agree():
    problem = make_problem([BIG_POLYGON], init=box(999980, -999999, 999985, -999995),
                           goal=box(999980, -999979, 999985, -999975),
                           workspace=box(999000, -1000000, 1000000, -999000))
    path = make_path(("999982.5", "-999997"), ("999995.0000000000005", "-999990.5"),
                     ("999999.987654321098", "-999980.25"), ("999982.5", "-999977"))
    cp = exact.compile_problem(problem)
    scale = math.lcm(cp.lcm, *(c.denominator for p in path for c in p))
    assert cp.max_abs(scale) >= exact.INT64_SAFE  # so the object (Python int) path runs
    verdict = assert_engines_agree(problem, path)
    assert verdict.colliding_pairs() == [(0, 0), (1, 0), (2, 0)]


@pytest.mark.parametrize("far, back", [("900000.123456789", "-0.5"),
                                        ("-900000.123456789", "0.9")])
def test_a_path_far_out_in_y_alone_takes_the_python_int_fallback_and_agrees(far, back):
    """The int64 bound counts each of the path's own coordinates, y's among them: here only
    the path's y (far up, or far down) is beyond INT64_SAFE once scaled by 10^9, while the
    problem and every x stay below it; in int64 the line products would wrap around."""
    problem = make_problem([box("0.2", "0.2", "0.4", "0.4")],
                           init=box("-0.9", "-0.9", "-0.8", "-0.8"),
                           goal=box("0.8", "0.8", "0.9", "0.9"), workspace=box(-1, -1, 1, 1))
    xs = ["0.1", "0.3", "0.5", "0.35", "0.25"]
    middle = [(xs[i % 5], far if i % 2 else back) for i in range(28)]
    path = make_path(("-0.85", "-0.85"), *middle, ("0.85", "0.85"))
    cp = exact.compile_problem(problem)
    scale = math.lcm(cp.lcm, *(c.denominator for p in path for c in p))
    assert cp.max_abs(scale) < exact.INT64_SAFE <= max(abs(y) * scale for _, y in path)
    assert all(abs(x) * scale < exact.INT64_SAFE for x, _ in path)
    assert len(path) * cp.edges_per_point > exact.SMALL_PATH_WORK  # the array route
    verdict = assert_engines_agree(problem, path)
    assert verdict.collisions and verdict.outside_workspace


def test_a_gap_far_below_float_resolution_is_seen():
    # The sliver's top edge rises 1e-6 over 10; the segment passes 1e-20 above its tip.
    problem = make_problem([THIN_SLIVER], init=box(-2, -1, -1, 1), goal=box(11, -1, 12, 1),
                           workspace=box(-20, -20, 20, 20))
    over = make_path(("-1.5", "0.00000100000000000001"), ("11.5", "0.00000100000000000001"))
    touch = make_path(("-1.5", "0.000001"), ("11.5", "0.000001"))
    assert assert_engines_agree(problem, over).valid
    assert assert_engines_agree(problem, touch).colliding_pairs() == [(0, 0)]


# --- known answers: both engines and the reference, on fixed shapes -------------------------
CASES = [
    # (obstacles, path, expected colliding pairs)
    ([TRIANGLE], [(0, 3), (4, 0)], [(0, 0)]),                     # along the hypotenuse
    ([TRIANGLE], [("4.5", "-1"), ("5.5", "-2")], []),             # clear, below the base
    ([TRIANGLE], [(5, 0), (6, 0)], []),                           # on the base's line, beyond
    ([TRIANGLE], [(4, 0), (6, 0)], [(0, 0)]),                     # from a vertex outwards
    ([TRIANGLE], [(-1, 4), (1, 2)], [(0, 0)]),                    # ends on the hypotenuse
    ([TRIANGLE], [("1", "1")], [(0, 0)]),                         # single waypoint inside
    ([TRIANGLE], [("4", "3"), ("4", "3")], []),                   # zero-length, outside
    ([MANY_DECIMALS], [("0.5", "0.99999999999999999"), ("0.5", "1")], [(0, 0)]),
    ([MANY_DECIMALS], [("0.5", "0.999999999999999991"), ("0.5", "1")], []),  # 1e-18 above
    ([box(2, 2, 3, 3), box(3, 3, 4, 4)], [(1, 5), (5, 1)], [(0, 0), (0, 1)]),  # shared corner
]


@pytest.mark.parametrize(("obstacles", "path", "pairs"), CASES)
@pytest.mark.parametrize("workspace_check", [True, False])
def test_known_cases_agree(obstacles, path, pairs, workspace_check):
    problem = make_problem(obstacles)
    verdict = assert_engines_agree(problem, make_path(*path), workspace_check)
    assert verdict.colliding_pairs() == pairs


# --- properties ---------------------------------------------------------------------------
@given(problems_and_paths(), st.booleans())
def test_engines_agree_on_random_cases(case, workspace_check):
    problem, path = case
    assert_engines_agree(problem, path, workspace_check)


@given(degenerate_cases(), st.booleans())
def test_engines_agree_on_degenerate_cases(case, workspace_check):
    problem, path = case
    assert_engines_agree(problem, path, workspace_check)


@given(degenerate_cases())
def test_int64_fast_path_and_python_int_fallback_agree(case):
    problem, path = case
    fast = check_path(problem, path, engine="exact")
    with mock.patch.object(exact, "INT64_SAFE", 0):  # every input now takes the object path
        slow = check_path(problem, path, engine="exact")
    assert slow.to_json() == fast.to_json()  # witnesses too: the same exact algorithm


def _shapely_margin(problem, path) -> float:
    """The smallest float distance between the path and anything it could touch degenerately.

    Degenerate contacts of a segment with a convex polygon happen at the polygon's vertices or
    at the segment's endpoints, so a case is clear of them when every waypoint keeps away from
    every boundary and every segment keeps away from every obstacle vertex. (A transversal
    crossing of an edge is robust and stays in; requiring distance from the *boundaries*
    alone would leave shapely only segments that never touch an obstacle at all.)
    """
    from shapely.geometry import LineString
    from shapely.geometry import Point as SPoint
    from shapely.geometry import Polygon as SPolygon

    def shp(poly: Polygon) -> SPolygon:
        return SPolygon([(float(x), float(y)) for x, y in poly.vertices])

    boundaries = [shp(p).exterior for p in (problem.init, problem.goal, problem.workspace,
                                             *problem.obstacles)]
    margin = math.inf
    for w in path:
        pw = SPoint(float(w[0]), float(w[1]))
        margin = min(margin, *(pw.distance(b) for b in boundaries))
    for a, b in segments_of(path):
        seg = (SPoint(float(a[0]), float(a[1])) if a == b else
               LineString([(float(a[0]), float(a[1])), (float(b[0]), float(b[1]))]))
        for o in problem.obstacles:
            margin = min(margin, *(seg.distance(SPoint(float(x), float(y))) for x, y in o.vertices))
    return margin


@given(problems().flatmap(lambda p: st.tuples(st.just(p), paths(p, places=3))))
def test_exact_agrees_with_shapely_away_from_boundaries(case):
    from shapely.geometry import LineString
    from shapely.geometry import Point as SPoint
    from shapely.geometry import Polygon as SPolygon

    problem, path = case
    assume(_shapely_margin(problem, path) > 1e-9)
    verdict = check_path(problem, path, engine="exact")

    def shp(poly: Polygon) -> SPolygon:
        return SPolygon([(float(x), float(y)) for x, y in poly.vertices])

    fpath = [(float(x), float(y)) for x, y in path]
    assert verdict.starts_in_init == shp(problem.init).intersects(SPoint(fpath[0]))
    assert verdict.ends_in_goal == shp(problem.goal).intersects(SPoint(fpath[-1]))
    ws = shp(problem.workspace)
    assert verdict.outside_workspace == tuple(
        i for i, p in enumerate(fpath) if not ws.intersects(SPoint(p)))
    pairs = []
    for s, (a, b) in enumerate(segments_of(path)):
        geom = (SPoint(float(a[0]), float(a[1])) if a == b else
                LineString([(float(a[0]), float(a[1])), (float(b[0]), float(b[1]))]))
        pairs += [(s, o) for o, obs in enumerate(problem.obstacles) if shp(obs).intersects(geom)]
    assert verdict.colliding_pairs() == pairs


@given(degenerate_cases(), decimals(-1000, 1000, 6), decimals(-1000, 1000, 6))
def test_translating_by_a_decimal_vector_keeps_the_verdict(case, dx, dy):
    problem, path = case
    moved = map_problem(problem, lambda p: (p[0] + dx, p[1] + dy))
    before = check_path(problem, path)
    after = check_path(moved, [(x + dx, y + dy) for x, y in path])
    assert shape_of(after) == shape_of(before)
    assert after.prefix == tuple((x + dx, y + dy) for x, y in before.prefix)


@given(degenerate_cases(), st.integers(-6, 6))
def test_scaling_by_a_power_of_ten_keeps_the_verdict(case, k):
    problem, path = case
    f = Fraction(10) ** k
    moved = map_problem(problem, lambda p: (p[0] * f, p[1] * f))
    before = check_path(problem, path)
    after = check_path(moved, [(x * f, y * f) for x, y in path])
    assert shape_of(after) == shape_of(before)


@given(degenerate_cases(), st.data())
def test_inserting_an_interior_point_never_changes_collision_freeness(case, data):
    problem, path = case
    assume(len(path) >= 2)
    s = data.draw(st.integers(0, len(path) - 2))
    t = data.draw(st.sampled_from([Fraction(1, 2), Fraction(1, 10), Fraction(9, 10),
                                   Fraction(1, 1000), Fraction(333, 1000)]))
    a, b = path[s], path[s + 1]
    mid = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    longer = (*path[:s + 1], mid, *path[s + 1:])
    before, after = check_path(problem, path), check_path(problem, longer)
    assert bool(before.collisions) == bool(after.collisions)

    def hit(verdict, segment):
        return {h.obstacle for c in verdict.collisions if c.segment == segment for h in c.hits}

    # Segment s is the union of its two halves; the others just shift by one.
    assert hit(before, s) == hit(after, s) | hit(after, s + 1)
    for other in range(len(path) - 1):
        if other != s:
            assert hit(before, other) == hit(after, other + (other > s))


@given(problems(max_obstacles=4), st.data())
def test_a_segment_through_an_obstacle_interior_point_collides(problem, data):
    assume(problem.obstacles)
    o = data.draw(st.integers(0, len(problem.obstacles) - 1))
    c = problem.obstacles[o].centroid()  # strictly inside (non-zero area)
    a = data.draw(st.tuples(decimals(-8, 28, 2), decimals(-8, 28, 2)))
    b = (2 * c[0] - a[0], 2 * c[1] - a[1])  # so that c is the midpoint of [a, b]
    for verdict in check_every_way(problem, [a, b]):
        assert (0, o) in verdict.colliding_pairs()


@given(degenerate_cases(), st.booleans())
def test_reversing_the_path_and_swapping_start_and_goal_keeps_validity(case, workspace_check):
    problem, path = case
    before = check_path(problem, path, workspace_check=workspace_check)
    after = check_path(swap_start_and_goal(problem), path[::-1], workspace_check=workspace_check)
    assert after.valid == before.valid
    assert (after.starts_in_init, after.ends_in_goal) == (before.ends_in_goal,
                                                          before.starts_in_init)
    last = before.n_segments - 1
    assert sorted((last - s, o) for s, o in before.colliding_pairs()) == after.colliding_pairs()
