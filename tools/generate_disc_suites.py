#!/usr/bin/env python3
"""Maintainer script: write the disc robot's shipped suites, or check that they regenerate.

    python tools/generate_disc_suites.py [--check]

`handcrafted-r` is each handcrafted problem with the largest radius of 0.1, 0.25, 0.5, 1 that
the oracle solves; `random-r` is `generate_disc(K, 20, seed=100 + K)` for K = 1..5
(benchmark/problems/disc_suites.py, docs/problems.md). With --check nothing is written; the
exit code is 1 when a shipped file differs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmark.problems.disc_suites import handcrafted_r, random_r  # noqa: E402
from benchmark.problems.io import dump_problem  # noqa: E402
from benchmark.problems.suites import DATA_DIR, load_suite, write_suite  # noqa: E402


def suites() -> dict[str, list]:
    return {"handcrafted-r": handcrafted_r(load_suite("handcrafted")), "random-r": random_r()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the shipped files")
    args = parser.parse_args()
    stale = []
    for suite, problems in suites().items():
        if args.check:
            folder = DATA_DIR / suite
            stale += [p.id for p in problems
                      if not (folder / f"{p.id}.json").exists()
                      or (folder / f"{p.id}.json").read_text(encoding="utf-8") != dump_problem(p)]
            continue
        out = write_suite(suite, problems, with_difficulty=False)
        print(f"wrote {len(problems)} problems to {out}", file=sys.stderr)
    if stale:
        print(f"{len(stale)} shipped file(s) differ: {', '.join(stale[:5])}", file=sys.stderr)
        return 1
    if args.check:
        print("both disc suites regenerate byte for byte", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
