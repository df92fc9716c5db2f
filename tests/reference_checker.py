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


def reference_check(spec: Spec, path: Sequence[Pt], workspace_check: bool = True
                    ) -> ReferenceVerdict:
    """The verdict on `path`, by the rules of docs/checker.md, computed the plain way."""
    if len(path) == 1:
        segments = [(path[0], path[0])]
    else:
        segments = [(path[i], path[i + 1]) for i in range(len(path) - 1)]
    pairs = tuple((s, o) for s, (a, b) in enumerate(segments)
                  for o, obstacle in enumerate(spec.obstacles)
                  if segment_meets_polygon(a, b, obstacle))
    colliding_segments = sorted({s for s, _ in pairs})
    inside = [in_convex(spec.workspace, p) for p in path]
    outside = tuple(i for i, ok in enumerate(inside) if not ok) if workspace_check else ()
    starts = in_convex(spec.init, path[0])
    ends = in_convex(spec.goal, path[-1])
    # The correct prefix: the first waypoint must be in the start set, in no obstacle and (when
    # checked) in the workspace; then waypoint k + 1 joins while segment k is collision-free
    # and the waypoint is (when checked) in the workspace.
    first_ok = (starts and not any(in_convex(o, path[0]) for o in spec.obstacles)
                and (inside[0] or not workspace_check))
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


def assert_matches_reference(spec: Spec, path: Sequence[Pt], verdict, workspace_check: bool
                             ) -> ReferenceVerdict:
    """Every field of a package verdict equals the reference's, and every witness lies on its
    segment and in its obstacle (checked with the reference's own predicates)."""
    ref = reference_check(spec, path, workspace_check)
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
            assert in_convex(spec.obstacles[h.obstacle], h.witness), ("witness outside", h)
    return ref
