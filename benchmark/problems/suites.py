"""The shipped suites (package data) and how a CLI argument names a problem.

Each suite is a folder `data/<suite>/` with one canonical file per problem and an
`index.json` that lists the ids in the suite's order (the paper's order for `handcrafted`).
An argument ending in `.json` is a file path; anything else is an id, and an unknown id gets
the closest known ids in its message.
"""

from __future__ import annotations

import difflib
import hashlib
import json
from functools import cache
from pathlib import Path

from benchmark.errors import BadInputError, UnknownProblemError
from benchmark.fileio import write_text_atomic
from benchmark.problems.io import dump_problem, dumps_canonical, load_problem
from benchmark.problems.model import SUITES, Problem

DATA_DIR = Path(__file__).resolve().parent / "data"


def suite_ids(suite: str) -> list[str]:
    """The ids of a shipped suite, in the suite's order."""
    if suite not in SUITES:
        close = difflib.get_close_matches(suite, SUITES, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise BadInputError(f"unknown suite {suite!r}{hint} (suites: {', '.join(SUITES)})")
    index = DATA_DIR / suite / "index.json"
    if not index.exists():
        return []
    return list(json.loads(index.read_text())["problems"])


@cache
def _id_to_suite() -> dict[str, str]:
    table: dict[str, str] = {}
    for suite in SUITES:
        for pid in suite_ids(suite):
            if pid in table:
                raise RuntimeError(f"id {pid} is in two suites ({table[pid]}, {suite})")
            table[pid] = suite
    return table


def all_ids() -> list[str]:
    """Every shipped id, suite by suite."""
    return list(_id_to_suite())


@cache
def get_problem(problem_id: str) -> Problem:
    """A shipped problem by id."""
    suite = _id_to_suite().get(problem_id)
    if suite is None:
        close = difflib.get_close_matches(problem_id, all_ids(), n=3, cutoff=0.5)
        hint = f"; closest: {', '.join(close)}" if close else ""
        raise UnknownProblemError(
            f"unknown problem {problem_id!r}{hint} (see `hintbench problems list`)"
        )
    return load_problem(DATA_DIR / suite / f"{problem_id}.json")


def resolve_problem(arg: str) -> Problem:
    """A problem from a CLI argument: a path when it ends in .json, otherwise a shipped id."""
    if arg.endswith(".json"):
        return load_problem(arg)
    return get_problem(arg)


def load_suite(suite: str) -> list[Problem]:
    """Every problem of a shipped suite, in order."""
    return [get_problem(pid) for pid in suite_ids(suite)]


def suite_hash(suite: str) -> str:
    """sha256 over the suite's index and problem files, in order (goes into run manifests)."""
    h = hashlib.sha256()
    folder = DATA_DIR / suite
    h.update((folder / "index.json").read_bytes())
    for pid in suite_ids(suite):
        h.update((folder / f"{pid}.json").read_bytes())
    return h.hexdigest()


def write_suite(suite: str, problems: list[Problem], *, with_difficulty: bool = True,
                folder: Path | None = None) -> Path:
    """Maintainer helper: write a suite folder (problem files + index), difficulty included."""
    from dataclasses import replace

    out = folder or DATA_DIR / suite
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.json"):
        old.unlink()
    for problem in problems:
        if with_difficulty:
            # Deferred for start-up cost: the planner (numpy and the checker) is needed only
            # to write a suite, never to read one.
            from benchmark.planner import difficulty_of

            problem = replace(problem, difficulty=difficulty_of(problem))
        write_text_atomic(out / f"{problem.id}.json", dump_problem(problem))
    index = {"schema_version": 1, "suite": suite, "problems": [p.id for p in problems]}
    write_text_atomic(out / "index.json", dumps_canonical(index) + "\n")
    _id_to_suite.cache_clear()
    get_problem.cache_clear()
    return out
