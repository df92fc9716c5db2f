"""Issue 30, items 1, 4, 8 and 10: no table treats episodes of one problem as independent
draws, and every transcribed table has one denominator.

* the paper's reported columns get the problem-level, suite-stratified bootstrap from what the
  paper prints (checked against the ideal bootstrap computed exactly by convolution, scipy's
  binomial for the random suite), with n = problems;
* a degenerate interval over several suites respects them (scipy's exact binomial per suite)
  and is marked approximate when a suite has 10 problems or fewer;
* the transcribed per-obstacle tables count a not re-checkable recorded failure as a failure,
  so the exact check never raises a score (checked against a count written out here);
* the problems index shows the mean over runs of each run's rate, never pooled trials.

Edge cases first (no site build), then the shipped transcribed runs, then the shared site."""

from __future__ import annotations

import csv
import json
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmark import BENCHMARK_VERSION
from benchmark.paper.tables import load_tables
from benchmark.runs import inference
from benchmark.runs.metrics import aggregate
from benchmark.site import build as site_build
from benchmark.site import pages
from benchmark.site.board import build_board
from benchmark.site.collect import RunSource
from benchmark.site.runinfo import SiteRun, site_runs

scipy_stats = pytest.importorskip("scipy.stats")

ROOT = Path(__file__).resolve().parents[1]
TRANSCRIBED = ROOT / "transcribed"
GEMINI, CLAUDE = "paper-gemini-1.5-pro-collision", "paper-claude-3.5-sonnet-label-text"


def _cp(k: int, n: int, level: float) -> tuple[float, float]:
    ci = scipy_stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)


def _ideal_bootstrap_quantiles(handcrafted: list[int], random_ones: int
                               ) -> tuple[np.ndarray, np.ndarray]:
    """The exact distribution of the stratified bootstrap's score for 10 handcrafted problems
    (successes out of 10 each) and 100 random ones (0/1), as (support, cdf) over 200ths.

    Resampling 10 handcrafted problems sums 10 independent draws from their successes:
    the 10-fold convolution of that empirical distribution. Resampling 100 random problems
    counts ones: Binomial(100, ones/100). The score is (sum_h / 100 + ones_r / 100) / 2."""
    pmf_one = np.bincount(handcrafted, minlength=11) / len(handcrafted)
    pmf_h = np.array([1.0])
    for _ in range(len(handcrafted)):
        pmf_h = np.convolve(pmf_h, pmf_one)
    pmf_r = scipy_stats.binom.pmf(np.arange(101), 100, random_ones / 100)
    pmf = np.convolve(pmf_h, pmf_r)  # over sum_h + ones_r = 200 * score
    return np.arange(len(pmf)) / 200, np.cumsum(pmf)


def _quantile(support: np.ndarray, cdf: np.ndarray, q: float) -> float:
    return float(support[int(np.searchsorted(cdf, q - 1e-12))])


# --- item 8: a degenerate interval respects the strata --------------------------------------


def _suites(**by_suite: list[int]) -> dict[str, dict[str, Fraction]]:
    return {s: {f"{s}-{i}": Fraction(v) for i, v in enumerate(vals)} for s, vals in by_suite.items()}


def test_a_degenerate_interval_over_two_suites_is_each_suites_exact_one_bonferroni():
    """Every problem solved: 10 handcrafted (half the weight) and 100 random. Pooling them as
    110 problems gave 96.7-100; each suite's exact interval at 97.5%, averaged, is wider."""
    ivl = inference.score_interval(_suites(handcrafted=[1] * 10, random=[1] * 100), 11)
    h, r = _cp(10, 10, 1 - 0.05 / 2), _cp(100, 100, 1 - 0.05 / 2)
    assert (ivl.lo, ivl.hi) == pytest.approx(((h[0] + r[0]) / 2, 1.0), abs=1e-9)
    assert ivl.lo < _cp(10, 10, 0.95)[0] + 0.15 and ivl.lo < 0.85  # not 96.7
    assert ivl.method == "exact binomial, per suite (Bonferroni)"
    assert ivl.problems == 110 and ivl.approximate


def test_a_degenerate_interval_with_suites_at_different_rates_contains_the_score():
    """Handcrafted all solved, random none: the score is 50%. The pooled exact interval
    (10 of 110) did not even contain it."""
    rates = _suites(handcrafted=[1] * 10, random=[0] * 100)
    ivl = inference.score_interval(rates, 5)
    assert ivl.lo < inference.score(rates) < ivl.hi
    h, r = _cp(10, 10, 0.975), _cp(0, 100, 0.975)
    assert (ivl.lo, ivl.hi) == pytest.approx(((h[0] + r[0]) / 2, (h[1] + r[1]) / 2), abs=1e-9)


def test_one_suite_keeps_the_plain_exact_interval():
    ivl = inference.score_interval(_suites(random=[1] * 100), 5)
    assert (ivl.lo, ivl.hi) == pytest.approx(_cp(100, 100, 0.95), abs=1e-9)
    assert ivl.method == "exact binomial" and not ivl.approximate


def test_a_bootstrap_interval_with_a_small_suite_is_marked_approximate():
    ivl = inference.score_interval(_suites(handcrafted=[1, 0] * 5, random=[1, 0] * 50), 3)
    assert ivl.method == "bootstrap" and ivl.problems == 110 and ivl.approximate
    assert not inference.score_interval(_suites(random=[1, 0] * 50), 3).approximate


def _episode(pid: str, suite: str, outcome: str, trial: int = 0) -> dict[str, Any]:
    won = outcome == "success"
    return {"problem": pid, "suite": suite, "n_obstacles": 1, "trial": trial,
            "outcome": outcome, "cap": 6, "n_proposals": 1 if won else 6,
            "N": 1 if won else None, "PL": 2 if won else None, "waypoints": 3 if won else None,
            "length_ratio": 1.0 if won else None, "format_errors": 0,
            "last_failure": [] if won else ["collision"], "tokens": None}


def _run(name: str, episodes: list[dict[str, Any]]) -> SiteRun:
    config = {"model": f"test:{name}", "preset": "collision", "hints": ["collision"],
              "suites": sorted({e["suite"] for e in episodes}), "trials": 1, "max_feedback": 5}
    doc = {"kind": "hintbench-run", "config": config, "episodes": episodes, "name": name,
           "manifest": {"benchmark_version": BENCHMARK_VERSION}}
    source = RunSource("local", Path(name), doc, "local", None)
    return SiteRun(id=name, source=source, config=config, manifest=dict(doc["manifest"]),
                   recording=None, episodes=episodes, results=aggregate(episodes))


def test_a_run_solving_everything_has_a_stratified_approximate_overall_interval():
    episodes = [_episode(f"h{i}", "handcrafted", "success", t) for i in range(10)
                for t in range(10)] + [_episode(f"r{i}", "random", "success") for i in range(100)]
    row = pages.run_row(_run("oracle-like", episodes))
    assert row["approximate"] and row["interval_method"].startswith("exact binomial, per suite")
    lo = float(re.split("[-\u2013]", row["interval"])[0])
    h, r = _cp(10, 10, 0.975), _cp(100, 100, 0.975)
    assert lo == pytest.approx(100 * (h[0] + r[0]) / 2, abs=0.051)


# --- item 1: the reported rows, from what the paper prints ----------------------------------


def test_the_reported_rates_are_the_papers_per_problem_rates():
    from benchmark.paper.reported import reported_rates

    table = load_tables().by_id("collision_hints")
    rates = reported_rates(table, 0)  # Gemini Pro 1.5
    assert [rates["handcrafted"][k] * 10 for k in pages.HANDCRAFTED_ORDER] == \
        [10, 10, 10, 9, 0, 7, 4, 6, 0, 0]
    assert len(rates["paper-random"]) == 100
    assert sum(rates["paper-random"].values()) == 19 + 19 + 15 + 9 + 6  # 95 95 75 45 30 of 20
    # The score is the pooled rate of the 200 episodes the paper's cells stand for.
    assert inference.score(rates) == Fraction(56 + 68, 200)


@pytest.mark.parametrize("table_id", ["collision_hints", "all_hints", "vision_results",
                                      "fine_tuning"])
def test_the_reported_intervals_are_the_ideal_stratified_bootstrap(table_id):
    """Tables I-IV, every column: the site's Monte Carlo interval lies within one point of the
    2.5% and 97.5% quantiles of the exact bootstrap distribution (10,000 draws)."""
    from benchmark.paper.reported import reported_interval, reported_rates

    table = load_tables().by_id(table_id)
    for i, _column in enumerate(table.columns):
        rates = reported_rates(table, i)
        handcrafted = [int(r * 10) for r in rates["handcrafted"].values()]
        ones = int(sum(rates["paper-random"].values()))
        support, cdf = _ideal_bootstrap_quantiles(handcrafted, ones)
        ivl = reported_interval(table, i)
        assert ivl is not None and ivl.problems == 110 and ivl.approximate
        if ivl.method != "bootstrap":  # cannot vary: both suites constant
            continue
        assert float(ivl.lo) == pytest.approx(_quantile(support, cdf, 0.025), abs=0.01)
        assert float(ivl.hi) == pytest.approx(_quantile(support, cdf, 0.975), abs=0.01)


def test_table_i_gemini_is_no_longer_the_pooled_wilson_interval():
    """The issue: Wilson on 200 pooled episodes read 55.1-68.4; over problems about 48.5-75.0."""
    from benchmark.paper.reported import reported_interval

    ivl = reported_interval(load_tables().by_id("collision_hints"), 0)
    assert float(ivl.lo) == pytest.approx(0.485, abs=0.01)
    assert float(ivl.hi) == pytest.approx(0.750, abs=0.01)


def test_reported_rows_say_n_is_problems_and_carry_the_interval():
    rows = pages.reported_rows(load_tables())
    assert len(rows) == 10
    for r in rows:
        assert (r["problems"], r["episodes"]) == (110, 200)
        assert r["method"] == "bootstrap" and r["approximate"]
    [gemini] = [r for r in rows if r["table"] == "I" and r["model"] == "gemini-1.5-pro-001"]
    assert re.fullmatch(r"4[89]\.\d[-\u2013]7[45]\.\d", gemini["interval"]), gemini["interval"]


# --- item 4: one denominator per transcribed table ------------------------------------------


def _transcribed(n_obstacles: int, *, recorded: bool, exact: bool | None) -> dict[str, Any]:
    """A transcribed episode summary; exact None: not re-checkable."""
    s: dict[str, Any] = {"problem": "paper-k1-00", "suite": "paper-random",
                         "n_obstacles": n_obstacles, "trial": 0,
                         "framework": {"success": recorded}}
    if exact is None:
        return {**s, "outcome": "error", "recheckable": False}
    return {**s, "outcome": "success" if exact else "failure", "recheckable": True,
            "framework_semantics": {"outcome": "success" if exact else "failure"}}


def test_a_not_recheckable_recorded_failure_is_a_failure_over_all_episodes():
    """Claude's 2-obstacle row: 20 episodes, 7 recorded successes, 5 not re-checkable (one a
    recorded success), 6 exact successes among the 15 re-checkable: 6/15 = 40% rose above the
    recorded 35%; over all 20 it is 30%."""
    from benchmark.paper.transcripts import one_denominator

    eps = ([_transcribed(2, recorded=True, exact=True)] * 6
           + [_transcribed(2, recorded=False, exact=False)] * 9
           + [_transcribed(2, recorded=True, exact=None)]
           + [_transcribed(2, recorded=False, exact=None)] * 4)
    [row] = one_denominator(eps)
    assert row == {"n_obstacles": 2, "episodes": 20, "recorded_successes": 7,
                   "not_recheckable": 5, "unchecked_successes": 1,
                   "framework_semantics_successes": 6, "exact_successes": 6}


def test_one_denominator_ignores_damaged_summaries():
    from benchmark.paper.transcripts import one_denominator

    eps = [{"n_obstacles": "two"}, {"n_obstacles": 1, "framework": "yes", "recheckable": True,
                                    "framework_semantics": None, "outcome": "success"}]
    [row] = one_denominator(eps)
    assert (row["episodes"], row["recorded_successes"], row["exact_successes"]) == (1, 0, 1)


def _shipped(run_id: str) -> SiteRun:
    doc = json.loads((TRANSCRIBED / run_id / "run.json").read_text())
    [run] = site_runs([RunSource("transcribed", TRANSCRIBED / run_id, doc, "transcribed",
                                 None)])
    return run


def _count_by_hand(run: SiteRun) -> dict[str, tuple[int, int, int, int]]:
    """label -> (episodes, recorded, framework semantics, exact), a not re-checkable episode
    a failure in the last two, written out from the run's episodes."""
    out: dict[str, list[int]] = {}
    for e in run.episodes:
        row = out.setdefault(f"{e['n_obstacles']} Obs", [0, 0, 0, 0])
        row[0] += 1
        row[1] += e["framework"]["success"]
        if e.get("recheckable"):
            row[2] += e["framework_semantics"]["outcome"] == "success"
            row[3] += e["outcome"] == "success"
    return {k: (v[0], v[1], v[2], v[3]) for k, v in out.items()}


@pytest.mark.skipif(not TRANSCRIBED.is_dir(), reason="no transcribed runs in this checkout")
def test_the_shipped_transcribed_tables_never_let_the_exact_check_raise_a_score():
    runs = [_shipped(GEMINI), _shipped(CLAUDE)]
    tables = {t["id"]: t for t in pages.transcribed_rows(runs, load_tables())}
    for run in runs:
        expected = _count_by_hand(run)
        for r in tables[run.id]["rows"]:
            n, recorded, loose, exact = expected[r["label"]]
            assert r["episodes"] == n == 20
            assert r["values"]["score"] == pytest.approx(exact / n, abs=1e-6)
            assert r["values"]["score_recorded"] == pytest.approx(recorded / n, abs=1e-6)
            assert r["values"]["score_framework_semantics"] == pytest.approx(loose / n, abs=1e-6)
            assert r["values"]["score"] <= r["values"]["score_framework_semantics"] \
                <= r["values"]["score_recorded"]
    exact = {(t, r["label"]): r["exact"] for t, v in tables.items() for r in v["rows"]}
    # The three cells the issue found raised: 35 -> 40, 10 -> 11, 30 -> 32.
    assert exact[(CLAUDE, "2 Obs")] == "30" and exact[(CLAUDE, "4 Obs")] == "10"
    assert exact[(GEMINI, "5 Obs")] == "30"
    [claude2] = [r for r in tables[CLAUDE]["rows"] if r["label"] == "2 Obs"]
    assert (claude2["not_recheckable"], claude2["unchecked_successes"]) == (5, 1)


@pytest.mark.skipif(not TRANSCRIBED.is_dir(), reason="no transcribed runs in this checkout")
def test_the_transcribed_csv_rows_have_one_denominator():
    runs = [_shipped(CLAUDE)]
    _json, text = site_build._leaderboard(runs, load_tables(), build_board([]))
    rows = {r["group"]: r for r in csv.DictReader(text.splitlines()) if r["kind"] == "transcribed"}
    two = rows["2 Obs"]
    assert (two["episodes"], two["recheckable"], two["unchecked_successes"]) == ("20", "15", "1")
    assert float(two["score"]) == pytest.approx(6 / 20)
    assert float(two["score_recorded"]) == pytest.approx(7 / 20)


# --- item 10: the problems index, one value per run -----------------------------------------


def test_difficulty_is_the_mean_over_runs_never_pooled_trials():
    """A deterministic run solving a problem in all 10 trials and another failing it once:
    pooled that is 10/11 = 90.9%; per run it is (1 + 0) / 2 = 50%."""
    from benchmark.site.difficulty import mean_rate_over_runs

    a = _run("a", [_episode("box", "handcrafted", "success", t) for t in range(10)])
    b = _run("b", [_episode("box", "handcrafted", "failure")])
    errors = _run("c", [{**_episode("box", "handcrafted", "failure"), "outcome": "error"}])
    assert mean_rate_over_runs([a, b, errors], "box") == (Fraction(1, 2), 2)
    assert mean_rate_over_runs([errors], "box") == (None, 0)
    assert mean_rate_over_runs([a], "wall") == (None, 0)


def test_the_problems_index_shows_the_mean_over_runs(site, site_sources):
    runs = site_runs(site_sources)
    html = (site / "problems" / "index.html").read_text()
    assert "S% (mean over runs)" in html and "(all runs)" not in html
    cells = re.findall(r'<a href="([a-z0-9-]+)\.html">[^<]*</a></td>.*?'
                       r'<td class="num" data-sort="[^"]*">([^<]*)</td>\n</tr>', html, re.S)
    assert cells
    for pid, shown in cells:
        rates = []
        for run in runs:  # written out: each run's rate over its non-error trials
            outcomes = [e["outcome"] for e in run.episodes if e.get("problem") == pid
                        and e["outcome"] != "error"]
            if outcomes:
                rates.append(Fraction(outcomes.count("success"), len(outcomes)))
        want = "-" if not rates else f"{float(100 * sum(rates) / len(rates)):.1f}"
        assert shown == want or abs(float(shown) - float(want)) < 0.051, pid


@pytest.fixture(scope="module")
def site(built_site) -> Path:
    return built_site


def test_the_index_reported_table_has_problem_level_intervals(site):
    html = (site / "index.html").read_text()
    reported = html[html.index('<table id="reported"'):]
    reported = reported[:reported.index("</table>")]
    assert "Wilson" not in reported and "110" in reported and "200 ep." in reported
    board = json.loads((site / "leaderboard.json").read_text())
    for r in board["reported"]:
        assert r["interval"]["method"] == "bootstrap" and r["interval"]["approximate"]
        assert (r["problems"], r["episodes"]) == (110, 200)
    rows = [r for r in csv.DictReader((site / "leaderboard.csv").open()) if r["kind"] == "reported"]
    assert rows and all((r["problems"], r["episodes"]) == ("110", "200") for r in rows)
