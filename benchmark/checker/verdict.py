"""The verdict on one proposed path, and how engines' raw facts become one.

Both engines compute the same primitive facts (containment of the endpoints and waypoints,
and the segment x obstacle collision matrix with a witness per hit); `assemble_verdict` turns
facts into the verdict, so the two engines can only disagree on a primitive, never on policy.
Indices are 0-based everywhere in the verdict.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from benchmark.geometry.numbers import format_exact
from benchmark.geometry.polygon import Point


@dataclass(frozen=True)
class Hit:
    """Segment meets obstacle `obstacle`; `witness` is an exact point of segment ∩ obstacle."""

    obstacle: int
    witness: Point = field(compare=False)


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

    def colliding_pairs(self) -> list[tuple[int, int]]:
        """(segment, obstacle) pairs, sorted."""
        return [(c.segment, h.obstacle) for c in self.collisions for h in c.hits]

    def to_json(self) -> dict[str, Any]:
        """JSON form: exact numbers as decimal strings, or "p/q" when they do not terminate."""
        return {
            "valid": self.valid,
            "starts_in_init": self.starts_in_init,
            "ends_in_goal": self.ends_in_goal,
            "n_segments": self.n_segments,
            "collisions": [
                {
                    "segment": c.segment,
                    "hits": [
                        {"obstacle": h.obstacle, "witness": [format_exact(v) for v in h.witness]}
                        for h in c.hits
                    ],
                }
                for c in self.collisions
            ],
            "first_collision": self.first_collision,
            "outside_workspace": list(self.outside_workspace),
            "prefix": [[format_exact(x), format_exact(y)] for x, y in self.prefix],
            "workspace_check": self.workspace_check,
        }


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
    hit.__dict__.update(obstacle=obstacle, witness=witness)
    return hit


def _segment_collision(segment: int, hits: tuple[Hit, ...]) -> SegmentCollision:
    collision = _new(SegmentCollision)
    collision.__dict__.update(segment=segment, hits=hits)
    return collision


def assemble_verdict(path: Sequence[Point], facts: PathFacts, workspace_check: bool) -> Verdict:
    """Build the verdict from an engine's facts. Pure; shared by every engine."""
    collisions = tuple([
        _segment_collision(s, tuple([_hit(o, w) for o, w in hits]))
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
    )
    return verdict


def without_witnesses(verdict: Verdict) -> Verdict:
    """The verdict with every witness set to (0, 0), for comparisons that ignore witnesses."""
    from fractions import Fraction

    zero = (Fraction(0), Fraction(0))
    return replace(
        verdict,
        collisions=tuple(
            SegmentCollision(c.segment, tuple(Hit(h.obstacle, zero) for h in c.hits))
            for c in verdict.collisions
        ),
    )
