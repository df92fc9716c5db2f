"""The verdict on one proposed path, and how engines' raw facts become one.

Both engines compute the same primitive facts (containment of the endpoints and waypoints,
and the segment x obstacle collision matrix with a witness per hit); `assemble_verdict` turns
facts into the verdict, so the two engines can only disagree on a primitive, never on policy.
Indices are 0-based everywhere in the verdict.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

from benchmark.geometry.numbers import format_exact, sqrt_floor, sqrt_rounded
from benchmark.geometry.polygon import Point


@dataclass(frozen=True)
class Hit:
    """Segment meets obstacle `obstacle`; `witness` is an exact point of segment ∩ obstacle.

    For a robot of radius r > 0 a hit is a segment that comes within r of the obstacle:
    `clearance_sq` is the exact square of the smallest distance between them, `witness` the
    segment's point and `nearest` the obstacle's point of a closest pair. For a point robot
    both are None (and are left out of the JSON, which is as it was before radii).
    """

    obstacle: int
    witness: Point = field(compare=False)
    clearance_sq: Fraction | None = field(default=None, compare=False)
    nearest: Point | None = field(default=None, compare=False)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"obstacle": self.obstacle,
                               "witness": [format_exact(v) for v in self.witness]}
        if self.clearance_sq is not None:
            out["clearance_sq"] = format_exact(self.clearance_sq)
            out["clearance"] = clearance_text(self.clearance_sq)
        if self.nearest is not None:
            out["nearest"] = [format_exact(v) for v in self.nearest]
        return out


@dataclass(frozen=True)
class SegmentCollision:
    """All obstacles one segment hits, in obstacle order."""

    segment: int
    hits: tuple[Hit, ...]


@dataclass(frozen=True)
class Verdict:
    """The checker's exact judgement of one path. Equality ignores witnesses."""

    valid: bool
    starts_in_init: bool
    ends_in_goal: bool
    n_segments: int
    collisions: tuple[SegmentCollision, ...]
    first_collision: int | None
    outside_workspace: tuple[int, ...]
    prefix: tuple[Point, ...]
    workspace_check: bool
    # The robot's radius the verdict was reached for (0: a point robot).
    radius: Fraction = Fraction(0)

    def colliding_pairs(self) -> list[tuple[int, int]]:
        """(segment, obstacle) pairs, sorted."""
        return [(c.segment, h.obstacle) for c in self.collisions for h in c.hits]

    def to_json(self) -> dict[str, Any]:
        """JSON form: exact numbers as decimal strings, or "p/q" when they do not terminate.
        `radius` appears only when it is not 0 (a point robot's verdict is as it always was)."""
        out = {
            "valid": self.valid,
            "starts_in_init": self.starts_in_init,
            "ends_in_goal": self.ends_in_goal,
            "n_segments": self.n_segments,
            "collisions": [
                {
                    "segment": c.segment,
                    "hits": [h.to_json() for h in c.hits],
                }
                for c in self.collisions
            ],
            "first_collision": self.first_collision,
            "outside_workspace": list(self.outside_workspace),
            "prefix": [[format_exact(x), format_exact(y)] for x, y in self.prefix],
            "workspace_check": self.workspace_check,
        }
        if self.radius:
            out["radius"] = format_exact(self.radius)
        return out


@dataclass
class PathFacts:
    """Primitive facts an engine computes about a path; see `assemble_verdict`."""

    starts_in_init: bool
    ends_in_goal: bool
    # One flag per waypoint; all True when the workspace is not checked.
    inside_workspace: list[bool]
    # hits[s] lists (obstacle, witness) for segment s, in obstacle order.
    hits: list[list[tuple[int, Point]]]
    # Whether the first waypoint itself lies in an obstacle (a prefix must be collision-free).
    first_point_collides: bool
    # Each hit's (clearance_sq, nearest), parallel to `hits`, for a robot of radius > 0 (the
    # z3 engine decides without measuring: its clearance_sq is None).
    clearances: list[list[tuple[Fraction | None, Point]]] | None = None
    radius: Fraction = Fraction(0)


CLEARANCE_PLACES = 4


def clearance_text(clearance_sq: Fraction) -> str:
    """The clearance sqrt(clearance_sq) rounded half-even to 4 places, as a decimal string."""
    return format_exact(sqrt_rounded(clearance_sq, CLEARANCE_PLACES))


def clearance_shown(clearance_sq: Fraction, radius: Fraction) -> Fraction:
    """A hit's clearance as words show it beside "the robot needs more than r": r itself for an
    exact touch; otherwise (the clearance is below r) rounded *down* to 4 places, or to more,
    up to 8, while that shows 0, so the printed figure is never r or above it for a miss."""
    if clearance_sq == radius * radius:
        return radius
    for places in range(4, 9):
        shown = sqrt_floor(clearance_sq, places)
        if shown:
            return shown
    return shown


def segments_of(path: Sequence[Point]) -> list[tuple[Point, Point]]:
    """The checked segments: consecutive pairs, or one zero-length segment for one waypoint."""
    if len(path) == 1:
        return [(path[0], path[0])]
    return [(path[i], path[i + 1]) for i in range(len(path) - 1)]


# The verdict's frozen dataclasses built without their generated __init__, which sets each
# field through object.__setattr__ (a Verdict took ~2.8 us, a third of a short path's check):
# the same instance dict in one update. tests/test_checker_edges.py checks that each builds
# exactly the fields, and the object, that the dataclass's own constructor builds.
_new = object.__new__


def _hit(obstacle: int, witness: Point) -> Hit:
    hit = _new(Hit)
    hit.__dict__.update(obstacle=obstacle, witness=witness, clearance_sq=None, nearest=None)
    return hit


def _segment_collision(segment: int, hits: tuple[Hit, ...]) -> SegmentCollision:
    collision = _new(SegmentCollision)
    collision.__dict__.update(segment=segment, hits=hits)
    return collision


def assemble_verdict(path: Sequence[Point], facts: PathFacts, workspace_check: bool) -> Verdict:
    """Build the verdict from an engine's facts. Pure; shared by every engine."""
    if facts.clearances is None:
        collisions = tuple([
            _segment_collision(s, tuple([_hit(o, w) for o, w in hits]))
            for s, hits in enumerate(facts.hits)
            if hits
        ])
    else:
        collisions = tuple([
            _segment_collision(s, tuple([Hit(o, w, sq, near) for (o, w), (sq, near)
                                         in zip(hits, facts.clearances[s], strict=True)]))
            for s, hits in enumerate(facts.hits)
            if hits
        ])
    inside = facts.inside_workspace
    outside: tuple[int, ...] = ()
    if workspace_check and False in inside:  # (a scan in C: most paths stay inside)
        outside = tuple([i for i, ok in enumerate(inside) if not ok])
    # The prefix is the longest w[0..j] that is itself a correct partial path: w[0] in the start
    # set and collision-free, every waypoint so far inside the workspace (when checked), and
    # segments 0..j-1 collision-free. Empty when w[0] already fails.
    prefix: tuple[Point, ...] = ()
    if facts.starts_in_init and not facts.first_point_collides and inside[0]:
        j = 0
        for s in range(len(path) - 1):
            if facts.hits[s] or not inside[s + 1]:
                break
            j = s + 1
        prefix = tuple(path[: j + 1])
    valid = facts.starts_in_init and facts.ends_in_goal and not collisions and not outside
    verdict = _new(Verdict)
    verdict.__dict__.update(
        valid=valid,
        starts_in_init=facts.starts_in_init,
        ends_in_goal=facts.ends_in_goal,
        n_segments=len(facts.hits),
        collisions=collisions,
        first_collision=collisions[0].segment if collisions else None,
        outside_workspace=outside,
        prefix=prefix,
        workspace_check=workspace_check,
        radius=facts.radius,
    )
    return verdict


def without_witnesses(verdict: Verdict) -> Verdict:
    """The verdict with every witness set to (0, 0), for comparisons that ignore witnesses."""
    zero = (Fraction(0), Fraction(0))
    return replace(
        verdict,
        collisions=tuple(
            SegmentCollision(c.segment, tuple(Hit(h.obstacle, zero) for h in c.hits))
            for c in verdict.collisions
        ),
    )
