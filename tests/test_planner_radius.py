"""The oracle for a disc robot (issue 31): grown obstacles, a shrunk workspace, and paths that
the exact radius checker accepts. Edge cases, known answers, then properties."""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from shapes import box, make_problem
from strategies import convex_polygons, decimals, problems

from benchmark.checker import check_path
from benchmark.errors import PlannerError
from benchmark.geometry.polygon import Polygon, contains_point
from benchmark.inflation import contains_grown, grow, inside_shrunk, shrink
from benchmark.planner import difficulty_record, solve
from benchmark.problems.suites import load_suite

F = Fraction


def float_distance_to_polygon(p, polygon: Polygon) -> float:
    """|p - polygon| in floats (0 inside): only for tightness bounds, never a verdict."""
    if contains_point(polygon, p):
        return 0.0
    best = math.inf
    vs = [(float(x), float(y)) for x, y in polygon.vertices]
    px, py = float(p[0]), float(p[1])
    for i, (ax, ay) in enumerate(vs):
        bx, by = vs[(i + 1) % len(vs)]
        dx, dy = bx - ax, by - ay
        t = max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy)))
        best = min(best, math.hypot(px - ax - t * dx, py - ay - t * dy))
    return best


# --- edge cases ---------------------------------------------------------------------------

def test_a_gap_of_exactly_two_radii_is_closed():
    # Two walls 1 apart leave a gap a disc of 0.5 can only touch both sides of.
    walls = [box(-10, 2, 2, 3), box(3, 2, 10, 3)]
    problem = make_problem(walls, init=box(2, 0, 3, 1), goal=box(2, 4, 3, 5))
    assert solve(replace(problem, radius=F("0.49"))).path
    with pytest.raises(PlannerError, match="radius 0.5"):
        solve(replace(problem, radius=F("0.5")))


def test_a_disc_that_cannot_fit_the_workspace_is_a_clear_error():
    problem = make_problem([], workspace=box(-1, -1, 6, 6))
    with pytest.raises(PlannerError, match="does not fit in the workspace"):
        solve(replace(problem, radius=F(4)))


def test_without_the_workspace_check_the_workspace_is_not_shrunk():
    problem = make_problem([], workspace=box(-1, -1, 6, 6))
    solution = solve(replace(problem, radius=F(4)), workspace_check=False)
    assert check_path(replace(problem, radius=F(4)), solution.path, workspace_check=False).valid


def test_the_difficulty_record_names_the_radius_only_for_a_disc():
    problem = load_suite("handcrafted")[1]
    assert "radius" not in difficulty_record(solve(problem))
    assert difficulty_record(solve(replace(problem, radius=F("0.25"))))["radius"] == "0.25"


def test_a_radius_zero_problem_plans_as_before():
    problem = load_suite("handcrafted")[2]
    assert solve(replace(problem, radius=F(0))) == solve(problem)


# --- known answers ------------------------------------------------------------------------

# The largest radius of (0.1, 0.25, 0.5, 1) the oracle solves, per handcrafted problem
# (measured 2026-12-22; each failure above it is a gap no wider than 2r, see docs/problems.md).
LARGEST = {"box-boundary": "1", "easy": "1", "wall": "0.5", "box": "0.25", "canyon": "0.25",
           "diagonal-wall": "0.25", "curve": "0.5", "spiral": "0.25", "maze": "0.25",
           "scots": "0.25"}
NEXT = {"0.1": "0.25", "0.25": "0.5", "0.5": "1"}


@pytest.mark.parametrize("pid", sorted(LARGEST))
def test_handcrafted_largest_solved_radius(pid):
    problem = next(p for p in load_suite("handcrafted") if p.id == pid)
    r = LARGEST[pid]
    disc = replace(problem, radius=F(r))
    solution = solve(disc)
    assert check_path(disc, solution.path).valid and check_path(disc, solution.fewest_path).valid
    assert solution.length >= solve(problem).length - 0.2  # a body never makes it much shorter
    if r in NEXT:
        with pytest.raises(PlannerError):
            solve(replace(problem, radius=F(NEXT[r])))


# --- properties ---------------------------------------------------------------------------

radii = st.sampled_from([F("0.1"), F("0.25"), F("0.5"), F(1), F("0.037")])


@given(convex_polygons(0, 20, 6, places=2), radii)
def test_grown_polygon_is_certified_and_tight(vertices, radius):
    polygon = Polygon.from_vertices(vertices)
    grown = grow(polygon, radius)
    assert contains_grown(grown, polygon, radius)
    # Tight: every vertex of the grown polygon is within r / cos 15° (the bevels' tangents)
    # plus 0.01 (the margin and the grid rounding) of the obstacle, sharp corners included.
    for v in grown.vertices:
        assert float_distance_to_polygon(v, polygon) <= float(radius) / math.cos(
            math.pi / 12) + 0.01


@given(convex_polygons(0, 20, 6, places=2), radii, st.floats(0, 2 * math.pi),
       st.floats(0, 1))
def test_every_point_within_r_of_the_obstacle_is_in_the_grown_polygon(vertices, radius, angle,
                                                                       along):
    polygon = Polygon.from_vertices(vertices)
    grown = grow(polygon, radius)
    vs = polygon.vertices
    a, b = vs[0], vs[1]
    on_edge = (a[0] + F(along) * (b[0] - a[0]), a[1] + F(along) * (b[1] - a[1]))
    # A point at distance <= r of the edge point, with a rational direction of norm <= 1.
    cx, cy = F(math.cos(angle)).limit_denominator(1000), F(math.sin(angle)).limit_denominator(1000)
    norm_sq = cx * cx + cy * cy
    assume(norm_sq <= 1)
    p = (on_edge[0] + radius * cx, on_edge[1] + radius * cy)
    assert contains_point(grown, p)


@given(decimals(2, 8, 1), decimals(2, 8, 1), radii)
def test_shrunk_workspace_keeps_every_disc_inside(w, h, radius):
    workspace = Polygon.from_vertices(box(0, 0, w, h))
    shrunk = shrink(workspace, radius)
    if shrunk is None:
        assert 2 * radius >= min(w, h) - F(1, 10)  # nothing of useful size would be left
        return
    assert inside_shrunk(shrunk, workspace, radius)
    x0, x1, y0, y1 = shrunk.bounds()
    assert x0 <= radius + F(1, 50) and x1 >= w - radius - F(1, 50)


@given(problems(max_obstacles=3), radii)
def test_every_oracle_path_passes_the_exact_radius_check(problem, radius):
    disc = replace(problem, radius=radius)
    try:
        solution = solve(disc)
    except PlannerError as exc:
        # The planner never claims a path exists; but a path it found that fails the exact
        # radius check is reported as an internal error, which must never happen.
        assert "internal error" not in str(exc), exc
        return
    assert check_path(disc, solution.path).valid
    assert check_path(disc, solution.fewest_path).valid
    assert check_path(disc, solution.path, engine="z3").valid


# --- the shipped disc suites ----------------------------------------------------------------

def test_the_disc_suites_regenerate_byte_for_byte():
    from benchmark.problems.disc_suites import handcrafted_r, random_r
    from benchmark.problems.io import dump_problem
    from benchmark.problems.suites import DATA_DIR, suite_ids

    for suite, built in (("handcrafted-r", handcrafted_r(load_suite("handcrafted"))),
                         ("random-r", random_r())):
        assert [p.id for p in built] == suite_ids(suite)
        for p in built:
            shipped = (DATA_DIR / suite / f"{p.id}.json").read_text(encoding="utf-8")
            assert shipped == dump_problem(p), (p.id, "rerun tools/generate_disc_suites.py")


@pytest.mark.parametrize("suite", ["handcrafted-r", "random-r"])
def test_every_disc_certificate_is_valid_at_its_radius_in_both_engines(suite):
    problems = load_suite(suite)
    assert len(problems) == (10 if suite == "handcrafted-r" else 100)
    radii = {p.radius for p in problems}
    assert radii <= {F("0.1"), F("0.25"), F("0.5"), F(1)}
    if suite == "random-r":
        assert len(radii) == 4 and all(
            sum(p.n_obstacles == k for p in problems) == 20 for k in range(1, 6))
    for p in problems:
        path = [tuple(F(c) for c in w) for w in p.difficulty["certificate"]]
        assert check_path(p, path).valid, p.id
        if suite == "handcrafted-r":
            assert check_path(p, path, engine="z3").valid, p.id
