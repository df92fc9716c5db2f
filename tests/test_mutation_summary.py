"""The stored mutation summary (tools/mutation_summary.json, written by tools/mutation.sh) agrees
with the equivalents list (tools/mutation_equivalents.txt) and with itself. Runs no mutmut: it
reads the two files, so a list edited without a run, or a run stored without its list, fails
here. Refresh both with `bash tools/mutation.sh --fresh` (docs/checker.md)."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

TOOLS = Path(__file__).resolve().parent.parent / "tools"


def _report():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("mutation_report", TOOLS / "mutation_report.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


report = _report()
SUMMARY = json.loads((TOOLS / "mutation_summary.json").read_text(encoding="utf-8"))
EQUIVALENTS = report.read_equivalents(report.EQUIVALENTS)


def test_the_summary_names_the_tool_version_and_commit_the_script_uses():
    pinned = re.search(r"'mutmut==([^']+)'", (TOOLS / "mutation.sh").read_text(encoding="utf-8"))
    assert pinned and (SUMMARY["tool"], SUMMARY["version"]) == ("mutmut", pinned[1])
    assert re.fullmatch(r"[0-9a-f]{40}( \+ uncommitted changes)?", SUMMARY["commit"])
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", SUMMARY["date"])
    fresh = SUMMARY["last_fresh_run"]
    assert fresh["wall_seconds"] is not None and fresh["wall_seconds"] > 0


def test_every_module_is_reported():
    assert list(SUMMARY["modules"]) == [*report.VERDICT_MODULES, *report.HINT_MODULES]


@pytest.mark.parametrize("module", [*report.VERDICT_MODULES, *report.HINT_MODULES])
def test_each_modules_counts_add_up(module):
    row = SUMMARY["modules"][module]
    statuses = row["statuses"]
    assert row["mutants"] == sum(statuses.values()) > 0
    assert row["caught"] == sum(n for s, n in statuses.items() if s in report.CAUGHT)
    survivors = {n: s for n, s in SUMMARY["survivors"].items() if report.module_of(n) == module}
    assert len(survivors) == row["mutants"] - row["caught"]
    assert row["equivalent"] == sum(1 for s in survivors.values() if s["reason"])
    assert row["unexplained"] == sum(1 for s in survivors.values() if not s["reason"])
    denominator = row["mutants"] - row["equivalent"]
    assert row["score"] == f"{100 * row['caught'] / denominator:.1f}%"
    if module in report.VERDICT_MODULES:
        assert row["unexplained"] == 0, "a verdict-logic survivor with no reason"


def test_the_totals_are_the_modules_sums():
    modules = SUMMARY["modules"].values()
    for key in ("mutants", "caught", "equivalent", "unexplained"):
        assert SUMMARY["total"][key] == sum(row[key] for row in modules), key
    assert sum(SUMMARY["total"]["statuses"].values()) == SUMMARY["total"]["mutants"]


def test_every_survivor_has_the_listed_reason_and_every_listed_name_survived():
    survivors = SUMMARY["survivors"]
    reasoned = {n: s["reason"] for n, s in survivors.items() if s["reason"]}
    assert reasoned == EQUIVALENTS
    assert all(s["status"] not in report.CAUGHT for s in survivors.values())
    # Only the hint modules (reported, not gated) may keep a survivor with no reason.
    unreasoned = {report.module_of(n) for n in survivors if n not in reasoned}
    assert unreasoned <= set(report.HINT_MODULES), "a verdict-logic survivor with no reason"
