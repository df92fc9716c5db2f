"""The checker engines the tests run: both by default.

`HINTBENCH_TEST_ENGINES=exact` (tools/mutation.sh sets it) skips the z3 engine, which is not
under mutation and is the slowest part of every checker test: a mutant of the shared code is
still caught by the exact engine against the independent reference.
"""

from __future__ import annotations

import os

ENGINES = tuple(e for e in os.environ.get("HINTBENCH_TEST_ENGINES", "exact,z3").split(",") if e)
# What the `engine` fixture (conftest.py) runs: the exact engine once through each of its two
# routes ("exact": plain Python integers for short paths; "exact-arrays": numpy always).
ENGINE_RUNS = tuple(r for e in ENGINES for r in ((e, "exact-arrays") if e == "exact" else (e,)))


def check_every_way(problem, path, workspace_check=True):  # type: ignore[no-untyped-def]
    """The verdict of each engine, the exact engine once through each of its two routes (plain
    Python integers for short paths, numpy arrays for long ones), so a test of one case tests
    both whatever the case's size."""
    from benchmark.checker import check_path, exact

    verdicts = []
    for engine in ENGINES:
        limits = (10**9, 0) if engine == "exact" else (exact.SMALL_PATH_WORK,)
        for limit in limits:
            saved, exact.SMALL_PATH_WORK = exact.SMALL_PATH_WORK, limit
            try:
                verdicts.append(check_path(problem, path, engine=engine,
                                           workspace_check=workspace_check))
            finally:
                exact.SMALL_PATH_WORK = saved
    return verdicts
