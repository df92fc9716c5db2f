#!/usr/bin/env python3
"""How far the disc robot's oracle is from the true shortest path (issue 31).

    python tools/bench_disc_oracle.py [--sides 64] [--suite handcrafted-r --suite random-r]

The true shortest path of a disc of radius r between two points avoids each obstacle's
Minkowski sum with the disc, whose corners are arcs, so no polygon planner reaches it. It is
bracketed by two polygon problems: the sum with a regular polygon *inscribed* in the disc
(smaller obstacles, a larger free space: a lower bound) and with one *circumscribed* about it
(larger obstacles: an upper bound), the workspace shrunk by each likewise. Both are solved
exactly enough for a report by a float visibility graph between the oracle's own first and
last waypoints (its start and goal points, not the whole start and goal sets), so what is
measured is the price of the oracle's grown polygons and clearance, nothing else.

Prints, per problem and per suite, the oracle's length, the two bounds and the oracle's
excess over the upper bound (a floor on how much longer than the true shortest it is) and
over the lower bound (a ceiling). Floats here are for the report only; no verdict uses them.
"""

from __future__ import annotations

import argparse
import heapq
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmark.geometry.polygon import convex_hull  # noqa: E402
from benchmark.planner import path_length  # noqa: E402
from benchmark.problems.suites import load_suite  # noqa: E402

Pt = tuple[float, float]
EPS = 1e-9


def disc_polygon(r: float, sides: int, outer: bool) -> list[Pt]:
    """A regular polygon inscribed in (outer False) or circumscribed about the disc."""
    rho = r / math.cos(math.pi / sides) if outer else r
    return [(rho * math.cos(2 * math.pi * k / sides), rho * math.sin(2 * math.pi * k / sides))
            for k in range(sides)]


def minkowski(polygon: list[Pt], shape: list[Pt]) -> list[Pt]:
    return convex_hull([(x + dx, y + dy) for x, y in polygon for dx, dy in shape])


def shrink(workspace: list[Pt], r: float, sides: int, outer: bool) -> list[tuple[Pt, Pt, float]]:
    """The workspace's edge lines moved in by the support of the disc polygon in each normal:
    (point, inward unit normal, offset) half-planes n . (x - p) >= offset."""
    shape = disc_polygon(r, sides, outer)
    out = []
    n = len(workspace)
    for i in range(n):
        (ax, ay), (bx, by) = workspace[i], workspace[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        norm = math.hypot(ex, ey)
        nx, ny = -ey / norm, ex / norm  # inward for a CCW polygon
        support = max(-(nx * dx + ny * dy) for dx, dy in shape)
        out.append(((ax, ay), (nx, ny), support))
    return out


def inside_shrunk(p: Pt, planes: list[tuple[Pt, Pt, float]]) -> bool:
    return all(n[0] * (p[0] - a[0]) + n[1] * (p[1] - a[1]) >= off - EPS for a, n, off in planes)


def crosses_interior(a: Pt, b: Pt, polygon: list[Pt]) -> bool:
    """Whether the open segment passes through the polygon's interior (touching is allowed)."""
    lo, hi = 0.0, 1.0
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = len(polygon)
    for i in range(n):
        (vx, vy), (wx, wy) = polygon[i], polygon[(i + 1) % n]
        ex, ey = wx - vx, wy - vy
        c0 = ex * (a[1] - vy) - ey * (a[0] - vx)
        c1 = ex * dy - ey * dx
        if abs(c1) < EPS:
            if c0 <= EPS:
                return False
            continue
        t = -c0 / c1
        if c1 > 0:
            lo = max(lo, t)
        else:
            hi = min(hi, t)
        if hi - lo <= 1e-7:
            return False
    return hi - lo > 1e-7


def shortest(start: Pt, goal: Pt, obstacles: list[list[Pt]],
             planes: list[tuple[Pt, Pt, float]]) -> float:
    nodes = [start, goal] + [v for o in obstacles for v in o if inside_shrunk(v, planes)]
    dist = [math.inf] * len(nodes)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = [False] * len(nodes)
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if u == 1:
            return d
        for v in range(len(nodes)):
            if done[v]:
                continue
            if any(crosses_interior(nodes[u], nodes[v], o) for o in obstacles):
                continue
            nd = d + math.dist(nodes[u], nodes[v])
            if nd < dist[v]:
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return math.inf


def bounds(problem, path, sides: int) -> tuple[float, float]:
    r = float(problem.radius)
    start = (float(path[0][0]), float(path[0][1]))
    goal = (float(path[-1][0]), float(path[-1][1]))
    polys = [[(float(x), float(y)) for x, y in o.vertices] for o in problem.obstacles]
    ws = [(float(x), float(y)) for x, y in problem.workspace.vertices]
    out = []
    for outer in (False, True):
        shape = disc_polygon(r, sides, outer)
        out.append(shortest(start, goal, [minkowski(p, shape) for p in polys],
                            shrink(ws, r, sides, outer)))
    return out[0], out[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sides", type=int, default=64)
    parser.add_argument("--suite", action="append", default=None)
    args = parser.parse_args()
    for suite in args.suite or ["handcrafted-r", "random-r"]:
        floors, ceilings = [], []
        for problem in load_suite(suite):
            path = [tuple(map(__import__("fractions").Fraction, w))
                    for w in problem.difficulty["certificate"]]
            length = path_length(path)
            lower, upper = bounds(problem, path, args.sides)
            floor = 100 * (length / upper - 1) if math.isfinite(upper) else math.nan
            ceiling = 100 * (length / lower - 1)
            floors.append(floor)
            ceilings.append(ceiling)
            if suite == "handcrafted-r":
                print(f"  {problem.id:22} r={problem.radius!s:5} oracle {length:8.4f}  true in "
                      f"[{lower:8.4f}, {upper:8.4f}]  excess {floor:5.2f}%..{ceiling:5.2f}%")
        finite = [f for f in floors if math.isfinite(f)]
        print(f"{suite}: {len(floors)} problems; the oracle is longer than the true shortest "
              f"path between its endpoints by at least {sum(finite) / len(finite):.2f}% and at "
              f"most {sum(ceilings) / len(ceilings):.2f}% on average (worst at most "
              f"{max(ceilings):.2f}%), with {args.sides}-gon bounds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
