"""Record through the real openai SDK against serve-baseline, stop it, replay offline."""

from __future__ import annotations

import gzip
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.errors import BadInputError, CheckFailedError
from benchmark.providers.baseline_server import BaselineServer, FaultConfig
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
from benchmark.recording.replay import replay_run
from benchmark.runs.config import PRESETS, RunConfig

FAST = RetryPolicy(max_retries=6, backoff_base_s=0.01, backoff_max_s=0.05,
                   retry_after_cap_s=0.05, timeout_s=0.6)
ROOT = Path(__file__).resolve().parents[1]


def cfg(model: str = "openai:baseline-greedy", **kw) -> RunConfig:
    kw.setdefault("problems", ("easy", "box", "rand-k2-03"))
    kw.setdefault("trials", 2)
    kw.setdefault("max_feedback", 3)
    return RunConfig(model=model, **kw)


def record(tmp_path: Path, config: RunConfig, url: str, run_id: str = "r", **kw):
    return record_run(config, run_id=run_id, base_url=url, cassettes=tmp_path / "cassettes",
                      out=tmp_path / "runs" / run_id, policy=kw.pop("policy", FAST), **kw)


def all_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file())


def test_record_then_replay_offline_reproduces_exactly(tmp_path, monkeypatch):
    config = cfg(hints=PRESETS["all"], preset="all")
    with BaselineServer() as server:
        url = server.start()
        doc = record(tmp_path, config, url)
    assert doc["status"] == "complete" and len(doc["episodes"]) == 6
    folder = tmp_path / "cassettes" / "r"
    cassettes = sorted(folder.glob("*/trial-*.json.gz"))
    assert len(cassettes) == 6
    # A silent vcrpy bypass would record nothing: every cassette must hold exchanges.
    from benchmark.cassettes import cassette_interactions

    for c in cassettes:
        assert cassette_interactions(c), c
    assert list((folder / "images").glob("*.png"))
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    replayed = replay_run(folder, out=tmp_path / "replay")  # the server is gone
    assert replayed["episodes"] == doc["episodes"]
    assert replayed["results"] == doc["results"]
    assert doc["recording"]["models_reported"] == ["baseline-greedy"]


def test_playback_runs_the_whole_filter_chain_without_vcrpys_copies():
    """OrderedPlayback calls hintbench's filters itself, on a shallow copy of a live request and
    in place on a stored exchange: the same as vcrpy's chain only while make_vcr configures no
    filter of vcrpy's own, which this pins."""
    from vcr.request import Request

    from benchmark import cassettes

    v = cassettes.make_vcr(record=False)
    assert (v.filter_headers, v.filter_query_parameters, v.filter_post_data_parameters,
            v.ignore_hosts, v.ignore_localhost) == ((), (), (), (), False)
    assert v.before_record_request is cassettes.before_record_request
    assert v.before_record_response is cassettes.before_record_response
    live = Request("POST", "http://h/v1/chat?key=abc", b'{"b": 1, "a": 2}',
                   {"Authorization": "Bearer x", "Content-Type": "application/json"})
    filtered = cassettes.before_record_request(cassettes._copy_request(live))
    assert filtered is not live and filtered.body == b'{"a":2,"b":1}'
    assert "authorization" not in {h.lower() for h in filtered.headers}
    assert live.headers["Authorization"] == "Bearer x" and live.uri.endswith("key=abc")
    assert live.body == b'{"b": 1, "a": 2}'


_HEADER_NAMES = ("content-type", "Content-Type", "CONTENT-TYPE", "authorization", "x-api-key",
                 "x-goog-api-key", "user-agent", "x-stainless-os", "cookie", "Accept")


@settings(max_examples=60, deadline=None)
@given(headers=st.dictionaries(st.sampled_from(_HEADER_NAMES), st.text(min_size=1, max_size=12),
                               max_size=6),
       query=st.sampled_from(("", "?key=abc", "?alt=sse&key=abc", "?a=1&b=&key=", "?a=%20b")),
       body=st.dictionaries(st.sampled_from(("model", "messages", "b", "a")),
                            st.one_of(st.integers(), st.text(max_size=8)), max_size=4))
def test_the_playback_copy_filters_to_what_a_full_copy_filters_to(headers, query, body):
    """`_copy_request` carries only the headers the filter keeps; filtered, it is the full
    copy's result (header names compared case-blind: no matcher reads headers)."""
    import copy

    from vcr.request import Request

    from benchmark import cassettes

    live = Request("POST", f"http://h:1/v1/chat/completions{query}",
                   json.dumps(body).encode(), headers)
    lean = cassettes.before_record_request(cassettes._copy_request(live))
    full = cassettes.before_record_request(copy.deepcopy(live))
    assert (lean.method, lean.uri, lean.body) == (full.method, full.uri, full.body)
    assert {k.lower(): v for k, v in lean.headers.items()} == \
        {k.lower(): v for k, v in full.headers.items()}
    assert "key=" not in lean.uri
    assert dict(live.headers) == dict(Request("POST", "u", b"", headers).headers)  # untouched


def test_only_patchers_of_libraries_that_are_not_installed_are_skipped():
    import importlib.util

    from vcr.patch import PATCHER_NAMES

    from benchmark import cassettes

    skipped = cassettes.absent_patchers()
    assert set(skipped) <= set(PATCHER_NAMES)
    assert not {"httplib", "requests", "urllib3", "httpx2"} & set(skipped)
    for name in skipped:
        assert all(importlib.util.find_spec(m) is None for m in cassettes._OPTIONAL_PATCHERS[name])
    for name, modules in cassettes._OPTIONAL_PATCHERS.items():
        if any(importlib.util.find_spec(m) is not None for m in modules):
            assert name not in skipped
    assert cassettes.make_vcr(record=False).skip_patchers == skipped


def test_identical_exchanges_are_stored_once(tmp_path):
    with BaselineServer() as server:
        record(tmp_path, cfg(trials=3), server.start())
    folder = tmp_path / "cassettes" / "r"
    refs = []
    for c in folder.glob("*/trial-*.json.gz"):
        refs += json.loads(gzip.decompress(c.read_bytes()))["interactions"]
    blobs = list((folder / "interactions").glob("*.json.gz"))
    assert len(blobs) == len(set(refs)) < len(refs)  # deterministic trials share exchanges


def test_no_secret_reaches_disk_and_a_dummy_key_replays(tmp_path, monkeypatch):
    secret = "sk-test-" + "s3cr3t" * 8
    monkeypatch.setenv("OPENAI_API_KEY", secret)
    with BaselineServer() as server:
        record(tmp_path, cfg(problems=("easy",), trials=1), server.start())
    for f in all_files(tmp_path):
        data = f.read_bytes()
        if f.suffix == ".gz":
            data = gzip.decompress(data)
        assert secret.encode() not in data, f
        assert b"authorization" not in data.lower() and b"bearer" not in data.lower(), f
    monkeypatch.setenv("OPENAI_API_KEY", "sk-another-dummy-key-0000")
    replay_run(tmp_path / "cassettes" / "r", out=None)


def test_recording_under_faults_completes_and_replays(tmp_path):
    faults = FaultConfig(rate=0.35, seed=3, slow_s=1.2, retry_after_cap=0)
    config = cfg(problems=("easy", "wall", "box", "rand-k1-00"), trials=2)
    with BaselineServer(faults=faults) as server:
        doc = record(tmp_path, config, server.start())
        injected = server.stats()
    assert len([k for k, v in injected["faults"].items() if v]) >= 3  # several kinds were hit
    assert doc["status"] == "complete"
    for e in doc["episodes"]:
        # 7 attempts at a 35% fault rate: running out of retries is possible but rare.
        assert e["outcome"] in ("success", "failure", "error")
    assert sum(e["outcome"] != "error" for e in doc["episodes"]) >= 6
    replayed = replay_run(tmp_path / "cassettes" / "r", out=None)
    assert replayed["episodes"] == doc["episodes"]


def test_retries_running_out_end_in_error_and_replay_reproduces_it(tmp_path):
    policy = RetryPolicy(max_retries=2, backoff_base_s=0.01, backoff_max_s=0.01,
                         retry_after_cap_s=0.01, timeout_s=0.5)
    for kinds in (("500",), ("slow",), ("empty",)):
        # Three faults spend the first episode's retries; the second episode is then measured.
        faults = FaultConfig(rate=1.0, seed=1, kinds=kinds, slow_s=1.0, retry_after_cap=0,
                             max_faults=3)
        run_id = f"fail-{kinds[0]}"
        with BaselineServer(faults=faults) as server:
            doc = record(tmp_path, cfg(problems=("easy", "wall"), trials=1), server.start(),
                         run_id, policy=policy)
        assert [e["outcome"] for e in doc["episodes"]][0] == "error", kinds
        assert doc["status"] == "complete" and doc["episodes"][1]["outcome"] != "error"
        replayed = replay_run(tmp_path / "cassettes" / run_id, out=None)
        assert replayed["episodes"] == doc["episodes"]


def test_a_run_of_only_errors_stays_incomplete_and_resumes(tmp_path):
    """An HTTP 400 for every request: nothing was measured, so the run is not sealed; replay
    refuses it; --resume (once the cause is fixed) records it again and completes it."""
    with BaselineServer() as server:
        url = server.start()
        doc = record(tmp_path, cfg(model="openai:nope", problems=("easy",), trials=1), url)
        folder = tmp_path / "cassettes" / "r"
        assert doc["status"] == "incomplete" and doc["episodes"][0]["outcome"] == "error"
        assert doc["episodes"][0]["n_proposals"] == 0
        assert not (folder / "files.json").exists()
        with pytest.raises(BadInputError, match="unfinished recording"):
            replay_run(folder, out=None)
        again = record(tmp_path, cfg(model="openai:nope", problems=("easy",), trials=1), url,
                       resume=True)
        assert again["status"] == "incomplete"


def test_existing_run_id_needs_resume_and_the_same_config(tmp_path):
    with BaselineServer() as server:
        url = server.start()
        record(tmp_path, cfg(problems=("easy",), trials=1), url)
        with pytest.raises(BadInputError, match="--resume"):
            record(tmp_path, cfg(problems=("easy",), trials=1), url)
        with pytest.raises(BadInputError, match=r"recorded with other settings \(--hints: "
                                                r"recorded collision, requested text\)"):
            record(tmp_path, cfg(problems=("easy",), trials=1, hints=PRESETS["text"],
                                 preset="text"), url, resume=True)


def test_max_calls_stops_cleanly_and_resume_finishes(tmp_path):
    with BaselineServer() as server:
        url = server.start()
        doc = record(tmp_path, cfg(), url, max_calls=3)
        assert doc["status"] == "incomplete" and 0 < len(doc["episodes"]) < 6
        doc = record(tmp_path, cfg(), url, resume=True)
    assert doc["status"] == "complete" and len(doc["episodes"]) == 6
    assert replay_run(tmp_path / "cassettes" / "r", out=None)["results"] == doc["results"]


def test_worker_processes_give_the_same_run_as_one_process(tmp_path):
    with BaselineServer() as server:
        url = server.start()
        one = record(tmp_path, cfg(), url, "one")
        two = record(tmp_path, cfg(), url, "two", jobs=2)
    assert one["episodes"] == two["episodes"] and one["results"] == two["results"]
    a, b = tmp_path / "cassettes" / "one", tmp_path / "cassettes" / "two"
    for f in a.rglob("*.gz"):
        assert f.read_bytes() == (b / f.relative_to(a)).read_bytes(), f
    assert replay_run(b, out=None, jobs=2)["results"] == two["results"]


def _edit_run_json(folder: Path, edit) -> None:  # type: ignore[no-untyped-def]
    doc = json.loads((folder / "run.json").read_text())
    edit(doc)
    (folder / "run.json").write_text(json.dumps(doc))


def test_replay_refuses_other_request_affecting_versions(tmp_path):
    with BaselineServer() as server:
        record(tmp_path, cfg(problems=("easy",), trials=1), server.start())
    folder = tmp_path / "cassettes" / "r"
    _edit_run_json(folder, lambda d: d["manifest"]["packages"].update(openai="0.0.1"))
    with pytest.raises(CheckFailedError, match="pip install openai==0.0.1"):
        replay_run(folder, out=None)
    _edit_run_json(folder, lambda d: d["manifest"].update(benchmark_version="0"))
    with pytest.raises(CheckFailedError, match="benchmark_version 0"):
        replay_run(folder, out=None)


def test_an_edited_response_changes_the_replayed_score(tmp_path):
    with BaselineServer() as server:
        record(tmp_path, cfg(problems=("easy",), trials=1), server.start())
    folder = tmp_path / "cassettes" / "r"
    doc = json.loads((folder / "run.json").read_text())
    assert doc["episodes"][0]["N"] == 2
    # Make the first response the second one's (valid) path: the episode now succeeds at N = 1.
    from benchmark.cassettes import canonical_json

    cassette = folder / "easy" / "trial-0.json.gz"
    refs = json.loads(gzip.decompress(cassette.read_bytes()))["interactions"]
    blobs = [json.loads(gzip.decompress((folder / "interactions" / f"{r}.json.gz").read_bytes()))
             for r in refs]
    blobs[0]["response"] = blobs[1]["response"]
    import hashlib

    text = canonical_json(blobs[0]).encode()
    sha = hashlib.sha256(text).hexdigest()
    (folder / "interactions" / f"{sha}.json.gz").write_bytes(gzip.compress(text))
    refs[0] = sha
    cassette.write_bytes(gzip.compress(json.dumps(
        {"format": "hintbench-cassette", "version": 1, "interactions": refs}).encode()))
    with pytest.raises(CheckFailedError, match="episode easy trial 0 replays to success \\(N=1"):
        replay_run(folder, out=None)


def test_image_drift_is_named(tmp_path, monkeypatch):
    with BaselineServer() as server:
        record(tmp_path, cfg(problems=("easy",), trials=1, hints=PRESETS["all"], preset="all"),
               server.start())
    import benchmark.hints.image as image

    real = image.render_map

    def drifted(problem, path=None, *, size=384):  # type: ignore[no-untyped-def]
        return real(problem, path, size=size - 1)  # other pixels

    monkeypatch.setattr(image, "render_map", drifted)
    with pytest.raises(CheckFailedError, match="image drift: episode easy trial 0, turn 1"):
        replay_run(tmp_path / "cassettes" / "r", out=None)


def test_a_changed_prompt_is_a_request_mismatch_with_a_diff(tmp_path, monkeypatch):
    with BaselineServer() as server:
        record(tmp_path, cfg(problems=("easy",), trials=1), server.start())
    import benchmark.loop as loop

    real = loop.render_feedback

    def edited(*args, **kwargs):  # type: ignore[no-untyped-def]
        return real(*args, **kwargs).replace("hits obstacle", "touches obstacle")

    monkeypatch.setattr(loop, "render_feedback", edited)
    with pytest.raises(CheckFailedError, match="(?s)request mismatch: episode easy trial 0, "
                       "turn 2.*touches obstacle"):
        replay_run(tmp_path / "cassettes" / "r", out=None)


def _cli(*args: str, **kw) -> subprocess.Popen:  # type: ignore[no-untyped-def]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "benchmark", *args], cwd=kw.get("cwd"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def test_sigkill_then_resume_loses_and_duplicates_nothing(tmp_path):
    args = ["record", "--model", "openai:baseline-greedy", "--suite", "random", "--hints",
            "collision", "--run-id", "k", "--cassettes", str(tmp_path / "c"), "--out",
            str(tmp_path / "o"), "--quiet"]
    with BaselineServer() as server:
        url = server.start()
        proc = _cli(*args, "--base-url", url)
        run_json = tmp_path / "c" / "k" / "run.json"
        deadline = time.time() + 60
        while time.time() < deadline:
            if run_json.exists():
                try:
                    if len(json.loads(run_json.read_text())["episodes"]) >= 5:
                        break
                except ValueError:
                    pass
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        partial = json.loads(run_json.read_text())
        assert partial["status"] == "incomplete" and 5 <= len(partial["episodes"]) < 100
        resumed = _cli(*args, "--base-url", url, "--resume")
        out, err = resumed.communicate(timeout=300)
        assert resumed.returncode == 0, err
    doc = json.loads(run_json.read_text())
    keys = [(e["problem"], e["trial"]) for e in doc["episodes"]]
    assert doc["status"] == "complete" and len(keys) == len(set(keys)) == 100
    assert len(list((tmp_path / "c" / "k").glob("*/trial-*.json.gz"))) == 100
    assert replay_run(tmp_path / "c" / "k", out=None)["results"] == doc["results"]


def test_cli_record_dry_run_and_errors(tmp_path, capsys):
    from benchmark.cli import main

    def run(*args: str) -> tuple[int, str, str]:
        with pytest.raises(SystemExit) as exc:
            main(list(args))
        out = capsys.readouterr()
        return exc.value.code, out.out, out.err

    code, out, _ = run("record", "--model", "openai:gpt-4o-2024-08-06", "--suite", "handcrafted",
                       "--run-id", "x", "--dry-run")
    assert code == 0 and "100 episodes, at most 2100 calls" in out
    code, _, err = run("record", "--model", "baseline:greedy", "--suite", "random", "--run-id",
                       "x", "--cassettes", str(tmp_path))
    assert code == 2 and "needs an HTTP provider" in err
    code, _, err = run("replay", str(tmp_path / "nothing"))
    assert code == 2 and "not a recorded run" in err


def test_chat_protocol_with_images_records_and_replays(tmp_path):
    config = cfg(protocol="chat", hints=PRESETS["all"], preset="all", problems=("wall", "maze"),
                 trials=1)
    with BaselineServer() as server:
        doc = record(tmp_path, config, server.start())
    assert replay_run(tmp_path / "cassettes" / "r", out=None)["episodes"] == doc["episodes"]


def test_a_repeated_exchange_loads_as_its_own_copy(tmp_path):
    """The persister hands vcrpy decoded exchanges (no text round trip); vcrpy converts each
    response in place, so an exchange a cassette lists twice must come back as two objects."""
    import hashlib

    from benchmark import cassettes

    exchange = {"request": {"method": "POST", "uri": "http://h/v1/chat/completions",
                            "body": '{"a":1}', "headers": {"Content-Type": ["application/json"]}},
                "response": {"status": {"code": 200, "message": "OK"},
                             "headers": {"Content-Type": ["application/json"]},
                             "body": {"string": '{"ok":true}'}}}
    text = cassettes.canonical_json(exchange).encode("utf-8")
    sha = hashlib.sha256(text).hexdigest()
    (tmp_path / "interactions").mkdir()
    (tmp_path / "interactions" / f"{sha}.json.gz").write_bytes(gzip.compress(text))
    (tmp_path / "easy").mkdir()
    path = tmp_path / "easy" / "trial-0.json.gz"
    doc = {"format": cassettes.FORMAT, "version": 1, "interactions": [sha, sha]}
    path.write_bytes(gzip.compress(cassettes.canonical_json(doc).encode("utf-8")))
    requests, responses = cassettes.HintbenchPersister.load_cassette(path, None)
    assert [r.uri for r in requests] == ["http://h/v1/chat/completions"] * 2
    assert requests[0].body == requests[1].body == b'{"a":1}'
    assert responses[0] is not responses[1] and responses[0] == responses[1]
    assert responses[0]["body"]["string"] == b'{"ok":true}'
