"""The static site: structure (rows, links, SVG paths), escaping, determinism, statuses,
replay reuse, comparisons and tie groups. HTML is parsed with the stdlib parser and particular
elements are checked, never whole pages."""

from __future__ import annotations

import csv
import json
import shutil
import urllib.request
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from benchmark.cli import cli
from benchmark.errors import BadInputError
from benchmark.loop import run_episode
from benchmark.providers.baseline_server import BaselineServer
from benchmark.providers.registry import make_model
from benchmark.providers.retry import RetryPolicy
from benchmark.recording import record_run
from benchmark.runs.config import PRESETS, RunConfig
from benchmark.runs.rundir import execute_run
from benchmark.sealing import run_hash
from benchmark.site import collect
from benchmark.site.build import build_site, make_environment
from benchmark.site.collect import MARKER, collect_runs
from benchmark.site.stats import holm, mcnemar_exact, pair_episodes, tie_groups

PROBLEMS = ("easy", "maze", "rand-k1-00", "rand-k3-07")
FAST = RetryPolicy(backoff_base_s=0.01, backoff_max_s=0.02, retry_after_cap_s=0.02, timeout_s=2)
EVIL = "<script>alert(1)</script> and <img src=x onerror=alert(2)>"
FT_REF = {"dataset": "ft-test", "sha256": "ab" * 32}


# --- a tiny HTML reader ---------------------------------------------------------------------

VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
        "track", "wbr"}


class Page(HTMLParser):
    """Every element with its attributes and its ancestors' (tag, class) list, plus text."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.elements: list[dict[str, Any]] = []
        self.stack: list[tuple[str, str]] = []
        self.text_parts: list[str] = []
        self.feed(text)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        self.elements.append({"tag": tag, "attrs": a, "ancestors": list(self.stack)})
        if tag not in VOID:
            self.stack.append((tag, a.get("class", "")))

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.elements.append({"tag": tag, "attrs": {k: v or "" for k, v in attrs},
                              "ancestors": list(self.stack)})

    def handle_endtag(self, tag: str) -> None:
        for i in range(len(self.stack) - 1, -1, -1):
            if self.stack[i][0] == tag:
                del self.stack[i:]
                break

    def handle_data(self, data: str) -> None:
        self.text_parts.append(data)

    @property
    def text(self) -> str:
        return "".join(self.text_parts)

    def find(self, tag: str, cls: str | None = None, inside: tuple[str, str] | None = None
             ) -> list[dict[str, Any]]:
        out = []
        for e in self.elements:
            if e["tag"] != tag:
                continue
            if cls is not None and cls not in e["attrs"].get("class", "").split():
                continue
            if inside is not None and not any(t == inside[0] and inside[1] in c.split()
                                              for t, c in e["ancestors"]):
                continue
            out.append(e)
        return out


def page(path: Path) -> Page:
    return Page(path.read_text(encoding="utf-8"))


# --- fixtures -------------------------------------------------------------------------------


def _local_run(folder: Path, model: str, preset: str) -> Path:
    config = RunConfig(model=model, problems=PROBLEMS, trials=2, max_feedback=3,
                       hints=PRESETS[preset], preset=preset)
    agent = make_model(model)
    execute_run(config, folder, lambda p, t: run_episode(p, config, agent, t).transcript)
    return folder


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("runs")
    greedy = _local_run(tmp / "local" / "greedy-all", "baseline:greedy", "all")
    oracle = _local_run(tmp / "local" / "oracle-text", "baseline:oracle", "text")
    # A model's response with markup in it: it must be shown as text, never interpreted.
    episode = greedy / "episodes" / "easy" / "trial-0.json"
    doc = json.loads(episode.read_text())
    doc["turns"][0]["response"] = EVIL + "\n" + doc["turns"][0]["response"]
    doc["turns"][0]["model_reported"] = "<script>alert(3)</script>"
    episode.write_text(json.dumps(doc, indent=2, sort_keys=True))
    # The same run again, marked fine-tuned: identical outcomes, and Table IV beside it.
    ft = tmp / "local" / "oracle-text-ft"
    shutil.copytree(oracle, ft)
    run_json = json.loads((ft / "run.json").read_text())
    run_json["config"]["fine_tuned_on"] = FT_REF
    (ft / "run.json").write_text(json.dumps(run_json, indent=2, sort_keys=True))
    # A recorded run through the real SDK and cassettes, verified by its hash.
    config = RunConfig(model="openai:baseline-greedy", problems=("easy", "rand-k1-00"),
                       trials=2, max_feedback=2, hints=PRESETS["all"], preset="all")
    with BaselineServer() as server:
        record_run(config, run_id="rec", base_url=server.start(), cassettes=tmp / "cassettes",
                   out=tmp / "transcripts", policy=FAST)
    recorded = tmp / "cassettes" / "rec"
    (recorded / "verification.json").write_text(json.dumps({"run_hash": run_hash(recorded)}))
    return {"greedy": greedy, "oracle": oracle, "ft": ft, "recorded": recorded, "tmp": tmp}


@pytest.fixture(scope="module")
def sources(runs):
    return collect_runs([runs["recorded"], runs["tmp"] / "local"], replays=runs["tmp"] / "rp")


@pytest.fixture(scope="module")
def site(sources, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site") / "_site"
    build_site(sources, out)
    return out


def _episode_pages(site: Path, run_id: str) -> list[Path]:
    return sorted((site / "runs" / run_id).glob("*/trial-*.html"))


# --- collecting runs ------------------------------------------------------------------------


def test_statuses_and_the_replay_marker(sources, runs):
    by_name = {s.path.name: s for s in sources}
    assert by_name["rec"].status == "verified" and by_name["rec"].kind == "recorded"
    assert {by_name[n].status for n in ("greedy-all", "oracle-text", "oracle-text-ft")} == \
        {"local"}
    replay = runs["tmp"] / "rp" / "replay-rec"
    marker = json.loads((replay / MARKER).read_text())
    assert marker["run_hash"] == run_hash(runs["recorded"]) == by_name["rec"].run_hash
    assert len(list((replay / "episodes").glob("*/trial-*.json"))) == 4


def test_a_matching_replay_is_reused_and_a_changed_run_is_replayed(runs, tmp_path, monkeypatch):
    calls = []

    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(args)
        raise AssertionError("replayed although the hash matches")

    monkeypatch.setattr("benchmark.recording.replay_run", refuse)
    again = collect_runs([runs["recorded"]], replays=runs["tmp"] / "rp")
    assert again[0].run_dir == runs["tmp"] / "rp" / "replay-rec" and not calls

    copy = tmp_path / "rec"
    shutil.copytree(runs["recorded"], copy)
    (copy / "notes.txt").write_text("an unlisted file changes the hash\n")
    shutil.copytree(runs["tmp"] / "rp" / "replay-rec", tmp_path / "rp" / "replay-rec")
    monkeypatch.undo()
    (changed,) = collect_runs([copy], replays=tmp_path / "rp")
    assert changed.status == "unverified"
    marker = json.loads((tmp_path / "rp" / "replay-rec" / MARKER).read_text())
    assert marker["run_hash"] == run_hash(copy) != run_hash(runs["recorded"])


def test_a_run_that_does_not_replay_keeps_its_summaries(runs, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(runs["recorded"], broken)
    for cassette in broken.glob("*/trial-*.json.gz"):
        cassette.unlink()
    (src,) = collect_runs([broken], replays=tmp_path / "rp")
    assert src.run_dir is None and src.replay_error and src.status == "unverified"
    out = tmp_path / "site"
    build_site([src], out)
    run_page = page(out / "runs" / "rec" / "index.html")  # the recorded run id
    assert "did not replay" in run_page.text
    assert not _episode_pages(out, "rec")


def test_incomplete_runs_are_skipped_and_bad_paths_refused(runs, tmp_path):
    partial = tmp_path / "partial"
    shutil.copytree(runs["greedy"], partial)
    doc = json.loads((partial / "run.json").read_text())
    doc["status"], doc["results"] = "incomplete", None
    (partial / "run.json").write_text(json.dumps(doc))
    messages: list[str] = []
    assert collect_runs([partial], log=messages.append) == []
    assert "not complete" in messages[0]
    with pytest.raises(BadInputError):
        collect_runs([tmp_path / "missing"])


def test_the_default_is_every_run_under_cassettes(runs, tmp_path, monkeypatch):
    shutil.copytree(runs["recorded"], tmp_path / "cassettes" / "rec")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(collect, "DEFAULT_RUNS", Path("cassettes"))
    result = CliRunner().invoke(cli, ["site", "build", "--out", "_site", "--quiet"])
    assert result.exit_code == 0, result.output
    assert result.output.strip() == "_site/index.html"
    assert (tmp_path / "runs" / "replay-rec" / MARKER).is_file()
    index = page(tmp_path / "_site" / "index.html")
    assert [a["attrs"]["href"] for a in index.find("a", inside=("table", "board"))
            if a["attrs"]["href"].startswith("runs/")] == ["runs/rec/index.html"]


# --- structure ------------------------------------------------------------------------------


def test_index_has_one_row_per_run_and_the_reported_rows(site):
    index = page(site / "index.html")
    rows = [e for e in index.find("tr") if any(t == "table" and "board" in c
                                              for t, c in e["ancestors"])
            and "data-status" in e["attrs"]]
    statuses = sorted(r["attrs"]["data-status"] for r in rows)
    assert statuses.count("reported") == 10
    assert sorted(s for s in statuses if s != "reported") == ["local"] * 3 + ["verified"]
    assert {r["attrs"]["data-model"] for r in rows} >= {"greedy", "oracle", "baseline-greedy"}
    assert index.find("form", None) and "hidden" in index.find("form")[0]["attrs"]
    assert len(index.find("th", inside=("table", "sortable"))) >= 19


def test_every_link_and_image_resolves(site):
    pages = sorted(site.rglob("*.html"))
    assert len(pages) > 20
    for p in pages:
        for e in page(p).elements:
            for attr in ("href", "src"):
                target = e["attrs"].get(attr)
                if not target or target.startswith("#") or target == "data:,":  # no favicon
                    continue
                assert "://" not in target, f"{p}: external {target}"
                resolved = (p.parent / target.split("#")[0]).resolve()
                assert resolved.is_file(), f"{p.relative_to(site)}: broken {attr} {target}"


def test_episode_pages_draw_every_proposal_and_highlight_collisions(site, runs):
    pages = _episode_pages(site, "greedy-all")
    assert len(pages) == len(PROBLEMS) * 2
    for p in pages:
        transcript = json.loads((runs["greedy"] / "episodes" / p.parent.name /
                                 p.name.replace(".html", ".json")).read_text())
        parsed = [t for t in transcript["turns"] if t.get("parsed")]
        doc = page(p)
        overview = doc.find("svg", "big")
        assert len(overview) == 1 and overview[0]["attrs"]["data-proposals"] == str(len(parsed))
        assert len(doc.find("polyline", "proposal", inside=("svg", "big"))) == len(parsed)
        hits = sum(len((t.get("verdict") or {}).get("collisions") or []) for t in parsed)
        assert len(doc.find("line", "hit")) == hits
        assert len(doc.find("section", "turn")) == len(transcript["turns"])
        assert len(doc.find("details", "prompt")) == len(transcript["turns"])
        assert len(doc.find("use")) == 1 + len(parsed)  # every map uses the one base map
        if transcript["outcome"] == "success":
            assert doc.find("polyline", "final")[0]["attrs"]["stroke"] == "#000000"
        images = doc.find("img", inside=("figure", "image-hint"))
        assert len(images) == len(transcript["turns"])  # preset all: one image every prompt
    first = page(site / "runs" / "greedy-all" / "easy" / "trial-0.html")
    rels = [(a["attrs"]["rel"], a["attrs"]["href"]) for a in first.find("a")
            if a["attrs"].get("rel")]
    assert rels == [("next", "../../../runs/greedy-all/easy/trial-1.html")] * 2
    assert "first episode" in first.text


def test_run_problem_and_paper_pages(site):
    run = page(site / "runs" / "rec" / "index.html")
    assert "hintbench replay" in run.text and "Model id sent" in run.text
    assert "baseline-greedy" in run.text
    assert len(run.find("svg", "chart")) == 3
    links = [a["attrs"]["href"] for a in run.find("a") if "trial-" in a["attrs"].get("href", "")]
    assert len(links) == 4
    problem = page(site / "problems" / "maze.html")
    assert problem.find("polyline", "oracle") and len(problem.find("polygon", "obs")) == 18
    outcome_rows = [r for r in problem.find("tr") if any("board" in c for _, c in r["ancestors"])]
    assert len(outcome_rows) == 1 + 3  # the header, then the three local runs that have maze
    paper = page(site / "paper.html")
    sections = paper.find("section", "paper-table")
    assert [s["attrs"]["id"] for s in sections] == ["table-i", "table-ii", "table-iii",
                                                    "table-iv"]
    assert "PL (wp)" in paper.text and "waypoints" in paper.text


def test_fine_tuned_runs_are_marked_and_shown_beside_table_iv(site):
    ft = page(site / "runs" / "oracle-text-ft" / "index.html")
    assert "fine-tuned" in ft.text and "ft-test" in ft.text
    assert "Table IV S%" in ft.text
    paper = (site / "paper.html").read_text()
    table_ii = paper[paper.index('id="table-ii"'):paper.index('id="table-iii"')]
    table_iv = paper[paper.index('id="table-iv"'):]
    assert "oracle-text-ft" in table_iv and "oracle-text-ft" not in table_ii
    assert "runs/oracle-text/index.html" in table_ii


# --- untrusted text -------------------------------------------------------------------------


def test_model_text_is_escaped_everywhere(site):
    raw = (site / "runs" / "greedy-all" / "easy" / "trial-0.html").read_text()
    assert "<script>alert" not in raw and "<img src=x" not in raw
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in raw
    doc = Page(raw)
    assert EVIL in doc.text and "<script>alert(3)</script>" in doc.text
    scripts = doc.find("script")
    assert [s["attrs"].get("src") for s in scripts] == ["../../../static/site.js"]
    assert not [i for i in doc.find("img") if i["attrs"].get("src") == "x"]


def test_templates_never_disable_escaping():
    env = make_environment()
    assert env.autoescape is True
    folder = Path(__file__).resolve().parents[1] / "benchmark" / "site" / "templates"
    for template in folder.glob("*.j2"):
        text = template.read_text()
        assert "|safe" not in text.replace(" ", "") and "autoescape false" not in text


# --- determinism and data files -------------------------------------------------------------


def test_two_builds_are_byte_identical(sources, site, tmp_path):
    other = tmp_path / "again"
    build_site(sources, other)
    mine = {p.relative_to(site): p.read_bytes() for p in site.rglob("*") if p.is_file()}
    theirs = {p.relative_to(other): p.read_bytes() for p in other.rglob("*") if p.is_file()}
    assert mine.keys() == theirs.keys()
    assert [k for k in mine if mine[k] != theirs[k]] == []


def test_a_rebuild_clears_only_a_previous_site(sources, tmp_path):
    stranger = tmp_path / "stuff"
    stranger.mkdir()
    (stranger / "keep.txt").write_text("mine")
    with pytest.raises(BadInputError, match="refusing"):
        build_site(sources, stranger)
    assert (stranger / "keep.txt").read_text() == "mine"


def test_leaderboard_json_and_csv(site):
    board = json.loads((site / "leaderboard.json").read_text())
    assert board["schema_version"] == 1 and board["kind"] == "hintbench-leaderboard"
    assert len(board["runs"]) == 4 and len(board["reported"]) == 10
    assert all(r["derived"] for r in board["reported"])
    rows = list(csv.DictReader((site / "leaderboard.csv").open()))
    assert len(rows) == 14
    assert {r["status"] for r in rows} == {"verified", "local", "reported"}
    rec = next(r for r in rows if r["id"] == "rec")
    assert rec["page"] == "runs/rec/index.html" and rec["n"] == "4"


# --- comparisons ----------------------------------------------------------------------------


def test_mcnemar_and_holm_known_answers():
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 64)
    assert mcnemar_exact(3, 3) == 1.0
    assert mcnemar_exact(1, 9) == pytest.approx(2 * 11 / 1024)
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([]) == []


def _episodes(outcomes: str) -> list[dict[str, Any]]:
    return [{"problem": f"p{i}", "trial": 0,
             "outcome": {"s": "success", "f": "failure", "e": "error"}[c]}
            for i, c in enumerate(outcomes)]


def test_pairs_skip_errors_and_tie_groups_follow_holm():
    a, b = _episodes("ssssssssssss"), _episodes("ffffffffffse")
    pairing = pair_episodes(a, b)
    assert (pairing.pairs, pairing.a_only, pairing.b_only, pairing.both) == (11, 10, 0, 1)
    c = _episodes("sssssssssssf")
    overall = {name: {"n": sum(e["outcome"] != "error" for e in eps),
                      "successes": sum(e["outcome"] == "success" for e in eps)}
               for name, eps in (("a", a), ("b", b), ("c", c))}
    groups = tie_groups(overall, {"a": a, "b": b, "c": c})
    assert [g["members"] for g in groups] == [["a", "c"], ["b"]]


def test_comparison_pages_and_tie_groups_on_the_site(site):
    identical = site / "compare" / "oracle-text__vs__oracle-text-ft.html"
    assert "No significant difference" in page(identical).text
    index = page(site / "compare" / "index.html")
    assert "Comparable set A" in index.text
    # The three local runs share problems, protocol and benchmark_version; the recorded run
    # ran other problems, so it forms a set of its own and is compared with nothing.
    assert len(index.find("td", inside=("table", "matrix"))) == 3 * 3
    assert "Comparable set B" in index.text
    board = json.loads((site / "leaderboard.json").read_text())
    groups = {r["id"]: r["tie_group"] for r in board["runs"]}
    assert groups["oracle-text"] == groups["oracle-text-ft"] == "A1"
    assert groups["rec"] == "B1"


# --- preview server ---------------------------------------------------------------------------


def test_serve_binds_loopback_and_serves_the_site(site):
    import threading

    from benchmark.site.serve import make_server

    server = make_server(site, port=0)
    host, port = server.server_address[:2]
    assert host == "127.0.0.1"
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/index.html", timeout=5) as r:
            assert r.status == 200 and b"Leaderboard" in r.read()
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/leaderboard.json", timeout=5) as r:
            assert json.loads(r.read())["kind"] == "hintbench-leaderboard"
    finally:
        server.shutdown()
        server.server_close()


def test_error_and_parse_failure_episodes_render(tmp_path):
    from fakes import ScriptedModel

    # Two error episodes and one measured one (a run of errors only would stay incomplete).
    config = RunConfig(model="test:scripted", problems=("easy", "wall", "box"), trials=1,
                       max_feedback=2, hints=PRESETS["text"], preset="text")
    models = {"easy": ScriptedModel(["no path here", "new_path = [(0.5, 0.5)]", None]),
              "wall": ScriptedModel([None]), "box": ScriptedModel(["no path here"])}
    execute_run(config, tmp_path / "r",
                lambda p, t: run_episode(p, config, models[p.id], t).transcript)
    out = tmp_path / "site"
    build_site(collect_runs([tmp_path / "r"]), out)
    easy = page(out / "runs" / "r" / "easy" / "trial-0.html")
    assert "Parse error" in easy.text and "Format: the answer could not be read" in easy.text
    assert "Provider error" in easy.text and "scripted provider failure" in easy.text
    assert easy.find("svg", "big")[0]["attrs"]["data-proposals"] == "1"
    wall = page(out / "runs" / "r" / "wall" / "trial-0.html")
    assert "The provider failed" in wall.text and not wall.find("polyline", "proposal")
    board = json.loads((out / "leaderboard.json").read_text())
    assert board["runs"][0]["errors"] == 2
