"""The image hint: a small, byte-stable picture of a map, drawn by a tiny exact rasteriser.

hintbench sends a model a picture of the problem (the paper's "image hint"). It has to be fast,
small and reproducible, so it is drawn here on Pillow's `ImageDraw` rather than with matplotlib
(56-89 ms an image, and its bytes change between versions).

What the picture shows (a square image, `size` x `size` pixels, 384 by default):

* white background; the workspace filled light grey with a dark grey outline;
* light grey grid lines at multiples of a step, across the whole image, so that scale can be
  read without any text (fonts differ between machines, so the image has none). The step is
  1 when the workspace's larger side is <= 30 units, 5 when it is <= 150, and continues
  1-5-10-50-100-... : the smallest such step that gives at most 30 grid intervals. The lines
  x = 0 and y = 0 (the axes) are drawn darker when they are in view;
* the start set filled blue, the goal set green, the obstacles red (drawn last of the sets, so
  an overlap shows red);
* an optional path: black segments 2 px wide and a 5 x 5 black square at each waypoint. The
  parts of a path outside the view are clipped exactly; waypoints outside are not marked.
* for a disc robot of radius r (issue 31) only: the band where its centre must not go (each
  obstacle grown by r, `inflation.grow`, within r / cos 15° of the true rounded band) in light
  red under the obstacles, and the area the disc sweeps along the path (each segment's
  capsule, drawn as the hull of two 32-gons of radius r) in grey, over the band and under the
  obstacles (redrawn on top) and the path. These use two more palette colours (`DISC_PALETTE`),
  so a point robot's image, palette and bytes are what they always were.

The view is the workspace's bounding box, its larger side widened by a margin of 4% at each end,
centred in the square; the y axis points up. The view's corners map to the centres of the
corner pixels, and a point maps to a pixel by exact rational arithmetic rounded once (half to
even) - see `to_pixel` - so pixel placement never depends on floating point. Polygons and
segments are clipped to the view exactly, in the same rational pixel coordinates, before they
are rounded, so coordinates up to 1e6 (or beyond) are safe.

No antialiasing: the image is drawn in palette ("P") mode with the fixed palette `PALETTE`
(exactly the eight colours used) and saved as a 4-bit palette PNG (zlib's run-length strategy),
with no metadata, so the bytes are the same for the same input and the same Pillow build. The
vertices are placed exactly; which pixels a polygon's edges cover is Pillow's own integer-vertex
scan conversion, so a different Pillow version may change a few edge pixels (and the digest).

`MapImage.digest` identifies the picture by its decoded pixels, not its PNG bytes, so a different
PNG encoder cannot break a replay: it is the sha256 of ``f"{width}x{height}:"`` followed by the
image's RGB bytes (row by row, 3 bytes a pixel). `pixel_digest(png)` decodes any PNG and
computes the same value, so ``pixel_digest(image.png) == image.digest``.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction
from typing import Any

from PIL import Image, ImageDraw

from benchmark.geometry.polygon import Point, Polygon, convex_hull
from benchmark.identity_cache import IdentityCache, by_identity
from benchmark.limits import MAX_IMAGE_SIDE
from benchmark.problems.model import Problem

# Pillow gives an image's memory back to the system as soon as the image is freed: its cache of
# freed blocks is off unless PILLOW_BLOCKS_MAX (Pillow's documented variable) asks for one. An
# episode draws a map per turn, so each drawing faulted its pages in afresh; a replay of
# baseline-greedy-all in a fresh process took ~330,000 page faults, most of them that. A few
# kept blocks (a map's are under 1 MB) end it; a user's own PILLOW_BLOCKS_MAX is left alone.
KEPT_IMAGE_BLOCKS = 8
if "PILLOW_BLOCKS_MAX" not in os.environ:
    Image.core.set_blocks_max(KEPT_IMAGE_BLOCKS)

DEFAULT_SIZE = 384
# The view widens the workspace's larger side by this fraction at each end.
MARGIN = Fraction(1, 25)
# At most this many grid intervals across the view's workspace span.
MAX_GRID_LINES = 30
MIN_SIZE = 16

# Palette indices and colours (index order is part of the PNG, not of the digest).
WHITE, WORKSPACE, GRID, DARK, BLUE, GREEN, RED, BLACK = range(8)
PALETTE: tuple[tuple[int, int, int], ...] = (
    (255, 255, 255),  # background
    (236, 236, 236),  # workspace fill
    (204, 204, 204),  # grid lines
    (120, 120, 120),  # axes and workspace outline
    (30, 90, 235),  # start set
    (0, 160, 60),  # goal set
    (225, 30, 30),  # obstacles
    (0, 0, 0),  # path
)
_PALETTE_BYTES = bytes(c for rgb in PALETTE for c in rgb)
BAND, SWEPT = 8, 9
DISC_PALETTE = PALETTE + ((248, 190, 190), (160, 160, 160))  # clearance band, swept disc
_DISC_PALETTE_BYTES = bytes(c for rgb in DISC_PALETTE for c in rgb)
def _ring(sides: int) -> tuple[tuple[float, float], ...]:
    """`sides` (4 x a power of two) unit directions, evenly spaced, by bisection alone."""
    ring = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
    while len(ring) < sides:
        doubled = []
        for k, (ux, uy) in enumerate(ring):
            vx, vy = ring[(k + 1) % len(ring)]
            norm = math.sqrt((ux + vx) ** 2 + (uy + vy) ** 2)
            doubled += [(ux, uy), ((ux + vx) / norm, (uy + vy) / norm)]
        ring = doubled
    return tuple(ring)


_SWEPT_RING = _ring(32)
# PNG compression: zlib's run-length strategy (Z_RLE) suits flat colour runs; it encodes in about
# half the time of the default level 6 and a tenth of level 9 (what `optimize=True` picks), for
# files ~15-25% larger than those, still far below the 12 KB budget (see tools/bench_image.py).
_PNG_OPTIONS: dict[str, Any] = {"compress_level": 9, "compress_type": zlib.Z_RLE}
_MARKER_HALF = 2  # waypoint markers are (2 * _MARKER_HALF + 1) pixels square


@dataclass(frozen=True)
class MapImage:
    """A rendered map: the PNG bytes, the size in pixels and the pixel digest."""

    png: bytes
    width: int
    height: int
    digest: str


@dataclass(frozen=True)
class View:
    """The square region drawn, and how it maps to pixels.

    A point (x, y) goes to the exact pixel-space position ((x - x0) * scale, (y1 - y) * scale):
    (x0, y1) is the view's top-left corner, at the centre of pixel (0, 0), and the view's far
    corner lands on the centre of pixel (size - 1, size - 1).
    """

    x0: Fraction
    y1: Fraction
    span: Fraction  # side of the square view, in problem units
    scale: Fraction  # pixels per unit
    size: int

    @property
    def x1(self) -> Fraction:
        return self.x0 + self.span

    @property
    def y0(self) -> Fraction:
        return self.y1 - self.span


def map_view(problem: Problem, size: int = DEFAULT_SIZE) -> View:
    """The view of a problem: its workspace's bounding box plus margin, square and centred."""
    if not isinstance(size, int) or isinstance(size, bool) or size < MIN_SIZE:
        raise ValueError(f"image size must be an int >= {MIN_SIZE}, not {size!r}")
    xmin, xmax, ymin, ymax = problem.workspace.bounds()
    side = max(xmax - xmin, ymax - ymin)
    span = side * (1 + 2 * MARGIN)
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    return View(x0=cx - span / 2, y1=cy + span / 2, span=span, scale=(size - 1) / span, size=size)


def _pixel_exact(view: View, point: Sequence[Any]) -> tuple[Fraction, Fraction]:
    """The exact, unrounded pixel-space position (column, row) of a point."""
    x, y = point
    return (Fraction(x) - view.x0) * view.scale, (view.y1 - Fraction(y)) * view.scale


def to_pixel(view: View, point: Sequence[Any]) -> tuple[int, int]:
    """The pixel (column, row) of a point: the exact position rounded once, half to even.

    Points outside the view give pixels outside [0, size - 1]; nothing is clamped here.
    """
    u, v = _pixel_exact(view, point)
    return round(u), round(v)


class _Mapper:
    """`to_pixel` on plain integers, for speed; the same exact value, the same rounding.

    With scale = sn/sd, -x0 * scale = bxn/bxd and y1 * scale = byn/byd, a coordinate x = n/d maps
    to u = (n sn bxd + bxn sd d) / (d sd bxd), and y = n/d to v = (-n sn byd + byn sd d) /
    (d sd byd); denominators are positive.
    """

    __slots__ = ("sn", "sd", "bxn", "bxd", "byn", "byd", "hi")

    def __init__(self, view: View) -> None:
        scale, bx, by = view.scale, -view.x0 * view.scale, view.y1 * view.scale
        self.sn, self.sd = scale.numerator, scale.denominator
        self.bxn, self.bxd = bx.numerator, bx.denominator
        self.byn, self.byd = by.numerator, by.denominator
        self.hi = view.size - 1

    def pixel(self, point: Point) -> tuple[int, int] | None:
        """The pixel of a point inside the view ([0, size - 1]^2 in pixel space), else None."""
        x, y = point
        n, d = x.numerator, x.denominator
        un, ud = n * self.sn * self.bxd + self.bxn * self.sd * d, d * self.sd * self.bxd
        n, d = y.numerator, y.denominator
        vn, vd = self.byn * self.sd * d - n * self.sn * self.byd, d * self.sd * self.byd
        hi = self.hi
        if not (0 <= un <= hi * ud and 0 <= vn <= hi * vd):
            return None
        return _round_half_even(un, ud), _round_half_even(vn, vd)


def _round_half_even(n: int, d: int) -> int:
    """round(Fraction(n, d)) for d > 0."""
    q, r = divmod(n, d)
    r2 = 2 * r
    if r2 > d or (r2 == d and q & 1):
        q += 1
    return q


def grid_step(span: Fraction) -> int:
    """The grid step for a workspace whose larger side is `span`: 1, 5, 10, 50, 100, ...

    The smallest step in that sequence with span / step <= 30.
    """
    step = 1
    mult = 5
    while span > MAX_GRID_LINES * step:
        step *= mult
        mult = 2 if mult == 5 else 5
    return step


# --- exact clipping in pixel space ------------------------------------------------------------

Exact = tuple[Fraction, Fraction]


def _clip_polygon(pts: list[Exact], hi: int) -> list[Exact]:
    """Sutherland-Hodgman against the square [0, hi]^2, exact. The input is convex."""
    for axis, bound, keep_low in ((0, 0, False), (0, hi, True), (1, 0, False), (1, hi, True)):
        if not pts:
            break
        out: list[Exact] = []
        n = len(pts)
        for i in range(n):
            a, b = pts[i], pts[(i + 1) % n]
            a_in = a[axis] <= bound if keep_low else a[axis] >= bound
            b_in = b[axis] <= bound if keep_low else b[axis] >= bound
            if a_in:
                out.append(a)
            if a_in != b_in:
                t = (bound - a[axis]) / (b[axis] - a[axis])
                out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
        pts = out
    return pts


def _clip_segment(a: Exact, b: Exact, hi: int) -> tuple[Exact, Exact] | None:
    """Liang-Barsky against the square [0, hi]^2, exact; None when the segment misses it."""
    t0, t1 = Fraction(0), Fraction(1)
    for axis in (0, 1):
        d = b[axis] - a[axis]
        for p, q in ((-d, a[axis]), (d, hi - a[axis])):
            if p == 0:
                if q < 0:
                    return None
                continue
            r = q / p
            if p < 0:
                if r > t1:
                    return None
                if r > t0:
                    t0 = r
            else:
                if r < t0:
                    return None
                if r < t1:
                    t1 = r
    if t0 == 0 and t1 == 1:
        return a, b

    def at(t: Fraction) -> Exact:
        return a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])

    return at(t0), at(t1)


def _rounded(pts: Sequence[Exact]) -> list[tuple[int, int]]:
    return [(round(u), round(v)) for u, v in pts]


# --- drawing -----------------------------------------------------------------------------------


def _polygon_pixels(view: View, mapper: _Mapper, polygon: Polygon) -> list[tuple[int, int]]:
    fast = [mapper.pixel(p) for p in polygon.vertices]
    if all(p is not None for p in fast):
        return fast  # type: ignore[return-value]
    # Some vertex is outside the view: clip exactly, then round.
    pts = [_pixel_exact(view, p) for p in polygon.vertices]
    return _rounded(_clip_polygon(pts, view.size - 1))


def _fill(draw: ImageDraw.ImageDraw, pixels: list[tuple[int, int]], color: int) -> None:
    if not pixels:
        return
    if len(pixels) == 1:
        draw.point(pixels, fill=color)
    else:
        draw.polygon(pixels, fill=color)


def _draw_grid(draw: ImageDraw.ImageDraw, view: View, side: Fraction) -> None:
    step = grid_step(side)
    hi = view.size - 1
    lines: list[tuple[int, int, int]] = []  # (axis, pixel, color)
    k0 = math.ceil(view.x0 / step)
    k1 = math.floor(view.x1 / step)
    for k in range(k0, k1 + 1):
        lines.append((0, round((k * step - view.x0) * view.scale), DARK if k == 0 else GRID))
    k0 = math.ceil(view.y0 / step)
    k1 = math.floor(view.y1 / step)
    for k in range(k0, k1 + 1):
        lines.append((1, round((view.y1 - k * step) * view.scale), DARK if k == 0 else GRID))
    # Grid first, axes on top of it.
    for axis, px, color in sorted(lines, key=lambda line: line[2] == DARK):
        if axis == 0:
            draw.line([(px, 0), (px, hi)], fill=color)
        else:
            draw.line([(0, px), (hi, px)], fill=color)


def _as_exact_point(p: Sequence[Any]) -> Point:
    x, y = p
    for c in (x, y):
        if isinstance(c, (bool, float)) or not isinstance(c, (int, Fraction, Decimal)):
            raise TypeError(f"path coordinates must be exact (int, Fraction, Decimal), not {c!r}")
    return Fraction(x), Fraction(y)


def _draw_path(
    draw: ImageDraw.ImageDraw, view: View, mapper: _Mapper, path: Sequence[Point]
) -> None:
    hi = view.size - 1
    pixels = [mapper.pixel(p) for p in path]
    for i in range(len(path) - 1):
        p0, p1 = pixels[i], pixels[i + 1]
        if p0 is None or p1 is None:
            a, b = _pixel_exact(view, path[i]), _pixel_exact(view, path[i + 1])
            clipped = _clip_segment(a, b, hi)
            if clipped is None:
                continue
            p0, p1 = _rounded(clipped)
        (c0, r0), (c1, r1) = p0, p1
        draw.line([(c0, r0), (c1, r1)], fill=BLACK)
        # The second pixel of thickness, across the segment's major direction (integer only).
        if abs(c1 - c0) >= abs(r1 - r0):
            draw.line([(c0, r0 + 1), (c1, r1 + 1)], fill=BLACK)
        else:
            draw.line([(c0 + 1, r0), (c1 + 1, r1)], fill=BLACK)
    m = _MARKER_HALF
    for pixel in pixels:
        if pixel is not None:
            c, r = pixel
            draw.rectangle([(c - m, r - m), (c + m, r + m)], fill=BLACK)


def _digest_rgb(width: int, height: int, rgb: bytes) -> str:
    h = hashlib.sha256(f"{width}x{height}:".encode())
    h.update(rgb)
    return h.hexdigest()


# A problem's map without a path, per size. The path is drawn last, over everything else, and
# the rest depends on the problem alone: an episode draws one map per turn, and the grid alone
# was a fifth of each drawing.
_BASE_MAPS: IdentityCache = {}


def _base_map(problem: Problem, view: View, mapper: _Mapper) -> Image.Image:
    """The map of the problem without a path: workspace, grid, sets and obstacles (not to be
    drawn on; `render_map` draws on a copy)."""
    return by_identity(_BASE_MAPS, problem, lambda p: _draw_base(p, view, mapper), limit=64,
                       tag=view.size)


def _draw_base(problem: Problem, view: View, mapper: _Mapper) -> Image.Image:
    im = Image.new("P", (view.size, view.size), WHITE)
    im.putpalette(_DISC_PALETTE_BYTES if problem.radius else _PALETTE_BYTES)
    draw = ImageDraw.Draw(im)
    ws = _polygon_pixels(view, mapper, problem.workspace)
    _fill(draw, ws, WORKSPACE)
    xmin, xmax, ymin, ymax = problem.workspace.bounds()
    _draw_grid(draw, view, max(xmax - xmin, ymax - ymin))
    if len(ws) >= 2:
        draw.line(ws + ws[:1], fill=DARK)
    if problem.radius:
        from benchmark.inflation import grow

        for obstacle in problem.obstacles:
            _fill(draw, _polygon_pixels(view, mapper, grow(obstacle, problem.radius)), BAND)
    _fill(draw, _polygon_pixels(view, mapper, problem.goal), GREEN)
    _fill(draw, _polygon_pixels(view, mapper, problem.init), BLUE)
    for obstacle in problem.obstacles:
        _fill(draw, _polygon_pixels(view, mapper, obstacle), RED)
    return im


def _draw_swept(draw: ImageDraw.ImageDraw, view: View, path: Sequence[Point],
                radius: Fraction) -> None:
    """The area a disc of `radius` sweeps along the path, in pixel space (floats, but only IEEE
    basic operations and sqrt, each correctly rounded, so the same pixels on every platform:
    the ring's directions come from bisecting the four axis directions, never sin or cos)."""
    scale, x0, y1 = float(view.scale), float(view.x0), float(view.y1)
    r = float(radius) * scale
    ring = [(r * dx, r * dy) for dx, dy in _SWEPT_RING]
    centres = [((float(x) - x0) * scale, (y1 - float(y)) * scale) for x, y in path]
    pairs = list(zip(centres, centres[1:], strict=False)) or [(centres[0], centres[0])]
    for (ax, ay), (bx, by) in pairs:
        hull = convex_hull([(cx + dx, cy + dy) for cx, cy in ((ax, ay), (bx, by))
                            for dx, dy in ring])
        if len(hull) >= 3:
            draw.polygon([(round(u), round(v)) for u, v in hull], fill=SWEPT)


def render_map(
    problem: Problem, path: Sequence[Sequence[Any]] | None = None, *, size: int = DEFAULT_SIZE
) -> MapImage:
    """Draw a problem (and optionally a path of exact points) as a palette PNG; see the module.

    An empty path draws nothing, like None.
    """
    view = map_view(problem, size)
    mapper = _Mapper(view)
    points = [_as_exact_point(p) for p in path] if path is not None else []

    im = _base_map(problem, view, mapper).copy()
    if points:
        draw = ImageDraw.Draw(im)
        if problem.radius:
            _draw_swept(draw, view, points, problem.radius)
            for obstacle in problem.obstacles:
                _fill(draw, _polygon_pixels(view, mapper, obstacle), RED)
        _draw_path(draw, view, mapper, points)

    buf = io.BytesIO()
    im.save(buf, format="PNG", **_PNG_OPTIONS)
    digest = _digest_rgb(size, size, im.convert("RGB").tobytes())
    png = buf.getvalue()
    if size <= MAX_IMAGE_SIDE:
        if len(_RENDERED) >= 4096:
            _RENDERED.clear()
        _RENDERED[hashlib.sha256(png).digest()] = digest
    return MapImage(png=png, width=size, height=size, digest=digest)


# sha256 of a PNG this process drew -> its pixel digest. PNG is lossless, so decoding those
# bytes gives the pixels the digest was taken from: a request carrying the image (whose
# stored form names it by pixel digest) need not decode it again.
_RENDERED: dict[bytes, str] = {}


def png_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG's IHDR chunk, or None when the bytes are not a PNG."""
    if len(data) < 24 or data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        return None
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def drawn_pixel_digest(png: bytes) -> str | None:
    """`pixel_digest(png)` without decoding, for PNG bytes that `render_map` made in this
    process; None for any other bytes."""
    return _RENDERED.get(hashlib.sha256(png).digest())


def pixel_digest(png: bytes) -> str:
    """The digest of a PNG's decoded pixels, as `MapImage.digest` defines it.

    Images may come from a submitted run, so the size is read from the header first and
    anything over MAX_IMAGE_SIDE a side is refused (ValueError) before a byte is decoded: a
    37 KB PNG can claim 13000x13000 pixels and inflate to gigabytes.
    """
    size = png_size(png)
    if size is None:
        raise ValueError("not a PNG image")
    if not all(0 < side <= MAX_IMAGE_SIDE for side in size):
        raise ValueError(f"a {size[0]}x{size[1]} PNG; images are at most {MAX_IMAGE_SIDE} "
                         "pixels a side")
    with Image.open(io.BytesIO(png)) as im:
        im.load()
        rgb = im.convert("RGB")
        return _digest_rgb(rgb.width, rgb.height, rgb.tobytes())
