"""Run directories: `DIR/run.json` and `DIR/episodes/<problem-id>/trial-<k>.json`.

Every file is written atomically. An existing DIR is refused unless `resume` (finished
episodes are kept and skipped; `error` episodes are tried again) or `force` (start afresh).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmark.errors import BadInputError
from benchmark.fileio import write_text_atomic
from benchmark.jsonio import loads_json, read_json_file
from benchmark.problems.model import SUITES, Problem
from benchmark.problems.suites import load_suite, resolve_problem
from benchmark.runs.config import RunConfig
from benchmark.runs.manifest import build_manifest
from benchmark.runs.metrics import aggregate
from benchmark.text import clip

RUN_SCHEMA_VERSION = 1


def select_problems(config: RunConfig) -> list[Problem]:
    """The run's problems: its suites in order, then the extra problems, without repeats."""
    chosen: dict[str, Problem] = {}

    def add(p: Problem, ref: str) -> None:
        old = chosen.get(p.id)
        if old is not None and old.geometry_hash() != p.geometry_hash():
            raise BadInputError(f"{ref}: problem id {p.id!r} is already taken by another problem "
                                "in this run; give the file its own id")
        chosen.setdefault(p.id, p)

    for suite in config.suites:
        for p in load_suite(suite):
            add(p, suite)
    for ref in config.problems:
        add(resolve_problem(ref), ref)
    if not chosen:
        raise BadInputError("nothing to run: give --suite S and/or --problem ID")
    return list(chosen.values())


def episode_path(run_dir: Path, problem_id: str, trial: int) -> Path:
    return run_dir / "episodes" / problem_id / f"trial-{trial}.json"


def dumps(data: Any) -> str:
    return json.dumps(data, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def read_json(path: Path) -> Any:
    """A JSON file's document; a failure (nesting too deep included) is one BadInputError."""
    return read_json_file(path)


@dataclass
class RunDir:
    path: Path

    @property
    def run_json(self) -> Path:
        return self.path / "run.json"

    def prepare(self, config: RunConfig, *, resume: bool, force: bool) -> None:
        """Create the folder, or check that resuming it keeps the same configuration."""
        if self.path.exists() and any(self.path.iterdir()):
            if force:
                if self.run_json.exists() or (self.path / "episodes").exists():
                    shutil.rmtree(self.path / "episodes", ignore_errors=True)
                    self.run_json.unlink(missing_ok=True)
                else:
                    raise BadInputError(f"{self.path} is not a run directory; refusing to clear it")
            elif resume:
                if not self.run_json.exists():
                    raise BadInputError(f"{self.path} has no run.json to resume")
                old = RunConfig.from_json(read_json(self.run_json)["config"])
                if old != config:
                    raise BadInputError(
                        f"{self.path} was started with a different configuration; "
                        "use the same flags to --resume, or --force to start afresh"
                    )
            else:
                raise BadInputError(
                    f"{self.path} already exists; use --resume to continue it or --force "
                    "to replace it"
                )
        self.path.mkdir(parents=True, exist_ok=True)

    def finished(self, problem_id: str, trial: int) -> dict[str, Any] | None:
        """The stored summary of a finished (success/failure) episode, or None."""
        p = episode_path(self.path, problem_id, trial)
        if not p.exists():
            return None
        try:
            data = loads_json(p.read_text(encoding="utf-8"), p)
        except (OSError, ValueError, BadInputError):
            return None
        if data.get("outcome") in ("success", "failure"):
            return data["summary"]
        return None

    def write_episode(self, transcript: dict[str, Any]) -> None:
        write_text_atomic(episode_path(self.path, transcript["problem"], transcript["trial"]),
                          dumps(transcript))

    def write_run(self, doc: dict[str, Any]) -> None:
        write_text_atomic(self.run_json, dumps(doc))


def run_document(config: RunConfig, manifest: dict[str, Any], summaries: list[dict[str, Any]],
                 results: dict[str, Any] | None, status: str) -> dict[str, Any]:
    return {
        "schema_version": RUN_SCHEMA_VERSION,
        "kind": "hintbench-run",
        "status": status,
        "config": config.to_json(),
        "manifest": manifest,
        "episodes": summaries,
        "results": results,
    }


def execute_run(
    config: RunConfig,
    run_dir: Path,
    run_episode: Callable[[Problem, int], dict[str, Any]],
    *,
    resume: bool = False,
    force: bool = False,
    progress: Callable[[Iterable[tuple[Problem, int]], int], Iterable[tuple[Problem, int]]]
    | None = None,
) -> dict[str, Any]:
    """Run every (problem, trial) episode, writing transcripts as they finish, then run.json."""

    problems = select_problems(config)
    rd = RunDir(run_dir)
    rd.prepare(config, resume=resume, force=force)
    suites = tuple(dict.fromkeys([*config.suites, *(p.suite for p in problems
                                                   if p.suite in SUITES)]))
    manifest = build_manifest(problems, suites, config.answer_format)
    rd.write_run(run_document(config, manifest, [], None, "incomplete"))
    jobs = [(p, t) for p in problems for t in range(config.trials_for(p.suite))]
    summaries: dict[tuple[str, int], dict[str, Any]] = {}
    todo = []
    for p, t in jobs:
        done = rd.finished(p.id, t) if resume else None
        if done is not None:
            summaries[(p.id, t)] = done
        else:
            todo.append((p, t))
    iterator = progress(todo, len(todo)) if progress else todo
    for p, t in iterator:
        transcript = run_episode(p, t)
        rd.write_episode(transcript)
        summaries[(p.id, t)] = transcript["summary"]
    ordered = [summaries[(p.id, t)] for p, t in jobs]
    if all(e["outcome"] == "error" for e in ordered):
        # Nothing was measured: the run stays incomplete, and --resume tries every episode again.
        doc = run_document(config, manifest, ordered, None, "incomplete")
        rd.write_run(doc)
        return doc
    doc = run_document(config, manifest, ordered, aggregate(ordered), "complete")
    rd.write_run(doc)
    return doc


def all_errors(doc: dict[str, Any]) -> bool:
    """True for a run whose every episode ended in a provider error (nothing was measured)."""
    episodes = doc.get("episodes") or []
    return bool(episodes) and all(e.get("outcome") == "error" for e in episodes)


def first_error(run_dir: Path, doc: dict[str, Any]) -> str:
    """The provider error of the run's first episode, from its transcript, for a message."""
    first = (doc.get("episodes") or [{}])[0]
    try:
        error = read_json(episode_path(run_dir, first["problem"], first["trial"])).get("error")
    except (BadInputError, KeyError, AttributeError):
        error = None
    return clip(error or "unknown", 300)
