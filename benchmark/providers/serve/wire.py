"""What the baseline server's three wire protocols share: errors, responses, parsed calls, the
model names it answers to, request-field and image decoding.

Each protocol (`openai_wire`, `anthropic_wire`, `gemini_wire`) is a `ChatProtocol`: it parses a
request into a `ChatCall` and renders replies and errors in its provider's format. A call whose
request asks for a structured (JSON) answer has `request.answer_format == "json"`; the baseline
then answers with the JSON object alone, and the protocol wraps it the way its provider does.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import io
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from benchmark.errors import HintbenchError
from benchmark.providers.base import ImagePart, ModelReply, ModelRequest
from benchmark.providers.baselines import KINDS

SERVER_HEADER = "hintbench-baseline"
SYSTEM_FINGERPRINT = "hintbench-baseline"
MODEL_IDS: tuple[str, ...] = tuple(f"baseline-{k}" for k in KINDS)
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


def tokens(chars: int) -> int:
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




@dataclass(frozen=True)
class ChatCall:
    """A parsed chat request: what the baseline is asked, and what the reply must echo."""

    model: str  # the requested name, echoed
    kind: str  # the baseline kind
    request: ModelRequest
    prompt_chars: int
    request_hash: str  # sha256 hex of the canonical request JSON
    answer_tool: str | None = None  # Anthropic: the tool a json answer is forced through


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

    def reply_bytes(self, call: ChatCall, reply: ModelReply) -> bytes:
        """The 200 body's bytes (a protocol that embeds the answer's raw JSON overrides it)."""
        return dumps(self.reply_body(call, reply))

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


def decode_png_data_url(url: Any, where: str) -> ImagePart:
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
    return decode_png_base64(m["data"], where, bad_base64_code="invalid_image_url")


def decode_png_base64(data: Any, where: str, *, urlsafe: bool = False,
                       bad_base64_code: str = "invalid_image") -> ImagePart:
    """A base64 PNG (also URL-safe base64 when `urlsafe`) as an ImagePart, or a 400."""
    # Deferred for start-up cost: Pillow, only for a request that carries an image.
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


def optional_number(body: dict[str, Any], key: str, *, integer: bool, lo: float | None = None,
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



def json_object(raw: bytes) -> dict[str, Any]:
    try:
        body = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise HttpError(400, f"the request body is not valid JSON ({exc})") from None
    if not isinstance(body, dict):
        raise HttpError(400, "the request body must be a JSON object")
    return body


def request_hash(data: Any) -> str:
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


