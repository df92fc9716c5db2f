"""Recording runs as cassettes and replaying them offline (the shell around the pure loop).

`record_run` runs the loop against a live OpenAI-compatible server with vcrpy recording every
exchange, one cassette per episode; `replay_run` runs the very same loop against the cassettes
with no network and no key, re-rendering every prompt and image, re-checking every path and
re-scoring, and insists that the results equal the recorded ones.

vcrpy patches the process, not the thread, so episodes run in worker *processes* (`jobs`), and
the parent merges their summaries in the run's fixed episode order.
"""

from __future__ import annotations

import contextlib
import difflib
import json
import multiprocessing as mp
import os
import re
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmark import BENCHMARK_VERSION, __version__
from benchmark.errors import BadInputError, CheckFailedError
from benchmark.problems.io import dump_problem, load_problem
from benchmark.problems.model import SUITES, Problem
from benchmark.problems.suites import get_problem
from benchmark.providers.retry import RetryPolicy
from benchmark.runs.config import RunConfig
from benchmark.runs.rundir import RunDir, dumps, read_json, run_document, select_problems
from benchmark.text import clip, safe_text

RUN_ID = re.compile(r"^[a-z0-9][a-z0-9._-]{0,99}$")


class ReplayMismatch(CheckFailedError):
    """A replay that does not reproduce its recording (exit code 1)."""


class MaxCallsReached(Exception):
    """The --max-calls budget is spent; the current episode is abandoned, to be resumed."""


@dataclass(frozen=True)
class Job:
    problem_id: str
    trial: int


def provider_model(config: RunConfig) -> str:
    """The MODEL part of an HTTP provider's name (the id sent exactly as given)."""
    from benchmark.providers.registry import HTTP_PROVIDERS, require_sdk, split_name

    provider, model = split_name(config.model)
    if provider not in HTTP_PROVIDERS:
        raise BadInputError(
            f"cannot record {config.model!r}: recording needs an HTTP provider, e.g. "
            "openai:MODEL (with --base-url for a local server or `hintbench serve-baseline`)"
        )
    require_sdk(provider)
    return model


# --- worker side -------------------------------------------------------------------------------
_budget: Any = None  # a multiprocessing.Value shared by the workers (None: unlimited)
_max_calls: int | None = None


def _init_worker(budget: Any, max_calls: int | None, parent_pid: int | None = None,
                 forked_from: tuple[dict[str, str], str] | None = None) -> None:
    """Set up a worker. `forked_from` (the command's environment and working directory when
    the pool was made) is given to a worker forked by the pool's fork server, which holds
    whatever they were when the server started, not what a spawned worker would inherit."""
    global _budget, _max_calls
    _budget, _max_calls = budget, max_calls
    if forked_from is not None:
        env, cwd = forked_from
        os.environ.clear()
        os.environ.update(env)
        os.chdir(cwd)
    if parent_pid is not None:
        threading.Thread(target=_exit_with_parent, args=(parent_pid, forked_from is None),
                         daemon=True, name="hintbench-parent-watch").start()


def _exit_with_parent(parent_pid: int, direct: bool = True) -> None:
    """A worker must not outlive the command: after a `kill -9` of the parent it would go on
    recording (and spending a paid provider's calls), then wait forever for work. When the
    parent is gone the worker is re-parented, so its parent pid changes: exit at once.

    A worker of a fork server (`direct` False) is the server's child. The server exits when the
    command does (multiprocessing closes its pipe), which re-parents the worker in turn; the
    command's own pid is watched as well, for a command gone before the worker started."""
    expected = parent_pid if direct else os.getppid()  # the server, for a forked worker
    while True:
        if os.getppid() != expected or not (direct or _pid_exists(parent_pid)):
            os._exit(70)
        time.sleep(0.2)


def _pid_exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a process of another user holds the pid: not ours, but there
        return True
    return True


def _spend_call() -> None:
    if _budget is None or _max_calls is None:
        return
    with _budget.get_lock():
        if _budget.value >= _max_calls:
            raise MaxCallsReached()
        _budget.value += 1


def _problem(payload: dict[str, Any]) -> Problem:
    from benchmark.geometry.numbers import loads_exact
    from benchmark.problems.io import problem_from_dict

    if payload.get("problem_text"):
        return problem_from_dict(loads_exact(payload["problem_text"]), payload["problem_id"])
    return get_problem(payload["problem_id"])


def _episode(payload: dict[str, Any], record: bool) -> dict[str, Any]:
    """Record or replay one episode inside this process; returns its transcript or a mismatch."""
    from vcr.errors import CannotOverwriteExistingCassetteException

    from benchmark.cassettes import RecordingHooks, cassette_path, use_cassette
    from benchmark.loop import run_episode
    from benchmark.providers.registry import make_http_model

    config = RunConfig.from_json(payload["config"])
    problem = _problem(payload)
    trial = payload["trial"]
    path = cassette_path(Path(payload["run_folder"]), problem.id, trial)
    model = make_http_model(config.model, base_url=payload["base_url"],
                            policy=RetryPolicy.from_json(payload["policy"]), replay=not record,
                            call_budget=_spend_call if record else None,
                            key_env=payload.get("key_env"))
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
    return {"summary": episode.summary, "models_reported": reported, "unplayed": unplayed}


def _explain_mismatch(cass: Any, model: Any, problem_id: str, trial: int) -> str:
    """Name the turn and say whether only an image differs ("image drift") or the request."""
    from benchmark.cassettes import IMAGE_REF, canonical_request_body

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


def _record_job(payload: dict[str, Any]) -> dict[str, Any]:
    try:
        return _episode(payload, record=True)
    except MaxCallsReached:
        return {"stopped": True}


def _replay_job(payload: dict[str, Any]) -> dict[str, Any]:
    return _episode(payload, record=False)


# --- parent side -------------------------------------------------------------------------------
def _payloads(config: RunConfig, jobs: list[Job], by_id: dict[str, Problem],
              stored_ids: set[str], folder: Path, out: Path | None, base_url: str,
              policy: dict[str, Any], key_env: str | None = None) -> list[dict[str, Any]]:
    """What a worker process needs for each episode (plain data, so it pickles under spawn);
    problems stored in the run travel as text, shipped ones by id."""
    return [{"config": config.to_json(), "problem_id": j.problem_id, "trial": j.trial,
             "problem_text": dump_problem(by_id[j.problem_id]) if j.problem_id in stored_ids
             else None,
             "run_folder": str(folder), "out_dir": str(out) if out else None,
             "base_url": base_url, "policy": policy, "key_env": key_env} for j in jobs]


_shared_pool: ProcessPoolExecutor | None = None

# What every replayed episode imports, for the workers to have before their first: the loop and
# the cassettes, and what they import only when first used (the exact checker with numpy, the
# map renderer with Pillow, vcrpy's stubs, which it imports as each cassette opens, and
# httpcore2, which the SDK's transport loads). Imported by the fork server, once, these cost a
# worker nothing; the lazy ones alone were 0.17-0.26 s of CPU in each worker (measured
# 2026-12-15). A module that is not installed is skipped. A test pins the list.
EPISODE_MODULES = ("benchmark.loop", "benchmark.cassettes", "benchmark.recording",
                   "benchmark.checker.exact", "benchmark.hints.image", "benchmark.runs.metrics",
                   "benchmark.providers.registry", "vcr.cassette", "vcr.stubs.httpx_stubs",
                   "vcr.stubs.requests_stubs", "vcr.stubs.urllib3_stubs", "httpcore2")


def _warm_worker(modules: tuple[str, ...]) -> None:
    """Import what the episodes will need (the SDK is most of a worker's start-up)."""
    import importlib

    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError:  # a missing SDK is reported by the run that needs it
            pass


def run_providers(folders: Iterable[Path]) -> set[str]:
    """The providers the runs' configs name ("openai" ...), for warming the workers; a run.json
    that cannot be read names none (verify or replay then reports it)."""
    import stat

    from benchmark.limits import MAX_FILE_BYTES
    from benchmark.runs.rundir import read_json

    found = set()
    for folder in folders:
        path = folder / "run.json"
        try:
            info = path.lstat()  # a link or a device is not read here (verify refuses it)
            if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_FILE_BYTES:
                continue
            model = read_json(path)["config"]["model"]
        except Exception:  # noqa: BLE001 - reported by the check that reads it properly
            continue
        if isinstance(model, str):
            found.add(model.partition(":")[0])
    return found


@contextlib.contextmanager
def worker_pool(jobs: int, providers: Iterable[str] = ()) -> Iterator[None]:
    """One pool of `jobs` worker processes for a whole command (verify or replay of many runs):
    each worker starts (and imports the provider SDK) once, not once per run. Runs inside the
    block use it whatever `jobs` they are given; it is shut down, and every worker gone, when
    the block ends. With jobs <= 1 every episode runs in this process.

    Given `providers` (the runs' providers, e.g. "openai"), the workers start at once and
    import the episode code and those SDKs while this process does its own checks of the first
    runs, instead of after them; without, they start with the first episode (a command that
    may find nothing to replay starts none)."""
    global _shared_pool
    if jobs <= 1 or _shared_pool is not None:
        yield
        return
    from benchmark.providers.registry import HTTP_PROVIDERS, SDK_IMPORTS

    providers = sorted(set(providers))
    modules = (*EPISODE_MODULES, *(
        name for p in providers if p in HTTP_PROVIDERS
        for name in (HTTP_PROVIDERS[p][0], SDK_IMPORTS[p])))
    with process_pool(jobs, modules) as pool:
        for _ in range(jobs if providers else 0):  # each submit with no idle worker starts one
            pool.submit(_warm_worker, modules)
        _shared_pool = pool
        try:
            yield
        finally:
            _shared_pool = None


@contextlib.contextmanager
def process_pool(jobs: int, modules: tuple[str, ...], setup: Callable[..., None] | None = None,
                 setup_args: tuple[Any, ...] = ()) -> Iterator[ProcessPoolExecutor]:
    """A pool of `jobs` workers forked from a fork server that imported `modules` once (see
    `_pool_context`), each set up by `setup(*setup_args)` after it starts. Every worker and
    the server are gone when the block ends; after an exception queued work is dropped."""
    ctx, forked_from = _pool_context(modules)
    with _pool(jobs, ctx, forked_from, setup, setup_args) as pool:
        yield pool


@contextlib.contextmanager
def forking_pool(jobs: int, modules: tuple[str, ...], setup: Callable[..., None] | None = None,
                 setup_args: tuple[Any, ...] = ()) -> Iterator[ProcessPoolExecutor]:
    """A pool of `jobs` workers that are forks of this process, all made at the first submit,
    when forking is safe: on Linux, from a process that runs no other thread (a fork copies
    only the forking thread, and a lock another thread held would stay held in the child).
    A fork costs milliseconds where a fork server's start costs a few tenths of a second, and
    the workers start with everything this process imported and cached. Elsewhere, and
    whenever this process runs threads, it is `process_pool` (a fork server importing
    `modules`). Every worker is gone when the block ends."""
    if not (sys.platform == "linux" and threading.active_count() == 1
            and "fork" in mp.get_all_start_methods()):
        with process_pool(jobs, modules, setup, setup_args) as pool:
            yield pool
        return
    # With the fork method the pool forks every worker at the first submit, before it starts
    # its own threads (concurrent.futures since Python 3.11), so each fork sees this thread
    # alone.
    with _pool(jobs, mp.get_context("fork"), None, setup, setup_args) as pool:
        yield pool


@contextlib.contextmanager
def _pool(jobs: int, ctx: Any, forked_from: tuple[dict[str, str], str] | None,
          setup: Callable[..., None] | None, setup_args: tuple[Any, ...]
          ) -> Iterator[ProcessPoolExecutor]:
    """The pool of `process_pool` and `forking_pool`: `jobs` workers of `ctx`, each set up by
    `_init_pool_worker`; shut down when the block ends (queued work dropped after an
    exception), and the fork server stopped when its workers were forked from one."""
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_pool_worker,
                               initargs=(os.getpid(), forked_from, setup, setup_args))
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True)
        if forked_from is not None:
            _stop_fork_server()


def _init_pool_worker(parent_pid: int, forked_from: tuple[dict[str, str], str] | None,
                      setup: Callable[..., None] | None, setup_args: tuple[Any, ...]) -> None:
    _init_worker(None, None, parent_pid, forked_from)
    if setup is not None:
        setup(*setup_args)


def _pool_context(modules: tuple[str, ...]) -> tuple[Any, tuple[dict[str, str], str] | None]:
    """(the multiprocessing context for a replay pool, what its workers must be told).

    A fork server where the platform has one (Linux, macOS): one fresh process imports the
    episode code and the SDK once (`modules`), and each worker is a fork of it, so the import
    (~1.4 s of CPU a worker, most of it the SDK) is paid once, not per worker. The server is
    started by spawning, so it is safe however many threads this process runs (forking this
    process itself would not be). Elsewhere every worker is spawned and imports on its own.
    Recording keeps spawned workers (`_run_jobs`): its call budget lives in shared memory."""
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn"), None
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(modules))  # ignored once this process's server runs
    return ctx, (dict(os.environ), os.getcwd())


def _stop_fork_server() -> None:
    """Stop this process's fork server and reap it, once the pool's workers are gone: no
    process outlives the pool, and the server's CPU time (its import, and its workers', whom it
    reaps) is counted among this process's children, as a spawned worker's is. The server
    would exit with this process anyway; without the method (private in CPython, kept for its
    tests since 3.8) it does."""
    from multiprocessing import forkserver

    stop = getattr(getattr(forkserver, "_forkserver", None), "_stop", None)
    if stop is not None:
        stop()


def two_at_a_time(work: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Any]:
    """`work(item)` for each item, in order, two at a time in threads that share the command's
    worker pool (`verify` and a site build verify runs so: one run's checks in this process
    overlap the other's episodes in the workers). On a failure or an interrupt no other item
    starts and the pool's queued episodes are dropped, so the run in flight stops at once."""
    from concurrent.futures import ThreadPoolExecutor

    threads = ThreadPoolExecutor(max_workers=2, thread_name_prefix="verify")
    futures = [threads.submit(work, item) for item in items]
    try:
        for future in futures:
            yield future.result()
    except BaseException:
        for future in futures:
            future.cancel()
        cancel_queued_episodes()
        raise
    finally:
        threads.shutdown(wait=True)


def cancel_queued_episodes() -> None:
    """Cancel every episode still queued in the command's shared pool (after a failure), so a
    run waiting on them returns at once; the pool takes no new work."""
    if _shared_pool is not None:
        _shared_pool.shutdown(wait=False, cancel_futures=True)


def _drain(pool: ProcessPoolExecutor, worker: Callable[[dict[str, Any]], dict[str, Any]],
           payloads: list[dict[str, Any]],
           on_done: Callable[[dict[str, Any], dict[str, Any]], None]) -> None:
    futures = {pool.submit(worker, p): p for p in payloads}
    try:
        for fut in as_completed(futures):
            on_done(futures[fut], fut.result())
    except BaseException:
        for fut in futures:  # do not let queued episodes run after a failure
            fut.cancel()
        raise


def _run_jobs(worker: Callable[[dict[str, Any]], dict[str, Any]], payloads: list[dict[str, Any]],
              jobs: int, max_calls: int | None, on_done: Callable[[dict[str, Any], dict[str, Any]], None]
              ) -> None:
    """Run payloads in `jobs` worker processes (in-process when jobs == 1), or in the command's
    shared pool (`worker_pool`) when there is one and no call budget needs its own workers."""
    if _shared_pool is not None and max_calls is None:
        _drain(_shared_pool, worker, payloads, on_done)
        return
    if jobs <= 1:
        budget = mp.Value("q", 0) if max_calls is not None else None
        _init_worker(budget, max_calls)
        try:
            for p in payloads:
                on_done(p, worker(p))
        finally:
            _init_worker(None, None)
        return
    ctx = mp.get_context("spawn")
    budget = ctx.Value("q", 0) if max_calls is not None else None
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                               initargs=(budget, max_calls, os.getpid()))
    try:
        _drain(pool, worker, payloads, on_done)
    except BaseException:
        # Do not let queued episodes run (and, when recording, spend calls) after a failure.
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _file_problems(config: RunConfig) -> tuple[RunConfig, dict[str, Problem]]:
    """Problems given as files, keyed by their place in the run folder (`problems/<id>.json`).

    The config keeps that run-relative ref instead of the recorder's own path, so no local path
    is published and a replay anywhere finds the file. A file may not reuse a shipped id.
    """
    from benchmark.problems.suites import all_ids

    shipped = set(all_ids())
    files: dict[str, Problem] = {}
    refs = []
    for ref in config.problems:
        if not ref.endswith(".json") or ref.startswith("problems/"):
            refs.append(ref)
            continue
        p = load_problem(ref)
        if p.id in shipped:
            raise BadInputError(f"{ref}: its id {p.id!r} is a shipped problem's; give the file "
                                "its own id")
        refs.append(f"problems/{p.id}.json")
        files[refs[-1]] = p
    return RunConfig.from_json({**config.to_json(), "problems": refs}), files


def _store_problem_files(folder: Path, files: dict[str, Problem]) -> dict[str, str]:
    """Write the file problems into the run folder; returns ref -> id for run.json."""
    from benchmark.fileio import write_text_atomic

    for ref, p in files.items():
        write_text_atomic(folder / ref, dump_problem(p))
    return {ref: p.id for ref, p in files.items()}


def _run_problems(config: RunConfig, folder: Path, files: dict[str, str]) -> list[Problem]:
    """The run's problems, file problems read back from the run folder (never from elsewhere)."""
    from benchmark.problems.model import ID_PATTERN

    refs = []
    for r in config.problems:
        if r in files:
            pid = files[r]
            if not isinstance(pid, str) or not ID_PATTERN.match(pid):
                raise BadInputError(f"{folder.name}: stored problem id {pid!r} is not valid")
            refs.append(str(folder / "problems" / f"{pid}.json"))
        elif r.endswith(".json"):
            raise BadInputError(f"{folder.name}: problem {r!r} is not stored in the run")
        else:
            refs.append(r)
    return select_problems(RunConfig.from_json({**config.to_json(), "problems": refs}))


def run_jobs(folder: Path, doc: dict[str, Any]) -> list[tuple[Job, int]]:
    """Every episode a recorded run must hold, with its cap (1 + max_feedback)."""
    config = RunConfig.from_json(doc["config"])
    problems = _run_problems(config, folder, doc.get("recording", {}).get("problem_files", {}))
    return [(Job(p.id, t), 1 + config.max_feedback_for(p.suite))
            for p in problems for t in range(config.trials_for(p.suite))]


def estimate(config: RunConfig) -> dict[str, int]:
    """Episodes, the maximum number of calls, and an upper estimate of prompt tokens (chars/4)."""
    from benchmark.prompts.render import render_initial

    episodes = calls = tokens = 0
    for p in select_problems(config):
        trials, cap = config.trials_for(p.suite), 1 + config.max_feedback_for(p.suite)
        base = len(render_initial(p, workspace=config.workspace_check, image=False)) // 4
        per_episode = base * cap if config.protocol == "paper" else base * cap * (cap + 1) // 2
        episodes += trials
        calls += trials * cap
        tokens += trials * per_episode
    return {"episodes": episodes, "max_calls": calls, "estimated_prompt_tokens": tokens}


def record_run(config: RunConfig, *, run_id: str, base_url: str | None, cassettes: Path,
               out: Path, jobs: int = 1, resume: bool = False, max_calls: int | None = None,
               policy: RetryPolicy | None = None,
               progress: Callable[[int, int], None] | None = None,
               key_env: str | None = None, served_by: str | None = None) -> dict[str, Any]:
    """Record (or resume recording) a run into `cassettes/<run_id>/`; transcripts go to `out`.
    The key comes from `key_env` when given (see `http_model.resolve_api_key`)."""
    from benchmark.cassettes import cassette_path
    from benchmark.providers.registry import make_http_model
    from benchmark.runs.manifest import build_manifest
    from benchmark.runs.metrics import aggregate

    if not RUN_ID.match(run_id):
        raise BadInputError(f"--run-id {run_id!r}: use lower-case letters, digits, '.', '_', '-'")
    model = provider_model(config)
    # Building the client checks the key (and the SDK) before any file is written.
    base_url = make_http_model(config.model, base_url=base_url or config.base_url,
                               key_env=key_env).base_url
    config = RunConfig.from_json({**config.to_json(), "base_url": base_url})
    config, file_problems = _file_problems(config)
    policy = policy or RetryPolicy()
    folder = cassettes / run_id
    run_json = folder / "run.json"
    if run_json.exists():
        if not resume:
            raise BadInputError(f"{folder} already exists; use --resume to continue it")
        old = read_json(run_json) if run_json.exists() else None
        if old is None or RunConfig.from_json(old["config"]) != config:
            raise BadInputError(f"{folder} was recorded with a different configuration; use the "
                                "same flags to --resume, or a new --run-id")
        previous = {(e["problem"], e["trial"]): e for e in old["episodes"]}
        reported = set(old.get("recording", {}).get("models_reported", []))
        served_by = served_by or old.get("recording", {}).get("served_by")
        # A resumed recording keeps its manifest, and only continues where nothing that can
        # change a request has changed since it started.
        check_versions(old, folder)
        old_manifest = old["manifest"]
    else:
        previous, reported, old_manifest = {}, set(), None
    # The transcript folder is checked before anything is written, so a refusal leaves no trace.
    out_dir = RunDir(out)
    out_dir.prepare(config, resume=resume and (out / "run.json").exists(), force=False)
    folder.mkdir(parents=True, exist_ok=True)
    files = _store_problem_files(folder, file_problems)
    problems = _run_problems(config, folder, files)
    suites = tuple(s for s in dict.fromkeys([*config.suites, *(p.suite for p in problems)])
                   if s in SUITES)
    manifest = old_manifest or build_manifest(problems, suites, config.answer_format)
    out_dir.write_run(run_document(config, manifest, [], None, "incomplete"))
    jobs_list = [Job(p.id, t) for p in problems for t in range(config.trials_for(p.suite))]
    by_id = {p.id: p for p in problems}
    summaries: dict[tuple[str, int], dict[str, Any]] = {}
    for job in jobs_list:
        old_summary = previous.get((job.problem_id, job.trial))
        if (old_summary and old_summary["outcome"] in ("success", "failure")
                and cassette_path(folder, job.problem_id, job.trial).exists()):
            summaries[(job.problem_id, job.trial)] = old_summary
    recording = {"run_id": run_id, "model_sent": model, "models_reported": sorted(reported),
                 "base_url": base_url, "retry_policy": policy.to_json(), "problem_files": files,
                 "cassette_format": 1}
    if served_by:  # who served the model, as the recorder says (shown on the site; unchecked)
        recording["served_by"] = clip(served_by, 60)

    def write(status: str, results: Any = None) -> dict[str, Any]:
        ordered = [summaries[(j.problem_id, j.trial)] for j in jobs_list
                   if (j.problem_id, j.trial) in summaries]
        doc = run_document(config, manifest, ordered, results, status)
        doc["recording"] = {**recording, "models_reported": sorted(reported)}
        from benchmark.fileio import write_text_atomic

        write_text_atomic(run_json, dumps(doc))
        return doc

    write("incomplete")
    todo = [j for j in jobs_list if (j.problem_id, j.trial) not in summaries]
    payloads = _payloads(config, todo, by_id, set(files.values()), folder, out, base_url,
                         policy.to_json(), key_env)
    stopped = False
    done = 0

    def on_done(payload: dict[str, Any], result: dict[str, Any]) -> None:
        nonlocal stopped, done
        if result.get("stopped"):
            stopped = True
            return
        summaries[(payload["problem_id"], payload["trial"])] = result["summary"]
        reported.update(result.get("models_reported", []))
        write("incomplete")
        done += 1
        if progress:
            progress(done, len(todo))

    _run_jobs(_record_job, payloads, jobs, max_calls, on_done)
    if stopped or len(summaries) < len(jobs_list):
        return write("incomplete")
    ordered = [summaries[(j.problem_id, j.trial)] for j in jobs_list]
    if all(e["outcome"] == "error" for e in ordered):
        # Nothing was measured: the run stays incomplete (never sealed), so `--resume` records
        # the episodes again once the cause is fixed, and verify and the site refuse it.
        doc = write("incomplete")
        out_dir.write_run(doc)
        return doc
    results = aggregate(ordered)
    doc = write("complete", results)
    out_dir.write_run(doc)
    seal_recording(folder, doc)
    return doc


def seal_recording(folder: Path, doc: dict[str, Any]) -> None:
    """Prune what no episode uses, check verify's limits on what is left, then seal."""
    from benchmark.sealing import prune_unreferenced, seal_run
    from benchmark.verify import VerifyError, check_paths

    prune_unreferenced(folder, doc)
    try:
        check_paths(folder)
    except VerifyError as exc:
        raise CheckFailedError(f"{exc}; the recording is left unsealed, since verify would "
                               "refuse it") from None
    seal_run(folder)


# --- replay ------------------------------------------------------------------------------------
# A version string as packaging writes it; anything else in a submitted manifest is refused
# rather than echoed into a `pip install` line.
_VERSION_TEXT = re.compile(r"^[0-9][0-9A-Za-z.+!_-]{0,63}$")


def check_versions(doc: dict[str, Any], where: Path) -> None:
    """Refuse (exit 1) to replay where the installed versions could change a request.

    Compared: `benchmark_version`, the template hash of the run's answer format (and a json
    run's answer-schema hash), and the packages of
    `manifest.request_affecting` for the run's provider (its SDK plus the shared ones). A
    package that is not installed is reported as missing, with the extra that brings it.
    """
    from benchmark.prompts.answer_formats import ANSWER_FORMATS
    from benchmark.prompts.json_answer import schema_sha256
    from benchmark.prompts.render import template_hash
    from benchmark.providers.registry import HTTP_PROVIDERS, split_name
    from benchmark.runs.manifest import package_versions, request_affecting

    m = doc["manifest"]
    answer_format = doc["config"].get("answer_format", "text")
    if answer_format not in ANSWER_FORMATS:
        raise ReplayMismatch(f"{safe_text(where.name)}: config.answer_format "
                             f"{clip(answer_format)} is not one of {', '.join(ANSWER_FORMATS)}")
    if answer_format == "json" and m.get("answer_schema_sha256") != schema_sha256():
        raise ReplayMismatch(f"{safe_text(where.name)}: recorded with another JSON answer schema "
                             f"(sha256 {clip(m.get('answer_schema_sha256'))}); install the "
                             "hintbench that recorded it, or re-record the run")
    if m.get("benchmark_version") != BENCHMARK_VERSION \
            or m.get("template_hash") != template_hash(answer_format):
        raise ReplayMismatch(
            f"{safe_text(where.name)}: recorded with benchmark_version {clip(m.get('benchmark_version'))} "
            f"(hintbench {clip(m.get('hintbench_version'))}, commit {clip(m.get('git_commit'))}); "
            f"this is benchmark_version {BENCHMARK_VERSION} (hintbench {__version__}) with other "
            "prompt templates: install the hintbench that recorded it, or re-record the run"
        )
    provider = split_name(doc["config"]["model"])[0]
    names = request_affecting(provider)
    recorded = m.get("packages")
    if not isinstance(recorded, dict):
        raise ReplayMismatch(f"{safe_text(where.name)}: manifest.packages must be an object of versions")
    absent = [name for name in names if name not in recorded]
    if absent:
        raise ReplayMismatch(f"{safe_text(where.name)}: the manifest does not record the version of "
                             f"{', '.join(absent)}")
    for name in names:
        value = recorded[name]
        if value is not None and not (isinstance(value, str) and _VERSION_TEXT.match(value)):
            raise ReplayMismatch(f"{safe_text(where.name)}: manifest.packages.{name} is not a version "
                                 f"({clip(value)})")
    installed = package_versions()
    missing = [name for name in names if recorded[name] and installed.get(name) is None]
    if missing:
        extra = HTTP_PROVIDERS.get(provider, ("", "", None))[2]
        how = (f"pip install -c constraints.txt 'hintbench[{extra}]'"
               if extra and missing == [request_affecting(provider)[0]]
               else "pip install " + " ".join(f"{n}=={recorded[n]}" for n in missing))
        verb = "is" if len(missing) == 1 else "are"
        raise ReplayMismatch(
            f"{safe_text(where.name)}: {', '.join(missing)} {verb} not installed, and this "
            f"{provider} run was recorded with "
            f"{', '.join(f'{n} {recorded[n]}' for n in missing)}: {how}")
    wrong = [f"{name}=={recorded[name]}" for name in names
             if recorded[name] and recorded[name] != installed.get(name)]
    if wrong:
        raise ReplayMismatch(
            f"{safe_text(where.name)}: recorded with other versions of packages that can change "
            f"its requests: pip install {' '.join(wrong)}"
        )


def unfinished_note(folder: Path) -> str | None:
    """Why a recorded run is not ready to replay (status not complete), or None when it is (or
    when run.json cannot be read: the replay then says what is wrong with it)."""
    from benchmark.verify import MAX_FILE_BYTES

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
    from benchmark.problems.suites import suite_hash
    from benchmark.providers.registry import split_name
    from benchmark.runs.config import PRESETS, parse_hints
    from benchmark.runs.manifest import problems_hash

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
    from benchmark.runs.metrics import aggregate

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
    from benchmark.providers.registry import require_sdk, split_name

    require_sdk(split_name(config.model)[0])  # a missing extra is named before anything runs
    rec = doc["recording"]
    problems = _run_problems(config, folder, rec.get("problem_files", {}))
    by_id = {p.id: p for p in problems}
    jobs_list = [Job(p.id, t) for p in problems for t in range(config.trials_for(p.suite))]
    check_claims(folder, doc, config, problems)
    listed = [(e["problem"], e["trial"]) for e in doc["episodes"]]
    made = [(j.problem_id, j.trial) for j in jobs_list]
    if sorted(listed) != sorted(made):
        raise ReplayMismatch(f"{folder.name}: {_episode_list_difference(listed, made)}")
    if out is not None:
        RunDir(out).prepare(config, resume=False, force=True)
    payloads = _payloads(config, jobs_list, by_id, set(rec.get("problem_files", {}).values()),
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

    _run_jobs(_replay_job, payloads, jobs, None, on_done)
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
