"""What makes verification cheap without making it weaker: ordered playback (each request is
filtered once and compared with exactly one recorded exchange, still in full), one worker pool
per command, `replay --reuse` from the verification cache, and `verify --shard K/N`.
The speed itself is measured by tools/bench_replay.py, never here."""

from __future__ import annotations

import json
import multiprocessing
import subprocess
import sys
from pathlib import Path

import pytest

import benchmark.cassettes as cassettes
from benchmark.cli.record_cmd import parse_shard, shard_of
from benchmark.errors import BadInputError, ReplayMismatch
from benchmark.providers.baseline_server import BaselineServer
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.pools import worker_pool
from benchmark.recording.record import record_run
from benchmark.recording.replay import replay_run
from benchmark.runs.config import RunConfig

FAST = RetryPolicy(max_retries=2, backoff_base_s=0.01, backoff_max_s=0.05,
                   retry_after_cap_s=0.05, timeout_s=5)
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """Two small recorded runs: long episodes (20 feedback rounds of baseline-straight, which
    solves neither problem) and short ones."""
    tmp = tmp_path_factory.mktemp("speed")
    with BaselineServer() as server:
        url = server.start()
        for run_id, model, cap in (("long", "baseline-straight", 20), ("short", "baseline-greedy", 3)):
            config = RunConfig(model=f"openai:{model}", problems=("wall", "easy"), trials=1,
                               max_feedback=cap)
            record_run(config, run_id=run_id, base_url=url, cassettes=tmp / "cassettes",
                       out=tmp / "runs" / run_id, policy=FAST)
    return tmp / "cassettes"


def _exchanges(folder: Path) -> int:
    return sum(len(cassettes.cassette_refs(c)) for c in folder.glob("*/trial-*.json.gz"))


def test_each_request_is_filtered_once_and_compared_with_one_exchange(recorded, monkeypatch):
    filtered, compared = [], []
    real_filter, real_matcher = cassettes.before_record_request, cassettes.json_body_matcher

    def counting_filter(request):  # type: ignore[no-untyped-def]
        filtered.append(request.uri)
        return real_filter(request)

    def counting_matcher(r1, r2):  # type: ignore[no-untyped-def]
        compared.append(1)
        return real_matcher(r1, r2)

    monkeypatch.setattr(cassettes, "before_record_request", counting_filter)
    monkeypatch.setattr(cassettes, "json_body_matcher", counting_matcher)
    folder = recorded / "long"
    n = _exchanges(folder)
    assert n == 42  # 21 proposals in each episode: the straight line solves neither problem
    replay_run(folder, out=None)
    # Loading filters each stored request once, and each live request is filtered once: 2n
    # (vcrpy alone: 4 per live request). One body comparison per request (vcrpy alone: up to
    # the episode's length, twice, per request).
    assert len(filtered) == 2 * n
    assert len(compared) == n


def test_a_request_out_of_order_is_a_mismatch(recorded, tmp_path):
    import gzip
    import shutil

    folder = tmp_path / "long"
    shutil.copytree(recorded / "long", folder)
    cassette = folder / "wall" / "trial-0.json.gz"
    doc = json.loads(gzip.decompress(cassette.read_bytes()))
    doc["interactions"][0], doc["interactions"][1] = doc["interactions"][1], doc["interactions"][0]
    cassette.write_bytes(gzip.compress(json.dumps(doc).encode(), mtime=0))
    # Every exchange is still in the cassette, but not where the replay asks for it.
    with pytest.raises(ReplayMismatch, match="wall trial 0"):
        replay_run(folder, out=None)


def test_one_worker_pool_serves_every_run_of_a_command_and_none_outlives_it(recorded,
                                                                             monkeypatch):
    import benchmark.recording.pools as recording

    pools = []
    real_drain = recording._drain

    def spy(pool, *args):  # type: ignore[no-untyped-def]
        pools.append(pool)
        return real_drain(pool, *args)

    monkeypatch.setattr(recording, "_drain", spy)
    with worker_pool(2):
        replay_run(recorded / "long", out=None, jobs=2)
        replay_run(recorded / "short", out=None, jobs=2)
        workers = {p.pid for p in pools[0]._processes.values()}
    assert len(pools) == 2 and pools[0] is pools[1]
    assert recording._shared_pool is None
    assert not (workers & {p.pid for p in multiprocessing.active_children()})
    # Where workers are forks of a fork server, the server was stopped and reaped with them.
    from multiprocessing import forkserver

    assert getattr(forkserver._forkserver, "_forkserver_pid", None) is None


def test_the_fork_servers_imports_leave_an_episode_nothing_of_ours_to_import(recorded):
    """A worker forked after EPISODE_MODULES (and the provider's SDK) are imported replays
    episodes without importing any further module of hintbench, vcrpy, numpy, Pillow or
    httpcore2: a lazy import added to the episode's path would cost every worker again."""
    code = (
        "import importlib, sys\n"
        "from pathlib import Path\n"
        "from benchmark.recording.pools import EPISODE_MODULES\n"
        "from benchmark.recording.replay import replay_run\n"
        # runs.manifest: replay_run's own check of the claims, in the command, not a worker
        "for name in (*EPISODE_MODULES, 'benchmark.providers.openai_provider', 'openai',\n"
        "             'benchmark.runs.manifest'):\n"
        "    importlib.import_module(name)\n"
        "before = set(sys.modules)\n"
        f"for run in ({str(recorded / 'long')!r}, {str(recorded / 'short')!r}):\n"
        "    replay_run(Path(run), out=None)\n"
        "print(' '.join(sorted(m for m in set(sys.modules) - before if m.split('.')[0] in\n"
        "      ('benchmark', 'vcr', 'numpy', 'PIL', 'httpcore2'))))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert out.split() == []


def test_pool_workers_get_the_environment_and_directory_of_the_command(tmp_path, monkeypatch):
    """A fork server's workers inherit the server's environment and working directory, which
    may be older than the command's (here a server started before both changed): the pool
    hands the current ones to each worker, as spawning would have."""
    import os

    import benchmark.recording.pools as recording

    if "forkserver" in multiprocessing.get_all_start_methods():
        first = tmp_path / "first"
        first.mkdir()
        monkeypatch.chdir(first)
        monkeypatch.setenv("HINTBENCH_TEST_PROBE", "when the server started")
        early = multiprocessing.get_context("forkserver").Process(target=os.getpid)
        early.start()
        early.join()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HINTBENCH_TEST_PROBE", "now")
    with worker_pool(2):
        pool = recording._shared_pool
        assert pool is not None
        seen = {(pool.submit(os.getcwd).result(), pool.submit(os.getenv, "HINTBENCH_TEST_PROBE")
                 .result()) for _ in range(4)}
    assert seen == {(str(tmp_path), "now")}


def _descendants(pid: int) -> set[int]:
    """Live processes below `pid` (children, their children, ...), read from /proc."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            state, ppid = (entry / "stat").read_text().rsplit(")", 1)[1].split()[:2]
        except (OSError, ValueError):
            continue
        if state != "Z":
            parents[int(entry.name)] = int(ppid)
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_a_killed_verify_leaves_no_worker_and_no_fork_server(recorded, tmp_path):
    import os
    import shutil
    import signal
    import time

    runs = []
    for i in range(6):  # enough work that the pool is still busy when the kill comes
        for name in ("long", "short"):
            shutil.copytree(recorded / name, tmp_path / f"{name}{i}" / name)
            runs.append(str(tmp_path / f"{name}{i}" / name))
    env = {**os.environ, "HINTBENCH_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.Popen([sys.executable, "-m", "benchmark", "verify", *runs, "--jobs", "2"],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    below: set[int] = set()
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline and len(below) < 3:
        below |= _descendants(proc.pid)  # the fork server and two workers (or two workers)
        time.sleep(0.02)
    assert proc.poll() is None and len(below) >= 2, "verify ended before its pool was seen"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 5
    while below & _all_live() and time.monotonic() < deadline:
        time.sleep(0.05)
    survivors = below & _all_live()
    for pid in survivors:  # never leave them running after the test
        os.kill(pid, signal.SIGKILL)
    assert not survivors, f"{sorted(survivors)} outlived the killed verify"


def _all_live() -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, ValueError):
            continue
        if state != "Z":
            out.add(int(entry.name))
    return out


def _cli(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "benchmark", *args], capture_output=True,
                          text=True, timeout=300, env=env, cwd=ROOT)


def test_replay_reuse_takes_the_verified_replay_and_replays_a_changed_run(recorded, tmp_path):
    import os
    import shutil

    env = {**os.environ, "HINTBENCH_CACHE_DIR": str(tmp_path / "cache")}
    runs = tmp_path / "runs"
    shutil.copytree(recorded / "short", runs / "short")
    first = _cli("replay", "--reuse", str(runs / "short"), "--out", str(tmp_path / "r1"), env=env)
    assert first.returncode == 0 and "replayed" in first.stdout  # nothing cached yet
    assert _cli("verify", str(runs / "short"), env=env).returncode == 0
    second = _cli("replay", "--reuse", str(runs / "short"), "--out", str(tmp_path / "r2"), env=env)
    assert second.returncode == 0 and "reused the verified replay of" in second.stdout
    assert json.loads((tmp_path / "r2" / "run.json").read_text())["episodes"] == \
        json.loads((tmp_path / "r1" / "run.json").read_text())["episodes"]
    assert sorted(p.name for p in (tmp_path / "r2" / "episodes").iterdir()) == ["easy", "wall"]
    # Any change to the run is a cache miss: it is replayed (and here refused) again.
    doc = json.loads((runs / "short" / "run.json").read_text())
    doc["results"]["overall"]["successes"] += 1
    (runs / "short" / "run.json").write_text(json.dumps(doc))
    third = _cli("replay", "--reuse", str(runs / "short"), "--out", str(tmp_path / "r3"), env=env)
    assert third.returncode == 1 and "reused" not in third.stdout


def test_shards_partition_the_runs_by_id():
    ids = [f"run-{i}" for i in range(200)]
    for n in (1, 2, 3, 7):
        shards = [[r for r in ids if shard_of(r, n) == k] for k in range(1, n + 1)]
        assert sorted(sum(shards, [])) == sorted(ids)  # every run in exactly one shard
        assert all(shards) or n > len(ids)
    assert [shard_of(r, 4) for r in ids] == [shard_of(r, 4) for r in ids]  # deterministic
    assert shard_of("run-7", 4) == shard_of("run-7", 4)
    assert parse_shard("2/3") == (2, 3)
    for bad in ("0/2", "3/2", "a/b", "2", "1/0", "-1/2"):
        with pytest.raises(BadInputError, match="give K/N"):
            parse_shard(bad)


def test_verify_shard_verifies_only_its_runs(recorded, tmp_path):
    import os

    env = {**os.environ, "HINTBENCH_CACHE_DIR": str(tmp_path / "cache")}
    seen = []
    for k in (1, 2):
        done = _cli("verify", str(recorded), "--shard", f"{k}/2", env=env)
        assert done.returncode == 0, done.stderr
        seen += [line.split()[1] for line in done.stdout.splitlines()
                 if line.startswith("verified ")]
    assert sorted(Path(s).name for s in seen) == ["long", "short"]
    bad = _cli("verify", str(recorded), "--shard", "3/2", env=env)
    assert bad.returncode == 2 and "give K/N" in bad.stderr and "Traceback" not in bad.stderr


def test_verify_with_workers_verifies_two_runs_at_once_and_reports_them_in_order(recorded,
                                                                                 tmp_path):
    import os
    import shutil

    env = {**os.environ, "HINTBENCH_CACHE_DIR": str(tmp_path / "cache")}
    # Three runs named on the command line (a run folder carries its run id, so the same run
    # is copied twice under different parents).
    runs = [tmp_path / str(i) / source for i, source in enumerate(("long", "short", "long"))]
    for run in runs:
        shutil.copytree(recorded / run.name, run)
    done = _cli("verify", *map(str, runs), "--jobs", "2", env=env)
    assert done.returncode == 0, done.stderr
    order = [line.split()[1] for line in done.stdout.splitlines() if line.startswith("verified ")]
    assert order == [str(r) for r in runs]
    # The first run fails while the others are in flight: that failure is what is reported,
    # with no traceback, and the command ends.
    doc = json.loads((runs[0] / "run.json").read_text())
    doc["results"]["overall"]["successes"] += 1
    (runs[0] / "run.json").write_text(json.dumps(doc))
    failed = _cli("verify", *map(str, runs), "--jobs", "2", env=env)
    assert failed.returncode == 1 and "long" in failed.stderr, failed.stderr
    assert "Traceback" not in failed.stderr and "verified" not in failed.stdout
