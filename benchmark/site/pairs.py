"""One paired comparison of two runs on one suite: the sign-flip test and the paired bootstrap.

Shared by the track tables (ranked pairs and tie groups, `board`) and the effect tables
(`effects`); see `benchmark.runs.inference` for the statistics.
"""

from __future__ import annotations

from dataclasses import dataclass

from benchmark.runs import inference
from benchmark.site.runinfo import SiteRun

__all__ = ["PairTest", "pair_test"]


@dataclass(frozen=True)
class PairTest:
    a: str  # site ids, a ranked above b
    b: str
    p: float
    method: str  # "exact" or "monte carlo"
    problems: int  # compared (problems with a rate on both sides)
    difference: inference.Interval | None  # S%(a) - S%(b), paired bootstrap
    q: float = 1.0  # Holm-adjusted over the test's family
    differing: int = 0  # compared problems whose rates differ (the test's effective size)


def pair_test(a: SiteRun, b: SiteRun, suite: str) -> PairTest:
    """S%(a) - S%(b) on `suite`, paired over the problems both have, seeded from both runs."""
    seed = inference.seed_from(a.content_hash, b.content_hash, suite)
    ra, rb = {suite: a.rates.get(suite, {})}, {suite: b.rates.get(suite, {})}
    p, method, n = inference.sign_flip_test(ra, rb, seed)
    return PairTest(a.id, b.id, p, method, n, inference.paired_difference_interval(ra, rb, seed),
                    differing=inference.differing_problems(ra, rb))
