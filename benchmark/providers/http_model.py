"""The retry loop shared by every HTTP provider (OpenAI-compatible, Anthropic, Gemini).

A subclass builds its SDK client (`_make_client`), the JSON body it sends (`request_body`: the
exact wire body, used for the recorder's synthetic failure marker and for naming a replay
mismatch), the URL it posts to (`endpoint_url`), and one HTTP attempt (`_attempt`, given the
request and that body): a `ModelReply`, or a failure `(kind, message, retry_after, retryable)`.
Retries follow `RetryPolicy`; the SDKs' own retries are always off; a replay makes one attempt.
"""

from __future__ import annotations

import json
import os
import time
import zlib
from collections.abc import Callable, Iterator
from typing import Any

from benchmark.errors import BadInputError
from benchmark.limits import MAX_BODY_BYTES
from benchmark.providers.base import ModelReply, ModelRequest, ProviderError
from benchmark.providers.retry import RetryPolicy, is_retryable_status
from benchmark.secrets import DUMMY_KEY, redact_secrets, register_secret
from benchmark.text import clip, valid_unicode

Failure = tuple[str, str, "str | None", bool]  # kind, message, retry_after, retryable


class AttemptHooks:
    """Called around each HTTP attempt; the recorder uses them to drop retried attempts."""

    def before_attempt(self) -> None: ...

    def discard_attempt(self) -> None: ...

    def on_final_failure(self, kind: str, body: dict[str, Any], message: str = "") -> None: ...


def reraise_replay_mismatch(exc: BaseException) -> None:
    """A replayed request that matches no recorded one surfaces as a connection error."""
    from vcr.errors import CannotOverwriteExistingCassetteException

    cause: BaseException | None = exc
    while cause is not None:
        if isinstance(cause, CannotOverwriteExistingCassetteException):
            raise cause
        cause = cause.__cause__ or cause.__context__


def resolve_api_key(variables: tuple[str, ...], base_url: str, default_base_url: str, *,
                    replay: bool, what: str, key_env: str | None = None) -> tuple[str, str | None]:
    """The key to send and the variable it came from (None for the dummy key).

    * A replay always sends a dummy key: it talks to a submitter's recorded URL through vcrpy,
      and no real key goes near it.
    * `key_env` (`--api-key-env NAME`): the key in that variable, sent to whatever URL the run
      uses. This is the only way a real key reaches a `--base-url`.
    * The provider's own API (no `--base-url`): the key from its usual variables.
    * Any other `--base-url` (serve-baseline, llama.cpp, vLLM ...): the dummy key, even when the
      provider's variable is set, so a local or third-party server never sees that key.
    """
    if replay:
        return DUMMY_KEY, None
    if key_env:
        key = os.environ.get(key_env)
        if not key:
            raise BadInputError(f"--api-key-env {clip(key_env)}: that variable is not set")
        return key, key_env
    if base_url.rstrip("/") != default_base_url.rstrip("/"):
        return DUMMY_KEY, None
    for var in variables:
        key = os.environ.get(var)
        if key:
            return key, var
    names = " or ".join(variables)
    raise BadInputError(f"set {names} in the environment (keys are never read from flags or "
                        f"files), or point --base-url at a local {what} server")


class HttpChatModel:
    """A chat model behind an official SDK, retried by hintbench (see `retry.py`)."""

    provider = "abstract"
    default_base_url = ""
    accepts_images = True
    key_variables: tuple[str, ...] = ()
    server_kind = ""  # "a local <server_kind> server", in the message for a missing key

    def __init__(self, model: str, *, base_url: str | None = None, policy: RetryPolicy | None = None,
                 replay: bool = False, hooks: AttemptHooks | None = None,
                 sleep: Callable[[float], None] = time.sleep,
                 call_budget: Callable[[], None] | None = None, key_env: str | None = None):
        self.model = model
        self.name = f"{self.provider}:{model}"
        self.base_url = base_url or self.default_base_url
        self.policy = policy or RetryPolicy()
        self.replay = replay
        self.hooks = hooks or AttemptHooks()
        self.sleep = sleep
        self.call_budget = call_budget
        self.calls = 0
        self.last_body: dict[str, Any] | None = None
        # (kind, message) of the last attempt that failed for good, e.g. ("connection", ...):
        # the recorder stops a run whose server is gone instead of failing every episode.
        self.last_failure: tuple[str, str] | None = None
        # Called before each retry with (retry number, retries allowed, reason, wait in s),
        # so the recorder can show retries as they happen.
        self.on_retry: Callable[[int, int, str, float], None] | None = None
        key, source = resolve_api_key(self.key_variables, self.base_url, self.default_base_url,
                                      replay=replay, what=self.server_kind, key_env=key_env)
        if source is not None:  # an echoed key is redacted wherever a reply is kept
            register_secret(key)
        self.key_source = source  # the variable the key came from (None: the dummy key)
        self._key = key  # for `probe_request` only; never printed or stored
        self.client = self._make_client(key)

    # --- provided by each provider --------------------------------------------------------
    def _make_client(self, api_key: str) -> Any:
        raise NotImplementedError

    def endpoint_url(self) -> str:
        """The URL each chat request goes to (for the recorder's synthetic failure marker)."""
        raise NotImplementedError

    def request_body(self, request: ModelRequest) -> dict[str, Any]:
        raise NotImplementedError

    def _attempt(self, request: ModelRequest, body: dict[str, Any]) -> ModelReply | Failure:
        raise NotImplementedError

    def probe_request(self) -> tuple[str, dict[str, str]]:
        """(URL, headers) of the cheapest request that shows the server is there and takes the
        key: a GET of the provider's model list, with the key header its SDK sends."""
        raise NotImplementedError

    # --- the loop ---------------------------------------------------------------------------
    def complete(self, request: ModelRequest) -> ModelReply:
        body = self.request_body(request)
        self.last_body = body
        retries = 0 if self.replay else self.policy.max_retries
        last_error = "no attempt made"
        for attempt in range(retries + 1):
            if self.call_budget is not None:
                self.call_budget()
            self.calls += 1
            self.hooks.before_attempt()
            started = time.monotonic()
            try:
                outcome = self._attempt(request, body)
            except BodyTooLarge as exc:  # not retried: a runaway reply would run away again
                outcome = ("oversize", str(exc), None, False)
            latency = round(time.monotonic() - started, 3)
            if isinstance(outcome, ModelReply):
                return received_reply(outcome, None if self.replay else latency)
            kind, message, retry_after, retryable = outcome
            last_error = message
            if not retryable or attempt == retries:
                self.last_failure = (kind, message)
                self.hooks.on_final_failure(kind, body, message)
                raise ProviderError(message)
            self.hooks.discard_attempt()
            wait = self.policy.wait_s(attempt + 1, retry_after)
            if self.on_retry is not None:
                self.on_retry(attempt + 1, retries, message, wait)
            self.sleep(wait)
        raise ProviderError(last_error)


class BodyTooLarge(Exception):
    """A response body beyond MAX_BODY_BYTES (raised while it is read, so nothing larger is
    ever held in memory, stored by vcrpy or parsed by an SDK)."""


class _LimitedStream:
    """An httpcore response stream that stops once the body, or its gzip-decoded form, passes
    `limit` bytes (a small compressed body can inflate to gigabytes when vcrpy decodes it)."""

    def __init__(self, stream: Any, limit: int, gzipped: bool):
        self._stream, self._limit = stream, limit
        self._inflate = zlib.decompressobj(16 + zlib.MAX_WBITS) if gzipped else None

    def __iter__(self) -> Iterator[bytes]:
        raw = decoded = 0
        for chunk in self._stream:
            raw += len(chunk)
            if self._inflate is not None:
                data = chunk
                while data and decoded <= self._limit:
                    decoded += len(self._inflate.decompress(data, self._limit + 1))
                    data = self._inflate.unconsumed_tail
            if max(raw, decoded) > self._limit:
                raise BodyTooLarge(f"the response body is larger than {self._limit:,} bytes, the "
                                   "limit on one reply; nothing of it is kept")
            yield chunk

    def close(self) -> None:
        if hasattr(self._stream, "close"):
            self._stream.close()


class _LimitedPool:
    """Wraps an httpx2 transport's connection pool, below vcrpy's patch of the transport, so
    every response stream it returns is a `_LimitedStream`."""

    def __init__(self, pool: Any, limit: int):
        self._pool, self._limit = pool, limit

    def handle_request(self, request: Any) -> Any:
        response = self._pool.handle_request(request)
        headers = {k.lower(): v for k, v in response.headers}
        length = headers.get(b"content-length", b"")
        if length.isdigit() and int(length) > self._limit:
            response.close()
            raise BodyTooLarge(f"the response body is {int(length):,} bytes; the limit on one "
                               f"reply is {self._limit:,}, and nothing of it is kept")
        gzipped = headers.get(b"content-encoding", b"").strip().lower() == b"gzip"
        response.stream = _LimitedStream(response.stream, self._limit, gzipped)
        return response

    def __getattr__(self, name: str) -> Any:
        return getattr(self._pool, name)


def limit_response_bytes(http_client: Any, limit: int = MAX_BODY_BYTES) -> None:
    """Make every response that `http_client` (an SDK's httpx2.Client) reads stop at `limit`
    bytes, raising BodyTooLarge: what `record` stores is then always what `verify` accepts."""
    transports = [getattr(http_client, "_transport", None),
                  *(getattr(http_client, "_mounts", None) or {}).values()]
    for transport in transports:
        pool = getattr(transport, "_pool", None)
        if pool is not None and not isinstance(pool, _LimitedPool):
            transport._pool = _LimitedPool(pool, limit)


def received_reply(reply: ModelReply, latency_s: float | None) -> ModelReply:
    """A reply as hintbench keeps it: every text field valid Unicode (a lone surrogate, such as
    a JSON "\\ud800", becomes U+FFFD here, so transcripts, the next request of a chat and every
    page can be written) and any echoed key redacted, as the cassette stores it. The cassette
    keeps the body's bytes as received; recording and replay both pass through here, so they
    see the same text."""

    def clean(value: Any) -> Any:
        return redact_secrets(valid_unicode(value)) if isinstance(value, str) else value

    return ModelReply(clean(reply.text), reply.usage, latency_s, clean(reply.model_reported),
                      {k: clean(v) for k, v in reply.extra.items()})


def call_stainless(sdk: Any, call: Callable[[], Any], timeout_s: float) -> Any:
    """One call through an SDK generated the same way as openai's and anthropic's (shared error
    classes): the raw response, or a Failure classified for hintbench's retry policy."""
    try:
        return call()
    except sdk.APIStatusError as exc:
        synthetic = exc.response.headers.get("x-hintbench-synthetic")
        if synthetic:  # a replayed timeout or connection failure (see cassettes.py)
            return (synthetic, error_message(exc.response.text), None, True)
        status = exc.status_code
        return ("status", f"HTTP {status}: {short(exc.response.text)}",
                exc.response.headers.get("retry-after"), is_retryable_status(status))
    except sdk.APITimeoutError:
        return ("timeout", f"no response within {timeout_s:g} s", None, True)
    except sdk.APIConnectionError as exc:
        reraise_replay_mismatch(exc)
        return ("connection", f"connection failed: {exc.__cause__ or exc}", None, True)


def token_count(value: Any) -> int | None:
    """A reported token count, or None when the provider sent something that is not one."""
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 \
        else None


def make_reply(text: str, usage: Any, prompt_key: str, completion_key: str, model: Any,
               response_id: Any, *, cut_off: bool = False, call_id: Any = None) -> ModelReply:
    """A ModelReply from a provider's parsed body. Every field a provider reports is checked,
    since a recorded body may be anything: what is not the right type is left out. `cut_off`:
    the provider says it stopped at max_tokens; `call_id`: the id of the tool call that carried
    a structured answer (both kept in `extra` only when set, so text replies are unchanged)."""
    tokens = None
    if isinstance(usage, dict) and prompt_key in usage:
        prompt = token_count(usage.get(prompt_key))
        completion = token_count(usage.get(completion_key) or 0)
        if prompt is not None and completion is not None:
            tokens = {"prompt": prompt, "completion": completion}
    extra: dict[str, Any] = {"response_id": response_id if isinstance(response_id, str) else None}
    if cut_off:
        extra["cut_off"] = True
    if isinstance(call_id, str) and call_id:
        extra["call_id"] = call_id
    return ModelReply(text, tokens, None, model if isinstance(model, str) else None, extra)


def error_message(text: str) -> str:
    """`error.message` of an error body (OpenAI, Anthropic and Gemini all nest it so)."""
    try:
        return str(json.loads(text)["error"]["message"])
    except (ValueError, KeyError, TypeError):
        return short(text)


def short(text: str, limit: int = 300) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit] + "..."
