"""Exact clearance for a disc-shaped robot: squared distances in scaled integers, no root.

The robot is a closed disc of radius r whose centre follows the path. A segment collides with
an obstacle when its distance to the obstacle is <= r (equal is a touch, and touching
collides, as for the point robot), and the disc stays in the workspace when every waypoint is
at distance >= r from every edge line on the inner side (the workspace is convex, so the set
of centres that keep the disc inside is the convex polygon those lines bound, and a segment
between two such centres stays in it).

The distance between a segment and a convex polygon it does not meet is attained at a pair in
which one point is a vertex: an endpoint of the segment against an edge of the polygon, or a
vertex of the polygon against the segment. Each candidate's squared distance is a ratio of
integers at the path's common scale (the closest point of a segment to a point has the
rational parameter t = (p - a)·(b - a) / |b - a|^2), so every comparison with r^2 is a
comparison of integer products: no square root, no float. A segment that meets the obstacle
(decided on the point engine's separating axes, with its witness) has clearance 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from benchmark.checker.exact import _clip_midpoint, _in_region, _scaled_path, compile_problem
from benchmark.checker.verdict import PathFacts
from benchmark.geometry.numbers import fraction_of
from benchmark.geometry.polygon import Point, Polygon
from benchmark.problems.model import ZERO, Problem

# A squared distance num / den (den > 0), in units of 1 / scale^2, with the closest pair
# (segment point, obstacle point) as exact Fractions.
Candidate = tuple[int, int, Point, Point]


def _point_segment(px: int, py: int, ax: int, ay: int, bx: int, by: int
                   ) -> tuple[int, int, int, int]:
    """(num, den, tn, td): the squared distance num / den from p to segment [a, b], attained at
    a + (tn / td)(b - a)."""
    dx, dy = bx - ax, by - ay
    ex, ey = px - ax, py - ay
    dd = dx * dx + dy * dy
    t = ex * dx + ey * dy
    if dd == 0 or t <= 0:
        return ex * ex + ey * ey, 1, 0, 1
    if t >= dd:
        fx, fy = px - bx, py - by
        return fx * fx + fy * fy, 1, 1, 1
    c = dx * ey - dy * ex  # |cross|^2 / |d|^2 is the squared distance to the line
    return c * c, dd, t, dd


def _on(ax: int, ay: int, bx: int, by: int, tn: int, td: int, scale: int) -> Point:
    """The exact point a + (tn / td)(b - a), with coordinates over `scale`."""
    den = td * scale
    return (fraction_of(ax * td + tn * (bx - ax), den), fraction_of(ay * td + tn * (by - ay), den))


def segment_clearance(ax: int, ay: int, bx: int, by: int, vertices: Sequence[tuple[int, int]],
                      scale: int) -> Candidate:
    """The smallest squared distance between segment [a, b] and the convex polygon with these
    (scaled, counter-clockwise) vertices, for a segment that does not meet the polygon, with a
    closest pair. Candidates are compared by cross-multiplication, on integers only; the first
    smallest wins, so the witness is deterministic, and only its points become Fractions."""
    best_num, best_den = -1, 1
    best: tuple[int, int, int, int, int] = (0, 0, 0, 0, 1)  # kind, vertex, endpoint, tn, td
    n = len(vertices)
    for i in range(n):
        vx, vy = vertices[i]
        num, den, tn, td = _point_segment(vx, vy, ax, ay, bx, by)
        if best_num < 0 or num * best_den < best_num * den:
            best_num, best_den, best = num, den, (0, i, 0, tn, td)
        wx, wy = vertices[i + 1 - n]  # (i + 1) % n
        num, den, tn, td = _point_segment(ax, ay, vx, vy, wx, wy)
        if num * best_den < best_num * den:
            best_num, best_den, best = num, den, (1, i, 0, tn, td)
        num, den, tn, td = _point_segment(bx, by, vx, vy, wx, wy)
        if num * best_den < best_num * den:
            best_num, best_den, best = num, den, (1, i, 1, tn, td)
    kind, i, end, tn, td = best
    vx, vy = vertices[i]
    if kind == 0:  # a polygon vertex against the segment
        return (best_num, best_den, _on(ax, ay, bx, by, tn, td, scale),
                (fraction_of(vx, scale), fraction_of(vy, scale)))
    wx, wy = vertices[i + 1 - n]
    px, py = (bx, by) if end else (ax, ay)  # a segment endpoint against an edge
    return (best_num, best_den, (fraction_of(px, scale), fraction_of(py, scale)),
            _on(vx, vy, wx, wy, tn, td, scale))


def pair_clearance(a: Point, b: Point, polygon: Polygon) -> tuple[Fraction, Point, Point]:
    """(squared distance, segment point, obstacle point) between the closed segment [a, b] and
    a convex polygon the segment does not meet: a pure function of the geometry, which the
    hints use so that both engines' verdicts give the same prompt."""
    scale = math.lcm(*(c.denominator for p in (a, b, *polygon.vertices) for c in p))
    def ints(p: Point) -> tuple[int, int]:
        return (p[0].numerator * (scale // p[0].denominator),
                p[1].numerator * (scale // p[1].denominator))
    (ax, ay), (bx, by) = ints(a), ints(b)
    num, den, on_segment, on_obstacle = segment_clearance(
        ax, ay, bx, by, [ints(v) for v in polygon.vertices], scale)
    return Fraction(num, den * scale * scale), on_segment, on_obstacle


def radius_path_facts(problem: Problem, path: Sequence[Point], workspace_check: bool,
                      radius: Fraction) -> PathFacts:
    """The exact facts about `path` for a disc robot of `radius` > 0 (see the module text).

    The start and goal conditions are the centre's, as for the point robot; a hit is a
    (segment, obstacle) pair at distance <= radius, with its exact squared clearance and a
    closest pair; a waypoint is outside the workspace when the disc around it is not inside.

    Each pair is first tried on the point engine's separating axes with a margin of r: the
    coordinate axes for all pairs at once (`_near_pairs`), then the obstacle's edge lines and
    the segment's line; a pair they separate by more than r is clear. A pair left is tested for
    meeting as the point engine does (the same axes, no margin: clearance 0, and the point
    engine's witness, the overlap's midpoint), else measured (`segment_clearance`).
    """
    cp = compile_problem(problem)
    xs, ys, scale = _scaled_path(path, math.lcm(cp.lcm, radius.denominator))
    obstacles, (init, goal, workspace) = cp.lines(scale)
    r_scaled = radius.numerator * (scale // radius.denominator)
    rr = r_scaled * r_scaled
    n = len(path)
    ends = [(0, 0)] if n == 1 else [(s, s + 1) for s in range(n - 1)]  # as `segments_of`
    grown, boxes = _grown(problem, obstacles, scale, r_scaled)
    near = _near_pairs(boxes, xs, ys, ends)

    hits: list[list[tuple[int, Point]]] = []
    clearances: list[list[tuple[Fraction | None, Point]]] = []
    for s, (i, j) in enumerate(ends):
        ax, ay, bx, by = xs[i], ys[i], xs[j], ys[j]
        seg_hits: list[tuple[int, Point]] = []
        seg_clear: list[tuple[Fraction | None, Point]] = []
        line: tuple[int, int, int] | None = None
        for o in near[s]:
            edge_lines, vertices = grown[o][4], grown[o][5]
            meets_edges = True  # no edge line has both endpoints strictly outside it
            for a, b, c, margin in edge_lines:
                va = a * ax + b * ay + c
                if va < 0:
                    vb = a * bx + b * by + c
                    if vb < 0:
                        meets_edges = False
                        if va * va > margin and vb * vb > margin:
                            break  # separated by more than r: clear
            else:
                if line is None:
                    la, lb = ay - by, bx - ax
                    line = (la, lb, ax * by - ay * bx)
                la, lb, lc = line
                sides = [la * vx + lb * vy + lc for vx, vy in vertices]
                low, high = min(sides), max(sides)
                if meets_edges and not (low > 0 or high < 0):
                    # The segment meets the obstacle: clearance 0, the point engine's witness.
                    witness = _clip_midpoint(ax, ay, bx, by, obstacles[o][4], scale)
                    seg_hits.append((o, witness))
                    seg_clear.append((ZERO, witness))
                    continue
                reach = rr * (la * la + lb * lb)
                if (low > 0 and low * low > reach) or (high < 0 and high * high > reach):
                    continue  # every vertex beyond r on one side of the segment's line
                num, den, on_segment, on_obstacle = segment_clearance(ax, ay, bx, by, vertices,
                                                                      scale)
                if num <= rr * den:
                    seg_hits.append((o, on_segment))
                    seg_clear.append((fraction_of(num, den * scale * scale), on_obstacle))
        hits.append(seg_hits)
        clearances.append(seg_clear)

    x0, y0 = xs[0], ys[0]
    first_point_collides = any(
        _inside(g[4], x0, y0) or _point_within(x0, y0, g[5], rr) for g in grown
        if g[0] <= x0 <= g[1] and g[2] <= y0 <= g[3])
    if workspace_check:
        lines, box = workspace
        if box is not None:  # an axis-aligned workspace: the disc fits when r inside each side
            lo_x, hi_x = box[0] + r_scaled, box[1] - r_scaled
            lo_y, hi_y = box[2] + r_scaled, box[3] - r_scaled
            inside = [lo_x <= x <= hi_x and lo_y <= y <= hi_y for x, y in zip(xs, ys, strict=True)]
        else:
            inside = [all(_clear_of_line(x, y, line, rr) for line in lines)
                      for x, y in zip(xs, ys, strict=True)]
    else:
        inside = [True] * n
    return PathFacts(_in_region(init, x0, y0), _in_region(goal, xs[-1], ys[-1]), inside, hits,
                     first_point_collides, clearances=clearances, radius=radius)


def _inside(edge_lines: Sequence[tuple[int, int, int, int]], x: int, y: int) -> bool:
    """(x, y) in the closed polygon of these edge lines (none has it strictly outside)."""
    return all(a * x + b * y + c >= 0 for a, b, c, _ in edge_lines)


_INT64_SAFE = 1 << 62  # below this, every value the box test compares fits numpy's int64
# Per obstacle: its box grown by r, its edge lines (a, b, c) with r^2 (a^2 + b^2), its vertices.
Grown = tuple[int, int, int, int, list[tuple[int, int, int, int]], list[tuple[int, int]]]
_GROWN: dict[tuple[int, int, int], tuple[Problem, list[Grown], Any]] = {}


def _grown(problem: Problem, obstacles: Sequence[Any], scale: int, r_scaled: int
           ) -> tuple[list[Grown], Any]:
    """The obstacles' tables for this scale and radius, and their grown boxes as one array
    (int64, or Python integers beyond it), remembered per problem object: a run checks many
    paths against one problem at one radius."""
    key = (id(problem), scale, r_scaled)
    hit = _GROWN.get(key)
    if hit is not None and hit[0] is problem:
        return hit[1], hit[2]
    rr = r_scaled * r_scaled
    grown = [(lo_x - r_scaled, hi_x + r_scaled, lo_y - r_scaled, hi_y + r_scaled,
              [(a, b, c, rr * (a * a + b * b)) for a, b, c in lines], vertices)
             for lo_x, hi_x, lo_y, hi_y, lines, vertices in obstacles]
    boxes: Any = None
    if grown:
        flat = [v for g in grown for v in g[:4]]
        dtype: type = np.int64 if max(map(abs, flat)) < _INT64_SAFE else object
        boxes = np.array(flat, dtype=dtype).reshape(len(grown), 4)
    if len(_GROWN) > 1024:
        _GROWN.clear()
    _GROWN[key] = (problem, grown, boxes)
    return grown, boxes


def _near_pairs(boxes: Any, xs: Sequence[int], ys: Sequence[int],
                ends: Sequence[tuple[int, int]]) -> list[list[int]]:
    """For each segment, the obstacles whose box grown by r its box meets, in obstacle order:
    the coordinate axes of the separating-axis test, all pairs at once in numpy (exact integer
    comparisons; Python integers in an object array beyond int64)."""
    if boxes is None:
        return [[] for _ in ends]
    i = [a for a, _ in ends]
    j = [b for _, b in ends]
    wide = boxes.dtype == object or max(max(xs), -min(xs), max(ys), -min(ys)) >= _INT64_SAFE
    dtype: type = object if wide else np.int64
    x: np.ndarray = np.array(xs, dtype=dtype)
    y: np.ndarray = np.array(ys, dtype=dtype)
    sx0, sx1 = np.minimum(x[i], x[j]), np.maximum(x[i], x[j])
    sy0, sy1 = np.minimum(y[i], y[j]), np.maximum(y[i], y[j])
    g = boxes.astype(object) if wide and boxes.dtype != object else boxes
    near = ((sx1[:, None] >= g[None, :, 0]) & (sx0[:, None] <= g[None, :, 1])
            & (sy1[:, None] >= g[None, :, 2]) & (sy0[:, None] <= g[None, :, 3]))
    out: list[list[int]] = [[] for _ in ends]
    for s, o in zip(*np.nonzero(near), strict=True):
        out[int(s)].append(int(o))
    return out


def _point_within(px: int, py: int, vertices: Sequence[tuple[int, int]], rr: int) -> bool:
    """Whether the point is at distance <= r (r^2 = rr, scaled) of the polygon's boundary; a
    point inside the polygon is already a collision of the point engine."""
    n = len(vertices)
    for i, (vx, vy) in enumerate(vertices):
        wx, wy = vertices[(i + 1) % n]
        num, den, _, _ = _point_segment(px, py, vx, vy, wx, wy)
        if num <= rr * den:
            return True
    return False


def _clear_of_line(x: int, y: int, line: tuple[int, int, int], rr: int) -> bool:
    """Whether (x, y) is on the inner side of the edge line a x + b y + c = 0 at distance >= r:
    a x + b y + c >= 0 and (a x + b y + c)^2 >= r^2 (a^2 + b^2)."""
    a, b, c = line
    value = a * x + b * y + c
    return value >= 0 and value * value >= rr * (a * a + b * b)


__all__ = ["pair_clearance", "radius_path_facts", "segment_clearance"]
