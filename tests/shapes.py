"""Canonical test shapes and helpers that build exact problems and paths from plain literals.

Coordinates are written as strings (or ints) so that each is the exact decimal it spells;
nothing here ever goes through a binary float.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from fractions import Fraction
from typing import Any

from benchmark.checker import parse_path
from benchmark.geometry.numbers import to_fraction
from benchmark.geometry.polygon import Point, Polygon
from benchmark.problems.io import problem_from_dict, problem_to_dict
from benchmark.problems.model import Problem

Literal = str | int | Fraction
Vertices = Sequence[tuple[Literal, Literal]]

# --- canonical shapes (counter-clockwise unless the name says otherwise) -------------------
UNIT_SQUARE: Vertices = [(0, 0), (1, 0), (1, 1), (0, 1)]
UNIT_SQUARE_CW: Vertices = [(0, 0), (0, 1), (1, 1), (1, 0)]
TRIANGLE: Vertices = [(0, 0), (4, 0), (0, 3)]
# Height 1e-6 over a base of 10: a segment can cross it in a gap far below float resolution.
THIN_SLIVER: Vertices = [(0, 0), ("10", "0"), ("10", "0.000001")]
# Near the coordinate limit with many decimals: scaled integers leave int64 (the fallback).
BIG_POLYGON: Vertices = [
    ("999990.123456789012", "-999990.5"),
    ("999999.987654321098", "-999990.5"),
    ("999999.987654321098", "-999980.25"),
    ("999990.123456789012", "-999980.25"),
]
MANY_DECIMALS: Vertices = [
    ("0.12345678901234567", "0.1"),
    ("0.98765432109876543", "0.10000000000000001"),
    ("0.5", "0.99999999999999999"),
]
# Not convex (a dart), zero area (collinear) and too few vertices: rejected on load.
NON_CONVEX: Vertices = [(0, 0), (4, 0), (2, 1), (2, 4)]
COLLINEAR: Vertices = [(0, 0), (1, 1), (2, 2)]
TWO_VERTICES: Vertices = [(0, 0), (1, 0)]


def exact(value: Literal) -> Fraction:
    """The exact number a literal spells."""
    return to_fraction(value)


def point(x: Literal, y: Literal) -> Point:
    return (exact(x), exact(y))


def polygon(vertices: Vertices) -> Polygon:
    return Polygon.from_vertices([point(x, y) for x, y in vertices])


def box(x0: Literal, y0: Literal, x1: Literal, y1: Literal) -> list[tuple[Literal, Literal]]:
    """The axis-aligned rectangle [x0, x1] x [y0, y1], counter-clockwise."""
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


DEFAULT_GOAL: Vertices = box(4, 4, 5, 5)
DEFAULT_WORKSPACE: Vertices = box(-10, -10, 10, 10)


def problem_dict(
    obstacles: Iterable[Vertices] = (),
    *,
    init: Vertices = UNIT_SQUARE,
    goal: Vertices = DEFAULT_GOAL,
    workspace: Vertices = DEFAULT_WORKSPACE,
    pid: str = "test-problem",
) -> dict[str, Any]:
    """A problem document (as `json` would parse it, numbers left as literals)."""
    def as_list(vs: Vertices) -> list[list[Literal]]:
        return [[x, y] for x, y in vs]

    return {
        "schema_version": 1,
        "id": pid,
        "suite": "random",
        "name": pid,
        "init": as_list(init),
        "goal": as_list(goal),
        "obstacles": [as_list(o) for o in obstacles],
        "workspace": as_list(workspace),
    }


def make_problem(obstacles: Iterable[Vertices] = (), **kwargs: Any) -> Problem:
    """A validated Problem built through `problem_from_dict` (the loader's own path)."""
    return problem_from_dict(problem_dict(obstacles, **kwargs), "<test problem>")


def make_path(*points: tuple[Literal, Literal]) -> tuple[Point, ...]:
    """A path through `parse_path` (bounded, exact): make_path(("0.5", 0), (1, "2.25"))."""
    return parse_path([[str(x), str(y)] for x, y in points], allow_strings=True)


# The problem most semantics tests use: start [0,1]^2, goal [4,5]^2, one obstacle [2,3]^2 and
# the workspace [-10,10]^2.
SQUARE_OBSTACLE: Vertices = box(2, 2, 3, 3)


def simple_problem() -> Problem:
    return make_problem([SQUARE_OBSTACLE])


def map_problem(problem: Problem, f: Callable[[Point], Point], pid: str | None = None) -> Problem:
    """The problem with every vertex moved by f (f must keep convexity: affine maps do)."""
    data = problem_to_dict(problem)

    def move(vs: list[list[Fraction]]) -> list[list[Fraction]]:
        return [list(f((x, y))) for x, y in vs]

    data["init"], data["goal"], data["workspace"] = (
        move(data["init"]), move(data["goal"]), move(data["workspace"])
    )
    data["obstacles"] = [move(o) for o in data["obstacles"]]
    if pid is not None:
        data["id"] = pid
    return problem_from_dict(data, "<mapped problem>")


def swap_start_and_goal(problem: Problem) -> Problem:
    data = problem_to_dict(problem)
    data["init"], data["goal"] = data["goal"], data["init"]
    return problem_from_dict(data, "<swapped problem>")
