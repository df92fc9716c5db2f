"""Random problems by the paper's method, reproducible byte for byte on any platform.

For K obstacles (1 <= K <= 10), the field [0, 20]^2 is cut into a g x g grid of tiles, g the
smallest integer with g^2 > K, each tile widened by `TILE_OVERLAP_TENTHS` on every side (and
clipped to the field). K distinct tiles are picked; in each, four random points of the 0.1 grid
form a convex quadrilateral. Start [0, 2]^2, goal [18, 20]^2 and workspace [-2, 22]^2 are fixed
(`generate_varied`, for fine-tuning data only, draws a start and a goal square per instance).

Everything is integer arithmetic in tenths driven by one explicit PRNG (`prng.PRNG_NAME`):

* The stream for `generate(K, count, seed)` is xoshiro256** seeded from `seed` alone (K does
  not enter the seed); instance i is drawn after instances 0..i-1, so a longer run extends a
  shorter one. Use a different seed per K for unrelated suites: the shipped `random` suite is
  `generate(K, 20, seed=K)` for K = 1..5.
* Tiles: `sample_indices(g*g, K)` (partial Fisher-Yates), then sorted; tile t is column
  t % g, row t // g. Within a tile, each point draws x then y with `randint`.
* A quadrilateral is redrawn (same tile, same stream) until its strict convex hull has 4
  vertices (so no three points are collinear) and it does not touch the closed start or goal.
* Each instance is solved by the oracle planner; a draw it cannot solve is redrawn from the
  same stream. The planner's path (on a 0.001 grid) is re-verified exactly as the certificate.
  The files embed that certificate, so a planner change changes their bytes (rerun
  tools/generate_random_suite.py); the geometry changes only if a draw's solvability does.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
from pathlib import Path

from benchmark.checker import check_path
from benchmark.errors import BadInputError, PlannerError
from benchmark.geometry.numbers import format_decimal, round_half_even
from benchmark.geometry.polygon import Polygon, convex_hull, polygons_intersect
from benchmark.planner import Solution, difficulty_record, path_length, solve
from benchmark.problems.io import problem_from_dict, write_problem
from benchmark.problems.model import Problem
from benchmark.problems.prng import PRNG_NAME, Xoshiro256StarStar

# Hyperparameters (integers in tenths of a unit; the 0.1 grid is the paper's resolution).
FIELD_TENTHS = 200  # tiles cover [0, 20]^2
TILE_OVERLAP_TENTHS = 10  # each tile reaches 1.0 into its neighbours, so obstacles may overlap
WORKSPACE_TENTHS = (-20, 220)  # [-2, 22]^2: a free margin around the field
START_TENTHS = (0, 20)  # [0, 2]^2
GOAL_TENTHS = (180, 200)  # [18, 20]^2
# `generate_varied` (fine-tuning data only): 2 x 2 start and goal squares whose lower-left
# corners lie on the 0.1 grid in [-1.5, 19.5], so each square is inside [-1.5, 21.5]^2, half a
# unit clear of the workspace's edge; centres at least 10 apart, half the field's side, so a
# path always has room for obstacles between them.
VARIED_SIDE_TENTHS = 20
VARIED_CORNER_TENTHS = (-15, 195)
VARIED_MIN_DISTANCE_TENTHS = 100
MAX_OBSTACLES = 10
MAX_COUNT = 10_000
# The disc robot's radii (issue 31): `random-r` draws one per instance, `handcrafted-r` takes
# the largest its oracle still solves.
RADII = (Fraction(1, 10), Fraction(1, 4), Fraction(1, 2), Fraction(1))
CERTIFICATE_DECIMALS = 3
# Safety valves: with these geometries a quadrilateral is accepted within a few draws and the
# planner solves every draw it was tried on, so hitting a cap means a bug, not bad luck.
MAX_QUAD_DRAWS = 10_000
MAX_INSTANCE_DRAWS = 100
MAX_CERTIFICATE_TRIES = 4

TenthPoint = tuple[int, int]


def tiles_per_side(obstacles: int) -> int:
    """The smallest g with g * g > K."""
    g = 1
    while g * g <= obstacles:
        g += 1
    return g


def tile_bounds(t: int, g: int) -> tuple[int, int, int, int]:
    """(x0, x1, y0, y1) in tenths of tile t (column t % g, row t // g), overlap included."""
    def span(k: int) -> tuple[int, int]:
        lo = FIELD_TENTHS * k // g - TILE_OVERLAP_TENTHS
        hi = FIELD_TENTHS * (k + 1) // g + TILE_OVERLAP_TENTHS
        return max(lo, 0), min(hi, FIELD_TENTHS)

    x0, x1 = span(t % g)
    y0, y1 = span(t // g)
    return x0, x1, y0, y1


def _square(lo: int, hi: int) -> Polygon:
    return _polygon([(lo, lo), (hi, lo), (hi, hi), (lo, hi)])


def _polygon(tenths: list[TenthPoint]) -> Polygon:
    return Polygon.from_vertices([(Fraction(x, 10), Fraction(y, 10)) for x, y in tenths])


START = _square(*START_TENTHS)
GOAL = _square(*GOAL_TENTHS)
WORKSPACE = _square(*WORKSPACE_TENTHS)


def draw_quadrilateral(rng: Xoshiro256StarStar, tile: int, g: int,
                       clear: tuple[Polygon, ...] = (START, GOAL)) -> Polygon:
    """Four grid points in the tile, redrawn until convex, 4 vertices and clear of `clear`
    (the start and goal sets)."""
    x0, x1, y0, y1 = tile_bounds(tile, g)
    for _ in range(MAX_QUAD_DRAWS):
        points = []
        for _ in range(4):
            x = rng.randint(x0, x1)
            y = rng.randint(y0, y1)
            points.append((x, y))
        hull = convex_hull(points)
        if len(hull) != 4:
            continue
        quad = _polygon(hull)
        if any(polygons_intersect(quad, c) for c in clear):
            continue
        return quad
    raise RuntimeError(f"tile {tile}: no acceptable quadrilateral in {MAX_QUAD_DRAWS} draws")


def _problem(obstacles: list[Polygon], index: int, width: int, k: int, seed: int, g: int,
             redraws: int, endpoints: tuple[Polygon, Polygon] | None = None,
             radius: Fraction | None = None) -> Problem:
    ii = str(index).rjust(width, "0")
    init, goal = endpoints or (START, GOAL)
    prefix = "vrand" if endpoints else "rrand" if radius is not None else "rand"
    disc = f" (disc r = {format_decimal(radius)})" if radius is not None else ""
    doc = {
        "schema_version": 1,
        "id": f"{prefix}-k{k}-{ii}",
        "suite": "random-r" if radius is not None else "random",
        "name": f"Random {k} obstacle{'s' if k > 1 else ''} #{ii}{disc}",
        "init": [list(v) for v in init.vertices],
        "goal": [list(v) for v in goal.vertices],
        "obstacles": [[list(v) for v in o.vertices] for o in obstacles],
        "workspace": [list(v) for v in WORKSPACE.vertices],
        "source": {
            "generator": "hintbench",
            "seed": seed,
            "obstacles": k,
            "index": index,
            "prng": PRNG_NAME,
            "coordinate_grid": "0.1",
            "tiles_per_side": g,
            "tile_overlap": "1",
            "redraws": redraws,
        },
        "difficulty": None,
    }
    if endpoints:  # only then, so the fixed-endpoint files keep their bytes
        doc["source"]["endpoints"] = "varied"  # type: ignore[index]
    if radius is not None:  # likewise: a point robot's file has no radius key
        doc["radius"] = radius
        doc["source"]["radii"] = [format_decimal(r) for r in RADII]  # type: ignore[index]
    return problem_from_dict(doc, f"generated {prefix}-k{k}-{ii}")


def certify(problem: Problem) -> Solution:
    """The oracle's solution, its path rounded to 3 decimals and re-verified exactly.

    When the rounded path fails, solve again with double the clearance (room for rounding).
    """
    solution = solve(problem, workspace_check=True)
    for _ in range(MAX_CERTIFICATE_TRIES):
        rounded = tuple((round_half_even(x, CERTIFICATE_DECIMALS),
                         round_half_even(y, CERTIFICATE_DECIMALS)) for x, y in solution.path)
        if rounded == solution.path or check_path(problem, rounded).valid:
            return solution if rounded == solution.path else _with_path(solution, rounded)
        solution = solve(problem, workspace_check=True, clearance=2 * solution.clearance)
    raise PlannerError(f"{problem.id}: no certificate survives rounding to "
                       f"{CERTIFICATE_DECIMALS} decimals")


def _with_path(solution: Solution, path: tuple) -> Solution:
    return replace(solution, path=path, length=path_length(path), n_segments=len(path) - 1)


def _check_args(obstacles: int, count: int, seed: int) -> None:
    for name, value in (("obstacles", obstacles), ("count", count), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise BadInputError(f"{name} must be an integer, got {value!r}")
    if not 1 <= obstacles <= MAX_OBSTACLES:
        raise BadInputError(f"obstacles must be between 1 and {MAX_OBSTACLES}, got {obstacles}")
    if not 1 <= count <= MAX_COUNT:
        raise BadInputError(f"count must be between 1 and {MAX_COUNT}, got {count}")
    if not 0 <= seed < 1 << 64:
        raise BadInputError(f"seed must be in [0, 2**64), got {seed}")


def generate(obstacles: int, count: int, seed: int) -> list[Problem]:
    """`count` solvable problems with `obstacles` obstacles each, from stream `seed`."""
    return _generate(obstacles, count, seed, varied=False)


def generate_disc(obstacles: int, count: int, seed: int) -> list[Problem]:
    """As `generate`, for a disc robot: after its obstacles, every instance draws its radius
    from `RADII` (uniformly, from the same stream), and it is kept only when the oracle solves
    it at that radius (otherwise the whole instance is redrawn, as for an unsolvable point
    draw). Ids are `rrand-k<K>-<i>`, the suite `random-r`."""
    return _generate(obstacles, count, seed, varied=False, disc=True)


def _generate(obstacles: int, count: int, seed: int, *, varied: bool,
              disc: bool = False) -> list[Problem]:
    _check_args(obstacles, count, seed)
    rng = Xoshiro256StarStar.from_seed(seed)
    g = tiles_per_side(obstacles)
    width = max(2, len(str(count - 1)))
    out = []
    for index in range(count):
        for redraws in range(MAX_INSTANCE_DRAWS):
            # The fixed-endpoint stream draws nothing here, so the shipped suites keep their bytes.
            endpoints = draw_endpoints(rng) if varied else None
            tiles = sorted(rng.sample_indices(g * g, obstacles))
            quads = [draw_quadrilateral(rng, t, g, endpoints or (START, GOAL)) for t in tiles]
            # Drawn only for a disc suite, so the point suites' streams are unchanged.
            radius = RADII[rng.randbelow(len(RADII))] if disc else None
            problem = _problem(quads, index, width, obstacles, seed, g, redraws, endpoints,
                               radius)
            try:
                solution = certify(problem)
            except PlannerError:
                continue  # not provably solvable (an obstacle may wall a square in): redraw all
            break
        else:
            raise RuntimeError(f"instance {index}: {MAX_INSTANCE_DRAWS} unsolvable draws")
        out.append(replace(problem, difficulty=difficulty_record(solution)))
    return out


def draw_endpoints(rng: Xoshiro256StarStar) -> tuple[Polygon, Polygon]:
    """A start and a goal square (side 2, corners on the 0.1 grid) inside the workspace,
    redrawn until their centres are at least `VARIED_MIN_DISTANCE_TENTHS` apart."""
    lo, hi = VARIED_CORNER_TENTHS
    side = VARIED_SIDE_TENTHS
    for _ in range(MAX_QUAD_DRAWS):
        sx, sy, gx, gy = (rng.randint(lo, hi) for _ in range(4))
        # Integer squares: the centres' distance compared without a square root.
        if (gx - sx) ** 2 + (gy - sy) ** 2 >= VARIED_MIN_DISTANCE_TENTHS ** 2:
            return (_polygon([(sx, sy), (sx + side, sy), (sx + side, sy + side), (sx, sy + side)]),
                    _polygon([(gx, gy), (gx + side, gy), (gx + side, gy + side), (gx, gy + side)]))
    raise RuntimeError(f"no start and goal {VARIED_MIN_DISTANCE_TENTHS / 10} apart in "
                       f"{MAX_QUAD_DRAWS} draws")


def generate_varied(obstacles: int, count: int, seed: int) -> list[Problem]:
    """As `generate`, but every instance first draws its own start and goal squares
    (`draw_endpoints`) and its obstacles keep clear of those. Ids are `vrand-k<K>-<i>` and the
    source says `endpoints: varied`. For fine-tuning data; no evaluation suite uses it."""
    return _generate(obstacles, count, seed, varied=True)


def generate_to_dir(obstacles: int, count: int, seed: int, out_dir: str | Path) -> list[Path]:
    """Generate and write one canonical file `<id>.json` per problem; returns the paths."""
    folder = Path(out_dir)
    paths = []
    for problem in generate(obstacles, count, seed):
        path = folder / f"{problem.id}.json"
        write_problem(problem, path)
        paths.append(path)
    return paths


__all__ = ["RADII", "draw_endpoints", "generate", "generate_disc", "generate_to_dir",
           "generate_varied",
           "tile_bounds", "tiles_per_side"]
