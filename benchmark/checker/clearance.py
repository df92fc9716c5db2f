"""Exact clearance for a disc-shaped robot: squared distances in scaled integers, no root.

The robot is a closed disc of radius r whose centre follows the path. A segment collides with
an obstacle when its distance to the obstacle is <= r (equal is a touch, and touching
collides, as for the point robot), and the disc stays in the workspace when every waypoint is
at distance >= r from every edge line on the inner side (the workspace is convex, so the set
of centres that keep the disc inside is the convex polygon those lines bound, and a segment
between two such centres stays in it).

The distance between a segment and a convex polygon it does not meet is attained at a pair in
which one point is a vertex: an endpoint of the segment against an edge of the polygon, or a
vertex of the polygon against the segment. Each candidate's squared distance is a ratio of
integers at the path's common scale (the closest point of a segment to a point has the
rational parameter t = (p - a)·(b - a) / |b - a|^2), so every comparison with r^2 is a
comparison of integer products: no square root, no float. A segment that meets the obstacle
(the point robot's engine decides that) has clearance 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

from benchmark.checker.exact import compile_problem, path_facts
from benchmark.checker.verdict import PathFacts
from benchmark.geometry.polygon import Point, Polygon
from benchmark.problems.model import Problem

# A squared distance num / den (den > 0), in units of 1 / scale^2, with the closest pair
# (segment point, obstacle point) as exact Fractions.
Candidate = tuple[int, int, Point, Point]


def _point_segment(px: int, py: int, ax: int, ay: int, bx: int, by: int
                   ) -> tuple[int, int, int, int]:
    """(num, den, tn, td): the squared distance num / den from p to segment [a, b], attained at
    a + (tn / td)(b - a)."""
    dx, dy = bx - ax, by - ay
    ex, ey = px - ax, py - ay
    dd = dx * dx + dy * dy
    t = ex * dx + ey * dy
    if dd == 0 or t <= 0:
        return ex * ex + ey * ey, 1, 0, 1
    if t >= dd:
        fx, fy = px - bx, py - by
        return fx * fx + fy * fy, 1, 1, 1
    c = dx * ey - dy * ex  # |cross|^2 / |d|^2 is the squared distance to the line
    return c * c, dd, t, dd


def _on(ax: int, ay: int, bx: int, by: int, tn: int, td: int, scale: int) -> Point:
    """The exact point a + (tn / td)(b - a), with coordinates over `scale`."""
    den = td * scale
    return (Fraction(ax * td + tn * (bx - ax), den), Fraction(ay * td + tn * (by - ay), den))


def segment_clearance(ax: int, ay: int, bx: int, by: int, vertices: Sequence[tuple[int, int]],
                      scale: int) -> Candidate:
    """The smallest squared distance between segment [a, b] and the convex polygon with these
    (scaled, counter-clockwise) vertices, for a segment that does not meet the polygon, with a
    closest pair. Candidates are compared by cross-multiplication; the first smallest wins, so
    the witness is deterministic."""
    best: Candidate | None = None
    n = len(vertices)
    for i, (vx, vy) in enumerate(vertices):
        num, den, tn, td = _point_segment(vx, vy, ax, ay, bx, by)
        if best is None or num * best[1] < best[0] * den:
            best = (num, den, _on(ax, ay, bx, by, tn, td, scale),
                    (Fraction(vx, scale), Fraction(vy, scale)))
        wx, wy = vertices[(i + 1) % n]
        for px, py in ((ax, ay), (bx, by)):
            num, den, tn, td = _point_segment(px, py, vx, vy, wx, wy)
            if num * best[1] < best[0] * den:
                best = (num, den, (Fraction(px, scale), Fraction(py, scale)),
                        _on(vx, vy, wx, wy, tn, td, scale))
    assert best is not None  # a polygon has at least three vertices
    return best


def pair_clearance(a: Point, b: Point, polygon: Polygon) -> tuple[Fraction, Point, Point]:
    """(squared distance, segment point, obstacle point) between the closed segment [a, b] and
    a convex polygon the segment does not meet: a pure function of the geometry, which the
    hints use so that both engines' verdicts give the same prompt."""
    scale = math.lcm(*(c.denominator for p in (a, b, *polygon.vertices) for c in p))
    def ints(p: Point) -> tuple[int, int]:
        return (p[0].numerator * (scale // p[0].denominator),
                p[1].numerator * (scale // p[1].denominator))
    (ax, ay), (bx, by) = ints(a), ints(b)
    num, den, on_segment, on_obstacle = segment_clearance(
        ax, ay, bx, by, [ints(v) for v in polygon.vertices], scale)
    return Fraction(num, den * scale * scale), on_segment, on_obstacle


def _scale_for(problem: Problem, path: Sequence[Point], radius: Fraction) -> int:
    """The common denominator of the problem, the path and the radius."""
    cp = compile_problem(problem)
    return math.lcm(cp.lcm, radius.denominator, *{c.denominator for p in path for c in p})


def radius_path_facts(problem: Problem, path: Sequence[Point], workspace_check: bool,
                      radius: Fraction) -> PathFacts:
    """The exact facts about `path` for a disc robot of `radius` > 0 (see the module text).

    The start and goal conditions are the centre's, as for the point robot; a hit is a
    (segment, obstacle) pair at distance <= radius, with its exact squared clearance and a
    closest pair; a waypoint is outside the workspace when the disc around it is not inside.
    """
    point = path_facts(problem, path, workspace_check)  # what the centre itself meets
    scale = _scale_for(problem, path, radius)
    obstacles, regions = compile_problem(problem).lines(scale)
    rr = (radius.numerator * (scale // radius.denominator)) ** 2  # r^2 at this scale
    r_scaled = radius.numerator * (scale // radius.denominator)
    xs = [p[0].numerator * (scale // p[0].denominator) for p in path]
    ys = [p[1].numerator * (scale // p[1].denominator) for p in path]
    n = len(path)
    ends = [(0, 0)] if n == 1 else [(s, s + 1) for s in range(n - 1)]  # as `segments_of`

    hits: list[list[tuple[int, Point]]] = []
    clearances: list[list[tuple[Fraction | None, Point]]] = []
    for s, (i, j) in enumerate(ends):
        ax, ay, bx, by = xs[i], ys[i], xs[j], ys[j]
        met = dict(point.hits[s])
        seg_hits: list[tuple[int, Point]] = []
        seg_clear: list[tuple[Fraction | None, Point]] = []
        for o, (lo_x, hi_x, lo_y, hi_y, _, vertices) in enumerate(obstacles):
            if o in met:  # the segment itself meets the obstacle: clearance 0
                seg_hits.append((o, met[o]))
                seg_clear.append((Fraction(0), met[o]))
                continue
            # A gap wider than r on a coordinate axis bounds the distance from below by it.
            if (min(ax, bx) - hi_x > r_scaled or lo_x - max(ax, bx) > r_scaled
                    or min(ay, by) - hi_y > r_scaled or lo_y - max(ay, by) > r_scaled):
                continue
            num, den, on_segment, on_obstacle = segment_clearance(ax, ay, bx, by, vertices, scale)
            if num <= rr * den:
                seg_hits.append((o, on_segment))
                seg_clear.append((Fraction(num, den * scale * scale), on_obstacle))
        hits.append(seg_hits)
        clearances.append(seg_clear)

    first_point_collides = point.first_point_collides or any(
        _point_within(xs[0], ys[0], obstacle[5], rr) for obstacle in obstacles)
    inside = point.inside_workspace
    if workspace_check:
        lines = regions[2][0]
        inside = [ok and all(_clear_of_line(x, y, line, rr) for line in lines)
                  for ok, x, y in zip(inside, xs, ys, strict=True)]
    return PathFacts(point.starts_in_init, point.ends_in_goal, inside, hits,
                     first_point_collides, clearances=clearances, radius=radius)


def _point_within(px: int, py: int, vertices: Sequence[tuple[int, int]], rr: int) -> bool:
    """Whether the point is at distance <= r (r^2 = rr, scaled) of the polygon's boundary; a
    point inside the polygon is already a collision of the point engine."""
    n = len(vertices)
    for i, (vx, vy) in enumerate(vertices):
        wx, wy = vertices[(i + 1) % n]
        num, den, _, _ = _point_segment(px, py, vx, vy, wx, wy)
        if num <= rr * den:
            return True
    return False


def _clear_of_line(x: int, y: int, line: tuple[int, int, int], rr: int) -> bool:
    """Whether (x, y) is on the inner side of the edge line a x + b y + c = 0 at distance >= r:
    a x + b y + c >= 0 and (a x + b y + c)^2 >= r^2 (a^2 + b^2)."""
    a, b, c = line
    value = a * x + b * y + c
    return value >= 0 and value * value >= rr * (a * a + b * b)


__all__ = ["pair_clearance", "radius_path_facts", "segment_clearance"]
