"""The paper's own LLM runs, transcribed from its framework's stored logs and re-checked exactly.

The paper's public framework kept two complete runs of real models on its random problems:
Gemini 1.5 Pro with collision hints, and a run labelled "Claude 3.5 Sonnet" with collision +
free-space + prefix hints (its client code sent `claude-3-haiku-20240307`). For every episode
it stored the paths it evaluated (the first `new_path` block of each reply, as printed, at most
1 + 5 of them) and one outcome line. `import_run` turns one such run into a hintbench run
directory (`run.json` + `episodes/`) of the kind **transcribed**:

* every proposal is re-checked by the exact checker twice: under the framework's semantics
  (the workspace not checked, as it never was) and under hintbench's default (checked);
* an episode's outcome, N and PL are recomputed from the checked re-check: success when some
  proposal is valid, N the 1-based index of the first valid one. The transcript stops at the
  framework's first "success", so when the exact check rejects that proposal nothing follows
  it: the exact outcome is a **lower bound** on what the model would have done under an exact
  checker (`lower_bound` on every episode);
* the framework's own outcome is kept beside it (`framework`), its "path length" in waypoints;
* an episode without stored paths, or on the one problem whose geometry is lost, keeps the
  framework's outcome only and is marked not re-checkable: it counts as an `error` episode
  (no measurement), never as a success or a failure;
* every proposal whose verdict exact arithmetic changes is listed (`disagreements`), with the
  obstacle numbered from 1 as the framework numbers them.

What a transcribed run is not: not a replay (no request was recorded), not hintbench's prompts
(the framework's own), and not necessarily the model its label names. `recheck` does the
re-check again from the stored paths, which is how `site build` earns the run its status.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmark import BENCHMARK_VERSION
from benchmark.checker import check_path
from benchmark.checker.verdict import Verdict
from benchmark.geometry.numbers import format_decimal, format_exact, to_fraction
from benchmark.geometry.polygon import Point
from benchmark.jsonio import JsonDepthError, loads_json
from benchmark.loop import euclidean_length, failure_reasons
from benchmark.problems.model import Problem
from benchmark.runs.config import RunConfig
from benchmark.runs.metrics import aggregate
from benchmark.runs.rundir import run_document

KIND = "transcribed"
CAP = 6  # the framework's 5 feedback iterations: at most 6 evaluations
OUTCOME_LINE = re.compile(r"^Random Env (\d+): (True|False) after (\d+) iterations with path "
                          r"length (\d+)$")

# The two runs, as the reference data names them.
RUNS: dict[str, dict[str, Any]] = {
    "gemini-full_path": {
        "run_id": "paper-gemini-1.5-pro-collision",
        "label": "Gemini 1.5 Pro (paper's framework)", "model": "gemini-1.5-pro-001",
        "preset": "collision", "hints": ["collision"],
        "compared_with": {"table": "I", "column": "gemini-1.5-pro-001",
                          "label": "Table I, Gemini Pro 1.5 column"},
    },
    "claude-all-env-ff-random": {
        "run_id": "paper-claude-3.5-sonnet-label-text",
        "label": "labelled \"Claude 3.5 Sonnet\" (paper's framework)",
        "model": "claude-3-5-sonnet-20240620 (label; sent claude-3-haiku-20240307)",
        "preset": "text", "hints": ["collision", "free_space", "prefix"],
        "compared_with": {"table": "II", "column": "claude-3-5-sonnet-20240620",
                          "label": "Table II, Claude 3.5 Sonnet column"},
    },
}
NOT = ["not a replay: no request or response was recorded, only the paths the framework parsed",
       "not hintbench's prompts: the framework's own prompts, feedback and parser",
       "not necessarily the model its label names (the \"Claude 3.5 Sonnet\" client sent "
       "claude-3-haiku-20240307)"]


class TranscriptError(ValueError):
    """The reference data is not what the importer expects; the message says where."""


@dataclass(frozen=True)
class FrameworkOutcome:
    success: bool
    iterations: int  # the framework's "after k iterations": the success's index, or 5
    waypoints: int  # its "path length": waypoints of the last path


def framework_outcome(line: str) -> FrameworkOutcome:
    m = OUTCOME_LINE.match(line.strip())
    if not m:
        raise TranscriptError(f"not a framework outcome line: {line!r}")
    return FrameworkOutcome(m.group(2) == "True", int(m.group(3)), int(m.group(4)))


def exact_path(raw: Sequence[Sequence[str]]) -> tuple[Point, ...]:
    """A stored path (numbers as printed, "-0.0" included) as exact points."""
    return tuple((to_fraction(str(x)), to_fraction(str(y))) for x, y in raw)


def _pts(path: Sequence[Point]) -> list[list[str]]:
    return [[format_decimal(x), format_decimal(y)] for x, y in path]


def _first_valid(verdicts: Sequence[Verdict]) -> int | None:
    return next((i for i, v in enumerate(verdicts) if v.valid), None)


def _reason(v: Verdict) -> str:
    """Why a path fails, numbers 1-based (as the framework numbers obstacles)."""
    parts = []
    if not v.starts_in_init:
        parts.append("the first waypoint is not in the start set")
    if not v.ends_in_goal:
        parts.append("the last waypoint is not in the goal set")
    for c in v.collisions:
        for h in c.hits:
            w = ", ".join(format_exact(x) for x in h.witness)
            parts.append(f"segment {c.segment + 1} meets obstacle {h.obstacle + 1} at ({w})")
    for i in v.outside_workspace:
        parts.append(f"waypoint {i + 1} is outside the workspace")
    return "; ".join(parts) or "valid"


def recheck_episode(problem: Problem, paths: Sequence[tuple[Point, ...]]
                    ) -> tuple[list[Verdict], list[Verdict]]:
    """(verdicts under the framework's semantics, verdicts with the workspace checked)."""
    loose = [check_path(problem, p, workspace_check=False) for p in paths]
    strict = [check_path(problem, p, workspace_check=True) for p in paths]
    return loose, strict


def _summary(pid: str, n_obstacles: int, outcome: str, n_proposals: int,
             path: tuple[Point, ...] | None, index: int | None) -> dict[str, Any]:
    """An episode summary in run.json's shape (see benchmark.runs.metrics)."""
    summary: dict[str, Any] = {
        "problem": pid, "suite": "paper-random", "n_obstacles": n_obstacles, "trial": 0,
        "seed": None, "outcome": outcome, "cap": CAP, "n_proposals": n_proposals, "N": None,
        "PL": None, "waypoints": None, "path_length": None, "length_ratio": None,
        "format_errors": 0, "last_failure": [], "tokens": None,
    }
    if outcome == "success" and path is not None and index is not None:
        summary.update(N=index + 1, PL=max(1, len(path) - 1), waypoints=len(path),
                       path_length=f"{euclidean_length(path):.6f}")
    return summary


def import_episode(line: Mapping[str, Any], problems: Mapping[str, Problem]
                   ) -> tuple[dict[str, Any], dict[str, Any], list[dict[str, Any]]]:
    """(summary, transcript, disagreements) of one stored episode."""
    key = str(line["problem_key"])
    pid = f"paper-k{int(key.split('_', 1)[0])}-{key.rsplit('_', 1)[1]}"
    n_obstacles = int(line["n_obstacles"])
    fw = framework_outcome(str(line["log_results"]))
    framework = {"success": fw.success, "iterations": fw.iterations,
                 "path_length_waypoints": fw.waypoints, "outcome_line": line["log_results"]}
    problem = problems.get(pid)
    raw_paths = list(line.get("paths") or [])
    base = {"framework": framework, "paper_key": key, "framework_timestamp": line.get("timestamp")}
    if not raw_paths or problem is None:
        why = ("the framework stored no path for this episode" if not raw_paths
               else "the problem's geometry is lost (not in the reference data)")
        summary = {**_summary(pid, n_obstacles, "error", 0, None, None), **base,
                   "recheckable": False, "not_recheckable_because": why}
        transcript = _transcript(pid, "error", summary, [], why)
        return summary, transcript, []
    paths = [exact_path(p) for p in raw_paths]
    loose, strict = recheck_episode(problem, paths)
    first = _first_valid(strict)
    outcome = "success" if first is not None else "failure"
    n = len(paths)
    summary = _summary(pid, n_obstacles, outcome, first + 1 if first is not None else n,
                       paths[first] if first is not None else None, first)
    if outcome == "failure":
        summary["last_failure"] = failure_reasons(strict[-1])
    first_loose = _first_valid(loose)
    summary.update(base)
    summary.update(
        recheckable=True, lower_bound=True, proposals_stored=n,
        framework_semantics={"outcome": "success" if first_loose is not None else "failure",
                             "N": first_loose + 1 if first_loose is not None else None})
    # The framework's verdict of each proposal: every one before its success failed, and the
    # last one succeeded when it says so (there are no proposals after a success).
    disagreements = []
    turns = []
    for i, (path, lv, sv) in enumerate(zip(paths, loose, strict, strict=True)):
        said_valid = fw.success and i == n - 1
        if lv.valid != said_valid:
            disagreements.append({
                "problem": pid, "paper_key": key, "proposal": i + 1,
                "framework": "success" if said_valid else "failure",
                "exact_framework_semantics": "valid" if lv.valid else "invalid",
                "why": _reason(lv),
            })
        turns.append({
            "proposal": i + 1,
            "prompt": {"role": "user", "text": "(the framework's prompt is not stored here: see "
                       "the framework's log for this episode)", "images": []},
            "history_messages": 0,
            "response": "(not stored: the framework kept only the path it parsed)",
            "usage": None, "latency_s": None, "model_reported": None,
            "parsed": _pts(path), "parse_error": None,
            "verdict": sv.to_json(),
            "verdict_framework_semantics": lv.to_json(),
            "framework_verdict": "success" if said_valid else "failure",
            "feedback": None,
        })
    transcript = _transcript(pid, outcome, summary, turns, None)
    return summary, transcript, disagreements


def _transcript(pid: str, outcome: str, summary: dict[str, Any], turns: list[dict[str, Any]],
                error: str | None) -> dict[str, Any]:
    return {"schema_version": 1, "problem": pid, "suite": "paper-random", "trial": 0,
            "seed": None, "model": summary.get("model", ""), "outcome": outcome, "error": error,
            "summary": summary, "turns": turns, "kind": KIND}


def per_obstacle(summaries: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per obstacle count: episodes, the framework's recorded S%, S% re-checked under its
    semantics, and exact S% with the workspace checked (re-checkable episodes only for the
    last two, whose n is given)."""
    rows = []
    for k in sorted({int(s["n_obstacles"]) for s in summaries}):
        group = [s for s in summaries if s["n_obstacles"] == k]
        checkable = [s for s in group if s.get("recheckable")]
        rows.append({
            "n_obstacles": k, "episodes": len(group),
            "framework_successes": sum(s["framework"]["success"] for s in group),
            "recheckable": len(checkable),
            "framework_semantics_successes": sum(s["framework_semantics"]["outcome"] == "success"
                                                 for s in checkable),
            "exact_successes": sum(s["outcome"] == "success" for s in checkable),
        })
    return rows


def _field(summary: Mapping[str, Any], name: str, key: str) -> Any:
    """summary[name][key], or None where the summary lacks it (a damaged run.json)."""
    value = summary.get(name)
    return value.get(key) if isinstance(value, Mapping) else None


def one_denominator(summaries: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per obstacle count, every column over the same episodes: all of that count's episodes.

    An episode without a re-checkable path counts as its recorded outcome where that is a
    failure: in the 803 re-checked proposals the framework never rejected a path that exact
    arithmetic accepts, so a recorded failure is an exact failure. A recorded success that
    cannot be re-checked is not a proven success: the re-checked columns count it as a
    failure (they are lower bounds already, since a transcript stops at the framework's first
    "success"), and `unchecked_successes` says how many such episodes a row holds. So a
    re-checked rate can never exceed the recorded one: the exact check cannot raise a score."""
    rows: dict[int, dict[str, Any]] = {}
    for s in summaries:
        k = s.get("n_obstacles")
        if not isinstance(k, int) or isinstance(k, bool):
            continue
        row = rows.setdefault(k, {"n_obstacles": k, "episodes": 0, "recorded_successes": 0,
                                  "not_recheckable": 0, "unchecked_successes": 0,
                                  "framework_semantics_successes": 0, "exact_successes": 0})
        recorded = _field(s, "framework", "success") is True
        row["episodes"] += 1
        row["recorded_successes"] += recorded
        if not s.get("recheckable"):
            row["not_recheckable"] += 1
            row["unchecked_successes"] += recorded
            continue
        row["framework_semantics_successes"] += \
            _field(s, "framework_semantics", "outcome") == "success"
        row["exact_successes"] += s.get("outcome") == "success"
    return [rows[k] for k in sorted(rows)]


def import_run(name: str, lines: Sequence[Mapping[str, Any]], problems: Mapping[str, Problem],
               problems_hash: str, suite_hash: str, source: str) -> tuple[dict[str, Any],
                                                                        list[dict[str, Any]]]:
    """(run.json document, transcripts) of one framework run (see the module docstring)."""

    meta = RUNS.get(name)
    if meta is None:
        raise TranscriptError(f"unknown framework run {name!r}; known: {', '.join(RUNS)}")
    mine = sorted((ln for ln in lines if ln.get("run") == name),
                  key=lambda ln: (int(ln["n_obstacles"]), int(ln["env"])))
    if not mine:
        raise TranscriptError(f"the reference data holds no episode of {name!r}")
    summaries, transcripts, disagreements = [], [], []
    for line in mine:
        summary, transcript, diffs = import_episode(line, problems)
        transcript["model"] = f"paper:{meta['model']}"
        summaries.append(summary)
        transcripts.append(transcript)
        disagreements += diffs
    config = {
        "model": f"paper:{meta['model']}", "suites": ["paper-random"], "problems": [],
        "trials": 1, "max_feedback": CAP - 1, "hints": meta["hints"], "preset": meta["preset"],
        "free_space_slices": 3, "protocol": "paper", "engine": "exact", "workspace_check": True,
        "temperature": None, "max_tokens": None, "seed": None, "base_url": None, "extra": {},
    }
    manifest = {
        "hintbench_version": "transcribed", "benchmark_version": BENCHMARK_VERSION,
        "git_commit": None, "git_dirty": None, "python": None, "platform": None, "packages": {},
        "suites": {"paper-random": suite_hash}, "problems_hash": problems_hash,
        "template_hash": None, "date": str(mine[0].get("timestamp", ""))[:10],
    }
    doc = run_document(_config(config), manifest, summaries, aggregate(summaries), "complete")
    doc["transcribed"] = {
        "kind": KIND, "framework_run": name, "run_id": meta["run_id"], "label": meta["label"],
        "model_label": mine[0].get("model_label"), "model_sent": mine[0].get("model_sent"),
        "strategy": mine[0].get("strategy"), "source": source,
        "framework_semantics": "closed obstacles and sets, the workspace not checked (the "
                               "framework never checked it), at most 6 evaluations, the first "
                               "new_path of each reply",
        "obstacles_numbered_from": 1, "what_it_is_not": NOT,
        "compared_with": meta["compared_with"], "per_obstacle": per_obstacle(summaries),
        "disagreements": disagreements,
        "episodes_recheckable": sum(1 for s in summaries if s.get("recheckable")),
        "proposals_rechecked": sum(s.get("proposals_stored", 0) for s in summaries),
    }
    return doc, transcripts


def _config(data: dict[str, Any]) -> Any:
    return RunConfig.from_json(data)


def load_jsonl(path: Path) -> list[dict[str, Any]]:
    out = []
    for i, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if raw.strip():
            try:
                out.append(loads_json(raw, f"{path}:{i}"))
            except JsonDepthError as exc:
                raise TranscriptError(str(exc)) from None
            except ValueError as exc:
                raise TranscriptError(f"{path}:{i}: not JSON ({exc})") from None
    return out


def recheck(doc: Mapping[str, Any], transcripts: Mapping[tuple[str, int], Mapping[str, Any]],
            problems: Mapping[str, Problem]) -> str | None:
    """Re-check a transcribed run from its stored paths: None when every verdict, outcome and
    summary follows, else the first difference (the site's "transcribed, re-checked")."""
    for summary in doc.get("episodes") or []:
        pid = summary.get("problem")
        transcript = transcripts.get((pid, 0))
        if not summary.get("recheckable"):
            if summary.get("outcome") != "error":
                return f"{pid}: a not re-checkable episode must count as no measurement"
            continue
        if transcript is None or pid not in problems:
            return f"{pid}: its transcript or problem is missing"
        paths = [exact_path(t["parsed"]) for t in transcript.get("turns") or []]
        loose, strict = recheck_episode(problems[pid], paths)
        for t, lv, sv in zip(transcript["turns"], loose, strict, strict=True):
            if t.get("verdict") != sv.to_json() or t.get("verdict_framework_semantics") != \
                    lv.to_json():
                return f"{pid} proposal {t.get('proposal')}: the stored verdict is not the checker's"
        first = _first_valid(strict)
        want = _summary(pid, summary["n_obstacles"], "success" if first is not None else
                        "failure", first + 1 if first is not None else len(paths),
                        paths[first] if first is not None else None, first)
        for key in ("outcome", "N", "PL", "waypoints", "path_length", "n_proposals"):
            if summary.get(key) != want[key]:
                return f"{pid}: {key} is {summary.get(key)!r}, the re-check gives {want[key]!r}"
    return None


__all__ = ["CAP", "KIND", "NOT", "RUNS", "TranscriptError", "framework_outcome", "import_run",
           "load_jsonl", "one_denominator", "per_obstacle", "recheck", "recheck_episode"]
