"""A loopback HTTP server that speaks the OpenAI, Anthropic and Gemini chat protocols, answered by
baselines.

hintbench records real HTTP exchanges (vcrpy, through the real provider SDKs); this server lets it
do that with no provider and no network: the in-process baseline agents (`benchmark.providers.
baselines`) answer chat requests over HTTP. Only the standard library is used
(`http.server.ThreadingHTTPServer`), HTTP/1.1 with Content-Length, so clients keep connections
alive. It binds 127.0.0.1 by default and refuses any non-loopback host unless asked explicitly.

Endpoints (a route table, `ROUTES`, maps a method and a path pattern to a handler; each chat
route has a `ChatProtocol` that parses its requests and renders its replies and errors):

* ``POST /v1/chat/completions`` (and ``/chat/completions``): OpenAI chat completions, text and
  ``image_url`` parts carrying ``data:image/png;base64,...`` URLs; errors
  ``{"error": {"message", "type", "param", "code"}}``;
* ``POST /v1/messages``: Anthropic messages (base URL: the server root); ``max_tokens`` is
  required, text blocks and ``image`` blocks with a base64 ``source``; replies
  ``{"id": "msg_...", "type": "message", "content": [{"type": "text", ...}], ...}``; errors
  ``{"type": "error", "error": {"type": "not_found_error", "message": ...}}``;
* ``POST /v1beta/models/{model}:generateContent`` (also ``/v1/...``): Gemini (base URL: the server
  root); ``contents`` of ``{"text"}`` and ``inlineData``/``inline_data`` parts (standard or
  URL-safe base64), ``generationConfig`` in camelCase or snake_case; replies with ``candidates``,
  ``usageMetadata``, ``modelVersion`` and ``responseId``; errors
  ``{"error": {"code", "message", "status"}}``;
* ``GET /v1/models`` (and ``/models``), ``GET /v1/models/{id}``: the baseline model ids;
* ``GET /health``: ``ok``.

Keys are never checked: ``Authorization``, ``x-api-key`` and ``x-goog-api-key`` headers and a
``?key=`` query parameter are ignored.

Models: ``baseline-straight``, ``baseline-greedy``, ``baseline-oracle``, ``baseline-random`` (it
uses the request's ``seed``; Anthropic requests have none), and fine-tuned names
``ft:<base>:<org>:<suffix>:<id>`` in which the suffix, or failing that any other ':'-separated
part, is one of those names; the reply echoes the requested name.

Determinism: the same request body always gets byte-identical response bodies (sorted keys, no
timestamps: ``created`` is 0 and the ``id`` is ``chatcmpl-`` (``msg_`` for Anthropic; Gemini's
``responseId``) plus the first 24 hex digits of the sha256 of the canonical request JSON) and
identical headers (``Date`` is fixed at the epoch, ``Server`` is ``hintbench-baseline``), so
recorded exchanges deduplicate by content hash.

Faults (`FaultConfig`), for testing retry logic: each chat request that would otherwise succeed
(status 200) draws from one seeded `random.Random` per server, under a lock; with probability
`rate` it gets one fault, chosen uniformly among the enabled kinds (`FAULT_KINDS`):
``429`` (with ``Retry-After``; Gemini's body also carries a ``RetryInfo``), ``500``, ``slow``
(sleep, then answer normally), ``truncated`` (status 200, the body cut in half) and ``empty``
(status 200 with nothing to read: OpenAI ``choices: []``, Anthropic ``content: []``, Gemini no
``candidates``), and, only when named, ``400`` (a bad request: not retried). With
`max_faults` the server stops injecting after that many faults (so a test can make the first
episode fail and the rest succeed). Requests that fail anyway (4xx, or a baseline error) never
draw, so the fault sequence depends only on the order of well-formed requests. With
`vary_replies` every reply gets a note with a counter and the clock, like a model sampled at a
temperature above 0. `BaselineServer.stats()` counts requests and injected faults.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import io
import ipaddress
import json
import math
import random
import re
import socket
import socketserver
import sys
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from benchmark.errors import BadInputError, HintbenchError
from benchmark.providers.base import ImagePart, Message, ModelReply, ModelRequest
from benchmark.providers.baselines import KINDS, BaselineModel

SERVER_HEADER = "hintbench-baseline"
FIXED_DATE = "Thu, 01 Jan 1970 00:00:00 GMT"
SYSTEM_FINGERPRINT = "hintbench-baseline"
MODEL_IDS: tuple[str, ...] = tuple(f"baseline-{k}" for k in KINDS)
# Retryable faults; "all" means these. A 400 (not retried: the episode ends `error`) is only
# injected when named.
RETRYABLE_FAULT_KINDS: tuple[str, ...] = ("429", "500", "slow", "truncated", "empty")
FAULT_KINDS: tuple[str, ...] = (*RETRYABLE_FAULT_KINDS, "400")
MAX_BODY_BYTES = 64 * 1024 * 1024
_DATA_URL = re.compile(r"data:(?P<mime>[\w.+-]+/[\w.+-]+)?(?P<params>(?:;[^,;]*)*),(?P<data>.*)\Z",
                       re.S)


class ServeError(HintbenchError):
    """The server cannot start (port in use, non-loopback host without permission). Exit code 2."""

    exit_code = 2


class HttpError(Exception):
    """An error response: rendered by the protocol of the endpoint that raised it."""

    def __init__(self, status: int, message: str, *, type: str = "invalid_request_error",
                 param: str | None = None, code: str | None = None,
                 headers: Sequence[tuple[str, str]] = ()) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.type = type
        self.param = param
        self.code = code
        self.headers = tuple(headers)


@dataclass(frozen=True)
class Response:
    status: int
    body: bytes
    content_type: str = "application/json"
    headers: tuple[tuple[str, str], ...] = ()


def dumps(data: Any) -> bytes:
    """Canonical JSON bytes: sorted keys, no spaces, ASCII."""
    return json.dumps(data, sort_keys=True, separators=(",", ":")).encode("ascii")


def json_response(status: int, data: Any, headers: Sequence[tuple[str, str]] = ()) -> Response:
    return Response(status, dumps(data), "application/json", tuple(headers))


def _tokens(chars: int) -> int:
    return math.ceil(chars / 4)


# --- model names ----------------------------------------------------------------------------


def resolve_model(name: Any, aliases: dict[str, str] | None = None) -> str | None:
    """The baseline kind a model name means, or None.

    An alias the server was given (`--alias NAME=baseline-greedy`), ``baseline-<kind>``, or
    OpenAI's fine-tuned form ``ft:<base>:<org>:<suffix>:<id>`` where the suffix (checked first)
    or any other ':'-separated part is a baseline model id.
    """
    if not isinstance(name, str):
        return None
    if aliases and name in aliases:
        return resolve_model(aliases[name])
    if name in MODEL_IDS:
        return name.removeprefix("baseline-")
    if name.startswith("ft:"):
        parts = name.split(":")[1:]
        ordered = ([parts[2]] if len(parts) > 2 else []) + parts
        for part in ordered:
            if part in MODEL_IDS:
                return part.removeprefix("baseline-")
    return None


# --- faults ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class FaultConfig:
    """How often and which faults to inject (see the module docstring)."""

    rate: float = 0.0
    seed: int = 0
    kinds: tuple[str, ...] = RETRYABLE_FAULT_KINDS
    retry_after_cap: int = 1  # seconds; the Retry-After value of a 429
    slow_s: float = 3.0
    max_faults: int | None = None  # stop injecting after this many faults (None: never stop)

    def __post_init__(self) -> None:
        if not (isinstance(self.rate, int | float) and 0.0 <= self.rate <= 1.0):
            raise BadInputError(f"the fault rate must be between 0 and 1, not {self.rate!r}")
        if not self.kinds:
            raise BadInputError(f"no fault kinds enabled; choose from {', '.join(FAULT_KINDS)}")
        bad = [k for k in self.kinds if k not in FAULT_KINDS]
        if bad:
            raise BadInputError(f"unknown fault kind {bad[0]!r}; choose from {', '.join(FAULT_KINDS)}")
        if len(set(self.kinds)) != len(self.kinds):
            raise BadInputError("a fault kind is listed twice")
        if self.retry_after_cap < 0:
            raise BadInputError("--retry-after-cap must be >= 0")
        if self.slow_s < 0:
            raise BadInputError("--slow-s must be >= 0")
        if self.max_faults is not None and self.max_faults < 0:
            raise BadInputError("--max-faults must be >= 0")

    @staticmethod
    def parse_kinds(text: str) -> tuple[str, ...]:
        """`"429,slow"` -> ("429", "slow"); "all" or "" -> every retryable kind."""
        items = tuple(k.strip() for k in text.split(",") if k.strip())
        if not items or items == ("all",):
            return RETRYABLE_FAULT_KINDS
        return items


class FaultInjector:
    """The per-server fault source: one seeded PRNG and the counters, behind a lock."""

    def __init__(self, config: FaultConfig | None) -> None:
        self.config = config or FaultConfig()
        self._rng = random.Random(self.config.seed)
        self._lock = threading.Lock()
        self.requests = 0  # every HTTP request
        self.chat_requests = 0  # every request to a chat route
        self.draws = 0  # chat requests that would have succeeded, so drew for a fault
        self.counts = {k: 0 for k in FAULT_KINDS}
        self.sequence: list[str | None] = []

    def count_request(self) -> None:
        with self._lock:
            self.requests += 1

    def count_chat_request(self) -> None:
        with self._lock:
            self.chat_requests += 1

    def draw(self) -> str | None:
        """The fault for the next eligible chat request (None: answer normally)."""
        with self._lock:
            self.draws += 1
            kind: str | None = None
            spent = self.config.max_faults is not None \
                and sum(self.counts.values()) >= self.config.max_faults
            if self.config.rate > 0 and not spent and self._rng.random() < self.config.rate:
                kind = self._rng.choice(self.config.kinds)
                self.counts[kind] += 1
            self.sequence.append(kind)
            return kind

    def stats(self) -> dict[str, Any]:
        with self._lock:
            return {"requests": self.requests, "chat_requests": self.chat_requests,
                    "draws": self.draws, "faults": dict(self.counts),
                    "sequence": list(self.sequence)}


# --- protocols ------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChatCall:
    """A parsed chat request: what the baseline is asked, and what the reply must echo."""

    model: str  # the requested name, echoed
    kind: str  # the baseline kind
    request: ModelRequest
    prompt_chars: int
    request_hash: str  # sha256 hex of the canonical request JSON


@dataclass(frozen=True)
class RequestContext:
    method: str
    path: str
    params: dict[str, str]  # the route pattern's named groups
    body: bytes
    headers: dict[str, str] = field(default_factory=dict)  # lower-cased names
    aliases: dict[str, str] = field(default_factory=dict)  # model name -> baseline model id


class ChatProtocol:
    """One provider's chat wire format: `OpenAIChat`, `AnthropicMessages`, `GeminiGenerateContent`."""

    name = "abstract"

    def parse(self, ctx: RequestContext) -> ChatCall:  # raises HttpError
        raise NotImplementedError

    def reply_body(self, call: ChatCall, reply: ModelReply) -> dict[str, Any]:
        raise NotImplementedError

    def empty_body(self, call: ChatCall) -> dict[str, Any]:
        raise NotImplementedError

    def error_body(self, error: HttpError) -> dict[str, Any]:
        raise NotImplementedError

    def rate_limit_error(self, retry_after: int) -> HttpError:
        return HttpError(429, f"Rate limit reached (injected fault); retry after {retry_after} s.",
                         type="requests", code="rate_limit_exceeded",
                         headers=[("Retry-After", str(retry_after))])

    def server_error(self) -> HttpError:
        return HttpError(500, "The server had an error while processing your request "
                         "(injected fault).", type="server_error")


def _decode_png_data_url(url: Any, where: str) -> ImagePart:
    if not isinstance(url, str):
        raise HttpError(400, f"{where}.image_url.url must be a string", param=where)
    m = _DATA_URL.match(url)
    if not m:
        raise HttpError(400, f"{where}: only data: URLs are supported (the server has no network)",
                        param=where, code="invalid_image_url")
    params = [p for p in m["params"].split(";") if p]
    if (m["mime"] or "").lower() != "image/png" or "base64" not in params:
        raise HttpError(400, f"{where}: expected a data:image/png;base64,... URL",
                        param=where, code="invalid_image_format")
    return _decode_png_base64(m["data"], where, bad_base64_code="invalid_image_url")


def _decode_png_base64(data: Any, where: str, *, urlsafe: bool = False,
                       bad_base64_code: str = "invalid_image") -> ImagePart:
    """A base64 PNG (also URL-safe base64 when `urlsafe`) as an ImagePart, or a 400."""
    from PIL import Image, UnidentifiedImageError

    from benchmark.hints.image import pixel_digest

    if not isinstance(data, str):
        raise HttpError(400, f"{where}: the image data must be a base64 string", param=where,
                        code=bad_base64_code)
    try:
        png = base64.b64decode(re.sub(r"\s+", "", data), altchars=b"-_" if urlsafe else None,
                               validate=True)
    except (binascii.Error, ValueError) as exc:
        raise HttpError(400, f"{where}: the image data is not valid base64 ({exc})",
                        param=where, code=bad_base64_code) from None
    try:
        with Image.open(io.BytesIO(png), formats=["PNG"]) as im:
            im.load()
            width, height = im.size
        digest = pixel_digest(png)
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise HttpError(400, f"{where}: the image data is not a valid PNG ({exc})",
                        param=where, code="invalid_image_format") from None
    return ImagePart(png=png, digest=digest, width=width, height=height)


def _optional_number(body: dict[str, Any], key: str, *, integer: bool, lo: float | None = None,
                     hi: float | None = None) -> Any:
    value = body.get(key)
    if value is None:
        return None
    ok_type = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok_type or (isinstance(value, float) and not math.isfinite(value)):
        kind = "an integer" if integer else "a number"
        raise HttpError(400, f"{key} must be {kind}, not {value!r}", param=key)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise HttpError(400, f"{key} must be between {lo} and {hi}, not {value!r}", param=key)
    return value


class OpenAIChat(ChatProtocol):
    """`POST /v1/chat/completions`."""

    name = "openai"

    def parse(self, ctx: RequestContext) -> ChatCall:
        try:
            body = json.loads(ctx.body.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise HttpError(400, f"We could not parse the JSON body of your request ({exc}).") from None
        if not isinstance(body, dict):
            raise HttpError(400, "the request body must be a JSON object")
        model = body.get("model")
        if model is None:
            raise HttpError(400, "you must provide a model parameter", param="model")
        kind = resolve_model(model, ctx.aliases)
        if kind is None:
            raise HttpError(404, f"The model {model!r} does not exist; this server offers "
                            f"{', '.join(MODEL_IDS)} (and ft:...:<one of them>:... names).",
                            param="model", code="model_not_found")
        if body.get("stream"):
            raise HttpError(400, "streaming is not supported by the baseline server", param="stream")
        n = body.get("n")
        if n is not None and n != 1:
            raise HttpError(400, "only n = 1 is supported", param="n")
        temperature = _optional_number(body, "temperature", integer=False, lo=0, hi=2)
        max_tokens = _optional_number(body, "max_tokens", integer=True, lo=1)
        if max_tokens is None:
            max_tokens = _optional_number(body, "max_completion_tokens", integer=True, lo=1)
        seed = _optional_number(body, "seed", integer=True)
        messages, chars = self._messages(body.get("messages"))
        canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
        return ChatCall(
            model=model,
            kind=kind,
            request=ModelRequest(tuple(messages), temperature=temperature, max_tokens=max_tokens,
                                 seed=seed),
            prompt_chars=chars,
            request_hash=hashlib.sha256(canonical.encode("utf-8")).hexdigest(),
        )

    @staticmethod
    def _messages(raw: Any) -> tuple[list[Message], int]:
        if raw is None:
            raise HttpError(400, "you must provide a messages parameter", param="messages")
        if not isinstance(raw, list) or not raw:
            raise HttpError(400, "messages must be a non-empty array", param="messages")
        out: list[Message] = []
        chars = 0
        for i, m in enumerate(raw):
            where = f"messages[{i}]"
            if not isinstance(m, dict):
                raise HttpError(400, f"{where} must be an object", param=where)
            role = m.get("role")
            if role not in ("system", "developer", "user", "assistant"):
                raise HttpError(400, f"{where}.role must be system, developer, user or assistant, "
                                f"not {role!r}", param=f"{where}.role")
            content = m.get("content")
            texts: list[str] = []
            images: list[ImagePart] = []
            if content is None and role == "assistant":
                pass
            elif isinstance(content, str):
                texts.append(content)
            elif isinstance(content, list):
                for j, part in enumerate(content):
                    pwhere = f"{where}.content[{j}]"
                    if not isinstance(part, dict):
                        raise HttpError(400, f"{pwhere} must be an object", param=pwhere)
                    ptype = part.get("type")
                    if ptype == "text":
                        if not isinstance(part.get("text"), str):
                            raise HttpError(400, f"{pwhere}.text must be a string", param=pwhere)
                        texts.append(part["text"])
                    elif ptype == "image_url":
                        if role != "user":
                            raise HttpError(400, f"{pwhere}: images are only allowed in user "
                                            "messages", param=pwhere)
                        image_url = part.get("image_url")
                        if not isinstance(image_url, dict):
                            raise HttpError(400, f"{pwhere}.image_url must be an object",
                                            param=pwhere)
                        images.append(_decode_png_data_url(image_url.get("url"), pwhere))
                    else:
                        raise HttpError(400, f"{pwhere}.type must be text or image_url, "
                                        f"not {ptype!r}", param=pwhere)
            else:
                raise HttpError(400, f"{where}.content must be a string or an array of parts",
                                param=f"{where}.content")
            text = "\n".join(texts)
            chars += len(text)
            if role in ("system", "developer"):
                continue  # the baselines read only the conversation
            out.append(Message(role=role, text=text, images=tuple(images)))
        if not out:
            raise HttpError(400, "messages holds no user message", param="messages")
        return out, chars

    @staticmethod
    def _completion(call: ChatCall, choices: list[dict[str, Any]], completion_chars: int
                    ) -> dict[str, Any]:
        prompt_tokens = _tokens(call.prompt_chars)
        completion_tokens = _tokens(completion_chars)
        return {
            "id": f"chatcmpl-{call.request_hash[:24]}",
            "object": "chat.completion",
            "created": 0,
            "model": call.model,
            "choices": choices,
            "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens,
                      "total_tokens": prompt_tokens + completion_tokens},
            "system_fingerprint": SYSTEM_FINGERPRINT,
        }

    def reply_body(self, call: ChatCall, reply: ModelReply) -> dict[str, Any]:
        choice = {"index": 0, "message": {"role": "assistant", "content": reply.text},
                  "finish_reason": "stop", "logprobs": None}
        return self._completion(call, [choice], len(reply.text))

    def empty_body(self, call: ChatCall) -> dict[str, Any]:
        return self._completion(call, [], 0)

    def error_body(self, error: HttpError) -> dict[str, Any]:
        return {"error": {"message": error.message, "type": error.type, "param": error.param,
                          "code": error.code}}


OPENAI = OpenAIChat()


def _json_object(raw: bytes) -> dict[str, Any]:
    try:
        body = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise HttpError(400, f"the request body is not valid JSON ({exc})") from None
    if not isinstance(body, dict):
        raise HttpError(400, "the request body must be a JSON object")
    return body


def _request_hash(data: Any) -> str:
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


class AnthropicMessages(ChatProtocol):
    """`POST /v1/messages` (Anthropic's Messages API); the key headers are ignored."""

    name = "anthropic"
    ERROR_TYPES = {400: "invalid_request_error", 401: "authentication_error",
                   403: "permission_error", 404: "not_found_error", 413: "request_too_large",
                   429: "rate_limit_error", 500: "api_error", 529: "overloaded_error"}
    FIELDS = frozenset({"model", "messages", "max_tokens", "system", "temperature", "top_p",
                        "top_k", "stop_sequences", "stream", "metadata", "service_tier",
                        "thinking", "tools", "tool_choice", "container", "output_config"})

    def parse(self, ctx: RequestContext) -> ChatCall:
        body = _json_object(ctx.body)
        extra = sorted(set(body) - self.FIELDS)
        if extra:  # Anthropic refuses unknown fields (a `seed`, say)
            raise HttpError(400, f"{extra[0]}: Extra inputs are not permitted", param=extra[0])
        for key in ("model", "max_tokens", "messages"):
            if key not in body:
                raise HttpError(400, f"{key}: Field required", param=key)
        model = body["model"]
        kind = resolve_model(model, ctx.aliases)
        if kind is None:
            raise HttpError(404, f"model: {model} (this server offers {', '.join(MODEL_IDS)})",
                            type="not_found_error", param="model")
        if body.get("stream"):
            raise HttpError(400, "streaming is not supported by the baseline server", param="stream")
        max_tokens = _optional_number(body, "max_tokens", integer=True, lo=1)
        temperature = _optional_number(body, "temperature", integer=False, lo=0, hi=1)
        chars = self._system_chars(body.get("system"))
        messages, message_chars = self._messages(body["messages"])
        return ChatCall(model=model, kind=kind,
                        request=ModelRequest(tuple(messages), temperature=temperature,
                                             max_tokens=max_tokens),
                        prompt_chars=chars + message_chars, request_hash=_request_hash(body))

    @staticmethod
    def _system_chars(system: Any) -> int:
        if system is None:
            return 0
        if isinstance(system, str):
            return len(system)
        if isinstance(system, list) and all(isinstance(b, dict) and b.get("type") == "text"
                                            and isinstance(b.get("text"), str) for b in system):
            return sum(len(b["text"]) for b in system)
        raise HttpError(400, "system: must be a string or a list of text blocks", param="system")

    @staticmethod
    def _messages(raw: Any) -> tuple[list[Message], int]:
        if not isinstance(raw, list) or not raw:
            raise HttpError(400, "messages: must be a non-empty list", param="messages")
        out: list[Message] = []
        chars = 0
        for i, m in enumerate(raw):
            where = f"messages.{i}"
            if not isinstance(m, dict):
                raise HttpError(400, f"{where}: must be an object", param=where)
            role = m.get("role")
            if role not in ("user", "assistant"):
                raise HttpError(400, f"{where}.role: must be user or assistant, not {role!r}",
                                param=f"{where}.role")
            content = m.get("content")
            texts: list[str] = []
            images: list[ImagePart] = []
            if isinstance(content, str):
                texts.append(content)
            elif isinstance(content, list):
                for j, block in enumerate(content):
                    bwhere = f"{where}.content.{j}"
                    btype = block.get("type") if isinstance(block, dict) else None
                    if btype == "text":
                        if not isinstance(block.get("text"), str):
                            raise HttpError(400, f"{bwhere}.text: must be a string", param=bwhere)
                        texts.append(block["text"])
                    elif btype == "image":
                        if role != "user":
                            raise HttpError(400, f"{bwhere}: images are only allowed in user "
                                            "messages", param=bwhere)
                        images.append(AnthropicMessages._image(block.get("source"), bwhere))
                    else:
                        raise HttpError(400, f"{bwhere}.type: must be text or image, not "
                                        f"{btype!r}", param=bwhere)
            else:
                raise HttpError(400, f"{where}.content: must be a string or a list of blocks",
                                param=f"{where}.content")
            text = "\n".join(texts)
            chars += len(text)
            out.append(Message(role=role, text=text, images=tuple(images)))
        if not any(m.role == "user" for m in out):
            raise HttpError(400, "messages: holds no user message", param="messages")
        return out, chars

    @staticmethod
    def _image(source: Any, where: str) -> ImagePart:
        if not isinstance(source, dict) or source.get("type") != "base64":
            raise HttpError(400, f"{where}.source: only base64 sources are supported (the server "
                            "has no network)", param=where)
        if source.get("media_type") != "image/png":
            raise HttpError(400, f"{where}.source.media_type: only image/png is supported, not "
                            f"{source.get('media_type')!r}", param=where)
        return _decode_png_base64(source.get("data"), f"{where}.source.data")

    @staticmethod
    def _message(call: ChatCall, content: list[dict[str, Any]], completion_chars: int
                 ) -> dict[str, Any]:
        return {
            "id": f"msg_{call.request_hash[:24]}",
            "type": "message",
            "role": "assistant",
            "model": call.model,
            "content": content,
            "stop_reason": "end_turn",
            "stop_sequence": None,
            "usage": {"input_tokens": _tokens(call.prompt_chars),
                      "output_tokens": _tokens(completion_chars)},
        }

    def reply_body(self, call: ChatCall, reply: ModelReply) -> dict[str, Any]:
        return self._message(call, [{"type": "text", "text": reply.text}], len(reply.text))

    def empty_body(self, call: ChatCall) -> dict[str, Any]:
        return self._message(call, [], 0)

    def error_body(self, error: HttpError) -> dict[str, Any]:
        etype = error.type if error.type in self.ERROR_TYPES.values() else \
            self.ERROR_TYPES.get(error.status, "api_error" if error.status >= 500
                                 else "invalid_request_error")
        return {"type": "error", "error": {"type": etype, "message": error.message}}

    def rate_limit_error(self, retry_after: int) -> HttpError:
        return HttpError(429, f"Number of requests has exceeded your rate limit (injected fault); "
                         f"retry after {retry_after} s.", type="rate_limit_error",
                         headers=[("Retry-After", str(retry_after))])

    def server_error(self) -> HttpError:
        return HttpError(500, "Internal server error (injected fault).", type="api_error")


class GeminiGenerateContent(ChatProtocol):
    """`POST /v1beta/models/{model}:generateContent` (also under /v1); key header/param ignored."""

    name = "gemini"
    STATUS = {400: "INVALID_ARGUMENT", 401: "UNAUTHENTICATED", 403: "PERMISSION_DENIED",
              404: "NOT_FOUND", 405: "NOT_FOUND", 409: "ABORTED", 411: "INVALID_ARGUMENT",
              413: "INVALID_ARGUMENT", 429: "RESOURCE_EXHAUSTED", 500: "INTERNAL",
              501: "UNIMPLEMENTED", 503: "UNAVAILABLE", 504: "DEADLINE_EXCEEDED"}
    FIELDS = frozenset({"contents", "systemInstruction", "system_instruction", "generationConfig",
                        "generation_config", "safetySettings", "safety_settings", "tools",
                        "toolConfig", "tool_config", "cachedContent", "cached_content"})

    @staticmethod
    def _get(d: dict[str, Any], camel: str, snake: str) -> Any:
        """A field under either of its JSON names (the API takes both)."""
        return d[camel] if camel in d else d.get(snake)

    def parse(self, ctx: RequestContext) -> ChatCall:
        model = ctx.params["model"]
        kind = resolve_model(model, ctx.aliases)
        if kind is None:
            raise HttpError(404, f"models/{model} is not found for API version "
                            f"{ctx.params.get('version', 'v1beta')}, or is not supported for "
                            f"generateContent; this server offers {', '.join(MODEL_IDS)}.")
        body = _json_object(ctx.body)
        extra = sorted(set(body) - self.FIELDS)
        if extra:
            raise HttpError(400, f'Invalid JSON payload received. Unknown name "{extra[0]}": '
                            "Cannot find field.")
        config = self._get(body, "generationConfig", "generation_config") or {}
        if not isinstance(config, dict):
            raise HttpError(400, "generationConfig must be an object")
        named = {"temperature": config.get("temperature"),
                 "max_tokens": self._get(config, "maxOutputTokens", "max_output_tokens"),
                 "seed": config.get("seed"),
                 "candidates": self._get(config, "candidateCount", "candidate_count")}
        temperature = _optional_number(named, "temperature", integer=False, lo=0, hi=2)
        max_tokens = _optional_number(named, "max_tokens", integer=True, lo=1)
        seed = _optional_number(named, "seed", integer=True)
        if named["candidates"] not in (None, 1):
            raise HttpError(400, "only candidateCount = 1 is supported")
        chars = 0
        system = self._get(body, "systemInstruction", "system_instruction")
        if system is not None:
            chars += len(self._content(system, "systemInstruction", system=True).text)
        messages = self._contents(body.get("contents"))
        chars += sum(len(m.text) for m in messages)
        return ChatCall(model=model, kind=kind,
                        request=ModelRequest(tuple(messages), temperature=temperature,
                                             max_tokens=max_tokens, seed=seed),
                        prompt_chars=chars,
                        request_hash=_request_hash({"model": model, "body": body}))

    def _contents(self, raw: Any) -> list[Message]:
        if not isinstance(raw, list) or not raw:
            raise HttpError(400, "contents is not specified" if raw is None
                            else "contents must be a non-empty list")
        out = [self._content(c, f"contents[{i}]") for i, c in enumerate(raw)]
        if not any(m.role == "user" for m in out):
            raise HttpError(400, "contents holds no user turn")
        return out

    def _content(self, content: Any, where: str, *, system: bool = False) -> Message:
        if not isinstance(content, dict):
            raise HttpError(400, f"{where} must be an object")
        role = content.get("role") or "user"
        if role not in ("user", "model") and not system:
            raise HttpError(400, f"{where}.role must be user or model, not {role!r}")
        parts = content.get("parts")
        if not isinstance(parts, list) or not parts:
            raise HttpError(400, f"{where}.parts must be a non-empty list")
        texts: list[str] = []
        images: list[ImagePart] = []
        for j, part in enumerate(parts):
            pwhere = f"{where}.parts[{j}]"
            if not isinstance(part, dict):
                raise HttpError(400, f"{pwhere} must be an object")
            blob = self._get(part, "inlineData", "inline_data")
            if "text" in part:
                if not isinstance(part["text"], str):
                    raise HttpError(400, f"{pwhere}.text must be a string")
                texts.append(part["text"])
            elif blob is not None:
                if role != "user" or system:
                    raise HttpError(400, f"{pwhere}: images are only allowed in user turns")
                if not isinstance(blob, dict):
                    raise HttpError(400, f"{pwhere}.inlineData must be an object")
                mime = self._get(blob, "mimeType", "mime_type")
                if mime != "image/png":
                    raise HttpError(400, f"{pwhere}.inlineData: only image/png is supported, "
                                    f"not {mime!r}")
                images.append(_decode_png_base64(blob.get("data"), f"{pwhere}.inlineData.data",
                                                 urlsafe=True))
            else:
                raise HttpError(400, f"{pwhere}: only text and inlineData parts are supported "
                                "(the server has no network)")
        return Message(role="assistant" if role == "model" else "user", text="\n".join(texts),
                       images=tuple(images))

    @staticmethod
    def _usage(call: ChatCall, completion_chars: int | None) -> dict[str, int]:
        prompt = _tokens(call.prompt_chars)
        usage = {"promptTokenCount": prompt, "totalTokenCount": prompt}
        if completion_chars is not None:
            usage["candidatesTokenCount"] = _tokens(completion_chars)
            usage["totalTokenCount"] = prompt + usage["candidatesTokenCount"]
        return usage

    def reply_body(self, call: ChatCall, reply: ModelReply) -> dict[str, Any]:
        return {"candidates": [{"content": {"role": "model", "parts": [{"text": reply.text}]},
                                "finishReason": "STOP", "index": 0}],
                "usageMetadata": self._usage(call, len(reply.text)),
                "modelVersion": call.model, "responseId": call.request_hash[:24]}

    def empty_body(self, call: ChatCall) -> dict[str, Any]:
        return {"usageMetadata": self._usage(call, None), "modelVersion": call.model,
                "responseId": call.request_hash[:24]}

    def error_body(self, error: HttpError) -> dict[str, Any]:
        status = self.STATUS.get(error.status, "INTERNAL" if error.status >= 500 else "UNKNOWN")
        body: dict[str, Any] = {"code": error.status, "message": error.message, "status": status}
        retry_after = dict(error.headers).get("Retry-After")
        if error.status == 429 and retry_after is not None:
            body["details"] = [{"@type": "type.googleapis.com/google.rpc.RetryInfo",
                                "retryDelay": f"{retry_after}s"}]
        return {"error": body}

    def rate_limit_error(self, retry_after: int) -> HttpError:
        return HttpError(429, "Resource has been exhausted (injected fault); retry after "
                         f"{retry_after} s.", headers=[("Retry-After", str(retry_after))])

    def server_error(self) -> HttpError:
        return HttpError(500, "An internal error has occurred (injected fault).")


ANTHROPIC = AnthropicMessages()
GEMINI = GeminiGenerateContent()


# --- handlers -------------------------------------------------------------------------------


def _error_response(protocol: ChatProtocol, error: HttpError) -> Response:
    return json_response(error.status, protocol.error_body(error), error.headers)


def chat_endpoint(protocol: ChatProtocol) -> Callable[[BaselineServer, RequestContext], Response]:
    """The handler of one protocol's chat route: parse, answer, then maybe inject a fault."""

    def handle(server: BaselineServer, ctx: RequestContext) -> Response:
        server.faults.count_chat_request()
        try:
            call = protocol.parse(ctx)
            try:
                reply = BaselineModel(call.kind).complete(call.request)
            except BadInputError as exc:
                raise HttpError(400, str(exc), param="messages") from None
            except HintbenchError as exc:
                raise HttpError(500, f"the baseline failed: {exc}", type="server_error") from None
        except HttpError as exc:
            return _error_response(protocol, exc)
        fault = server.faults.draw()
        cfg = server.faults.config
        if server.vary_replies:
            reply = server.varied(reply)
        if server.reply_hook is not None:  # tests: echo a header, plant bytes, grow a reply
            try:
                reply = server.reply_hook(reply, ctx)
            except HttpError as exc:  # or answer with an error of the test's choosing
                return _error_response(protocol, exc)
        if fault == "400":
            return _error_response(protocol, HttpError(400, "Bad request (injected fault)."))
        if fault == "429":
            return _error_response(protocol, protocol.rate_limit_error(cfg.retry_after_cap))
        if fault == "500":
            return _error_response(protocol, protocol.server_error())
        if fault == "slow":
            server.sleep(cfg.slow_s)
        if fault == "empty":
            return json_response(200, protocol.empty_body(call))
        body = dumps(protocol.reply_body(call, reply))
        if fault == "truncated":
            body = body[: len(body) // 2]
        return Response(200, body, "application/json")

    return handle


def _model_object(model_id: str) -> dict[str, Any]:
    return {"id": model_id, "object": "model", "created": 0, "owned_by": "hintbench"}


def list_models(server: BaselineServer, ctx: RequestContext) -> Response:
    return json_response(200, {"object": "list", "data": [_model_object(m) for m in MODEL_IDS]})


def get_model(server: BaselineServer, ctx: RequestContext) -> Response:
    model = ctx.params["model"]
    if resolve_model(model, ctx.aliases) is None:
        return _error_response(OPENAI, HttpError(404, f"The model {model!r} does not exist",
                                                 param="model", code="model_not_found"))
    return json_response(200, _model_object(model))


def health(server: BaselineServer, ctx: RequestContext) -> Response:
    return Response(200, b"ok", "text/plain; charset=utf-8")


@dataclass(frozen=True)
class Route:
    method: str
    pattern: re.Pattern[str]
    handler: Callable[[BaselineServer, RequestContext], Response]
    protocol: ChatProtocol = field(default=OPENAI)  # renders this route's errors


def _route(method: str, pattern: str, handler: Callable[[BaselineServer, RequestContext], Response],
           protocol: ChatProtocol = OPENAI) -> Route:
    return Route(method, re.compile(pattern + r"\Z"), handler, protocol)


ROUTES: list[Route] = [
    _route("POST", r"(?:/v1)?/chat/completions", chat_endpoint(OPENAI)),
    _route("POST", r"/v1/messages", chat_endpoint(ANTHROPIC), ANTHROPIC),
    _route("POST", r"/(?P<version>v1beta|v1)/models/(?P<model>[^/:]+):generateContent",
           chat_endpoint(GEMINI), GEMINI),
    _route("GET", r"(?:/v1)?/models", list_models),
    _route("GET", r"(?:/v1)?/models/(?P<model>[^/]+)", get_model),
    _route("GET", r"/health", health),
]


def _protocol_for_path(path: str) -> ChatProtocol:
    """Whose error format answers a request that no route handles."""
    if "/v1beta/" in path or ":generateContent" in path:
        return GEMINI
    if path.endswith("/messages"):
        return ANTHROPIC
    return OPENAI


# --- the HTTP layer -------------------------------------------------------------------------


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = SERVER_HEADER
    sys_version = ""
    server: _HTTPServer

    def version_string(self) -> str:
        return SERVER_HEADER

    def date_time_string(self, timestamp: float | None = None) -> str:
        return FIXED_DATE

    def log_message(self, format: str, *args: Any) -> None:
        if self.server.owner.verbose:
            sys.stderr.write(f"{self.address_string()} - {format % args}\n")

    def setup(self) -> None:
        super().setup()
        try:  # headers and body go out in two writes: don't let Nagle hold the body back
            self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError:
            pass
        self.server.owner._track(self.connection, True)

    def finish(self) -> None:
        try:
            super().finish()
        except OSError:
            pass
        finally:
            self.server.owner._track(self.connection, False)

    def handle(self) -> None:
        try:
            super().handle()
        except (BrokenPipeError, ConnectionResetError, ConnectionAbortedError, TimeoutError):
            self.close_connection = True  # the client went away (a `slow` fault's timeout)

    def do_GET(self) -> None:
        self._dispatch()

    def do_POST(self) -> None:
        self._dispatch()

    def do_PUT(self) -> None:
        self._dispatch()

    def do_DELETE(self) -> None:
        self._dispatch()

    def do_PATCH(self) -> None:
        self._dispatch()

    def _read_body(self) -> bytes:
        if "chunked" in (self.headers.get("Transfer-Encoding") or "").lower():
            raise HttpError(411, "chunked request bodies are not supported; send Content-Length")
        length = self.headers.get("Content-Length")
        if length is None:
            return b""
        try:
            n = int(length)
        except ValueError:
            raise HttpError(400, f"bad Content-Length {length!r}") from None
        if n < 0:
            raise HttpError(400, f"bad Content-Length {length!r}")
        if n > MAX_BODY_BYTES:
            raise HttpError(413, f"the request body is larger than {MAX_BODY_BYTES} bytes")
        return self.rfile.read(n)

    def _dispatch(self) -> None:
        owner = self.server.owner
        owner.faults.count_request()
        path = self.path.split("?", 1)[0]  # a `?key=` parameter is ignored
        protocol: ChatProtocol = _protocol_for_path(path)
        try:
            body = self._read_body()
            allowed: list[str] = []
            for route in ROUTES:
                m = route.pattern.match(path)
                if not m:
                    continue
                if route.method != self.command:
                    allowed.append(route.method)
                    if route.protocol is not OPENAI:
                        protocol = route.protocol
                    continue
                protocol = route.protocol
                ctx = RequestContext(self.command, path, m.groupdict(), body,
                                     {k.lower(): v for k, v in self.headers.items()},
                                     owner.aliases)
                response = route.handler(owner, ctx)
                break
            else:
                if allowed:
                    raise HttpError(405, f"Method {self.command} is not allowed on {path}",
                                    headers=[("Allow", ", ".join(sorted(set(allowed))))])
                hint = ""
                if path.startswith(("/v1/v1/", "/v1/v1beta/")):
                    hint = ("; the Anthropic and Gemini SDKs add the version themselves: use the "
                            "server root as their base URL")
                raise HttpError(404, f"Invalid URL ({self.command} {path}){hint}")
        except HttpError as exc:
            if exc.status in (411, 413):
                self.close_connection = True
            response = _error_response(protocol, exc)
        except Exception as exc:  # a bug: answer 500 rather than drop the connection
            if owner.verbose:
                import traceback

                traceback.print_exc()
            response = _error_response(protocol, HttpError(
                500, f"internal error: {type(exc).__name__}: {exc}", type="server_error"))
        self._send(response)

    def _send(self, response: Response) -> None:
        self.send_response(response.status)
        self.send_header("Content-Type", response.content_type)
        self.send_header("Content-Length", str(len(response.body)))
        for name, value in response.headers:
            self.send_header(name, value)
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        self.wfile.write(response.body)
        self.wfile.flush()


class _HTTPServer(ThreadingHTTPServer):
    daemon_threads = True
    owner: BaselineServer

    def server_bind(self) -> None:
        # HTTPServer.server_bind looks the host name up (getfqdn); we need no name.
        socketserver.TCPServer.server_bind(self)
        host, port = self.server_address[:2]
        self.server_name = str(host)
        self.server_port = int(port)

    def handle_error(self, request: Any, client_address: Any) -> None:
        if self.owner.verbose:
            super().handle_error(request, client_address)


class _HTTPServer6(_HTTPServer):
    address_family = socket.AF_INET6


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class BaselineServer:
    """The server: `start()` serves in a daemon thread and returns the OpenAI base URL."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, faults: FaultConfig | None = None,
                 verbose: bool = False, allow_non_loopback: bool = False,
                 vary_replies: bool = False,
                 reply_hook: Callable[[ModelReply, RequestContext], ModelReply] | None = None,
                 aliases: dict[str, str] | None = None) -> None:
        if not is_loopback(host) and not allow_non_loopback:
            raise ServeError(f"host {host!r} is not a loopback address; the baseline server is "
                             "meant for this machine only (pass --allow-non-loopback to override)")
        if not (0 <= port <= 65535):
            raise ServeError(f"port must be between 0 and 65535, not {port}")
        self.host = host
        self.requested_port = port
        self.verbose = verbose
        self.faults = FaultInjector(faults)
        # Like a real model at temperature > 0: the same request gets different bytes each
        # time (the path stays the baseline's), so a re-recorded episode leaves other exchanges.
        self.vary_replies = vary_replies
        self.reply_hook = reply_hook
        # Other names for the baselines (a model that is "really" a baseline, under its own id).
        self.aliases = dict(aliases or {})
        bad = [a for a, target in self.aliases.items() if target not in MODEL_IDS]
        if bad:
            raise ServeError(f"--alias {bad[0]}={self.aliases[bad[0]]}: the target must be one "
                             f"of {', '.join(MODEL_IDS)}")
        self._replies = 0
        self._replies_lock = threading.Lock()
        self._httpd: _HTTPServer | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._conn_lock = threading.Lock()
        self._connections: set[socket.socket] = set()

    def varied(self, reply: ModelReply) -> ModelReply:
        """The reply with a note that depends on a counter and the clock."""
        import time

        with self._replies_lock:
            self._replies += 1
            n = self._replies
        note = f"\n\n(reply {n}, {time.monotonic_ns()} ns)"
        return ModelReply(reply.text + note, reply.usage, reply.latency_s, reply.model_reported,
                          reply.extra)

    # lifecycle

    def start(self) -> str:
        if self._httpd is not None:
            return self.url
        cls = _HTTPServer6 if ":" in self.host else _HTTPServer
        try:
            httpd = cls((self.host, self.requested_port), _Handler)
        except OSError as exc:
            raise ServeError(f"cannot listen on {self.host}:{self.requested_port}: "
                             f"{exc.strerror or exc}") from None
        httpd.owner = self
        self._httpd = httpd
        self._stopping.clear()
        self._thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="hintbench-baseline-server", daemon=True)
        self._thread.start()
        return self.url

    def stop(self) -> None:
        httpd, self._httpd = self._httpd, None
        if httpd is None:
            return
        self._stopping.set()  # wakes `slow` faults
        httpd.shutdown()
        httpd.server_close()
        with self._conn_lock:
            conns = list(self._connections)
        for conn in conns:  # idle keep-alive connections would otherwise linger
            try:
                conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

    def __enter__(self) -> BaselineServer:
        self.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    # state

    @property
    def port(self) -> int:
        if self._httpd is None:
            raise RuntimeError("the server is not running")
        return self._httpd.server_port

    @property
    def root_url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    @property
    def url(self) -> str:
        """The OpenAI base URL, `http://127.0.0.1:<port>/v1`."""
        return f"{self.root_url}/v1"

    @property
    def anthropic_url(self) -> str:
        """The Anthropic base URL (the SDK appends /v1/messages): the server root."""
        return self.root_url

    @property
    def gemini_url(self) -> str:
        """The Gemini base URL (the SDK appends /v1beta/models/...): the server root."""
        return self.root_url

    def stats(self) -> dict[str, Any]:
        """`requests` (all HTTP), `chat_requests`, `draws` (chat requests that would have
        succeeded), `faults` (injected, by kind) and `sequence` (each draw's fault or None)."""
        return self.faults.stats()

    def sleep(self, seconds: float) -> None:
        """Sleep, waking early when the server stops."""
        self._stopping.wait(seconds)

    def _track(self, conn: socket.socket, add: bool) -> None:
        with self._conn_lock:
            if add:
                self._connections.add(conn)
            else:
                self._connections.discard(conn)
