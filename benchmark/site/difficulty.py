"""How hard a problem is across runs, for the problems index: one value per run, never pooled.

Pooling every run's episodes would count a deterministic run's ten identical trials ten times
and let the run with the most trials decide. So each run contributes its own success rate on
the problem (successes over its non-error trials), and the index shows their mean: the success
rate of the average run that attempted it.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

from benchmark.site.runinfo import SiteRun

__all__ = ["mean_rate_over_runs"]


def mean_rate_over_runs(runs: Sequence[SiteRun], problem_id: str) -> tuple[Fraction | None, int]:
    """(mean over runs of each run's success rate on `problem_id`, runs with a rate).

    A run whose every trial of the problem is an error has no rate and is left out; no run
    with a rate gives (None, 0)."""
    # Each run's per-problem rates are computed once, for the whole site (`SiteRun.rates`).
    rates = [by_problem[problem_id] for run in runs for by_problem in run.rates.values()
             if problem_id in by_problem]
    if not rates:
        return None, 0
    return sum(rates, Fraction(0)) / len(rates), len(rates)
