"""Maps as SVG, written by hand: one base map per problem, then paths drawn over it.

A page defines its problem's base map once (`base_defs`: workspace, grid, start set, goal set
and numbered obstacles, as `<g id="map-base">` in a hidden `<svg>`), and every map on the page
is a small `<svg>` that `<use>`s it and adds its own paths. So a 21-turn episode page carries
the geometry once, and the pages work from file:// (a same-document reference needs no fetch).

Coordinates are written in problem units with y negated (SVG's y points down), rounded to 4
decimals by `formatting.coord`, so the same problem and paths give the same bytes. Stroke widths
are in screen pixels (`vector-effect: non-scaling-stroke`, in the CSS), so a map looks the same
whatever its size. Every function returns `Markup` built only from numbers and fixed class
names: no model text ever reaches an SVG (a problem's name goes through `escape`).

Colours (site.css): start set blue, goal set green, obstacles red, as in the image hint.
Proposals on the episode map go from light grey (the first) to dark grey (the last), drawn in
order so later ones lie on top; a successful final path is black and thicker. On a turn's map
the proposal is dark grey with its colliding segments overdrawn in orange, the contact points
of the collision hint as orange rings, and waypoints outside the workspace as magenta squares.

For a disc robot of radius r (issue 31) only, the base map also has each obstacle's clearance
band (the obstacle grown by r, `inflation.grow`) in light red under the obstacles, and the last
proposal on a map is drawn once more under the paths as the area the disc sweeps: a polyline of
stroke width 2r in problem units with round caps and joins, which is exactly the path's
Minkowski sum with the disc. A point robot's maps are byte for byte what they were.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from markupsafe import Markup, escape

from benchmark.hints.image import grid_step
from benchmark.identity_cache import IdentityCache, by_identity
from benchmark.problems.model import Problem
from benchmark.site import formatting
from benchmark.site.formatting import coord, coord_neg

__all__ = ["DrawnPath", "Frame", "frame", "base_defs", "map_svg", "proposal_grey", "exact_number",
           "exact_path"]

MARGIN = Fraction(1, 25)
BASE_ID = "map-base"

Point = tuple[Fraction, Fraction]


@dataclass(frozen=True)
class Frame:
    """The region a problem's maps show, in problem units (y up)."""

    x0: Fraction
    y0: Fraction
    width: Fraction
    height: Fraction

    @functools.cached_property
    def viewbox(self) -> str:
        return (f"{coord(self.x0)} {coord(-(self.y0 + self.height))} {coord(self.width)} "
                f"{coord(self.height)}")

    @functools.cached_property
    def unit(self) -> Fraction:
        """A length that looks the same on every map: 1/100 of the view's larger side."""
        return max(self.width, self.height) / 100

    def scaled(self, tenths: int) -> str:
        """`coord(unit * tenths / 10)`: a marker size, computed once per frame and size."""
        sizes = self.__dict__.setdefault("_sizes", {})
        if tenths not in sizes:
            sizes[tenths] = coord(self.unit * Fraction(tenths, 10))
        return sizes[tenths]


# Built once per problem per build (see benchmark/identity_cache.py).
_FRAME_CACHE: IdentityCache = {}


def frame(problem: Problem) -> Frame:
    """The workspace's bounding box with a margin of 4% of its larger side all round."""
    return by_identity(_FRAME_CACHE, problem, _frame, limit=4096)


def _frame(problem: Problem) -> Frame:
    xmin, xmax, ymin, ymax = problem.workspace.bounds()
    margin = max(xmax - xmin, ymax - ymin) * MARGIN
    return Frame(xmin - margin, ymin - margin, xmax - xmin + 2 * margin,
                 ymax - ymin + 2 * margin)


def _pt(p: Sequence[Any]) -> str:
    return f"{coord(p[0])},{coord_neg(p[1])}"


def _points(pts: Sequence[Sequence[Any]]) -> str:
    if isinstance(pts, DrawnPath):
        return pts.svg_points
    return " ".join(_pt(p) for p in pts)


class DrawnPath(tuple[Point, ...]):
    """A transcript's path as exact points (a tuple of them) that formats its SVG coordinates
    once: an episode page draws each proposal on two maps, with its waypoint markers, and a
    run's trials repeat the same paths."""

    @functools.cached_property
    def svg_xy(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Each point's x and (negated) y as `coord` writes them."""
        return tuple(coord(p[0]) for p in self), tuple(coord_neg(p[1]) for p in self)

    @functools.cached_property
    def svg_points(self) -> str:
        """The `points` attribute of a polyline through the path."""
        xs, ys = self.svg_xy
        return " ".join(f"{x},{y}" for x, y in zip(xs, ys, strict=True))


def exact_path(path: Sequence[Sequence[str]] | None) -> DrawnPath | None:
    """A transcript's path (decimal or "p/q" strings) as exact points, remembered by its text."""
    if path is None:
        return None
    return _exact_path(tuple((str(x), str(y)) for x, y in path))


@functools.lru_cache(maxsize=1 << 14)
def _exact_path(path: tuple[tuple[str, str], ...]) -> DrawnPath:
    return DrawnPath((exact_number(x), exact_number(y)) for x, y in path)


@functools.lru_cache(maxsize=1 << 16)
def exact_number(text: str) -> Fraction:
    """A transcript's number (decimal or "p/q" text) as a Fraction, cached by the text: the
    same waypoints and witnesses recur across a run's trials and turns."""
    return Fraction(text)


def _grid(problem: Problem) -> str:
    xmin, xmax, ymin, ymax = problem.workspace.bounds()
    step = grid_step(max(xmax - xmin, ymax - ymin))
    lines = []
    k = -(-xmin // step)
    while k * step <= xmax:
        x = coord(k * step)
        lines.append(f"M{x},{coord_neg(ymin)}V{coord_neg(ymax)}")
        k += 1
    k = -(-ymin // step)
    while k * step <= ymax:
        y = coord(-(k * step))
        lines.append(f"M{coord(xmin)},{y}H{coord(xmax)}")
        k += 1
    return f'<path class="grid" d="{"".join(lines)}"/>'


def _centroid(vertices: Sequence[Point]) -> Point:
    n = len(vertices)
    return (sum((v[0] for v in vertices), Fraction(0)) / n,
            sum((v[1] for v in vertices), Fraction(0)) / n)


_BASE_CACHE: IdentityCache = {}


def base_defs(problem: Problem) -> Markup:
    """The hidden `<svg>` that defines the problem's base map, once per page; built once per
    problem per build."""
    return by_identity(_BASE_CACHE, problem, _base_defs, limit=4096)


def clear_caches() -> None:
    """Forget every per-problem and per-number cache (a benchmark's repeated builds start cold,
    as a `site build` command does)."""
    _FRAME_CACHE.clear()
    _BASE_CACHE.clear()
    exact_number.cache_clear()
    _exact_path.cache_clear()

    formatting._coord.cache_clear()


def _base_defs(problem: Problem) -> Markup:
    f = frame(problem)
    parts = [f'<polygon class="ws" points="{_points(problem.workspace.vertices)}"/>',
             _grid(problem),
             f'<polygon class="init" points="{_points(problem.init.vertices)}"/>',
             f'<polygon class="goal" points="{_points(problem.goal.vertices)}"/>']
    size = f.scaled(27)
    if problem.radius:
        from benchmark.inflation import grow

        parts += [f'<polygon class="band" points="{_points(grow(o, problem.radius).vertices)}"/>'
                  for o in problem.obstacles]
    for obstacle in problem.obstacles:
        parts.append(f'<polygon class="obs" points="{_points(obstacle.vertices)}"/>')
    for i, obstacle in enumerate(problem.obstacles, start=1):
        cx, cy = _centroid(obstacle.vertices)
        parts.append(f'<text class="obs-label" x="{coord(cx)}" y="{coord_neg(cy)}" '
                     f'font-size="{size}">{i}</text>')
    return Markup(
        '<svg class="defs" width="0" height="0" aria-hidden="true" focusable="false">'
        f'<defs><g id="{BASE_ID}">{"".join(parts)}</g></defs></svg>')


def proposal_grey(k: int, n: int) -> str:
    """The stroke of proposal k of n: light grey (#c8c8c8) for the first to #4b4b4b for the
    last; a lone proposal gets the dark end."""
    light, dark = 200, 75
    level = dark if n <= 1 else round(light - Fraction((light - dark) * (k - 1), n - 1))
    return f"#{level:02x}{level:02x}{level:02x}"


def _markers(path: Sequence[Point], f: Frame, cls: str) -> str:
    r = f.scaled(6)
    if isinstance(path, DrawnPath):
        xs, ys = path.svg_xy
        return "".join(f'<circle class="{cls}" cx="{x}" cy="{y}" r="{r}"/>'
                       for x, y in zip(xs, ys, strict=True))
    return "".join(f'<circle class="{cls}" cx="{coord(x)}" cy="{coord_neg(y)}" r="{r}"/>'
                   for x, y in path)


def map_svg(problem: Problem, *, proposals: Sequence[Sequence[Point] | None] = (),
            success: bool = False, highlight: Sequence[int] = (),
            contacts: Sequence[Point] = (), outside: Sequence[int] = (),
            oracle: Sequence[Point] | None = None, css_class: str = "map",
            label: str = "") -> Markup:
    """One map: the base map plus paths.

    `proposals` are drawn in order as `polyline.proposal` (None, a parse failure, draws
    nothing); with `success` the last is the black final path. A single proposal with
    `highlight` (0-based colliding segment indices), `contacts` and `outside` (0-based waypoint
    indices) is a turn's map. `oracle` draws the planner's path dashed.
    """
    f = frame(problem)
    drawn = [p for p in proposals if p]
    body = [f'<use href="#{BASE_ID}"/>']
    if problem.radius and drawn:  # the disc swept along the last proposal, under every path
        last = drawn[-1]
        # One waypoint: a zero-length polyline, which round caps draw as the disc itself.
        points = _points(last) if len(last) > 1 else f"{_pt(last[0])} {_pt(last[0])}"
        body.append(f'<polyline class="swept" stroke-width="{coord(2 * problem.radius)}" '
                    f'points="{points}"/>')
    if oracle:
        body.append(f'<polyline class="oracle" points="{_points(oracle)}"/>')
    n = len(proposals)
    for k, path in enumerate(proposals, start=1):
        if not path:
            continue
        final = success and k == n
        cls = "proposal final" if final else "proposal"
        stroke = "#000000" if final else proposal_grey(k, n)
        body.append(f'<polyline class="{cls}" data-k="{k}" stroke="{stroke}" '
                    f'points="{_points(path)}"/>')
    if len(drawn) == 1 and (highlight or contacts or outside):
        path = drawn[0]
        for i in highlight:
            if 0 <= i < len(path) - 1 or (i == 0 and len(path) == 1):
                a, b = path[i], path[min(i + 1, len(path) - 1)]
                body.append(f'<line class="hit" x1="{coord(a[0])}" y1="{coord_neg(a[1])}" '
                            f'x2="{coord(b[0])}" y2="{coord_neg(b[1])}"/>')
        r = f.scaled(14)
        for x, y in contacts:
            body.append(f'<circle class="contact" cx="{coord(x)}" cy="{coord_neg(y)}" r="{r}"/>')
        side = f.unit * 2
        for i in outside:
            if 0 <= i < len(path):
                x, y = path[i]
                body.append(f'<rect class="outside" x="{coord(x - side / 2)}" '
                            f'y="{coord(-y - side / 2)}" width="{coord(side)}" '
                            f'height="{coord(side)}"/>')
    for path in drawn[-1:]:
        body.append(_markers(path, f, "wp"))
    title = f"<title>{escape(label)}</title>" if label else ""
    return Markup(f'<svg class="{css_class}" viewBox="{f.viewbox}" role="img" '
                  f'data-proposals="{len(drawn)}">{title}{"".join(body)}</svg>')
