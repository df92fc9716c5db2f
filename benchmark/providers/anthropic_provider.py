"""`anthropic:MODEL`: Anthropic's Messages API (`POST {base}/v1/messages`), through the official SDK.

* Key: only from the environment (never flags or files): `ANTHROPIC_API_KEY` for Anthropic's
  API; a `--base-url` (such as `hintbench serve-baseline`, whose Anthropic base URL is the
  server root) gets a dummy key unless `--api-key-env NAME` names one; replays always do. The
  SDK reads no credential variable itself, since the key is passed explicitly.
* Body: `model`, `max_tokens` and `messages`. Anthropic requires `max_tokens`: the run's
  `max_tokens` when set, else `DEFAULT_MAX_TOKENS` (4096), which is then sent and recorded.
  Messages are user/assistant turns whose content is the text alone, or, when images ride
  along, a list of parts: the text first, then each PNG as
  `{"type": "image", "source": {"type": "base64", "media_type": "image/png", "data": ...}}`.
* Sampling: Anthropic has no seed, so the run's seed is never sent. The SDK (2.20) has no
  `temperature` argument any more; a run's temperature, when set, travels as the body field
  `temperature` through `extra_body` (a model that refuses it answers 400: an `error` episode).
* Reply: the raw JSON body is read: the `text` blocks of `content` concatenated (thinking and
  other blocks skipped), usage `input_tokens`/`output_tokens`, the reported model from `model`.
  A 200 whose body does not parse or holds no text block is retried like OpenAI's empty choices.
* JSON answers (`--answer-format json`): forced tool use. The body adds `tools` (one tool,
  `path_answer`, whose `input_schema` is the answer schema) and `tool_choice` {"type": "tool",
  "name": "path_answer"}; the answer is that `tool_use` block's `input`, read from the raw body
  with its numbers as written. Under `--protocol chat` the next turn carries the feedback as the
  call's `tool_result` (the API refuses a tool call left unanswered).
* Retries: the SDK's are off (`max_retries=0`); hintbench's `RetryPolicy` decides (see
  `http_model.py`). `Accept-Encoding: gzip` is pinned so vcrpy can always decode the body.
"""

from __future__ import annotations

import base64
import functools
import json
from typing import Any

from benchmark.prompts.json_answer import ANSWER_SCHEMA, SCHEMA_DESCRIPTION, SCHEMA_NAME, dumps_raw, loads_raw
from benchmark.providers.base import Message, ModelReply, ModelRequest
from benchmark.providers.http_model import (
    Failure,
    HttpChatModel,
    call_stainless,
    limit_response_bytes,
    make_reply,
    short,
)

ANTHROPIC_DEFAULT_BASE = "https://api.anthropic.com"
DEFAULT_MAX_TOKENS = 4096
KEY_VARIABLES = ("ANTHROPIC_API_KEY",)
# Body fields the SDK has no argument for; they go through `extra_body`.
EXTRA_BODY_FIELDS = ("temperature",)


def _image_blocks(m: Message) -> list[dict[str, Any]]:
    return [{"type": "image", "source": {"type": "base64", "media_type": "image/png",
                                         "data": base64.b64encode(img.png).decode("ascii")}}
            for img in m.images]


def message_payload(m: Message, answers_call: str | None = None) -> dict[str, Any]:
    """One turn: plain string content, or a text part followed by base64 image parts.

    Under the json answer format, an assistant turn that answered through the forced tool call
    is that `tool_use` block again (its input decoded by `json`, so numbers are re-sent as
    binary floats: only the checked answer is exact), and the next user turn must answer it:
    its feedback goes as the `tool_result` of that call, images after it.
    """
    if m.role == "assistant" and m.call_id is not None:
        try:
            tool_input = json.loads(m.text)
        except ValueError:
            tool_input = {}
        return {"role": "assistant", "content": [
            {"type": "tool_use", "id": m.call_id, "name": SCHEMA_NAME, "input": tool_input}]}
    if answers_call is not None:
        return {"role": m.role, "content": [
            {"type": "tool_result", "tool_use_id": answers_call, "content": m.text},
            *_image_blocks(m)]}
    if not m.images:
        return {"role": m.role, "content": m.text}
    return {"role": m.role, "content": [{"type": "text", "text": m.text}, *_image_blocks(m)]}


def messages_payload(messages: tuple[Message, ...]) -> list[dict[str, Any]]:
    """The turns, each user turn answering the tool call of the assistant turn before it."""
    out: list[dict[str, Any]] = []
    pending: str | None = None
    for m in messages:
        out.append(message_payload(m, pending if m.role == "user" else None))
        pending = m.call_id if m.role == "assistant" else None
    return out


def request_body(model: str, request: ModelRequest) -> dict[str, Any]:
    """The JSON body sent to /v1/messages (no seed: Anthropic has none). A json answer is asked
    for as a forced call of one tool whose `input_schema` is the answer schema."""
    body: dict[str, Any] = {
        "model": model,
        "max_tokens": request.max_tokens if request.max_tokens is not None else DEFAULT_MAX_TOKENS,
        "messages": messages_payload(request.messages),
    }
    if request.temperature is not None:
        body["temperature"] = request.temperature
    if request.answer_format == "json":
        body["tools"] = [{"name": SCHEMA_NAME, "description": SCHEMA_DESCRIPTION,
                          "input_schema": ANSWER_SCHEMA}]
        body["tool_choice"] = {"type": "tool", "name": SCHEMA_NAME}
    return body


def _tool_answer(text: str) -> tuple[str, str] | None:
    """(the raw JSON of the answer tool call's input, the call id), read from the body's text
    with every number as written (the SDK would decode them into floats)."""
    try:
        blocks = loads_raw(text)["content"]
    except Exception:  # noqa: BLE001 - any unreadable body is simply not a tool answer
        return None
    for b in blocks if isinstance(blocks, list) else []:
        if isinstance(b, dict) and b.get("type") == "tool_use" and b.get("name") == SCHEMA_NAME \
                and isinstance(b.get("id"), str):
            return dumps_raw(b.get("input")), b["id"]
    return None


def parse_reply(text: str) -> ModelReply | None:
    """A reply from a 200 body, or None when it is unusable (no JSON, no text block and no
    answer tool call)."""
    try:
        data = json.loads(text)
        blocks = data["content"]
        texts = [b["text"] for b in blocks
                 if isinstance(b, dict) and b.get("type") == "text" and isinstance(b.get("text"), str)]
    except (ValueError, KeyError, TypeError):
        return None
    cut_off = data.get("stop_reason") == "max_tokens"
    tool = _tool_answer(text) if any(isinstance(b, dict) and b.get("type") == "tool_use"
                                     for b in blocks) else None
    if tool is not None:
        return make_reply(tool[0], data.get("usage"), "input_tokens", "output_tokens",
                          data.get("model"), data.get("id"), cut_off=cut_off, call_id=tool[1])
    if not texts:
        return None
    return make_reply("".join(texts), data.get("usage"), "input_tokens", "output_tokens",
                      data.get("model"), data.get("id"), cut_off=cut_off)


class AnthropicModel(HttpChatModel):
    """An Anthropic Messages model behind the `Model` interface."""

    provider = "anthropic"
    default_base_url = ANTHROPIC_DEFAULT_BASE
    key_variables = KEY_VARIABLES
    server_kind = "Anthropic-compatible"

    def _make_client(self, api_key: str) -> Any:
        import anthropic

        self._anthropic = anthropic
        return _client(api_key, self.base_url, self.policy.timeout_s)

    def endpoint_url(self) -> str:
        return self.base_url.rstrip("/") + "/v1/messages"

    def request_body(self, request: ModelRequest) -> dict[str, Any]:
        return request_body(self.model, request)

    def probe_request(self) -> tuple[str, dict[str, str]]:
        return (self.base_url.rstrip("/") + "/v1/models",
                {"x-api-key": self._key, "anthropic-version": "2023-06-01"})

    def _attempt(self, request: ModelRequest, body: dict[str, Any]) -> ModelReply | Failure:
        anthropic = self._anthropic
        kwargs = {k: v for k, v in body.items() if k not in EXTRA_BODY_FIELDS}
        extra = {k: body[k] for k in EXTRA_BODY_FIELDS if k in body}
        raw = call_stainless(
            anthropic,
            lambda: self.client.messages.with_raw_response.create(**kwargs,
                                                                  extra_body=extra or None),
            self.policy.timeout_s)
        if isinstance(raw, tuple):
            return raw
        text = raw.http_response.text
        reply = parse_reply(text)
        if reply is None:
            return ("body", f"HTTP 200 with an unusable body: {short(text)}", None, True)
        return reply


@functools.lru_cache(maxsize=16)
def _client(api_key: str, base_url: str, timeout_s: float) -> Any:
    """One SDK client per (key, URL, timeout) and process, like the OpenAI provider's: vcrpy
    patches the httpx2 transport class, so a shared client records and replays fine."""
    import anthropic

    client = anthropic.Anthropic(
        api_key=api_key,
        base_url=base_url,
        max_retries=0,  # hintbench retries (RetryPolicy)
        timeout=timeout_s,
        # vcrpy cannot decode zstd or brotli; pin gzip so every cassette can be read back.
        default_headers={"Accept-Encoding": "gzip"},
    )
    limit_response_bytes(client._client)
    return client
