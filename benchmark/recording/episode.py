"""One episode inside a worker: recorded against a live server, or replayed from its cassette.

The parent sends each episode as plain data (`episode_payloads`: it pickles under spawn);
`record_job` and `replay_job` run the pure loop (`benchmark.loop.run_episode`) with the model
behind a cassette, and return the episode's summary, or, for a replay whose request differs
from the recorded one, a mismatch that names the turn and what differs.
"""

from __future__ import annotations

import difflib
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vcr.errors import CannotOverwriteExistingCassetteException

from benchmark.cassettes import (
    IMAGE_REF,
    RecordingHooks,
    canonical_request_body,
    cassette_path,
    cassette_refs,
    read_gz,
    use_cassette,
)
from benchmark.geometry.numbers import loads_exact
from benchmark.loop import run_episode
from benchmark.problems.io import dump_problem, problem_from_dict
from benchmark.problems.model import Problem
from benchmark.problems.suites import get_problem
from benchmark.providers.registry import make_http_model
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.pools import MaxCallsReached, spend_call
from benchmark.runs.config import RunConfig
from benchmark.runs.episodes import Job
from benchmark.runs.rundir import RunDir
from benchmark.secrets import secret_in_file_text
from benchmark.text import clip, safe_text


def _problem(payload: dict[str, Any]) -> Problem:
    if payload.get("problem_text"):
        return problem_from_dict(loads_exact(payload["problem_text"]), payload["problem_id"])
    return get_problem(payload["problem_id"])


def _episode(payload: dict[str, Any], record: bool) -> dict[str, Any]:
    """Record or replay one episode inside this process; returns its transcript or a mismatch."""
    config = RunConfig.from_json(payload["config"])
    problem = _problem(payload)
    trial = payload["trial"]
    path = cassette_path(Path(payload["run_folder"]), problem.id, trial)
    model = make_http_model(config.model, base_url=payload["base_url"],
                            policy=RetryPolicy.from_json(payload["policy"]), replay=not record,
                            call_budget=spend_call if record else None,
                            key_env=payload.get("key_env"))
    if record and payload.get("show_retries"):
        model.on_retry = _retry_reporter(problem.id, trial)
    with use_cassette(path, record=record) as cass:
        if record:
            model.hooks = RecordingHooks(cass, model)
        try:
            episode = run_episode(problem, config, model, trial)
        except CannotOverwriteExistingCassetteException:
            return {"mismatch": _explain_mismatch(cass, model, problem.id, trial)}
        unplayed = None
        if not record and not cass.all_played:
            unplayed = (f"episode {problem.id} trial {trial}: the replay made "
                        f"{cass.play_count} request(s) but the cassette holds {len(cass)}")
    transcript = episode.transcript
    if payload.get("out_dir"):
        RunDir(Path(payload["out_dir"])).write_episode(transcript)
    reported = sorted({t.get("model_reported") for t in transcript["turns"]
                       if t.get("model_reported")})
    result: dict[str, Any] = {"summary": episode.summary, "models_reported": reported,
                              "unplayed": unplayed}
    if record:
        failure = model.last_failure
        if episode.summary["outcome"] == "error" and failure and failure[0] == "connection":
            result["lost"] = failure[1]  # the server is gone: the recorder stops the run
        secret = _secret_in_cassette(path)
        if secret is not None:
            result["secret"] = secret
    return result


def _retry_reporter(problem_id: str, trial: int) -> Callable[[int, int, str, float], None]:
    """Print each retry as it happens (the worker shares the command's stderr)."""

    def report(retry: int, retries: int, reason: str, wait_s: float) -> None:
        print(f"  retry {retry} of {retries} for {safe_text(problem_id)} trial {trial}: "
              f"{clip(reason, 120)}; waiting {wait_s:.1f} s", file=sys.stderr, flush=True)

    return report


def _secret_in_cassette(path: Path) -> dict[str, str] | None:
    """The first exchange of a just-recorded cassette that holds what looks like a key (the
    scan `verify` will make), as {"file", "what", "match"}; None when there is none. Known key
    values were redacted before anything was stored; this finds key-shaped text the server
    itself sent."""
    store = path.parent.parent / "interactions"
    for ref in cassette_refs(path):
        blob = store / f"{ref}.json.gz"
        found = secret_in_file_text(blob.name, read_gz(blob).decode("latin-1"))
        if found is not None:
            what, match = found
            return {"file": f"interactions/{blob.name}", "what": what, "match": match[:12]}
    return None


def _explain_mismatch(cass: Any, model: Any, problem_id: str, trial: int) -> str:
    """Name the turn and say whether only an image differs ("image drift") or the request."""
    turn = model.calls
    where = f"episode {safe_text(problem_id)} trial {trial}, turn {turn}"
    index = cass.play_count
    if index >= len(cass.data):
        return f"{where}: the replay made more requests than the cassette holds"
    stored = cass.data[index][0]
    fresh_url = model.endpoint_url() if hasattr(model, "endpoint_url") else None
    if fresh_url is not None and _without_query(stored.uri) != _without_query(fresh_url):
        return (f"request mismatch: {where}: the replay posts to {clip(fresh_url)} but the "
                f"recorded request went to {clip(stored.uri)} (recording.base_url or the model "
                "id was changed)")
    recorded = (stored.body or b"").decode("utf-8")
    fresh_body = getattr(model, "last_body", None)
    fresh = (canonical_request_body(json.dumps(fresh_body)) or b"").decode("utf-8") \
        if fresh_body is not None else ""

    def no_images(text: str) -> str:
        return re.sub(re.escape(IMAGE_REF) + r"[0-9a-f]{64}", IMAGE_REF + "*", text)

    if fresh and fresh != recorded and no_images(fresh) == no_images(recorded):
        return (f"image drift: {where}: the freshly drawn image's pixels differ from the recorded "
                "ones (a different Pillow or a changed rasteriser)")
    diff = "\n".join(safe_text(line) for line in difflib.unified_diff(
        _pretty(recorded).splitlines(), _pretty(fresh).splitlines(), "recorded request",
        "replayed request", lineterm="", n=1))
    if len(diff) > 4000:
        diff = diff[:4000] + "\n..."
    return f"request mismatch: {where}: the replayed request differs from the recorded one\n{diff}"


def _without_query(url: str) -> str:
    return url.split("?", 1)[0]


def _pretty(text: str) -> str:
    try:
        return json.dumps(json.loads(text), indent=1, sort_keys=True)
    except ValueError:
        return text


def record_job(payload: dict[str, Any]) -> dict[str, Any]:
    try:
        return _episode(payload, record=True)
    except MaxCallsReached:
        return {"stopped": True}


def replay_job(payload: dict[str, Any]) -> dict[str, Any]:
    return _episode(payload, record=False)


def episode_payloads(config: RunConfig, jobs: list[Job], by_id: dict[str, Problem],
                     stored_ids: set[str], folder: Path, out: Path | None, base_url: str,
                     policy: dict[str, Any], key_env: str | None = None,
                     show_retries: bool = False) -> list[dict[str, Any]]:
    """What a worker process needs for each episode (plain data, so it pickles under spawn);
    problems stored in the run travel as text, shipped ones by id."""
    return [{"config": config.to_json(), "problem_id": j.problem_id, "trial": j.trial,
             "problem_text": dump_problem(by_id[j.problem_id]) if j.problem_id in stored_ids
             else None,
             "run_folder": str(folder), "out_dir": str(out) if out else None,
             "base_url": base_url, "policy": policy, "key_env": key_env,
             "show_retries": show_retries} for j in jobs]
