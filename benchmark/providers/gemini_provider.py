"""`gemini:MODEL`: the Gemini API's `generateContent`, through the official `google-genai` SDK.

* Endpoint: `POST {base}/v1beta/models/{model}:generateContent` (the default base is
  `https://generativelanguage.googleapis.com`; for `hintbench serve-baseline` it is the server
  root). The SDK sends the key in the `x-goog-api-key` header, never in the URL; cassettes.py
  drops every request header but content-type (and any `key=` query parameter) anyway.
* Key: from `GOOGLE_API_KEY` or `GEMINI_API_KEY` (GOOGLE_API_KEY wins when both are set, as in
  the SDK) for Google's API; a `--base-url` gets a dummy key unless `--api-key-env NAME` names
  one; replays always do.
* Body: `contents`, turns with roles `user`/`model` whose parts are `{"text": ...}` followed by
  each PNG as `{"inlineData": {"data": <URL-safe base64>, "mime_type": "image/png"}}` (that
  mixed casing and alphabet are what the SDK writes); `generationConfig` carries `temperature`,
  `maxOutputTokens` and `seed` only when the run sets them (the SDK sends `{}` otherwise).
  Under `--answer-format json` it also carries `responseMimeType: application/json` and
  `responseJsonSchema` (the answer schema, as JSON Schema); the reply's text part is the JSON.
* Only the SDK's *sync* client is used, whose transport is httpx2 (the one vcrpy patches); the
  async client and aiohttp never carry a request. The SDK's retries are off
  (`HttpOptions(retry_options=None)` gives its tenacity loop a single attempt), its automatic
  function calling and automatic continuation are off, and `should_return_http_response`
  hands back the raw body, which is parsed here so hintbench's `RetryPolicy` decides: non-200
  answers arrive as `google.genai.errors.APIError` (with `code` and the httpx2 response),
  timeouts and connection failures as httpx2 exceptions.
* Reply: the `text` parts of the first candidate concatenated (thought parts skipped), usage
  `promptTokenCount`/`candidatesTokenCount`, the reported model from `modelVersion`. A 200
  without a candidate with text, or one that does not parse, is retried.
"""

from __future__ import annotations

import base64
import functools
import json
import re
from typing import Any

from benchmark.errors import BadInputError
from benchmark.prompts.json_answer import ANSWER_SCHEMA
from benchmark.providers.base import Message, ModelReply, ModelRequest
from benchmark.providers.http_model import (
    Failure,
    HttpChatModel,
    error_message,
    limit_response_bytes,
    make_reply,
    reraise_replay_mismatch,
    short,
)
from benchmark.providers.retry import is_retryable_status

GEMINI_DEFAULT_BASE = "https://generativelanguage.googleapis.com"
API_VERSION = "v1beta"
KEY_VARIABLES = ("GOOGLE_API_KEY", "GEMINI_API_KEY")
ROLES = {"user": "user", "assistant": "model"}


def model_path(model: str) -> str:
    """`models/<id>` as the SDK writes it (names already under models/ or tunedModels/ stay)."""
    return model if model.startswith(("models/", "tunedModels/")) else f"models/{model}"


def content_payload(m: Message) -> dict[str, Any]:
    """One turn in the wire format the SDK sends."""
    parts: list[dict[str, Any]] = [{"text": m.text}]
    for img in m.images:
        parts.append({"inlineData": {"data": base64.urlsafe_b64encode(img.png).decode("ascii"),
                                     "mime_type": "image/png"}})
    return {"parts": parts, "role": ROLES[m.role]}


def generation_config(request: ModelRequest) -> dict[str, Any]:
    """The wire `generationConfig`: only the settings the run sets."""
    config: dict[str, Any] = {}
    if request.temperature is not None:
        config["temperature"] = request.temperature
    if request.max_tokens is not None:
        config["maxOutputTokens"] = request.max_tokens
    if request.seed is not None:
        config["seed"] = request.seed
    if request.answer_format == "json":
        config["responseJsonSchema"] = ANSWER_SCHEMA
        config["responseMimeType"] = "application/json"
    return config


def request_body(request: ModelRequest) -> dict[str, Any]:
    """The JSON body the SDK posts for this request (the model travels in the URL)."""
    return {"contents": [content_payload(m) for m in request.messages],
            "generationConfig": generation_config(request)}


def sdk_contents(request: ModelRequest) -> list[Any]:
    """The same turns as `google.genai.types.Content` objects."""
    from google.genai import types

    out = []
    for m in request.messages:
        parts = [types.Part(text=m.text)]
        parts += [types.Part.from_bytes(data=img.png, mime_type="image/png") for img in m.images]
        out.append(types.Content(role=ROLES[m.role], parts=parts))
    return out


def sdk_config(request: ModelRequest) -> Any:
    """`GenerateContentConfig`: the run's settings when set; raw response; no AFC/continuation."""
    from google.genai import types

    settings: dict[str, Any] = {}
    if request.temperature is not None:
        settings["temperature"] = request.temperature
    if request.max_tokens is not None:
        settings["max_output_tokens"] = request.max_tokens
    if request.seed is not None:
        settings["seed"] = request.seed
    if request.answer_format == "json":
        settings["response_mime_type"] = "application/json"
        settings["response_json_schema"] = ANSWER_SCHEMA
    return types.GenerateContentConfig(
        **settings,
        should_return_http_response=True,
        automatic_function_calling=types.AutomaticFunctionCallingConfig(disable=True),
        automatic_continuation=False,
    )


def parse_reply(text: str) -> ModelReply | None:
    """A reply from a 200 body, or None when it is unusable (no JSON, no candidate text)."""
    try:
        data = json.loads(text)
        candidate = data["candidates"][0]
        parts = candidate["content"]["parts"]
        texts = [p["text"] for p in parts
                 if isinstance(p, dict) and isinstance(p.get("text"), str) and not p.get("thought")]
    except (ValueError, KeyError, IndexError, TypeError):
        return None
    if not texts:
        return None
    return make_reply("".join(texts), data.get("usageMetadata"), "promptTokenCount",
                      "candidatesTokenCount", data.get("modelVersion"), data.get("responseId"),
                      cut_off=candidate.get("finishReason") == "MAX_TOKENS")


def retry_after(headers: Any, text: str) -> str | None:
    """Retry-After, or failing that the `RetryInfo.retryDelay` ("30s") of a Google error body."""
    value = headers.get("retry-after") if headers is not None else None
    if value is not None:
        return str(value)
    try:
        details = json.loads(text)["error"].get("details") or []
    except (ValueError, KeyError, TypeError, AttributeError):
        return None
    for d in details if isinstance(details, list) else []:
        if isinstance(d, dict) and str(d.get("@type", "")).endswith("google.rpc.RetryInfo"):
            m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)s\s*", str(d.get("retryDelay", "")))
            if m:
                return m.group(1)
    return None


class GeminiModel(HttpChatModel):
    """A Gemini model behind the `Model` interface."""

    provider = "gemini"
    default_base_url = GEMINI_DEFAULT_BASE
    key_variables = KEY_VARIABLES
    server_kind = "Gemini-compatible"

    def _make_client(self, api_key: str) -> Any:
        import httpx2
        from google.genai import errors

        self._errors = errors
        self._httpx = httpx2
        return _client(api_key, self.base_url, self.policy.timeout_s)

    def endpoint_url(self) -> str:
        return (f"{self.base_url.rstrip('/')}/{API_VERSION}/{model_path(self.model)}"
                ":generateContent")

    def request_body(self, request: ModelRequest) -> dict[str, Any]:
        return request_body(request)

    def probe_request(self) -> tuple[str, dict[str, str]]:
        return (f"{self.base_url.rstrip('/')}/{API_VERSION}/models", {"x-goog-api-key": self._key})

    def _attempt(self, request: ModelRequest, body: dict[str, Any]) -> ModelReply | Failure:
        errors, httpx2 = self._errors, self._httpx
        try:
            result = self.client.models.generate_content(
                model=self.model, contents=sdk_contents(request), config=sdk_config(request))
        except errors.APIError as exc:
            response = exc.response
            headers = getattr(response, "headers", None)
            text = getattr(response, "text", "") or json.dumps(exc.details, default=str)
            synthetic = headers.get("x-hintbench-synthetic") if headers is not None else None
            if synthetic:  # a replayed timeout or connection failure (see cassettes.py)
                return (synthetic, error_message(text), None, True)
            return ("status", f"HTTP {exc.code}: {short(text)}", retry_after(headers, text),
                    is_retryable_status(int(exc.code)))
        except httpx2.TimeoutException:
            return ("timeout", f"no response within {self.policy.timeout_s:g} s", None, True)
        except httpx2.TransportError as exc:
            reraise_replay_mismatch(exc)
            return ("connection", f"connection failed: {exc}", None, True)
        text = (result.sdk_http_response.body if result.sdk_http_response else None) or ""
        reply = parse_reply(text)
        if reply is None:
            return ("body", f"HTTP 200 with an unusable body: {short(text)}", None, True)
        return reply


@functools.lru_cache(maxsize=16)
def _client(api_key: str, base_url: str, timeout_s: float) -> Any:
    """One SDK client per (key, URL, timeout) and process, like the OpenAI provider's."""
    import httpx2
    from google import genai
    from google.genai import types

    client = genai.Client(
        api_key=api_key,
        vertexai=False,
        http_options=types.HttpOptions(
            base_url=base_url,
            api_version=API_VERSION,
            timeout=max(1, round(timeout_s * 1000)),  # milliseconds
            # vcrpy cannot decode zstd or brotli; pin gzip so every cassette can be read back.
            headers={"Accept-Encoding": "gzip"},
            retry_options=None,  # a single attempt: hintbench retries (RetryPolicy)
        ),
    )
    transport = client._api_client._httpx_client
    if not isinstance(transport, httpx2.Client):  # vcrpy must see (and replay) every request
        raise BadInputError(f"google-genai chose a {type(transport).__module__} client, not "
                            "httpx2: unset GOOGLE_GENAI_HTTP_CLIENT (or set it to httpx2)")
    limit_response_bytes(transport)
    return client
