"""Finding the runs a site is built from, and earning each one's status in this build.

A path given to `site build --runs` is one of:

* a **recorded run** folder (`cassettes/<run-id>/`: a `run.json` with a `recording` section and
  no `episodes/`);
* a **run directory** (`run.json` plus `episodes/`), from `hintbench run` or `hintbench replay`;
* a folder of either (one level down, sorted by name).

Statuses are earned here, never read from a run's own files:

* `verified`: this build found a pass of this exact run under this exact hintbench in the
  verification cache (`benchmark.verify_cache`, which only `hintbench verify` writes and which
  lives outside any run folder), or ran `verify` itself and it passed. The episode pages come
  from the replay that verification made.
* `failed`: verification failed; the reason is kept and shown, the run is never ranked, and
  `site build` exits non-zero unless `--allow-failed`.
* `local`: a run directory; nothing recorded, so nothing to verify: listed, never ranked.
* `transcribed`: the paper's own stored runs (`hintbench import-paper-runs`), re-checked now
  from their stored paths; shown beside the paper's reported numbers, never ranked.

A file inside a run, `verification.json` included, is a receipt at most. Runs that are not
`complete` are skipped with a warning. A run directory that is a replay of a recorded run also
given is dropped (the recorded run stands for it). No symbolic link inside a run is followed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmark import verify_cache
from benchmark.errors import BadInputError, HintbenchError
from benchmark.jsonio import JsonDepthError, loads_json, read_json_file
from benchmark.paper.transcripts import recheck
from benchmark.problems.suites import load_suite
from benchmark.recording.pools import run_providers, two_at_a_time, worker_pool
from benchmark.sealing import run_hash
from benchmark.verify import verify_run

__all__ = ["RunSource", "find_run_paths", "collect_runs"]

DEFAULT_RUNS = Path("cassettes")
DEFAULT_TRANSCRIBED = Path("transcribed")  # the paper's own runs, imported (import-paper-runs)

Log = Callable[[str], None]


@dataclass(frozen=True)
class RunSource:
    kind: str  # "recorded" | "local" | "transcribed"
    path: Path  # the recorded folder or the run directory, as given
    doc: dict[str, Any]  # its run.json
    status: str  # "verified" | "failed" | "local" | "transcribed"
    run_dir: Path | None  # run.json + episodes/ (the verified replay, for a recorded run)
    run_hash: str | None = None  # recorded runs: the hash of their files now
    failure: str | None = None  # why verification failed

    @property
    def shown_path(self) -> str:
        """The run's place as a reader's checkout has it (never this machine's own path):
        `cassettes/<run-id>` for a recorded run, `runs/<name>` for a run directory."""
        folder = {"recorded": "cassettes", "transcribed": "transcribed"}.get(self.kind, "runs")
        return f"{folder}/{self.path.name}"


def _read(path: Path) -> dict[str, Any]:
    run_json = path / "run.json"
    if run_json.is_symlink():
        raise BadInputError(f"{run_json} is a symbolic link; a run holds regular files only")
    data = read_json_file(run_json)
    if not isinstance(data, dict) or data.get("kind") != "hintbench-run":
        raise BadInputError(f"{run_json} is not a hintbench run")
    return data


def _is_recorded(path: Path, doc: dict[str, Any]) -> bool:
    return "recording" in doc and not (path / "episodes").is_dir()


def find_run_paths(paths: Sequence[Path] | None) -> list[Path]:
    """Every run folder named by `paths` (default: every run under cassettes/ and under
    transcribed/), in order."""
    if not paths:
        return [d for folder in (DEFAULT_RUNS, DEFAULT_TRANSCRIBED) if folder.is_dir()
                for d in sorted(folder.iterdir())
                if not d.is_symlink() and (d / "run.json").is_file()]
    found: list[Path] = []
    for p in paths:
        if (p / "run.json").is_file():
            found.append(p)
        elif p.is_dir():
            children = sorted(d for d in p.iterdir()
                              if not d.is_symlink() and (d / "run.json").is_file())
            if not children:
                raise BadInputError(f"{p} holds no run (no run.json in it or one level down)")
            found.extend(children)
        else:
            raise BadInputError(f"--runs {p}: not a run, a run directory or a folder of them")
    unique: dict[Path, Path] = {}
    for p in found:
        unique.setdefault(p.resolve(), p)
    return list(unique.values())


def recheck_transcribed(path: Path, doc: dict[str, Any]) -> str | None:
    """Re-check a transcribed run (`benchmark.paper.transcripts.recheck`) from its stored
    paths against the shipped problems: None when it holds, else the first difference."""

    transcripts = {}
    for e in doc.get("episodes") or []:
        pid, trial = e.get("problem"), e.get("trial")
        p = path / "episodes" / str(pid) / f"trial-{trial}.json"
        if p.is_file() and not p.is_symlink():
            try:
                transcripts[(pid, trial)] = loads_json(p.read_text(encoding="utf-8"), p.name)
            except JsonDepthError as exc:
                return f"{exc} (episode {pid})"
            except ValueError:
                return f"{p.name} of {pid} is not JSON"
    try:
        return recheck(doc, transcripts, {p.id: p for p in load_suite("paper-random")})
    except (KeyError, TypeError, ValueError, HintbenchError) as exc:
        return f"the run is malformed ({type(exc).__name__}: {exc})"


def _recheck_once(path: Path, doc: dict[str, Any]) -> str | None:
    """`recheck_transcribed`, unless the cache holds a pass of exactly these files under
    exactly this hintbench; a pass is stored."""
    key = verify_cache.recheck_key(path)
    if verify_cache.rechecked(path, key):
        return None
    failure = recheck_transcribed(path, doc)
    if failure is None:
        verify_cache.store_recheck(path, key)
    return failure


def collect_runs(paths: Sequence[Path] | None, *, jobs: int = 1, log: Log = lambda _m: None
                 ) -> list[RunSource]:
    """Classify, verify (when the cache has no pass) and return the runs, in the order found."""
    return _collect(find_run_paths(paths), jobs, log)


def _verify_missing(docs: dict[Path, dict[str, Any]], jobs: int, log: Log
                    ) -> tuple[dict[Path, str], dict[Path, tuple[Path, str]]]:
    """Verify the complete recorded runs the verification cache cannot vouch for, before any is
    classified. Returns the failures, and (the verified replay's run directory, the run hash)
    of every other complete recorded run, by path. With several workers two runs are verified
    at once, as `hintbench verify` does: one run's checks in this process overlap the other's
    episodes in the pool. A failure fails only its own run (the site shows it as failed)."""

    todo: list[Path] = []
    passed: dict[Path, tuple[Path, str]] = {}
    for path, doc in docs.items():
        if doc.get("status") == "complete" and doc.get("results") and "transcribed" not in doc \
                and _is_recorded(path, doc):
            entry = verify_cache.lookup(path, doc)  # its key holds the run hash: these files
            if entry is None or not isinstance(entry.record.get("run_hash"), str):
                todo.append(path)
            else:
                passed[path] = (entry.replay_dir, entry.record["run_hash"])

    def one(path: Path) -> dict[str, Any] | str:
        log(f"verifying {path} (not verified by this hintbench yet)")
        try:
            return verify_run(path, jobs=jobs)  # it says where the cache keeps the replay
        except HintbenchError as exc:
            return str(exc)

    results: list[dict[str, Any] | str] = []
    if todo:  # in a warm build the cache vouches for every run, and no worker starts
        with worker_pool(jobs, run_providers(todo)):  # one pool for every run verified
            results = [one(path) for path in todo] if jobs <= 1 or len(todo) == 1 \
                else list(two_at_a_time(one, todo))
    failures = {}
    for path, result in zip(todo, results, strict=True):
        if isinstance(result, str):
            failures[path] = result
        else:
            passed[path] = (Path(result["replay_dir"]), result["run_hash"])
    return failures, passed


def _collect(paths: Sequence[Path], jobs: int, log: Log) -> list[RunSource]:
    sources: list[RunSource] = []
    docs = {path: _read(path) for path in paths}  # every run.json is read once
    failures, entries = _verify_missing(docs, jobs, log)
    for path, doc in docs.items():
        if doc.get("status") != "complete" or not doc.get("results"):
            log(f"skipping {path}: the run is not complete")
            continue
        if "transcribed" in doc:
            failure = _recheck_once(path, doc)
            if failure:
                log(f"warning: {path} failed its re-check, so it is shown as failed: {failure}")
            sources.append(RunSource("transcribed", path, doc,
                                     "failed" if failure else "transcribed", path, None, failure))
        elif _is_recorded(path, doc):
            # `_verify_missing` decided every complete recorded run: passed or failed.
            run_dir: Path | None
            if path in entries:
                status, failure = "verified", None
                run_dir, hashed = entries[path]
            else:
                status, run_dir, failure = "failed", None, failures[path]
                hashed = run_hash(path)
            if failure:
                log(f"warning: {path} failed verification, so it is shown as failed and never "
                    f"ranked: {failure}")
            sources.append(RunSource("recorded", path, doc, status, run_dir, hashed, failure))
        else:
            if not (path / "episodes").is_dir() or (path / "episodes").is_symlink():
                raise BadInputError(f"{path} has a run.json but no episodes/: not a run directory")
            sources.append(RunSource("local", path, doc, "local", path))
    recorded = {s.path.resolve() for s in sources if s.kind == "recorded"}
    kept = []
    for s in sources:
        origin = s.doc.get("replayed_from")
        if s.kind == "local" and origin and Path(origin).resolve() in recorded:
            log(f"skipping {s.path}: a replay of {origin}, which is built from its recording")
            continue
        kept.append(s)
    return kept
