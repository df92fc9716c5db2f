"""The three HTTP providers (openai, anthropic, gemini) through their real SDKs.

Everything runs against `BaselineServer` on 127.0.0.1 or an httpx2 MockTransport: no real provider
is ever contacted. Each provider records a tiny run, the server stops, and the run replays offline
with no key; faults, running out of retries, an unknown model, secrets and image parts are checked
on the stored exchanges themselves.
"""

from __future__ import annotations

import base64
import gzip
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx2
import pytest

from benchmark.cassettes import IMAGE_REF, SECRET_ENV_VARS, before_record_request, cassette_interactions
from benchmark.errors import BadInputError
from benchmark.hints.image import render_map
from benchmark.problems.suites import get_problem
from benchmark.prompts.render import render_initial
from benchmark.providers import anthropic_provider as ap
from benchmark.providers import gemini_provider as gp
from benchmark.providers.base import ImagePart, Message, ModelRequest, ProviderError
from benchmark.providers.baseline_server import BaselineServer, FaultConfig
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
from benchmark.recording.replay import replay_run
from benchmark.runs.config import PRESETS, RunConfig

FAST = RetryPolicy(max_retries=6, backoff_base_s=0.01, backoff_max_s=0.05,
                   retry_after_cap_s=0.05, timeout_s=0.6)
NO_WAIT = RetryPolicy(max_retries=3, backoff_base_s=0.0, backoff_max_s=0.0, retry_after_cap_s=0.0,
                      timeout_s=5)


@dataclass(frozen=True)
class Provider:
    name: str
    key_var: str
    secret: str

    def model(self, model: str = "baseline-greedy") -> str:
        return f"{self.name}:{model}"

    def url(self, server: BaselineServer) -> str:
        return {"openai": server.url, "anthropic": server.anthropic_url,
                "gemini": server.gemini_url}[self.name]

    def endpoint_path(self, model: str = "baseline-greedy") -> str:
        return {"openai": "/v1/chat/completions", "anthropic": "/v1/messages",
                "gemini": f"/v1beta/models/{model}:generateContent"}[self.name]


PROVIDERS = {
    "openai": Provider("openai", "OPENAI_API_KEY", "sk-test-" + "0penai5ecret" * 4),
    "anthropic": Provider("anthropic", "ANTHROPIC_API_KEY", "sk-ant-test-" + "s3cr3t" * 8),
    "gemini": Provider("gemini", "GEMINI_API_KEY", "AIza-test-" + "g3m1n1k3y" * 5),
}
ALL = pytest.mark.parametrize("provider", list(PROVIDERS.values()), ids=list(PROVIDERS))


@pytest.fixture(autouse=True)
def _no_keys(monkeypatch):
    for var in SECRET_ENV_VARS:
        monkeypatch.delenv(var, raising=False)


def cfg(provider: Provider, model: str = "baseline-greedy", **kw: Any) -> RunConfig:
    kw.setdefault("problems", ("easy", "box"))
    kw.setdefault("trials", 1)
    kw.setdefault("max_feedback", 3)
    return RunConfig(model=provider.model(model), **kw)


def record(tmp_path: Path, config: RunConfig, url: str, run_id: str = "r", **kw: Any) -> dict:
    return record_run(config, run_id=run_id, base_url=url, cassettes=tmp_path / "cassettes",
                      out=tmp_path / "runs" / run_id, policy=kw.pop("policy", FAST), **kw)


def exchanges(folder: Path) -> list[dict[str, Any]]:
    out = []
    for c in sorted(folder.glob("*/trial-*.json.gz")):
        out += cassette_interactions(c)
    return out


def image_refs(provider: Provider, body: dict[str, Any]) -> list[str]:
    """The image digests of a stored request, read from the provider's own part format."""
    refs: list[str] = []
    if provider.name == "openai":
        for m in body["messages"]:
            for part in m["content"] if isinstance(m["content"], list) else []:
                if part["type"] == "image_url":
                    refs.append(part["image_url"]["url"])
    elif provider.name == "anthropic":
        for m in body["messages"]:
            for block in m["content"] if isinstance(m["content"], list) else []:
                if block["type"] == "image":
                    assert set(block["source"]) == {"type", "media_type", "data"}
                    assert block["source"]["type"] == "base64"
                    assert block["source"]["media_type"] == "image/png"
                    refs.append(block["source"]["data"])
    else:
        for c in body["contents"]:
            for part in c["parts"]:
                if "inlineData" in part:
                    assert part["inlineData"]["mime_type"] == "image/png"
                    refs.append(part["inlineData"]["data"])
    assert all(r.startswith(IMAGE_REF) for r in refs), refs
    return [r.removeprefix(IMAGE_REF) for r in refs]


# --- record, stop, replay offline ---------------------------------------------------------------


@ALL
def test_record_then_replay_offline_with_images_and_no_secret_on_disk(provider, tmp_path,
                                                                      monkeypatch):
    monkeypatch.setenv(provider.key_var, provider.secret)
    config = cfg(provider, hints=PRESETS["all"], preset="all")
    with BaselineServer() as server:
        doc = record(tmp_path, config, provider.url(server))
        requests = server.stats()["chat_requests"]
    assert doc["status"] == "complete" and len(doc["episodes"]) == 2
    assert doc["recording"]["models_reported"] == ["baseline-greedy"]
    folder = tmp_path / "cassettes" / "r"
    stored = exchanges(folder)
    assert len(stored) == requests > 0  # every request recorded; vcrpy did not miss the SDK

    # Images travel in the provider's own part format, as digests whose PNGs are stored once.
    digests = set()
    for ex in stored:
        assert ex["request"]["uri"].endswith(provider.endpoint_path())
        assert ex["request"]["headers"] == {"content-type": ["application/json"]}
        digests.update(image_refs(provider, json.loads(ex["request"]["body"])))
    assert digests and all((folder / "images" / f"{d}.png").is_file() for d in digests)

    # No key, no key-carrying header name, no `key=` in a stored URI, no raw image.
    for f in sorted(p for p in tmp_path.rglob("*") if p.is_file()):
        data = f.read_bytes()
        if f.suffix == ".gz":
            data = gzip.decompress(data)
        low = data.lower()
        assert provider.secret.encode() not in data, f
        for needle in (b"x-api-key", b"x-goog-api-key", b"authorization", b"bearer"):
            assert needle not in low, (f, needle)
        assert b"ivborw0kggo" not in low, f  # base64 PNG magic
    assert not any("key=" in ex["request"]["uri"] for ex in stored)

    monkeypatch.delenv(provider.key_var)
    replayed = replay_run(folder, out=tmp_path / "replay")  # the server is gone, no key is set
    assert replayed["episodes"] == doc["episodes"]
    assert replayed["results"] == doc["results"]


@ALL
def test_recording_under_faults_completes_and_replays(provider, tmp_path):
    faults = FaultConfig(rate=0.3, seed=1, slow_s=1.2, retry_after_cap=0)
    config = cfg(provider, problems=("easy", "wall", "box"), trials=2)
    with BaselineServer(faults=faults) as server:
        doc = record(tmp_path, config, provider.url(server))
        injected = server.stats()["faults"]
    assert doc["status"] == "complete"
    assert injected["slow"] >= 1 and len([k for k, v in injected.items() if v]) >= 4
    assert sum(e["outcome"] != "error" for e in doc["episodes"]) >= 5
    replayed = replay_run(tmp_path / "cassettes" / "r", out=None)
    assert replayed["episodes"] == doc["episodes"]
    assert replayed["results"] == doc["results"]


@ALL
@pytest.mark.parametrize("kind", ["slow", "empty"])
def test_running_out_of_retries_is_an_error_that_replays(provider, kind, tmp_path):
    policy = RetryPolicy(max_retries=1, backoff_base_s=0.0, backoff_max_s=0.0,
                         retry_after_cap_s=0.0, timeout_s=0.5)
    # Two faults: the first episode's first request and its one retry; then none, so the
    # second episode is measured and the run completes with one error episode.
    faults = FaultConfig(rate=1.0, seed=1, kinds=(kind,), slow_s=1.0, max_faults=2)
    with BaselineServer(faults=faults) as server:
        doc = record(tmp_path, cfg(provider, problems=("easy", "wall"), max_feedback=0),
                     provider.url(server), policy=policy)
        assert server.stats()["faults"][kind] == 2  # one retry, then give up
    assert [e["outcome"] for e in doc["episodes"]][:1] == ["error"]
    assert doc["status"] == "complete" and doc["episodes"][1]["outcome"] != "error"
    folder = tmp_path / "cassettes" / "r"
    stored = cassette_interactions(folder / "easy" / "trial-0.json.gz")
    assert len(stored) == 1  # the retried attempt left no trace
    status = stored[0]["response"]["status"]["code"]
    if kind == "slow":  # no response to keep: the synthetic marker, at the SDK's own URL
        assert status == 599
        assert stored[0]["request"]["uri"].endswith(provider.endpoint_path())
    else:
        assert status == 200
    assert replay_run(folder, out=None)["episodes"] == doc["episodes"]


@ALL
def test_an_unknown_model_is_an_error_at_once_stored_and_left_incomplete(provider, tmp_path):
    with BaselineServer() as server:
        doc = record(tmp_path, cfg(provider, "nope", problems=("easy",)), provider.url(server))
        assert server.stats()["chat_requests"] == 1  # a 404 is never retried
    episode = doc["episodes"][0]
    assert episode["outcome"] == "error" and episode["n_proposals"] == 0
    # Nothing was measured: the run is not sealed, and replay refuses it until it is resumed.
    assert doc["status"] == "incomplete"
    folder = tmp_path / "cassettes" / "r"
    assert not (folder / "files.json").exists()
    [ex] = exchanges(folder)
    assert ex["response"]["status"]["code"] == 404
    body = json.loads(ex["response"]["body"]["string"])
    if provider.name == "anthropic":
        assert body["type"] == "error" and body["error"]["type"] == "not_found_error"
    elif provider.name == "gemini":
        assert body["error"]["code"] == 404 and body["error"]["status"] == "NOT_FOUND"
    else:
        assert body["error"]["code"] == "model_not_found"
    with pytest.raises(BadInputError, match="unfinished recording .*1 ended in a provider error"):
        replay_run(folder, out=None)


@pytest.mark.parametrize("provider", [PROVIDERS["anthropic"], PROVIDERS["gemini"]],
                         ids=["anthropic", "gemini"])
def test_a_real_endpoint_needs_a_key_named_in_the_error(provider, tmp_path, monkeypatch):
    for var in SECRET_ENV_VARS:
        monkeypatch.delenv(var, raising=False)
    with pytest.raises(BadInputError, match=provider.key_var):
        record(tmp_path, cfg(provider), None)  # the provider's own API
    assert not (tmp_path / "cassettes").exists()


# --- the request builders (pure) ----------------------------------------------------------------

MAP = render_map(get_problem("easy"))
IMAGE = ImagePart(png=MAP.png, digest=MAP.digest, width=MAP.width, height=MAP.height)
TURNS = (Message("user", "plan", (IMAGE,)), Message("assistant", "new_path = []"),
         Message("user", "again"))
# A first turn the baselines can read (the server answers 400 to a prompt it cannot parse).
ASK = ModelRequest((Message("user", render_initial(get_problem("easy"), workspace=True, image=True),
                            (IMAGE,)),))


def test_anthropic_request_body():
    body = ap.request_body("claude-x", ModelRequest(TURNS))
    assert body["model"] == "claude-x" and body["max_tokens"] == ap.DEFAULT_MAX_TOKENS == 4096
    assert "temperature" not in body and "seed" not in body
    first, second, third = body["messages"]
    assert first["role"] == "user" and first["content"][0] == {"type": "text", "text": "plan"}
    assert first["content"][1] == {"type": "image", "source": {
        "type": "base64", "media_type": "image/png",
        "data": base64.b64encode(MAP.png).decode()}}
    assert second == {"role": "assistant", "content": "new_path = []"}
    assert third == {"role": "user", "content": "again"}
    body = ap.request_body("claude-x", ModelRequest(TURNS, temperature=0.0, max_tokens=77, seed=3))
    assert body["max_tokens"] == 77 and body["temperature"] == 0.0 and "seed" not in body


def test_gemini_request_body():
    body = gp.request_body(ModelRequest(TURNS))
    assert body["generationConfig"] == {}
    assert [c["role"] for c in body["contents"]] == ["user", "model", "user"]
    assert body["contents"][0]["parts"] == [
        {"text": "plan"},
        {"inlineData": {"data": base64.urlsafe_b64encode(MAP.png).decode(),
                        "mime_type": "image/png"}}]
    assert body["contents"][1]["parts"] == [{"text": "new_path = []"}]
    body = gp.request_body(ModelRequest(TURNS, temperature=0.5, max_tokens=9, seed=4))
    assert body["generationConfig"] == {"temperature": 0.5, "maxOutputTokens": 9, "seed": 4}
    assert gp.model_path("gemini-x") == "models/gemini-x"
    assert gp.model_path("tunedModels/t1") == "tunedModels/t1"


def test_reply_parsing():
    assert ap.parse_reply('{"content": []}') is None
    assert ap.parse_reply('{"content": [{"type": "thinking", "thinking": "hm"}]}') is None
    assert ap.parse_reply('{"content": [{"type": "text"') is None
    r = ap.parse_reply(json.dumps({"model": "m", "id": "msg_1", "content": [
        {"type": "thinking", "thinking": "hm"}, {"type": "text", "text": "a"},
        {"type": "text", "text": "b"}], "usage": {"input_tokens": 3, "output_tokens": 4}}))
    assert (r.text, r.usage, r.model_reported, r.extra) == (
        "ab", {"prompt": 3, "completion": 4}, "m", {"response_id": "msg_1"})
    assert gp.parse_reply('{"usageMetadata": {}}') is None
    assert gp.parse_reply('{"candidates": [{"finishReason": "SAFETY"}]}') is None
    r = gp.parse_reply(json.dumps({"candidates": [{"content": {"parts": [
        {"text": "x", "thought": True}, {"text": "y"}]}}], "modelVersion": "g",
        "usageMetadata": {"promptTokenCount": 5, "candidatesTokenCount": 6}}))
    assert (r.text, r.usage, r.model_reported) == ("y", {"prompt": 5, "completion": 6}, "g")


def test_gemini_retry_delay_is_read_from_the_error_body():
    body = json.dumps({"error": {"code": 429, "details": [
        {"@type": "type.googleapis.com/google.rpc.RetryInfo", "retryDelay": "12s"}]}})
    assert gp.retry_after({}, body) == "12"
    assert gp.retry_after({"retry-after": "3"}, body) == "3"
    assert gp.retry_after({}, "not json") is None


def test_keys_come_only_from_the_environment(monkeypatch):
    with pytest.raises(BadInputError, match="ANTHROPIC_API_KEY"):
        ap.AnthropicModel("m")
    with pytest.raises(BadInputError, match="GOOGLE_API_KEY or GEMINI_API_KEY"):
        gp.GeminiModel("m")
    assert ap.AnthropicModel("m", replay=True).client.api_key == "hintbench-no-key"
    assert gp.GeminiModel("m", base_url="http://localhost:1").client._api_client.api_key \
        == "hintbench-no-key"
    monkeypatch.setenv("GEMINI_API_KEY", "AIza-gemini-0000")
    assert gp.GeminiModel("m").client._api_client.api_key == "AIza-gemini-0000"
    monkeypatch.setenv("GOOGLE_API_KEY", "AIza-google-0000")  # wins, as in the SDK
    assert gp.GeminiModel("m").client._api_client.api_key == "AIza-google-0000"
    monkeypatch.setenv("ANTHROPIC_API_KEY", "sk-ant-0000")
    model = ap.AnthropicModel("m")
    assert model.client.api_key == "sk-ant-0000" and model.client.max_retries == 0
    assert model.name == "anthropic:m" and model.base_url == "https://api.anthropic.com"


# --- the SDKs on the wire (httpx2 MockTransport: nothing leaves the process) ---------------------


class Wire:
    """A MockTransport answering a fixed status and body, remembering each request."""

    def __init__(self, status: int = 200, body: Any = None, headers: dict[str, str] | None = None):
        self.status, self.body, self.headers = status, body, headers or {}
        self.requests: list[httpx2.Request] = []

    def __call__(self, request: httpx2.Request) -> httpx2.Response:
        self.requests.append(request)
        return httpx2.Response(self.status, json=self.body, headers=self.headers)


ANTHROPIC_OK = {"id": "msg_1", "type": "message", "role": "assistant", "model": "claude-x",
                "content": [{"type": "text", "text": "new_path = []"}], "stop_reason": "end_turn",
                "stop_sequence": None, "usage": {"input_tokens": 1, "output_tokens": 2}}
GEMINI_OK = {"candidates": [{"content": {"role": "model", "parts": [{"text": "new_path = []"}]},
                             "finishReason": "STOP", "index": 0}], "modelVersion": "gemini-x"}


def wired(provider: str, wire: Wire, policy: RetryPolicy = NO_WAIT) -> Any:
    client = httpx2.Client(transport=httpx2.MockTransport(wire))
    if provider == "anthropic":
        model = ap.AnthropicModel("claude-x", base_url="http://127.0.0.1:9", policy=policy,
                                  sleep=lambda s: None)
        model.client = model.client.with_options(http_client=client)
    else:
        model = gp.GeminiModel("gemini-x", base_url="http://127.0.0.1:9", policy=policy,
                               sleep=lambda s: None)
        assert isinstance(model.client._api_client._httpx_client, httpx2.Client)
        # a fresh SDK client (not the per-process cached one), its httpx2 client swapped
        model.client = gp._client.__wrapped__("hintbench-no-key", model.base_url, policy.timeout_s)
        model.client._api_client._httpx_client = client
    return model


@pytest.mark.parametrize("settings", [{}, {"temperature": 0.25, "max_tokens": 50, "seed": 7}])
def test_the_sdks_send_exactly_the_built_body_to_the_endpoint(settings):
    request = ModelRequest(TURNS, **settings)
    for provider, ok in (("anthropic", ANTHROPIC_OK), ("gemini", GEMINI_OK)):
        wire = Wire(200, ok)
        model = wired(provider, wire)
        reply = model.complete(request)
        assert reply.text == "new_path = []" and model.calls == 1
        [sent] = wire.requests
        assert str(sent.url) == model.endpoint_url()
        assert json.loads(sent.content) == model.last_body == model.request_body(request)
        assert "key" not in sent.url.params
        assert sent.headers["accept-encoding"] == "gzip"


@pytest.mark.parametrize("status", [400, 401, 403, 404, 422, 408, 409, 429, 500, 503, 529])
def test_statuses_are_retried_exactly_as_the_policy_says(status):
    retried = status in (408, 409, 429) or status >= 500
    for provider in ("anthropic", "gemini"):
        wire = Wire(status, {"error": {"message": "no"}})
        model = wired(provider, wire)
        with pytest.raises(ProviderError, match=f"HTTP {status}"):
            model.complete(ModelRequest(TURNS))
        assert len(wire.requests) == (NO_WAIT.max_retries + 1 if retried else 1), provider


def test_a_200_without_text_is_retried_then_an_error():
    for provider, empty in (("anthropic", {**ANTHROPIC_OK, "content": []}),
                            ("gemini", {"candidates": []})):
        wire = Wire(200, empty)
        with pytest.raises(ProviderError, match="unusable body"):
            wired(provider, wire).complete(ModelRequest(TURNS))
        assert len(wire.requests) == NO_WAIT.max_retries + 1


def test_retry_after_drives_the_wait():
    for provider, headers in (("anthropic", {"retry-after": "7"}), ("gemini", {"retry-after": "7"})):
        waits: list[float] = []
        model = wired(provider, Wire(429, {"error": {"message": "slow down"}}, headers),
                      RetryPolicy(max_retries=2, retry_after_cap_s=5))
        model.sleep = waits.append
        with pytest.raises(ProviderError):
            model.complete(ModelRequest(TURNS))
        assert waits == [5.0, 5.0]  # Retry-After 7, capped at 5


def test_cassettes_drop_the_gemini_key_param_and_swap_url_safe_images():
    from vcr.request import Request

    body = json.dumps(gp.request_body(ModelRequest(TURNS))).encode()
    r = before_record_request(Request(
        "POST", "http://127.0.0.1:9/v1beta/models/g:generateContent?key=AIza-x&alt=json", body,
        {"x-goog-api-key": "AIza-x", "content-type": "application/json"}))
    assert r.uri == "http://127.0.0.1:9/v1beta/models/g:generateContent?alt=json"
    assert dict(r.headers) == {"content-type": "application/json"}
    stored = json.loads(r.body)["contents"][0]["parts"][1]["inlineData"]
    assert stored == {"data": IMAGE_REF + MAP.digest, "mime_type": "image/png"}


# --- the server's Anthropic and Gemini endpoints -------------------------------------------------


@pytest.fixture(scope="module")
def server():
    with BaselineServer() as s:
        yield s


def _post(server: BaselineServer, path: str, body: Any, **kw: Any) -> httpx2.Response:
    return httpx2.post(server.root_url + path, json=body, timeout=10, **kw)


def test_anthropic_endpoint_replies_and_errors_in_anthropic_shape(server):
    body = ap.request_body("baseline-oracle", ASK)
    r1 = _post(server, "/v1/messages", body, headers={"x-api-key": "k", "anthropic-version": "x"})
    r2 = _post(server, "/v1/messages", body)
    assert r1.status_code == 200 and r1.content == r2.content  # byte-identical
    data = r1.json()
    assert data["type"] == "message" and data["role"] == "assistant"
    assert data["id"].startswith("msg_") and len(data["id"]) == 4 + 24
    assert data["model"] == "baseline-oracle" and data["stop_reason"] == "end_turn"
    assert data["stop_sequence"] is None and data["content"][0]["type"] == "text"
    assert "new_path =" in data["content"][0]["text"]
    assert set(data["usage"]) == {"input_tokens", "output_tokens"}
    for bad, status, etype in (
        ({**body, "model": "nope"}, 404, "not_found_error"),
        ({k: v for k, v in body.items() if k != "max_tokens"}, 400, "invalid_request_error"),
        ({**body, "seed": 1}, 400, "invalid_request_error"),
        ({**body, "messages": [{"role": "user", "content": [{"type": "image", "source": {
            "type": "base64", "media_type": "image/png", "data": "bm90IGEgcG5n"}}]}]},
         400, "invalid_request_error"),
    ):
        r = _post(server, "/v1/messages", bad)
        assert r.status_code == status and r.json()["type"] == "error", bad
        assert r.json()["error"]["type"] == etype
    r = httpx2.get(server.root_url + "/v1/messages", timeout=10)
    assert r.status_code == 405 and r.json()["type"] == "error"
    r = _post(server, "/v1/v1/messages", body)  # the OpenAI base URL given to the Anthropic SDK
    assert r.status_code == 404 and "use the server root" in r.json()["error"]["message"]


def test_gemini_endpoint_replies_and_errors_in_gemini_shape(server):
    body = gp.request_body(ModelRequest(ASK.messages, seed=1))
    path = "/v1beta/models/baseline-oracle:generateContent"
    r1 = _post(server, path + "?key=AIza-ignored", body, headers={"x-goog-api-key": "k"})
    r2 = _post(server, path, body)
    assert r1.status_code == 200 and r1.content == r2.content
    data = r1.json()
    [cand] = data["candidates"]
    assert cand["finishReason"] == "STOP" and cand["index"] == 0
    assert cand["content"]["role"] == "model" and "new_path =" in cand["content"]["parts"][0]["text"]
    usage = data["usageMetadata"]
    assert usage["totalTokenCount"] == usage["promptTokenCount"] + usage["candidatesTokenCount"]
    assert data["modelVersion"] == "baseline-oracle" and len(data["responseId"]) == 24
    # snake_case names and standard base64 are accepted too
    snake = {"contents": [{"role": "user", "parts": [{"text": body["contents"][0]["parts"][0]["text"]},
              {"inline_data": {"mime_type": "image/png",
                               "data": base64.b64encode(MAP.png).decode()}}]}],
             "generation_config": {"max_output_tokens": 5}}
    assert _post(server, path, snake).status_code == 200
    for bad_path, bad, status, gstatus in (
        ("/v1beta/models/nope:generateContent", body, 404, "NOT_FOUND"),
        (path, {"contents": []}, 400, "INVALID_ARGUMENT"),
        (path, {**body, "seed": 1}, 400, "INVALID_ARGUMENT"),
        (path, {"contents": [{"role": "user", "parts": [{"fileData": {"fileUri": "gs://x"}}]}]},
         400, "INVALID_ARGUMENT"),
        ("/v1beta/models/baseline-oracle:countTokens", body, 404, "NOT_FOUND"),
    ):
        r = _post(server, bad_path, bad)
        assert r.status_code == status, (bad_path, bad)
        assert r.json()["error"]["status"] == gstatus and r.json()["error"]["code"] == status


@pytest.mark.parametrize("fault", ["429", "500", "empty"])
def test_faults_in_each_protocol_shape(fault):
    faults = FaultConfig(rate=1.0, seed=0, kinds=(fault,), retry_after_cap=2)
    with BaselineServer(faults=faults) as s:
        a = _post(s, "/v1/messages", ap.request_body("baseline-greedy", ASK))
        g = _post(s, "/v1beta/models/baseline-greedy:generateContent",
                  gp.request_body(ASK))
    if fault == "empty":
        assert a.status_code == g.status_code == 200
        assert a.json()["content"] == [] and "candidates" not in g.json()
        return
    assert a.status_code == g.status_code == int(fault)
    assert a.json()["error"]["type"] == {"429": "rate_limit_error", "500": "api_error"}[fault]
    assert g.json()["error"]["status"] == {"429": "RESOURCE_EXHAUSTED", "500": "INTERNAL"}[fault]
    if fault == "429":
        assert a.headers["retry-after"] == g.headers["retry-after"] == "2"
        assert re.fullmatch("2s", g.json()["error"]["details"][0]["retryDelay"])
