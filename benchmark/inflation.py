"""Obstacles grown by a disc, and the workspace shrunk by it, as exact certified polygons.

A disc robot of radius r whose centre avoids an obstacle P's Minkowski sum P ⊕ D(r) never
touches P, and one whose centre stays in W ⊖ D(r) never leaves the workspace W. The sum has
round corners, so the oracle plans among polygons that contain it: every edge moved out by r
and every corner cut by bevels, lines tangent to the disc around the vertex at directions at
most 30 degrees apart, which keep the polygon within r / cos 15° (3.5% beyond r) of the
obstacle even at sharp corners, where plain offset edges would meet far out.

The construction runs in floats with a small margin, its vertices are rounded to the
planner's 0.001 grid (outward for an obstacle, inward for the workspace) and hulled; the result
is then *certified exactly*: every vertex of P lies on the inner side of every edge line of the
grown polygon at distance >= r (so the polygon contains P ⊕ D(r)), and every vertex of the
shrunk workspace has its disc inside W (the shrunk polygon is convex, so all of it does). A
certificate that fails retries with a doubled margin. The oracle's paths are then checked by
the exact radius checker as well: valid by construction and by check.
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

from benchmark.errors import PlannerError
from benchmark.geometry.polygon import Point, Polygon, PolygonError, convex_hull, cross
from benchmark.problems.model import ZERO, Problem

GRID = 1000  # the planner's node grid: vertices are multiples of 1 / GRID
FIRST_MARGIN = 0.002  # two grid steps beyond r: survives the rounding that follows
MAX_MARGIN = 0.1
BEVEL_STEP = math.pi / 6  # 30 degrees between a corner's tangent lines (at most)
_COS_STEP = math.sqrt(3) / 2  # cos 30°, from sqrt alone (correctly rounded everywhere)

HalfPlane = tuple[float, float, float]  # (nx, ny, c): nx x + ny y <= c


def _unit(x: float, y: float) -> tuple[float, float]:
    # IEEE basic operations and sqrt only (each correctly rounded), never hypot, atan2, sin or
    # cos, whose results the C library may round differently on another machine: the grown
    # polygons, hence the oracle's paths and the shipped suites, are the same everywhere.
    norm = math.sqrt(x * x + y * y)
    return x / norm, y / norm


def spread(u: tuple[float, float], v: tuple[float, float]) -> list[tuple[float, float]]:
    """Unit directions strictly between unit vectors u and v (a convex turn, less than 180°),
    by repeated bisection until neighbours are at most BEVEL_STEP apart: evenly spaced in angle,
    from u's side to v's, computed with basic operations and sqrt only."""
    if u[0] * v[0] + u[1] * v[1] >= _COS_STEP:
        return []
    mid = _unit(u[0] + v[0], u[1] + v[1])
    return [*spread(u, mid), mid, *spread(mid, v)]


def _grown_halfplanes(polygon: Polygon, offset: float) -> list[HalfPlane]:
    """Each edge line moved out by `offset`, and each corner's bevel `offset` from it."""
    vs = [(float(x), float(y)) for x, y in polygon.vertices]
    n = len(vs)
    normals = []
    for i in range(n):
        (ax, ay), (bx, by) = vs[i], vs[(i + 1) % n]
        normals.append(_unit(by - ay, ax - bx))  # outward: right of a CCW edge
    out: list[HalfPlane] = []
    for i in range(n):
        (ax, ay) = vs[i]
        nx, ny = normals[i]
        out.append((nx, ny, nx * ax + ny * ay + offset))
        # Bevels at vertex i, tangent to the disc at directions spread between the normals of
        # the edges before and after it, at most BEVEL_STEP apart (`spread`): two tangents
        # that far apart meet at r / cos(BEVEL_STEP / 2) from the vertex (3.5% beyond r).
        for ux, uy in spread(normals[i - 1], normals[i]):
            out.append((ux, uy, ux * ax + uy * ay + offset))
    return out


def _clip(points: list[tuple[float, float]], plane: HalfPlane) -> list[tuple[float, float]]:
    """Sutherland-Hodgman against one half-plane, in floats (construction only)."""
    nx, ny, c = plane
    out: list[tuple[float, float]] = []
    for k in range(len(points)):
        p, q = points[k], points[(k + 1) % len(points)]
        fp, fq = nx * p[0] + ny * p[1] - c, nx * q[0] + ny * q[1] - c
        if fp <= 0:
            out.append(p)
        if (fp < 0 < fq) or (fq < 0 < fp):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _rounded(points: list[tuple[float, float]], outward: bool) -> list[Point]:
    """Each point on the grid, rounded away from (outward) or toward the points' centre."""
    cx = sum(x for x, _ in points) / len(points)
    cy = sum(y for _, y in points) / len(points)
    away = math.ceil if outward else math.floor
    back = math.floor if outward else math.ceil
    out = []
    for x, y in points:
        gx = away(x * GRID) if x >= cx else back(x * GRID)
        gy = away(y * GRID) if y >= cy else back(y * GRID)
        out.append((Fraction(gx, GRID), Fraction(gy, GRID)))
    return out


def _line_clear(a: Point, b: Point, p: Point, rr: Fraction) -> bool:
    """p is left of (inside) the directed line a -> b at distance >= r (r^2 = rr)."""
    c = cross(a, b, p)
    ex, ey = b[0] - a[0], b[1] - a[1]
    return c >= 0 and c * c >= rr * (ex * ex + ey * ey)


def contains_grown(grown: Polygon, polygon: Polygon, radius: Fraction) -> bool:
    """Exactly: `grown` contains polygon ⊕ D(radius) (every vertex of `polygon` is inside
    every edge line of `grown` at distance >= radius)."""
    rr = radius * radius
    return all(_line_clear(a, b, v, rr) for a, b in grown.edges for v in polygon.vertices)


def inside_shrunk(shrunk: Polygon, workspace: Polygon, radius: Fraction) -> bool:
    """Exactly: the disc of `radius` around every point of `shrunk` lies in `workspace`."""
    rr = radius * radius
    return all(_line_clear(a, b, v, rr) for a, b in workspace.edges for v in shrunk.vertices)


def _box(polygon: Polygon, pad: float) -> list[tuple[float, float]]:
    x0, x1, y0, y1 = (float(b) for b in polygon.bounds())
    return [(x0 - pad, y0 - pad), (x1 + pad, y0 - pad), (x1 + pad, y1 + pad), (x0 - pad, y1 + pad)]


def grow(polygon: Polygon, radius: Fraction) -> Polygon:
    """A grid polygon containing polygon ⊕ D(radius), tight to a few grid steps (certified)."""
    margin = FIRST_MARGIN
    while margin <= MAX_MARGIN:
        offset = float(radius) + margin
        pts = _box(polygon, 2 * offset + 1)
        for plane in _grown_halfplanes(polygon, offset):
            pts = _clip(pts, plane)
        try:
            grown = Polygon.from_vertices(convex_hull(_rounded(pts, outward=True)))
        except PolygonError:
            grown = None
        if grown is not None and contains_grown(grown, polygon, radius):
            return grown
        margin *= 2
    raise PlannerError(f"could not grow an obstacle by {radius} within a margin of {MAX_MARGIN}")


def shrink(workspace: Polygon, radius: Fraction) -> Polygon | None:
    """A grid polygon inside workspace ⊖ D(radius) (certified), or None when nothing of
    useful size is left."""
    margin = FIRST_MARGIN
    vs = [(float(x), float(y)) for x, y in workspace.vertices]
    while margin <= MAX_MARGIN:
        pts = list(vs)
        n = len(workspace.vertices)
        for i in range(n):
            (ax, ay), (bx, by) = vs[i], vs[(i + 1) % n]
            nx, ny = _unit(by - ay, ax - bx)  # outward
            pts = _clip(pts, (nx, ny, nx * ax + ny * ay - float(radius) - margin))
            if len(pts) < 3:
                return None
        try:
            shrunk = Polygon.from_vertices(convex_hull(_rounded(pts, outward=False)))
        except PolygonError:
            return None
        if inside_shrunk(shrunk, workspace, radius):
            return shrunk
        margin *= 2
    return None


def point_robot_problem(problem: Problem, workspace_check: bool) -> Problem:
    """The point robot's problem whose valid paths are valid for `problem`'s disc: obstacles
    grown by the radius, the workspace (when checked) shrunk by it; the start and goal sets
    are the centre's, unchanged."""
    radius = problem.radius
    obstacles = tuple(grow(o, radius) for o in problem.obstacles)
    workspace = problem.workspace
    if workspace_check:
        shrunk = shrink(problem.workspace, radius)
        if shrunk is None:
            raise PlannerError(f"{problem.id}: a disc of radius {radius} does not fit in the "
                               "workspace")
        workspace = shrunk
    return replace(problem, obstacles=obstacles, workspace=workspace, radius=ZERO)


__all__ = ["contains_grown", "grow", "inside_shrunk", "point_robot_problem", "shrink"]
