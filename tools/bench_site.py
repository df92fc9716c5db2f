#!/usr/bin/env python3
"""Benchmark the site build on every shipped run (cassettes/).

    python tools/bench_site.py [--out DIR] [--repeats N] [--json]

First it makes sure every shipped run is verified (the verification cache holds a pass, or the
run is verified now; that first collect is timed separately). Then it builds the whole site
`--repeats` times (default 2) and reports the best build time, the size of index.html and the
median (and largest) episode page.

Targets (printed as met / not met, never asserted): build <= 20 s, index <= 300 KB, median
episode page <= 100 KB. The machine is small and shared: expect +-30% noise on the time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmark.site.build import build_site  # noqa: E402
from benchmark.site.collect import collect_runs, find_run_paths  # noqa: E402

TARGET_BUILD_S = 20.0
TARGET_INDEX_KB = 300.0
TARGET_EPISODE_KB = 100.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--out", type=Path, default=ROOT / "_site")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()

    paths = find_run_paths([ROOT / "cassettes"]) if (ROOT / "cassettes").is_dir() else []
    if not paths:
        print("no shipped runs under cassettes/", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    sources = collect_runs(paths, log=lambda m: print(m, file=sys.stderr))
    first_replay_s = time.perf_counter() - t0

    times = []
    for _ in range(max(1, args.repeats)):
        t0 = time.perf_counter()
        # Collecting again is part of a build (hashing every run, finding its cache entry).
        sources = collect_runs(paths)
        report = build_site(sources, args.out)
        times.append(time.perf_counter() - t0)

    index_kb = (args.out / "index.html").stat().st_size / 1000
    episodes = [p.stat().st_size / 1000 for p in args.out.glob("runs/*/*/trial-*.html")]
    figures = {
        "runs": report.runs, "episode_pages": report.episodes, "problems": report.problems,
        "comparisons": report.comparisons,
        "pages": sum(1 for _ in args.out.rglob("*.html")),
        "site_mb": round(sum(p.stat().st_size for p in args.out.rglob("*") if p.is_file())
                         / 1e6, 1),
        "collect_and_first_replay_s": round(first_replay_s, 2),
        "build_s": round(min(times), 2), "build_s_all": [round(t, 2) for t in times],
        "index_kb": round(index_kb, 1),
        "episode_median_kb": round(statistics.median(episodes), 1) if episodes else None,
        "episode_max_kb": round(max(episodes), 1) if episodes else None,
    }
    if args.json:
        print(json.dumps(figures, indent=1, sort_keys=True))
        return 0

    def verdict(ok: bool) -> str:
        return "met" if ok else "NOT met"

    print(f"{figures['runs']} runs, {figures['episode_pages']} episode pages, "
          f"{figures['problems']} problem pages, {figures['comparisons']} comparisons, "
          f"{figures['pages']} pages, {figures['site_mb']} MB")
    print(f"first collect (verifies what the cache lacks, not counted): "
          f"{figures['collect_and_first_replay_s']} s")
    print(f"build (best of {len(times)}): {figures['build_s']} s  "
          f"[target <= {TARGET_BUILD_S:.0f} s: {verdict(min(times) <= TARGET_BUILD_S)}]")
    print(f"index.html: {figures['index_kb']} KB  "
          f"[target <= {TARGET_INDEX_KB:.0f} KB: {verdict(index_kb <= TARGET_INDEX_KB)}]")
    if episodes:
        median = statistics.median(episodes)
        print(f"episode pages: median {figures['episode_median_kb']} KB, largest "
              f"{figures['episode_max_kb']} KB  [target median <= {TARGET_EPISODE_KB:.0f} KB: "
              f"{verdict(median <= TARGET_EPISODE_KB)}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
