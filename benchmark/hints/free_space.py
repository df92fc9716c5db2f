"""The free-space hint: suggested clear points on a few slices between start and goal.

Slice i (i = 1..K) is the vertical line x = cx(I) + i (cx(G) - cx(I)) / (K + 1), where cx is the
x-centre of a set's bounding box; when cx(I) = cx(G) the slices are horizontal lines through the
y-centres instead. On each line, one point per maximal free interval inside the workspace: the
interval's midpoint, printed with the fewest decimals (at most 6) that keep it strictly inside
the interval. These are suggestions; success never depends on using them.

For a disc robot of radius r (issue 31) the same slices are cut through the obstacles grown by
r and the workspace shrunk by it (`benchmark/inflation.py`: certified to contain every point
within r of an obstacle, and to keep the disc inside), so every suggested point is one where
the whole disc fits; each is then verified by the exact radius checker, and one that failed
would be left out. A stretch narrower than the grown polygons' few-grid-step slack is missed:
the hint may say less than the geometry allows, never more.

The paper's framework used one slice at x = xmin(I) + (cx(G) - cx(I)) / 2 (9.0 on the random
problems, where K = 1 here gives 10.0) and tested membership by exact float equality; hintbench
does neither.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction

from benchmark.geometry.numbers import is_terminating, round_half_even
from benchmark.geometry.polygon import Point, Polygon
from benchmark.hints.decimals import shortest_value
from benchmark.problems.model import ZERO, Problem


@dataclass(frozen=True)
class FreeLine:
    value: Fraction  # the x (or y) of the slice
    points: tuple[Point, ...]


@dataclass(frozen=True)
class FreeSpaceHint:
    axis: str  # "x": vertical lines x = value; "y": horizontal lines y = value
    lines: tuple[FreeLine, ...]


def _centre(poly: Polygon, axis: int) -> Fraction:
    values = [v[axis] for v in poly.vertices]
    return (min(values) + max(values)) / 2


def line_interval(poly: Polygon, axis: int, c: Fraction) -> tuple[Fraction, Fraction] | None:
    """The closed interval of the other coordinate where the line {axis = c} meets the polygon."""
    other = 1 - axis
    values: list[Fraction] = []
    verts = poly.vertices
    for i in range(len(verts)):
        p, q = verts[i], verts[(i + 1) % len(verts)]
        lo, hi = sorted((p[axis], q[axis]))
        if not lo <= c <= hi:
            continue
        if p[axis] == q[axis]:
            values.extend((p[other], q[other]))
        else:
            t = (c - p[axis]) / (q[axis] - p[axis])
            values.append(p[other] + t * (q[other] - p[other]))
    if not values:
        return None
    return min(values), max(values)


def free_points_on_line(problem: Problem, axis: int, c: Fraction) -> tuple[Point, ...]:
    """One printable point per maximal free interval of the line {axis = c} in the workspace."""
    span = line_interval(problem.workspace, axis, c)
    if span is None:
        return ()
    blocked = sorted(
        iv for iv in (line_interval(o, axis, c) for o in problem.obstacles) if iv is not None
    )
    # Sweep the closed blocked intervals; the gaps between them (open at obstacle ends) are free.
    free: list[tuple[Fraction, Fraction]] = []
    cursor = span[0]
    for lo, hi in blocked:
        if lo > cursor:
            free.append((cursor, min(lo, span[1])))
        cursor = max(cursor, hi)
        if cursor >= span[1]:
            break
    if cursor < span[1]:
        free.append((cursor, span[1]))
    points = []
    for lo, hi in free:
        if hi <= lo:
            continue
        def strictly_within(v: Fraction, lo: Fraction = lo, hi: Fraction = hi) -> bool:
            return lo < v < hi

        mid = shortest_value((lo + hi) / 2, strictly_within)
        if mid is None:
            continue  # narrower than any 6-decimal point can show
        points.append((c, mid) if axis == 0 else (mid, c))
    return tuple(points)


_CACHE: dict[tuple[int, int], tuple[Problem, FreeSpaceHint]] = {}


def free_space_hint(problem: Problem, slices: int) -> FreeSpaceHint:
    """The free-space hint for a problem; it does not depend on the proposal, so it is
    computed once per problem object and slice count."""
    hit = _CACHE.get((id(problem), slices))
    if hit is not None and hit[0] is problem:
        return hit[1]
    if len(_CACHE) > 1024:
        _CACHE.clear()
    hint = _free_space_hint(problem, slices)
    _CACHE[(id(problem), slices)] = (problem, hint)
    return hint


def _free_space_hint(problem: Problem, slices: int) -> FreeSpaceHint:
    if problem.radius:
        return _disc_free_space_hint(problem, slices)
    axis = 0
    c0, c1 = _centre(problem.init, 0), _centre(problem.goal, 0)
    if c0 == c1:
        axis = 1
        c0, c1 = _centre(problem.init, 1), _centre(problem.goal, 1)
    lines = []
    if c0 != c1:
        for i in range(1, slices + 1):
            c = c0 + i * (c1 - c0) / (slices + 1)
            if not is_terminating(c):  # e.g. thirds: the line must be printable exactly
                c = round_half_even(c, 6)
            lines.append(FreeLine(c, free_points_on_line(problem, axis, c)))
    return FreeSpaceHint("x" if axis == 0 else "y", tuple(lines))


def _disc_free_space_hint(problem: Problem, slices: int) -> FreeSpaceHint:
    """The free-space hint for a disc robot (see the module text)."""
    from benchmark.checker import check_path
    from benchmark.errors import PlannerError
    from benchmark.inflation import point_robot_problem

    try:
        point = point_robot_problem(problem, workspace_check=True)
    except PlannerError:  # the disc fits nowhere in the workspace: no slice has a point
        plain = _free_space_hint(replace(problem, radius=ZERO), slices)
        return FreeSpaceHint(plain.axis, tuple(FreeLine(line.value, ()) for line in plain.lines))
    # The grown problem has the same start and goal sets, hence the same slice lines.
    hint = _free_space_hint(point, slices)
    lines = []
    for line in hint.lines:
        kept = tuple(p for p in line.points
                     if not (v := check_path(problem, (p,))).collisions and not v.outside_workspace)
        lines.append(FreeLine(line.value, kept))
    return FreeSpaceHint(hint.axis, tuple(lines))
