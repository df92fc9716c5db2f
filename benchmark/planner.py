"""The oracle planner: a path that the exact checker has proved valid, or a `PlannerError`.

Method (a visibility graph on an exact grid):

1. **Nodes.** Every obstacle vertex is pushed outward by a clearance eps: a corner of at
   least 60 degrees gets one node on the bisector (the miter point, eps from both edge
   lines); a sharper corner gets one node eps past each edge's end, eps off its line.
   Start nodes are the start set's centroid and each start vertex pulled 10% of the way
   toward it, the same for the part of the set inside the workspace when the set sticks out,
   and points eps off the edges of obstacles that touch the set (its free part may be a
   sliver along such an edge); goal nodes likewise. Every node is rounded to a 0.001 grid,
   so all that follows is exact; a node inside a closed obstacle, outside the workspace (when
   checked), or a start (goal) node outside the start (goal) set is dropped. Any node in the
   start (goal) set may begin (end) the path.
2. **Edges.** Every pair of nodes is tested at once with the exact engine's vectorised
   `collision_matrix` on scaled integers; a segment that touches an obstacle is no edge.
3. **Search.** Dijkstra from every node in the start set to the nearest node in the goal set;
   a level-by-level BFS over the same graph gives a fewest-segments path (an upper bound on the
   minimum segment count). Ties go to the lower node index.
4. **Retry.** With no path, eps is halved down to `MIN_CLEARANCE`; then `PlannerError`. The
   planner never claims a problem is infeasible.
5. **A robot with a body.** For a problem with radius r > 0 the same planner runs on the point
   robot's problem whose obstacles are grown by r and whose workspace is shrunk by it (exact
   certified polygons: `benchmark/inflation.py`), and its paths are then checked by the exact
   radius checker; eps is the clearance beyond the grown obstacles.

Lengths are floats built from IEEE basic operations only (`sqrt` of the correctly rounded
exact squared length, summed in path order), so they are the same on every platform.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from benchmark.checker import check_path
from benchmark.checker.exact import INT64_SAFE, CompiledProblem, collision_matrix, compile_problem
from benchmark.errors import PlannerError
from benchmark.geometry.numbers import format_exact, to_fraction
from benchmark.geometry.polygon import (
    Point,
    Polygon,
    PolygonError,
    contains_point,
    cross,
    point_on,
    polygons_intersect,
)
from benchmark.problems.model import Problem

DEFAULT_CLEARANCE = Fraction(1, 20)  # 0.05: wide enough to survive rounding, narrow enough for Maze
MIN_CLEARANCE = Fraction(1, 1000)  # below this the 0.001 grid itself eats the clearance
GRID = 1000  # node coordinates are multiples of 1/GRID (3 decimals)
PULL = Fraction(1, 10)  # start/goal vertex nodes sit 10% of the way toward the centroid
# A corner of interior angle a has its miter point eps / sin(a / 2) away: at most 2 eps for
# a >= 60 degrees (1 + cos of the normals' angle >= 1/2). Sharper corners get two bevel nodes.
MITER_MIN_DENOMINATOR = 0.5
# Pairs tested per collision_matrix call, bounded so memory stays small on large problems.
MAX_CELLS_PER_CHUNK = 2_000_000

GridPoint = tuple[int, int]  # coordinates in units of 1/GRID


@dataclass(frozen=True)
class Solution:
    """A checked path: the shortest found, and a fewest-segments one, at `clearance`."""

    path: tuple[Point, ...]
    length: float
    n_segments: int
    clearance: Fraction
    fewest_path: tuple[Point, ...]
    fewest_segments: int
    radius: Fraction = Fraction(0)  # the robot's (0: a point)


def path_length(path: Sequence[Point]) -> float:
    """Euclidean length: sqrt of each exact squared length (correctly rounded), summed in order."""
    total = 0.0
    for (x0, y0), (x1, y1) in zip(path, path[1:], strict=False):
        sq = (x1 - x0) ** 2 + (y1 - y0) ** 2
        total += math.sqrt(sq.numerator / sq.denominator)  # int / int is correctly rounded
    return total


# --- nodes -----------------------------------------------------------------------------------


def _unit(dx: float, dy: float) -> tuple[float, float] | None:
    norm = math.sqrt(dx * dx + dy * dy)
    return None if norm == 0.0 else (dx / norm, dy / norm)


def _to_grid(x: float, y: float) -> GridPoint:
    # round() of a float is exact half-to-even on its binary value: platform independent.
    return round(x * GRID), round(y * GRID)


def _exact_to_grid(p: Point) -> GridPoint:
    return round(p[0] * GRID), round(p[1] * GRID)


def offset_nodes(polygon: Polygon, eps: float) -> list[GridPoint]:
    """Grid nodes about eps outside each vertex of a CCW polygon (see the module docstring)."""
    vs = [(float(x), float(y)) for x, y in polygon.vertices]
    n = len(vs)
    out: list[GridPoint] = []
    for i in range(n):
        (ux, uy), (vx, vy), (wx, wy) = vs[i - 1], vs[i], vs[(i + 1) % n]
        t1, d2 = _unit(vx - ux, vy - uy), _unit(wx - vx, wy - vy)
        if t1 is None or d2 is None:  # vertices closer than float resolution
            continue
        n1, n2 = (t1[1], -t1[0]), (d2[1], -d2[0])  # outward normals (right of a CCW edge)
        denom = 1.0 + (n1[0] * n2[0] + n1[1] * n2[1])  # 1 + cos(angle between normals)
        if denom >= MITER_MIN_DENOMINATOR:
            s = eps / denom  # this far along n1 + n2 is eps from both edge lines
            out.append(_to_grid(vx + s * (n1[0] + n2[0]), vy + s * (n1[1] + n2[1])))
        else:  # sharp corner: eps beyond the end of each edge, eps off its line
            out.append(_to_grid(vx + eps * (n1[0] + t1[0]), vy + eps * (n1[1] + t1[1])))
            out.append(_to_grid(vx + eps * (n2[0] - d2[0]), vy + eps * (n2[1] - d2[1])))
    return out


def region_nodes(region: Polygon) -> list[GridPoint]:
    """The centroid, then each vertex pulled PULL of the way toward it, on the grid."""
    c = region.centroid()
    nodes = [_exact_to_grid(c)]
    for v in region.vertices:
        nodes.append(_exact_to_grid((v[0] + PULL * (c[0] - v[0]), v[1] + PULL * (c[1] - v[1]))))
    return nodes


def edge_nodes(obstacle: Polygon, region: Polygon, eps: float) -> list[GridPoint]:
    """Points eps outside each edge of `obstacle` and inside `region` (10%, 50%, 90% along).

    They reach the free part of a start or goal set that an obstacle partly covers, which
    may hold neither the centroid nor a pulled vertex (a sliver along the obstacle's edge).
    """
    ov = [(float(x), float(y)) for x, y in obstacle.vertices]
    rv = [(float(x), float(y)) for x, y in region.vertices]
    out: list[GridPoint] = []
    for k in range(len(ov)):
        (vx, vy), (wx, wy) = ov[k], ov[(k + 1) % len(ov)]
        u = _unit(wx - vx, wy - vy)
        if u is None:
            continue
        px, py = vx + eps * u[1], vy - eps * u[0]  # the edge's start, moved along its normal
        dx, dy = wx - vx, wy - vy
        lo, hi = 0.0, 1.0  # clip p + t d, t in [0, 1], to the region's half-planes
        for m in range(len(rv)):
            (ax, ay), (bx, by) = rv[m], rv[(m + 1) % len(rv)]
            c0 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
            c1 = (bx - ax) * dy - (by - ay) * dx
            if c1 > 0:
                lo = max(lo, -c0 / c1)
            elif c1 < 0:
                hi = min(hi, -c0 / c1)
            elif c0 < 0:
                hi = -1.0
        if lo < hi:
            for f in (0.1, 0.5, 0.9):
                t = lo + f * (hi - lo)
                out.append(_to_grid(px + t * dx, py + t * dy))
    return out


def clip_polygon(region: Polygon, window: Polygon) -> Polygon | None:
    """region ∩ window for convex polygons, exactly (Sutherland-Hodgman); None without area."""
    pts = list(region.vertices)
    for a, b in window.edges:
        clipped: list[Point] = []
        for k in range(len(pts)):
            p, q = pts[k], pts[(k + 1) % len(pts)]
            cp, cq = cross(a, b, p), cross(a, b, q)
            if cp >= 0:
                clipped.append(p)
            if (cp > 0 > cq) or (cp < 0 < cq):
                clipped.append(point_on(p, q, cp / (cp - cq)))
        pts = clipped
        if len(pts) < 3:
            return None
    try:
        return Polygon.from_vertices(list(dict.fromkeys(pts)))
    except PolygonError:
        return None


def _touches(a: Polygon, b: Polygon) -> bool:
    ax0, ax1, ay0, ay1 = a.bounds()
    bx0, bx1, by0, by1 = b.bounds()
    if ax1 < bx0 or bx1 < ax0 or ay1 < by0 or by1 < ay0:  # cheap reject first
        return False
    return polygons_intersect(a, b)


@dataclass(frozen=True)
class _Seeds:
    """Where start (goal) nodes come from: the set, its part inside the workspace, and the
    obstacles that touch it (whose edges get `edge_nodes`). Computed once per solve."""

    regions: tuple[Polygon, ...]
    touching: tuple[Polygon, ...]

    @classmethod
    def of(cls, region: Polygon, problem: Problem, workspace_check: bool) -> _Seeds:
        regions = [region]
        if workspace_check and not all(contains_point(problem.workspace, v)
                                       for v in region.vertices):
            inside = clip_polygon(region, problem.workspace)
            if inside is not None:
                regions.append(inside)
        return cls(tuple(regions), tuple(o for o in problem.obstacles if _touches(region, o)))

    def nodes(self, eps: float) -> list[GridPoint]:
        out = [p for r in self.regions for p in region_nodes(r)]
        for obstacle in self.touching:
            out += [p for r in self.regions for p in edge_nodes(obstacle, r, eps)]
        return out


def _exact(p: GridPoint) -> Point:
    return Fraction(p[0], GRID), Fraction(p[1], GRID)


# --- exact vectorised tests --------------------------------------------------------------------


class _Scaled:
    """The problem and the nodes at one integer scale (the lcm of every denominator)."""

    def __init__(self, cp: CompiledProblem, nodes: Sequence[GridPoint]):
        self.cp = cp
        self.scale = math.lcm(cp.lcm, GRID)
        k = self.scale // GRID
        xs = [x * k for x, _ in nodes]
        ys = [y * k for _, y in nodes]
        biggest = max([cp.max_abs(self.scale), *(abs(c) for c in xs + ys)])
        # Below 2**30 every product of differences fits int64; beyond, exact Python ints.
        self.dtype: type = np.int64 if biggest < INT64_SAFE else object
        self.px, self.py = np.array(xs, dtype=self.dtype), np.array(ys, dtype=self.dtype)
        self.vx, self.vy = cp.obstacles.scaled(self.scale, self.dtype)

    def in_regions(self) -> np.ndarray:
        """(n_nodes, 3) bool: node in closed init, goal, workspace (zero-length segments)."""
        regions = self.cp.regions
        rx, ry = regions.scaled(self.scale, self.dtype)
        return np.asarray(collision_matrix(regions, self.px, self.py, self.px, self.py, rx, ry))

    def in_obstacle(self) -> np.ndarray:
        """(n_nodes,) bool: node in some closed obstacle (a zero-length segment test)."""
        hit = collision_matrix(self.cp.obstacles, self.px, self.py, self.px, self.py,
                               self.vx, self.vy)
        return np.asarray(hit.any(axis=1))

    def blocked(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """(n_pairs,) bool: segment node i -> node j touches some obstacle."""
        out = np.zeros(len(i), dtype=bool)
        if self.cp.obstacles.n_polygons == 0:
            return out
        step = max(1, MAX_CELLS_PER_CHUNK // max(1, len(self.vx)))
        for lo in range(0, len(i), step):
            a, b = i[lo:lo + step], j[lo:lo + step]
            hit = collision_matrix(self.cp.obstacles, self.px[a], self.py[a], self.px[b],
                                   self.py[b], self.vx, self.vy)
            out[lo:lo + step] = hit.any(axis=1)
        return out


# --- graph search ------------------------------------------------------------------------------


def _dijkstra(adj: list[list[tuple[int, float]]], sources: list[int],
              targets: set[int]) -> list[int] | None:
    dist = [math.inf] * len(adj)
    prev = [-1] * len(adj)
    heap = [(0.0, s) for s in sources]
    heapq.heapify(heap)
    for s in sources:
        dist[s] = 0.0
    done = [False] * len(adj)
    while heap:
        d, u = heapq.heappop(heap)  # (distance, index): ties go to the lower index
        if done[u]:
            continue
        done[u] = True
        if u in targets:
            return _walk_back(prev, u)
        for v, w in adj[u]:
            nd = d + w
            if nd < dist[v]:
                dist[v] = nd
                prev[v] = u
                heapq.heappush(heap, (nd, v))
    return None


def _bfs(adj: list[list[tuple[int, float]]], sources: list[int],
         targets: set[int]) -> list[int] | None:
    prev = [-1] * len(adj)
    seen = set(sources)
    frontier = sorted(sources)
    while frontier:
        reached = [u for u in frontier if u in targets]
        if reached:
            return _walk_back(prev, min(reached))
        nxt = []
        for u in frontier:
            for v, _ in adj[u]:
                if v not in seen:
                    seen.add(v)
                    prev[v] = u
                    nxt.append(v)
        frontier = nxt
    return None


def _walk_back(prev: list[int], u: int) -> list[int]:
    out = [u]
    while prev[out[-1]] != -1:
        out.append(prev[out[-1]])
    out.reverse()
    return out


# --- the planner -------------------------------------------------------------------------------


def _attempt(problem: Problem, eps: Fraction, workspace_check: bool, start: _Seeds,
             goal: _Seeds) -> tuple[list[Point], list[Point]] | None:
    """(shortest, fewest) paths at clearance eps, or None when the graph has no path."""
    candidates: list[tuple[GridPoint, int]] = []  # (node, role: 0 start, 1 goal, 2 obstacle)
    candidates += [(p, 0) for p in start.nodes(float(eps))]
    candidates += [(p, 1) for p in goal.nodes(float(eps))]
    for obstacle in problem.obstacles:
        candidates += [(p, 2) for p in offset_nodes(obstacle, float(eps))]
    first_role: dict[GridPoint, int] = {}
    for p, role in candidates:
        first_role.setdefault(p, role)  # the first copy keeps its place (and index)
    nodes = list(first_role)
    scaled = _Scaled(compile_problem(problem), nodes)
    regions = scaled.in_regions()
    in_init, in_goal = regions[:, 0], regions[:, 1]
    keep = ~scaled.in_obstacle()
    if workspace_check:
        keep &= regions[:, 2]
    roles = np.array([first_role[p] for p in nodes])
    keep &= ~((roles == 0) & ~in_init) & ~((roles == 1) & ~in_goal)
    kept = np.flatnonzero(keep)
    sources = [k for k, n in enumerate(kept) if in_init[n]]
    targets = {k for k, n in enumerate(kept) if in_goal[n]}
    if not sources or not targets:
        return None

    grid = [nodes[n] for n in kept]
    i, j = np.triu_indices(len(kept), 1)
    free = ~scaled.blocked(kept[i], kept[j])
    adj: list[list[tuple[int, float]]] = [[] for _ in kept]
    for a, b in zip(i[free].tolist(), j[free].tolist(), strict=True):
        dx, dy = grid[b][0] - grid[a][0], grid[b][1] - grid[a][1]
        w = math.sqrt((dx * dx + dy * dy) / (GRID * GRID))  # == path_length's segment term
        adj[a].append((b, w))
        adj[b].append((a, w))
    for row in adj:
        row.sort()  # neighbours in index order, for deterministic ties
    shortest = _dijkstra(adj, sources, targets)
    if shortest is None:
        return None
    fewest = _bfs(adj, sources, targets)
    assert fewest is not None  # same graph, same reachability

    def points(idx: list[int]) -> list[Point]:
        pts = [_exact(grid[k]) for k in idx]
        return pts * 2 if len(pts) == 1 else pts  # a start node in the goal: a zero-length move

    return points(shortest), points(fewest)


def clearance_schedule(clearance: Fraction | None = None) -> list[Fraction]:
    """The clearances tried in order: the first, then halves down to MIN_CLEARANCE."""
    eps = DEFAULT_CLEARANCE if clearance is None else Fraction(clearance)
    if eps <= 0:
        raise ValueError("clearance must be positive")
    out = [eps]
    while out[-1] / 2 >= MIN_CLEARANCE:
        out.append(out[-1] / 2)
    return out


def solve(problem: Problem, *, workspace_check: bool = True,
          clearance: Fraction | int | str | None = None) -> Solution:
    """A path valid under the closed semantics (checked exactly), or `PlannerError`.

    `clearance` (exact: a Fraction, an int or a decimal string) replaces the first clearance
    tried; halving still goes on down to MIN_CLEARANCE.
    """
    schedule = clearance_schedule(None if clearance is None else to_fraction(clearance))
    if problem.radius:
        return _solve_disc(problem, workspace_check, schedule[0])
    start = _Seeds.of(problem.init, problem, workspace_check)
    goal = _Seeds.of(problem.goal, problem, workspace_check)
    for eps in schedule:
        found = _attempt(problem, eps, workspace_check, start, goal)
        if found is None:
            continue
        shortest, fewest = found
        for path in (shortest, fewest):
            if not check_path(problem, path, workspace_check=workspace_check).valid:
                # Edges were tested by the same engine, so this is a planner bug, not bad input.
                raise PlannerError(f"{problem.id}: internal error, the planner's path failed "
                                   "the exact check; please report it")
        return Solution(
            path=tuple(shortest),
            length=path_length(shortest),
            n_segments=len(shortest) - 1,
            clearance=eps,
            fewest_path=tuple(fewest),
            fewest_segments=len(fewest) - 1,
        )
    floor = min(MIN_CLEARANCE, schedule[-1])
    raise PlannerError(
        f"{problem.id}: no path found with clearance ≥ {format_exact(floor)} "
        f"(tried {', '.join(format_exact(e) for e in schedule)}); this does not prove "
        "that no path exists"
    )


def _solve_disc(problem: Problem, workspace_check: bool, first_clearance: Fraction) -> Solution:
    """`solve` for a disc robot: the point planner among grown obstacles, then the exact radius
    check of both paths."""
    from dataclasses import replace

    from benchmark.inflation import point_robot_problem

    point = point_robot_problem(problem, workspace_check)
    try:
        found = solve(point, workspace_check=workspace_check, clearance=first_clearance)
    except PlannerError as exc:
        raise PlannerError(f"{exc} (for a disc robot of radius {format_exact(problem.radius)}, "
                           "planning among the obstacles grown by it)") from None
    for path in (found.path, found.fewest_path):
        if not check_path(problem, path, workspace_check=workspace_check).valid:
            raise PlannerError(f"{problem.id}: internal error, the planner's path failed the "
                               "exact radius check; please report it")
    return replace(found, radius=problem.radius)


def difficulty_record(solution: Solution, *, workspace_check: bool = True) -> dict[str, Any]:
    """The JSON-ready `difficulty` field for a solution (exact certificate, decimal strings);
    `radius` only for a disc robot."""
    record = {
        "oracle_length": f"{solution.length:.6f}",  # correctly rounded on every platform
        "oracle_segments": solution.n_segments,
        "fewest_segments": solution.fewest_segments,
        "clearance": format_exact(solution.clearance),
        "certificate": [[x, y] for x, y in solution.path],
        "workspace_check": workspace_check,
    }
    if solution.radius:
        record["radius"] = format_exact(solution.radius)
    return record


def difficulty_of(problem: Problem) -> dict[str, Any]:
    """The `difficulty` field of a problem file: the oracle's solution, workspace checked."""
    return difficulty_record(solve(problem, workspace_check=True), workspace_check=True)


__all__ = ["Solution", "clearance_schedule", "difficulty_of", "difficulty_record",
           "path_length", "solve"]
