"""What the site claims, checked against what the data can say (issue 30, items 2, 3, 5, 7, 12
and 15): N and PL labelled as means over successes and never sorted on, SPL beside S% with a
problem-level interval, the standard track's true name, effect tables that say when they
cannot tell, and data files that hold every row of the index.

Edge cases first (synthetic runs, no site build), then the shared site build."""

from __future__ import annotations

import csv
import itertools
import json
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from benchmark import BENCHMARK_VERSION
from benchmark.paper.tables import load_tables
from benchmark.problems.suites import get_problem
from benchmark.runs import inference
from benchmark.runs.config import PRESETS
from benchmark.runs.metrics import aggregate
from benchmark.site import build as site_build
from benchmark.site.board import build_board
from benchmark.site.collect import RunSource
from benchmark.site.pages import track_context
from benchmark.site.runinfo import SiteRun

scipy_stats = pytest.importorskip("scipy.stats")

ROOT = Path(__file__).resolve().parents[1]
PROBLEM_IDS = [f"p{i:02d}" for i in range(12)]


# --- synthetic runs -------------------------------------------------------------------------


def _episode(pid: str, outcome: str, ratio: float | None = 1.0, trial: int = 0,
             suite: str = "random") -> dict[str, Any]:
    won = outcome == "success"
    return {"problem": pid, "suite": suite, "n_obstacles": 1, "trial": trial,
            "outcome": outcome, "cap": 6, "n_proposals": 1 if won else 6,
            "N": 1 if won else None, "PL": 2 if won else None, "waypoints": 3 if won else None,
            "length_ratio": ratio if won else None, "format_errors": 0,
            "last_failure": [] if won else ["collision"], "tokens": None}


def _run(name: str, model: str, preset: str, wins: set[str], *,
         problems: list[str] | None = None) -> SiteRun:
    """A local run of `model` with `preset` on `problems`, solving those in `wins`."""
    episodes = [_episode(p, "success" if p in wins else "failure")
                for p in (problems or PROBLEM_IDS)]
    config = {"model": model, "preset": preset, "hints": list(PRESETS[preset]),
              "suites": ["random"], "trials": 1, "max_feedback": 5}
    doc = {"kind": "hintbench-run", "config": config, "episodes": episodes, "name": name,
           "manifest": {"benchmark_version": BENCHMARK_VERSION}}
    source = RunSource("local", Path(name), doc, "local", None)
    return SiteRun(id=name, source=source, config=config, manifest=dict(doc["manifest"]),
                   recording=None, episodes=episodes, results=aggregate(episodes))


def _effects(runs: list[SiteRun]) -> list[dict[str, Any]]:
    [section] = build_board(runs)
    return [e for t in section.tables for e in track_context(t)["effects"]]


def _brute_force_holm(ps: list[float]) -> list[float]:
    """Holm's adjusted p-values, written out: the i-th smallest times (m - i), running max."""
    order = sorted(range(len(ps)), key=lambda i: ps[i])
    out, running = [0.0] * len(ps), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        out[i] = running
    return out


def _brute_force_sign_flip(diffs: list[Fraction]) -> Fraction:
    """The two-sided sign-flip p by enumerating every sign pattern of the differences."""
    observed = abs(sum(diffs))
    hits = sum(abs(sum(s * d for s, d in zip(signs, diffs, strict=True))) >= observed
               for signs in itertools.product((1, -1), repeat=len(diffs)))
    return Fraction(hits, 2 ** len(diffs))


# --- SPL: known answers ---------------------------------------------------------------------


def test_spl_of_an_episode_is_the_oracle_length_over_the_longer_of_the_two():
    episodes = [_episode("a", "success", 2.0), _episode("a", "failure", trial=1),
                _episode("b", "success", 0.8),  # shorter than the oracle: capped at 1
                _episode("c", "failure")]
    spl = inference.problem_spl(episodes)
    assert spl == {"random": {"a": Fraction(1, 4), "b": Fraction(1), "c": Fraction(0)}}
    assert inference.score(spl) == Fraction(5, 12)


def test_spl_is_unknown_for_a_suite_with_a_success_of_unknown_oracle_length():
    episodes = [_episode("a", "success", None), _episode("b", "success", 1.0, suite="other")]
    assert inference.problem_spl(episodes) == {"random": None, "other": {"b": Fraction(1)}}


def test_spl_error_trials_are_no_measurement():
    episodes = [_episode("a", "success", 1.0), {**_episode("a", "failure"), "outcome": "error"}]
    assert inference.problem_spl(episodes) == {"random": {"a": Fraction(1)}}


# --- effect tables: edge cases --------------------------------------------------------------


def test_no_hint_effect_row_for_a_baseline_that_ignores_hints():
    runs = [_run("g-text", "baseline:greedy", "text", {"p00"}),
            _run("g-none", "baseline:greedy", "none", {"p00"})]
    assert _effects(runs) == []


def test_no_hint_effect_row_for_two_presets_that_send_the_same_hints():
    a = _run("m-text", "openai:m", "text", {"p00"})
    b = _run("m-text2", "openai:m", "text", set(PROBLEM_IDS))
    b.config["preset"] = "my-text"  # another name, the same hints: the model sees the same
    assert _effects([a, b]) == []


def test_hint_effects_are_holm_adjusted_within_the_models_family():
    runs = [_run("m-none", "openai:m", "none", set()),
            _run("m-collision", "openai:m", "collision", set(PROBLEM_IDS[:8])),
            _run("m-text", "openai:m", "text", set(PROBLEM_IDS[:11])),
            _run("other-none", "openai:other", "none", set()),
            _run("other-text", "openai:other", "text", set(PROBLEM_IDS))]
    effects = _effects(runs)
    mine = [e for e in effects if e["model"] == "m"]
    assert len(mine) == 3
    raw = [float(e["p_raw"]) for e in mine]
    for e, q in zip(mine, _brute_force_holm(raw), strict=True):
        assert e["p_holm"] == pytest.approx(q)
    # The other model's single pair is its own family of one: nothing to adjust.
    [other] = [e for e in effects if e["model"] == "other"]
    assert other["p_holm"] == other["p_raw"]
    assert other["verdict"].startswith("differs")


def test_an_effect_with_both_arms_at_zero_says_it_cannot_tell():
    runs = [_run("m-none", "openai:m", "none", set()), _run("m-text", "openai:m", "text", set())]
    [e] = _effects(runs)
    assert e["verdict"] == "cannot tell: both at 0%"
    assert e["interval"] == "-"  # no zero-width interval
    runs = [_run("m-none", "openai:m", "none", set(PROBLEM_IDS)),
            _run("m-text", "openai:m", "text", set(PROBLEM_IDS))]
    [e] = _effects(runs)
    assert e["verdict"] == "cannot tell: both at 100%" and e["interval"] == "-"


@pytest.mark.parametrize("differing", [1, 3, 5])
def test_an_effect_that_cannot_reach_p_below_005_says_so(differing):
    wins = set(PROBLEM_IDS[:differing])
    runs = [_run("m-none", "openai:m", "none", set()), _run("m-text", "openai:m", "text", wins)]
    [e] = _effects(runs)
    # Every difference in one direction gives the test's smallest p; brute force agrees.
    smallest = _brute_force_sign_flip([Fraction(1)] * differing)
    assert smallest == Fraction(2, 2**differing)
    assert e["verdict"] == (f"cannot tell: at best p = {float(smallest):.4f} with {differing} "
                            f"differing problem{'s' if differing > 1 else ''}")


def test_an_effect_with_six_differing_problems_can_be_told():
    runs = [_run("m-none", "openai:m", "none", set()),
            _run("m-text", "openai:m", "text", set(PROBLEM_IDS[:6]))]
    [e] = _effects(runs)
    assert float(e["p_raw"]) == pytest.approx(2 / 64)
    assert e["verdict"] == "differs (Holm p = 0.0313)"  # 2/64, rounded half up


def test_a_family_too_large_for_holm_to_reach_005_says_so():
    # Three pairs; the smallest raw p any can give is 2/2^6, and Holm multiplies it by 3.
    runs = [_run("m-none", "openai:m", "none", set(), problems=PROBLEM_IDS[:6]),
            _run("m-collision", "openai:m", "collision", set(PROBLEM_IDS[:6]),
                 problems=PROBLEM_IDS[:6]),
            _run("m-text", "openai:m", "text", set(PROBLEM_IDS[:6]), problems=PROBLEM_IDS[:6])]
    effects = {(e["preset_a"], e["preset_b"]): e for e in _effects(runs)}
    assert effects[("collision", "none")]["verdict"] == \
        "cannot tell: at best Holm p = 0.0938 over 3 comparisons"


# --- the shared site build ------------------------------------------------------------------


@pytest.fixture(scope="module")
def site(built_site) -> Path:
    return built_site


def _headers(html: str, table_marker: str) -> list[str]:
    """The <th> elements of the first table after `table_marker`, as raw HTML."""
    start = html.index(table_marker)
    head = html[start:html.index("</thead>", start)]
    return [h.split(">", 1)[0] + ">" + h.split(">", 1)[1].split("</th>")[0]
            for h in re.split(r"<th(?=[\s>])", head)[1:]]


def test_n_and_pl_are_labelled_over_successes_and_never_sorted_on(site):
    index = (site / "index.html").read_text()
    assert "lower is better" not in index
    for marker in ('<table class="board sortable filterable" data-track=', '<table id="reported"'):
        heads = _headers(index, marker)
        means = [h for h in heads if h.split(">", 1)[1].startswith(("N<", "PL"))]
        assert len(means) == 2, heads
        for h in means:
            assert "over successes" in h and "data-type" not in h and "data-sort-first" not in h
    run_page = (site / "runs" / "acme-standard" / "index.html").read_text()
    assert "lower is better" not in run_page
    heads = _headers(run_page, '<table class="board sortable" id="per-problem"')
    for h in heads:
        if h.split(">", 1)[1].startswith(("N<", "PL", "Len. ratio")):
            assert "over successes" in h and "data-type" not in h
    assert "Mean N (over successes)" in run_page
    header = (site / "leaderboard.csv").read_text().splitlines()[0].split(",")
    assert "mean_N_over_successes" in header and "mean_PL_over_successes" in header
    assert "mean_N" not in header
    board = json.loads((site / "leaderboard.json").read_text())
    assert "successful episodes only" in board["field_notes"]["mean_N"]
    assert "never a ranking" in board["field_notes"]["mean_PL"]


def test_spl_sits_beside_s_with_the_problem_level_bootstrap(site, site_runs):
    index = (site / "index.html").read_text()
    heads = [h.split(">", 1)[1] for h in _headers(
        index, '<table class="board sortable filterable" data-track=')]
    assert heads[4:8] == ["S%", "95% interval", "SPL", "SPL 95% interval"]
    board = json.loads((site / "leaderboard.json").read_text())
    acme = next(r for r in board["runs"] if r["id"] == "acme-standard")["per_suite"]["random"]
    # Brute force from the path lengths and the problems' oracle lengths (not the ratio).
    doc = json.loads((site_runs["acme"] / "run.json").read_text())
    by_problem: dict[str, list[float]] = {}
    for e in doc["episodes"]:
        value = 0.0
        if e["outcome"] == "success":
            oracle = float(get_problem(e["problem"]).difficulty["oracle_length"])
            value = oracle / max(float(e["path_length"]), oracle)
        by_problem.setdefault(e["problem"], []).append(value)
    values = np.array([np.mean(v) for _, v in sorted(by_problem.items())])
    assert acme["spl"] == pytest.approx(values.mean(), abs=2e-6)
    assert 0 < acme["spl"] < acme["score"]  # greedy's successes are longer than the oracle's
    # The same bootstrap as S%: the same seed, so the same resampled problems.
    seed = inference.seed_from(doc_hash(site, "acme-standard"), "random")
    rng = np.random.Generator(np.random.PCG64(seed))
    idx = rng.integers(0, len(values), size=(10_000, len(values)))
    means = np.sort(values[idx].mean(axis=1))
    assert acme["spl_interval"]["method"] == "bootstrap"
    assert acme["spl_interval"]["lo"] == pytest.approx(means[249], abs=2e-6)
    assert acme["spl_interval"]["hi"] == pytest.approx(means[9750], abs=2e-6)
    # An independent bootstrap (scipy's own draws) lands close by.
    ref = scipy_stats.bootstrap((values,), np.mean, n_resamples=10_000, method="percentile",
                                random_state=np.random.default_rng(0)).confidence_interval
    assert acme["spl_interval"]["lo"] == pytest.approx(ref.low, abs=0.02)
    assert acme["spl_interval"]["hi"] == pytest.approx(ref.high, abs=0.02)
    zeta = next(r for r in board["runs"] if r["id"] == "zeta-standard")["per_suite"]["random"]
    assert zeta["spl"] == pytest.approx(1.0)  # the oracle is the ceiling
    assert zeta["spl_interval"]["method"] == "exact binomial"


def doc_hash(site: Path, run_id: str) -> str:
    board = json.loads((site / "leaderboard.json").read_text())
    return next(r["run_hash"] for r in board["runs"] if r["id"] == run_id)


def test_the_standard_track_is_named_hintbench_defaults(site):
    index = (site / "index.html").read_text()
    assert "(the paper's settings)" not in index and "standard track is the paper's" not in index
    assert "hintbench's defaults: the paper's suites, trials and caps" in index
    assert "the workspace check" in index and "3 free-space slices" in index


def test_the_format_effect_shows_each_arms_format_errors_and_says_it_cannot_tell(site):
    board = json.loads((site / "leaderboard.json").read_text())
    [effect] = [e for e in board["format_effects"] if e["suite"] == "random"]
    # The same baseline behind both arms: no problem differs, so nothing can be told.
    assert effect["verdict"] == "cannot tell: no problem differs"
    assert effect["interval"] == "-"
    index = (site / "index.html").read_text()
    start = index.index('id="format-effects-random"')
    table = index[start:index.index("</details>", start)]
    assert "Format errors (text &rarr; json)" in table
    assert "0% &rarr; 0%" in table and "cannot tell: no problem differs" in table


def test_the_citation_names_the_arxiv_id_and_the_year(site):
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    [paper] = [r for r in cff["references"] if r["title"].startswith("Can LLMs plan")]
    assert paper["year"] == 2024
    assert any(i == {"type": "other", "value": "arXiv:2410.05045",
                     "description": "arXiv preprint"} for i in paper["identifiers"])
    assert paper["url"] == "https://arxiv.org/abs/2410.05045"
    index = (site / "index.html").read_text()
    cite = index[index.index('id="cite"'):]
    assert "year   = {2024}" in cite and "eprint = {2410.05045}" in cite


def test_leaderboard_csv_holds_the_reported_rows_with_their_intervals(site):
    rows = list(csv.DictReader((site / "leaderboard.csv").open()))
    reported = [r for r in rows if r["kind"] == "reported"]
    assert len(reported) == 10
    board = json.loads((site / "leaderboard.json").read_text())
    for r in board["reported"]:
        assert 0 <= r["interval"]["lo"] < r["success_rate"] < r["interval"]["hi"] <= 1
        assert r["interval"]["method"] == "bootstrap"  # over problems (issue 30 item 1)
        [c] = [x for x in reported if x["id"] == r["id"]]
        assert float(c["interval_lo"]) == r["interval"]["lo"]
        assert c["status"] == "reported" and c["page"].startswith("paper.html#table-")


def test_leaderboard_csv_holds_the_transcribed_rows():
    run = _run("paper-gemini", "transcribed:gemini", "text", {"p00"})
    info = {"label": "Gemini (transcribed)", "compared_with": {"table": "I", "column": "gemini",
                                                               "label": "Table I, Gemini"}}
    # 20 episodes of 1 obstacle: 18 re-checkable (11 successes under the framework's semantics,
    # 10 exact), 2 not (one a recorded success); 12 recorded successes in all.
    episodes = [{**_episode(f"p{i:02d}", "success" if i < 10 else "failure",
                            suite="paper-random"),
                 "recheckable": True, "framework": {"success": i < 11},
                 "framework_semantics": {"outcome": "success" if i < 11 else "failure"}}
                for i in range(18)]
    episodes += [{**_episode(f"p{18 + i:02d}", "failure", suite="paper-random"),
                  "outcome": "error", "recheckable": False, "framework": {"success": i == 0}}
                 for i in range(2)]
    doc = {**run.source.doc, "transcribed": info}
    run.episodes = episodes
    run.source = RunSource("transcribed", Path("paper-gemini"), doc, "transcribed", None)
    _json, text = site_build._leaderboard([run], load_tables(), build_board([]))
    rows = list(csv.DictReader(text.splitlines()))
    [row] = [r for r in rows if r["kind"] == "transcribed"]
    assert (row["id"], row["group"], row["status"]) == ("paper-gemini", "1 Obs", "transcribed")
    assert (row["episodes"], row["recheckable"], row["unchecked_successes"]) == ("20", "18", "1")
    # One denominator (issue 30 item 4): every score over the 20 episodes.
    assert float(row["score"]) == pytest.approx(10 / 20)
    assert float(row["score_framework_semantics"]) == pytest.approx(11 / 20)
    assert float(row["score_recorded"]) == pytest.approx(12 / 20)
    assert row["page"] == "runs/paper-gemini/index.html"
    assert json.loads(_json)["transcribed"][0]["rows"][0]["label"] == "1 Obs"
