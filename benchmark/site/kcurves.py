"""success@k per suite, one value per problem (issue 30 item 11).

A run's suites have different feedback caps (the paper's handcrafted 21 proposals, random 6),
so one curve pooled over them would mix two x axes and let the suite with more episodes shape
it. Each suite gets its own curve over its own cap instead, and a point of it is S%'s own
definition applied to "solved within k proposals": the mean over the suite's problems of the
share of each problem's non-error trials solved within k. The last point is the suite's S%.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from benchmark.site.charts import success_at_k_chart

__all__ = ["suite_success_at_k", "success_at_k_charts"]


def _int(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def suite_success_at_k(episodes: Sequence[dict[str, Any]], suite: str) -> list[Fraction]:
    """success@k for k = 1..cap (the suite's largest episode cap): the mean over problems of
    each problem's share of non-error trials solved within k. Empty without such a trial."""
    by_problem: dict[str, list[int | None]] = {}  # the success's N, or None for a failure
    cap = 0
    for e in episodes:
        if e.get("suite") != suite or e.get("outcome") not in ("success", "failure"):
            continue
        cap = max(cap, _int(e.get("cap")) or 0)
        n = _int(e.get("N")) if e.get("outcome") == "success" else None
        by_problem.setdefault(str(e.get("problem")), []).append(n)
    if not by_problem or cap <= 0:
        return []
    out = []
    for k in range(1, cap + 1):
        shares = [Fraction(sum(1 for n in ns if n is not None and n <= k), len(ns))
                  for ns in by_problem.values()]
        out.append(sum(shares, Fraction(0)) / len(shares))
    return out


def success_at_k_charts(episodes: Sequence[dict[str, Any]], suites: Sequence[str],
                        labels: dict[str, str]) -> list[dict[str, Any]]:
    """One chart per suite that has an episode: {"suite", "label", "cap", "chart"}."""
    out = []
    for suite in suites:
        values = suite_success_at_k(episodes, suite)
        if values:
            label = labels.get(suite, suite)
            out.append({"suite": suite, "label": label, "cap": len(values),
                        "chart": success_at_k_chart(values, f"success@k: {label}")})
    return out
