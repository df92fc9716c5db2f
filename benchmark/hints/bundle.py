"""All the hints of one feedback prompt, built from the problem, the proposal and the config.

Pure and engine-independent: the same problem, proposal and configuration always give the same
hints, whichever engine produced the verdict.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from benchmark.checker.verdict import Verdict
from benchmark.geometry.decimal_text import decimal_text
from benchmark.geometry.polygon import Point
from benchmark.hints.collision import CollisionHint, ContactHit, collision_hint
from benchmark.hints.free_space import FreeSpaceHint, free_space_hint
from benchmark.problems.model import Problem


@dataclass(frozen=True)
class Hints:
    """What a feedback prompt tells the model. `None` means that hint is not configured."""

    previous_path: tuple[Point, ...] | None
    parse_error: str | None
    collision: CollisionHint | None
    prefix: tuple[Point, ...] | None
    free_space: FreeSpaceHint | None
    image_has_path: bool


def build_hints(
    problem: Problem,
    kinds: tuple[str, ...],
    free_space_slices: int,
    path: tuple[Point, ...] | None,
    verdict: Verdict | None,
    parse_error: str | None,
) -> Hints:
    """The hints for the proposal just made (a parsed path with its verdict, or a parse error)."""
    free = free_space_hint(problem, free_space_slices) if "free_space" in kinds else None
    if path is None or verdict is None:
        return Hints(None, parse_error, None, None, free, False)
    collision = collision_hint(problem, path, verdict) if "collision" in kinds else None
    prefix = verdict.prefix if "prefix" in kinds else None
    return Hints(path, None, collision, prefix, free, "image" in kinds)


def _pt(p: Point) -> list[str]:
    return [decimal_text(p[0]), decimal_text(p[1])]


def _hit_json(hit: ContactHit) -> dict[str, Any]:
    out: dict[str, Any] = {"obstacle": hit.obstacle, "contact": _pt(hit.contact)}
    if hit.clearance is not None:  # a disc robot's near miss only: point transcripts unchanged
        out["clearance"] = decimal_text(hit.clearance)
    return out


def hints_to_json(h: Hints) -> dict[str, Any]:
    """The hints as stored in a transcript (1-based numbers, as printed)."""
    out: dict[str, Any] = {
        "parse_error": h.parse_error,
        "collision": None,
        "prefix": None if h.prefix is None else [_pt(p) for p in h.prefix],
        "free_space": None,
        "image_has_path": h.image_has_path,
    }
    if h.collision is not None:
        c = h.collision
        out["collision"] = {
            "starts_in_init": c.starts_in_init,
            "ends_in_goal": c.ends_in_goal,
            "segments": [
                {"segment": s.number, "hits": [_hit_json(x) for x in s.hits]}
                for s in c.segments
            ],
            "outside_workspace": [w.number for w in c.outside],
        }
    if h.free_space is not None:
        out["free_space"] = {
            "axis": h.free_space.axis,
            "lines": [{"value": decimal_text(line.value), "points": [_pt(p) for p in line.points]}
                      for line in h.free_space.lines],
        }
    return out
