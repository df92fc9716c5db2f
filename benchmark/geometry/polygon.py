"""Closed convex polygons with exact vertices, and the reference predicates on them.

Every set in hintbench is **closed**: a point on the boundary is inside, and a segment that
touches an obstacle at one point collides with it. These Fraction-based predicates are the
readable reference; the checker's fast engine computes the same answers on scaled integers.

>>> square = Polygon.from_vertices([(0, 0), (1, 0), (1, 1), (0, 1)])
>>> contains_point(square, (Fraction(1), Fraction(1, 2)))   # boundary counts as inside
True
>>> segment_intersects_polygon((Fraction(2), Fraction(0)), (Fraction(1), Fraction(1)), square)
True
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

Point = tuple[Fraction, Fraction]


class PolygonError(ValueError):
    """A vertex list that is not a convex polygon of non-zero area; the message says why."""


def cross(o: Point, a: Point, b: Point) -> Fraction:
    """Twice the signed area of triangle o, a, b: > 0 when o -> a -> b turns left."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def signed_area2(vertices: Sequence[Point]) -> Fraction:
    """Twice the signed area (shoelace); positive for counter-clockwise order."""
    n = len(vertices)
    # A sum of >= 3 Fractions is a Fraction (sum starts from the int 0).
    return sum(  # type: ignore[return-value]
        vertices[i][0] * vertices[(i + 1) % n][1] - vertices[(i + 1) % n][0] * vertices[i][1]
        for i in range(n)
    )


@dataclass(frozen=True)
class Polygon:
    """A closed convex polygon; `vertices` are exact and counter-clockwise."""

    vertices: tuple[Point, ...]

    @classmethod
    def from_vertices(cls, vertices: Iterable[Sequence[object]]) -> Polygon:
        """Validate and normalise: >= 3 vertices, no repeats, convex, non-zero area, CCW."""
        pts: list[Point] = []
        for v in vertices:
            x, y = v
            pts.append((Fraction(x), Fraction(y)))  # type: ignore[call-overload]
        if len(pts) < 3:
            raise PolygonError(f"has {len(pts)} vertices; a polygon needs at least 3")
        # The tests below run on the vertices times the lcm of their denominators: integers,
        # with every sign (and every equality) the Fractions' own. Fraction arithmetic made
        # loading the shipped problems cost ~4 ms each, paid by every command and worker.
        ints = _scaled(pts)
        seen: dict[tuple[int, int], int] = {}
        for i, p in enumerate(ints):
            if p in seen:
                raise PolygonError(f"vertex {i + 1} repeats vertex {seen[p] + 1}")
            seen[p] = i
        n = len(ints)
        area2 = sum(ints[i][0] * ints[(i + 1) % n][1] - ints[(i + 1) % n][0] * ints[i][1]
                    for i in range(n))
        if area2 == 0:
            raise PolygonError("has zero area")
        if area2 < 0:
            pts.reverse()
            ints.reverse()
        # Convex position: every vertex on the closed left side of every edge. This also
        # rejects self-intersecting orders such as a pentagram, whose turns all go one way.
        for i in range(n):
            (ax, ay), (bx, by) = ints[i], ints[(i + 1) % n]
            ex, ey = bx - ax, by - ay
            for px, py in ints:
                if ex * (py - ay) - ey * (px - ax) < 0:
                    raise PolygonError("is not convex")
        return cls(tuple(pts))

    @property
    def edges(self) -> list[tuple[Point, Point]]:
        """Edges (v_i, v_{i+1}); the polygon lies on the left of each."""
        n = len(self.vertices)
        return [(self.vertices[i], self.vertices[(i + 1) % n]) for i in range(n)]

    def area(self) -> Fraction:
        """The exact area."""
        return signed_area2(self.vertices) / 2

    def centroid(self) -> Point:
        """The exact area centroid (strictly inside a polygon of non-zero area)."""
        n = len(self.vertices)
        a2 = signed_area2(self.vertices)
        cx = cy = Fraction(0)
        for i in range(n):
            (x0, y0), (x1, y1) = self.vertices[i], self.vertices[(i + 1) % n]
            w = x0 * y1 - x1 * y0
            cx += (x0 + x1) * w
            cy += (y0 + y1) * w
        return (cx / (3 * a2), cy / (3 * a2))

    def bounds(self) -> tuple[Fraction, Fraction, Fraction, Fraction]:
        """(xmin, xmax, ymin, ymax)."""
        xs = [v[0] for v in self.vertices]
        ys = [v[1] for v in self.vertices]
        return min(xs), max(xs), min(ys), max(ys)


def contains_point(polygon: Polygon, p: Point) -> bool:
    """True when p lies in the closed polygon (boundary included)."""
    return all(cross(a, b, p) >= 0 for a, b in polygon.edges)


def segment_polygon_interval(
    a: Point, b: Point, polygon: Polygon
) -> tuple[Fraction, Fraction] | None:
    """The parameter interval [t0, t1] of a + t(b - a), t in [0, 1], inside the closed polygon.

    None when the segment misses the polygon. A touch at one point gives t0 == t1. A zero-length
    segment (a == b) is the point a: the interval is [0, 1] when a is inside.
    """
    lo, hi = Fraction(0), Fraction(1)
    d = (b[0] - a[0], b[1] - a[1])
    for v, w in polygon.edges:
        e = (w[0] - v[0], w[1] - v[1])
        c0 = e[0] * (a[1] - v[1]) - e[1] * (a[0] - v[0])  # cross(e, a - v)
        c1 = e[0] * d[1] - e[1] * d[0]  # cross(e, d)
        if c1 > 0:
            lo = max(lo, -c0 / c1)
        elif c1 < 0:
            hi = min(hi, -c0 / c1)
        elif c0 < 0:  # parallel to the edge and strictly outside it
            return None
        if lo > hi:
            return None
    return lo, hi


def segment_intersects_polygon(a: Point, b: Point, polygon: Polygon) -> bool:
    """True when the closed segment [a, b] meets the closed polygon (touching counts)."""
    return segment_polygon_interval(a, b, polygon) is not None


def polygons_intersect(p: Polygon, q: Polygon) -> bool:
    """True when two closed convex polygons share at least one point (separating-axis test)."""
    # On integers, as in `from_vertices`: both polygons at one common scale.
    ints = _scaled([*p.vertices, *q.vertices])
    pi, qi = ints[:len(p.vertices)], ints[len(p.vertices):]
    for first, second in ((pi, qi), (qi, pi)):
        n = len(first)
        for i in range(n):
            (ax, ay), (bx, by) = first[i], first[(i + 1) % n]
            ex, ey = bx - ax, by - ay
            if all(ex * (vy - ay) - ey * (vx - ax) < 0 for vx, vy in second):
                return False
    return True


def _scaled(points: Sequence[Point]) -> list[tuple[int, int]]:
    """The points times the lcm of all their denominators, as integer pairs."""
    scale = math.lcm(*(c.denominator for p in points for c in p))
    return [(x.numerator * (scale // x.denominator), y.numerator * (scale // y.denominator))
            for x, y in points]


def convex_hull(points: Iterable[Sequence[Any]]) -> list[Any]:
    """The convex hull, counter-clockwise from the lowest-leftmost point, repeated and collinear
    points dropped (Andrew's monotone chain). Exact for ints and Fractions; also used on floats
    where only a drawing or a report needs it, never a verdict. Fewer than 3 distinct points
    come back sorted, as they are."""
    pts = sorted({(p[0], p[1]) for p in points})
    if len(pts) < 3:
        return pts

    def chain(seq: list[Any]) -> list[Any]:
        out: list[Any] = []
        for p in seq:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    return chain(pts)[:-1] + chain(pts[::-1])[:-1]


def point_on(a: Point, b: Point, t: Fraction) -> Point:
    """a + t (b - a), exactly."""
    return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
