#!/usr/bin/env python3
"""Benchmark the site build on every shipped run (cassettes/ and transcribed/).

    python tools/bench_site.py [--root DIR] [--out DIR] [--repeats N] [--jobs 2] [--json]

`--root` measures another checkout on the same runs (see tools/benchtargets.py).
`--against DIR` compares the warm build of this checkout (or --root's) with DIR's in one run:
each repeat builds once with each, one fresh process per build, alternating, so the host's
drift falls on both; it prints both and their ratio. The other figures are not measured then.

Measured, each with a fresh verification cache where a cache would change the figure:
* `hintbench verify` of the shipped runs (--jobs N) and a cold `hintbench site build` (--jobs N,
  empty cache: it verifies every run itself); the cold build's cost over verify's;
* the warm build, in process, as `site build --jobs N` does it: collect (hash every run, find
  its cache entry) plus writing every page into an empty folder, best of --repeats (default 2);
  how often the map background was built per problem; then, for information, one rebuild over
  the previous build (unchanged pages are compared, not written: not what the target measures);
* the size of index.html and the median (and largest) episode page.

Targets: warm build <= 3 s; cold build <= verify + 10 s; the map background built once per
problem; index <= 300 KB; median episode page <= 100 KB. Verdicts on times need a quiet
machine while they are measured (see tools/benchtargets.py).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchtargets import HERE, OthersLoad, Target, print_targets, use_root  # noqa: E402

ROOT = use_root(sys.argv)


def command(args: list[str], cache: str, root: Path = ROOT) -> tuple[float, float]:
    """(wall s, others' load) of `hintbench ARGS` under a checkout (the measured one)."""
    env = {**os.environ, "PYTHONPATH": str(root), "HINTBENCH_CACHE_DIR": cache}
    with OthersLoad() as quiet:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "benchmark", *args], cwd=root, env=env,
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-2000:] + proc.stderr[-2000:])
        raise SystemExit(f"hintbench {args[0]} failed under {root}")
    return wall, quiet.value


def build_options(jobs: int) -> dict[str, Any]:
    """As `site build --jobs N` builds: `jobs` for checkouts whose build takes it."""
    import inspect

    from benchmark.site.build import build_site

    return {"jobs": jobs} if "jobs" in inspect.signature(build_site).parameters else {}


def child_build(out: Path, jobs: int) -> None:
    """One warm build in this fresh process (`--child-build`): prints its seconds as JSON."""
    from benchmark.site.build import build_site
    from benchmark.site.collect import collect_runs, find_run_paths

    paths = find_run_paths([HERE / "cassettes", HERE / "transcribed"])
    options = build_options(jobs)
    t0 = time.perf_counter()
    build_site(collect_runs(paths), out, **options)
    print(json.dumps({"seconds": time.perf_counter() - t0}))


def against(other: Path, repeats: int, jobs: int, out: Path) -> int:
    """The paired comparison of `--against` (see the module docstring)."""
    roots = {"this": ROOT, "against": other.resolve()}
    caches = {}
    for name, root in roots.items():  # each checkout verifies into its own cache once
        caches[name] = tempfile.mkdtemp(prefix=f"bench-cache-{name}-")
        command(["verify", str(HERE / "cassettes"), "--jobs", str(jobs)], caches[name], root)
    times: dict[str, list[float]] = {name: [] for name in roots}
    for k in range(repeats):
        for name in ("against", "this") if k % 2 == 0 else ("this", "against"):
            env = {**os.environ, "HINTBENCH_CACHE_DIR": caches[name]}
            child = subprocess.run([sys.executable, __file__, "--root", str(roots[name]),
                                    "--child-build", str(out / f"{name}-{k}"),
                                    "--jobs", str(jobs)],
                                   env=env, capture_output=True, text=True)
            if child.returncode != 0:
                sys.stderr.write(child.stderr[-2000:])
                raise SystemExit(f"the warm build failed under {roots[name]}")
            times[name].append(json.loads(child.stdout.strip().splitlines()[-1])["seconds"])
    best = {name: min(t) for name, t in times.items()}
    for name, root in roots.items():
        print(f"{name:8s} {root}: warm builds {', '.join(f'{t:.2f}' for t in times[name])} s; "
              f"best {best[name]:.2f} s")
    pairs = [a / b for a, b in zip(times["this"], times["against"], strict=True)]
    print(f"this / against: best {best['this'] / best['against']:.2f}; per repeat "
          f"{', '.join(f'{r:.2f}' for r in pairs)} (below 1: this checkout is faster)")
    return 0


def main(argv: list[str]) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--out", type=Path, default=Path(tempfile.mkdtemp(prefix="bench-site-")))
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--against", type=Path, help="another checkout: compare warm builds")
    parser.add_argument("--child-build", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child_build is not None:
        child_build(args.child_build, args.jobs)
        return 0
    if args.against is not None:
        return against(args.against, max(2, args.repeats * 2), args.jobs, args.out)
    sources = [str(HERE / "cassettes"), str(HERE / "transcribed")]

    verify_s, verify_load = command(["verify", sources[0], "--jobs", str(args.jobs)],
                                    tempfile.mkdtemp(prefix="bench-cache-"))
    cache = tempfile.mkdtemp(prefix="bench-cache-")
    cold_s, cold_load = command(["site", "build", "--runs", sources[0], "--runs", sources[1],
                                 "--out", str(args.out / "cold"), "--jobs", str(args.jobs),
                                 "--quiet"], cache)

    # Warm builds in this process, with the cache the cold build filled.
    os.environ["HINTBENCH_CACHE_DIR"] = cache
    from benchmark.site import svg
    from benchmark.site.build import build_site
    from benchmark.site.collect import collect_runs, find_run_paths

    paths = find_run_paths([Path(s) for s in sources])
    built: dict[str, int] = {}
    inner = getattr(svg, "_base_defs", None)
    if inner is not None:  # count background builds per problem (checkouts that have it)
        def counting(problem):  # type: ignore[no-untyped-def]
            built[problem.id] = built.get(problem.id, 0) + 1
            return inner(problem)

        svg._base_defs = counting
    build_args = build_options(args.jobs)
    times, loads = [], []
    report = None
    for k in range(max(1, args.repeats) + 1):  # fresh folders, then a rebuild over the last
        built.clear()
        from benchmark.site import build as site_build

        if hasattr(site_build, "clear_caches"):  # every repeat starts cold, as `site build`
            site_build.clear_caches()
        elif hasattr(svg, "clear_caches"):
            svg.clear_caches()
        elif hasattr(svg, "_BASE_CACHE"):
            svg._BASE_CACHE.clear()
        with OthersLoad() as quiet:
            t0 = time.perf_counter()
            found = collect_runs(paths)
            report = build_site(found, args.out / f"warm-{min(k, args.repeats - 1)}",
                                **build_args)
            times.append(time.perf_counter() - t0)
        loads.append(quiet.value)
    assert report is not None
    rebuild_s, rebuild_load = times.pop(), loads.pop()
    out = args.out / "warm-0"
    index_kb = (out / "index.html").stat().st_size / 1000
    episodes = [p.stat().st_size / 1000 for p in out.glob("runs/*/*/trial-*.html")]
    best = min(range(len(times)), key=times.__getitem__)
    figures = {
        "root": str(ROOT), "runs": report.runs, "episode_pages": report.episodes,
        "problems": report.problems, "pages": sum(1 for _ in out.rglob("*.html")),
        "verify_s": verify_s, "cold_build_s": cold_s, "warm_build_s": times[best],
        "warm_build_s_all": times, "rebuild_s": rebuild_s, "index_kb": index_kb,
        "episode_median_kb": statistics.median(episodes) if episodes else None,
        "episode_max_kb": max(episodes) if episodes else None,
        "background_builds_per_problem": (max(built.values()) if built else None),
    }
    targets = [
        Target("warm site build (collect + every page)", times[best], 3.0, "s",
               others_load=loads[best]),
        Target("cold site build over verify", cold_s - verify_s, 10.0, "s",
               others_load=max(verify_load, cold_load)),
        Target("index.html", index_kb, 300.0, "KB"),
        Target("median episode page", figures["episode_median_kb"] or 0.0, 100.0, "KB"),
    ]
    if built:
        targets.append(Target("map background builds per problem", max(built.values()), 1.0,
                              "builds"))
    figures["targets"] = [t.to_json() for t in targets]
    if args.json:
        print(json.dumps(figures, indent=1, sort_keys=True))
        return 0
    print(f"measuring {ROOT}: {report.runs} runs, {report.episodes} episode pages, "
          f"{report.problems} problem pages, {figures['pages']} pages")
    print(f"verify --jobs {args.jobs}: {verify_s:.1f} s; cold site build --jobs {args.jobs}: "
          f"{cold_s:.1f} s; warm builds into an empty folder: "
          f"{', '.join(f'{t:.2f}' for t in times)} s; a rebuild over the previous build: "
          f"{rebuild_s:.2f} s (load {rebuild_load:.2f}; not a target)")
    if built:
        print(f"map backgrounds built: {sum(built.values())} for {len(built)} problems")
    else:
        print("map backgrounds: this checkout builds them inside each page (not counted)")
    print_targets(targets)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
