"""A loopback HTTP server that speaks the OpenAI, Anthropic and Gemini chat protocols, answered by
baselines.

hintbench records real HTTP exchanges (vcrpy, through the real provider SDKs); this server lets it
do that with no provider and no network: the in-process baseline agents (`benchmark.providers.
baselines`) answer chat requests over HTTP. Only the standard library is used
(`http.server.ThreadingHTTPServer`), HTTP/1.1 with Content-Length, so clients keep connections
alive. It binds 127.0.0.1 by default and refuses any non-loopback host unless asked explicitly.

Endpoints (a route table, `ROUTES`, maps a method and a path pattern to a handler; each chat
route has a `ChatProtocol` that parses its requests and renders its replies and errors, one
module each under `benchmark/providers/serve/`, where each protocol's structured-answer mode is
described too):

* ``POST /v1/chat/completions`` (and ``/chat/completions``): OpenAI (`serve/openai_wire.py`);
* ``POST /v1/messages``: Anthropic, base URL the server root (`serve/anthropic_wire.py`);
* ``POST /v1beta/models/{model}:generateContent`` (also ``/v1/...``): Gemini, base URL the
  server root (`serve/gemini_wire.py`);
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

Faults (`FaultConfig`, see `serve/faults.py`) test retry logic. With `vary_replies` every reply
gets a note with a counter and the clock (a JSON answer gets trailing spaces instead, so it stays
JSON), like a model sampled at a temperature above 0. `BaselineServer.stats()` counts requests
and injected faults.
"""

from __future__ import annotations

import ipaddress
import re
import socket
import socketserver
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from benchmark.errors import BadInputError, HintbenchError
from benchmark.providers.base import ModelReply
from benchmark.providers.baselines import BaselineModel
from benchmark.providers.serve.anthropic_wire import ANTHROPIC, AnthropicMessages
from benchmark.providers.serve.faults import (
    FAULT_KINDS,
    RETRYABLE_FAULT_KINDS,
    FaultConfig,
    FaultInjector,
)
from benchmark.providers.serve.gemini_wire import GEMINI, GeminiGenerateContent
from benchmark.providers.serve.openai_wire import OPENAI, OpenAIChat
from benchmark.providers.serve.wire import (
    MODEL_IDS,
    SERVER_HEADER,
    ChatCall,
    ChatProtocol,
    HttpError,
    RequestContext,
    Response,
    ServeError,
    json_response,
    resolve_model,
)

__all__ = [
    "ANTHROPIC", "FAULT_KINDS", "GEMINI", "MODEL_IDS", "OPENAI", "RETRYABLE_FAULT_KINDS",
    "AnthropicMessages", "BaselineServer", "ChatCall", "ChatProtocol", "FaultConfig",
    "GeminiGenerateContent", "HttpError", "OpenAIChat", "RequestContext", "ServeError",
    "resolve_model",
]

FIXED_DATE = "Thu, 01 Jan 1970 00:00:00 GMT"
MAX_BODY_BYTES = 64 * 1024 * 1024  # a request body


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
            reply = server.varied(reply, call.request.answer_format == "json")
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
        body = protocol.reply_bytes(call, reply)
        if fault == "truncated":
            body = body[: len(body) // 2]
        return Response(200, body, "application/json")

    return handle


def _model_object(model_id: str) -> dict[str, Any]:
    return {"id": model_id, "object": "model", "created": 0, "owned_by": "hintbench"}


def list_models(server: BaselineServer, ctx: RequestContext) -> Response:
    return json_response(200, {"object": "list", "data": [_model_object(m) for m in MODEL_IDS]})


def list_gemini_models(server: BaselineServer, ctx: RequestContext) -> Response:
    """Gemini's model list (`GET /v1beta/models`), as `record` asks for it before it starts."""
    return json_response(200, {"models": [{"name": f"models/{m}", "displayName": m,
                                           "supportedGenerationMethods": ["generateContent"]}
                                          for m in MODEL_IDS]})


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
    _route("GET", r"/v1beta/models", list_gemini_models, GEMINI),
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

    def varied(self, reply: ModelReply, json_answer: bool = False) -> ModelReply:
        """The reply with a note that depends on a counter and the clock."""
        import time

        with self._replies_lock:
            self._replies += 1
            n = self._replies
        note = f"\n\n(reply {n}, {time.monotonic_ns()} ns)" if not json_answer \
            else " " * (1 + n % 97)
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

