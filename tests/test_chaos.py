"""Chaos: record a non-deterministic model under faults with two workers, kill, resume, verify.

The server varies every reply (a counter and the clock), injects 429s and 500s at random and
one 400. A recorder (`record_run` with `jobs=2`, in a process of its own) is killed several
times: some rounds SIGKILL only its parent process, others the whole process group; each kill
is followed by `--resume` (a new recorder with resume=True). Kill times under load are not
reproducible, so only invariants are asserted:
* every planned kill happened: the recorder was still running and died of the SIGKILL;
* after a parent-only kill, every worker that existed before it is gone;
* the episode that got the 400 ended `error` and was recorded again on resume (its trial file);
* at the end the run is complete with every episode exactly once, `verify` passes (so nothing
  unreferenced, no `.tmp` file, was sealed), and no file is left that the run does not use.
Linux only (it reads /proc). No wall-clock cap: a loaded machine is slow, not wrong. The test
fails only when recording stalls (no new episode for STALL_S seconds) or a worker outlives a
killed parent for WORKER_EXIT_S seconds; CI's job timeout bounds it from outside.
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
STALL_S = 300  # no new episode for this long: the recording is stuck, not slow
WORKER_EXIT_S = 60  # a worker's parent watch polls every 0.2 s; this allows for a loaded host
RECORDER = """
import sys
sys.path.insert(0, sys.argv[1])
from pathlib import Path
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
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


def _outcomes(run_json: Path) -> dict[tuple[str, int], str]:
    doc = json.loads(run_json.read_text())
    return {(e["problem"], e["trial"]): e["outcome"] for e in doc["episodes"]}


class Progress:
    """Fails the test when no new episode reaches run.json for STALL_S seconds."""

    def __init__(self, run_json: Path):
        self.run_json = run_json
        self.count = _episodes(run_json)
        self.at = time.monotonic()

    def check(self, what: str) -> None:
        count = _episodes(self.run_json)
        if count != self.count:
            self.count, self.at = count, time.monotonic()
        elif time.monotonic() - self.at > STALL_S:
            pytest.fail(f"{what}: no new episode for {STALL_S} s (stuck at {count})")


def _problem_of_prompt(body: bytes) -> str | None:
    """The random problem a chat request is about: its obstacle lines are in every prompt."""
    from benchmark.problems.suites import load_suite
    from benchmark.prompts.render import format_polygon

    text = json.loads(body)["messages"][-1]["content"]
    for p in load_suite("random"):
        lines = "\n".join(f"Obstacle {i}: {format_polygon(o)}"
                          for i, o in enumerate(p.obstacles, 1))
        if lines + "\n" in text:
            return p.id
    return None


def test_kills_and_resumes_under_faults_lose_and_duplicate_nothing(tmp_path):
    four_hundred: dict[str, object] = {"sent": 0, "problem": None}

    def one_400(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        four_hundred["sent"] = int(four_hundred["sent"]) + 1  # type: ignore[call-overload]
        if four_hundred["sent"] == 7:
            four_hundred["problem"] = _problem_of_prompt(ctx.body)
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
            progress = Progress(run_json)
            goal = progress.count + 12
            workers: set[int] = set()
            while proc.poll() is None:
                workers |= _children(proc.pid)
                if _episodes(run_json) >= goal and workers:
                    break
                progress.check(f"round {round_}")
                time.sleep(0.05)
            assert proc.poll() is None, (
                f"round {round_}: the recorder exited ({proc.returncode}) before its planned "
                f"kill: {proc.communicate()[1].decode()[-2000:]}")
            if how == "parent":
                os.kill(proc.pid, signal.SIGKILL)
            else:
                os.killpg(proc.pid, signal.SIGKILL)
            assert proc.wait() == -signal.SIGKILL, f"round {round_}: not killed by the SIGKILL"
            proc.stdout.close()  # type: ignore[union-attr]
            proc.stderr.close()  # type: ignore[union-attr]
            assert workers, f"round {round_}: no worker was seen before the kill"
            deadline = time.monotonic() + WORKER_EXIT_S
            while any(_alive(w) for w in workers) and time.monotonic() < deadline:
                time.sleep(0.05)
            survivors = [w for w in workers if _alive(w)]
            assert not survivors, f"round {round_} ({how}): workers {survivors} outlived the parent"
            assert json.loads(run_json.read_text())["status"] == "incomplete"
            if round_ == 0:  # the 400 came with the 7th reply, long before 12 episodes
                assert four_hundred["problem"] is not None
                errored = (str(four_hundred["problem"]), 0)
                assert _outcomes(run_json)[errored] == "error"

        final = recorder(resume=True)
        progress = Progress(run_json)
        while final.poll() is None:
            progress.check("the final resume")
            time.sleep(0.2)
        err = final.stderr.read()  # type: ignore[union-attr]
        final.stdout.close()  # type: ignore[union-attr]
        final.stderr.close()  # type: ignore[union-attr]
        assert final.returncode == 0, err.decode()[-3000:]
    doc = json.loads(run_json.read_text())
    keys = [(e["problem"], e["trial"]) for e in doc["episodes"]]
    assert doc["status"] == "complete" and len(keys) == len(set(keys)) == 100
    # The episode that got the 400 was recorded again on resume: its trial file now holds a
    # finished episode whose first proposal got a reply.
    assert _outcomes(run_json)[errored] in ("success", "failure")
    trial = json.loads((tmp_path / "runs" / "chaos" / "episodes" / errored[0]
                        / "trial-0.json").read_text())
    assert trial["outcome"] in ("success", "failure") and trial["turns"][0]["response"]
    folder = run_json.parent
    assert not list(folder.rglob("*.tmp"))
    result = verify_run(folder)  # refuses any unreferenced or unlisted file
    assert result["episodes"] == 100
