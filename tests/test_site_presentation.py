"""Issue 30, items 9, 11, 13 and 14: how the site presents what it computed.

* (13) a baseline's token counts are synthetic (characters / 4, from serve-baseline), and say
  so on the run page and in leaderboard.json and leaderboard.csv;
* (9) run pages show each problem's k/n; an interval over its trials only where trials can
  differ (never for a reference baseline or temperature 0), labelled "conditional on this
  problem", and the obstacle-count chart uses one value per problem;
* (11) success@k is drawn per suite, each over its own cap, never pooling suites;
* (14) where exact arithmetic disagrees with the framework, the episode headline shows both
  verdicts and says whether the path touches (zero length), runs along or crosses an obstacle;

Edge cases first (hand-made shapes and runs, no site build), then the shipped transcribed runs,
then the shared site."""

from __future__ import annotations

import csv
import json
import re
from fractions import Fraction as F
from pathlib import Path
from typing import Any

import pytest

from benchmark import BENCHMARK_VERSION
from benchmark.geometry.polygon import Polygon
from benchmark.runs.metrics import aggregate
from benchmark.site.collect import RunSource
from benchmark.site.runinfo import SiteRun, load_problem_for, site_runs

ROOT = Path(__file__).resolve().parents[1]
TRANSCRIBED = ROOT / "transcribed"
GEMINI, CLAUDE = "paper-gemini-1.5-pro-collision", "paper-claude-3.5-sonnet-label-text"
SQUARE = Polygon.from_vertices([(0, 0), (2, 0), (2, 2), (0, 2)])


# --- item 14: the kind of contact -----------------------------------------------------------


@pytest.mark.parametrize(("a", "b", "kind"), [
    ((-1, 1), (1, 3), "touches"),        # through the vertex (0, 2) only
    ((-1, 3), (3, -1), "crosses"),       # the diagonal's line: through the interior
    ((1, -1), (3, 1), "touches"),        # the corner (2, 0)
    ((1, 3), (3, 1), "touches"),         # the corner (2, 2)
    ((-1, 0), (3, 0), "runs along"),     # the bottom edge
    ((0, 1), (0, 1), "touches"),         # a zero-length segment on the boundary
    ((1, 1), (1, 1), "crosses"),         # a zero-length segment inside
    ((1, 2), (1, 3), "touches"),         # ends on an edge's midpoint
])
def test_contact_kinds(a, b, kind):
    from benchmark.site.contact import contact_kind

    found = contact_kind((F(a[0]), F(a[1])), (F(b[0]), F(b[1])), SQUARE)
    assert found is not None and found[0] == kind


def test_a_miss_is_no_contact():
    from benchmark.site.contact import contact_kind

    assert contact_kind((F(3), F(3)), (F(4), F(5)), SQUARE) is None


def test_a_damaged_verdict_describes_nothing():
    from benchmark.site.contact import describe_contacts, verdict_headline

    path = [(F(-1), F(1)), (F(1), F(3))]
    assert describe_contacts(None, path, {"collisions": []}) == []
    assert verdict_headline(None, {"framework": "yes", "outcome": "failure"}, {}) is None
    assert verdict_headline(None, {"framework": {"success": True}, "outcome": "failure",
                                   "recheckable": True}, {"turns": [{"parsed": "bad"}]}) \
        == "exact: failure; framework: success"


def _shipped(run_id: str) -> SiteRun:
    doc = json.loads((TRANSCRIBED / run_id / "run.json").read_text())
    [run] = site_runs([RunSource("transcribed", TRANSCRIBED / run_id, doc, "transcribed",
                                 TRANSCRIBED / run_id)])
    return run


def _episode_page(run: SiteRun, pid: str) -> str:
    from benchmark.site import pages
    from benchmark.site.episode_pages import Images, episode_pages, page_safe
    from benchmark.site.rendering import Renderer
    from benchmark.site.svg import base_defs

    safe = page_safe(run)
    [i] = [k for k, e in enumerate(safe) if e["problem"] == pid]
    problem = load_problem_for(run, pid)
    assert problem is not None
    [(_, text)] = list(episode_pages(Renderer(), run, pages.episode_run(run), {pid: problem},
                                     {pid: base_defs(problem)}, Images(lambda *a: None), [i]))
    return text


def _text(html: str) -> str:
    return re.sub(r"\s+", " ", re.sub(r"<[^>]+>", "", html))


@pytest.mark.skipif(not TRANSCRIBED.is_dir(), reason="no transcribed runs in this checkout")
def test_every_changed_verdict_is_a_zero_length_touch_shown_beside_the_framework_verdict():
    changed = 0
    for run_id in (GEMINI, CLAUDE):
        run = _shipped(run_id)
        for e in run.episodes:
            if not (e.get("recheckable") and e["framework"]["success"]
                    and e["outcome"] == "failure"):
                continue
            changed += 1
            html = _episode_page(run, e["problem"])
            h1 = _text(html[html.index("<h1"):html.index("</h1>")])
            assert "exact: failure, segment" in h1 and "framework: success" in h1, h1
            assert "touches obstacle" in h1 and "(zero length)" in h1 and "crosses" not in h1
    assert changed == 5


@pytest.mark.skipif(not TRANSCRIBED.is_dir(), reason="no transcribed runs in this checkout")
def test_an_agreeing_episode_keeps_the_plain_headline():
    run = _shipped(GEMINI)
    e = next(e for e in run.episodes if e.get("recheckable") and e["outcome"] == "success")
    h1 = _text((html := _episode_page(run, e["problem"]))[html.index("<h1"):
                                                             html.index("</h1>")])
    assert "framework:" not in h1 and "success" in h1




# --- item 13: synthetic tokens --------------------------------------------------------------


def _local_run(model: str, recording: dict[str, Any] | None = None) -> SiteRun:
    episodes = [{"problem": "p00", "suite": "random", "n_obstacles": 1, "trial": 0,
                 "outcome": "failure", "cap": 6, "n_proposals": 6, "N": None, "PL": None,
                 "waypoints": None, "length_ratio": None, "format_errors": 0,
                 "last_failure": ["collision"], "tokens": {"prompt": 40, "completion": 8}}]
    config = {"model": model, "preset": "collision", "suites": ["random"], "trials": 1,
              "max_feedback": 5, "temperature": 0}
    doc = {"kind": "hintbench-run", "config": config, "episodes": episodes, "name": "r",
           "manifest": {"benchmark_version": BENCHMARK_VERSION}}
    return SiteRun(id="r", source=RunSource("local", Path("r"), doc, "local", None),
                   config=config, manifest=dict(doc["manifest"]), recording=recording,
                   episodes=episodes, results=aggregate(episodes))


def test_only_baseline_servers_count_tokens_synthetically():
    from benchmark.site.usage import tokens_are_synthetic, tokens_note

    served = {"base_url": "http://127.0.0.1:8001/v1", "models_reported": ["baseline-greedy"]}
    assert tokens_are_synthetic(_local_run("openai:baseline-greedy", served))
    assert tokens_are_synthetic(_local_run("baseline:oracle"))
    real = {"base_url": "https://api.openai.com/v1", "models_reported": ["gpt-4o-2024-08-06"]}
    assert not tokens_are_synthetic(_local_run("openai:gpt-4o", real))
    assert "synthetic" in tokens_note(_local_run("openai:baseline-greedy", served))
    assert tokens_note(_local_run("openai:gpt-4o", real)) == ""


@pytest.fixture(scope="module")
def site(built_site) -> Path:
    return built_site


def test_baseline_tokens_are_marked_synthetic_on_run_pages_and_in_the_data_files(site):
    board = json.loads((site / "leaderboard.json").read_text())
    runs = board["runs"]
    assert runs and all("tokens_synthetic" in r for r in runs)
    baselines = [r for r in runs if r["reference"] and r["prompt_tokens"] is not None]
    assert baselines and all(r["tokens_synthetic"] for r in baselines)
    assert "tokens_synthetic" in board["field_notes"]
    for r in baselines:
        html = (site / r["page"]).read_text()
        row = html[html.index('<th scope="row">Tokens</th>'):]
        assert "synthetic" in _text(row[:row.index("</tr>")])
    rows = list(csv.DictReader((site / "leaderboard.csv").open()))
    assert {"prompt_tokens", "completion_tokens", "tokens_synthetic"} <= set(rows[0])
    by_id = {r["id"]: r for r in runs}
    for row in rows:
        if row["kind"] == "reference" and by_id[row["id"]]["prompt_tokens"] is not None:
            assert row["tokens_synthetic"] == "True", row["id"]


# --- item 11: success@k per suite -----------------------------------------------------------


def _two_suite_run() -> SiteRun:
    """Handcrafted (cap 21, 2 problems x 2 trials) and random (cap 6, 2 problems)."""
    def ep(pid: str, suite: str, cap: int, n: int | None, trial: int = 0) -> dict[str, Any]:
        won = n is not None
        return {"problem": pid, "suite": suite, "n_obstacles": 1, "trial": trial,
                "outcome": "success" if won else "failure", "cap": cap,
                "n_proposals": n if won else cap, "N": n, "PL": 2 if won else None,
                "waypoints": 3 if won else None, "length_ratio": 1.0 if won else None,
                "format_errors": 0, "last_failure": [] if won else ["collision"],
                "tokens": None}
    episodes = [ep("box", "handcrafted", 21, 3), ep("box", "handcrafted", 21, 20, 1),
                ep("maze", "handcrafted", 21, None), ep("maze", "handcrafted", 21, None, 1),
                ep("r1", "random", 6, 1), ep("r2", "random", 6, None)]
    config = {"model": "openai:m", "preset": "collision", "suites": ["handcrafted", "random"],
              "trials": 2, "max_feedback": 5, "temperature": 0.7}
    doc = {"kind": "hintbench-run", "config": config, "episodes": episodes, "name": "two",
           "manifest": {"benchmark_version": BENCHMARK_VERSION}}
    return SiteRun(id="two", source=RunSource("local", Path("two"), doc, "local", None),
                   config=config, manifest=dict(doc["manifest"]), recording=None,
                   episodes=episodes, results=aggregate(episodes))


def _run_page_context(run: SiteRun) -> dict[str, Any]:
    from benchmark.paper.tables import load_tables
    from benchmark.site.board import build_board
    from benchmark.site.pages import run_context

    return run_context(run, load_tables(), build_board([run]))


def _dots(svg: str) -> list[str]:
    return re.findall(r"<title>k = \d+: ([0-9.]+)%</title>", svg)


def test_success_at_k_is_one_chart_per_suite_over_its_own_cap():
    charts = _run_page_context(_two_suite_run())["charts"]
    by_suite = {c["suite"]: c for c in charts["k_suites"]}
    assert set(by_suite) == {"handcrafted", "random"}
    hand, rand = _dots(str(by_suite["handcrafted"]["chart"])), _dots(str(by_suite["random"]["chart"]))
    assert len(hand) == 21 and len(rand) == 6
    # One value per problem: box solved by k = 3 in 1 of 2 trials, by k = 20 in both; maze never.
    assert (hand[1], hand[2], hand[19], hand[20]) == ("0.0", "25.0", "50.0", "50.0")
    assert (rand[0], rand[5]) == ("50.0", "50.0")
    assert "k" not in charts  # no pooled curve over suites with different caps


# --- item 9: no trial-level interval for copies ---------------------------------------------


def _trials_run(model: str, temperature: float | None, box: list[bool],
                random_trials: int = 1) -> SiteRun:
    run = _two_suite_run()
    def ep(pid: str, suite: str, won: bool, trial: int, k: int = 1) -> dict[str, Any]:
        return {"problem": pid, "suite": suite, "n_obstacles": k, "trial": trial,
                "outcome": "success" if won else "failure", "cap": 21 if suite == "handcrafted"
                else 6, "n_proposals": 1 if won else 6, "N": 1 if won else None,
                "PL": 2 if won else None, "waypoints": 3 if won else None,
                "length_ratio": 1.0 if won else None, "format_errors": 0,
                "last_failure": [] if won else ["collision"], "tokens": None}
    episodes = [ep("box", "handcrafted", w, t) for t, w in enumerate(box)]
    # Random: r1 solved in every trial, r2 in none, both with 2 obstacles.
    episodes += [ep(pid, "random", pid == "r1", t, 2) for pid in ("r1", "r2")
                 for t in range(random_trials)]
    config = {**run.config, "model": model, "trials": len(box)}
    if temperature is None:
        config.pop("temperature")
    else:
        config["temperature"] = temperature
    doc = {**run.source.doc, "config": config, "episodes": episodes}
    return SiteRun(id="t", source=RunSource("local", Path("t"), doc, "local", None),
                   config=config, manifest=dict(doc["manifest"]), recording=None,
                   episodes=episodes, results=aggregate(episodes))


def _row(context: dict[str, Any], key: str) -> dict[str, Any]:
    return next(r for r in context["rows"] if r["key"] == key)


@pytest.mark.parametrize(("model", "temperature"), [("baseline:greedy", None),
                                                    ("openai:m", 0), ("openai:m", 0.0)])
def test_a_deterministic_run_shows_k_of_n_and_no_interval_over_its_copies(model, temperature):
    context = _run_page_context(_trials_run(model, temperature, [True] * 10))
    box = _row(context, "box")["trials"]
    assert box["kn"] == "10/10" and box["interval"] == "-"
    assert context["trials_note"].startswith("deterministic")
    assert "72.2" not in str(box)  # the Wilson interval of 10/10 copies


@pytest.mark.parametrize("temperature", [0.7, None])
def test_a_sampled_run_says_its_trial_interval_is_conditional_on_the_problem(temperature):
    context = _run_page_context(_trials_run("openai:m", temperature, [True, False] * 5))
    box = _row(context, "box")["trials"]
    lo, hi = scipy_wilson(5, 10)
    assert box["kn"] == "5/10" and box["note"] == "conditional on this problem"
    assert box["interval"] == f"{lo:.1f}\u2013{hi:.1f}"
    # An obstacle-count row pools different problems: no interval, whatever the trials.
    group = _row(context, "random:2 Obs")["trials"]
    assert group["interval"] == "-" and group["kn"] == "1/2 problems"


def scipy_wilson(k: int, n: int) -> tuple[float, float]:
    """The Wilson score interval, written out (z = 1.959964)."""
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * (p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5
    return 100 * (centre - half), 100 * (centre + half)


def test_a_single_trial_has_no_interval():
    context = _run_page_context(_trials_run("openai:m", 0.7, [True]))
    assert _row(context, "box")["trials"]["interval"] == "-"


def test_the_obstacle_chart_uses_one_value_per_problem_and_no_whisker_over_trials():
    sampled = _run_page_context(_trials_run("openai:m", 0.7, [True], random_trials=3))
    svg = str(sampled["charts"]["obstacles"])
    assert "2 obstacles: 50.0% over 2 problems<" in svg and "whisker" not in svg
    single = _run_page_context(_trials_run("openai:m", 0.7, [True], random_trials=1))
    svg = str(single["charts"]["obstacles"])
    assert "2 obstacles: 50.0% over 2 problems (1/2 solved)" in svg
    assert "whisker" in svg  # one trial each: an interval over problems


def test_run_pages_of_baselines_show_no_interval_over_trials(site):
    board = json.loads((site / "leaderboard.json").read_text())
    for r in board["runs"]:
        if not r["reference"]:
            continue
        html = (site / r["page"]).read_text()
        table = html[html.index('id="per-problem"'):]
        table = table[:table.index("</table>")]
        assert "\u2013" not in table and "conditional on this problem" not in table, r["id"]
        assert "deterministic" in _text(html[html.index('id="problems-heading"'):
                                             html.index('id="per-problem"')])
