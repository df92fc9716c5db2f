"""`hintbench replay`: the same loop against the cassettes, offline, with no key.

Every prompt and image is re-rendered, every path re-checked and every score recomputed; the
results must equal the recorded ones exactly, and what run.json claims beside them must follow
from the run itself (`check_claims`). A malformed run.json from anyone is a one-line refusal.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmark.errors import BadInputError, ReplayMismatch
from benchmark.limits import MAX_FILE_BYTES, RUN_ID
from benchmark.problems.model import SUITES, Problem
from benchmark.problems.suites import suite_hash
from benchmark.providers.registry import require_sdk, split_name
from benchmark.recording.episode import episode_payloads, replay_job
from benchmark.recording.pools import run_in_workers
from benchmark.recording.versions import check_versions
from benchmark.runs.config import PRESETS, RunConfig, parse_hints
from benchmark.runs.episodes import Job, run_jobs, run_problems
from benchmark.runs.manifest import problems_hash
from benchmark.runs.metrics import aggregate
from benchmark.runs.rundir import RunDir, read_json, run_document
from benchmark.text import clip, safe_text


def unfinished_note(folder: Path) -> str | None:
    """Why a recorded run is not ready to replay (status not complete), or None when it is (or
    when run.json cannot be read: the replay then says what is wrong with it)."""
    path = folder / "run.json"
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            return None
        doc = json.loads(path.read_text(encoding="utf-8"))
        status, episodes = doc["status"], doc["episodes"]
        if status == "complete":
            return None
        total = len(run_jobs(folder, doc))
    except Exception:  # noqa: BLE001 - a malformed run.json is the replay's to explain
        return None
    errors = sum(1 for e in episodes if isinstance(e, dict) and e.get("outcome") == "error")
    what = f"{len(episodes)} of {total} episodes recorded"
    if errors:
        what += f", {errors} ended in a provider error"
    return (f"an unfinished recording ({what}); continue it with the same `hintbench record` "
            "command and --resume")


def replay_run(folder: Path, *, out: Path | None, jobs: int = 1,
               progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Replay a recorded run offline; raise ReplayMismatch unless it reproduces exactly.

    A recorded run may come from anyone: a malformed run.json is a one-line refusal.
    """
    try:
        return _replay_run(folder, out=out, jobs=jobs, progress=progress)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ReplayMismatch(f"{folder.name}: run.json is malformed ({type(exc).__name__}: "
                             f"{exc})") from None


def check_claims(folder: Path, doc: dict[str, Any], config: RunConfig,
                 problems: list[Problem]) -> None:
    """What run.json states beside the episodes must follow from the run itself."""
    name = safe_text(folder.name)
    run_id = doc["recording"].get("run_id")
    if run_id != folder.name or not RUN_ID.match(folder.name):
        raise ReplayMismatch(f"{name}: recording.run_id {clip(run_id, quote=True)} is not the "
                             "run folder's name: a run is published under the id it was "
                             "recorded as, in cassettes/<run-id>/")
    expected = parse_hints(",".join(config.hints))[0] if config.hints else "none"
    if config.preset != expected or (config.preset in PRESETS
                                      and PRESETS[config.preset] != config.hints):
        raise ReplayMismatch(f"{name}: config.preset {config.preset!r} does not name its hints "
                             f"{list(config.hints)}")
    if doc["recording"]["model_sent"] != split_name(config.model)[1]:
        raise ReplayMismatch(f"{name}: recording.model_sent differs from config.model")
    m = doc["manifest"]
    if m.get("problems_hash") != problems_hash(problems):
        raise ReplayMismatch(f"{name}: manifest.problems_hash is not the hash of the run's problems")
    for suite, digest in (m.get("suites") or {}).items():
        if suite in SUITES and digest != suite_hash(suite):
            raise ReplayMismatch(f"{name}: manifest.suites.{suite} is not the shipped suite's hash "
                                 "(recorded with other problem files)")


def _replay_run(folder: Path, *, out: Path | None, jobs: int,
                progress: Callable[[int, int], None] | None) -> dict[str, Any]:
    run_json = folder / "run.json"
    if not run_json.is_file():
        raise BadInputError(f"{folder} is not a recorded run (no run.json)")
    doc = read_json(run_json)
    if isinstance(doc, dict) and doc.get("kind") == "hintbench-run" and "recording" not in doc:
        raise BadInputError(f"{folder} is a run directory written by `hintbench run` (or a "
                            "replay), not a recorded run: only runs made with `hintbench "
                            "record` can be replayed")
    if not isinstance(doc, dict) or doc.get("kind") != "hintbench-run" \
            or not isinstance(doc.get("recording"), dict):
        raise BadInputError(f"{run_json} is not a recorded hintbench run")
    if doc.get("status") != "complete":
        raise BadInputError(f"{folder}: {unfinished_note(folder) or 'an unfinished recording'}")
    check_versions(doc, folder)
    config = RunConfig.from_json(doc["config"])
    require_sdk(split_name(config.model)[0])  # a missing extra is named before anything runs
    rec = doc["recording"]
    problems = run_problems(config, folder, rec.get("problem_files", {}))
    by_id = {p.id: p for p in problems}
    jobs_list = [Job(p.id, t) for p in problems for t in range(config.trials_for(p.suite))]
    check_claims(folder, doc, config, problems)
    listed = [(e["problem"], e["trial"]) for e in doc["episodes"]]
    made = [(j.problem_id, j.trial) for j in jobs_list]
    if sorted(listed) != sorted(made):
        raise ReplayMismatch(f"{folder.name}: {_episode_list_difference(listed, made)}")
    if out is not None:
        RunDir(out).prepare(config, resume=False, force=True)
    payloads = episode_payloads(config, jobs_list, by_id, set(rec.get("problem_files", {}).values()),
                         folder, out, rec["base_url"], rec["retry_policy"])
    replayed: dict[tuple[str, int], dict[str, Any]] = {}
    mismatches: dict[tuple[str, int], str] = {}
    unplayed: dict[tuple[str, int], str] = {}
    models_seen: set[str] = set()
    done = 0

    def on_done(payload: dict[str, Any], result: dict[str, Any]) -> None:
        nonlocal done
        key = (payload["problem_id"], payload["trial"])
        if "mismatch" in result:
            mismatches[key] = result["mismatch"]
        else:
            replayed[key] = result["summary"]
            models_seen.update(result.get("models_reported", []))
            if result.get("unplayed"):
                unplayed[key] = result["unplayed"]
        done += 1
        if progress:
            progress(done, len(payloads))

    run_in_workers(replay_job, payloads, jobs, None, on_done)
    recorded = {(e["problem"], e["trial"]): e for e in doc["episodes"]}
    for j in jobs_list:  # the first difference in the run's own episode order
        key = (j.problem_id, j.trial)
        if key in mismatches:
            raise ReplayMismatch(f"{folder.name}: {mismatches[key]}")
        if replayed.get(key) != recorded.get(key):
            extra = f" ({unplayed[key]})" if key in unplayed else ""
            raise ReplayMismatch(
                f"{folder.name}: episode {safe_text(j.problem_id)} trial {j.trial} replays to "
                f"{_brief(replayed.get(key))} but run.json records {_brief(recorded.get(key))}"
                f"{_differing_fields(replayed.get(key), recorded.get(key))}{extra}")
        if key in unplayed:
            raise ReplayMismatch(f"{folder.name}: {unplayed[key]}")
    ordered = [replayed[(j.problem_id, j.trial)] for j in jobs_list]
    results = aggregate(ordered)
    if results != doc["results"]:
        raise ReplayMismatch(f"{folder.name}: the replayed results differ from run.json's")
    if sorted(models_seen) != sorted(rec.get("models_reported", [])):
        raise ReplayMismatch(f"{folder.name}: recording.models_reported "
                             f"{rec.get('models_reported')} is not what the responses report "
                             f"({sorted(models_seen)})")
    new_doc = run_document(config, doc["manifest"], ordered, results, "complete")
    new_doc["recording"] = rec
    new_doc["replayed_from"] = str(folder)
    if out is not None:
        RunDir(out).write_run(new_doc)
    return new_doc


def _episode_list_difference(listed: list[tuple[str, int]], made: list[tuple[str, int]]) -> str:
    """Name the first episode run.json lists wrongly: extra, missing or repeated."""
    extra = [e for e in listed if e not in set(made)]
    missing = [e for e in made if e not in set(listed)]
    repeated = sorted({e for e in listed if listed.count(e) > 1})

    def name(e: tuple[str, int]) -> str:
        return f"episode {clip(e[0], quote=True)} trial {clip(e[1])}"

    parts = []
    if extra:
        parts.append(f"run.json lists {name(extra[0])}, which the configuration does not make"
                     + (f" (and {len(extra) - 1} more)" if len(extra) > 1 else ""))
    if missing:
        parts.append(f"it lacks {name(missing[0])}"
                     + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
    if repeated:
        parts.append(f"it lists {name(repeated[0])} more than once")
    return "; ".join(parts) or "its episode list does not follow from the configuration"


def _differing_fields(replayed: dict[str, Any] | None, recorded: dict[str, Any] | None) -> str:
    """"; <field> differs (replayed ..., recorded ...)" for the fields the brief does not show."""
    if not isinstance(replayed, dict) or not isinstance(recorded, dict):
        return ""
    keys = sorted(k for k in set(replayed) | set(recorded) if replayed.get(k) != recorded.get(k))
    return "".join(f"; {clip(k)} differs (replayed {clip(replayed.get(k), 60)}, recorded "
                   f"{clip(recorded.get(k), 60)})" for k in keys[:3])


def _brief(summary: dict[str, Any] | None) -> str:
    if summary is None:
        return "nothing"
    return (f"{summary['outcome']} (N={summary['N']}, PL={summary['PL']}, "
            f"{summary['n_proposals']} proposals)")

