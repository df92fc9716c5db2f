#!/usr/bin/env python3
"""Maintainer script: transcribe ../shared/reference into hintbench's shipped problem files.

    python tools/import_reference.py [--reference ../shared/reference] [--suite S ...]

Writes benchmark/problems/data/handcrafted/ and .../paper-random/ (problem files and index),
with each problem's `difficulty` computed by the oracle planner (workspace containment on).
The numbers are facts from the paper's public framework; every literal is read as the exact
decimal it spells. Run it again after a planner change; the output is canonical and stable.

paper-random holds every instance the reference data gives: the 63 of `paper_random.json`
(the framework's problem files) and the 36 of `paper_random_recovered.json` (read from the
problem data printed in the stored runs' prompts; one of them identified only as probable,
which its problem file says). The paper's 100th, `5_Obstacles/random_env_15`, is lost.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmark.geometry.numbers import loads_exact  # noqa: E402
from benchmark.problems.io import problem_from_dict  # noqa: E402
from benchmark.problems.suites import DATA_DIR, write_suite  # noqa: E402

HANDCRAFTED = [  # (id, the paper's name, key in handcrafted.json, origin)
    ("box-boundary", "Box Boundary", "Box Boundary", "FACTEST"),
    ("easy", "Easy", "Easy", "FACTEST"),
    ("wall", "Wall", "Wall", "FACTEST"),
    ("box", "Box", "Box", "FACTEST"),
    ("canyon", "Canyon", "Canyon", "FACTEST"),
    ("diagonal-wall", "Diagonal Wall", "Diagonal Wall", "FACTEST"),
    ("curve", "Curve", "Curve", "FACTEST"),
    ("spiral", "Spiral", "Spiral", "FACTEST"),
    ("maze", "Maze", "Maze", "FACTEST"),
    ("scots", "Scots", "Scots", "SCOTS (Rungger & Zamani, HSCC 2016)"),
]

PAPER = "Wu & Mitra, Can LLMs plan paths with extra hints from solvers? (paper.tex)"


def _doc(pid: str, suite: str, name: str, entry: dict, source: dict) -> dict:
    return {
        "schema_version": 1,
        "id": pid,
        "suite": suite,
        "name": name,
        "init": entry["init"],
        "goal": entry["goal"],
        "obstacles": entry["obstacles"],
        "workspace": entry["bounds"]["workspace_vertices"],
        "source": source,
        "difficulty": None,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", default=str(ROOT.parent / "shared" / "reference"))
    parser.add_argument("--no-difficulty", action="store_true", help="skip the oracle planner")
    parser.add_argument("--suite", action="append", choices=("handcrafted", "paper-random"),
                        help="only this suite (repeatable) [default: both]")
    args = parser.parse_args()
    ref = Path(args.reference)

    suites = args.suite or ["handcrafted", "paper-random"]
    if "handcrafted" in suites:
        write_handcrafted(ref, not args.no_difficulty)
    if "paper-random" in suites:
        write_paper_random(ref, not args.no_difficulty)
    print(f"wrote {DATA_DIR}", file=sys.stderr)
    return 0


def write_handcrafted(ref: Path, with_difficulty: bool) -> None:
    hand = loads_exact((ref / "handcrafted.json").read_text())
    problems = []
    for pid, name, key, origin in HANDCRAFTED:
        entry = hand[key]
        source = {
            "paper": PAPER,
            "origin": origin,
            "framework_file": entry["source_file"],
            "framework_env_key": entry["framework_env_key"],
            "notes": entry.get("notes", ""),
        }
        problems.append(problem_from_dict(_doc(pid, "handcrafted", name, entry, source), key))
    write_suite("handcrafted", problems, with_difficulty=with_difficulty)


WORKSPACE = [[-2, -2], [22, -2], [22, 22], [-2, 22]]  # every random problem's (the reference)


def paper_id(key: str) -> str:
    """`3_Obstacles/random_env_19` -> `paper-k3-19`."""
    return f"paper-k{int(key.split('_', 1)[0])}-{key.rsplit('_', 1)[1]}"


def write_paper_random(ref: Path, with_difficulty: bool) -> None:
    rand = loads_exact((ref / "paper_random.json").read_text())
    recovered = loads_exact((ref / "paper_random_recovered.json").read_text())
    entries: dict[str, tuple[dict, dict]] = {}
    for key in (k for k in rand if k != "_meta"):
        entry = rand[key]
        entries[key] = (entry, {"paper": PAPER, "paper_key": key,
                                "framework_source": entry.get("source", "")})
    for key in (k for k in recovered if k != "_meta"):
        if key in entries:
            raise SystemExit(f"{key} is in both paper_random.json and the recovered set")
        entry = dict(recovered[key])
        entry["bounds"] = {"workspace_vertices": WORKSPACE}
        identification = str(entry.get("identification", ""))
        source = {"paper": PAPER, "paper_key": key,
                  "framework_source": str(entry.get("source", "")),
                  "recovered": "read from the problem data printed in the stored runs' prompts "
                               "(paper_random_recovered.json), not from a problem file",
                  "identification": identification}
        if identification.startswith("probable"):
            source["probable"] = ("only probably this key: identified by elimination, nothing "
                                  "else confirms it")
        entries[key] = (entry, source)
    problems = []
    for key in sorted(entries):
        entry, source = entries[key]
        n = int(key.split("_", 1)[0])
        ii = key.rsplit("_", 1)[1]
        name = f"Paper random {n} obstacle{'s' if n > 1 else ''} #{ii}"
        if "probable" in source:
            name += " (probable)"
        doc = _doc(paper_id(key), "paper-random", name, entry, source)
        problems.append(problem_from_dict(doc, key))
    write_suite("paper-random", problems, with_difficulty=with_difficulty)


if __name__ == "__main__":
    raise SystemExit(main())
