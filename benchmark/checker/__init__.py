"""Path verdicts, exactly: `check_path(problem, path)`.

Semantics (closed sets; see docs/checker.md): a path is valid when its first waypoint is in the
start set, its last in the goal set, no segment meets any obstacle (touching collides), and,
with workspace containment on (the default), every waypoint lies in the workspace.

For a disc robot of radius r > 0 (the problem's `radius`, or the `radius` argument), "meets"
is "comes within r of" and the disc around every waypoint must lie in the workspace
(docs/checker.md, "A robot with a body").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from fractions import Fraction

from benchmark.checker.path import parse_path, path_of_loaded
from benchmark.checker.verdict import (
    Hit,
    PathFacts,
    SegmentCollision,
    Verdict,
    assemble_verdict,
)
from benchmark.errors import BadInputError
from benchmark.geometry.polygon import Point
from benchmark.limits import MAX_Z3_PAIRS
from benchmark.problems.model import Problem

ENGINES = ("exact", "z3")
_EXACT_TYPES = frozenset((Fraction, int))


def check_path(
    problem: Problem,
    path: Sequence[Point],
    *,
    engine: str = "exact",
    workspace_check: bool = True,
    radius: Fraction | None = None,
) -> Verdict:
    """The verdict on `path` (exact waypoints, e.g. from `parse_path`) for `problem`, for a
    robot of the problem's radius, or of `radius` when given (an experiment's override)."""
    if not path:
        raise BadInputError("a path needs at least one waypoint")
    for w in path:
        # The exact types are tested first by identity (most waypoints): subclasses of
        # Fraction or int other than bool are accepted too.
        for c in w:
            if type(c) not in _EXACT_TYPES and (isinstance(c, bool)
                                                or not isinstance(c, Fraction | int)):
                raise BadInputError("waypoints must be exact numbers (Fraction or int); read "
                                    "input with parse_path, never through binary floats")
    return check_parsed_path(problem, path, engine=engine, workspace_check=workspace_check,
                             radius=radius)


def check_parsed_path(
    problem: Problem,
    path: Sequence[Point],
    *,
    engine: str = "exact",
    workspace_check: bool = True,
    radius: Fraction | None = None,
) -> Verdict:
    """`check_path` for a path that `parse_path` (or `path_of_loaded`) returned: one or more
    waypoints whose coordinates are all Fractions. The same verdict, without testing every
    coordinate's type again (~0.7 us for 6 waypoints, 3% of a short path's check)."""
    if engine == "z3":
        pairs = max(1, len(path) - 1) * len(problem.obstacles)
        if pairs > MAX_Z3_PAIRS:  # ~0.6 ms a pair: bound the time a path can take
            raise BadInputError(f"the z3 engine checks at most {MAX_Z3_PAIRS:,} segment-obstacle "
                                f"pairs and this path has {pairs:,}; use --engine exact (the "
                                "same verdicts, much faster)")
    r = problem.radius if radius is None else _checked_radius(radius)
    if r:
        facts = _radius_path_facts(engine)(problem, path, workspace_check, r)
    else:
        facts = _path_facts(engine)(problem, path, workspace_check)
    return assemble_verdict(path, facts, workspace_check)


PathFactsOf = Callable[[Problem, Sequence[Point], bool], PathFacts]
_FACTS: dict[str, PathFactsOf] = {}


def _path_facts(engine: str) -> PathFactsOf:
    """The engine's `path_facts`, imported on first use (z3 takes ~0.2 s to import) and then
    remembered: an import statement in every check cost ~1 us, 5% of a short path's check."""
    hit = _FACTS.get(engine)
    if hit is not None:
        return hit
    if engine == "exact":
        from benchmark.checker.exact import path_facts
    elif engine == "z3":
        from benchmark.checker.z3_engine import path_facts  # type: ignore[no-redef]
    else:
        raise BadInputError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    _FACTS[engine] = path_facts
    return path_facts


def _checked_radius(radius: object) -> Fraction:
    """An override radius must be exact (Fraction or int, never a float), >= 0 and a
    terminating decimal, as a problem file's must."""
    from benchmark.geometry.numbers import is_terminating

    if isinstance(radius, bool) or not isinstance(radius, Fraction | int):
        raise BadInputError(f"a robot radius must be an exact number (Fraction or int), not "
                            f"{type(radius).__name__}; read it with problems.io.radius_of")
    value = Fraction(radius)
    if value < 0:
        raise BadInputError(f"a robot radius is >= 0 (got {value})")
    if not is_terminating(value):
        raise BadInputError(f"a robot radius is a terminating decimal (got {value})")
    return value


RadiusPathFactsOf = Callable[[Problem, Sequence[Point], bool, Fraction], PathFacts]


def _radius_path_facts(engine: str) -> RadiusPathFactsOf:
    """The engine's facts for a disc robot."""
    if engine == "exact":
        from benchmark.checker.clearance import radius_path_facts
        return radius_path_facts
    if engine == "z3":
        from benchmark.checker.z3_engine import radius_path_facts as z3_radius_path_facts
        return z3_radius_path_facts
    raise BadInputError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")


__all__ = ["ENGINES", "Hit", "SegmentCollision", "Verdict", "check_parsed_path", "check_path",
           "parse_path", "path_of_loaded"]
