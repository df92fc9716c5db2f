"""Recording fails fast and says why: a dead server, a refused key, a lost connection, Ctrl-C,
a changed setting on --resume, a reply that holds what looks like a key, and retries as they
happen. Each names the URL, the episode or the setting, and the next step.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmark.cli import main
from benchmark.providers.base import ModelReply
from benchmark.providers.baseline_server import BaselineServer, FaultConfig
from benchmark.providers.retry import RetryPolicy
from benchmark.providers.serve.wire import HttpError
from benchmark.recording.preflight import EndpointUnreachable
from benchmark.recording.record import RecordingStopped, record_run
from benchmark.runs.config import RunConfig
from benchmark.verify import verify_run

ROOT = Path(__file__).resolve().parents[1]
FAST = RetryPolicy(max_retries=2, backoff_base_s=0.01, backoff_max_s=0.02,
                   retry_after_cap_s=0.02, timeout_s=5.0)
KEY = "sk-proj-" + "Zq7" * 10


def dead_port() -> int:
    """A port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def cli_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.endswith("_API_KEY")}
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


# --- before the first episode -------------------------------------------------------------------

def test_a_dead_port_stops_record_at_once_with_the_url_and_the_reason(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    url = f"http://127.0.0.1:{dead_port()}/v1"
    code, _, err = run_cli(capsys, "record", "--model", "openai:baseline-greedy", "--base-url",
                           url, "--suite", "random", "--run-id", "dead")
    assert code == 1
    assert err.startswith(f"error: cannot reach {url}/models: connection refused")
    assert "hintbench serve-baseline" in err and err.count("\n") == 1
    # Nothing was recorded or written: no episode was tried.
    assert not (tmp_path / "cassettes").exists() and not (tmp_path / "runs").exists()


def test_a_host_that_does_not_resolve_is_named(tmp_path):
    config = RunConfig(model="openai:m", problems=("easy",))
    with pytest.raises(EndpointUnreachable, match=r"no-such-host\.invalid.*does not resolve"):
        record_run(config, run_id="dns", base_url="http://no-such-host.invalid/v1",
                   cassettes=tmp_path / "c", out=tmp_path / "r", policy=FAST)
    assert not (tmp_path / "c").exists()


def test_a_refused_key_is_named_with_what_to_try(tmp_path):
    with BaselineServer() as server:
        url = server.start()
        from benchmark.providers.baseline_server import ROUTES, Route

        def unauthorized(_server, _ctx):  # type: ignore[no-untyped-def]
            from benchmark.providers.baseline_server import OPENAI, _error_response

            return _error_response(OPENAI, HttpError(401, "Incorrect API key provided."))

        original = list(ROUTES)
        ROUTES.insert(0, Route("GET", re.compile(r"/v1/models\Z"), unauthorized))
        try:
            with pytest.raises(EndpointUnreachable,
                               match=r"refused the key \(HTTP 401: Incorrect API key provided"
                                     r"\.\); this server wants a key: name the variable that "
                                     r"holds it with --api-key-env NAME"):
                record_run(RunConfig(model="openai:baseline-greedy", problems=("easy",)),
                           run_id="key", base_url=url, cassettes=tmp_path / "c",
                           out=tmp_path / "r", policy=FAST)
        finally:
            ROUTES[:] = original


def test_a_wrong_base_url_path_is_a_404_that_says_so(tmp_path):
    with BaselineServer() as server:
        url = server.start().rsplit("/v1", 1)[0] + "/nope"
        with pytest.raises(EndpointUnreachable, match=r"answered HTTP 404, and so did .*"
                                                      r"usually serve under /v1"):
            record_run(RunConfig(model="openai:baseline-greedy", problems=("easy",)),
                       run_id="url", base_url=url, cassettes=tmp_path / "c",
                       out=tmp_path / "r", policy=FAST)


# --- during the run -----------------------------------------------------------------------------

def test_a_server_that_goes_away_stops_the_run_and_resume_continues_it(tmp_path):
    config = RunConfig(model="openai:baseline-greedy", problems=("easy", "wall", "box", "canyon"),
                       trials=1, max_feedback=1)
    replies = {"n": 0}
    server = BaselineServer()

    def go_away_after_three(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        replies["n"] += 1
        if replies["n"] == 3:
            # Stopped here, before this reply is sent: it and every later request then meet a
            # closed server. (Stopping from another thread raced the client's next request on
            # the kept-alive connection, which could finish the run first.) shutdown() waits
            # for serve_forever's thread, never for this handler thread, so this cannot hang.
            server.stop()
        return reply

    server.reply_hook = go_away_after_three
    url = server.start()
    port = server.port
    try:
        with pytest.raises(RecordingStopped, match=r"the server stopped answering \(connection "
                                                   r"failed.*after every retry") as stopped:
            record_run(config, run_id="gone", base_url=url, cassettes=tmp_path / "c",
                       out=tmp_path / "r", policy=FAST)
    finally:
        server.stop()
    assert stopped.value.resumable
    doc = json.loads((tmp_path / "c" / "gone" / "run.json").read_text())
    assert doc["status"] == "incomplete"
    assert 1 <= len(doc["episodes"]) < 4
    assert all(e["outcome"] != "error" for e in doc["episodes"])  # the lost one is not kept
    with BaselineServer(port=port) as again:  # the server is back: --resume finishes the run
        again.start()
        done = record_run(config, run_id="gone", base_url=url, cassettes=tmp_path / "c",
                          out=tmp_path / "r", policy=FAST, resume=True)
    assert done["status"] == "complete" and len(done["episodes"]) == 4
    assert verify_run(tmp_path / "c" / "gone")["episodes"] == 4


def test_a_reply_holding_a_key_stops_the_recording_at_once_naming_the_file(tmp_path):
    def plant(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        return ModelReply(f"my key is {KEY}\n" + reply.text, reply.usage, reply.latency_s,
                          reply.model_reported, reply.extra)

    config = RunConfig(model="openai:baseline-greedy", problems=("easy", "wall"), trials=1,
                       max_feedback=1)
    with BaselineServer(reply_hook=plant) as server:
        with pytest.raises(RecordingStopped, match=r"episode easy trial 0: .*interactions/[0-9a-f]"
                                                   r"{64}\.json\.gz holds what looks like an "
                                                   r"OpenAI key \('sk-proj-Zq7Z'\.\.\.\)") as exc:
            record_run(config, run_id="leak", base_url=server.start(),
                       cassettes=tmp_path / "c", out=tmp_path / "r", policy=FAST)
    assert not exc.value.resumable and "show-cassette" in str(exc.value)
    doc = json.loads((tmp_path / "c" / "leak" / "run.json").read_text())
    assert [e["problem"] for e in doc["episodes"]] == ["easy"]  # it stopped after the first


def test_retries_are_shown_as_they_happen(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    faults = FaultConfig(rate=1.0, seed=1, kinds=("500",), max_faults=2)
    with BaselineServer(faults=faults) as server:
        code, _, err = run_cli(capsys, "record", "--model", "openai:baseline-greedy",
                               "--base-url", server.start(), "--problem", "easy",
                               "--run-id", "retried", "--max-feedback", "0")
    assert code == 0, err
    assert "retry 1 of 6 for easy trial 0: HTTP 500" in err and "waiting 1.0 s" in err
    assert "retry 2 of 6 for easy trial 0" in err


# --- interruptions and --resume -------------------------------------------------------------

def test_a_resume_with_another_temperature_names_the_setting(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with BaselineServer() as server:
        url = server.start()
        base = ["record", "--model", "openai:baseline-greedy", "--base-url", url,
                "--problem", "easy", "--run-id", "t", "--quiet"]
        assert run_cli(capsys, *base, "--temperature", "0.5")[0] == 0
        code, _, err = run_cli(capsys, *base, "--temperature", "0.7", "--resume")
    assert code == 2
    assert "--temperature: recorded 0.5, requested 0.7" in err
    assert err.count("\n") == 1


def _as_from_a_terminal() -> None:
    """In the child before exec: SIGINT handled by default and not blocked, as a shell starts a
    command. A child inherits an ignored or blocked SIGINT across exec, and the test process
    (a pytest-xdist worker that has run other tests) is not a shell: once, under xdist, the
    recorder ran to its end through the Ctrl-C."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _signal_state(pid: int) -> str:
    """The child's blocked, ignored and caught signal masks (for a failure's message)."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return "(no /proc)"
    return " ".join(ln for ln in lines if ln.startswith(("SigBlk", "SigIgn", "SigCgt")))


def test_ctrl_c_prints_the_command_that_continues_and_that_command_finishes(tmp_path):
    def slow(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        time.sleep(0.2)
        return reply

    with BaselineServer(reply_hook=slow) as server:
        url = server.start()
        args = ["hintbench", "record", "--model", "openai:baseline-greedy", "--base-url", url,
                "--suite", "random", "--max-feedback", "1", "--run-id", "int"]
        proc = subprocess.Popen(args, cwd=tmp_path, env=cli_env(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True,
                                preexec_fn=_as_from_a_terminal)
        run_json = tmp_path / "cassettes" / "int" / "run.json"
        while proc.poll() is None:  # bounded by progress: until an episode is recorded
            try:
                if json.loads(run_json.read_text())["episodes"]:
                    break
            except (OSError, ValueError, KeyError):
                pass
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()[1]
        signals = _signal_state(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        _, err = proc.communicate()
        assert proc.returncode == 130, f"{signals}\n{err[-2000:]}"
        assert "interrupted: " in err and " episodes recorded in cassettes/int (kept)" in err
        line = next(ln.strip() for ln in err.splitlines() if ln.strip().startswith("hintbench "))
        assert line == " ".join([*args, "--resume"])
        # The printed command continues the run to its end.
        server.reply_hook = None
        done = subprocess.run(["bash", "-c", line], cwd=tmp_path, env=cli_env(),
                              capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "recorded cassettes/int" in done.stdout
