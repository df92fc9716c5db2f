"""The `exact` engine: scaled-integer geometry, vectorised with numpy, no float in any decision.

Every coordinate is a decimal, so multiplying by a common denominator L makes all of them
integers. The predicates are signs of integer expressions. Segment [a, b] and a closed convex
polygon P (CCW) are disjoint iff some axis separates them strictly (separating-axis theorem
for compact convex sets: the axes are P's edge normals and the segment's normal):
  * both a and b lie strictly right of one edge of P, or
  * every vertex of P lies strictly on one side of the line ab.
Touching gives no strict separation, so touching is a collision, as the closed semantics need.

Both tests are signs of `cross(e, p - v)` for a directed line v -> v + e and a point p. In
homogeneous coordinates that is the dot product of the line `(v, 1) x (w, 1)` =
`(vy - wy, wx - vx, vx*wy - vy*wx)` with `(px, py, 1)`, so one integer matrix product gives every
point x edge sign at once (`W @ E`), and one more every vertex x segment-line sign (`D @ V`).

Overflow: when every scaled coordinate is below 2**30 in magnitude, each of the three products
in such a dot product is below 2**61 and every partial sum below 3 * 2**61 < 2**63, so numpy
int64 cannot overflow; otherwise the same expressions run on Python integers (numpy object
arrays), which are exact at any size, only slower.

A short path (`SMALL_PATH_WORK`) skips numpy: the same two tests on Python integers, per
waypoint and edge, beat the arrays' fixed cost there.

Polygons are padded to a common width K (a power of two up to 8): a padded slot repeats the
first vertex and carries a zero edge, whose sign is 0, so it neither separates nor excludes.
With K in {1, 2, 4, 8} the "any edge" / "every vertex" reductions over a polygon's K booleans
read them as one unsigned integer (a bool is one byte, 0 or 1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from benchmark.checker.verdict import PathFacts
from benchmark.geometry.numbers import fraction_of
from benchmark.geometry.polygon import Point, Polygon
from benchmark.problems.model import Problem

INT64_SAFE = 1 << 30

# A group of K booleans read as one unsigned integer: nonzero = any, all bytes 1 = all.
_GROUP_VIEW = {1: np.uint8, 2: np.uint16, 4: np.uint32, 8: np.uint64}
_GROUP_ALL = {1: 0x01, 2: 0x0101, 4: 0x01010101, 8: 0x0101010101010101}


def _group_width(sizes: Sequence[int]) -> int:
    """The padded polygon width: the largest size, rounded up to a power of two up to 8."""
    k = max(sizes, default=1)
    for width in (1, 2, 4, 8):
        if k <= width:
            return width
    return k


def _any_groups(mask: np.ndarray, k: int) -> Any:
    """(rows, g * k) booleans -> (rows, g): any of each consecutive group of k."""
    view = _GROUP_VIEW.get(k)
    if view is not None:
        return mask.view(view) != 0
    return mask.reshape(mask.shape[0], -1, k).any(axis=2)


def _all_groups(mask: np.ndarray, k: int) -> Any:
    """(rows, g * k) booleans -> (rows, g): all of each consecutive group of k."""
    view = _GROUP_VIEW.get(k)
    if view is not None:
        return mask.view(view) == _GROUP_ALL[k]
    return mask.reshape(mask.shape[0], -1, k).all(axis=2)


class CompiledPolygons:
    """A list of polygons flattened for vectorised tests at one integer scale."""

    def __init__(self, polygons: Sequence[Polygon]):
        self.polygons = list(polygons)
        verts = [v for p in self.polygons for v in p.vertices]
        self.n_polygons = len(self.polygons)
        sizes = [len(p.vertices) for p in self.polygons]
        self.vertices = verts
        self.lcm = math.lcm(*(c.denominator for v in verts for c in v))  # 1 when there are none
        # Padding to width K: slot i of polygon j is vertex i (i < size) or vertex 0, and the
        # edge of slot i runs to the next vertex (i < size) or is the zero edge v0 -> v0.
        self.width = _group_width(sizes)
        pad: list[int] = []
        pad_next: list[int] = []
        offset = 0
        for size in sizes:
            for i in range(self.width):
                if i < size:
                    pad.append(offset + i)
                    pad_next.append(offset + (i + 1) % size)
                else:
                    pad.append(offset)
                    pad_next.append(offset)
            offset += size
        self.pad_index = np.array(pad)
        self.pad_next = np.array(pad_next)
        self._scaled: dict[object, tuple[np.ndarray, np.ndarray]] = {}
        self._homogeneous: dict[object, tuple[np.ndarray, np.ndarray]] = {}

    def scaled_ints(self, scale: int) -> tuple[list[int], list[int]]:
        """Vertex x and y multiplied by `scale` (which the lcm must divide), as Python ints.
        Not cached: its callers cache what they build from it."""
        xs = [v[0].numerator * (scale // v[0].denominator) for v in self.vertices]
        ys = [v[1].numerator * (scale // v[1].denominator) for v in self.vertices]
        return xs, ys

    def scaled(self, scale: int, dtype: type) -> tuple[np.ndarray, np.ndarray]:
        """Vertex x and y arrays multiplied by `scale` (which the lcm must divide)."""
        key = (scale, dtype)
        hit = self._scaled.get(key)
        if hit is None:
            xs, ys = self.scaled_ints(scale)
            hit = (np.array(xs, dtype=dtype), np.array(ys, dtype=dtype))
            if len(self._scaled) > 8:
                self._scaled.clear()
            self._scaled[key] = hit
        return hit[0], hit[1]

    def max_abs_scaled(self, scale: int) -> int:
        """The largest |coordinate| at this scale, computed without building arrays."""
        xs, ys = self.scaled_ints(scale)
        return max(map(abs, xs + ys), default=0)

    def homogeneous(self, scale: int, dtype: type) -> tuple[np.ndarray, np.ndarray]:
        """(E, V) at this scale, each (3, n_polygons * width), padded as described above.

        Column c of E is the line of slot c's edge, so `[px, py, 1] @ E[:, c]` is
        cross(edge, p - v): > 0 left of the edge, < 0 strictly right. Column c of V is the
        slot's vertex (x, y, 1).
        """
        key = (scale, dtype)
        hit = self._homogeneous.get(key)
        if hit is None:
            xs, ys = self.scaled_ints(scale)
            pv, pw = self.pad_index.tolist(), self.pad_next.tolist()
            vx = [xs[i] for i in pv]
            vy = [ys[i] for i in pv]
            wx = [xs[i] for i in pw]
            wy = [ys[i] for i in pw]
            e: np.ndarray = np.array(
                [[a - b for a, b in zip(vy, wy, strict=True)],
                 [a - b for a, b in zip(wx, vx, strict=True)],
                 [a * d - b * c for a, b, c, d in zip(vx, vy, wx, wy, strict=True)]],
                dtype=dtype,
            ).reshape(3, len(pv))
            v: np.ndarray = np.array([vx, vy, [1] * len(pv)], dtype=dtype).reshape(3, len(pv))
            hit = (e, v)
            if len(self._homogeneous) > 8:
                self._homogeneous.clear()
            self._homogeneous[key] = hit
        return hit

    def homogeneous_from(self, vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(E, V) as in `homogeneous`, from given vertex arrays (aligned with `vertices`)."""
        px, py = vx[self.pad_index], vy[self.pad_index]
        qx, qy = vx[self.pad_next], vy[self.pad_next]
        e = np.stack((py - qy, qx - px, px * qy - py * qx))
        v = np.stack((px, py, np.ones_like(px)))
        return e, v


Lines = list[tuple[int, int, int]]  # (a, b, c): a*x + b*y + c = cross(edge, p - v)
Box = tuple[int, int, int, int]  # min x, max x, min y, max y (scaled integers)
Region = tuple[Lines, Box | None]
# One obstacle for `_small_path_facts`: its bounding box (min x, max x, min y, max y), its edge
# lines and its vertices, flat in one tuple so that the pair loop unpacks it in one step.
SmallObstacle = tuple[int, int, int, int, Lines, list[tuple[int, int]]]
SmallTables = tuple[list[SmallObstacle], list[Region]]  # see CompiledProblem.lines


def _edge_lines(polygon: Polygon, scale: int) -> Lines:
    """The polygon's edge lines at this scale, as the homogeneous columns of `homogeneous`
    (unpadded): a*x + b*y + c > 0 left of the edge, < 0 strictly right (outside)."""
    pts = [(v[0].numerator * (scale // v[0].denominator),
            v[1].numerator * (scale // v[1].denominator)) for v in polygon.vertices]
    out = []
    for i, (vx, vy) in enumerate(pts):
        wx, wy = pts[(i + 1) % len(pts)]
        out.append((vy - wy, wx - vx, vx * wy - vy * wx))
    return out


class CompiledProblem:
    """Everything about a problem the exact engine reuses between calls."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.obstacles = CompiledPolygons(problem.obstacles)
        self.regions = CompiledPolygons([problem.init, problem.goal, problem.workspace])
        self.lcm = math.lcm(self.obstacles.lcm, self.regions.lcm)
        self._max_abs: dict[int, int] = {}
        self._fused: dict[object, tuple[np.ndarray, np.ndarray]] = {}
        self._lines: dict[int, SmallTables] = {}
        # Column split of the fused edge matrix: obstacles first, then the three regions.
        self.n_obstacle_cols = self.obstacles.n_polygons * self.obstacles.width
        # Edge evaluations per waypoint: what the small-path test in `path_facts` weighs.
        self.edges_per_point = sum(len(p.vertices) for p in (*problem.obstacles, problem.init,
                                                              problem.goal, problem.workspace))

    def lines(self, scale: int) -> SmallTables:
        """(per obstacle: bounding box, edge lines and vertices; per region of init, goal and
        workspace: edge lines and box or None) at this scale, as Python integers, for
        `_small_path_facts`."""
        hit = self._lines.get(scale)
        if hit is None:
            problem = self.problem
            obstacles = []
            for o in problem.obstacles:
                vs = [(v[0].numerator * (scale // v[0].denominator),
                       v[1].numerator * (scale // v[1].denominator)) for v in o.vertices]
                obstacles.append((min(x for x, _ in vs), max(x for x, _ in vs),
                                  min(y for _, y in vs), max(y for _, y in vs),
                                  _edge_lines(o, scale), vs))
            # An axis-aligned rectangle (the usual workspace, start and goal set) is tested by
            # four comparisons instead of four edge products: the same closed set.
            regions = [(_edge_lines(r, scale), _as_box(r, scale))
                       for r in (problem.init, problem.goal, problem.workspace)]
            hit = (obstacles, regions)
            if len(self._lines) > 8:
                self._lines.clear()
            self._lines[scale] = hit
        return hit

    def max_abs(self, scale: int) -> int:
        if scale not in self._max_abs:
            self._max_abs[scale] = max(self.obstacles.max_abs_scaled(scale),
                                       self.regions.max_abs_scaled(scale))
        return self._max_abs[scale]

    def fused(self, scale: int, dtype: type) -> tuple[np.ndarray, np.ndarray]:
        """(E, V): obstacle and region edge lines side by side, and the obstacle vertices."""
        key = (scale, dtype)
        hit = self._fused.get(key)
        if hit is None:
            e_obs, v_obs = self.obstacles.homogeneous(scale, dtype)
            e_reg, _ = self.regions.homogeneous(scale, dtype)
            hit = (np.ascontiguousarray(np.concatenate((e_obs, e_reg), axis=1)), v_obs)
            if len(self._fused) > 8:
                self._fused.clear()
            self._fused[key] = hit
        return hit


_CACHE: dict[int, CompiledProblem] = {}
_CACHE_SIZE = 4096


def compile_problem(problem: Problem) -> CompiledProblem:
    """The compiled form of a problem, cached by identity (the cache holds the problem alive)."""
    hit = _CACHE.get(id(problem))
    if hit is not None and hit.problem is problem:
        return hit
    while len(_CACHE) >= _CACHE_SIZE:  # first in, first out
        del _CACHE[next(iter(_CACHE))]
    compiled = CompiledProblem(problem)
    _CACHE[id(problem)] = compiled
    return compiled


def _points(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n, 3) homogeneous points (x, y, 1)."""
    return np.stack((x, y, np.ones_like(x)), axis=1)


def collision_matrix(
    compiled: CompiledPolygons, ax, ay, bx, by, vx, vy
) -> np.ndarray:
    """Boolean (n_segments, n_polygons): segment s meets closed polygon j."""
    n_seg = len(ax)
    if compiled.n_polygons == 0:
        return np.zeros((n_seg, 0), dtype=bool)
    k = compiled.width
    e, v = compiled.homogeneous_from(vx, vy)
    # Edge axes: both endpoints strictly outside (right of) the same edge.
    # (Comparisons give bool arrays for int64 and object operands alike.)
    out_a = _points(ax, ay) @ e < 0
    out_b = _points(bx, by) @ e < 0
    sep = _any_groups(out_a & out_b, k)
    # Segment axis: every vertex strictly on one side of the line ab, (a, 1) x (b, 1).
    line = np.stack((ay - by, bx - ax, ax * by - ay * bx), axis=1)
    side = line @ v
    sep |= _all_groups(side > 0, k)
    sep |= _all_groups(side < 0, k)
    return ~sep


def _clip_midpoint(ax: int, ay: int, bx: int, by: int, lines: Lines, scale: int) -> Point:
    """a + t (b - a) (over `scale`) for t the midpoint of {t in [0, 1] : a + t (b - a) is in
    the polygon of `lines`}, that is of {t : c0 + t c1 >= 0 for every edge}, where c0 =
    cross(edge, a - v) and c1 = cross(edge, b - a).

    The constraint set is known to be non-empty (the segment meets the polygon). An edge with
    c1 = 0 constrains nothing here, so its c0 is not computed. The two coordinates are exact
    Fractions; the rest is integer arithmetic.
    """
    dx, dy = bx - ax, by - ay
    lo_n, lo_d = 0, 1
    hi_n, hi_d = 1, 1
    for a, b, c in lines:
        c1 = a * dx + b * dy
        if c1 > 0:  # t >= -c0/c1
            c0 = a * ax + b * ay + c
            if -c0 * lo_d > lo_n * c1:
                lo_n, lo_d = -c0, c1
        elif c1 < 0:  # t <= -c0/c1 = c0/(-c1)
            c0 = a * ax + b * ay + c
            if c0 * hi_d < hi_n * -c1:
                hi_n, hi_d = c0, -c1
    # t = (lo_n/lo_d + hi_n/hi_d) / 2 = tn / td
    tn = lo_n * hi_d + hi_n * lo_d
    td = 2 * lo_d * hi_d
    den = td * scale
    return (fraction_of(ax * td + tn * dx, den), fraction_of(ay * td + tn * dy, den))


# Below this many waypoint x edge evaluations, plain Python integers beat numpy's per-call
# overhead (measured by tools/bench_checker.py: 5 x 3 runs ~3x faster in Python; 30 x 20 was
# ~2x faster in numpy, and still 1.2x after the Python route's early exits of 2026-12-15).
SMALL_PATH_WORK = 400


def _inside(lines: Lines, x: int, y: int) -> bool:
    for a, b, c in lines:
        if a * x + b * y + c < 0:
            return False
    return True


def _as_box(polygon: Polygon, scale: int) -> Box | None:
    """`polygon` as a scaled box if it is an axis-aligned rectangle, else None."""
    # A validated polygon has no repeated vertex, so four vertices on two x and two y values
    # are the rectangle's four corners.
    xs = {v[0].numerator * (scale // v[0].denominator) for v in polygon.vertices}
    ys = {v[1].numerator * (scale // v[1].denominator) for v in polygon.vertices}
    if len(polygon.vertices) != 4 or len(xs) != 2 or len(ys) != 2:
        return None
    return (min(xs), max(xs), min(ys), max(ys))


def _in_region(region: tuple[Lines, Box | None], x: int, y: int) -> bool:
    lines, box = region
    if box is None:
        return _inside(lines, x, y)
    return box[0] <= x <= box[1] and box[2] <= y <= box[3]


def _in_region_each(region: Region, xs: list[int], ys: list[int]) -> list[bool]:
    """`_in_region` for every waypoint."""
    lines, box = region
    if box is None:
        return [_inside(lines, x, y) for x, y in zip(xs, ys, strict=True)]
    lo_x, hi_x, lo_y, hi_y = box
    return [lo_x <= x <= hi_x and lo_y <= y <= hi_y for x, y in zip(xs, ys, strict=True)]


def _small_path_facts(cp: CompiledProblem, xs: list[int], ys: list[int], scale: int,
                      workspace_check: bool) -> PathFacts:
    """`path_facts` for a short path, with the same predicates on Python integers (exact at any
    size): no padding, no matrices, no overflow bound to watch.

    A pair is first tested on the two coordinate axes (the obstacle's bounding box against the
    segment's, a separating axis like the others, so no verdict changes); most pairs of an LLM's
    path end there. The edge axes are tried one edge at a time, each endpoint's value computed
    only as far as needed, so a separated pair usually stops at its first or second edge.
    """
    obstacles, (init, goal, workspace) = cp.lines(scale)
    n = len(xs)
    x0, y0 = xs[0], ys[0]
    starts_in_init = _in_region(init, x0, y0)
    ends_in_goal = _in_region(goal, xs[-1], ys[-1])
    inside_ws = _in_region_each(workspace, xs, ys) if workspace_check else [True] * n
    first_point_hits = [j for j, (lo_x, hi_x, lo_y, hi_y, lines, _) in enumerate(obstacles)
                        if lo_x <= x0 <= hi_x and lo_y <= y0 <= hi_y
                        and _inside(lines, x0, y0)]
    first_point_collides = bool(first_point_hits)
    if n == 1:
        point = (Fraction(x0, scale), Fraction(y0, scale))
        return PathFacts(starts_in_init, ends_in_goal, inside_ws,
                         [[(j, point) for j in first_point_hits]], first_point_collides)
    hits: list[list[tuple[int, Point]]] = [[] for _ in range(n - 1)]
    bx, by = x0, y0
    for s in range(n - 1):
        ax, ay = bx, by
        bx, by = xs[s + 1], ys[s + 1]
        sx0, sx1 = (ax, bx) if ax <= bx else (bx, ax)
        sy0, sy1 = (ay, by) if ay <= by else (by, ay)
        for j, (lo_x, hi_x, lo_y, hi_y, lines, vertices) in enumerate(obstacles):
            if sx1 < lo_x or sx0 > hi_x or sy1 < lo_y or sy0 > hi_y:
                continue  # coordinate axes: the segment's box misses the obstacle's
            for a, b, c in lines:
                if a * ax + b * ay + c < 0 and a * bx + b * by + c < 0:
                    break  # edge axis: both ends strictly outside one edge
            else:
                # Segment axis: every vertex strictly on one side of the line ab.
                la, lb, lc = ay - by, bx - ax, ax * by - ay * bx
                sides = [la * vx + lb * vy + lc for vx, vy in vertices]
                if min(sides) > 0 or max(sides) < 0:
                    continue
                hits[s].append((j, _clip_midpoint(ax, ay, bx, by, lines, scale)))
    return PathFacts(starts_in_init, ends_in_goal, inside_ws, hits, first_point_collides)


def _scaled_path(path: Sequence[Point], lcm: int) -> tuple[list[int], list[int], int]:
    """(x * L, y * L for each waypoint, L) for L the lcm of `lcm` and every coordinate's
    denominator. A Fraction's two slots are read directly (as `numbers.fraction_of` sets
    them): its `as_integer_ratio` is a Python call per coordinate, a seventh of a short path's
    check. A path with an int coordinate (check_path accepts them) takes that route."""
    try:
        scale = math.lcm(lcm, *{c._denominator for p in path for c in p})  # type: ignore[attr-defined]
        return ([x._numerator * (scale // x._denominator) for x, _ in path],  # type: ignore[attr-defined]
                [y._numerator * (scale // y._denominator) for _, y in path],  # type: ignore[attr-defined]
                scale)
    except AttributeError:
        ratios = [c.as_integer_ratio() for p in path for c in p]  # x0, y0, x1, y1, ...
        scale = math.lcm(lcm, *{d for _, d in ratios})
        scaled = [num * (scale // d) for num, d in ratios]
        return scaled[0::2], scaled[1::2], scale


def path_facts(problem: Problem, path: Sequence[Point], workspace_check: bool) -> PathFacts:
    """The exact engine's primitive facts about `path` (see `assemble_verdict`)."""
    cp = compile_problem(problem)
    n = len(path)
    xs, ys, scale = _scaled_path(path, cp.lcm)
    if n * cp.edges_per_point <= SMALL_PATH_WORK:
        return _small_path_facts(cp, xs, ys, scale, workspace_check)
    biggest = max(cp.max_abs(scale), max(xs), -min(xs), max(ys), -min(ys))
    dtype: type = np.int64 if biggest < INT64_SAFE else object
    e, v = cp.fused(scale, dtype)

    # Every waypoint against every edge line (obstacles', then init's, goal's, workspace's).
    w: np.ndarray = np.array((xs, ys, [1] * n), dtype=dtype).reshape(3, n).T
    cw = w @ e
    neg = cw < 0  # strictly right of the edge (a bool array for either dtype)
    split = cp.n_obstacle_cols

    # Containment in the three regions: no edge has the waypoint strictly outside.
    outside = _any_groups(neg[:, split:], cp.regions.width)
    starts_in_init = not bool(outside[0, 0])
    ends_in_goal = not bool(outside[-1, 1])
    inside_ws = np.logical_not(outside[:, 2]).tolist() if workspace_check else [True] * n

    n_seg = max(n - 1, 1)
    hits: list[list[tuple[int, Point]]] = [[] for _ in range(n_seg)]
    first_point_collides = False
    obs = cp.obstacles
    if obs.n_polygons:
        k = obs.width
        out = neg[:, :split]
        out_first = _any_groups(out[:1], k)
        first_point_collides = not bool(out_first.all())
        if n == 1:
            # One zero-length segment: only the edge axes can separate a point.
            collide = ~out_first
        else:
            sep = _any_groups(out[:-1] & out[1:], k)
            wx, wy = w[:, 0], w[:, 1]
            ax, ay, bx, by = wx[:-1], wy[:-1], wx[1:], wy[1:]
            line: np.ndarray = np.empty((n - 1, 3), dtype=dtype)  # (a, 1) x (b, 1)
            line[:, 0] = ay - by
            line[:, 1] = bx - ax
            line[:, 2] = ax * by - ay * bx
            side = line @ v
            sep |= _all_groups(side > 0, k)
            sep |= _all_groups(side < 0, k)
            collide = ~sep
        seg_idx, obs_idx = np.nonzero(collide)
        if len(seg_idx):
            if n == 1:
                point = (Fraction(xs[0], scale), Fraction(ys[0], scale))
                hits[0] = [(o, point) for o in obs_idx.tolist()]
            else:
                # The witness from the hit obstacle's (unpadded) edge lines, as Python integers.
                obstacle_lines = cp.lines(scale)[0]
                for s, o in zip(seg_idx.tolist(), obs_idx.tolist(), strict=True):
                    hits[s].append((o, _clip_midpoint(xs[s], ys[s], xs[s + 1], ys[s + 1],
                                                      obstacle_lines[o][4], scale)))
    return PathFacts(starts_in_init, ends_in_goal, inside_ws, hits, first_point_collides)
