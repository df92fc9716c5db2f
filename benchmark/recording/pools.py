"""The worker processes that record, replay and verify episodes, and that build the site.

vcrpy patches the process, not the thread, so every episode runs in a worker *process*:
* `worker_pool`: one pool for a whole command (verify or replay of many runs, a site build),
  started once, its workers forked from a fork server that imported the episode code and the
  provider SDKs (`EPISODE_MODULES`) once;
* `process_pool` / `forking_pool`: a pool of a fork server's workers, or forks of this process
  when that is safe (`check --paths-file --jobs`, the site's page rendering);
* `run_in_workers`: a run's episodes in the command's shared pool, in spawned workers of their
  own (a recording with a call budget), or in this process;
* the parent watch: a worker exits as soon as the command that started it is gone, so a
  `kill -9` never leaves one recording behind the user's back;
* the call budget (`--max-calls`), in shared memory, spent by `spend_call` before each call.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from multiprocessing import forkserver
from pathlib import Path
from typing import Any

from benchmark.limits import MAX_FILE_BYTES
from benchmark.providers.registry import HTTP_PROVIDERS, SDK_IMPORTS
from benchmark.runs.rundir import read_json


class MaxCallsReached(Exception):
    """The --max-calls budget is spent; the current episode is abandoned, to be resumed."""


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


def spend_call() -> None:
    """Count one HTTP call against the run's --max-calls budget; MaxCallsReached when spent."""
    if _budget is None or _max_calls is None:
        return
    with _budget.get_lock():
        if _budget.value >= _max_calls:
            raise MaxCallsReached()
        _budget.value += 1


_shared_pool: ProcessPoolExecutor | None = None

# What every replayed episode imports, for the workers to have before their first: the loop and
# the cassettes, and what they import only when first used (the exact checker with numpy, the
# map renderer with Pillow, vcrpy's stubs, which it imports as each cassette opens, and
# httpcore2, which the SDK's transport loads). Imported by the fork server, once, these cost a
# worker nothing; the lazy ones alone were 0.17-0.26 s of CPU in each worker (measured
# 2026-12-15). A module that is not installed is skipped. A test pins the list.
EPISODE_MODULES = ("benchmark.loop", "benchmark.cassettes", "benchmark.recording.episode",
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
    Recording keeps spawned workers (`run_in_workers`): its call budget lives in shared memory."""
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
    stop = getattr(getattr(forkserver, "_forkserver", None), "_stop", None)
    if stop is not None:
        stop()


def two_at_a_time(work: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Any]:
    """`work(item)` for each item, in order, two at a time in threads that share the command's
    worker pool (`verify` and a site build verify runs so: one run's checks in this process
    overlap the other's episodes in the workers). On a failure or an interrupt no other item
    starts and the pool's queued episodes are dropped, so the run in flight stops at once."""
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


def run_in_workers(worker: Callable[[dict[str, Any]], dict[str, Any]],
                   payloads: list[dict[str, Any]], jobs: int, max_calls: int | None,
                   on_done: Callable[[dict[str, Any], dict[str, Any]], None]) -> None:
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

