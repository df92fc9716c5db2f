"""Problem-level statistics (benchmark.runs.inference) against independent computations:
exact enumeration by brute force on tiny cases, scipy.stats.permutation_test on one stratum,
scipy.stats.binomtest and the Beta quantiles for the exact interval, and a bootstrap written
out plainly. Reads: edge cases, known answers, then properties."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.runs import inference as inf

scipy_stats = pytest.importorskip("scipy.stats")


def suites(**by_suite: list[Fraction | int]) -> dict[str, dict[str, Fraction]]:
    return {s: {f"{s}-{i}": Fraction(v) for i, v in enumerate(vals)} for s, vals in by_suite.items()}


# --- edge cases -----------------------------------------------------------------------------


def test_problem_rates_drop_error_trials_and_error_only_problems():
    eps = [{"suite": "h", "problem": "a", "outcome": o} for o in ("success", "failure", "error")]
    eps += [{"suite": "h", "problem": "b", "outcome": "error"}]
    assert inf.problem_rates(eps) == {"h": {"a": Fraction(1, 2)}}


def test_the_score_weighs_suites_equally_and_problems_within_them():
    rates = suites(handcrafted=[1, 0], random=[1, 1, 1, 0])
    assert inf.score(rates) == (Fraction(1, 2) + Fraction(3, 4)) / 2
    # A standard run: 10 handcrafted problems x 10 trials and 100 random x 1 pool to the same.
    assert inf.score(suites(handcrafted=[Fraction(7, 10)] * 10, random=[1] * 60 + [0] * 40)) \
        == Fraction(70 + 60, 200)


def test_no_problem_no_interval_and_no_difference_p_one():
    assert inf.score_interval({}, 1) is None
    assert inf.sign_flip_test(suites(h=[1, 0]), suites(h=[1, 0]), 1) == (1.0, "exact", 2)


def test_a_degenerate_bootstrap_falls_back_to_the_exact_binomial_interval():
    for value, n in ((0, 100), (1, 100), (0, 10)):
        ivl = inf.score_interval(suites(r=[value] * n), 7)
        assert ivl is not None and ivl.method == "exact binomial" and ivl.hi > ivl.lo
        ci = scipy_stats.binomtest(value * n, n).proportion_ci(0.95, method="exact")
        assert (ivl.lo, ivl.hi) == pytest.approx((ci.low, ci.high), abs=1e-9)
    # Every problem at the same non-trivial rate: the bootstrap cannot vary either.
    same = inf.score_interval(suites(h=[Fraction(1, 2)] * 10), 3)
    assert same.method == "exact binomial" and same.lo < 0.5 < same.hi and same.approximate


def test_the_smallest_attainable_p():
    assert inf.smallest_p(6) == 2 / 64
    assert inf.smallest_p(100) == 1 / 10_001
    assert inf.smallest_p(0) == 1.0


# --- known answers --------------------------------------------------------------------------


@pytest.mark.parametrize(("k", "n"), [(0, 5), (3, 10), (7, 7), (1, 100), (37, 50)])
def test_clopper_pearson_matches_scipy(k, n):
    lo, hi = inf.clopper_pearson(k, n)
    ci = scipy_stats.binomtest(k, n).proportion_ci(0.95, method="exact")
    assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-9)


@pytest.mark.parametrize(("k", "n"), [(Fraction(5, 2), 10), (Fraction(91, 10), 10)])
def test_a_fractional_count_uses_the_beta_quantiles(k, n):
    lo, hi = inf.clopper_pearson(k, n)
    beta = scipy_stats.beta
    assert lo == pytest.approx(beta.ppf(0.025, float(k), float(n - k + 1)), abs=1e-9)
    assert hi == pytest.approx(beta.ppf(0.975, float(k + 1), float(n - k)), abs=1e-9)


def test_holm_known_answers():
    assert inf.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert inf.holm([]) == []
    assert inf.holm([0.5, 0.5]) == [1.0, 1.0]


def _brute_force_p(diffs_by_suite: dict[str, list[Fraction]]) -> Fraction:
    """Every sign pattern of every difference, the statistic written out plainly."""
    flat = [(s, d) for s, ds in diffs_by_suite.items() for d in ds]
    sizes = {s: len(ds) for s, ds in diffs_by_suite.items()}

    def stat(signs):  # type: ignore[no-untyped-def]
        per = {s: Fraction(0) for s in sizes}
        for sign, (s, d) in zip(signs, flat, strict=True):
            per[s] += sign * d
        return abs(sum(per[s] / sizes[s] for s in sizes) / len(sizes))

    observed = stat([1] * len(flat))
    patterns = list(itertools.product((1, -1), repeat=len(flat)))
    return Fraction(sum(stat(p) >= observed for p in patterns), len(patterns))


@pytest.mark.parametrize("a_b", [
    ({"h": [1, 1, 1, 0]}, {"h": [0, 0, 1, 0]}),
    ({"h": [Fraction(7, 10), Fraction(1, 10), 1]}, {"h": [Fraction(3, 10), Fraction(2, 10), 0]}),
    ({"h": [1, 0, 1], "r": [1, 1, 0]}, {"h": [0, 0, 1], "r": [0, 1, 1]}),
    ({"h": [1, 1, 1, 1, 1, 1]}, {"h": [0, 0, 0, 0, 0, 0]}),
])
def test_exact_enumeration_matches_brute_force_on_tiny_cases(a_b):
    a, b = (suites(**x) for x in a_b)
    p, method, n = inf.sign_flip_test(a, b, 11)
    diffs = {s: [a[s][k] - b[s][k] for k in sorted(a[s])] for s in a}
    assert method == "exact" and n == sum(len(v) for v in a.values())
    assert p == float(_brute_force_p(diffs))


def test_one_stratum_matches_scipys_paired_permutation_test():
    rng = np.random.default_rng(5)
    a = [Fraction(int(x), 10) for x in rng.integers(0, 11, 12)]
    b = [Fraction(int(x), 10) for x in rng.integers(0, 11, 12)]
    p, method, _ = inf.sign_flip_test(suites(h=a), suites(h=b), 3)
    result = scipy_stats.permutation_test(
        ([float(x) for x in a], [float(x) for x in b]),
        lambda x, y, axis: np.mean(x - y, axis=axis), permutation_type="samples",
        n_resamples=math.inf, alternative="two-sided")
    assert method == "exact" and p == pytest.approx(result.pvalue, abs=1e-12)


def test_monte_carlo_beyond_two_to_the_sixteen_patterns():
    a, b = suites(r=[1] * 30 + [0] * 10), suites(r=[0] * 30 + [1] * 10)
    p, method, n = inf.sign_flip_test(a, b, 9)
    assert method == "monte carlo" and n == 40
    # 30 differences of +1 and 10 of -1: |sum| >= 20 when at most 10 or at least 30 of 40 random
    # signs are +: the exact tail, which Monte Carlo (B = 10,000) estimates as (1 + k)/(1 + B).
    exact = 2 * sum(math.comb(40, k) for k in range(30, 41)) / 2**40
    assert p >= 1 / 10_001 and abs(p - exact) < 0.002
    assert inf.sign_flip_test(a, b, 9) == (p, method, n)  # seeded: the same every time


# --- properties -----------------------------------------------------------------------------


rate_lists = st.lists(st.integers(0, 10).map(lambda k: Fraction(k, 10)), min_size=1, max_size=12)


@settings(max_examples=40)
@given(rate_lists, st.integers(0, 2**40))
def test_the_bootstrap_is_the_plain_one(rates, seed):
    """The same draws as a plain loop over numpy's generator, and the 250th/9,751st."""
    ivl = inf.score_interval({"s": {str(i): r for i, r in enumerate(rates)}}, seed)
    rng = np.random.Generator(np.random.PCG64(seed))
    idx = rng.integers(0, len(rates), size=(10_000, len(rates)))
    means = sorted(sum((rates[j] for j in row), Fraction(0)) / len(rates) for row in idx.tolist())
    lo, hi = means[249], means[9750]
    if lo != hi:
        assert (ivl.lo, ivl.hi, ivl.method) == (lo, hi, "bootstrap")
    else:
        assert ivl.method == "exact binomial"


@settings(max_examples=40)
@given(rate_lists, st.integers(0, 2**40))
def test_a_run_against_itself_never_differs(rates, seed):
    a = {"s": {str(i): r for i, r in enumerate(rates)}}
    assert inf.sign_flip_test(a, a, seed)[0] == 1.0
    d = inf.paired_difference_interval(a, a, seed)
    assert (d.lo, d.hi) == (0, 0)


@settings(max_examples=40)
@given(rate_lists, rate_lists, st.integers(0, 2**40))
def test_the_test_is_symmetric_and_the_interval_is_its_mirror(ra, rb, seed):
    n = min(len(ra), len(rb))
    a = {"s": {str(i): r for i, r in enumerate(ra[:n])}}
    b = {"s": {str(i): r for i, r in enumerate(rb[:n])}}
    assert inf.sign_flip_test(a, b, seed)[0] == inf.sign_flip_test(b, a, seed)[0]
    ab, ba = inf.paired_difference_interval(a, b, seed), inf.paired_difference_interval(b, a, seed)
    assert (ab.lo, ab.hi) == (-ba.hi, -ba.lo)
