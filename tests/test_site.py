"""The static site: structure (rows, links, SVG paths), escaping, determinism, statuses,
replay reuse, comparisons and tie groups. HTML is parsed with the stdlib parser and particular
elements are checked, never whole pages."""

from __future__ import annotations

import csv
import json
import os
import shutil
import urllib.request
from fractions import Fraction
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from fake_pools import flaky_pool
from site_runs import EVIL, PROBLEMS

from benchmark.errors import BadInputError
from benchmark.loop import run_episode
from benchmark.runs.config import PRESETS, RunConfig
from benchmark.runs.rundir import execute_run
from benchmark.sealing import run_hash, seal_run
from benchmark.site.build import build_site, make_environment
from benchmark.site.collect import collect_runs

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


@pytest.fixture(scope="module")
def runs(site_runs) -> dict[str, Path]:
    return site_runs


@pytest.fixture(scope="module")
def sources(site_sources):
    return site_sources


@pytest.fixture(scope="module")
def site(built_site) -> Path:
    return built_site


def _episode_pages(site: Path, run_id: str) -> list[Path]:
    return sorted((site / "runs" / run_id).glob("*/trial-*.html"))


def _board(site: Path) -> dict[str, Any]:
    return json.loads((site / "leaderboard.json").read_text())


def _track(board: dict[str, Any], suite: str, standard: bool) -> list[dict[str, Any]]:
    return [t for t in board["tracks"] if t["suite"] == suite and t["standard"] == standard]


# --- collecting runs: statuses are earned in the build -----------------------------------------


def test_statuses_are_earned_by_this_builds_verification(sources, runs):
    by_name = {s.path.name: s for s in sources}
    for name in ("rec", "acme-standard", "zeta-standard", "acme-custom"):
        assert by_name[name].status == "verified" and by_name[name].kind == "recorded", name
        assert by_name[name].run_dir is not None
    assert {by_name[n].status for n in ("greedy-all", "oracle-text", "oracle-text-ft")} == \
        {"local"}
    tampered = by_name["acme-tampered"]
    assert tampered.status == "failed" and tampered.run_dir is None
    assert "acme-tampered" in tampered.failure
    assert (runs["tampered"] / "verification.json").exists()  # a receipt, never a status


def test_a_cached_pass_is_reused_and_a_changed_run_is_verified_again(runs, tmp_path,
                                                                       monkeypatch):
    import benchmark.verify as verify

    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("verified again although the cache holds this exact run")

    monkeypatch.setattr(verify, "verify_run", refuse)
    (again,) = collect_runs([runs["acme"]])
    assert again.status == "verified"
    monkeypatch.undo()
    copy = tmp_path / "acme-standard"
    shutil.copytree(runs["acme"], copy)
    (copy / "notes.json").write_text("{}")  # an unlisted file: other files, another hash
    (changed,) = collect_runs([copy])
    assert changed.status == "failed" and "notes.json is not listed" in changed.failure


def test_a_verification_json_alone_never_verifies(runs, tmp_path, monkeypatch):
    monkeypatch.setenv("HINTBENCH_CACHE_DIR", str(tmp_path / "empty-cache"))
    broken = tmp_path / "acme-standard"
    shutil.copytree(runs["acme"], broken)
    for cassette in list(broken.glob("*/trial-*.json.gz"))[:3]:
        cassette.unlink()
    seal_run(broken)
    (broken / "verification.json").write_text(json.dumps({"run_hash": run_hash(broken)}))
    (src,) = collect_runs([broken])
    assert src.status == "failed" and "has no cassette" in src.failure


# --- structure ------------------------------------------------------------------------------


def test_index_has_a_table_per_track_and_the_reported_rows(site):
    index = page(site / "index.html")
    rows = [e for e in index.find("tr") if any(t == "table" and "board" in c
                                              for t, c in e["ancestors"])
            and "data-status" in e["attrs"]]
    statuses = [r["attrs"]["data-status"] for r in rows]
    assert statuses.count("reported") == 10
    assert {"verified", "failed", "local"} <= set(statuses)
    assert {r["attrs"]["data-model"] for r in rows} >= {"greedy", "oracle", "acme-planner"}
    assert index.find("form", None) and "hidden" in index.find("form")[0]["attrs"]
    tracks = index.find("div", "track")
    assert any(t["attrs"]["id"].startswith("track-random-") for t in tracks)
    assert "Standard track" in index.text and "Custom settings" in index.text
    assert "How to submit" in index.text and "@inproceedings" in index.text


def test_the_standard_track_ranks_verified_models_and_never_baselines(site):
    board = _board(site)
    [standard] = _track(board, "random", True)
    rows = {r["id"]: r for r in standard["rows"]}
    assert rows["zeta-standard"]["rank"] == 1 and rows["acme-standard"]["rank"] == 2
    assert rows["zeta-standard"]["tie_group"] == "1" and rows["acme-standard"]["tie_group"] == "2"
    assert rows["baseline-greedy-random"]["kind"] == "reference"
    assert rows["baseline-greedy-random"]["rank"] is None
    assert rows["baseline-greedy-random"]["tie_group"] == ""
    assert rows["acme-tampered"]["kind"] == "unranked"
    assert rows["acme-tampered"]["note"] == "failed verification"
    assert "acme-custom" not in rows


def test_custom_settings_are_a_track_of_their_own_with_their_differences_labelled(site):
    board = _board(site)
    custom = [t for t in _track(board, "random", False)
              if any(r["id"] == "acme-custom" for r in t["rows"])]
    assert len(custom) == 1
    differs = " ".join(custom[0]["differs"])
    assert "feedback cap 40 (standard 5)" in differs and "workspace check off" in differs
    [standard] = _track(board, "random", True)
    groups = {tuple(g["members"]) for g in standard["tie_groups"]}
    assert not any("acme-custom" in g for g in groups)


def test_a_json_run_has_its_own_track_and_a_paired_difference_with_its_text_run(site):
    board = _board(site)
    [track] = [t for t in _track(board, "random", False)
               if any(r["id"] == "acme-json" for r in t["rows"])]
    assert track["differs"] == ["answers json (standard text)",
                                "structured dialect openai (standard provider default)"]
    assert track["settings"]["answer_format"] == "json"
    [effect] = [e for e in board["format_effects"] if e["suite"] == "random"]
    assert (effect["json"], effect["text"]) == ("acme-json", "acme-standard")
    assert effect["problems"] == 100 and effect["json_format_rate"] == "0%"
    assert effect["difference"] == "+0.0"  # the same baseline: the same paths either way
    index = (site / "index.html").read_text()
    assert 'id="format-effects-random"' in index and "Does structured output help?" in index


def test_local_runs_and_baselines_carry_no_rank_and_no_tie_group(site):
    board = _board(site)
    for track in board["tracks"]:
        for r in track["rows"]:
            if r["status"] == "local" or r["kind"] in ("reference", "unranked"):
                assert r["rank"] is None and r["tie_group"] == "", (track["key"], r["id"])


def test_intervals_are_problem_level_and_never_zero_width(site):
    board = _board(site)
    runs = {r["id"]: r for r in board["runs"]}
    zeta = runs["zeta-standard"]["per_suite"]["random"]  # the oracle: 100% of 100 problems
    assert zeta["score"] == 1.0 and zeta["interval"]["method"] == "exact binomial"
    assert zeta["interval"]["lo"] < 1.0 and zeta["interval"]["hi"] == 1.0
    acme = runs["acme-standard"]["per_suite"]["random"]
    assert acme["interval"]["method"] == "bootstrap" and acme["problems"] == 100
    assert acme["interval"]["lo"] < acme["score"] < acme["interval"]["hi"]
    assert runs["rec"]["per_suite"]["handcrafted"]["interval"]["approximate"] is True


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
    # success@k once per suite (issue 30 item 11; "rec" ran two), obstacles, failures
    assert len(run.find("svg", "chart")) == 2 + 2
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


class _Dict(dict):
    pass


@pytest.mark.parametrize("obj", [
    {"proposal": 3}, {"items": "a key named items", "get": 1}, {}, {"keys": None},
    _Dict(name="a dict subclass"), [1, 2], "text", 7, None, Fraction(1, 3),
])
@pytest.mark.parametrize("name", ["proposal", "items", "get", "keys", "name", "missing",
                                  "real", "upper", "__class__"])
def test_the_site_environments_attribute_lookup_is_jinjas(obj, name):
    """`x.name` in a template: the site's faster lookup on a plain dict gives what jinja2's
    own gives, value or undefined (a dict method stays the method, a key named like one is
    still not reached by `.`), for dicts, their subclasses and other objects."""
    from jinja2 import Environment, StrictUndefined, Undefined

    ours = make_environment()
    theirs = Environment(undefined=StrictUndefined)
    a, b = ours.getattr(obj, name), theirs.getattr(obj, name)
    if isinstance(b, Undefined):
        assert isinstance(a, StrictUndefined) and a._undefined_name == b._undefined_name \
            and a._undefined_obj is b._undefined_obj
    else:
        assert a == b and type(a) is type(b)


# --- determinism and data files -------------------------------------------------------------


def test_two_builds_are_byte_identical(sources, site, tmp_path):
    other = tmp_path / "again"
    build_site(sources, other)
    mine = {p.relative_to(site): p.read_bytes() for p in site.rglob("*") if p.is_file()}
    theirs = {p.relative_to(other): p.read_bytes() for p in other.rglob("*") if p.is_file()}
    assert mine.keys() == theirs.keys()
    assert [k for k in mine if mine[k] != theirs[k]] == []


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in folder.rglob("*") if p.is_file()}


def _small_chunks(monkeypatch) -> None:
    from benchmark.site import episode_pages

    monkeypatch.setattr(episode_pages, "PARALLEL_MIN_EPISODES", 0)  # the test site is small
    monkeypatch.setattr(episode_pages, "CHUNK_PAGES", 3)  # many chunks: both sides take some


def test_pages_rendered_by_workers_are_the_same_bytes(sources, site, tmp_path, monkeypatch):
    """`jobs=3`: this process and two workers share the episode pages; the folder is the
    one-process build's, byte for byte, every page there (none lost between processes), and
    no worker or fork server is left afterwards."""
    import multiprocessing

    from benchmark.site import episode_pages
    from benchmark.site.runinfo import site_runs

    _small_chunks(monkeypatch)
    assert len(episode_pages.chunks(site_runs(sources), 3)) > 6
    out = tmp_path / "parallel"
    said: list[str] = []
    build_site(sources, out, jobs=3, log=said.append)
    [done] = [m for m in said if m.startswith("wrote ")]
    assert "by 2 worker(s)" in done and " 0 episode pages" not in done  # workers did render
    mine, theirs = _tree(site), _tree(out)
    assert mine.keys() == theirs.keys()
    assert [k for k in mine if mine[k] != theirs[k]] == []
    assert multiprocessing.active_children() == []
    from multiprocessing import forkserver

    assert getattr(forkserver._forkserver, "_forkserver_pid", None) is None


def test_a_build_that_fails_while_workers_render_leaves_no_process(sources, tmp_path,
                                                                 monkeypatch):
    """An error in this process while the workers are rendering (here: in the problem
    pages) propagates, and no worker or fork server is left behind."""
    import multiprocessing
    from multiprocessing import forkserver

    from benchmark.site import build

    _small_chunks(monkeypatch)

    def broken(*_args, **_kwargs):
        raise RuntimeError("a problem page failed")

    monkeypatch.setattr(build, "_other_pages", broken)
    with pytest.raises(RuntimeError, match="a problem page failed"):
        build_site(sources, tmp_path / "broken", jobs=2)
    assert multiprocessing.active_children() == []
    assert getattr(forkserver._forkserver, "_forkserver_pid", None) is None


def test_a_chunk_a_worker_fails_is_rendered_here(sources, site, tmp_path, monkeypatch):
    """Workers that fail (an exception, a broken pool, a pool that cannot start) lose no page:
    their chunks are rendered in this process, and the folder is the same."""
    import contextlib

    from benchmark.recording import pools as recording

    _small_chunks(monkeypatch)

    monkeypatch.setattr(recording, "process_pool", flaky_pool(broken_at=7))
    out = tmp_path / "flaky"
    said: list[str] = []
    build_site(sources, out, jobs=2, log=said.append)
    assert any("a site worker failed (RuntimeError" in m for m in said)
    mine, theirs = _tree(site), _tree(out)
    assert mine.keys() == theirs.keys()
    assert [k for k in mine if mine[k] != theirs[k]] == []

    @contextlib.contextmanager
    def no_pool(jobs, modules, setup=None, setup_args=()):
        raise OSError("no fork server here")
        yield

    monkeypatch.setattr(recording, "process_pool", no_pool)
    out = tmp_path / "no-pool"
    build_site(sources, out, jobs=2)
    assert _tree(out) == mine


def test_a_rebuild_in_place_gives_the_fresh_build_and_writes_nothing_outside(
        sources, site, tmp_path):
    """The writer rewrites a previous build in place. Whatever that build's folder holds
    (stale pages and folders, a symlink out of it, a hard link to another file, a read-only
    page, a file where a folder goes and a folder where a page goes), the result is the fresh
    build, and nothing outside the folder is written."""
    out = tmp_path / "again"
    build_site(sources, out)
    outside = tmp_path / "outside.html"
    outside.write_text("not the site's")
    linked = tmp_path / "linked.txt"
    linked.write_text("a file of someone else's")
    (out / "runs" / "gone" / "deep").mkdir(parents=True)
    (out / "runs" / "gone" / "deep" / "old.html").write_text("stale")
    (out / "stale.txt").write_text("stale")
    index = out / "problems" / "index.html"
    index.unlink()
    index.symlink_to(outside)  # writing it in place would write outside the folder
    css = out / "static" / "site.css"
    css.unlink()
    os.link(linked, css)  # a hard link: writing in place would change the other name's file
    paper = out / "paper.html"
    paper.write_text("changed")
    paper.chmod(0o444)
    compare = out / "compare" / "index.html"
    compare.unlink()
    compare.mkdir()  # a folder where a page goes
    (compare / "x.html").write_text("stale")
    first_run = next(p for p in sorted((out / "runs").iterdir()) if p.name != "gone")
    [problem_dir, *_] = sorted(p for p in first_run.iterdir() if p.is_dir())
    shutil.rmtree(problem_dir)
    problem_dir.write_text("a file where a folder goes")
    build_site(sources, out)
    mine, theirs = _tree(site), _tree(out)
    assert mine.keys() == theirs.keys()
    assert [k for k in mine if mine[k] != theirs[k]] == []
    assert not (out / "runs" / "gone").exists()  # emptied stale folders are removed too
    assert outside.read_text() == "not the site's" and not index.is_symlink()
    assert linked.read_text() == "a file of someone else's"


def test_a_rebuild_clears_only_a_previous_site(sources, tmp_path):
    stranger = tmp_path / "stuff"
    stranger.mkdir()
    (stranger / "keep.txt").write_text("mine")
    with pytest.raises(BadInputError, match="refusing"):
        build_site(sources, stranger)
    assert (stranger / "keep.txt").read_text() == "mine"


def test_leaderboard_json_and_csv(site):
    board = _board(site)
    assert board["schema_version"] == 2 and board["kind"] == "hintbench-leaderboard"
    assert len(board["reported"]) == 10 and all(r["derived"] for r in board["reported"])
    ids = {r["id"] for r in board["runs"]}
    assert {"rec", "acme-standard", "acme-custom", "greedy-all", "acme-tampered"} <= ids
    rows = list(csv.DictReader((site / "leaderboard.csv").open()))
    assert {r["status"] for r in rows} >= {"verified", "local", "failed"}
    acme = next(r for r in rows if r["id"] == "acme-standard" and r["standard_track"] == "True")
    assert acme["page"] == "runs/acme-standard/index.html" and acme["rank"] == "2"
    assert acme["problems"] == "100"


def test_csv_cells_that_would_run_as_formulas_are_neutralised():
    from benchmark.site.build import _csv_cell

    assert [_csv_cell(v) for v in ("=HYPERLINK(1)", "+1", "-2", "@x", "ok", None, 3)] == \
        ["'=HYPERLINK(1)", "'+1", "'-2", "'@x", "ok", "", "3"]


def test_comparison_pages_and_tie_groups_on_the_site(site):
    [standard] = _track(_board(site), "random", True)
    pair = site / "compare" / standard["key"] / "acme-standard__vs__zeta-standard.html"
    text = page(pair).text
    assert "Significant difference" in text and "sign-flip" in text.lower()
    assert "percentage points" in text and "problems both solved" in text
    index = page(site / "compare" / "index.html")
    assert "standard track" in index.text
    assert len(index.find("td", inside=("table", "matrix"))) == 2 * 2


def test_no_path_of_the_build_machine_is_published(site, runs):
    import os

    secrets = [str(runs["tmp"]), os.environ["HINTBENCH_CACHE_DIR"], str(Path.home())]
    for p in site.rglob("*"):
        if p.is_file() and p.suffix in (".html", ".json", ".csv"):
            text = p.read_text(encoding="utf-8")
            for s in secrets:
                assert s not in text, (p, s)


def test_control_characters_in_model_text_are_shown_escaped(site):
    raw = (site / "runs" / "greedy-all" / "easy" / "trial-0.html").read_text()
    assert "\x00" not in raw and "\x1b" not in raw
    assert "\\x00\\x1b[31m" in raw


def test_a_symbolic_link_inside_a_run_is_never_followed(runs, tmp_path):
    outside = tmp_path / "secret.json"
    outside.write_text(json.dumps({"turns": [{"response": "TOP SECRET"}]}))
    local = tmp_path / "runs" / "linky"
    shutil.copytree(runs["oracle"], local)
    target = local / "episodes" / "easy" / "trial-0.json"
    target.unlink()
    target.symlink_to(outside)
    out = tmp_path / "site"
    build_site(collect_runs([local]), out)
    assert not (out / "runs" / "linky" / "easy" / "trial-0.html").exists()
    assert all("TOP SECRET" not in p.read_text() for p in out.rglob("*.html"))


def _main(capsys, *args: str) -> tuple[int, str]:
    from benchmark.cli import main

    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out + out.err


def test_a_build_outside_a_checkout_without_runs_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, output = _main(capsys, "site", "build", "--out", "_site")
    assert code == 2 and "no cassettes/ folder here" in output
    assert not (tmp_path / "_site").exists()


def test_two_workers_earn_the_same_statuses_verifying_two_runs_at_once(sources, runs, tmp_path,
                                                                        monkeypatch):
    """With --jobs 2 the runs the cache cannot vouch for are verified two at a time: the same
    statuses and failures as one at a time, and a failing run fails only itself."""
    from benchmark.site.collect import collect_runs

    monkeypatch.setenv("HINTBENCH_CACHE_DIR", str(tmp_path / "empty-cache"))
    tmp = runs["tmp"]
    lines: list[str] = []
    again = collect_runs([tmp / "cassettes", tmp / "local", runs["tampered"]], jobs=2,
                         log=lines.append)
    assert [(s.path, s.status) for s in again] == [(s.path, s.status) for s in sources]
    by_name = {s.path.name: s for s in again}
    assert by_name["acme-tampered"].failure == {s.path.name: s for s in sources}[
        "acme-tampered"].failure
    recorded = [s for s in again if s.kind == "recorded"]
    assert sum("verifying" in line for line in lines) == len(recorded)


def test_a_warm_build_with_two_workers_starts_no_worker(sources, runs, monkeypatch):
    """When the cache vouches for every run, --jobs 2 verifies nothing and spawns nothing."""
    from benchmark.recording import pools as recording
    from benchmark.site.collect import collect_runs

    def no_pool(*_args, **_kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("a worker pool was started for a warm build")

    monkeypatch.setattr(recording, "ProcessPoolExecutor", no_pool)
    tmp = runs["tmp"]
    good = [tmp / "cassettes", tmp / "local"]  # the tampered run is never cached: left out
    again = collect_runs(good, jobs=2)
    assert [(s.path, s.status) for s in again] == [
        (s.path, s.status) for s in sources if s.path.name != "acme-tampered"]


def test_a_failed_run_makes_the_build_exit_non_zero_unless_allowed(runs, tmp_path, monkeypatch,
                                                                   capsys):
    monkeypatch.chdir(tmp_path)
    args = ["site", "build", "--runs", str(runs["tampered"]), "--out", "_site", "--quiet"]
    code, output = _main(capsys, *args)
    assert code == 1 and "failed verification" in output
    assert (tmp_path / "_site" / "index.html").exists()
    code, _ = _main(capsys, *args, "--allow-failed")
    assert code == 0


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


@pytest.mark.parametrize("value, text", [
    (Fraction(0), "0"), (Fraction(-1, 10**6), "0"), (Fraction(5, 10**5), "0"),  # half even: 0
    (Fraction(15, 10**5), "0.0002"), (Fraction(-15, 10**5), "-0.0002"), (Fraction(1, 3), "0.3333"),
    (Fraction(-2, 3), "-0.6667"), (Fraction(12345, 1), "12345"), (Fraction(-5, 2), "-2.5"),
    ("2.50", "2.5"), (7, "7"), (Fraction(123456789, 10**4), "12345.6789"),
])
def test_map_coordinates_round_half_even_without_trailing_zeros(value, text):
    from benchmark.site.formatting import coord

    assert coord(value) == text


def test_a_drawn_path_is_its_points_with_coordinates_formatted_once():
    """`exact_path` gives the exact points (a tuple, equal to the Fractions of its text), and
    the polyline and markers it formats once are what formatting each point gives."""
    from benchmark.site.formatting import coord, coord_neg
    from benchmark.site.svg import DrawnPath, _markers, _points, exact_path, frame

    text = [["0.5", "-1/3"], ["2", "2.00005"], ["-0.00005", "7"]]
    path = exact_path(text)
    assert isinstance(path, DrawnPath) and exact_path(text) is path  # remembered by its text
    assert list(path) == [(Fraction(x), Fraction(y)) for x, y in text]
    assert path.svg_points == " ".join(f"{coord(x)},{coord_neg(y)}" for x, y in path) \
        == "0.5,0.3333 2,-2 0,-7"
    plain = [tuple(p) for p in path]
    from benchmark.problems.suites import get_problem

    f = frame(get_problem("easy"))
    assert _points(path) == _points(plain) and _markers(path, f, "wp") == _markers(plain, f, "wp")
    assert exact_path(None) is None and exact_path([]) == () and not exact_path([])
