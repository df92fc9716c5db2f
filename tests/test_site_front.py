"""Issue 30, items 17 (first half), 15 (rest) and 6: the site answers first and says what differs.

* (17) above the index's tables, a summary per suite: the best verified model of the standard
  track with its S% and interval, or "no model yet: only reference baselines"; the paper's
  reported best on the same problems; links to the track tables; custom tracks named by what
  differs, the hash only an anchor id;
* (15) a transcribed run's Reproduce box names the reference file as a download, never a
  sibling path a user's checkout lacks;
* (6) the paper view: every hintbench column says visibly how its track differs.

Hand-made runs (no recording, no site build), rendered with the site's own templates."""

from __future__ import annotations

import html
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from benchmark import BENCHMARK_VERSION
from benchmark.paper.tables import load_tables
from benchmark.problems.suites import suite_hash, suite_ids
from benchmark.runs.metrics import aggregate
from benchmark.site import pages
from benchmark.site.board import build_board
from benchmark.site.collect import RunSource
from benchmark.site.rendering import Renderer
from benchmark.site.runinfo import SiteRun

ROOT = Path(__file__).resolve().parents[1]


def _episode(pid: str, won: bool, suite: str) -> dict[str, Any]:
    return {"problem": pid, "suite": suite, "n_obstacles": 1, "trial": 0,
            "outcome": "success" if won else "failure", "cap": 21, "n_proposals": 1 if won else 21,
            "N": 1 if won else None, "PL": 2 if won else None, "waypoints": 3 if won else None,
            "length_ratio": 1.0 if won else None, "format_errors": 0,
            "last_failure": [] if won else ["collision"], "tokens": None}


def _run(name: str, model: str, wins: int, *, status: str = "verified",
         suite: str = "handcrafted", **settings: Any) -> SiteRun:
    """A run of `model` on the whole shipped `suite` (its standard track unless `settings`
    change one), solving its first `wins` problems."""
    ids = suite_ids(suite)
    episodes = [_episode(p, i < wins, suite) for i, p in enumerate(ids)]
    trials, cap = (10, 20) if suite == "handcrafted" else (1, 5)
    config = {"model": model, "preset": "collision", "hints": ["collision"], "suites": [suite],
              "trials": trials, "max_feedback": cap, **settings}
    doc = {"kind": "hintbench-run", "config": config, "episodes": episodes, "name": name,
           "manifest": {"benchmark_version": BENCHMARK_VERSION,
                        "suites": {suite: suite_hash(suite)}}}
    kind = "recorded" if status in ("verified", "failed") else "local"
    source = RunSource(kind, Path(name), doc, status, None)
    return SiteRun(id=name, source=source, config=config, manifest=dict(doc["manifest"]),
                   recording=None, episodes=episodes, results=aggregate(episodes))


def _index(runs: list[SiteRun]) -> str:
    paper = load_tables()
    context = pages.index_context(build_board(runs), runs, paper)
    return Renderer()("index.html", "index.html.j2", **context)


def _answers(html: str) -> str:
    """The summary block above the tables."""
    match = re.search(r'<section class="answers".*?</section>', html, re.S)
    assert match, "no summary above the tables"
    assert html.index(match.group(0)) < html.index('<table class="board')
    return match.group(0)


def _text(page: str) -> str:
    return html.unescape(re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", page)))


# --- item 17: the front page answers first --------------------------------------------------


def test_a_standard_track_of_reference_rows_only_says_no_model_yet():
    html = _index([_run("oracle", "baseline:oracle", 10, status="local")])
    answers = _text(_answers(html))
    assert "no model yet: only reference baselines" in answers


def test_the_best_verified_model_of_the_standard_track_is_named_with_its_interval():
    runs = [_run("oracle", "baseline:oracle", 10, status="local"),
            _run("good", "openai:gpt-4o", 7), _run("weak", "openai:gpt-4o-mini", 2)]
    [section] = build_board(runs)
    [standard] = [t for t in section.tables if t.standard]
    best = standard.ranked[0]
    html = _index(runs)
    answers = _answers(html)
    text = _text(answers)
    lo, hi = (f"{float(x) * 100:.1f}" for x in (best.interval.lo, best.interval.hi))
    assert best.run.id == "good" and "gpt-4o" in text and "70.0" in text
    assert lo in text and hi in text
    assert "no model yet" not in text and "mini" not in text
    assert 'href="runs/good/index.html"' in answers
    assert f'href="#track-{standard.key}"' in answers
    assert f'id="track-{standard.key}"' in html


def test_an_unverified_model_is_not_called_the_best():
    html = _index([_run("oracle", "baseline:oracle", 10, status="local"),
                   _run("mine", "openai:gpt-4o", 9, status="local")])
    text = _text(_answers(html))
    assert "no verified model yet" in text and "gpt-4o" not in text


def _paper_best_handcrafted() -> tuple[str, Fraction]:
    """Independently: the reported column with the best mean of its printed per-problem rates."""
    best: tuple[Fraction, str] | None = None
    for table in load_tables().tables:
        for i, column in enumerate(table.columns):
            rates = [Fraction(r.cells[i].s_pct, 100) for r in table.rows if r.kind == "handcrafted"]
            score = sum(rates, Fraction(0)) / len(rates)
            if best is None or score > best[0]:
                best = (score, column.model_as_printed)
    assert best is not None
    return best[1], best[0]


def test_the_summary_gives_the_papers_reported_best_on_the_same_problems():
    printed, score = _paper_best_handcrafted()
    text = _text(_answers(_index([_run("good", "openai:gpt-4o", 7)])))
    assert "reported" in text and printed in text and f"{float(score) * 100:.1f}" in text
    assert "approx." in text  # 10 handcrafted problems: the interval is approximate


def test_hintbenchs_own_random_suite_says_the_paper_ran_other_problems():
    text = _text(_answers(_index([_run("r", "openai:gpt-4o", 50, suite="random")])))
    assert "the paper's own random problems, not these" in text


def test_a_custom_track_is_named_by_what_differs_and_its_hash_is_only_an_anchor():
    run = _run("t0", "openai:gpt-4o", 5, temperature=0, max_tokens=256)
    [section] = build_board([run])
    [custom] = [t for t in section.tables if not t.standard]
    html = _index([run])
    assert "temperature 0, max tokens 256" in _text(_answers(html))
    heading = re.search(rf'<div class="track" id="track-{custom.key}">\s*<h3>(.*?)</h3>', html, re.S)
    assert heading and "temperature 0, max tokens 256" in heading.group(1)
    assert custom.key not in _text(html)  # only in id= and href= attributes


# --- item 15: the transcribed run's Reproduce box --------------------------------------------


def _transcribed_run() -> SiteRun:
    from benchmark.site.collect import collect_runs
    from benchmark.site.runinfo import site_runs

    folder = ROOT / "transcribed" / "paper-gemini-1.5-pro-collision"
    if not folder.is_dir():
        pytest.skip("no shipped transcribed run")
    [run] = site_runs(collect_runs([folder]))
    return run


def test_a_transcribed_runs_reproduce_box_names_the_reference_file_as_a_download():
    run = _transcribed_run()
    context = pages.run_context(run, load_tables(), build_board([run]))
    assert "../shared" not in context["command"]
    assert "--runs paper_runs_full.jsonl" in context["command"]
    from benchmark.site.usage import tokens_note

    html = Renderer()(f"runs/{run.id}/index.html", "run.html.j2", tokens_note=tokens_note(run),
                      **context)
    box = re.search(r'<section class="reproduce">.*?</section>', html, re.S)
    assert box
    text = _text(box.group(0))
    assert "../shared/reference/paper_runs_full.jsonl from the project's reference data" in text
    assert "download" in text.lower()


# --- item 6: the paper view says what differs -------------------------------------------------


def _paper(runs: list[SiteRun]) -> str:
    return Renderer()("paper.html", "paper.html.j2", **pages.paper_context(runs, load_tables()))


def _run_headers(html: str) -> list[str]:
    return [_text(h) for h in re.findall(r'<th colspan="\d" class="group run-col">(.*?)</th>',
                                         html, re.S)]


def test_a_paper_column_from_another_track_shows_its_differences_visibly():
    html = _paper([_run("t0", "openai:gpt-4o", 5, temperature=0, max_tokens=256,
                        answer_format="json", trials=1)])
    headers = _run_headers(html)
    assert headers and all("trials 1" in h and "temperature 0" in h and "answers json" in h
                           for h in headers)


def test_a_paper_column_on_hintbenchs_defaults_says_so():
    headers = _run_headers(_paper([_run("std", "openai:gpt-4o", 5)]))
    assert headers and all("hintbench's defaults" in h for h in headers)


def test_a_paper_table_points_to_the_transcribed_run_of_its_column():
    run = _transcribed_run()
    page = _paper([run])
    section = re.search(r'<section id="table-i" class="paper-table">.*?</section>', page, re.S)
    assert section
    assert f'href="#transcribed-{run.id}"' in section.group(0)
    assert "Gemini Pro 1.5 column" in _text(section.group(0))
    assert f'id="transcribed-{run.id}"' in page
    other = re.search(r'<section id="table-iii" class="paper-table">.*?</section>', page, re.S)
    assert other and f"#transcribed-{run.id}" not in other.group(0)


def test_a_suite_without_track_tables_gets_no_empty_track_list():
    from types import SimpleNamespace

    from benchmark.site.front import front_summaries

    [summary] = front_summaries([SimpleNamespace(suite="paper-random", tables=[])], load_tables())
    assert summary["tracks"] == [] and summary["text"] == "no run on the standard track yet"
    html = Renderer()("index.html", "index.html.j2", suites=[], reported=[], options={},
                      transcribed=[], runs=0, alpha="0.05",
                      answers=[{**summary, "label": "The paper's random problems"}])
    assert "Tracks:" not in _answers_only(html)


def _answers_only(page: str) -> str:
    match = re.search(r'<section class="answers".*?</section>', page, re.S)
    assert match
    return match.group(0)
