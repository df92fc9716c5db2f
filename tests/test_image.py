"""The image hint rasteriser: edge cases, known answers, then properties."""

from __future__ import annotations

import io
from fractions import Fraction

import pytest
from PIL import Image

from benchmark.geometry.polygon import Polygon
from benchmark.hints.image import (
    BLACK,
    BLUE,
    DARK,
    GREEN,
    KEPT_IMAGE_BLOCKS,
    PALETTE,
    RED,
    WHITE,
    WORKSPACE,
    MapImage,
    grid_step,
    map_view,
    pixel_digest,
    render_map,
    to_pixel,
)
from benchmark.problems.model import Problem
from benchmark.problems.suites import get_problem, load_suite

F = Fraction


Num = int | Fraction


def pt(x: Num, y: Num) -> tuple[Fraction, Fraction]:
    return F(x), F(y)


def box(x0: Num, y0: Num, x1: Num, y1: Num) -> Polygon:
    return Polygon.from_vertices([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def rgb_at(image: MapImage, pixel: tuple[int, int]) -> tuple[int, int, int]:
    with Image.open(io.BytesIO(image.png)) as im:
        return im.convert("RGB").getpixel(pixel)  # type: ignore[return-value]


def colors_of(image: MapImage) -> set[object]:
    with Image.open(io.BytesIO(image.png)) as im:
        return {c for _, c in im.convert("RGB").getcolors(256) or []}


@pytest.fixture(scope="module")
def easy() -> Problem:
    return get_problem("easy")


EASY_PATH = [pt(F(1, 2), F(1, 2)), pt(F(9, 2), F(3, 2)), pt(F(9, 2), F(9, 2))]


def zigzag(problem: Problem, n: int = 30) -> list[tuple[Fraction, Fraction]]:
    xmin, xmax, ymin, ymax = problem.workspace.bounds()
    return [
        (xmin + (xmax - xmin) * F(i, n - 1), ymin + (ymax - ymin) * F((i * 7) % (n - 1), n - 1))
        for i in range(n)
    ]


# --- named edge cases ------------------------------------------------------------------------


def _blocks_and_maps(given: str | None) -> tuple[int, str]:
    """In a fresh process with PILLOW_BLOCKS_MAX as `given` (None: unset): Pillow's number of
    kept blocks, and a digest of the PNG bytes of maps drawn one after another (so that a
    later one may get a block an earlier one left, with its pixels)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "PILLOW_BLOCKS_MAX"}
    if given is not None:
        env["PILLOW_BLOCKS_MAX"] = given
    code = (
        "import hashlib\n"
        "from PIL import Image\n"
        "from benchmark.hints.image import render_map\n"
        "from benchmark.problems.suites import get_problem\n"
        "h = hashlib.sha256()\n"
        "for pid in ('maze', 'easy', 'box', 'maze', 'easy'):\n"
        "    for size in (384, 200):\n"
        "        h.update(render_map(get_problem(pid), [[0, 0], [3, 2]], size=size).png)\n"
        "print(Image.core.get_blocks_max(), h.hexdigest())\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    return int(out[0]), out[1]


def test_freed_image_blocks_are_kept_unless_the_user_sets_pillows_variable() -> None:
    """A fresh process that imports the renderer keeps KEPT_IMAGE_BLOCKS freed blocks for
    reuse; a PILLOW_BLOCKS_MAX of the user's is Pillow's to apply and stays as given. Reused
    blocks change no byte of a map."""
    kept, maps = _blocks_and_maps(None)
    assert kept == KEPT_IMAGE_BLOCKS > 0
    assert _blocks_and_maps("0") == (0, maps)
    assert _blocks_and_maps("3") == (3, maps)


def test_path_with_one_waypoint_draws_only_its_marker(easy: Problem) -> None:
    plain = render_map(easy)
    one = render_map(easy, [pt(6, -4)])
    assert one.digest != plain.digest
    c, r = to_pixel(map_view(easy), pt(6, -4))
    assert rgb_at(one, (c, r)) == PALETTE[BLACK]
    assert rgb_at(one, (c + 2, r + 2)) == PALETTE[BLACK]
    assert rgb_at(one, (c + 4, r)) != PALETTE[BLACK]


def test_path_far_outside_is_clipped(easy: Problem) -> None:
    plain = render_map(easy)
    # Entirely outside the view: nothing drawn at all.
    away = render_map(easy, [pt(100, 100), pt(200, -300), pt(10**6, 10**6)])
    assert away.digest == plain.digest
    # Crossing the view from far outside: a clipped line, no markers (both ends outside).
    across = render_map(easy, [pt(-(10**6), F(1, 2)), pt(10**6, F(1, 2))])
    assert across.digest != plain.digest
    row = to_pixel(map_view(easy), pt(0, F(1, 2)))[1]
    with Image.open(io.BytesIO(across.png)) as im:
        rgb = im.convert("RGB")
        line = [rgb.getpixel((c, row)) for c in range(rgb.width)]
    assert line.count(PALETTE[BLACK]) == rgb.width


def test_huge_coordinates(easy: Problem) -> None:
    big = F(10**6)
    problem = Problem(
        id="huge",
        suite="handcrafted",
        name="Huge",
        init=box(-big, -big, -big + 10**5, -big + 10**5),
        goal=box(big - 10**5, big - 10**5, big, big),
        obstacles=(
            box(-(10**5), -(10**5), 10**5, 10**5),
            box(big - 1, -big, big + 10**6, -big + 1),  # reaches far past the view: clipped
        ),
        workspace=box(-big, -big, big, big),
    )
    image = render_map(problem, [pt(-big, -big), pt(0, big), pt(big, big), pt(3 * big, -5 * big)])
    assert (image.width, image.height) == (384, 384)
    view = map_view(problem)
    assert rgb_at(image, to_pixel(view, pt(0, 0))) == PALETTE[RED]
    assert rgb_at(image, to_pixel(view, pt(-big + 5 * 10**4, -big + 5 * 10**4))) == PALETTE[BLUE]
    assert grid_step(2 * big) == 10**5
    # A path at the coordinate limit on a small map.
    assert render_map(easy, [pt(-big, big), pt(big, -big)]).digest != render_map(easy).digest


def test_tiny_workspace_and_subpixel_sets() -> None:
    eps = F(1, 10**6)
    problem = Problem(
        id="tiny",
        suite="handcrafted",
        name="Tiny",
        init=box(0, 0, eps, eps),
        goal=box(9 * eps, 9 * eps, 10 * eps, 10 * eps),
        obstacles=(box(4 * eps, 4 * eps, F(41, 10) * eps, F(41, 10) * eps),),
        workspace=box(0, 0, 10 * eps, 10 * eps),
    )
    image = render_map(problem, [pt(0, 0), pt(10**6, 0)])
    assert pixel_digest(image.png) == image.digest


def test_empty_path_is_no_path(easy: Problem) -> None:
    assert render_map(easy, []).png == render_map(easy).png


def test_float_path_is_refused(easy: Problem) -> None:
    with pytest.raises(TypeError):
        render_map(easy, [(0.5, 0.5)])


def test_bad_size(easy: Problem) -> None:
    with pytest.raises(ValueError):
        render_map(easy, size=4)


# --- known answers -----------------------------------------------------------------------------


def test_easy_colors_at_set_centres(easy: Problem) -> None:
    image = render_map(easy)
    view = map_view(easy)
    assert rgb_at(image, to_pixel(view, easy.init.centroid())) == PALETTE[BLUE]
    assert rgb_at(image, to_pixel(view, easy.goal.centroid())) == PALETTE[GREEN]
    for obstacle in easy.obstacles:
        assert rgb_at(image, to_pixel(view, obstacle.centroid())) == PALETTE[RED]
    # Inside the workspace off the grid, and outside the workspace (in the margin).
    assert rgb_at(image, to_pixel(view, pt(F(11, 2), F(-9, 2)))) == PALETTE[WORKSPACE]
    assert rgb_at(image, (2, 200)) == PALETTE[WHITE]
    assert rgb_at(image, (1, 1)) == PALETTE[WHITE]


def test_view_mapping_is_exact(easy: Problem) -> None:
    view = map_view(easy)
    # Workspace [-5, 7]^2: span 12 * 1.08, centred on (1, 1); its corners land on pixel centres.
    assert view.span == F(1296, 100)
    assert to_pixel(view, (view.x0, view.y1)) == (0, 0)
    assert to_pixel(view, (view.x1, view.y0)) == (383, 383)
    assert to_pixel(view, pt(1, 1)) == (round(F(383, 2)), round(F(383, 2)))
    # y points up: a larger y is a smaller row.
    assert to_pixel(view, pt(0, 5))[1] < to_pixel(view, pt(0, 4))[1]


def test_fast_integer_mapping_agrees_with_to_pixel() -> None:
    from benchmark.hints.image import _Mapper

    for pid in ("easy", "canyon", "maze"):
        problem = get_problem(pid)
        view = map_view(problem)
        mapper = _Mapper(view)
        # Exact ties (u = k + 1/2) and ordinary points, including the view's edges and beyond.
        points = [
            (view.x0 + (k + F(1, 2)) / view.scale, view.y1 - (j + F(1, 2)) / view.scale)
            for k, j in ((0, 0), (1, 2), (191, 190), (382, 381))
        ]
        points += [p for poly in (problem.workspace, *problem.obstacles) for p in poly.vertices]
        points += [(view.x0, view.y0), (view.x1, view.y1), (view.x1 + F(1, 10**9), view.y1)]
        for p in points:
            u, v = to_pixel(view, p)
            inside = view.x0 <= p[0] <= view.x1 and view.y0 <= p[1] <= view.y1
            assert mapper.pixel(p) == ((u, v) if inside else None), (pid, p)


def test_axes_are_dark(easy: Problem) -> None:
    image = render_map(easy)
    c, r = to_pixel(map_view(easy), pt(0, F(-9, 2)))
    assert rgb_at(image, (c, r)) == PALETTE[DARK]


def test_path_is_black(easy: Problem) -> None:
    image = render_map(easy, EASY_PATH)
    view = map_view(easy)
    for p in EASY_PATH:
        assert rgb_at(image, to_pixel(view, p)) == PALETTE[BLACK]
    assert rgb_at(image, to_pixel(view, pt(F(9, 2), 3))) == PALETTE[BLACK]  # mid-segment


def test_grid_steps() -> None:
    assert [grid_step(F(s)) for s in (1, 30, 31, 150, 151, 300, 301, 1500, 1501)] == [
        1,
        1,
        5,
        5,
        10,
        10,
        50,
        50,
        100,
    ]


# --- properties ----------------------------------------------------------------------------------


def test_same_input_same_bytes(easy: Problem) -> None:
    a, b = render_map(easy, EASY_PATH), render_map(easy, list(EASY_PATH))
    assert a == b


def test_different_path_different_digest(easy: Problem) -> None:
    other = [*EASY_PATH[:-1], pt(5, 5)]
    assert render_map(easy, EASY_PATH).digest != render_map(easy, other).digest
    assert render_map(easy, EASY_PATH).digest != render_map(easy).digest


def test_digest_is_of_pixels_not_bytes(easy: Problem) -> None:
    image = render_map(easy, EASY_PATH)
    assert pixel_digest(image.png) == image.digest
    # Re-encoded differently (RGB, other compression): same pixels, same digest.
    with Image.open(io.BytesIO(image.png)) as im:
        buf = io.BytesIO()
        im.convert("RGB").save(buf, format="PNG", compress_level=1)
    assert buf.getvalue() != image.png
    assert pixel_digest(buf.getvalue()) == image.digest


def test_png_is_palette_of_used_colors(easy: Problem) -> None:
    image = render_map(easy, EASY_PATH)
    with Image.open(io.BytesIO(image.png)) as im:
        assert im.mode == "P"
        assert im.size == (384, 384)
        assert len(im.getpalette() or []) == 3 * len(PALETTE)
    assert colors_of(image) <= set(PALETTE)


def test_every_handcrafted_problem_with_a_path() -> None:
    for problem in load_suite("handcrafted"):
        for path in (None, zigzag(problem)):
            image = render_map(problem, path)
            assert (image.width, image.height) == (384, 384), problem.id
            assert len(image.png) <= 12 * 1024, (problem.id, len(image.png))
            assert pixel_digest(image.png) == image.digest, problem.id
            assert {PALETTE[BLUE], PALETTE[GREEN]} <= colors_of(image), problem.id


def test_a_drawn_image_s_digest_is_known_without_decoding_and_equals_the_decoded_one():
    import io

    from PIL import Image

    from benchmark.hints.image import drawn_pixel_digest, pixel_digest, render_map
    from benchmark.problems.suites import get_problem

    problem = get_problem("maze")
    first = render_map(problem, [(Fraction(1, 2), Fraction(7, 2)), (Fraction(3), Fraction(3))])
    again = render_map(problem, [(Fraction(1, 2), Fraction(7, 2)), (Fraction(3), Fraction(3))])
    plain = render_map(problem)
    assert again.png == first.png and plain.png != first.png  # the cached base is not drawn on
    for image in (first, plain):
        assert drawn_pixel_digest(image.png) == pixel_digest(image.png) == image.digest
    # The same pixels in other bytes (re-encoded) are not "drawn here": they are decoded.
    with Image.open(io.BytesIO(first.png)) as im:
        buf = io.BytesIO()
        im.convert("RGB").save(buf, format="PNG")
    assert drawn_pixel_digest(buf.getvalue()) is None
    assert pixel_digest(buf.getvalue()) == first.digest
