"""Hypothesis strategies for problems and paths, all exact.

Every number drawn here is an exact Fraction with a decimal (2^a 5^b) denominator, so it is
what a user could type; path coordinates also satisfy the checker's input bounds
(|x| <= 1e6, at most 20 significant digits).

* `problems()`          small random problems: obstacles are hulls of random points.
* `paths(problem)`      random paths, often starting in the start set and ending in the goal.
* `degenerate_cases()`  (problem, path) pairs AIMED at the cases floats get wrong: waypoints on
                        obstacle vertices and edges, segments collinear with edges, zero-length
                        segments, single waypoints, endpoints on a boundary, and problems moved
                        to magnitudes in [1e-6, 1e6] with many decimals.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

from hypothesis import strategies as st
from shapes import map_problem

from benchmark.geometry.numbers import MAX_ABS_COORDINATE, MAX_SIGNIFICANT_DIGITS, format_decimal
from benchmark.geometry.polygon import Point, Polygon, convex_hull, point_on
from benchmark.problems.io import problem_from_dict
from benchmark.problems.model import Problem

MAX_OBSTACLES = 6
MAX_WAYPOINTS = 7  # at most 6 segments: keeps z3 cases small


def significant_digits(value: Fraction) -> int:
    text = format_decimal(value).lstrip("-").replace(".", "").lstrip("0").rstrip("0")
    return len(text) or 1


def is_bounded(p: Point) -> bool:
    """Whether a waypoint is acceptable path input (decimal, |x| <= 1e6, <= 20 digits)."""
    for c in p:
        d = c.denominator
        while d % 2 == 0:
            d //= 2
        while d % 5 == 0:
            d //= 5
        if d != 1 or abs(c) > MAX_ABS_COORDINATE or significant_digits(c) > MAX_SIGNIFICANT_DIGITS:
            return False
    return True


def decimals(lo: int, hi: int, places: int = 2) -> st.SearchStrategy[Fraction]:
    """Exact decimals in [lo, hi] with at most `places` decimal places."""
    scale = 10**places
    return st.integers(lo * scale, hi * scale).map(lambda n: Fraction(n, scale))


@st.composite
def convex_polygons(draw, lo: int = 0, hi: int = 20, max_size: int = 6, places: int = 1):
    """Vertex lists of convex polygons of non-zero area: hulls of 3-7 points near a centre."""
    size = draw(st.integers(1, max_size))
    cx, cy = draw(decimals(lo, hi, places)), draw(decimals(lo, hi, places))
    offsets = st.tuples(decimals(-size, size, places), decimals(-size, size, places))
    pts = draw(st.lists(offsets, min_size=3, max_size=7))
    hull = convex_hull([(cx + dx, cy + dy) for dx, dy in pts])
    if len(hull) < 3:  # all collinear: fall back to a right triangle at the centre
        hull = [(cx, cy), (cx + size, cy), (cx, cy + size)]
    return hull


def _as_doc(vertices: Sequence[Point]) -> list[list[Fraction]]:
    return [[x, y] for x, y in vertices]


@st.composite
def problems(draw, max_obstacles: int = MAX_OBSTACLES):
    """A random problem in roughly [0, 20]^2; the workspace is a box that paths may leave."""
    lo = draw(st.integers(-5, 0))
    hi = draw(st.integers(20, 25))
    data = {
        "schema_version": 1,
        "id": "hypothesis",
        "suite": "random",
        "name": "hypothesis",
        "init": _as_doc(draw(convex_polygons(0, 5, 3))),
        "goal": _as_doc(draw(convex_polygons(15, 20, 3))),
        "obstacles": [_as_doc(o) for o in draw(
            st.lists(convex_polygons(0, 20, 6), min_size=0, max_size=max_obstacles))],
        "workspace": [[lo, lo], [hi, lo], [hi, hi], [lo, hi]],
    }
    return problem_from_dict(data, "<hypothesis problem>")


def inner_point(polygon: Polygon, w: Sequence[int]) -> Point:
    """A decimal convex combination of three vertices (weights w / sum(w), a power of ten)."""
    vs = polygon.vertices
    total = sum(w)
    pick = [vs[0], vs[len(vs) // 2], vs[-1]]
    return (sum((Fraction(k, total) * v[0] for k, v in zip(w, pick, strict=True)), Fraction(0)),
            sum((Fraction(k, total) * v[1] for k, v in zip(w, pick, strict=True)), Fraction(0)))


_WEIGHTS = st.sampled_from([(1, 1, 8), (5, 3, 2), (2, 6, 2), (4, 4, 2), (10, 0, 0), (0, 5, 5)])


@st.composite
def paths(draw, problem: Problem, max_waypoints: int = MAX_WAYPOINTS, places: int = 1):
    """A random path; half the time it starts in the start set and ends in the goal set."""
    n = draw(st.integers(1, max_waypoints))
    free = st.tuples(decimals(-8, 28, places), decimals(-8, 28, places))
    pts = [draw(free) for _ in range(n)]
    if draw(st.booleans()):
        pts[0] = inner_point(problem.init, draw(_WEIGHTS))
    if draw(st.booleans()):
        pts[-1] = inner_point(problem.goal, draw(_WEIGHTS))
    return tuple(pts)


@st.composite
def problems_and_paths(draw, max_obstacles: int = MAX_OBSTACLES):
    problem = draw(problems(max_obstacles))
    return problem, draw(paths(problem))


# --- degenerate cases ---------------------------------------------------------------------
_EDGE_T = st.sampled_from([Fraction(0), Fraction(1), Fraction(1, 2), Fraction(1, 4),
                           Fraction(3, 10), Fraction(1, 1000)])
_LINE_T = st.sampled_from([Fraction(-1), Fraction(-1, 2), Fraction(3, 2), Fraction(2),
                           Fraction(0), Fraction(1)])


@st.composite
def moved_problems(draw, max_obstacles: int = MAX_OBSTACLES):
    """A random problem scaled by 10^k (k in -6..4) and shifted by a many-decimal vector."""
    problem = draw(problems(max_obstacles))
    k = draw(st.integers(-6, 4))
    scale = Fraction(10) ** k
    places = draw(st.integers(0, 12))
    unit = Fraction(1, 10**places)
    bound = min(10**5, 10**places * 10**5)  # keep the shift within +-1e5
    ox = draw(st.integers(-bound, bound)) * unit
    oy = draw(st.integers(-bound, bound)) * unit
    return map_problem(problem, lambda p: (p[0] * scale + ox, p[1] * scale + oy))


@st.composite
def aimed_point(draw, problem: Problem, previous: Point | None):
    """One waypoint aimed at a degeneracy of the problem (falls back to a vertex)."""
    obstacles = list(problem.obstacles)
    regions = [problem.init, problem.goal, problem.workspace]
    kind = draw(st.sampled_from(
        ["obstacle_vertex", "obstacle_edge", "edge_line", "region_vertex", "region_edge",
         "repeat", "inner", "free"]))
    if kind in ("obstacle_vertex", "obstacle_edge", "edge_line") and not obstacles:
        kind = "region_edge"
    if kind == "repeat" and previous is None:
        kind = "region_vertex"
    if kind == "repeat":
        return previous
    poly = draw(st.sampled_from(obstacles if kind.startswith(("obstacle", "edge")) else regions))
    i = draw(st.integers(0, len(poly.vertices) - 1))
    v, w = poly.edges[i]
    if kind in ("obstacle_vertex", "region_vertex"):
        p = v
    elif kind in ("obstacle_edge", "region_edge"):
        p = point_on(v, w, draw(_EDGE_T))
    elif kind == "edge_line":
        p = point_on(v, w, draw(_LINE_T))
    elif kind == "inner":
        p = inner_point(poly, draw(_WEIGHTS))
    else:
        xmin, xmax, ymin, ymax = problem.workspace.bounds()
        fx, fy = draw(decimals(-2, 12, 3)), draw(decimals(-2, 12, 3))
        p = (xmin + (xmax - xmin) * fx / 10, ymin + (ymax - ymin) * fy / 10)
    return p if is_bounded(p) else v if is_bounded(v) else (Fraction(0), Fraction(0))


@st.composite
def degenerate_cases(draw, max_obstacles: int = MAX_OBSTACLES):
    """(problem, path): a possibly rescaled problem and a path aimed at its boundaries."""
    problem = draw(st.one_of(problems(max_obstacles), moved_problems(max_obstacles)))
    n = draw(st.integers(1, MAX_WAYPOINTS))
    pts: list[Point] = []
    while len(pts) < n:
        if pts and draw(st.integers(0, 4)) == 0 and problem.obstacles and len(pts) + 2 <= n:
            # A segment along the line of an obstacle edge (overlapping it, or beyond it).
            poly = draw(st.sampled_from(problem.obstacles))
            v, w = draw(st.sampled_from(poly.edges))
            for t in (draw(_LINE_T), draw(_LINE_T)):
                q = point_on(v, w, t)
                pts.append(q if is_bounded(q) else v)
        else:
            pts.append(draw(aimed_point(problem, pts[-1] if pts else None)))
    return problem, tuple(pts)


# --- raw polygons for the independent reference (tests/reference_checker.py) ------------------


def _angle_key(v: tuple[int, int]) -> tuple[int, Fraction]:
    """An exact sort key for a vector's direction, counter-clockwise from the +x axis: the
    half-plane ([0, pi) or [pi, 2 pi)), then -cot(angle), which grows with the angle within a
    half (the half's first direction, along the x axis, comes first)."""
    dx, dy = v
    half = 0 if (dy > 0 or (dy == 0 and dx > 0)) else 1
    return (half, Fraction(-(10**9)) if dy == 0 else Fraction(-dx, dy))


@st.composite
def raw_convex_polygons(draw, min_vertices: int = 3, max_vertices: int = 18, lo: int = 0,
                        hi: int = 20, size: int = 6):
    """Vertex lists of convex polygons, exactly as a user could write them: 3 to `max_vertices`
    vertices, counter-clockwise or clockwise, sometimes with collinear vertices (two edges in
    the same direction, or an edge split at a point), coordinates with one decimal place.

    Built from edge vectors sorted by direction and closed by the vector that makes them sum to
    zero, so every vertex is in convex position (see docs of `Polygon.from_vertices`)."""
    k = draw(st.integers(min_vertices - 1, max_vertices - 1))
    vec = st.tuples(st.integers(-size, size), st.integers(-size, size)).filter(lambda v: v != (0, 0))
    vectors = draw(st.lists(vec, min_size=k, max_size=k))
    sx, sy = sum(v[0] for v in vectors), sum(v[1] for v in vectors)
    if (sx, sy) != (0, 0):
        vectors.append((-sx, -sy))
    vectors.sort(key=_angle_key)
    # Same-direction neighbours are kept (collinear vertices); a zero-area result is redrawn.
    cx, cy = draw(decimals(lo, hi, 1)), draw(decimals(lo, hi, 1))
    unit = Fraction(1, 10)
    pts: list[Point] = []
    x, y = cx, cy
    for dx, dy in vectors:
        pts.append((x, y))
        x, y = x + dx * unit, y + dy * unit
    if draw(st.booleans()) and len(pts) < max_vertices:  # split one edge: a collinear vertex
        i = draw(st.integers(0, len(pts) - 1))
        a, b = pts[i], pts[(i + 1) % len(pts)]
        mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        if all(c.denominator in (1, 2, 4, 5, 10, 20) for c in mid):
            pts.insert(i + 1, mid)
    area2 = sum((pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
                 for i in range(len(pts))), Fraction(0))
    if area2 == 0 or len(set(pts)) != len(pts):  # all edges on one line: a triangle instead
        pts = [(cx, cy), (cx + 1, cy), (cx, cy + 1)]
    if draw(st.booleans()):
        pts.reverse()  # clockwise, as a user may write it
    if draw(st.booleans()):  # start anywhere on the cycle
        r = draw(st.integers(0, len(pts) - 1))
        pts = pts[r:] + pts[:r]
    return pts


@st.composite
def reference_cases(draw, max_obstacles: int = 4, max_vertices: int = 18):
    """(spec, problem, path): raw vertex lists, the problem loaded from them (the loader
    normalises orientation), and a path aimed at the problem's vertices and edges."""
    from reference_checker import Spec

    init = draw(raw_convex_polygons(3, 8, 0, 3, 2))
    goal = draw(raw_convex_polygons(3, 8, 16, 19, 2))
    obstacles = draw(st.lists(raw_convex_polygons(3, max_vertices, 2, 18, 6), min_size=0,
                              max_size=max_obstacles))
    workspace = draw(st.sampled_from([
        [(-4, -4), (24, -4), (24, 24), (-4, 24)],
        [(24, 24), (24, -4), (-4, -4), (-4, 24)],  # clockwise
        [(0, -4), (20, -4), (24, 0), (24, 20), (20, 24), (0, 24), (-4, 20), (-4, 0)],
        [(-4, -4), (10, -4), (24, -4), (24, 24), (-4, 24)],  # a collinear vertex
    ]))
    exact_ws = [(Fraction(x), Fraction(y)) for x, y in workspace]
    data = {"schema_version": 1, "id": "reference", "suite": "random", "name": "reference",
            "init": _as_doc(init), "goal": _as_doc(goal),
            "obstacles": [_as_doc(o) for o in obstacles], "workspace": _as_doc(exact_ws)}
    problem = problem_from_dict(data, "<reference case>")
    spec = Spec(tuple(init), tuple(goal), tuple(exact_ws), tuple(tuple(o) for o in obstacles))
    n = draw(st.integers(1, MAX_WAYPOINTS))
    pts: list[Point] = []
    while len(pts) < n:
        pts.append(draw(aimed_point(problem, pts[-1] if pts else None)))
    return spec, problem, tuple(pts)
