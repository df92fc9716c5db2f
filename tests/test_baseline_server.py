"""The OpenAI-compatible baseline server, through the real openai SDK and raw httpx2."""

from __future__ import annotations

import base64
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx2
import openai
import pytest
from openai import OpenAI

from benchmark.checker import check_path
from benchmark.hints.image import render_map
from benchmark.problems.suites import get_problem
from benchmark.prompts.parser import parse_response
from benchmark.prompts.render import render_initial
from benchmark.providers.baseline_server import (
    FAULT_KINDS,
    MODEL_IDS,
    RETRYABLE_FAULT_KINDS,
    BaselineServer,
    FaultConfig,
    ServeError,
    resolve_model,
)

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = get_problem("easy")
PROMPT = render_initial(PROBLEM, workspace=True, image=False)


@pytest.fixture(scope="module")
def server():
    with BaselineServer() as s:
        yield s


def _client(url: str, timeout: float = 10) -> OpenAI:
    return OpenAI(api_key="dummy", base_url=url, max_retries=0, timeout=timeout)


@pytest.fixture(scope="module")
def client(server):
    with _client(server.url) as c:
        yield c


def _user(content) -> list[dict]:
    return [{"role": "user", "content": content}]


def _is_valid(text: str) -> bool:
    return check_path(PROBLEM, list(parse_response(text))).valid


def _faulty(kind: str, **kw) -> BaselineServer:
    return BaselineServer(faults=FaultConfig(rate=1.0, seed=0, kinds=(kind,), **kw))


def test_oracle_solves_through_the_openai_sdk(client):
    r = client.chat.completions.create(model="baseline-oracle", messages=_user(PROMPT))
    text = r.choices[0].message.content
    assert "new_path =" in text and _is_valid(text)
    assert r.model == "baseline-oracle" and r.object == "chat.completion" and r.created == 0
    assert r.choices[0].finish_reason == "stop" and r.system_fingerprint == "hintbench-baseline"
    assert r.id.startswith("chatcmpl-") and len(r.id) == len("chatcmpl-") + 24
    assert r.usage.prompt_tokens == -(-len(PROMPT) // 4)
    assert r.usage.completion_tokens == -(-len(text) // 4)
    assert r.usage.total_tokens == r.usage.prompt_tokens + r.usage.completion_tokens


def test_system_messages_and_text_parts_are_accepted(client):
    r = client.chat.completions.create(model="baseline-oracle", messages=[
        {"role": "system", "content": "You plan paths."},
        {"role": "user", "content": [{"type": "text", "text": PROMPT}]}])
    assert _is_valid(r.choices[0].message.content)


def test_image_parts_are_accepted(client):
    png = render_map(PROBLEM).png
    url = "data:image/png;base64," + base64.b64encode(png).decode()
    r = client.chat.completions.create(model="baseline-oracle", messages=_user([
        {"type": "text", "text": PROMPT}, {"type": "image_url", "image_url": {"url": url}}]))
    assert _is_valid(r.choices[0].message.content)


@pytest.mark.parametrize("url", ["data:image/png;base64,@@not base64@@",
                                 "data:image/png;base64," + base64.b64encode(b"not a png").decode(),
                                 "https://example.com/map.png"])
def test_a_broken_image_url_is_a_400(client, url):
    with pytest.raises(openai.BadRequestError) as e:
        client.chat.completions.create(model="baseline-oracle", messages=_user([
            {"type": "text", "text": PROMPT}, {"type": "image_url", "image_url": {"url": url}}]))
    assert e.value.status_code == 400 and e.value.body["type"] == "invalid_request_error"


def test_unknown_model_is_a_404(client):
    with pytest.raises(openai.NotFoundError) as e:
        client.chat.completions.create(model="gpt-4o", messages=_user(PROMPT))
    assert e.value.body["code"] == "model_not_found" and e.value.body["param"] == "model"


def test_malformed_requests_are_400s_with_openai_error_bodies(server):
    url = server.url + "/chat/completions"
    with httpx2.Client(timeout=10) as h:
        for body in (b"{not json", b"[]", json.dumps({"messages": _user(PROMPT)}).encode(),
                     json.dumps({"model": "baseline-oracle"}).encode(),
                     json.dumps({"model": "baseline-oracle", "messages": [{"role": "tool"}]}).encode(),
                     json.dumps({"model": "baseline-oracle", "messages": _user(PROMPT),
                                 "seed": "x"}).encode()):
            r = h.post(url, content=body, headers={"Content-Type": "application/json"})
            assert r.status_code == 400, body
            err = r.json()["error"]
            assert set(err) == {"message", "type", "param", "code"} and err["message"]
        r = h.post(server.root_url + "/v1/nowhere", json={})
        assert r.status_code == 404 and "error" in r.json()


def test_an_unreadable_prompt_is_a_400(client):
    with pytest.raises(openai.BadRequestError) as e:
        client.chat.completions.create(model="baseline-greedy", messages=_user("hello"))
    assert "problem" in e.value.message


def test_responses_are_byte_identical(client):
    def once():
        raw = client.chat.completions.with_raw_response.create(
            model="baseline-greedy", messages=_user(PROMPT), temperature=0.5, seed=3)
        return raw.content, dict(raw.headers)

    (b1, h1), (b2, h2) = once(), once()
    assert b1 == b2 and h1 == h2
    assert h1["date"] == "Thu, 01 Jan 1970 00:00:00 GMT" and h1["server"] == "hintbench-baseline"
    assert b1 == json.dumps(json.loads(b1), sort_keys=True, separators=(",", ":")).encode()
    assert json.loads(b1)["choices"][0]["logprobs"] is None


def test_the_path_without_v1_is_accepted(server):
    with httpx2.Client(timeout=10) as h:
        r = h.post(server.root_url + "/chat/completions",
                   json={"model": "baseline-straight", "messages": _user(PROMPT)})
    assert r.status_code == 200 and "new_path =" in r.json()["choices"][0]["message"]["content"]


def test_random_honours_the_seed(client):
    def text(seed):
        return client.chat.completions.create(model="baseline-random", messages=_user(PROMPT),
                                              seed=seed).choices[0].message.content

    assert text(1) == text(1)
    assert len({text(s) for s in range(4)}) > 1


def test_fine_tuned_names_map_to_baselines(client):
    name = "ft:gpt-4o-2024-08-06:hintbench:baseline-oracle:abc123"
    r = client.chat.completions.create(model=name, messages=_user(PROMPT))
    assert r.model == name and _is_valid(r.choices[0].message.content)
    assert resolve_model("ft:baseline-straight:org::x") == "straight"
    assert resolve_model("ft:gpt-4o:org:other:x") is None
    assert resolve_model("baseline:oracle") is None


def test_models_are_listed(client, server):
    assert [m.id for m in client.models.list()] == list(MODEL_IDS)
    assert client.models.retrieve("baseline-random").id == "baseline-random"
    with httpx2.Client(timeout=10) as h:
        r = h.get(server.root_url + "/health")
    assert r.status_code == 200 and r.text == "ok"


def test_fault_429_has_a_capped_retry_after():
    with _faulty("429", retry_after_cap=1) as s, _client(s.url) as c:
        with pytest.raises(openai.RateLimitError) as e:
            c.chat.completions.create(model="baseline-oracle", messages=_user(PROMPT))
        assert 0 <= int(e.value.response.headers["retry-after"]) <= 1
        assert e.value.body["code"] == "rate_limit_exceeded"
        assert s.stats()["faults"]["429"] == 1


def test_fault_500():
    with _faulty("500") as s, _client(s.url) as c:
        with pytest.raises(openai.InternalServerError):
            c.chat.completions.create(model="baseline-oracle", messages=_user(PROMPT))


def test_fault_truncated_body_is_not_json():
    with _faulty("truncated") as s, httpx2.Client(timeout=10) as h:
        r = h.post(s.url + "/chat/completions",
                   json={"model": "baseline-oracle", "messages": _user(PROMPT)})
        assert r.status_code == 200 and int(r.headers["content-length"]) == len(r.content)
        with pytest.raises(json.JSONDecodeError):
            json.loads(r.content)


def test_fault_empty_has_no_choices():
    with _faulty("empty") as s, _client(s.url) as c:
        r = c.chat.completions.create(model="baseline-oracle", messages=_user(PROMPT))
        assert r.choices == [] and r.model == "baseline-oracle"


def test_fault_slow_times_the_client_out():
    with _faulty("slow", slow_s=1.5) as s, _client(s.url, timeout=0.5) as c:
        t = time.monotonic()
        with pytest.raises(openai.APITimeoutError):
            c.chat.completions.create(model="baseline-oracle", messages=_user(PROMPT))
        assert time.monotonic() - t < 1.4
        assert s.stats()["faults"]["slow"] == 1


def _observed_faults(seed: int) -> tuple[list, list]:
    kinds = ("429", "500", "truncated", "empty")
    seen = []
    with BaselineServer(faults=FaultConfig(rate=0.5, seed=seed, kinds=kinds)) as s, \
            httpx2.Client(timeout=10) as h:
        for _ in range(20):
            r = h.post(s.url + "/chat/completions",
                       json={"model": "baseline-straight", "messages": _user(PROMPT)})
            if r.status_code in (429, 500):
                seen.append(str(r.status_code))
                continue
            try:
                data = json.loads(r.content)
            except json.JSONDecodeError:
                seen.append("truncated")
                continue
            seen.append("empty" if data["choices"] == [] else None)
        return seen, s.stats()["sequence"]


def test_the_fault_sequence_is_reproducible():
    seen, sequence = _observed_faults(7)
    assert seen == sequence
    assert _observed_faults(7)[0] == seen
    assert None in seen and len(set(seen)) >= 3
    assert _observed_faults(8)[0] != seen


def test_requests_that_fail_anyway_draw_no_fault():
    with _faulty("500") as s, _client(s.url) as c:
        with pytest.raises(openai.NotFoundError):
            c.chat.completions.create(model="nope", messages=_user(PROMPT))
        st = s.stats()
        assert st["chat_requests"] == 1 and st["draws"] == 0 and st["faults"]["500"] == 0


def test_bad_configurations_are_refused():
    with pytest.raises(ServeError):
        BaselineServer("0.0.0.0")
    with pytest.raises(Exception, match="unknown fault kind"):
        FaultConfig(rate=1, kinds=("teapot",))
    with pytest.raises(Exception, match="between 0 and 1"):
        FaultConfig(rate=2)
    assert FaultConfig.parse_kinds("all") == RETRYABLE_FAULT_KINDS == FAULT_KINDS[:-1]
    assert FaultConfig.parse_kinds("429, slow") == ("429", "slow")


def test_a_port_in_use_is_a_serve_error(server):
    with pytest.raises(ServeError, match="cannot listen"):
        BaselineServer(port=server.port).start()


def _spawn(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "benchmark", "serve-baseline", *args],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def test_cli_serves_until_sigterm():
    proc = _spawn("--port", "0")
    try:
        line = proc.stdout.readline()
        assert line.startswith("serving OpenAI-compatible baselines on http://127.0.0.1:"), line
        url = line.split(" on ", 1)[1].split()[0]
        assert url.endswith("/v1") and "baseline-oracle" in line
        with httpx2.Client(timeout=10) as h:
            assert h.get(url.removesuffix("/v1") + "/health").text == "ok"
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and "Traceback" not in err, err


def test_cli_port_in_use_and_non_loopback_exit_2(server):
    for args in (("--port", str(server.port)), ("--host", "0.0.0.0")):
        proc = _spawn(*args)
        out, err = proc.communicate(timeout=20)
        assert proc.returncode == 2, (args, err)
        assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
