"""The problem: start set, goal set, obstacles and workspace, all closed convex polygons."""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from benchmark.geometry.polygon import Polygon
from benchmark.problems.canonical import dumps_canonical, polygon_json

SCHEMA_VERSION = 1
ID_PATTERN = re.compile(r"\A[a-z0-9-]+\Z")  # \Z: no trailing newline sneaks through
SUITES = ("handcrafted", "random", "paper-random", "handcrafted-r", "random-r")
ZERO = Fraction(0)


@dataclass(frozen=True)
class Problem:
    """One planning problem. Polygons are exact, validated and counter-clockwise."""

    id: str
    suite: str
    name: str
    init: Polygon
    goal: Polygon
    obstacles: tuple[Polygon, ...]
    workspace: Polygon
    # The robot is a closed disc of this radius whose centre follows the path (issue 31);
    # 0, the default and every point-robot problem, is the paper's point robot.
    radius: Fraction = ZERO
    source: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    difficulty: dict[str, Any] | None = field(default=None, compare=False, hash=False)
    # Non-fatal findings made on load (for example a goal set touching an obstacle).
    warnings: tuple[str, ...] = field(default=(), compare=False, hash=False)

    @property
    def n_obstacles(self) -> int:
        return len(self.obstacles)

    def geometry_hash(self) -> str:
        """sha256 of the exact geometry alone (no id, name or metadata)."""
        return hashlib.sha256(geometry_text(self).encode()).hexdigest()


def geometry_text(problem: Problem) -> str:
    """The canonical text of the geometry alone, for hashing. The robot's radius is part of
    the geometry, written only when it is not 0, so a point robot's text (and hash) is what it
    was before radii existed."""
    doc: dict[str, Any] = {"init": polygon_json(problem.init), "goal": polygon_json(problem.goal),
                           "obstacles": [polygon_json(o) for o in problem.obstacles],
                           "workspace": polygon_json(problem.workspace)}
    if problem.radius:
        doc["radius"] = problem.radius
    return dumps_canonical(doc)
