"""Problem-level statistics: the unit is the problem, never the trial.

Repeated trials of one problem are replicates, not independent draws: a deterministic model
repeats itself ten times, and even a sampled one shares the problem's difficulty across its
trials. So every interval and test here treats the problem as the unit of sampling:

* **S% of a suite** is the mean over its problems of each problem's success rate (successes
  over non-error trials). An overall score is the equal-weight mean of the suites' S% (for a
  standard 100 + 100 episode run that is also the pooled rate, since handcrafted has 10 trials
  of 10 problems and random 1 of 100).
* **Intervals**: a percentile bootstrap over whole problems, resampled within each suite (a
  stratified bootstrap), B = 10,000, seeded from the run's content hash, so a build is
  byte-identical and adding a run moves no other run's interval. The 95% interval is the 250th
  and 9,751st of the 10,000 sorted resampled scores. Where the bootstrap cannot vary (every
  problem's rate equal within each suite, e.g. 0% or 100%), an exact (Clopper-Pearson)
  binomial interval with the problems as units is used instead, so no interval has zero
  width. With several suites it respects the strata: each suite's exact interval at level
  1 - alpha/S (Bonferroni over the S suites), weighted as the score weighs them, so a
  10-problem suite that carries half the score cannot borrow the precision of a 100-problem
  one. An interval with a suite of 10 problems or fewer is marked approximate.
* **Pairwise tests**: a paired sign-flip permutation test of the difference in per-problem
  success rates, stratified by suite (the statistic weighs suites equally, as the score does):
  exact enumeration of all sign patterns of the non-zero differences up to 2^16 of them,
  otherwise Monte Carlo with B = 10,000 and p = (1 + k) / (1 + B). Two-sided. Holm's method
  adjusts a family of such p-values.

Everything is computed on integers (rates scaled to a common denominator), so results do not
depend on float summation order; only the Clopper-Pearson bounds use floats.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = [
    "B_RESAMPLES",
    "EXACT_LIMIT",
    "Interval",
    "clopper_pearson",
    "differing_problems",
    "holm",
    "paired_difference_interval",
    "problem_rates",
    "problem_spl",
    "score",
    "score_interval",
    "seed_from",
    "sign_flip_test",
    "smallest_p",
    "stratified_exact_interval",
]

B_RESAMPLES = 10_000
EXACT_LIMIT = 16  # exact enumeration for at most 2^16 sign patterns
ALPHA = 0.05
APPROXIMATE_BELOW = 11  # intervals from at most 10 problems are labelled approximate

Rates = Mapping[str, Sequence[Fraction]]  # suite -> per-problem values (rates, differences)
SuiteRates = Mapping[str, Mapping[str, Fraction]]  # suite -> problem -> success rate


def problem_rates(episodes: Iterable[Mapping[str, Any]]) -> dict[str, dict[str, Fraction]]:
    """suite -> problem -> success rate over that problem's non-error trials.

    A problem whose every trial is an error has no rate (it is left out)."""
    counts: dict[str, dict[str, list[int]]] = {}
    for e in episodes:
        if e.get("outcome") not in ("success", "failure"):
            continue
        cell = counts.setdefault(str(e["suite"]), {}).setdefault(str(e["problem"]), [0, 0])
        cell[0] += e["outcome"] == "success"
        cell[1] += 1
    return {suite: {p: Fraction(k, n) for p, (k, n) in sorted(problems.items())}
            for suite, problems in counts.items()}


SPL_DIGITS = 6  # an episode's SPL is rounded to the precision of its recorded length ratio


def problem_spl(episodes: Iterable[Mapping[str, Any]]) -> dict[str, dict[str, Fraction] | None]:
    """suite -> problem -> mean SPL over that problem's non-error trials (None for a suite with a
    success whose oracle length is unknown: its SPL cannot be computed).

    An episode's SPL is S * l* / max(l, l*) = 1 / max(1, length_ratio) for a success (the ratio
    is l / l*, recorded with the episode from the problem's oracle length) and 0 for a failure.
    It is rounded to 6 decimals, the ratio's own precision, so that the per-problem values share
    a small denominator and the bootstrap stays on exact integers."""
    sums: dict[str, dict[str, list[Fraction]]] = {}
    unknown: set[str] = set()
    for e in episodes:
        if e.get("outcome") not in ("success", "failure"):
            continue
        suite = str(e["suite"])
        value = Fraction(0)
        if e["outcome"] == "success":
            ratio = e.get("length_ratio")
            if ratio is None or isinstance(ratio, bool) or not isinstance(ratio, int | float) \
                    or not math.isfinite(ratio) or ratio <= 0:
                unknown.add(suite)
                ratio = 1
            value = round(1 / max(Fraction(1), Fraction(str(ratio))), SPL_DIGITS)
        sums.setdefault(suite, {}).setdefault(str(e["problem"]), []).append(Fraction(value))
    return {suite: None if suite in unknown else
            {p: sum(v, Fraction(0)) / len(v) for p, v in sorted(problems.items())}
            for suite, problems in sums.items()}


def score(rates: SuiteRates) -> Fraction | None:
    """The equal-weight mean over suites of each suite's mean problem rate."""
    means = [sum(r.values(), Fraction(0)) / len(r) for r in rates.values() if r]
    return sum(means, Fraction(0)) / len(means) if means else None


def seed_from(*parts: str) -> int:
    """A 64-bit seed from content hashes (sorted, so a pair gets one seed either way round)."""
    digest = hashlib.sha256("\n".join(sorted(parts)).encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big")


@dataclass(frozen=True)
class Interval:
    lo: Fraction | float
    hi: Fraction | float
    method: str  # "bootstrap", "exact binomial" or "exact binomial, per suite (Bonferroni)"
    problems: int
    smallest_stratum: int = 0  # problems in its smallest suite; 0: one stratum of `problems`

    @property
    def approximate(self) -> bool:
        """From 10 problems or fewer, or with a suite that small: a suite's problems carry
        its whole weight, however many the other suites have."""
        return min(self.problems, self.smallest_stratum or self.problems) < APPROXIMATE_BELOW

    def to_json(self) -> dict[str, Any]:
        return {"lo": round(float(self.lo), 6), "hi": round(float(self.hi), 6),
                "method": self.method, "problems": self.problems,
                "approximate": self.approximate}


def _weights(values: Rates) -> tuple[list[np.ndarray], int]:
    """Each suite's values as integers w over one denominator D, such that the stratified mean
    (1/S) sum_s (1/n_s) sum_i v_si equals sum of all w / D (exact; values may be negative)."""
    suites = [list(v) for v in values.values() if v]
    count = len(suites)
    dens = [math.lcm(*(v.denominator for v in s)) for s in suites]
    big = math.lcm(*(count * len(s) * den for s, den in zip(suites, dens, strict=True)))
    # int64 holds every partial sum when |w| * (number of values) stays below 2^62.
    largest = max((abs(int(v * den)) * (big // (count * len(s) * den))
                   for s, den in zip(suites, dens, strict=True) for v in s), default=0)
    total = sum(len(s) for s in suites)
    dtype: Any = np.int64 if largest * max(total, 1) < 2**62 else object
    out = []
    for s, den in zip(suites, dens, strict=True):
        factor = big // (count * len(s) * den)
        out.append(np.array([int(v * den) * factor for v in s], dtype=dtype))
    return out, big


def _bootstrap(values: Rates, seed: int, b: int) -> tuple[np.ndarray, int]:
    """b stratified resamples of the stratified mean, as sorted integers over D, and D.

    Remembered by value (the draws are read-only): a site build asks for the same interval
    of a run on its run page, its board rows and its comparisons, 111 requests for 47
    distinct intervals on the shipped runs, at 8-17 ms each."""
    return _bootstrap_of(tuple((suite, tuple(v)) for suite, v in values.items()), seed, b)


@functools.lru_cache(maxsize=256)
def _bootstrap_of(values: tuple[tuple[str, tuple[Fraction, ...]], ...], seed: int, b: int
                  ) -> tuple[np.ndarray, int]:
    weights, big = _weights(dict(values))
    rng = np.random.Generator(np.random.PCG64(seed))
    total = np.zeros(b, dtype=weights[0].dtype)
    for w in weights:
        idx = rng.integers(0, len(w), size=(b, len(w)))
        total = total + w[idx].sum(axis=1)
    draws = np.sort(total)
    draws.setflags(write=False)
    return draws, big


def _percentiles(sorted_draws: np.ndarray, level: float = 0.95) -> tuple[int, int]:
    """The k-th smallest and k-th largest of the draws, k = B (1 - level) / 2 (250 of 10,000)."""
    k = int(round(len(sorted_draws) * (1 - level) / 2))
    return int(sorted_draws[k - 1]), int(sorted_draws[len(sorted_draws) - k])


def score_interval(rates: SuiteRates, seed: int, b: int = B_RESAMPLES) -> Interval | None:
    """The stratified percentile bootstrap interval of `score`, or the exact binomial one
    where the bootstrap cannot vary (see the module docstring)."""
    suites = {s: list(r.values()) for s, r in rates.items() if r}
    n_problems = sum(len(r) for r in suites.values())
    if not n_problems:
        return None
    smallest = min(len(r) for r in suites.values())
    draws, big = _bootstrap(suites, seed, b)
    lo, hi = _percentiles(draws)
    if lo != hi:
        return Interval(Fraction(lo, big), Fraction(hi, big), "bootstrap", n_problems, smallest)
    return stratified_exact_interval(suites)


def stratified_exact_interval(suites: Rates, alpha: float = ALPHA) -> Interval:
    """The exact interval of the equal-weight mean over suites where the bootstrap cannot vary.

    One suite: Clopper-Pearson with its problems as the units (k = the sum of their rates).
    Several: each suite's Clopper-Pearson interval at level 1 - alpha/S, averaged with the
    score's equal weights. By Bonferroni all S cover at once with probability >= 1 - alpha,
    and then so does their mean; pooling the suites' problems instead would let a 10-problem
    suite with half the weight borrow the precision of a 100-problem one."""
    strata = [list(v) for v in suites.values() if v]
    n_problems = sum(len(v) for v in strata)
    if len(strata) == 1:
        clo, chi = clopper_pearson(sum(strata[0], Fraction(0)), n_problems, alpha)
        return Interval(clo, chi, "exact binomial", n_problems, n_problems)
    bounds = [clopper_pearson(sum(v, Fraction(0)), len(v), alpha / len(strata)) for v in strata]
    lo = math.fsum(b[0] for b in bounds) / len(strata)
    hi = math.fsum(b[1] for b in bounds) / len(strata)
    return Interval(lo, hi, "exact binomial, per suite (Bonferroni)", n_problems,
                    min(len(v) for v in strata))


def _differences(a: SuiteRates, b: SuiteRates) -> dict[str, list[Fraction]]:
    """Per suite, rate_a - rate_b for each problem both runs have a rate for (a problem with
    no non-error trial on either side is dropped from both)."""
    out: dict[str, list[Fraction]] = {}
    for suite in sorted(set(a) & set(b)):
        common = sorted(set(a[suite]) & set(b[suite]))
        if common:
            out[suite] = [a[suite][p] - b[suite][p] for p in common]
    return out


def differing_problems(a: SuiteRates, b: SuiteRates) -> int:
    """How many of the problems both runs have differ in their rate: the sign-flip test's
    effective sample size (a problem with the same rate on both sides cannot move it)."""
    return sum(1 for d in _differences(a, b).values() for x in d if x != 0)


def paired_difference_interval(a: SuiteRates, b: SuiteRates, seed: int,
                               b_resamples: int = B_RESAMPLES) -> Interval | None:
    """The bootstrap interval of score(a) - score(b) over the problems both have: the same
    resampled problems for both runs (the per-problem differences resampled within suites).
    A difference that cannot vary gives a zero-width interval here: it is then exactly 0."""
    diffs = _differences(a, b)
    n_problems = sum(len(d) for d in diffs.values())
    if not n_problems:
        return None
    draws, big = _bootstrap(diffs, seed, b_resamples)
    lo, hi = _percentiles(draws)
    return Interval(Fraction(lo, big), Fraction(hi, big), "bootstrap", n_problems,
                    min(len(d) for d in diffs.values()))


def sign_flip_test(a: SuiteRates, b: SuiteRates, seed: int,
                   b_resamples: int = B_RESAMPLES) -> tuple[float, str, int]:
    """(two-sided p, "exact" or "monte carlo", problems compared) for H0: no difference.

    The statistic is the stratified mean of the per-problem differences; under H0 each
    difference is as likely negative as positive, so its sign is flipped. Problems whose
    difference is 0 do not change the statistic and are left out of the enumeration."""
    diffs = _differences(a, b)
    n_problems = sum(len(d) for d in diffs.values())
    weights, _big = _weights(diffs) if n_problems else ([], 1)
    nonzero = [int(x) for w in weights for x in w if x != 0]
    if not nonzero:
        return 1.0, "exact", n_problems
    observed = abs(sum(nonzero))
    m = len(nonzero)
    dtype: Any = np.int64 if max(abs(x) for x in nonzero) * m < 2**62 else object
    w_arr = np.array(nonzero, dtype=dtype)
    if m <= EXACT_LIMIT:
        patterns = (((np.arange(2**m)[:, None] >> np.arange(m)) & 1) * 2 - 1).astype(dtype)
        hits = int((np.abs(patterns @ w_arr) >= observed).sum())
        return float(Fraction(hits, 2**m)), "exact", n_problems
    rng = np.random.Generator(np.random.PCG64(seed))
    signs = (rng.integers(0, 2, size=(b_resamples, m)) * 2 - 1).astype(dtype)
    k = int((np.abs(signs @ w_arr) >= observed).sum())
    return float(Fraction(1 + k, 1 + b_resamples)), "monte carlo", n_problems


def smallest_p(problems: int, b_resamples: int = B_RESAMPLES) -> float:
    """The smallest p-value the sign-flip test can give with this many problems (all of them
    differing): 2 / 2^n by enumeration, 1 / (1 + B) by Monte Carlo."""
    if problems <= 0:
        return 1.0
    if problems <= EXACT_LIMIT:
        return 2.0 / 2**problems
    return 1.0 / (1 + b_resamples)


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input order (ties keep their order)."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: (pvalues[i], i))
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


# --- the exact binomial interval -------------------------------------------------------------


def _betacf(a: float, b: float, x: float) -> float:
    """The continued fraction of the regularised incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 10_000):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def beta_cdf(x: float, a: float, b: float) -> float:
    """The regularised incomplete beta function I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
                     + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def beta_ppf(q: float, a: float, b: float) -> float:
    """The q-quantile of Beta(a, b), by bisection on `beta_cdf` (to about 1e-12)."""
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = (lo + hi) / 2
        if beta_cdf(mid, a, b) < q:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-13:
            break
    return (lo + hi) / 2


def clopper_pearson(k: Fraction | int, n: int, alpha: float = ALPHA) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval for k successes in n units; k may be fractional
    (a sum of problem rates), which the Beta form takes as it is."""
    k = Fraction(k)
    if not 0 <= k <= n or n <= 0:
        raise ValueError(f"clopper_pearson: need 0 <= k <= n, got {k}/{n}")
    lo = 0.0 if k == 0 else beta_ppf(alpha / 2, float(k), float(n - k + 1))
    hi = 1.0 if k == n else beta_ppf(1 - alpha / 2, float(k + 1), float(n - k))
    return lo, hi
