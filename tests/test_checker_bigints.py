"""Exact verdicts where numpy, left to infer a dtype, would not be exact.

numpy 2.4 reads a list of Python ints given no dtype one int at a time, as int64 when it lies in
[-2**63, 2**63), as uint64 in [2**63, 2**64) and as object otherwise, and gives the array the
promotion of them all: int64 alone is int64, uint64 alone uint64, int64 with uint64 float64
(53 bits: not exact) and anything with object object (`test_numpy_infers_these_dtypes`). So a
matrix whose entries reach [2**63, 2**64), none beyond and none below -2**63, comes out float64
when it also holds a small int (an (E, V) matrix always does) and uint64, which wraps on
subtraction, when it holds nothing else; and an int64 array wraps on overflow. The exact engine
therefore passes its dtype (int64 below INT64_SAFE, object from there) to every array it builds
from Python ints; these tests fail when any of them is left to infer it.

The cases put a problem's scaled coordinates (coordinate x scale, the lcm of every denominator
of the problem and the path) or its edge products in each range: just above INT64_SAFE, near
2**62 (differences past 2**63), in [2**63, 2**64) (the vertices, or the edge products
x*y' - y*x') and beyond 2**64, on hand-built problems and on the shipped rand-k1-06. Each path
touches the obstacles at their vertices, along their edges and from outside onto their edges,
passes one unit (1/scale) beside each vertex, or puts waypoints on the boundaries of the start
set, goal and workspace. Every numpy routine of the checker sees them: `path_facts` (through
`CompiledProblem.fused` and `CompiledPolygons.homogeneous`, for obstacles and regions) and
`collision_matrix` on the arrays of `CompiledPolygons.scaled` (the planner's edge test), and every
answer must equal the independent reference checker's. Reads: numpy's behaviour, the cases,
named cases, the int64 bound, known answers, then a property.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_checker import Spec, assert_matches_reference, segment_meets_polygon
from shapes import exact as dec
from test_checker_reference import build

from benchmark.checker import check_path, exact
from benchmark.problems.model import Problem
from benchmark.problems.suites import get_problem

F = Fraction
Pt = tuple[Fraction, Fraction]
TWO63, TWO64 = 1 << 63, 1 << 64


# --- numpy's behaviour, which the engine's dtype arguments guard against -----------------------


@pytest.mark.parametrize(("values", "dtype"), [
    ([0, TWO63 - 1, -TWO63], np.int64),
    ([TWO63, TWO64 - 1], np.uint64),  # all in [2**63, 2**64): unsigned
    ([TWO63, 1], np.float64),  # int64 with uint64: float64
    ([[TWO63 + 1, 5], [1, 1]], np.float64),  # nested lists alike (an (E, V) matrix)
    ([-1, TWO64 - 1], np.float64),
    ([TWO64, 1], object),  # from 2**64 (or below -2**63): exact Python ints
    ([-TWO63 - 1, TWO63], object),
])
def test_numpy_infers_these_dtypes(values, dtype):
    """What tools/mutation_equivalents.txt's numpy reasons rest on: given no dtype, numpy keeps
    Python ints exact only when they all lie in [-2**63, 2**63) or one lies beyond it and
    [2**63, 2**64)."""
    assert np.array(values).dtype == dtype


def test_those_dtypes_are_not_exact():
    assert int(np.array([TWO63 + 1, 1])[0]) != TWO63 + 1  # float64 rounds
    assert (np.array([TWO63]) - np.array([TWO63 + 1])).tolist() == [TWO64 - 1]  # uint64 wraps
    assert (np.array([1 << 40]) * np.array([1 << 40])).tolist() == [0]  # int64 wraps
    # Python ints in an object array times a float64 array: Python floats, rounded.
    assert (np.array([3], dtype=object) @ np.array([[float(TWO63 + 1)]]))[0] != 3 * (TWO63 + 1)
    # ... and times an int64 array: exact Python ints (so an int64 E or V under object W is fine).
    assert (np.array([TWO64], dtype=object) @ np.array([[3]])).tolist() == [3 * TWO64]


# --- building the cases ------------------------------------------------------------------------


def cross(o: Pt, a: Pt, b: Pt) -> Fraction:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def ccw(vertices: list[Pt]) -> list[Pt]:
    origin = (F(0), F(0))
    area = sum(cross(origin, vertices[i - 1], vertices[i]) for i in range(len(vertices)))
    return vertices if area > 0 else vertices[::-1]


def on_edge(p: Pt, q: Pt, t: Fraction) -> Pt:
    return (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))


def steps(polygon: list[Pt], scale: int) -> int:
    """T such that p + (m / T)(q - p), for any edge p -> q and integer m, is a multiple of
    1/scale (when the vertices are): scale over the lcm of the edges' denominators."""
    den = math.lcm(*(c.denominator for i, p in enumerate(polygon)
                     for c in (p[0] - polygon[i - 1][0], p[1] - polygon[i - 1][1])))
    assert scale % den == 0
    return scale // den


def vertex_touches(polygon: list[Pt], scale: int, shift: int = 0) -> list[Pt]:
    """Per vertex v, a segment with midpoint v on a line that supports the polygon at v only
    (parallel to the chord of v's neighbours, turned a little). With `shift`, the segment is
    moved that many units of 1/scale away from the polygon: a near miss."""
    poly = ccw(polygon)
    t, unit = steps(poly, scale), F(1, scale)
    out: list[Pt] = []
    for i, v in enumerate(poly):
        p, q = poly[i - 1], poly[(i + 1) % len(poly)]
        f = F(t * 1234567 // 10**7 + i, t)
        d = ((q[0] - p[0]) * f + 7 * unit, (q[1] - p[1]) * f - 3 * unit)
        sides = [cross(v, (v[0] + d[0], v[1] + d[1]), u) for u in poly if u != v]
        assert all(c > 0 for c in sides) or all(c < 0 for c in sides), "not a supporting line"
        o = (F(0), F(0))
        if shift:  # the first unit step that moves the line away from the polygon
            o = next((x * shift, y * shift) for x, y in ((unit, 0), (-unit, 0), (0, unit),
                                                         (0, -unit))
                     if (d[0] * y - d[1] * x) * sides[0] < 0)
        out += [(v[0] + d[0] + o[0], v[1] + d[1] + o[1]), (v[0] - d[0] + o[0], v[1] - d[1] + o[1])]
    return out


def edge_touches(polygon: list[Pt], scale: int, per_edge: int = 3) -> list[Pt]:
    """Per edge, `per_edge` segments from outside (just beyond that edge only) onto a point of
    the edge, then one along the edge's line over the whole edge and past both ends."""
    poly = ccw(polygon)
    t = steps(poly, scale)
    out: list[Pt] = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        for m in range(per_edge):
            b = on_edge(p, q, F(t * (m + 1) // (per_edge + 1) + 7 * i + m, t))
            g = F(t // 50 + 11 * i + m, t)  # outward, about 2% of the edge's length
            out += [(b[0] + (q[1] - p[1]) * g, b[1] - (q[0] - p[0]) * g), b]
        out += [on_edge(p, q, F(-(t // 7), t)), on_edge(p, q, 1 + F(t // 9, t))]
    return out


def boundary_points(polygon: list[Pt], scale: int, per_edge: int = 3) -> list[Pt]:
    """`per_edge` points exactly on each edge of the polygon."""
    t = steps(polygon, scale)
    return [on_edge(p, polygon[(i + 1) % len(polygon)],
                    F(t * (m + 1) // (per_edge + 1) + 13 * i + m, t))
            for i, p in enumerate(polygon) for m in range(per_edge)]


KINDS = ["vertex touches", "near misses", "edge touches", "region boundaries"]


class Case:
    """A problem and its spec, the scale of its paths, and what lands in which range (`where`:
    "V" the obstacles' vertices in [2**63, 2**64); "E" their edge products there, the other
    entries of E within [-2**63, 2**63); "E regions" the same for the start set, goal and
    workspace; "diff" vertices within int64 whose differences are not; "above" just above
    INT64_SAFE; "beyond" every vertex beyond 2**64)."""

    def __init__(self, name: str, scale: int, spec: Spec, problem: Problem, where: set[str],
                 dense: bool = False):
        self.name, self.scale, self.spec, self.problem, self.where = (name, scale, spec,
                                                                       problem, where)
        # Where float64 would round the edge products ("E"), a boundary point's sign comes out
        # wrong only now and then: many points on the obstacles' and the workspace's edges.
        self.per_edge = 12 if dense else 3

    @classmethod
    def built(cls, name: str, k: int, init, goal, workspace, obstacles, where: set[str],  # type: ignore[no-untyped-def]
              dense: bool = False) -> Case:
        """From vertex literals at scale 10**k, every vertex moved by the same k-place nudge:
        the scaled values are odd, not round numbers that float64 would hold exactly, and the
        edges keep their few-place differences."""
        nx, ny = F(137, 10**k), F(-291, 10**k)

        def moved(polygon):  # type: ignore[no-untyped-def]
            return [(dec(x) + nx, dec(y) + ny) for x, y in polygon]

        spec, problem = build(moved(init), moved(goal), [moved(o) for o in obstacles],
                              workspace=moved(workspace))
        return cls(name, 10**k, spec, problem, where, dense)

    @classmethod
    def shipped(cls, pid: str, scale: int, where: set[str], dense: bool = False) -> Case:
        problem = get_problem(pid)
        spec = Spec(problem.init.vertices, problem.goal.vertices, problem.workspace.vertices,
                    tuple(o.vertices for o in problem.obstacles))
        return cls(f"{pid} at {scale:.0e}", scale, spec, problem, where, dense)

    def path(self, kind: str) -> list[Pt]:
        spec, scale = self.spec, self.scale
        start = boundary_points(list(spec.init), scale, 1)[0]
        end = boundary_points(list(spec.goal), scale, 1)[-1]
        body: list[Pt] = []
        for poly in map(list, spec.obstacles):
            if kind == "vertex touches":
                body += vertex_touches(poly, scale)
            elif kind == "near misses":
                body += vertex_touches(poly, scale, shift=1)
            elif kind == "edge touches":
                body += edge_touches(poly, scale, self.per_edge)
        if kind == "region boundaries":
            body = [*boundary_points(list(spec.init), scale),
                    *boundary_points(list(spec.goal), scale),
                    *boundary_points(list(spec.workspace), scale, 2 * self.per_edge)]
        # A waypoint next to the start with a coordinate of denominator exactly `scale`, so that
        # the path's scale is `scale` whatever the other points' last digits.
        n = start[0] * scale
        e = next(e for e in range(1, 100) if math.gcd(int(n) + e, scale) == 1)
        return [start, (start[0] + F(e, scale), start[1]), *body, end]


def box(x0, y0, x1, y1):  # type: ignore[no-untyped-def]
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


CASES = [
    # Vertices at 1e19..1.8e19: V, and each obstacle's x and y lists, would be uint64 or float64.
    Case.built("vertices in [2^63, 2^64)", 18,
               box(0, 0, 1, 1), box("17.5", "17.5", "18.4", "18.4"), box(-1, -1, "18.44", "18.44"),
               [[("10.123401", "11.000703"), ("14.500901", "10.500307"),
                 ("16.200103", "13.700905"), ("11.300709", "15.900102")],
                [("12.001105", "16.500301"), ("15.900709", "16.200903"),
                 ("13.500307", "17.990105")]],
               {"V"}),
    # Edge products up to 1.4e19 at 10**9, every other entry of E below 2**63 in magnitude: E
    # would be float64, for the obstacle and for the regions. The regions are not boxes: a
    # point on a box's edge cancels exactly even in float64.
    Case.built("edge products in [2^63, 2^64)", 9,
               [("0.100103", "0.100301"), ("0.900701", "0.200105"), ("0.300307", "0.800903")],
               [("3.300105", "3.500307"), ("4.000709", "3.300901"), ("3.900301", "4.000103")],
               [("-0.000307", "0.000105"), ("4.200103", "-0.000709"), ("4.199905", "4.200301"),
                ("0.000503", "4.199707")],
               [[("1.000107", "1.000305"), ("4.100709", "1.300903"), ("1.700301", "3.900105")]],
               {"E", "E regions"}, dense=True),
    # Coordinates near +-2**62 (4.7e18): their differences pass 2**63, so int64 arrays wrap.
    Case.built("coordinates near 2^62", 18,
               box("-4.5", "-4.5", "-4.4", "-4.4"), box("4.4", "4.4", "4.5", "4.5"),
               box("-4.8", "-4.8", "4.8", "4.8"),
               [[("-4.700107", "-4.600305"), ("4.600709", "-4.700903"), ("4.700301", "4.600105"),
                 ("-4.600903", "4.700701")]],
               {"diff"}),
    # Just above INT64_SAFE = 2**30 (1.07e9): the object route's first values.
    Case.built("just above INT64_SAFE", 9,
               box(0, 0, "0.5", "0.5"), box("1.3", "1.3", "1.4", "1.4"), box(-1, -1, "1.5", "1.5"),
               [[("1.070107", "1.070305"), ("1.200709", "1.080903"), ("1.150301", "1.190105")]],
               {"above"}),
    # Beyond 2**64 at 10**20: every array holds Python ints however it is built.
    Case.built("beyond 2^64", 20,
               box(0, 0, 1, 1), box("17.5", "17.5", "18.4", "18.4"), box(-1, -1, "18.44", "18.44"),
               [[("10.123401", "11.000703"), ("14.500901", "10.500307"),
                 ("16.200103", "13.700905"), ("11.300709", "15.900102")]],
               {"beyond"}),
    # The shipped problem of the report: its obstacle's vertices (10.1 to 16.8) at 10**18 lie
    # in [2**63, 2**64); at 4e8 (paths in steps of 0.0000000025) its edge products do.
    Case.shipped("rand-k1-06", 10**18, {"V"}),
    Case.shipped("rand-k1-06", 4 * 10**8, {"E"}, dense=True),
    Case.shipped("rand-k1-06", 10**20, {"beyond"}),
]
IDS = [c.name for c in CASES]


def scale_of(problem: Problem, path: list[Pt]) -> int:
    cp = exact.compile_problem(problem)
    return math.lcm(cp.lcm, *(c.denominator for p in path for c in p))


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_the_cases_land_in_their_ranges(case):
    """Each case's arrays hold the values its name says, at the scale of each of its paths."""
    for kind in KINDS:
        assert scale_of(case.problem, case.path(kind)) == case.scale, kind
    cp = exact.compile_problem(case.problem)
    scale = case.scale
    assert cp.max_abs(scale) >= exact.INT64_SAFE
    e_obs, v_obs = cp.obstacles.homogeneous(scale, object)
    e_reg, _ = cp.regions.homogeneous(scale, object)
    v = v_obs[:2].ravel().tolist()
    for tag, entries in (("E", e_obs.ravel().tolist()), ("E regions", e_reg.ravel().tolist())):
        if tag in case.where:
            assert -TWO63 <= min(entries) and TWO63 <= max(entries) < TWO64, tag
    if "V" in case.where:
        assert TWO63 <= min(v) and max(v) < TWO64
    if "diff" in case.where:
        assert max(map(abs, v)) < TWO63 <= max(v) - min(v)
        assert max(map(abs, v)) > 1 << 62
    if "above" in case.where:
        assert max(map(abs, v)) < 2 * exact.INT64_SAFE
    if "beyond" in case.where:
        assert min(map(abs, v)) >= TWO64


# --- named cases: every verdict field, every matrix cell, equals the reference's ---------------


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_check_path_matches_the_reference(case, kind):
    """`check_path` through both routes of the exact engine: numpy forced (what these cases are
    for) and plain Python integers. (z3 has no numpy; tests/test_checker_reference.py runs it.)"""
    path = case.path(kind)
    for limit in (0, 10**9):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(exact, "SMALL_PATH_WORK", limit)
            verdict = check_path(case.problem, path, engine="exact")
        assert_matches_reference(case.spec, path, verdict, True)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_collision_matrix_matches_the_reference(case, kind):
    """`collision_matrix` on `CompiledPolygons.scaled` arrays as the planner builds them (object
    from INT64_SAFE), for the obstacles and for the three regions, cell by cell."""
    path, scale = case.path(kind), case.scale
    cp = exact.compile_problem(case.problem)
    segments = list(zip(path, path[1:], strict=False))

    def ints(values):  # type: ignore[no-untyped-def]
        return np.array([int(v * scale) for v in values], dtype=object)

    ax, ay = ints([a[0] for a, _ in segments]), ints([a[1] for a, _ in segments])
    bx, by = ints([b[0] for _, b in segments]), ints([b[1] for _, b in segments])
    spec = case.spec
    for compiled, polygons in ((cp.obstacles, spec.obstacles),
                               (cp.regions, (spec.init, spec.goal, spec.workspace))):
        vx, vy = compiled.scaled(scale, object)
        assert vx.dtype == vy.dtype == object
        matrix = exact.collision_matrix(compiled, ax, ay, bx, by, vx, vy)
        want = [[segment_meets_polygon(a, b, poly) for poly in polygons] for a, b in segments]
        assert matrix.tolist() == want


def test_scaled_arrays_are_kept_per_scale_and_dtype():
    """`CompiledPolygons.scaled` caches its arrays by (scale, dtype): asking for another scale
    or dtype of the same polygons gives that one's arrays, not the first ones kept."""
    case = next(c for c in CASES if c.name == "just above INT64_SAFE")  # lcm 10**9
    polygons = exact.compile_problem(case.problem).obstacles
    xs = [v[0] for v in polygons.vertices]
    for scale, dtype in ((10**9, np.int64), (10**18, object), (10**9, object), (10**20, object)):
        vx, _ = polygons.scaled(scale, dtype)
        assert vx.dtype == dtype and vx.tolist() == [int(x * scale) for x in xs]


def test_collision_matrix_of_no_polygons_is_boolean():
    """No polygon: an (n, 0) boolean matrix, as for any other count (`~`, `any` and `&` read it
    as booleans; a float (n, 0) matrix would refuse `~`)."""
    spec, problem = build(box(0, 0, 1, 1), box(4, 4, 5, 5), [])
    cp = exact.compile_problem(problem)
    a = np.array([0, 1]), np.array([0, 1])
    vx, vy = cp.obstacles.scaled(1, np.int64)
    matrix = exact.collision_matrix(cp.obstacles, a[0], a[1], a[0], a[1], vx, vy)
    assert matrix.shape == (2, 0) and matrix.dtype == bool
    assert (~matrix).shape == (2, 0)


# --- the int64 bound: both sides of INT64_SAFE, and the worst products at it -------------------

# 2**30 / 10**9: at scale 10**9 the corners of this square scale to exactly +-2**30.
EDGE = "1.073741824"


def worst_case(biggest: int) -> tuple[Spec, Problem, list[Pt]]:
    """A problem whose obstacle and workspace reach +-biggest/10**9 at the corners, and a path
    through those corners, along the edges and across the diagonals: the int64 expressions
    take their largest magnitudes there."""
    c = F(biggest, 10**9)
    corners = [(-c, -c), (c, -c), (c, c), (-c, c)]
    tri = [(c, -c), (c, c), (-c, c)]
    half = F(1, 2)
    spec, problem = build(box(-c, -c, -half, -half), box(half, half, c, c), [tri],
                          workspace=corners)
    # The second waypoint fixes the scale at 10**9 (2**30 / 10**9 alone reduces to a smaller one).
    path = [(-c, -c), (F(1, 10**9), F(0)), (c, -c), (-c, c), (c, c), (-c, -c), (c, c), (c, -c),
            (-c, c)]
    return spec, problem, path


@pytest.mark.parametrize("biggest", [exact.INT64_SAFE - 1, exact.INT64_SAFE])
def test_both_sides_of_the_int64_bound_are_exact(engine, biggest):
    spec, problem, path = worst_case(biggest)
    assert scale_of(problem, path) == 10**9
    assert_matches_reference(spec, path, check_path(problem, path, engine=engine), True)


def test_the_int64_route_would_still_be_exact_at_the_bound(monkeypatch):
    """Why `biggest <= INT64_SAFE` (a mutant of `<`) changes no verdict: at |x| <= 2**30 each
    of a dot product's three terms is at most 2**61 in magnitude, each partial sum at most
    3 * 2**61 < 2**63, and the dot product itself, a cross product of two vectors in a square of
    side 2**31, at most 2**62. Here the int64 route runs at exactly 2**30 on a case that reaches
    2**62, and matches the reference."""
    spec, problem, path = worst_case(exact.INT64_SAFE)
    cp = exact.compile_problem(problem)
    e, _ = cp.fused(10**9, object)
    w = np.array([[int(x * 10**9), int(y * 10**9), 1] for x, y in path], dtype=object)
    assert max(abs(x) for x in (w @ e).ravel().tolist()) == 2**62  # the largest there can be
    monkeypatch.setattr(exact, "INT64_SAFE", exact.INT64_SAFE + 1)
    monkeypatch.setattr(exact, "SMALL_PATH_WORK", 0)
    exact._CACHE.clear()
    assert_matches_reference(spec, path, check_path(problem, path, engine="exact"), True)
    cp = exact.compile_problem(problem)
    assert [key[1] for key in cp._fused] == [np.int64]
    exact._CACHE.clear()


def test_the_object_route_is_exact_below_the_bound(monkeypatch):
    """Why forcing object arrays (a mutant of the dtype choice) changes no verdict: Python ints
    are exact at any size, so the object route gives the int64 route's answers, only slower."""
    spec, problem, path = worst_case(exact.INT64_SAFE - 1)
    monkeypatch.setattr(exact, "INT64_SAFE", 0)
    monkeypatch.setattr(exact, "SMALL_PATH_WORK", 0)
    exact._CACHE.clear()
    assert_matches_reference(spec, path, check_path(problem, path, engine="exact"), True)
    assert [key[1] for key in exact.compile_problem(problem)._fused] == [object]
    exact._CACHE.clear()


# --- known answers on rand-k1-06 ---------------------------------------------------------------


def _rand_k1_06_touch(scale: int, shift: int) -> list[Pt]:
    """Start (1, 1), then a segment through the obstacle's vertex (12, 10.1) on a supporting
    line (moved `shift` units of 1/scale away from it), then the goal's (19, 19): only the
    middle segment can meet the obstacle, and it does exactly when shift is 0."""
    v = (F(12), F("10.1"))
    # Half the chord (4.4, -1.4) of v's neighbours, turned by (7, -3) units: an odd last digit.
    d = (F("2.2") + F(7, scale), F("-0.7") - F(3, scale))
    o = (F(0), F(-shift, scale))  # down: away from the obstacle
    return [(F(1), F(1)), (v[0] + d[0] + o[0], v[1] + d[1] + o[1]),
            (v[0] - d[0] + o[0], v[1] - d[1] + o[1]), (F(19), F(19))]


@pytest.mark.parametrize("scale", [10**9, 4 * 10**8, 10**18, 10**20])
def test_rand_k1_06_vertex_touch_and_near_miss_known_answers(engine, scale):
    problem = get_problem("rand-k1-06")
    touch, miss = _rand_k1_06_touch(scale, 0), _rand_k1_06_touch(scale, 1)
    assert scale_of(problem, touch) == scale_of(problem, miss) == scale
    v = check_path(problem, touch, engine=engine)
    assert (v.valid, tuple(v.colliding_pairs()), v.first_collision, len(v.prefix)) == (
        False, ((1, 0),), 1, 2)
    assert v.collisions[0].hits[0].witness == (12, F("10.1"))
    v = check_path(problem, miss, engine=engine)
    assert (v.valid, tuple(v.colliding_pairs()), len(v.prefix)) == (True, (), 4)


# --- a property: long paths on rand-k1-06, the engine's default route ---------------------------


@settings(max_examples=20)
@given(st.sampled_from([4 * 10**8, 10**9, 10**17, 10**18, 10**19, 10**20]),
       st.sampled_from(["vertex touches", "near misses", "edge touches"]),
       st.integers(1, 10**6))
def test_long_many_decimal_paths_on_rand_k1_06_match_the_reference(scale, kind, seed):
    """Long paths (n x edges per point past SMALL_PATH_WORK, so the default route is numpy) of
    touches and near misses at scales that put its numbers in each range: the case's own, then
    copies moved by `seed` (and more) units of 1/scale, which cross, touch or just miss."""
    case = Case.shipped("rand-k1-06", scale, set())
    path = case.path(kind)
    body = path[2:-1]
    for r in range(1, 4):
        jitter = F(seed * r, scale)
        body += [(x + jitter, y - jitter) for x, y in path[2:-1]]
    path = [*path[:2], *body, path[-1]]
    cp = exact.compile_problem(case.problem)
    assert len(path) * cp.edges_per_point > exact.SMALL_PATH_WORK
    assert_matches_reference(case.spec, path, check_path(case.problem, path, engine="exact"), True)
