"""The comparison pages: one per pair of ranked runs in a track, and the index of tie groups.

See `benchmark.site.board` for how pairs are tested and tie groups formed. A pair page compares
the two runs on the problems both have a rate for (error-only problems dropped from both): the
sign-flip test's raw and Holm-adjusted p, the paired difference of S% with its interval, the
per-problem rates side by side, and N and PL over the problems both runs solved.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import Any

from benchmark.runs.table import display_name
from benchmark.site.board import ALPHA, PairTest, SuiteSection, TrackTable
from benchmark.site.formatting import fixed, p_relation, p_value
from benchmark.site.runinfo import SiteRun

__all__ = ["compare_context", "compare_index_context", "pair_file", "signed_points"]


def pair_file(track_key: str, a: str, b: str) -> str:
    lo, hi = sorted((a, b))
    return f"compare/{track_key}/{lo}__vs__{hi}.html"


def signed_points(x: Fraction | float | None) -> str:
    """A difference of proportions in percentage points with its sign: "+3.0", "-12.5"."""
    if x is None:
        return "-"
    value = Fraction(x) * 100
    text = fixed(value, 1)
    return text if text.startswith("-") else f"+{text}"


def interval_points(test: PairTest) -> str:
    if test.difference is None:
        return "-"
    return f"{signed_points(test.difference.lo)} to {signed_points(test.difference.hi)}"


def _solved_means(episodes: Sequence[Mapping[str, Any]], problems: set[str]) -> tuple[str, str]:
    """Mean N and PL over the successful episodes of `problems`."""
    wins = [e for e in episodes if e.get("outcome") == "success" and e.get("problem") in problems]
    if not wins:
        return "-", "-"
    n = sum(Fraction(e["N"]) for e in wins) / len(wins)
    pl = [Fraction(e["PL"]) for e in wins if e.get("PL") is not None]
    return fixed(n), fixed(sum(pl, Fraction(0)) / len(pl)) if pl else "-"


def compare_context(table: TrackTable, a: SiteRun, b: SiteRun) -> dict[str, Any]:
    """The page for runs a and b of one track (a ranked above b)."""
    test = table.pairs[(a.id, b.id)]
    suite = table.suite
    ra, rb = a.rates.get(suite, {}), b.rates.get(suite, {})
    common = sorted(set(ra) & set(rb))
    rows = [{"problem": p, "label": display_name(p), "a": fixed(ra[p] * 100, 1),
             "b": fixed(rb[p] * 100, 1), "diff": signed_points(ra[p] - rb[p]),
             "differs": ra[p] != rb[p]} for p in common]
    both_solved = {p for p in common if ra[p] > 0 and rb[p] > 0}
    n_a, pl_a = _solved_means(a.episodes, both_solved)
    n_b, pl_b = _solved_means(b.episodes, both_solved)
    return {
        "a": {"id": a.id, "href": f"runs/{a.id}/index.html", "status": a.status,
              "s": fixed((a.suite_score(suite) or 0) * 100, 1), "N": n_a, "PL": pl_a},
        "b": {"id": b.id, "href": f"runs/{b.id}/index.html", "status": b.status,
              "s": fixed((b.suite_score(suite) or 0) * 100, 1), "N": n_b, "PL": pl_b},
        "suite": suite, "track_key": table.key, "standard": table.standard,
        "differs": table.differs, "p": p_relation(test.p), "q": p_relation(test.q),
        "significant": test.q < ALPHA, "raw_significant": test.p < ALPHA, "method": test.method,
        "problems": test.problems, "family": len(table.pairs),
        "difference": signed_points((a.suite_score(suite) or 0) - (b.suite_score(suite) or 0)),
        "interval": interval_points(test), "rows": rows, "both_solved": len(both_solved),
        "smallest_p": p_value(table.smallest_p),
    }


def compare_index_context(sections: Sequence[SuiteSection]) -> dict[str, Any]:
    out = []
    for section in sections:
        for table in section.tables:
            if len(table.ranked) < 2 and not table.groups:
                continue
            ids = [r.run.id for r in table.ranked]
            matrix = []
            for a in ids:
                cells: list[dict[str, Any] | None] = []
                for b in ids:
                    if a == b:
                        cells.append(None)
                        continue
                    test = table.pairs.get((a, b)) or table.pairs[(b, a)]
                    cells.append({"q": p_value(test.q), "significant": test.q < ALPHA,
                                  "href": pair_file(table.key, a, b)})
                matrix.append({"run": a, "cells": cells})
            out.append({
                "key": table.key, "suite": section.suite, "standard": table.standard,
                "differs": table.differs, "ids": ids, "matrix": matrix,
                "smallest_p": p_value(table.smallest_p), "problems": table.problems,
                "groups": [{"group": g["group"], "best": g["best"], "members": g["members"],
                            "tests": [{"run": r, "p": p_relation(t["p_value"]),
                                       "q": p_relation(t["p_holm"]), "tied": t["p_holm"] >= ALPHA}
                                      for r, t in g["tests"].items()]} for g in table.groups],
            })
    return {"tracks": out, "alpha": fixed(ALPHA, 2)}
