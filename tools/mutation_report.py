"""Summarise a mutmut run: per module, how many mutants the tests killed, and every survivor.

    python tools/mutation_report.py mutants/results.txt    (from `mutmut results --all true`)
        [--summary tools/mutation_summary.json --commit TEXT --wall-seconds N [--fresh]]

A survivor is a mutant the selected tests did not catch ("survived" or "no tests"); a timeout
counts as caught (the mutant made a test hang). Each survivor in tools/mutation_equivalents.txt
is shown with the reason it is equivalent to the original code. Exit status 1 when a verdict-logic
module has a survivor nobody explained, or when the equivalents file lists a mutant that is no
longer a survivor (the list must describe the current code); the hint modules are reported with
their score, their unexplained survivors listed.

With --summary (tools/mutation.sh passes it) the same figures are also written as JSON, kept in
the repository: the tool and its version, the commit the run tested, the date, the run's wall
time (and the last fresh run's, which a resumed run keeps), the counts per module and every
survivor with its reason (null when it has none).
tests/test_mutation_summary.py checks that the stored summary and the equivalents file agree.
"""

from __future__ import annotations

import argparse
import datetime
import json
import re
import sys
from collections import Counter, defaultdict
from importlib import metadata
from pathlib import Path

VERDICT_MODULES = ("benchmark.checker.exact", "benchmark.checker.clearance", "benchmark.checker.verdict",
                   "benchmark.checker.path", "benchmark.geometry.polygon", "benchmark.geometry.numbers")
HINT_MODULES = ("benchmark.hints.collision", "benchmark.hints.free_space", "benchmark.hints.decimals")
CAUGHT = {"killed", "timeout"}
EQUIVALENTS = Path(__file__).with_name("mutation_equivalents.txt")
_LINE = re.compile(r"^\s*(?P<name>benchmark\.[^:\s]+__mutmut_\d+):\s*(?P<status>.+?)\s*$")


def module_of(name: str) -> str:
    """`benchmark.checker.exact.x_path_facts__mutmut_3` -> `benchmark.checker.exact`."""
    return re.split(r"\.x(?:_|ǁ)", name, maxsplit=1)[0]


def read_results(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = _LINE.match(line)
        if m:
            out[m["name"]] = m["status"]
    return out


def read_equivalents(path: Path) -> dict[str, str]:
    """`NAME  reason` per line; `#` starts a comment; a reason may be shared by a run of names
    written one per line before it (lines with a name only)."""
    out: dict[str, str] = {}
    pending: list[str] = []
    if not path.exists():
        return out
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.split("#", 1)[0].rstrip() if not raw.lstrip().startswith("#") else ""
        if not line.strip():
            continue
        name, _, reason = line.strip().partition(" ")
        pending.append(name)
        if reason.strip():
            for n in pending:
                out[n] = reason.strip()
            pending = []
    for n in pending:
        out[n] = "(no reason given)"
    return out


def tally(results: dict[str, str], equivalents: dict[str, str]) -> dict[str, dict[str, object]]:
    """Per module (verdict modules, then hint modules): the count of each status, mutants,
    caught, equivalent, unexplained, score, and the module's survivors in name order."""
    by_module: dict[str, Counter[str]] = defaultdict(Counter)
    survivors: dict[str, list[str]] = defaultdict(list)
    for name, status in sorted(results.items()):
        module = module_of(name)
        by_module[module][status] += 1
        if status not in CAUGHT:
            survivors[module].append(name)
    out: dict[str, dict[str, object]] = {}
    for module in (*VERDICT_MODULES, *HINT_MODULES):
        counts = by_module.get(module, Counter())
        total = sum(counts.values())
        caught = sum(counts[s] for s in CAUGHT)
        explained = [n for n in survivors[module] if n in equivalents]
        # The score counts equivalent mutants as not killable: caught / (total - equivalent).
        denominator = total - len(explained)
        out[module] = {
            "statuses": dict(sorted(counts.items())),
            "mutants": total,
            "caught": caught,
            "equivalent": len(explained),
            "unexplained": len(survivors[module]) - len(explained),
            "score": f"{100 * caught / denominator:.1f}%" if denominator else "-",
            "survivors": survivors[module],
        }
    return out


def write_summary(path: Path, results: dict[str, str], equivalents: dict[str, str],
                  table: dict[str, dict[str, object]], *, commit: str, wall_seconds: int | None,
                  fresh: bool) -> None:
    try:
        version = metadata.version("mutmut")
    except metadata.PackageNotFoundError:
        version = "unknown"
    modules = {m: {k: v for k, v in row.items() if k != "survivors"} for m, row in table.items()}
    total: dict[str, object] = {k: sum(row[k] for row in table.values())  # type: ignore[misc]
                                for k in ("mutants", "caught", "equivalent", "unexplained")}
    statuses: Counter[str] = Counter()
    for row in table.values():
        statuses.update(row["statuses"])  # type: ignore[arg-type]
    total["statuses"] = dict(sorted(statuses.items()))
    today = datetime.date.today().isoformat()
    run = {"fresh": fresh, "wall_seconds": wall_seconds}
    # A resumed run re-tests only what changed: the last fresh run's time stays on record.
    last_fresh = {"date": today, "commit": commit, "wall_seconds": wall_seconds}
    if not fresh:
        try:
            last_fresh = json.loads(path.read_text(encoding="utf-8"))["last_fresh_run"]
        except (OSError, ValueError, KeyError, TypeError):
            last_fresh = {"date": None, "commit": None, "wall_seconds": None}
    doc = {
        "tool": "mutmut",
        "version": version,
        "commit": commit,
        "date": today,
        "run": run,
        "last_fresh_run": last_fresh,
        "modules": modules,
        "total": total,
        "survivors": {n: {"status": results[n], "reason": equivalents.get(n)}
                      for row in table.values() for n in row["survivors"]},  # type: ignore[attr-defined]
    }
    path.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--summary", type=Path, help="also write the figures as JSON here")
    parser.add_argument("--commit", default="unknown", help="the commit the run tested")
    parser.add_argument("--wall-seconds", type=int, help="how long the run took")
    parser.add_argument("--fresh", action="store_true", help="the run started from scratch")
    args = parser.parse_args(argv)
    results = read_results(args.results)
    if not results:
        print(f"error: no mutant results in {args.results}", file=sys.stderr)
        return 2
    equivalents = read_equivalents(EQUIVALENTS)
    table = tally(results, equivalents)

    failed = False
    print(f"{'module':<32}{'mutants':>8}{'caught':>8}{'equiv.':>8}{'unexpl.':>9}{'score':>8}")
    for module, row in table.items():
        print(f"{module:<32}{row['mutants']:>8}{row['caught']:>8}{row['equivalent']:>8}"
              f"{row['unexplained']:>9}{row['score']:>8}")
        if module in VERDICT_MODULES and row["unexplained"]:
            failed = True
    for module, row in table.items():
        names = row["survivors"]
        if not names:
            continue
        print(f"\n{module}:")
        for n in names:  # type: ignore[attr-defined]
            why = equivalents.get(n)
            print(f"  {n} [{results[n]}]: {why if why else 'UNEXPLAINED'}")
    stale = sorted(n for n in equivalents if results.get(n) in CAUGHT or n not in results)
    if stale:
        failed = True
        print("\nlisted in mutation_equivalents.txt but not a survivor of this run (update it):")
        for n in stale:
            print(f"  {n} [{results.get(n, 'not found')}]")
    if args.summary:
        write_summary(args.summary, results, equivalents, table, commit=args.commit,
                      wall_seconds=args.wall_seconds, fresh=args.fresh)
        print(f"\nsummary written to {args.summary}")
    if failed:
        print("\nFAILED: a verdict-logic module has a survivor with no reason, or the list is stale",
              file=sys.stderr)
        return 1
    print("\nevery verdict-logic survivor is explained as equivalent")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
