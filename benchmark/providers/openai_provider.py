"""`openai:MODEL`: any OpenAI-compatible chat-completions server, through the official SDK.

`--base-url` points it at Ollama, vLLM, llama.cpp, OpenRouter or hintbench's own
`serve-baseline`. The key comes only from the environment: `OPENAI_API_KEY` for OpenAI's own
API; a `--base-url` gets a dummy key unless `--api-key-env NAME` names the variable to send.
Images go as `image_url` data parts. Under `--answer-format json` the body carries
`response_format`: OpenAI's strict `json_schema`, or with `--structured-dialect llama-cpp`
llama-cpp-python's `{"type": "json_object", "schema": ...}`; the reply's content is the JSON.
The SDK's own retries are off (`max_retries=0`): hintbench retries itself (see `retry.py`)
and tells the recorder to forget retried attempts.
"""

from __future__ import annotations

import base64
import functools
import json
from typing import Any

from benchmark.prompts.json_answer import ANSWER_SCHEMA, SCHEMA_NAME
from benchmark.providers.base import Message, ModelReply, ModelRequest
from benchmark.providers.http_model import (
    DUMMY_KEY,
    AttemptHooks,
    Failure,
    HttpChatModel,
    call_stainless,
    limit_response_bytes,
    make_reply,
    short,
)

__all__ = ["AttemptHooks", "DUMMY_KEY", "OPENAI_DEFAULT_BASE", "OpenAIModel", "request_body"]

OPENAI_DEFAULT_BASE = "https://api.openai.com/v1"


def message_payload(m: Message) -> dict[str, Any]:
    """One chat message: plain string content, or text + image_url parts when images ride along."""
    if not m.images:
        return {"role": m.role, "content": m.text}
    parts: list[dict[str, Any]] = [{"type": "text", "text": m.text}]
    for img in m.images:
        data = base64.b64encode(img.png).decode("ascii")
        parts.append({"type": "image_url", "image_url": {"url": f"data:image/png;base64,{data}"}})
    return {"role": m.role, "content": parts}


def request_body(model: str, request: ModelRequest) -> dict[str, Any]:
    """The JSON body sent; optional settings appear only when set."""
    body: dict[str, Any] = {"model": model,
                            "messages": [message_payload(m) for m in request.messages]}
    if request.temperature is not None:
        body["temperature"] = request.temperature
    if request.max_tokens is not None:
        body["max_tokens"] = request.max_tokens
    if request.seed is not None:
        body["seed"] = request.seed
    if request.answer_format == "json":
        body["response_format"] = response_format(request.structured_dialect or "openai")
    return body


def response_format(dialect: str) -> dict[str, Any]:
    """`response_format` for a JSON answer: OpenAI's strict `json_schema` form, or the
    `json_object` + `schema` form that llama-cpp-python's server turns into a grammar."""
    if dialect == "llama-cpp":
        return {"type": "json_object", "schema": ANSWER_SCHEMA}
    return {"type": "json_schema",
            "json_schema": {"name": SCHEMA_NAME, "strict": True, "schema": ANSWER_SCHEMA}}


class OpenAIModel(HttpChatModel):
    """An OpenAI-compatible chat model behind the `Model` interface."""

    provider = "openai"
    default_base_url = OPENAI_DEFAULT_BASE
    key_variables = ("OPENAI_API_KEY",)
    server_kind = "OpenAI-compatible"

    def _make_client(self, api_key: str) -> Any:
        import httpx2  # the SDK's transport: `cast_to` it asks for the raw response
        import openai

        self._openai = openai
        self._raw_response = httpx2.Response
        return _client(api_key, self.base_url, self.policy.timeout_s)

    def endpoint_url(self) -> str:
        """The URL each chat request goes to (for the recorder's synthetic failure marker)."""
        return self.base_url.rstrip("/") + "/chat/completions"

    def request_body(self, request: ModelRequest) -> dict[str, Any]:
        return request_body(self.model, request)

    def probe_request(self) -> tuple[str, dict[str, str]]:
        return (self.base_url.rstrip("/") + "/models", {"Authorization": f"Bearer {self._key}"})

    def _attempt(self, request: ModelRequest, body: dict[str, Any]) -> ModelReply | Failure:
        """One HTTP attempt: a reply, or (kind, message, retry_after, retryable)."""
        # The body is already wire JSON (dicts, lists, strings, numbers), so it goes through the
        # SDK's documented method for raw requests (`client.post`, see its README's
        # "Undocumented endpoints"), which returns the raw response: the same request and the
        # same error classes as `chat.completions.create`, without the typed-parameter
        # transform that walks every message again (~40% of the SDK's time in a replay).
        raw = call_stainless(
            self._openai,
            lambda: self.client.post("/chat/completions", body=body, cast_to=self._raw_response),
            self.policy.timeout_s)
        if isinstance(raw, tuple):
            return raw
        text = raw.text
        reply = parse_reply(text)
        if reply is None:
            return ("body", f"HTTP 200 with an unusable body: {short(text)}", None, True)
        return reply


def parse_reply(text: str) -> ModelReply | None:
    """The reply in a chat-completions body, or None when the body is unusable (retried)."""
    try:
        data = json.loads(text)
        choice = data["choices"][0]
        message = choice["message"]
        content = message["content"]
    except (ValueError, KeyError, IndexError, TypeError):
        return None
    if content is None and isinstance(message.get("refusal"), str):
        content = message["refusal"]  # a structured-output refusal: a format error, kept
    if isinstance(content, list):  # some compatible servers send content parts
        content = "".join(p.get("text") or "" for p in content
                          if isinstance(p, dict) and isinstance(p.get("text"), str))
    if content is None:
        content = ""
    if not isinstance(content, str):
        return None
    return make_reply(content, data.get("usage"), "prompt_tokens", "completion_tokens",
                      data.get("model"), data.get("id"),
                      cut_off=choice.get("finish_reason") == "length")


@functools.lru_cache(maxsize=16)
def _client(api_key: str, base_url: str, timeout_s: float):  # type: ignore[no-untyped-def]
    """One SDK client per (key, URL, timeout) and process: building one loads the TLS trust
    store (~50 ms), and vcrpy patches the transport class, so a shared client records fine."""
    import openai

    client = openai.OpenAI(
        api_key=api_key,
        base_url=base_url,
        max_retries=0,
        timeout=timeout_s,
        # vcrpy cannot decode zstd or brotli; pin gzip so every cassette can be read back.
        default_headers={"Accept-Encoding": "gzip"},
    )
    limit_response_bytes(client._client)
    return client


