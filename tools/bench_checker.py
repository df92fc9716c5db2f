#!/usr/bin/env python3
"""Benchmark the path checker: the `exact` engine against shapely, z3 and the paper's encoding.

    python tools/bench_checker.py [--quick] [--seed N] [--json [FILE]]

One fixed, seeded workload (problems on a decimal grid, like LLM output: 1-3 decimals) runs
through every engine in the same process, so the ratios compare like with like:

* workload: 1000 problems (200 with --quick) with 1..20 random convex triangles/quadrilaterals
  and one path of 1..30 segments each; figures are segment x obstacle pairs per second;
* `exact` full: `check_path(problem, path, engine="exact")`, the full verdict with witnesses,
  each problem compiled once before timing (a benchmark run checks each problem many times);
* `exact` matrix: `collision_matrix` alone on pre-scaled int64 arrays (the boolean matrix only);
* shapely: `shapely.intersects(lines[:, None], polygons[None, :])` per path, every geometry built
  before the timed region (the boolean matrix only, in binary floating point);
* z3, the paper's encoding: a fresh `z3.Solver()` per segment x obstacle pair (Real x, y, t;
  x = ax + t (bx - ax), y = ay + t (by - ay), 0 <= t <= 1, one closed half-plane per edge);
  solver construction, assertions and `check()` are timed; first 100 problems (10 with --quick);
* the shipped `z3` engine: `check_path(..., engine="z3")` on the same first problems;
* the oracle planner: `benchmark.planner.solve` on the shipped problem `maze`.

Targets (printed as met / not met, never asserted): a collision-free 30-segment path against 20
obstacles checks in <= 300 us median with `exact`; `exact` >= 0.5x shapely's pairs/s; `exact`
>= 1000x the paper's encoding; the planner <= 50 ms median on `maze`. Fixed costs (verdicts
only on a quiet machine, see benchtargets.py): a 5-segment path against 3 obstacles <= 30 us warm
(median); a colliding 30 x 20 path <= 150 us; batch `hintbench check --paths-file F --json` >=
10,000 lines/s on 10,000 lines of 10-waypoint paths spread over the 110 shipped handcrafted and
random problems, output to a file: `--jobs 1` and `--jobs 2` alternate, best of 2 fresh processes
each, and the target takes the faster (a checkout from before `--jobs` gives `--jobs 1` only).

    python tools/bench_checker.py [--root DIR] [--quick] ...   (--root: see benchtargets.py)
    python tools/bench_checker.py --against DIR [--rounds 3]  # this checkout vs DIR, paired

Timings are the best of a few repeats (per case, then the median over cases), with the garbage
collector off inside timed regions. The machine is small and shared: expect +-30-40% noise.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from decimal import Decimal
from fractions import Fraction
from pathlib import Path
from random import Random
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchtargets import (  # noqa: E402
    OthersLoad,
    Target,
    parallel_efficiency,
    print_targets,
    use_root,
)

# `--root DIR` measures another checkout with this same workload (see tools/benchtargets.py).
ROOT = use_root(sys.argv)

import numpy as np  # noqa: E402

from benchmark.checker import check_path  # noqa: E402
from benchmark.checker.exact import collision_matrix, compile_problem  # noqa: E402
from benchmark.checker.path import parse_path  # noqa: E402
from benchmark.errors import ProblemFileError  # noqa: E402
from benchmark.geometry.polygon import (  # noqa: E402
    Point,
    Polygon,
    PolygonError,
    segment_intersects_polygon,
    segment_polygon_interval,
)
from benchmark.problems.io import problem_from_dict  # noqa: E402
from benchmark.problems.model import Problem  # noqa: E402

Case = tuple[Problem, tuple[Point, ...]]

TARGET_FREE_US = 300.0
TARGET_SHAPELY_RATIO = 0.5
TARGET_PAPER_RATIO = 1000.0
TARGET_PLANNER_MS = 50.0
TARGET_RADIUS_RATIO = 3.0  # issue 31: the disc robot's check at most 3x the point check
DISC_RADIUS = Fraction(1, 10)


def radius_figures(free: Sequence[Case], hit: Sequence[Case], small: Sequence[Case],
                   repeats: int) -> dict[str, Any]:
    """Issue 31: the disc robot's exact check (radius 0.1) beside the point check on the same
    30 x 20 paths, interleaved path by path so load hits both alike, and the z3 twin (QF_NRA)
    on the 5 x 3 paths, beside the point z3 engine on them."""
    out: dict[str, Any] = {}

    def point(case: Case) -> Any:
        return check_path(case[0], case[1])

    def disc(case: Case) -> Any:
        return check_path(case[0], case[1], radius=DISC_RADIUS)

    for name, cases in (("free", free), ("colliding", hit)):
        for case in cases[:3]:
            point(case), disc(case)
        timed = time_interleaved({"point": (point, cases), "disc": (disc, cases)}, repeats * 2)
        p_us, d_us = median_us(timed["point"]), median_us(timed["disc"])
        ratios = sorted(d / p for d, p in zip(timed["disc"], timed["point"], strict=True))
        out[f"radius_{name}_30x20_point_median_us"] = p_us
        out[f"radius_{name}_30x20_disc_median_us"] = d_us
        out[f"radius_{name}_30x20_ratio_median"] = ratios[len(ratios) // 2]
        out[f"radius_{name}_30x20_disc_hits"] = statistics.mean(
            len(disc(c).colliding_pairs()) for c in cases)
    try:
        import benchmark.checker.z3_engine  # noqa: F401
    except ImportError:
        return out
    some = list(small[:10])

    def z3_point(case: Case) -> Any:
        return check_path(case[0], case[1], engine="z3")

    def z3_disc(case: Case) -> Any:
        return check_path(case[0], case[1], engine="z3", radius=DISC_RADIUS)

    z3_disc(some[0])
    disc_verdicts: list[Any] = []
    t_disc = time_each(z3_disc, some, 1, disc_verdicts)
    t_point = time_each(z3_point, some, 1)
    pairs = sum(n_pairs(c) for c in some)
    out["radius_z3_5x3_pairs_per_s"] = pairs / sum(t_disc)
    out["radius_z3_5x3_median_ms"] = median_us(t_disc) / 1e3
    out["radius_z3_point_5x3_median_ms"] = median_us(t_point) / 1e3
    from benchmark.checker.verdict import without_witnesses

    out["radius_z3_disagreements"] = sum(
        1 for c, v in zip(some, disc_verdicts, strict=True)
        if without_witnesses(v) != without_witnesses(disc(c)))
    out["radius_z3_cases"] = len(some)
    return out


def say_radius(say: Callable[..., None], fig: dict[str, Any]) -> bool:
    """Print the disc robot's figures; returns whether target (e) is met."""
    say("disc robot (radius 0.1), exact, the same 30 x 20 paths, interleaved path by path:")
    for name in ("free", "colliding"):
        say(f"  {name:<10} point {fig[f'radius_{name}_30x20_point_median_us']:8.1f} us, disc "
            f"{fig[f'radius_{name}_30x20_disc_median_us']:8.1f} us median; disc / point per "
            f"path, median {fig[f'radius_{name}_30x20_ratio_median']:.2f}x "
            f"({fig[f'radius_{name}_30x20_disc_hits']:.1f} disc hits per path)")
    if "radius_z3_5x3_median_ms" in fig:
        say(f"  z3 twin (QF_NRA, nlsat) on {fig['radius_z3_cases']} 5 x 3 paths: median "
            f"{fig['radius_z3_5x3_median_ms']:.1f} ms a path "
            f"({fig['radius_z3_5x3_pairs_per_s']:,.0f} pairs/s; the point z3 engine "
            f"{fig['radius_z3_point_5x3_median_ms']:.1f} ms); verdict disagreements with the "
            f"exact engine: {fig['radius_z3_disagreements']}")
    worst = max(fig["radius_free_30x20_ratio_median"], fig["radius_colliding_30x20_ratio_median"])
    met = worst <= TARGET_RADIUS_RATIO
    say(f"  (e) disc check <= {TARGET_RADIUS_RATIO:.0f}x the point check on 30 x 20: "
        f"{verdict_line(met)} ({worst:.2f}x, the worse of the two)")
    return met


def log(*args: Any) -> None:
    print(*args, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------------- workload


def grid(value: float, decimals: int) -> Decimal:
    """The nearest point of the 10**-decimals grid, as the exact decimal an LLM would write."""
    return Decimal(round(value * 10**decimals)).scaleb(-decimals)


def rand_grid(rng: Random, lo: float, hi: float) -> Decimal:
    """A uniform value in [lo, hi] with 1-3 decimals."""
    d = rng.randint(1, 3)
    return Decimal(rng.randint(math.ceil(lo * 10**d), math.floor(hi * 10**d))).scaleb(-d)


def rand_convex(rng: Random, cx: float, cy: float, r: float) -> list[list[Decimal]]:
    """A random triangle or quadrilateral around (cx, cy), vertices on a 1-3 decimal grid."""
    while True:
        k = rng.choice((3, 4))
        d = rng.randint(1, 3)
        angles = sorted(rng.uniform(0, 2 * math.pi) for _ in range(k))
        gaps = [(angles[(i + 1) % k] - angles[i]) % (2 * math.pi) for i in range(k)]
        if min(gaps) < 0.4 or max(gaps) > math.pi - 0.1:
            continue
        radii = [r * rng.uniform(0.7, 1.0) for _ in range(k)]
        verts = [[grid(cx + q * math.cos(a), d), grid(cy + q * math.sin(a), d)]
                 for a, q in zip(angles, radii, strict=True)]
        try:
            Polygon.from_vertices(verts)
        except PolygonError:
            continue
        return verts


def box(x0: Decimal, y0: Decimal, w: Decimal) -> list[list[Decimal]]:
    return [[x0, y0], [x0 + w, y0], [x0 + w, y0 + w], [x0, y0 + w]]


def make_problem(pid: str, obstacles: list[list[list[Decimal]]], init: list[list[Decimal]],
                 goal: list[list[Decimal]], width: int, height: int) -> Problem:
    try:
        return problem_from_dict({
            "schema_version": 1, "id": pid, "suite": "random", "name": pid,
            "init": init, "goal": goal, "obstacles": obstacles,
            "workspace": [[Decimal(0), Decimal(0)], [Decimal(width), Decimal(0)],
                          [Decimal(width), Decimal(height)], [Decimal(0), Decimal(height)]],
        }, where=pid)
    except ProblemFileError as exc:  # pragma: no cover - the generator only makes valid ones
        raise SystemExit(f"bench workload generator made a bad problem: {exc}") from None


def to_path(raw: list[list[Decimal]]) -> tuple[Point, ...]:
    return parse_path(raw)


def random_workload(rng: Random, n: int) -> list[Case]:
    """n problems in [0, 10]^2, 1..20 obstacles each, one path of 1..30 segments each."""
    cases = []
    init = box(Decimal("0.2"), Decimal("0.2"), Decimal("0.5"))
    goal = box(Decimal("9.3"), Decimal("9.3"), Decimal("0.5"))
    for i in range(n):
        n_obs = rng.randint(1, 20)
        obstacles = [rand_convex(rng, rng.uniform(1.5, 8.5), rng.uniform(1.5, 8.5),
                                 rng.uniform(0.3, 1.3)) for _ in range(n_obs)]
        problem = make_problem(f"bench-{i:04d}", obstacles, init, goal, 10, 10)
        n_seg = rng.randint(1, 30)
        raw = [[rand_grid(rng, 0.25, 0.65), rand_grid(rng, 0.25, 0.65)]]
        raw += [[rand_grid(rng, 0, 10), rand_grid(rng, 0, 10)] for _ in range(n_seg - 1)]
        raw.append([rand_grid(rng, 9.35, 9.75), rand_grid(rng, 9.35, 9.75)])
        cases.append((problem, to_path(raw)))
    return cases


def zigzag(rng: Random) -> list[list[Decimal]]:
    """30 segments across [0, 31] x [0, 10]: up and down arms with jittered waypoints."""
    raw = []
    for i in range(31):
        y = rng.uniform(0.8, 1.2) if i % 2 == 0 else rng.uniform(8.8, 9.2)
        raw.append([rand_grid(rng, i + 0.4, i + 0.6), grid(y, rng.randint(1, 3))])
    return raw


def zigzag_cases(rng: Random, n: int, *, collision_free: bool) -> list[Case]:
    """n cases of a 30-segment zig-zag path against 20 obstacles.

    collision_free: obstacles are placed at random and kept only when they miss every segment
    (the reference Fraction predicate decides). Otherwise they are placed at random with no
    rejection and a case is kept only when the path hits at least one obstacle.
    """
    cases: list[Case] = []
    while len(cases) < n:
        k = len(cases)
        raw = zigzag(rng)
        path = to_path(raw)
        segs = list(zip(path[:-1], path[1:], strict=True))
        init = box(raw[0][0] - Decimal("0.1"), raw[0][1] - Decimal("0.1"), Decimal("0.2"))
        goal = box(raw[-1][0] - Decimal("0.1"), raw[-1][1] - Decimal("0.1"), Decimal("0.2"))
        obstacles: list[list[list[Decimal]]] = []
        while len(obstacles) < 20:
            r = rng.uniform(0.1, 0.45) if collision_free else rng.uniform(0.2, 0.8)
            verts = rand_convex(rng, rng.uniform(1, 30), rng.uniform(0.5, 9.5), r)
            if collision_free:
                poly = Polygon.from_vertices(verts)
                if any(segment_intersects_polygon(a, b, poly) for a, b in segs):
                    continue
            obstacles.append(verts)
        problem = make_problem(f"zigzag-{k:04d}", obstacles, init, goal, 31, 10)
        verdict = check_path(problem, path, engine="exact")
        if collision_free:
            assert not verdict.collisions, "the collision-free generator made a collision"
        elif not verdict.collisions:
            continue
        cases.append((problem, path))
    return cases


def small_cases(rng: Random, n: int) -> list[Case]:
    """n cases of a 5-segment path against 3 obstacles in [0, 10]^2 (an LLM's usual answer)."""
    init = box(Decimal("0.2"), Decimal("0.2"), Decimal("0.5"))
    goal = box(Decimal("9.3"), Decimal("9.3"), Decimal("0.5"))
    cases = []
    for i in range(n):
        obstacles = [rand_convex(rng, rng.uniform(2, 8), rng.uniform(2, 8), rng.uniform(0.4, 1.2))
                     for _ in range(3)]
        problem = make_problem(f"small-{i:04d}", obstacles, init, goal, 10, 10)
        raw = [[rand_grid(rng, 0.25, 0.65), rand_grid(rng, 0.25, 0.65)]]
        raw += [[rand_grid(rng, 0, 10), rand_grid(rng, 0, 10)] for _ in range(4)]
        raw.append([rand_grid(rng, 9.35, 9.75), rand_grid(rng, 9.35, 9.75)])
        cases.append((problem, to_path(raw)))
    return cases


def batch_lines_per_s(n_lines: int = 10_000, seed: int = 7, jobs: Sequence[int] = (1, 2),
                      repeats: int = 2, root: Path | None = None
                      ) -> dict[int, tuple[float | None, float]]:
    """{jobs: (lines/s or None, others' load)} of `hintbench check --paths-file F --json
    --jobs N > file` on n_lines of 10-waypoint paths spread over the shipped handcrafted and
    random problems: the best of `repeats` fresh processes per setting, the settings
    alternating. None for a checkout whose `check` has no --jobs (before 2026-12-15)."""
    import os
    import subprocess
    import tempfile

    from benchmark.problems.suites import load_suite

    problems = load_suite("handcrafted") + load_suite("random")
    rng = Random(seed)
    lines = []
    for i in range(n_lines):
        p = problems[i % len(problems)]
        x0, x1, y0, y1 = (float(v) for v in p.workspace.bounds())
        pts = [[round(x0 + rng.random() * (x1 - x0), 3), round(y0 + rng.random() * (y1 - y0), 3)]
               for _ in range(10)]
        lines.append(json.dumps({"problem": p.id, "path": pts}))
    best: dict[int, float | None] = {}
    loads: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "paths.jsonl", Path(tmp) / "verdicts.jsonl"
        src.write_text("\n".join(lines) + "\n")
        outputs: dict[int, bytes] = {}
        for _ in range(repeats):
            for n in jobs:
                if n in best and best[n] is None:
                    continue
                extra = [] if n == 1 else ["--jobs", str(n)]
                with OthersLoad() as quiet, dst.open("wb") as out:
                    t0 = time.perf_counter()
                    done = subprocess.run(
                        [sys.executable, "-m", "benchmark", "check", "--paths-file", str(src),
                         "--json", *extra], stdout=out, stderr=subprocess.PIPE,
                        cwd=root or ROOT, env={**os.environ, "PYTHONPATH": str(root or ROOT)})
                    wall = time.perf_counter() - t0
                if done.returncode != 0:
                    if b"No such option" not in done.stderr:
                        raise SystemExit(done.stderr.decode(errors="replace"))
                    best[n] = None
                    continue
                outputs[n] = dst.read_bytes()
                assert outputs[n].count(b"\n") == n_lines
                rate = n_lines / wall
                if best.get(n) is None or rate > best[n]:  # type: ignore[operator]
                    best[n], loads[n] = rate, quiet.value
        assert len(set(outputs.values())) <= 1, "--jobs changed the output"
    return {n: (best[n], loads.get(n, 0.0)) for n in jobs}


def n_pairs(case: Case) -> int:
    problem, path = case
    return max(len(path) - 1, 1) * problem.n_obstacles


# ---------------------------------------------------------------------------------- timing


def time_each(fn: Callable[[Any], Any], items: Sequence[Any], repeats: int,
              results: list[Any] | None = None) -> list[float]:
    """Seconds per item: the best of `repeats` runs of fn(item), gc off while timing.

    With `results`, the last run's return values are appended to it (for agreement checks).
    """
    best = [math.inf] * len(items)
    clock = time.perf_counter
    for r in range(repeats):
        keep = results is not None and r == repeats - 1
        gc.collect()
        gc.disable()
        try:
            for i, item in enumerate(items):
                t0 = clock()
                value = fn(item)
                dt = clock() - t0
                if dt < best[i]:
                    best[i] = dt
                if keep:
                    results.append(value)  # type: ignore[union-attr]
        finally:
            gc.enable()
    return best


def time_interleaved(engines: dict[str, tuple[Callable[[Any], Any], Sequence[Any]]],
                     repeats: int) -> dict[str, list[float]]:
    """Like `time_each` for several engines at once, interleaved item by item.

    Item i of every engine is timed back to back (the engine order rotating between repeats),
    so load from other processes on a shared machine hits every engine alike and the ratios
    stay fair even when the absolute figures drift.
    """
    names = list(engines)
    n = len(next(iter(engines.values()))[1])
    assert all(len(items) == n for _, items in engines.values())
    best = {name: [math.inf] * n for name in names}
    clock = time.perf_counter
    for r in range(repeats):
        order = names[r % len(names):] + names[:r % len(names)]
        plan = [(best[name], *engines[name]) for name in order]
        gc.collect()
        gc.disable()
        try:
            for i in range(n):
                for times, fn, items in plan:
                    item = items[i]
                    t0 = clock()
                    fn(item)
                    dt = clock() - t0
                    if dt < times[i]:
                        times[i] = dt
        finally:
            gc.enable()
    return best


def check_exact(case: Case) -> Any:
    return check_path(case[0], case[1], engine="exact")


def warm_exact(cases: Sequence[Case]) -> None:
    """Compile every problem (the engine's per-problem cache) before timing, as a run would."""
    for case in cases:
        check_exact(case)


def exact_matrix_inputs(cases: Sequence[Case]) -> list[tuple[Any, ...]]:
    """Pre-scaled int64 arrays for `collision_matrix`, built outside the timed region."""
    out = []
    for problem, path in cases:
        cp = compile_problem(problem)
        scale = math.lcm(cp.lcm, *(c.denominator for p in path for c in p))
        xs = [p[0].numerator * (scale // p[0].denominator) for p in path]
        ys = [p[1].numerator * (scale // p[1].denominator) for p in path]
        wx, wy = np.array(xs, dtype=np.int64), np.array(ys, dtype=np.int64)
        vx, vy = cp.obstacles.scaled(scale, np.int64)
        out.append((cp.obstacles, wx[:-1], wy[:-1], wx[1:], wy[1:], vx.copy(), vy.copy()))
    return out


def run_matrix(args: tuple[Any, ...]) -> Any:
    return collision_matrix(*args)


def shapely_inputs(cases: Sequence[Case]) -> list[tuple[Any, Any]]:
    """(lines[:, None], polygons[None, :]) per path, built outside the timed region."""
    import shapely

    out = []
    for problem, path in cases:
        coords = np.array([[float(x), float(y)] for x, y in path])
        segs = np.stack([coords[:-1], coords[1:]], axis=1)
        lines = shapely.linestrings(segs)
        polys = np.array([shapely.Polygon([(float(x), float(y)) for x, y in o.vertices])
                          for o in problem.obstacles], dtype=object)
        out.append((lines[:, None], polys[None, :]))
    return out


def run_shapely(args: tuple[Any, Any]) -> Any:
    import shapely

    return shapely.intersects(args[0], args[1])


Pair = tuple[tuple[str, ...], tuple[str, ...]]


def paper_inputs(cases: Sequence[Case]) -> list[Pair]:
    """(segment, obstacle) pairs with coordinates as exact "p/q" strings for z3."""
    out = []
    for problem, path in cases:
        polys = [tuple(f"{x.numerator}/{x.denominator}" for v in o.vertices for x in v)
                 for o in problem.obstacles]
        for a, b in zip(path[:-1], path[1:], strict=True):
            seg = tuple(f"{c.numerator}/{c.denominator}" for c in (*a, *b))
            for poly in polys:
                out.append((seg, poly))
    return out


def paper_pair(pair: Pair) -> bool:
    """The paper's encoding: a fresh solver for one segment and one obstacle; sat = collision."""
    import z3

    (ax, ay, bx, by), flat = pair
    x, y, t = z3.Reals("x y t")
    s = z3.Solver()
    qax, qay, qbx, qby = (z3.Q(*map(int, c.split("/"))) for c in (ax, ay, bx, by))
    s.add(x == qax + t * (qbx - qax), y == qay + t * (qby - qay), t >= 0, t <= 1)
    vs = [(z3.Q(*map(int, flat[i].split("/"))), z3.Q(*map(int, flat[i + 1].split("/"))))
          for i in range(0, len(flat), 2)]
    n = len(vs)
    for i in range(n):
        (vx, vy), (wx, wy) = vs[i], vs[(i + 1) % n]
        s.add((wx - vx) * (y - vy) - (wy - vy) * (x - vx) >= 0)  # left of edge v -> w (CCW)
    result = s.check()
    if result == z3.unknown:  # pragma: no cover
        raise RuntimeError("z3 returned unknown on a linear real problem")
    return result == z3.sat


# ----------------------------------------------------------------------------------- report


def median_us(seconds: Sequence[float]) -> float:
    return statistics.median(seconds) * 1e6


def fmt_rate(x: float | None) -> str:
    if x is None:
        return "-"
    if x >= 1e6:
        return f"{x / 1e6:.2f}M"
    if x >= 1e3:
        return f"{x / 1e3:.1f}k"
    return f"{x:.0f}"


def fixed_cost_cases(seed: int) -> dict[str, list[Case]]:
    """main()'s 5 x 3 and colliding 30 x 20 cases for this seed, drawn as main() draws them."""
    rng = Random(seed)
    random_workload(rng, 1000)
    zigzag_cases(rng, 200, collision_free=True)
    hit = zigzag_cases(rng, 200, collision_free=False)
    small = small_cases(rng, 200)
    return {"small_5x3": small, "colliding_30x20": hit}


def serve_cases(seed: int) -> int:
    """`--serve-cases`: answer "KIND I" lines on stdin with the best of 6 timed checks of that
    case (microseconds), each case warmed once before its timing."""
    cases = fixed_cost_cases(seed)
    for case_list in cases.values():
        warm_exact(case_list)
    gc.collect()
    gc.disable()  # as time_each times, without its collection before every repeat
    clock = time.perf_counter
    print("ready", flush=True)
    for line in sys.stdin:
        kind, index = line.split()
        case = cases[kind][int(index)]
        best = math.inf
        for _ in range(6):
            t0 = clock()
            check_exact(case)
            best = min(best, clock() - t0)
        print(f"{best * 1e6:.3f}", flush=True)
    return 0


def against(other: Path, rounds: int, seed: int) -> int:
    """`--against DIR`: this checkout against DIR.

    The fixed costs: one long-lived process per checkout, asked for one case at a time in
    alternation (this, DIR, DIR, this, ...), so that the host's speed, which drifts by up to
    1.7x within seconds here, is the same for both sides of every pair; the figure is the
    median over cases of each side and of the per-case ratio. Batch check: fresh processes,
    alternating, `rounds` times, with the ratio of each round (this / DIR)."""
    import subprocess

    roots = {"this": ROOT, "against": other.resolve()}
    script = Path(__file__).resolve()
    servers = {name: subprocess.Popen([sys.executable, str(script), "--root", str(root),
                                       "--serve-cases", "--seed", str(seed)],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
               for name, root in roots.items()}
    try:
        for server in servers.values():
            assert server.stdout is not None and server.stdout.readline().strip() == "ready"

        def ask(name: str, kind: str, i: int) -> float:
            server = servers[name]
            assert server.stdin is not None and server.stdout is not None
            server.stdin.write(f"{kind} {i}\n")
            server.stdin.flush()
            return float(server.stdout.readline())

        fixed: dict[str, dict[str, list[float]]] = {}
        for kind in ("small_5x3", "colliding_30x20"):
            mine, theirs = [], []
            for i in range(200):
                first, second = ("this", "against") if i % 2 == 0 else ("against", "this")
                got = {first: ask(first, kind, i)}
                got[second] = ask(second, kind, i)
                mine.append(got["this"])
                theirs.append(got["against"])
            fixed[kind] = {"this": mine, "against": theirs}
    finally:
        for server in servers.values():
            if server.stdin is not None:
                server.stdin.close()
            server.wait()
    batch_rows: dict[str, list[dict[int, float | None]]] = {"this": [], "against": []}
    for r in range(rounds):
        for name in (["this", "against"] if r % 2 == 0 else ["against", "this"]):
            rates = batch_lines_per_s(jobs=(1, 2), repeats=1, root=roots[name])
            batch_rows[name].append({n: rate for n, (rate, _load) in rates.items()})
            log(f"batch round {r + 1} {name}: {batch_rows[name][-1]}")
    print(f"this checkout ({ROOT}) against {roots['against']}:")
    for kind, sides in fixed.items():
        ratio = statistics.median(m / t for m, t in zip(sides["this"], sides["against"],
                                                       strict=True))
        print(f"  {kind:16} median {statistics.median(sides['this']):.1f} us against "
              f"{statistics.median(sides['against']):.1f} us; median per-case ratio "
              f"{ratio:.2f} (200 cases, the two asked in turn)")
    for n in (1, 2):
        mine_b = [row[n] for row in batch_rows["this"]]
        theirs_b = [row[n] for row in batch_rows["against"]]
        ratios = [f"{m / t:.2f}" if m and t else "-" for m, t in zip(mine_b, theirs_b,
                                                                     strict=True)]
        show = ", ".join(f"{v:,.0f}" if v else "-" for v in mine_b)
        show_t = ", ".join(f"{v:,.0f}" if v else "-" for v in theirs_b)
        print(f"  batch --jobs {n}    this {show} lines/s; against {show_t}; ratio per round "
              f"{', '.join(ratios)} ({rounds} rounds, fresh processes alternating)")
    return 0


def verdict_line(met: bool | None) -> str:
    return {True: "MET", False: "NOT MET", None: "SKIPPED"}[met]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small workload (CI smoke, ~10 s)")
    ap.add_argument("--seed", type=int, default=20240613, help="workload seed")
    ap.add_argument("--json", nargs="?", const="-", metavar="FILE",
                    help="dump the figures as JSON to FILE (or stdout; the table then goes "
                         "to stderr)")
    ap.add_argument("--against", type=Path, metavar="DIR",
                    help="compare the fixed costs (case by case, the two checkouts in turn) "
                         "and batch check (fresh processes alternating) with another checkout")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of --against (default 3)")
    ap.add_argument("--serve-cases", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--radius-only", action="store_true",
                    help="only the disc robot's figures (issue 31), on the same workload")
    args = ap.parse_args(argv)
    if args.serve_cases:
        return serve_cases(args.seed)
    if args.radius_only:
        rng = Random(args.seed)
        random_workload(rng, 200 if args.quick else 1000)  # draws as main() does, in order
        n = 40 if args.quick else 200
        free = zigzag_cases(rng, n, collision_free=True)
        hit = zigzag_cases(rng, n, collision_free=False)
        small = small_cases(rng, n)
        fig = radius_figures(free, hit, small, 2 if args.quick else 3)
        say_radius(print, fig)
        if args.json:
            print(json.dumps(fig, indent=2, sort_keys=True))
        return 0
    if args.against is not None:
        return against(args.against, args.rounds, args.seed)

    out = sys.stderr if args.json == "-" else sys.stdout

    def say(*a: Any) -> None:
        print(*a, file=out, flush=True)

    quick = args.quick
    n_problems = 200 if quick else 1000
    n_slow = 10 if quick else 100
    n_zig = 40 if quick else 200
    repeats = 2 if quick else 3
    rng = Random(args.seed)
    t_start = time.perf_counter()

    log(f"building workload (seed {args.seed}) ...")
    work = random_workload(rng, n_problems)
    free = zigzag_cases(rng, n_zig, collision_free=True)
    hit = zigzag_cases(rng, n_zig, collision_free=False)
    pairs = [n_pairs(c) for c in work]
    total_pairs = sum(pairs)
    slow = work[:n_slow]
    slow_pairs = sum(pairs[:n_slow])
    figures: dict[str, Any] = {
        "seed": args.seed, "quick": quick, "python": platform.python_version(),
        "machine": platform.machine(), "n_problems": n_problems, "pairs": total_pairs,
        "n_slow_problems": n_slow, "slow_pairs": slow_pairs, "repeats": repeats,
    }
    notes: list[str] = []

    # exact (full verdict and the matrix alone) and shapely, interleaved path by path
    log("exact full check_path, exact collision_matrix, shapely intersects (interleaved) ...")
    warm_exact(work)
    warm_exact(free)
    warm_exact(hit)
    verdicts = [check_exact(c) for c in work]
    n_colliding = sum(1 for v in verdicts if v.collisions)
    mat_in = exact_matrix_inputs(work)
    exact_mats = [run_matrix(m) for m in mat_in]
    engines: dict[str, tuple[Callable[[Any], Any], Sequence[Any]]] = {
        "exact": (check_exact, work), "matrix": (run_matrix, mat_in)}
    try:
        import shapely  # noqa: F401
    except ImportError:
        notes.append("shapely is not installed: its yardstick is skipped")
        sh_in = None
    else:
        sh_in = shapely_inputs(work)
        engines["shapely"] = (run_shapely, sh_in)
    timed = time_interleaved(engines, repeats)
    t_exact = timed["exact"]
    exact_rate = total_pairs / sum(t_exact)
    exact_slow_rate = slow_pairs / sum(t_exact[:n_slow])
    matrix_rate = total_pairs / sum(timed["matrix"])
    figures["exact_pairs_per_s"] = exact_rate
    figures["exact_pairs_per_s_first_slow"] = exact_slow_rate
    figures["exact_median_path_us"] = median_us(t_exact)
    figures["exact_matrix_pairs_per_s"] = matrix_rate
    figures["workload_colliding_paths"] = n_colliding
    figures["workload_mean_hits"] = statistics.mean(len(v.colliding_pairs()) for v in verdicts)

    shapely_rate: float | None = None
    if sh_in is not None:
        t_sh = timed["shapely"]
        shapely_rate = total_pairs / sum(t_sh)
        figures["shapely_pairs_per_s"] = shapely_rate
        figures["shapely_median_path_us"] = median_us(t_sh)
        # Floats against exact: list each pair where they differ, with the exact reference
        # (Fraction) interval of segment ∩ obstacle, to show which side is right.
        examples = []
        for i, (s_in, m) in enumerate(zip(sh_in, exact_mats, strict=True)):
            for seg, obs in zip(*np.nonzero(run_shapely(s_in) != m), strict=True):
                problem, path = work[i]
                a, b = path[seg], path[seg + 1]
                ref = segment_polygon_interval(a, b, problem.obstacles[obs])
                examples.append({
                    "problem": i, "segment": int(seg), "obstacle": int(obs),
                    "exact": bool(m[seg, obs]), "shapely": not bool(m[seg, obs]),
                    "reference_interval": None if ref is None else [str(t) for t in ref],
                })
        figures["shapely_disagreements"] = len(examples)
        figures["shapely_disagreement_examples"] = examples[:10]

    # 5 x 3 cases (fixed cost) and 30 x 20 cases
    log("exact: 5-segment x 3-obstacle paths ...")
    small = small_cases(rng, n_zig)
    warm_exact(small)
    with OthersLoad() as quiet:
        t_small = time_each(check_exact, small, repeats * 2)
    load_small = quiet.value
    figures["small_5x3_median_us"] = median_us(t_small)
    figures["small_5x3_others_load"] = load_small
    log("exact: 30-segment x 20-obstacle paths ...")
    t_free = time_each(check_exact, free, repeats * 2)
    with OthersLoad() as quiet:
        t_hit = time_each(check_exact, hit, repeats * 2)
    load_hit = quiet.value
    figures["colliding_30x20_others_load"] = load_hit
    hits_per_path = statistics.mean(len(check_exact(c).colliding_pairs()) for c in hit)
    figures["free_30x20_median_us"] = median_us(t_free)
    figures["colliding_30x20_median_us"] = median_us(t_hit)
    figures["colliding_30x20_mean_hits"] = hits_per_path
    # First call on a problem (compiling it) for the same cases: the cold figure.
    from benchmark.checker import exact as exact_mod

    def cold(case: Case) -> Any:
        exact_mod._CACHE.pop(id(case[0]), None)
        return check_exact(case)

    figures["free_30x20_cold_median_us"] = median_us(time_each(cold, free, 1))
    log("disc robot: the radius check beside the point check, and the z3 twin ...")
    figures.update(radius_figures(free, hit, small, repeats))

    # the paper's encoding
    log(f"z3, paper's encoding (fresh solver per pair) on {n_slow} problems ...")
    paper_rate: float | None = None
    try:
        import z3  # noqa: F401
    except ImportError:
        notes.append("z3-solver is not installed: the paper's encoding is skipped")
    else:
        pin = paper_inputs(slow)
        got: list[bool] = []
        t_paper = time_each(paper_pair, pin, 1, got)
        paper_rate = len(pin) / sum(t_paper)
        figures["paper_z3_pairs_per_s"] = paper_rate
        want = [bool(x) for m in exact_mats[:n_slow] for x in m.ravel()]
        figures["paper_z3_disagreements_checked"] = len(got)
        figures["paper_z3_disagreements"] = sum(1 for g, w in zip(got, want, strict=True)
                                                if g != w)

    # the shipped z3 engine
    z3_rate: float | None = None
    try:
        import benchmark.checker.z3_engine  # noqa: F401
    except ImportError as exc:
        notes.append(f"the shipped z3 engine is missing ({exc}): its figure is skipped")
    else:
        log(f"z3 engine: check_path(engine='z3') on {n_slow} problems ...")

        def check_z3(case: Case) -> Any:
            return check_path(case[0], case[1], engine="z3")

        check_z3(slow[0])
        z3_verdicts: list[Any] = []
        t_z3 = time_each(check_z3, slow, 1, z3_verdicts)
        z3_rate = slow_pairs / sum(t_z3)
        figures["z3_engine_pairs_per_s"] = z3_rate
        figures["z3_engine_median_path_us"] = median_us(t_z3)
        from benchmark.checker.verdict import without_witnesses

        figures["z3_engine_verdict_disagreements"] = sum(
            1 for c, v in zip(slow, z3_verdicts, strict=True)
            if without_witnesses(v) != without_witnesses(check_exact(c)))

    # the oracle planner
    planner_ms: float | None = None
    try:
        from benchmark.planner import solve
    except ImportError as exc:
        notes.append(f"the oracle planner is missing ({exc}): its figure is skipped")
    else:
        from benchmark.problems.suites import get_problem

        log("planner: solve('maze') ...")
        maze = get_problem("maze")
        t0 = time.perf_counter()
        solve(maze)
        figures["planner_maze_first_ms"] = (time.perf_counter() - t0) * 1e3
        runs = 5 if quick else 21
        t_plan = time_each(lambda p: solve(p), [maze] * runs, 1)
        planner_ms = statistics.median(t_plan) * 1e3
        figures["planner_maze_median_ms"] = planner_ms

    # ratios and targets
    free_us = figures["free_30x20_median_us"]
    r_shapely = exact_rate / shapely_rate if shapely_rate else None
    r_shapely_matrix = matrix_rate / shapely_rate if shapely_rate else None
    r_paper = exact_slow_rate / paper_rate if paper_rate else None
    r_z3 = exact_slow_rate / z3_rate if z3_rate else None
    figures.update({
        "ratio_exact_vs_shapely": r_shapely,
        "ratio_exact_matrix_vs_shapely": r_shapely_matrix,
        "ratio_exact_vs_paper_z3": r_paper,
        "ratio_exact_vs_z3_engine": r_z3,
    })
    targets = {
        "free_30x20_le_300us": free_us <= TARGET_FREE_US,
        "exact_ge_half_shapely": None if r_shapely is None else r_shapely >= TARGET_SHAPELY_RATIO,
        "exact_ge_1000x_paper": None if r_paper is None else r_paper >= TARGET_PAPER_RATIO,
        "planner_maze_le_50ms": None if planner_ms is None else planner_ms <= TARGET_PLANNER_MS,
    }
    figures["targets"] = targets
    figures["notes"] = notes
    figures["wall_s"] = time.perf_counter() - t_start

    def opt(x: float | None, f: str) -> str:
        return "-" if x is None else format(x, f)

    say()
    say(f"hintbench checker benchmark  seed={args.seed}  {'quick' if quick else 'full'}  "
        f"python {platform.python_version()}  numpy {np.__version__}")
    say(f"workload: {n_problems} problems, 1..20 obstacles, 1..30 segments, "
        f"{total_pairs} segment x obstacle pairs;")
    say(f"  {n_colliding} paths collide, {figures['workload_mean_hits']:.1f} hits per path; "
        f"timings best of {repeats}, engines interleaved path by path")
    say()
    say(f"{'engine / yardstick':<46}{'pairs/s':>10}{'median/path':>14}{'exact is':>11}")
    say("-" * 81)
    say(f"{'exact check_path (full verdict, witnesses)':<46}{fmt_rate(exact_rate):>10}"
        f"{figures['exact_median_path_us']:>11.1f} us{'':>11}")
    say(f"{'exact collision_matrix alone':<46}{fmt_rate(matrix_rate):>10}{'':>14}{'':>11}")
    if shapely_rate:
        say(f"{'shapely.intersects, vectorised per path':<46}{fmt_rate(shapely_rate):>10}"
            f"{figures['shapely_median_path_us']:>11.1f} us{r_shapely:>10.2f}x")
    if paper_rate:
        say(f"{'z3 paper encoding, fresh solver per pair':<46}{fmt_rate(paper_rate):>10}"
            f"{'':>14}{r_paper:>10.0f}x")
    if z3_rate:
        say(f"{'z3 engine check_path(engine=z3)':<46}{fmt_rate(z3_rate):>10}"
            f"{figures['z3_engine_median_path_us'] / 1e3:>11.2f} ms{r_z3:>10.0f}x")
    say("-" * 81)
    say(f"(ratios vs z3 use exact on the same first {n_slow} problems: "
        f"{fmt_rate(exact_slow_rate)} pairs/s)")
    if shapely_rate:
        say(f"exact collision_matrix alone vs shapely: {r_shapely_matrix:.2f}x; "
            f"shapely/exact matrix disagreements: {figures['shapely_disagreements']}")
        for ex in figures["shapely_disagreement_examples"][:3]:
            ref = ex["reference_interval"]
            touch = ref is not None and ref[0] == ref[1]
            say(f"  problem {ex['problem']} segment {ex['segment']} obstacle {ex['obstacle']}: "
                f"exact {'hit' if ex['exact'] else 'miss'}, shapely "
                f"{'hit' if ex['shapely'] else 'miss'}; Fraction reference: "
                + ("miss" if ref is None else
                   f"{'touch at' if touch else 'meets for'} t = {' .. '.join(dict.fromkeys(ref))}"))
    if paper_rate:
        say(f"paper encoding vs exact disagreements: {figures['paper_z3_disagreements']} "
            f"of {figures['paper_z3_disagreements_checked']} pairs")
    if z3_rate:
        say(f"z3 engine vs exact verdict disagreements (witnesses aside): "
            f"{figures['z3_engine_verdict_disagreements']} of {n_slow}")
    say()
    say(f"30-segment x 20-obstacle paths ({n_zig} each):")
    say(f"  collision-free, median        {free_us:8.1f} us   "
        f"(first call, compiling the problem: {figures['free_30x20_cold_median_us']:.1f} us)")
    say(f"  colliding (witnesses), median {figures['colliding_30x20_median_us']:8.1f} us   "
        f"(mean {hits_per_path:.1f} hits per path)")
    if planner_ms is not None:
        say(f"planner solve('maze'): median {planner_ms:.1f} ms "
            f"(first call {figures['planner_maze_first_ms']:.1f} ms)")
    say()
    say("targets:")
    say(f"  (a) collision-free 30x20 exact <= {TARGET_FREE_US:.0f} us median: "
        f"{verdict_line(targets['free_30x20_le_300us'])} ({free_us:.1f} us)")
    say(f"  (b) exact >= {TARGET_SHAPELY_RATIO}x shapely pairs/s: "
        f"{verdict_line(targets['exact_ge_half_shapely'])} ({opt(r_shapely, '.2f')}x)")
    say(f"  (c) exact >= {TARGET_PAPER_RATIO:.0f}x paper's z3 encoding: "
        f"{verdict_line(targets['exact_ge_1000x_paper'])} ({opt(r_paper, '.0f')}x; "
        f"vs shipped z3 engine {opt(r_z3, '.0f')}x)")
    say(f"  (d) planner <= {TARGET_PLANNER_MS:.0f} ms median on maze: "
        f"{verdict_line(targets['planner_maze_le_50ms'])} ({opt(planner_ms, '.1f')} ms)")
    targets["radius_le_3x_point"] = say_radius(say, figures)
    log("batch check: 10,000 lines, --jobs 1 and 2 alternating ...")
    batch = batch_lines_per_s(2_000 if quick else 10_000)
    rate1, load1 = batch[1]
    rate2, load2 = batch[2]
    figures["batch_lines_per_s"], figures["batch_others_load"] = rate1, load1
    figures["batch_jobs2_lines_per_s"], figures["batch_jobs2_others_load"] = rate2, load2
    machine = parallel_efficiency()
    figures["machine_parallel_efficiency"] = machine
    say(f"batch check: {opt(rate1, ',.0f')} lines/s with --jobs 1, {opt(rate2, ',.0f')} with "
        f"--jobs 2" + (f" ({rate2 / rate1:.2f}x)" if rate1 and rate2 else
                       " (this checkout's check has no --jobs)")
        + f"; two busy processes here each run at {machine:.0%} of one alone")
    # The target is the faster setting: --jobs 2 where the checkout has it (2 cores here).
    rate, load_batch = max(((r, ld) for r, ld in batch.values() if r is not None),
                           key=lambda x: x[0])
    fixed = [
        Target("exact check, 5 segments x 3 obstacles, warm (median)",
               figures["small_5x3_median_us"], 30.0, "us", others_load=load_small),
        Target("exact check, 30 x 20 colliding, with witnesses (median)",
               figures["colliding_30x20_median_us"], 150.0, "us", others_load=load_hit),
        Target("batch check --paths-file --json, faster of --jobs 1, 2", rate, 10_000.0,
               "lines/s", higher_is_better=True, others_load=load_batch),
    ]
    figures["fixed_cost_targets"] = [t.to_json() for t in fixed]
    if args.json != "-":
        print_targets(fixed, f"fixed costs ({ROOT})")
    for note in notes:
        say(f"note: {note}")
    say(f"total wall time {time.perf_counter() - t_start:.1f} s")

    if args.json:
        text = json.dumps(figures, indent=2, sort_keys=True)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
