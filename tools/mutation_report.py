"""Summarise a mutmut run: per module, how many mutants the tests killed, and every survivor.

    python tools/mutation_report.py mutants/results.txt    (from `mutmut results --all true`)

A survivor is a mutant the selected tests did not catch ("survived" or "no tests"); a timeout
counts as caught (the mutant made a test hang). Each survivor in tools/mutation_equivalents.txt
is shown with the reason it is equivalent to the original code. Exit status 1 when a verdict-logic
module has a survivor nobody explained, or when the equivalents file lists a mutant that is no
longer a survivor (the list must describe the current code); the hint modules are reported with
their score, their unexplained survivors listed.
"""

from __future__ import annotations

import re
import sys
from collections import Counter, defaultdict
from pathlib import Path

VERDICT_MODULES = ("benchmark.checker.exact", "benchmark.checker.verdict", "benchmark.checker.path",
                   "benchmark.geometry.polygon", "benchmark.geometry.numbers")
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


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    results = read_results(Path(argv[0]))
    if not results:
        print(f"error: no mutant results in {argv[0]}", file=sys.stderr)
        return 2
    equivalents = read_equivalents(EQUIVALENTS)
    by_module: dict[str, Counter[str]] = defaultdict(Counter)
    survivors: dict[str, list[str]] = defaultdict(list)
    for name, status in sorted(results.items()):
        module = module_of(name)
        by_module[module][status] += 1
        if status not in CAUGHT:
            survivors[module].append(name)

    failed = False
    print(f"{'module':<32}{'mutants':>8}{'caught':>8}{'equiv.':>8}{'unexpl.':>9}{'score':>8}")
    for module in (*VERDICT_MODULES, *HINT_MODULES):
        counts = by_module.get(module, Counter())
        total = sum(counts.values())
        caught = sum(counts[s] for s in CAUGHT)
        explained = [n for n in survivors[module] if n in equivalents]
        unexplained = [n for n in survivors[module] if n not in equivalents]
        # The score counts equivalent mutants as not killable: caught / (total - equivalent).
        denominator = total - len(explained)
        score = f"{100 * caught / denominator:.1f}%" if denominator else "-"
        print(f"{module:<32}{total:>8}{caught:>8}{len(explained):>8}{len(unexplained):>9}"
              f"{score:>8}")
        if module in VERDICT_MODULES and unexplained:
            failed = True
    for module in (*VERDICT_MODULES, *HINT_MODULES):
        names = survivors[module]
        if not names:
            continue
        print(f"\n{module}:")
        for n in names:
            why = equivalents.get(n)
            print(f"  {n} [{results[n]}]: {why if why else 'UNEXPLAINED'}")
    stale = sorted(n for n in equivalents if results.get(n) in CAUGHT or n not in results)
    if stale:
        failed = True
        print("\nlisted in mutation_equivalents.txt but not a survivor of this run (update it):")
        for n in stale:
            print(f"  {n} [{results.get(n, 'not found')}]")
    if failed:
        print("\nFAILED: a verdict-logic module has a survivor with no reason, or the list is stale",
              file=sys.stderr)
        return 1
    print("\nevery verdict-logic survivor is explained as equivalent")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
