"""A deliberately simple exact checker, independent of `benchmark/checker/` and `benchmark/geometry/`.

It shares no code with the package's checker: not the polygon type (it reads raw vertex lists,
in whatever orientation they were written), not the predicates, not the verdict assembly. Its
method differs too. The engines test separating axes on scaled integers, or ask z3. This one
uses plain Fractions and the textbook orientation test:

* a point is in a closed convex polygon when the orientations of (edge, point) over all edges
  never take both signs (either vertex order works; a collinear vertex gives a zero edge test
  only on its own line);
* two closed segments meet when each one's endpoints are not strictly on the same side of the
  other's line, or, when all four points are collinear, their extents overlap;
* a closed segment meets a closed convex polygon when one of its endpoints is in it or it meets
  one of the polygon's edges (a segment that enters a convex polygon from outside crosses its
  boundary).

For a disc robot of radius r (issue 31), also by the textbook route rather than the engines':

* the squared distance from a point to a closed segment: project onto the segment's line,
  clamp the parameter to [0, 1], and square the distance to that point, in Fractions;
* two closed segments are within r when they meet or when one of the four endpoint-to-segment
  distances is (the distance between disjoint segments is attained at an endpoint);
* a segment is within r of a convex polygon when it meets it or comes within r of one of its
  edges (the polygon's nearest point to a disjoint segment lies on its boundary);
* the disc around a waypoint is inside the workspace when the waypoint is inside it and its
  squared distance to every edge's line, cross^2 / |edge|^2, is at least r^2.

The verdict rules are written out again from docs/checker.md, field by field.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

Pt = tuple[Fraction, Fraction]


def orientation(a: Pt, b: Pt, c: Pt) -> int:
    """+1 when a -> b -> c turns left, -1 right, 0 collinear."""
    value = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (value > 0) - (value < 0)


def in_convex(vertices: Sequence[Pt], p: Pt) -> bool:
    """p in the closed convex polygon given by its vertices in either order."""
    n = len(vertices)
    signs = {orientation(vertices[i], vertices[(i + 1) % n], p) for i in range(n)}
    return not (1 in signs and -1 in signs)


def _within(a: Pt, b: Pt, p: Pt) -> bool:
    """p, collinear with a and b, lies between them (inclusive)."""
    return (min(a[0], b[0]) <= p[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= p[1] <= max(a[1], b[1]))


def on_segment(a: Pt, b: Pt, p: Pt) -> bool:
    """p lies on the closed segment [a, b]."""
    return orientation(a, b, p) == 0 and _within(a, b, p)


def segments_meet(a: Pt, b: Pt, c: Pt, d: Pt) -> bool:
    """The closed segments [a, b] and [c, d] share a point (a == b and c == d allowed)."""
    if a == b:
        return on_segment(c, d, a)
    if c == d:
        return on_segment(a, b, c)
    o1, o2 = orientation(a, b, c), orientation(a, b, d)
    o3, o4 = orientation(c, d, a), orientation(c, d, b)
    if o1 == o2 == o3 == o4 == 0:
        return (on_segment(a, b, c) or on_segment(a, b, d)
                or on_segment(c, d, a) or on_segment(c, d, b))
    return o1 * o2 <= 0 and o3 * o4 <= 0


def segment_meets_polygon(a: Pt, b: Pt, vertices: Sequence[Pt]) -> bool:
    if in_convex(vertices, a) or in_convex(vertices, b):
        return True
    n = len(vertices)
    return any(segments_meet(a, b, vertices[i], vertices[(i + 1) % n]) for i in range(n))


def point_segment_sq(p: Pt, a: Pt, b: Pt) -> Fraction:
    """The squared distance from p to the closed segment [a, b]."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length_sq = dx * dx + dy * dy
    t = Fraction(0) if length_sq == 0 else ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / length_sq
    t = min(Fraction(1), max(Fraction(0), t))
    qx, qy = a[0] + t * dx, a[1] + t * dy
    return (p[0] - qx) ** 2 + (p[1] - qy) ** 2


def segments_within(a: Pt, b: Pt, c: Pt, d: Pt, r_sq: Fraction) -> bool:
    """The closed segments [a, b] and [c, d] come within distance r (r^2 = r_sq)."""
    if segments_meet(a, b, c, d):
        return True
    return min(point_segment_sq(a, c, d), point_segment_sq(b, c, d),
               point_segment_sq(c, a, b), point_segment_sq(d, a, b)) <= r_sq


def segment_within_polygon(a: Pt, b: Pt, vertices: Sequence[Pt], r_sq: Fraction) -> bool:
    """The closed segment comes within r of the closed convex polygon (touching included)."""
    if segment_meets_polygon(a, b, vertices):
        return True
    n = len(vertices)
    return any(segments_within(a, b, vertices[i], vertices[(i + 1) % n], r_sq) for i in range(n))


def disc_inside(vertices: Sequence[Pt], p: Pt, r_sq: Fraction) -> bool:
    """The closed disc of radius r around p lies in the closed convex polygon."""
    if not in_convex(vertices, p):
        return False
    n = len(vertices)
    for i in range(n):
        a, b = vertices[i], vertices[(i + 1) % n]
        ex, ey = b[0] - a[0], b[1] - a[1]
        if ex == 0 and ey == 0:
            continue
        cross = ex * (p[1] - a[1]) - ey * (p[0] - a[0])
        if cross * cross < r_sq * (ex * ex + ey * ey):
            return False
    return True


@dataclass(frozen=True)
class Spec:
    """A problem as raw vertex lists (exact, any orientation)."""

    init: tuple[Pt, ...]
    goal: tuple[Pt, ...]
    workspace: tuple[Pt, ...]
    obstacles: tuple[tuple[Pt, ...], ...]


@dataclass(frozen=True)
class ReferenceVerdict:
    valid: bool
    starts_in_init: bool
    ends_in_goal: bool
    n_segments: int
    pairs: tuple[tuple[int, int], ...]  # (segment, obstacle), sorted
    first_collision: int | None
    outside_workspace: tuple[int, ...]
    prefix: tuple[Pt, ...]


def reference_check(spec: Spec, path: Sequence[Pt], workspace_check: bool = True,
                    radius: Fraction = Fraction(0)) -> ReferenceVerdict:
    """The verdict on `path`, by the rules of docs/checker.md, computed the plain way (for a
    disc robot of `radius` when it is not 0)."""
    r_sq = radius * radius
    if len(path) == 1:
        segments = [(path[0], path[0])]
    else:
        segments = [(path[i], path[i + 1]) for i in range(len(path) - 1)]
    pairs = tuple((s, o) for s, (a, b) in enumerate(segments)
                  for o, obstacle in enumerate(spec.obstacles)
                  if (segment_within_polygon(a, b, obstacle, r_sq) if radius
                      else segment_meets_polygon(a, b, obstacle)))
    colliding_segments = sorted({s for s, _ in pairs})
    inside = [disc_inside(spec.workspace, p, r_sq) if radius else in_convex(spec.workspace, p)
              for p in path]
    outside = tuple(i for i, ok in enumerate(inside) if not ok) if workspace_check else ()
    starts = in_convex(spec.init, path[0])
    ends = in_convex(spec.goal, path[-1])
    # The correct prefix: the first waypoint must be in the start set, in no obstacle and (when
    # checked) in the workspace; then waypoint k + 1 joins while segment k is collision-free
    # and the waypoint is (when checked) in the workspace.
    first_ok = (starts and not any(
        segment_within_polygon(path[0], path[0], o, r_sq) if radius else in_convex(o, path[0])
        for o in spec.obstacles) and (inside[0] or not workspace_check))
    length = 0
    if first_ok:
        length = 1
        for k in range(len(path) - 1):
            if k in colliding_segments or (workspace_check and not inside[k + 1]):
                break
            length += 1
    return ReferenceVerdict(
        valid=starts and ends and not pairs and not outside,
        starts_in_init=starts,
        ends_in_goal=ends,
        n_segments=len(segments),
        pairs=pairs,
        first_collision=colliding_segments[0] if colliding_segments else None,
        outside_workspace=outside,
        prefix=tuple(path[:length]),
    )


def assert_matches_reference(spec: Spec, path: Sequence[Pt], verdict, workspace_check: bool,
                             radius: Fraction = Fraction(0)) -> ReferenceVerdict:
    """Every field of a package verdict equals the reference's, and every witness lies on its
    segment and in its obstacle (checked with the reference's own predicates; for a disc robot,
    the witness on its segment and `nearest` in its obstacle, within r of each other)."""
    ref = reference_check(spec, path, workspace_check, radius)
    got = {
        "valid": verdict.valid, "starts_in_init": verdict.starts_in_init,
        "ends_in_goal": verdict.ends_in_goal, "n_segments": verdict.n_segments,
        "pairs": tuple(verdict.colliding_pairs()), "first_collision": verdict.first_collision,
        "outside_workspace": tuple(verdict.outside_workspace), "prefix": tuple(verdict.prefix),
    }
    want = {k: getattr(ref, k) for k in got}
    assert got == want, {k: (got[k], want[k]) for k in got if got[k] != want[k]}
    assert verdict.workspace_check is workspace_check
    for c in verdict.collisions:
        a, b = (path[0], path[0]) if len(path) == 1 else (path[c.segment], path[c.segment + 1])
        for h in c.hits:
            assert on_segment(a, b, h.witness), ("witness off its segment", c.segment, h)
            near = h.witness if not radius else h.nearest
            assert in_convex(spec.obstacles[h.obstacle], near), ("witness outside", h)
            gap = (h.witness[0] - near[0]) ** 2 + (h.witness[1] - near[1]) ** 2
            assert gap <= radius * radius, ("witnesses farther apart than r", h)
            if h.clearance_sq is not None:  # the exact engine's measure: its pair attains it
                assert gap == h.clearance_sq, ("clearance is not the pair's distance", h)
    return ref
