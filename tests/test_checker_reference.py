"""Both engines against an independent reference checker (tests/reference_checker.py), field
by field: valid, start, goal, n_segments, every colliding (segment, obstacle) pair,
first_collision, outside_workspace, the correct prefix, and each witness on its segment and in
its obstacle.

The reference shares no code with benchmark/checker/ or benchmark/geometry/ (it reads the raw
vertex lists, in the orientation they were written), so a bug in code both engines share (the
verdict policy, the prefix, first_collision, clockwise re-orientation, padded polygon groups)
makes them disagree with it. Reads: edge cases, known answers, then properties.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from engines import check_every_way
from hypothesis import given
from hypothesis import strategies as st
from reference_checker import (
    Spec,
    assert_matches_reference,
    in_convex,
    reference_check,
    segment_meets_polygon,
    segments_meet,
)
from shapes import box, make_path, point
from strategies import reference_cases

from benchmark.checker import check_path, exact
from benchmark.problems.io import problem_from_dict


def build(init, goal, obstacles, workspace=None):  # type: ignore[no-untyped-def]
    """(spec, problem) from vertex literals, kept in the order written."""
    workspace = workspace or box(-20, -20, 20, 20)
    exact_lists = [[point(x, y) for x, y in poly] for poly in (init, goal, workspace, *obstacles)]
    spec = Spec(tuple(exact_lists[0]), tuple(exact_lists[1]), tuple(exact_lists[2]),
                tuple(tuple(o) for o in exact_lists[3:]))
    data = {"schema_version": 1, "id": "ref", "suite": "random", "name": "ref",
            "init": [list(v) for v in exact_lists[0]], "goal": [list(v) for v in exact_lists[1]],
            "workspace": [list(v) for v in exact_lists[2]],
            "obstacles": [[list(v) for v in o] for o in exact_lists[3:]]}
    return spec, problem_from_dict(data, "<reference>")


def check_all(spec, problem, path, workspace_check=True):  # type: ignore[no-untyped-def]
    refs = [assert_matches_reference(spec, path, verdict, workspace_check)
            for verdict in check_every_way(problem, path, workspace_check)]
    return refs[0]


def regular_polygon(n: int, cx: int, cy: int, r: int) -> list[tuple[Fraction, Fraction]]:
    """A convex n-gon with exact decimal vertices: rational points near a circle (the
    parametrisation ((1 - t^2), 2t) / (1 + t^2) with decimal t), in angle order."""
    pts = []
    for k in range(n):
        # Spread t over (-1, 1] and its reciprocal side: angles over the whole circle.
        t = Fraction(2 * k - n + 1, n)
        x, y = (1 - t * t) / (1 + t * t), 2 * t / (1 + t * t)
        pts.append((cx + r * x, cy + r * y))
    left = [(2 * cx - x, y) for x, y in reversed(pts[1:-1])]  # the mirror half closes it
    return [(round(x, 6), round(y, 6)) for x, y in pts + left]


# --- edge cases -----------------------------------------------------------------------------


def test_the_reference_predicates_on_named_cases():
    sq = [point(0, 0), point(0, 2), point(2, 2), point(2, 0)]  # clockwise on purpose
    assert in_convex(sq, point(0, 1)) and in_convex(sq, point(2, 2))
    assert not in_convex(sq, point(3, 1))
    assert segments_meet(point(0, 0), point(2, 0), point(1, 0), point(3, 0))  # overlap
    assert not segments_meet(point(0, 0), point(1, 0), point(2, 0), point(3, 0))  # collinear gap
    assert segments_meet(point(0, 0), point(0, 0), point(-1, 0), point(1, 0))  # a point on it
    assert not segments_meet(point(0, 0), point(1, 0), point(2, 0), point(2, 1))


@pytest.mark.parametrize("n", [9, 12, 16, 20])
def test_a_polygon_with_more_than_eight_vertices_is_checked_on_every_edge(n):
    """The exact engine pads polygons into groups of 8 edges; a polygon of 9 or more takes
    the general path. A segment that only the last edges can see must still collide."""
    obstacle = regular_polygon(n, 0, 0, 5)
    assert len(obstacle) > 8
    spec, problem = build(box(-15, -15, -14, -14), box(14, 14, 15, 15), [obstacle])
    assert exact.compile_problem(problem).obstacles.width > 8
    # Touch each vertex from outside, and pass just beside each: the answer is known.
    for i, v in enumerate(spec.obstacles[0]):
        out = (v[0] * 2, v[1] * 2)  # radially outwards (the centre is the origin)
        touch = check_all(spec, problem, [out, v])
        assert touch.pairs == ((0, 0),), (n, i)
        miss = check_all(spec, problem, [out, ((v[0] * 11) / 10, (v[1] * 11) / 10)])
        assert miss.pairs == (), (n, i)


def test_a_clockwise_obstacle_is_the_same_obstacle():
    ccw = box(2, 2, 3, 3)
    cw = list(reversed(ccw))
    for vertices in (ccw, cw):
        spec, problem = build(box(0, 0, 1, 1), box(4, 4, 5, 5), [vertices])
        assert check_all(spec, problem, make_path(("0.5", "0.5"), ("4.5", "4.5"))).pairs == ((0, 0),)
        assert check_all(spec, problem, make_path(("0.5", "0.5"), (4, 1))).pairs == ()


def test_collinear_vertices_do_not_open_a_gap():
    # A square written with a vertex in the middle of each side.
    square = [(2, 2), ("2.5", 2), (3, 2), (3, "2.5"), (3, 3), ("2.5", 3), (2, 3), (2, "2.5")]
    spec, problem = build(box(0, 0, 1, 1), box(4, 4, 5, 5), [square])
    # Touching the side exactly at the collinear vertex, and sliding along a side.
    assert check_all(spec, problem, make_path(("2.5", 1), ("2.5", 2))).pairs == ((0, 0),)
    assert check_all(spec, problem, make_path((1, 2), (4, 2))).pairs == ((0, 0),)
    assert check_all(spec, problem, make_path((1, "1.9"), (4, "1.9"))).pairs == ()


# --- known answers: every field, on invalid paths ---------------------------------------------

KNOWN = [
    # (path, starts, ends, pairs, first_collision, outside, prefix length)
    ([("0.5", "0.5"), ("4.5", "4.5")], True, True, ((0, 0),), 0, (), 1),
    ([("0.5", "0.5"), (1, 4), ("4.5", "4.5")], True, True, (), None, (), 3),  # valid
    ([("0.5", "0.5"), (1, 4), (3, 3), ("4.5", "4.5")], True, True, ((1, 0), (2, 0)), 1, (), 2),
    # Out of the workspace and back above the obstacle (at x = 2 the line is at y = 4.17).
    ([("0.5", "0.5"), (-30, 0), ("4.5", "4.5")], True, True, (), None, (1,), 1),
    # Out of the workspace, then back through the obstacle.
    ([("0.5", "0.5"), (30, 0), (1, 4), ("2.5", "2.5")], True, False, ((2, 0),), 2, (1,), 1),
    ([(2, 2), ("4.5", "4.5")], False, True, ((0, 0),), 0, (), 0),  # starts on the obstacle
    ([(1, 1), (1, 4), (5, 5)], True, True, (), None, (), 3),  # on the sets' boundaries
    ([("0.5", "0.5")], True, False, (), None, (), 1),  # one waypoint: one zero-length segment
    ([("2.5", "2.5")], False, False, ((0, 0),), 0, (), 0),
    ([("0.5", "0.5"), (1, 4), (1, 4), ("4.5", "4.5")], True, True, (), None, (), 4),  # repeat
]


@pytest.mark.parametrize(("path", "starts", "ends", "pairs", "first", "outside", "prefix"), KNOWN)
def test_every_verdict_field_on_known_paths(engine, path, starts, ends, pairs, first, outside,
                                            prefix):
    spec, problem = build(box(0, 0, 1, 1), box(4, 4, 5, 5), [box(2, 2, 3, 3)])
    p = make_path(*path)
    v = check_path(problem, p, engine=engine)
    assert (v.starts_in_init, v.ends_in_goal, tuple(v.colliding_pairs()), v.first_collision,
            v.outside_workspace, v.prefix) == (starts, ends, pairs, first, outside, p[:prefix])
    assert v.valid == (starts and ends and not pairs and not outside)
    assert v.n_segments == max(1, len(p) - 1)
    assert_matches_reference(spec, p, v, True)


def test_the_prefix_stops_at_a_waypoint_outside_the_workspace_only_when_it_is_checked():
    spec, problem = build(box(0, 0, 1, 1), box(4, 4, 5, 5), [], workspace=box(-2, -2, 6, 6))
    path = make_path(("0.5", "0.5"), (0, 8), ("4.5", "4.5"))
    checked, unchecked = check_all(spec, problem, path), check_all(spec, problem, path, False)
    assert checked.prefix == path[:1] and checked.outside_workspace == (1,)
    assert unchecked.prefix == path and unchecked.valid


# --- properties -----------------------------------------------------------------------------


@given(reference_cases(), st.booleans())
def test_both_engines_match_the_reference_on_every_field(case, workspace_check):
    spec, problem, path = case
    for verdict in check_every_way(problem, path, workspace_check):
        assert_matches_reference(spec, path, verdict, workspace_check)


@given(reference_cases(max_obstacles=3, max_vertices=8), st.booleans(),
       st.sampled_from([Fraction(1, 10), Fraction(1, 4), Fraction(1, 2), Fraction(1),
                        Fraction(3, 100)]))
def test_both_engines_match_the_reference_for_a_disc_robot(case, workspace_check, radius):
    """Issue 31: the radius verdict of both engines, field by field, against the reference's
    own textbook distances (no shared code, no vertex-candidate shortcut). When the problem has
    an obstacle, one waypoint is put exactly r to the right of its rightmost vertex (the
    obstacle lies left of that vertex), so the cases include exact touches."""
    from engines import ENGINES

    spec, problem, path = case
    if problem.obstacles:
        o = len(path) % len(problem.obstacles)
        vx, vy = max(problem.obstacles[o].vertices)
        k = len(path) // 2
        path = (*path[:k], (vx + radius, vy), *path[k + 1:])
    for engine in ENGINES:
        verdict = check_path(problem, path, engine=engine, workspace_check=workspace_check,
                             radius=radius)
        assert_matches_reference(spec, path, verdict, workspace_check, radius)


@given(reference_cases(max_obstacles=2, max_vertices=18), st.booleans())
def test_the_reference_agrees_on_wide_polygons(case, workspace_check):
    spec, problem, path = case
    ref = reference_check(spec, path, workspace_check)
    verdict = check_path(problem, path, workspace_check=workspace_check)
    assert tuple(verdict.colliding_pairs()) == ref.pairs


@given(reference_cases(max_obstacles=4), st.sampled_from([np.int64, object]))
def test_the_planners_collision_matrix_matches_the_reference(case, dtype):
    """`exact.collision_matrix`, which the oracle planner builds its graph with, on the same
    segments: every (segment, polygon) cell as the reference sees it, in both integer types."""
    spec, problem, path = case
    segments = [(path[0], path[0])] if len(path) == 1 else list(zip(path, path[1:], strict=False))
    cp = exact.compile_problem(problem)
    scale = math.lcm(cp.lcm, *(c.denominator for p in path for c in p))

    def ints(values):  # type: ignore[no-untyped-def]
        return np.array([int(v * scale) for v in values], dtype=dtype)

    ax, ay = ints([a[0] for a, _ in segments]), ints([a[1] for a, _ in segments])
    bx, by = ints([b[0] for _, b in segments]), ints([b[1] for _, b in segments])
    for compiled, polygons in ((cp.obstacles, spec.obstacles),
                               (cp.regions, (spec.init, spec.goal, spec.workspace))):
        vx, vy = compiled.scaled(scale, dtype)
        matrix = exact.collision_matrix(compiled, ax, ay, bx, by, vx, vy)
        assert matrix.shape == (len(segments), len(polygons))
        for s, (a, b) in enumerate(segments):
            for j, poly in enumerate(polygons):
                assert bool(matrix[s, j]) == segment_meets_polygon(a, b, poly), (s, j)
