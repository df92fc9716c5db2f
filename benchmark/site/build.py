"""`build_site`: every page of the static site, written from run sources.

The output folder (default `_site/`, never committed) holds:

    index.html  leaderboard.json  leaderboard.csv  paper.html
    runs/<run>/index.html                      one page per run
    runs/<run>/<problem>/trial-<k>.html        one page per episode
    problems/index.html, problems/<id>.html    one page per problem
    compare/index.html, compare/<a>__vs__<b>.html
    images/<digest>.png                        image hints, stored once
    static/site.css, static/site.js

Links are relative, so the folder works from file:// and from any static host. The templates
autoescape everything (`autoescape=True` for every template, whatever its name). The same
runs give a byte-identical folder: nothing reads the clock, keys are sorted, numbers go through
`formatting`, and a rebuild replaces the previous build in place, removing what it did not write
(only a folder that holds a previous build, or an empty one, is ever replaced).
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import stat
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from importlib import resources
from pathlib import Path
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup

from benchmark.errors import BadInputError
from benchmark.paper.tables import PaperTables, load_tables
from benchmark.problems.model import Problem
from benchmark.site import comparisons, pages
from benchmark.site.board import SuiteSection, build_board
from benchmark.site.collect import RunSource
from benchmark.site.episodes import episode_context
from benchmark.site.runinfo import SiteRun, load_problem_for, site_runs
from benchmark.site.svg import base_defs
from benchmark.text import safe_text

__all__ = ["BuildReport", "build_site", "make_environment", "LEADERBOARD_KIND"]

LEADERBOARD_KIND = "hintbench-leaderboard"
STATIC_FILES = ("site.css", "site.js")
Log = Callable[[str], None]


@dataclass(frozen=True)
class BuildReport:
    out: Path
    runs: int
    episodes: int
    problems: int
    comparisons: int

    @property
    def index(self) -> Path:
        return self.out / "index.html"


def _visible(value: Any) -> Any:
    """Every printed string with its control characters shown escaped (a NUL or an ESC in a
    model's reply is shown as \\x00, \\x1b), newlines and tabs kept; Markup (the maps, built
    from numbers) and non-strings pass unchanged. Autoescaping then applies as usual."""
    if type(value) is str:  # the common case first: one type test, one C pass
        return value if value.isprintable() else safe_text(value, multiline=True)
    if isinstance(value, str) and not isinstance(value, Markup):
        return safe_text(value, multiline=True)
    return value


def make_environment() -> Environment:
    """The site's jinja2 environment: autoescape on for every template, undefined is an error,
    control characters escaped in every printed string."""
    return Environment(loader=PackageLoader("benchmark.site", "templates"), autoescape=True,
                       undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                       keep_trailing_newline=True, finalize=_visible, auto_reload=False)


class _Writer:
    """Writes the build into `out` in place: a page whose bytes are already there is left
    alone, and `finish` removes whatever the previous build had that this one did not write.

    Why not clear the folder first: creating ~2,000 files costs several times as much as
    comparing them with what a previous build left (measured on ext4: 0.35-0.56 s against
    0.03 s), and most pages of a rebuild are unchanged. The result is the same folder.
    """

    def __init__(self, out: Path, env: Environment):
        self.out, self.env, self.pages = out, env, 0
        self._old, self._dirs = _existing(out)
        self._written: set[str] = set()
        self._templates: dict[str, Any] = {}

    def page(self, rel: str, template: str, **context: Any) -> None:
        depth = rel.count("/")
        compiled = self._templates.get(template)
        if compiled is None:
            compiled = self._templates[template] = self.env.get_template(template)
        self.text(rel, compiled.render(root="../" * depth, page=rel, **context))
        self.pages += 1

    def text(self, rel: str, text: str) -> None:
        self.binary(rel, text.encode("utf-8"))

    def binary(self, rel: str, data: bytes) -> None:
        self._written.add(rel)
        path = self.out / rel
        old = self._old.get(rel)
        if old is not None:
            if old == len(data) and path.read_bytes() == data:
                return
            path.unlink()  # a new file, not a rewrite: the old one may be read-only
        else:
            self._make_way(rel)
        path.write_bytes(data)

    def _make_way(self, rel: str) -> None:
        """Make `rel`'s folders, removing a previous build's file that stands where one of
        them goes, or a previous build's folder where `rel` goes."""
        if rel in self._dirs:
            shutil.rmtree(self.out / rel)
            self._forget(rel)
        folder = rel.rpartition("/")[0]
        if not folder or folder in self._dirs:
            return
        parts = folder.split("/")
        for i in range(1, len(parts) + 1):
            prefix = "/".join(parts[:i])
            if prefix in self._old:
                (self.out / prefix).unlink()
                del self._old[prefix]
            if prefix not in self._dirs:
                (self.out / prefix).mkdir(exist_ok=True)
                self._dirs.add(prefix)

    def _forget(self, folder: str) -> None:
        inside = folder + "/"
        self._dirs = {d for d in self._dirs if d != folder and not d.startswith(inside)}
        self._old = {f: n for f, n in self._old.items() if not f.startswith(inside)}

    def finish(self) -> None:
        """Remove the previous build's files that this build did not write, then its folders
        that are left empty."""
        for rel in self._old.keys() - self._written:
            (self.out / rel).unlink()
        kept = {f.rpartition("/")[0] for f in self._written}
        needed = set()
        for folder in kept:
            while folder and folder not in needed:
                needed.add(folder)
                folder = folder.rpartition("/")[0]
        for folder in sorted(self._dirs - needed, key=len, reverse=True):
            (self.out / folder).rmdir()


def _existing(out: Path) -> tuple[dict[str, int], set[str]]:
    """A previous build's regular files (relative path -> size) and folders. Anything else in
    it (a symlink, a file with other hard links, a socket) is removed now, so that writing in
    place can never reach outside `out` or into another file."""
    files: dict[str, int] = {}
    dirs: set[str] = set()
    stack = [""]
    while stack:
        folder = stack.pop()
        with os.scandir(out / folder if folder else out) as entries:
            for entry in entries:
                rel = f"{folder}/{entry.name}" if folder else entry.name
                if entry.is_dir(follow_symlinks=False):
                    dirs.add(rel)
                    stack.append(rel)
                    continue
                info = entry.stat(follow_symlinks=False)
                if stat.S_ISREG(info.st_mode) and info.st_nlink == 1:
                    files[rel] = info.st_size
                else:
                    os.unlink(entry.path)
    return files, dirs


def _prepare(out: Path) -> None:
    if out.exists():
        if not out.is_dir():
            raise BadInputError(f"--out {out} is a file")
        if any(out.iterdir()):
            board = out / "leaderboard.json"
            try:
                ours = json.loads(board.read_text(encoding="utf-8")).get("kind") == LEADERBOARD_KIND
            except (OSError, ValueError, AttributeError):
                ours = False
            if not ours:
                raise BadInputError(f"--out {out} is not empty and holds no previous site "
                                    "build; refusing to clear it")
    out.mkdir(parents=True, exist_ok=True)


# --- leaderboard.json / .csv ----------------------------------------------------------------

CSV_COLUMNS = ("suite", "track", "standard_track", "kind", "rank", "tie_group", "id", "status",
               "model", "preset", "served_by", "sdk", "score", "interval_lo", "interval_hi",
               "interval_method", "problems", "episodes", "errors", "mean_N", "mean_PL",
               "benchmark_version", "date", "not_ranked", "page")
_CSV_FORMULA = ("=", "+", "-", "@", "\t", "\r")


def _run_record(run: SiteRun) -> dict[str, Any]:
    o = run.results.get("overall") or {}
    tokens = o.get("tokens") or {}
    ivl = run.overall_interval
    return {
        "id": run.id, "status": run.status, "failure": run.source.failure, "model": run.model,
        "provider": run.provider, "served_by": run.served_by, "preset": run.preset,
        "suites": run.suites, "benchmark_version": run.benchmark_version,
        "reference": run.is_reference, "not_ranked": run.not_ranked_because,
        "score": None if run.overall_score is None else round(float(run.overall_score), 6),
        "interval": ivl.to_json() if ivl else None,
        "per_suite": {suite: {"score": None if run.suite_score(suite) is None
                              else round(float(run.suite_score(suite) or 0), 6),
                              "interval": (lambda i: i.to_json() if i else None)(
                                  run.suite_interval(suite)),
                              "problems": len(run.rates.get(suite, {}))}
                      for suite in run.suite_names},
        "episodes": o.get("n"), "successes": o.get("successes"), "errors": o.get("errors"),
        "mean_N": o.get("mean_N"), "mean_PL": o.get("mean_PL"),
        "mean_waypoints": o.get("mean_waypoints"),
        "format_error_rate": o.get("format_error_rate"),
        "prompt_tokens": tokens.get("prompt"), "completion_tokens": tokens.get("completion"),
        "date": run.date, "fine_tuned_on": run.fine_tuned_on,
        "page": f"runs/{run.id}/index.html", "source": run.source.shown_path,
        "run_hash": run.source.run_hash,
    }


def _reported_records(paper: PaperTables) -> list[dict[str, Any]]:
    out = []
    for row in pages.reported_rows(paper):
        out.append({
            "id": f"paper-table-{row['table'].lower()}-{row['model']}", "status": "reported",
            "model": row["model"], "model_as_printed": row["model_as_printed"],
            "provider": row["provider"], "preset": row["preset"], "suites": row["suites"],
            "benchmark_version": "paper", "n": row["n"], "successes": row["successes"],
            "success_rate": row["s_sort"], "mean_N": None if row["N_sort"] < 0 else row["N_sort"],
            "mean_waypoints": None if row["wp_sort"] < 0 else row["wp_sort"],
            "table": row["table"], "page": row["href"], "derived": True,
        })
    return out


def _csv_cell(value: Any) -> str:
    """A cell as text; one that a spreadsheet would run as a formula is prefixed with '."""
    text = "" if value is None else str(value)
    return "'" + text if text.startswith(_CSV_FORMULA) else text


def _track_records(sections: Sequence[SuiteSection]) -> list[dict[str, Any]]:
    out = []
    for sec in sections:
        for table in sec.tables:
            ctx = pages.track_context(table)
            out.append({"key": table.key, "suite": sec.suite, "standard": table.standard,
                        "settings": table.track.to_json(), "differs": table.differs,
                        "problems": table.problems, "smallest_p": table.smallest_p,
                        "rows": [{k: r[k] for k in ("kind", "rank", "tie_group", "id", "status",
                                                    "s", "interval", "method", "problems",
                                                    "episodes", "errors", "note")}
                                 for r in ctx["rows"]],
                        "tie_groups": [{"group": g["group"], "members": g["members"]}
                                       for g in table.groups]})
    return out


def _csv(sections: Sequence[SuiteSection], runs_by_id: dict[str, SiteRun]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for sec in sections:
        for table in sec.tables:
            for r in pages.track_context(table)["rows"]:
                run = runs_by_id[r["id"]]
                ivl = (table.ranked + table.references + table.unranked)
                row = next(x for x in ivl if x.run.id == r["id"])
                values = {
                    "suite": sec.suite, "track": table.key, "standard_track": table.standard,
                    "kind": r["kind"], "rank": r["rank"], "tie_group": r["tie_group"],
                    "id": r["id"], "status": r["status"], "model": r["model"],
                    "preset": r["preset"], "served_by": r["served_by"], "sdk": r["sdk"],
                    "score": None if row.score is None else round(float(row.score), 6),
                    "interval_lo": None if row.interval is None
                    else round(float(row.interval.lo), 6),
                    "interval_hi": None if row.interval is None
                    else round(float(row.interval.hi), 6),
                    "interval_method": r["method"], "problems": r["problems"],
                    "episodes": r["episodes"], "errors": r["errors"], "mean_N": r["N"],
                    "mean_PL": r["PL"], "benchmark_version": run.benchmark_version,
                    "date": run.date, "not_ranked": r["note"], "page": r["href"]}
                writer.writerow([_csv_cell(values[c]) for c in CSV_COLUMNS])
    return buf.getvalue()


def _leaderboard(runs: Sequence[SiteRun], paper: PaperTables,
                 sections: Sequence[SuiteSection]) -> tuple[str, str]:
    doc = {
        "schema_version": 2, "kind": LEADERBOARD_KIND,
        "note": "runs are ranked only within a track (a suite and every setting that can change "
                "a score); statuses were earned by this build's own verification; S% is the mean "
                "of per-problem success rates; intervals resample problems, not trials",
        "runs": [_run_record(r) for r in runs], "tracks": _track_records(sections),
        "format_effects": [{k: e[k] for k in ("model", "preset", "dialect", "json", "text",
                                               "json_s", "text_s", "json_format_rate",
                                               "text_format_rate", "difference", "interval",
                                               "p", "problems")} | {"suite": sec.suite}
                           for sec in sections
                           for e in (pages.format_effect_context(x, sec.suite)
                                     for x in sec.format_effects)],
        "reported": _reported_records(paper),
    }
    text = json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
    return text, _csv(sections, {r.id: r for r in runs})


# --- episodes and images --------------------------------------------------------------------


class _Images:
    """Image hints: copied from a recorded run, or re-rendered for a local run."""

    def __init__(self, writer: _Writer, log: Log):
        self.writer, self.log = writer, log
        self.done: set[str] = set()

    def src(self, run: SiteRun, problem: Problem | None, transcript: dict[str, Any],
            index: int, image: dict[str, Any]) -> str | None:
        digest = str(image.get("digest", ""))
        if len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
            return None
        if digest not in self.done:
            data = self._bytes(run, problem, transcript, index, digest)
            if data is None:
                return None
            self.writer.binary(f"images/{digest}.png", data)
            self.done.add(digest)
        return f"images/{digest}.png"

    @staticmethod
    def _bytes(run: SiteRun, problem: Problem | None, transcript: dict[str, Any], index: int,
               digest: str) -> bytes | None:
        recorded = run.image_file(digest)
        if recorded is not None:
            return recorded.read_bytes()
        if problem is None:
            return None
        from benchmark.hints.image import render_map

        turns = transcript.get("turns") or []
        previous = turns[index - 1].get("parsed") if index > 0 else None
        path = [(Fraction(str(x)), Fraction(str(y))) for x, y in previous] if previous else None
        image = render_map(problem, path)
        return image.png if image.digest == digest else None


def submission_guide() -> Markup | None:
    """SUBMITTING.md as HTML (raw HTML in it is not passed through), when this hintbench runs
    from a checkout that has it; None otherwise (the page then points at the repository)."""
    from markdown_it import MarkdownIt

    path = Path(__file__).resolve().parents[2] / "SUBMITTING.md"
    if not path.is_file():
        return None
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    return Markup(md.render(path.read_text(encoding="utf-8")))


def _episode_pages(w: _Writer, run: SiteRun, problems: dict[str, Problem | None],
                   images: _Images) -> int:
    safe = [e for e in run.episodes if pages.is_page_safe(e)]
    row = pages.run_row(run)  # the same on every page of the run: built once, not per page
    written = 0
    for i, e in enumerate(safe):
        pid, trial = e["problem"], e["trial"]
        transcript = run.transcript(pid, trial)
        if transcript is None:
            continue
        problem = problems.get(pid)
        rel = pages.episode_href(run.id, pid, trial)

        def image_src(index: int, image: dict[str, Any], _t: dict[str, Any] = transcript,
                      _p: Problem | None = problem) -> str | None:
            src = images.src(run, _p, _t, index, image)
            return "../../../" + src if src else None  # from runs/<run>/<problem>/

        prev_e = safe[i - 1] if i > 0 else None
        next_e = safe[i + 1] if i + 1 < len(safe) else None
        context = episode_context(problem, transcript, image_src)
        w.page(rel, "episode.html.j2", run=row, summary=e, problem=problem,
               defs=base_defs(problem) if problem else None,
               previous=_neighbour(run, prev_e), next=_neighbour(run, next_e),
               cassette=(f"{run.source.shown_path}/{pid}/trial-{trial}.json.gz"
                         if run.source.kind == "recorded" else None),
               transcript_path=(f"{run.source.shown_path}/episodes/{pid}/trial-{trial}.json"
                                if run.source.kind == "local" else None),
               error=transcript.get("error"), **context)
        run.forget_transcript(pid, trial)
        written += 1
    return written


def _neighbour(run: SiteRun, e: dict[str, Any] | None) -> dict[str, Any] | None:
    if e is None:
        return None
    return {"href": pages.episode_href(run.id, e["problem"], e["trial"]),
            "problem": e["problem"], "trial": e["trial"], "outcome": e["outcome"]}


# --- the build ------------------------------------------------------------------------------


def build_site(sources: Sequence[RunSource], out: Path, *, log: Log = lambda _m: None
               ) -> BuildReport:
    """Write the whole site for `sources` into `out` (see the module docstring)."""
    env = make_environment()
    paper = load_tables()
    runs = site_runs(sources)
    sections = build_board(runs)
    _prepare(out)
    w = _Writer(out, env)
    for name in STATIC_FILES:
        w.text(f"static/{name}", resources.files("benchmark.site").joinpath("static", name)
               .read_text("utf-8"))

    board_json, board_csv = _leaderboard(runs, paper, sections)
    w.text("leaderboard.json", board_json)
    w.text("leaderboard.csv", board_csv)
    w.page("index.html", "index.html.j2", **pages.index_context(sections, runs, paper))
    w.page("submit.html", "submit.html.j2", guide=submission_guide())
    w.page("paper.html", "paper.html.j2", **pages.paper_context(runs, paper))

    # Every handcrafted problem gets a page (the paper view links them all), then every other
    # problem some run attempted.
    from benchmark.problems.suites import get_problem

    problems: dict[str, Problem | None] = {pid: get_problem(pid)
                                           for pid in pages.HANDCRAFTED_ORDER}
    for run in runs:
        for e in run.episodes:
            pid = str(e.get("problem"))
            if pages.is_page_safe(e) and pid not in problems:
                problems[pid] = load_problem_for(run, pid)
    known = {pid: p for pid, p in problems.items() if p is not None}
    images = _Images(w, log)
    episodes = 0
    for run in runs:
        w.page(f"runs/{run.id}/index.html", "run.html.j2",
               **pages.run_context(run, paper, sections))
        episodes += _episode_pages(w, run, problems, images)

    listing = []
    for pid, problem in known.items():
        context = pages.problem_context(problem, runs)
        w.page(f"problems/{pid}.html", "problem.html.j2", defs=base_defs(problem), **context)
        listing.append({"id": pid, "name": problem.name, "suite": problem.suite,
                        "obstacles": problem.n_obstacles,
                        "oracle_segments": (problem.difficulty or {}).get("oracle_segments"),
                        "oracle_length": (problem.difficulty or {}).get("oracle_length"),
                        "runs": len(context["outcomes"]),
                        "s": pages.stat_cells(_pooled(runs, pid))["s"]})
    order = {pid: i for i, pid in enumerate(pages.PAPER_ROWS)}
    listing.sort(key=lambda p: (order.get(p["id"], len(order)), p["suite"], p["id"]))
    w.page("problems/index.html", "problems.html.j2", problems=listing)

    by_id = {r.id: r for r in runs}
    n_pairs = 0
    for sec in sections:
        for table in sec.tables:
            for a_id, b_id in table.pairs:
                w.page(comparisons.pair_file(table.key, a_id, b_id), "compare.html.j2",
                       **comparisons.compare_context(table, by_id[a_id], by_id[b_id]))
                n_pairs += 1
    w.page("compare/index.html", "compare_index.html.j2",
           **comparisons.compare_index_context(sections))
    w.finish()
    log(f"wrote {w.pages} pages for {len(runs)} runs into {out}")
    return BuildReport(out=out, runs=len(runs), episodes=episodes, problems=len(known),
                       comparisons=n_pairs)


def _pooled(runs: Sequence[SiteRun], problem_id: str) -> dict[str, Any]:
    from benchmark.runs.metrics import stats

    return stats([e for r in runs for e in r.episodes if e.get("problem") == problem_id])
