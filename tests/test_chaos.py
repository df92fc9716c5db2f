"""Chaos: record a non-deterministic model under faults with two workers, kill, resume, verify.

The server varies every reply (a counter and the clock), injects 429s and 500s at random and
one 400. A recorder (`record_run` with `jobs=2`, in a process of its own) is killed several
times: some rounds SIGKILL only its parent process, others the whole process group; each kill
is followed by `--resume` (a new recorder with resume=True). Kill times under load are not
reproducible, so only invariants are asserted:
* after a parent-only kill, every worker that existed before it is gone within 5 s;
* at the end the run is complete with every episode exactly once, `verify` passes (so nothing
  unreferenced, no `.tmp` file, was sealed), and no file is left that the run does not use.
Linux only (it reads /proc); capped at 120 s.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmark.providers.base import ModelReply
from benchmark.providers.baseline_server import BaselineServer, FaultConfig, HttpError
from benchmark.verify import verify_run

ROOT = Path(__file__).resolve().parents[1]
CAP_S = 120
RECORDER = """
import sys
sys.path.insert(0, sys.argv[1])
from pathlib import Path
from benchmark.providers.retry import RetryPolicy
from benchmark.recording import record_run
from benchmark.runs.config import RunConfig
tmp = Path(sys.argv[2])
policy = RetryPolicy(max_retries=4, backoff_base_s=0.01, backoff_max_s=0.05,
                     retry_after_cap_s=0.05, timeout_s=5.0)
record_run(RunConfig(model="openai:baseline-greedy", suites=("random",)), run_id="chaos",
           base_url=sys.argv[3], cassettes=tmp / "cassettes", out=tmp / "runs" / "chaos",
           jobs=2, resume=sys.argv[4] == "resume", policy=policy)
"""

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


def _children(pid: int) -> set[int]:
    """Live (non-zombie) processes whose parent is `pid`."""
    out = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if int(ppid) == pid and state != "Z":
            out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _episodes(run_json: Path) -> int:
    try:
        return len(json.loads(run_json.read_text())["episodes"])
    except (OSError, ValueError, KeyError):
        return 0


def test_kills_and_resumes_under_faults_lose_and_duplicate_nothing(tmp_path):
    started = time.monotonic()
    four_hundreds = {"sent": 0}

    def one_400(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        four_hundreds["sent"] += 1
        if four_hundreds["sent"] == 7:
            raise HttpError(400, "Bad request (one injected 400).")
        return reply

    faults = FaultConfig(rate=0.15, seed=5, kinds=("429", "500"), retry_after_cap=0)
    run_json = tmp_path / "cassettes" / "chaos" / "run.json"
    with BaselineServer(faults=faults, vary_replies=True, reply_hook=one_400) as server:
        url = server.start()

        def recorder(resume: bool) -> subprocess.Popen:
            return subprocess.Popen(
                [sys.executable, "-c", RECORDER, str(ROOT), str(tmp_path), url,
                 "resume" if resume else "fresh"],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)

        for round_, how in enumerate(("parent", "group", "parent", "group")):
            proc = recorder(resume=round_ > 0)
            goal = _episodes(run_json) + 12
            workers: set[int] = set()
            while time.monotonic() - started < CAP_S - 40 and proc.poll() is None:
                workers |= _children(proc.pid)
                if _episodes(run_json) >= goal and workers:
                    break
                time.sleep(0.05)
            if proc.poll() is not None:  # finished before the kill: nothing more to try
                break
            if how == "parent":
                os.kill(proc.pid, signal.SIGKILL)
            else:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            deadline = time.monotonic() + 5
            while any(_alive(w) for w in workers) and time.monotonic() < deadline:
                time.sleep(0.05)
            survivors = [w for w in workers if _alive(w)]
            assert not survivors, f"round {round_} ({how}): workers {survivors} outlived the parent"
            assert json.loads(run_json.read_text())["status"] == "incomplete"

        final = recorder(resume=True)
        _, err = final.communicate(timeout=max(10, CAP_S - (time.monotonic() - started)))
        assert final.returncode == 0, err.decode()[-3000:]
    doc = json.loads(run_json.read_text())
    keys = [(e["problem"], e["trial"]) for e in doc["episodes"]]
    assert doc["status"] == "complete" and len(keys) == len(set(keys)) == 100
    assert four_hundreds["sent"] >= 7  # the 400 was sent, and its episode resumed
    folder = run_json.parent
    assert not list(folder.rglob("*.tmp"))
    result = verify_run(folder)  # refuses any unreferenced or unlisted file
    assert result["episodes"] == 100
    assert time.monotonic() - started < CAP_S
