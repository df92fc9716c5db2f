"""The collision hint: start/goal membership, every colliding segment, and contact points.

The contact point shown to the model is never an engine's witness, so `--engine exact` and
`--engine z3` send byte-identical prompts. It is a pure function of the segment and obstacle:
the midpoint of the part of the segment inside the obstacle, printed with the fewest decimals
(at most 6) that keep the printed point inside the (closed) obstacle (see `contact_point` for the
fallback when an overlap is thinner than any 6-decimal point). A single-point contact
(touching a vertex, or a waypoint on an edge) is printed exactly: it is always an input vertex
or waypoint, so it terminates.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from fractions import Fraction

from benchmark.checker.clearance import pair_clearance
from benchmark.checker.verdict import Verdict, clearance_shown
from benchmark.geometry.numbers import round_half_even
from benchmark.geometry.polygon import (
    Point,
    Polygon,
    contains_point,
    cross,
    point_on,
    segment_polygon_interval,
)
from benchmark.hints.decimals import MAX_DECIMALS, shortest_point
from benchmark.problems.model import Problem


@dataclass(frozen=True)
class ContactHit:
    obstacle: int  # 1-based, as printed
    contact: Point
    # A disc robot's near miss (the segment comes within r without meeting the obstacle): the
    # clearance as words show it (`verdict.clearance_shown`), and `contact` is the segment's
    # closest point. None when the segment meets the obstacle, and always for a point robot.
    clearance: Fraction | None = None


@dataclass(frozen=True)
class SegmentHint:
    number: int  # 1-based
    a: Point
    b: Point
    hits: tuple[ContactHit, ...]


@dataclass(frozen=True)
class OutsideHint:
    number: int  # 1-based waypoint number
    point: Point


@dataclass(frozen=True)
class CollisionHint:
    starts_in_init: bool
    ends_in_goal: bool
    first: Point
    last: Point
    segments: tuple[SegmentHint, ...]
    outside: tuple[OutsideHint, ...]


def strictly_inside(poly: Polygon, p: Point) -> bool:
    """True when p is in the interior of the polygon (not on its boundary)."""
    return all(cross(a, b, p) > 0 for a, b in poly.edges)


def contact_point(a: Point, b: Point, obstacle: Polygon) -> Point:
    """The printed contact point of segment [a, b] with an obstacle it meets (see module doc)."""
    return _contact_point(a, b, obstacle.vertices)


@functools.lru_cache(maxsize=65536)
def _contact_point(a: Point, b: Point, vertices: tuple[Point, ...]) -> Point:
    # Cached: a model often repeats a segment across turns and trials, and the Fraction work
    # (clipping, then rounding until the point stays inside) is the loop's costliest hint.
    obstacle = Polygon(vertices)
    interval = segment_polygon_interval(a, b, obstacle)
    if interval is None:
        raise ValueError("the segment does not meet the obstacle")
    t0, t1 = interval
    if t0 == t1 or a == b:
        return point_on(a, b, t0)
    mid = point_on(a, b, (t0 + t1) / 2)
    # When the overlap passes through the interior, keep the printed point in the interior too,
    # so that rounding never moves it onto a corner or an edge the segment does not touch there.
    inside = strictly_inside if strictly_inside(obstacle, mid) else contains_point
    short = shortest_point(mid, lambda p: inside(obstacle, p))
    if short is not None:
        return short
    # A sliver thinner than 1e-6: fall back to an exact end of the overlap when it is a
    # waypoint, else the 6-decimal rounding of the midpoint (the closest printable point).
    for t in (t0, t1):
        if t in (Fraction(0), Fraction(1)):
            return point_on(a, b, t)
    return (round_half_even(mid[0], MAX_DECIMALS), round_half_even(mid[1], MAX_DECIMALS))


def disc_contact(a: Point, b: Point, obstacle: Polygon, radius: Fraction) -> ContactHit:
    """A disc robot's hit on an obstacle (0-based index set by the caller), from the geometry
    alone: a segment that meets the obstacle gets its contact point; a near miss gets its
    clearance and the segment's closest point, printed with at most 6 decimals."""
    if segment_polygon_interval(a, b, obstacle) is not None:
        return ContactHit(0, contact_point(a, b, obstacle))
    clearance_sq, on_segment, _ = pair_clearance(a, b, obstacle)
    near = shortest_point(on_segment, lambda p: abs(p[0] - on_segment[0]) <= _HALF_UNIT
                          and abs(p[1] - on_segment[1]) <= _HALF_UNIT)
    assert near is not None  # the 6-decimal rounding itself is within half a unit
    return ContactHit(0, near, clearance_shown(clearance_sq, radius))


_HALF_UNIT = Fraction(1, 2 * 10**MAX_DECIMALS)


def collision_hint(problem: Problem, path: tuple[Point, ...], verdict: Verdict) -> CollisionHint:
    """The collision hint for a parsed proposal and its verdict."""
    segments = []
    for c in verdict.collisions:
        a = path[c.segment]
        b = path[c.segment + 1] if len(path) > 1 else a
        if problem.radius:
            hits = tuple(
                replace(disc_contact(a, b, problem.obstacles[h.obstacle], problem.radius),
                        obstacle=h.obstacle + 1)
                for h in c.hits
            )
            segments.append(SegmentHint(c.segment + 1, a, b, hits))
            continue
        hits = tuple(
            ContactHit(h.obstacle + 1, contact_point(a, b, problem.obstacles[h.obstacle]))
            for h in c.hits
        )
        segments.append(SegmentHint(c.segment + 1, a, b, hits))
    outside = tuple(OutsideHint(i + 1, path[i]) for i in verdict.outside_workspace)
    return CollisionHint(
        starts_in_init=verdict.starts_in_init,
        ends_in_goal=verdict.ends_in_goal,
        first=path[0],
        last=path[-1],
        segments=tuple(segments),
        outside=outside,
    )
