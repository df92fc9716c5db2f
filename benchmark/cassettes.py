"""Every vcrpy setting in ONE module: modes, matchers, filters, the persister, image blobs.

A recorded run is a folder `cassettes/<run-id>/`:
  run.json                          config, manifest, results, recording details
  <problem-id>/trial-<k>.json.gz    one cassette per episode: the ordered list of its exchanges
  interactions/<sha256>.json.gz     one exchange (request + response), stored once, shared by
                                    every cassette that contains exactly the same exchange
  images/<pixel-digest>.png         image payloads, stored once; requests hold the digest

* Matching: method, scheme, host, port, path, query and the canonical JSON body. Interactions
  play in recorded order with no playback repeats: the k-th request of a replay is compared
  with the k-th recorded exchange only (`ordered_playback_class`), so a replay's matching is
  linear in the episode's length.
* Record mode is `none` unless `hintbench record` runs; nothing else turns recording on.
* Secrets: request headers are reduced to `content-type` (so authorization, x-api-key,
  x-goog-api-key, openai-organization, openai-project and cookies never reach disk); the `key`
  query parameter is dropped; response headers are reduced to `content-type` and `retry-after`
  (vcrpy's filter_headers never touches responses, so `before_record_response` does it); and
  the values of the provider key variables are replaced wherever they appear.
* Images: `before_record_request` runs on the stored request and on every fresh request before
  matching; it replaces each base64 image with `hintbench-image:<pixel digest>`, so cassettes
  stay small and matching is symmetric. A drifted image then fails to match: "image drift".
* Files are gzip-compressed JSON written through `vcr.serialize` (which turns bodies into
  text), atomically, with mtime 0 so the same exchanges give the same bytes.
"""

from __future__ import annotations

import base64
import contextlib
import copy
import functools
import gzip
import hashlib
import json
import re
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl, urlencode, urlsplit, urlunsplit

from benchmark.errors import BadInputError
from benchmark.fileio import write_bytes_atomic
from benchmark.jsonio import JsonDepthError, loads_json
from benchmark.limits import MAX_DECOMPRESSED_BYTES, MAX_EXCHANGES_PER_CASSETTE
from benchmark.secrets import SECRET_ENV_VARS, redact_json_text, redact_secrets

__all__ = ["SECRET_ENV_VARS"]  # re-exported: the variables whose values are redacted

KEPT_REQUEST_HEADERS = frozenset({"content-type"})
KEPT_RESPONSE_HEADERS = frozenset({"content-type", "retry-after", "x-hintbench-synthetic"})
DROPPED_QUERY_PARAMS = frozenset({"key"})
IMAGE_REF = "hintbench-image:"
_IMAGE_DIGEST = re.compile(re.escape(IMAGE_REF) + r"([0-9a-f]{64})")
_DATA_URL = re.compile(r"^data:image/png;base64,(.*)$", re.S)
MAX_CASSETTE_BYTES = MAX_DECOMPRESSED_BYTES  # decompressed, per file: refuse anything larger
FORMAT = "hintbench-cassette"

# Images seen by before_record_request in this process, waiting for the persister to write them.
_pending_images: dict[str, bytes] = {}


class CassetteError(BadInputError):
    """A cassette file is missing, malformed or too large."""


def canonical_json(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


_MIME_KEYS = ("media_type", "mime_type", "mimeType")


def _digest(png: bytes) -> str:
    # Deferred for start-up cost: the map renderer imports Pillow, which only image hints need.
    from benchmark.hints.image import drawn_pixel_digest, pixel_digest

    drawn = drawn_pixel_digest(png)  # an image this replay or recording drew itself
    if drawn is not None:
        return drawn
    try:
        return pixel_digest(png)
    except ValueError as exc:  # an image in a stored request of a submitted run
        raise CassetteError(f"a request holds an image hintbench cannot take: {exc}") from None


def _swap_images(node: Any) -> Any:
    """Replace every base64 PNG by its pixel digest, in each provider's image-part format:
    OpenAI `image_url` data URLs, Anthropic `source` {media_type, data} and Gemini
    `inline_data`/`inlineData` {mime_type|mimeType, data}."""
    if isinstance(node, dict):
        if isinstance(node.get("data"), str) and any(node.get(k) == "image/png"
                                                     for k in _MIME_KEYS):
            if node["data"].startswith(IMAGE_REF):  # vcrpy may run the hook twice on a request
                return node
            # google-genai writes URL-safe base64 (-_); accept it as well as the standard +/.
            png = base64.b64decode(node["data"], altchars=b"-_")
            digest = _digest(png)
            _pending_images.setdefault(digest, png)
            return {**{k: _swap_images(v) for k, v in node.items() if k != "data"},
                    "data": IMAGE_REF + digest}
        return {k: _swap_images(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_swap_images(v) for v in node]
    if isinstance(node, str):
        m = _DATA_URL.match(node)
        if m:
            png = base64.b64decode(m.group(1))
            digest = _digest(png)
            _pending_images.setdefault(digest, png)
            return IMAGE_REF + digest
    return node


_canonical_cache: dict[bytes, bytes] = {}


def canonical_request_body(body: bytes | str | None) -> bytes | None:
    """The stored/matched form of a JSON body: images as digests, keys sorted, secrets redacted.

    vcrpy canonicalises each request several times while matching; the small cache keyed by
    the body's sha256 spares re-decoding its images each time.
    """
    if body is None:
        return None
    raw = body if isinstance(body, bytes) else body.encode("utf-8")
    key = hashlib.sha256(raw).digest()
    hit = _canonical_cache.get(key)
    if hit is None:
        hit = _canonical(raw)
        if len(_canonical_cache) > 256:
            _canonical_cache.clear()
        _canonical_cache[key] = hit
    return hit


def _canonical(raw: bytes) -> bytes:
    text = raw.decode("utf-8")
    try:
        data = json.loads(text)
    except ValueError:
        return redact_secrets(text).encode("utf-8")
    return redact_json_text(canonical_json(_swap_images(data))).encode("utf-8")


def before_record_request(request: Any) -> Any:
    """vcrpy hook (on a copy of every request): drop secrets and volatile headers, swap images."""
    for name in [n for n in request.headers if n.lower() not in KEPT_REQUEST_HEADERS]:
        del request.headers[name]
    request.uri = redact_secrets(_without_dropped_params(request.uri))
    request.body = canonical_request_body(request.body)
    return request


@functools.lru_cache(maxsize=64)
def _without_dropped_params(uri: str) -> str:
    """`uri` without the DROPPED_QUERY_PARAMS (remembered: a run posts to one or two URLs, and
    splitting and re-joining one cost ~10 us per request)."""
    parts = urlsplit(uri)
    query = [(k, v) for k, v in parse_qsl(parts.query, keep_blank_values=True)
             if k not in DROPPED_QUERY_PARAMS]
    return urlunsplit(parts._replace(query=urlencode(query)))


def before_record_response(response: dict[str, Any]) -> dict[str, Any]:
    """vcrpy hook: keep only content-type and retry-after headers; redact key values."""
    response["headers"] = {k: v for k, v in response.get("headers", {}).items()
                           if k.lower() in KEPT_RESPONSE_HEADERS}
    body = response.get("body", {}).get("string")
    if isinstance(body, bytes):
        response["body"]["string"] = redact_json_text(body.decode("utf-8", "replace")).encode("utf-8")
    return response


def json_body_matcher(r1: Any, r2: Any) -> None:
    """vcrpy matcher: the canonical JSON bodies are equal (both already canonicalised)."""
    if (r1.body or b"") != (r2.body or b""):
        raise AssertionError("request bodies differ")


def _gz(data: bytes) -> bytes:
    return gzip.compress(data, compresslevel=9, mtime=0)


# A compressed file up to this size is read whole and inflated in one call (most of a
# verify's reads: one small exchange each); anything else streams through gzip.GzipFile.
_ONE_CALL_GZ_BYTES = 1 << 20


def read_gz(path: Path, limit: int = MAX_CASSETTE_BYTES) -> bytes:
    """Decompress a gzip file, refusing more than `limit` bytes (cassettes are untrusted)."""
    try:
        with open(path, "rb") as fh:
            packed = fh.read(_ONE_CALL_GZ_BYTES + 1)
    except OSError as exc:
        raise CassetteError(f"{path}: not a readable gzip file ({exc})") from None
    if len(packed) <= _ONE_CALL_GZ_BYTES:
        inflate = zlib.decompressobj(wbits=31)  # a gzip member, its CRC and length checked
        try:
            data = inflate.decompress(packed, limit + 1)
        except zlib.error:
            data = None  # refused below, by the reader that names the fault
        if data is not None and len(data) > limit:
            raise CassetteError(f"{path}: larger than {limit} bytes when decompressed")
        if data is not None and inflate.eof and not inflate.unused_data:
            return data  # exactly one complete member: what GzipFile would return
    return _read_gz_streaming(path, limit)


def _read_gz_streaming(path: Path, limit: int) -> bytes:
    try:
        with gzip.open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except (OSError, EOFError, zlib.error) as exc:
        raise CassetteError(f"{path}: not a readable gzip file ({exc})") from None
    if len(data) > limit:
        raise CassetteError(f"{path}: larger than {limit} bytes when decompressed")
    return data


def read_gz_json(path: Path, limit: int = MAX_CASSETTE_BYTES) -> Any:
    """Read gzip-compressed JSON with a size limit on the decompressed text."""
    data = read_gz(path, limit)
    try:
        return loads_json(data.decode("utf-8"), path)
    except JsonDepthError as exc:
        raise CassetteError(str(exc)) from None
    except (UnicodeError, ValueError) as exc:
        raise CassetteError(f"{path}: not valid JSON ({exc})") from None


class _Decoded:
    """What vcrpy's `deserialize` reads a cassette document with: one already decoded."""

    @staticmethod
    def deserialize(document: Any) -> Any:
        return document


class HintbenchPersister:
    """vcrpy persister: gzip JSON cassettes whose exchanges live in a content-addressed store."""

    @staticmethod
    def _run_folder(cassette_path: Path) -> Path:
        return cassette_path.parent.parent

    @classmethod
    def load_cassette(cls, cassette_path: str | Path, serializer: Any) -> Any:
        from vcr.persisters.filesystem import CassetteNotFoundError
        from vcr.serialize import deserialize

        path = Path(cassette_path)
        if not path.is_file():
            raise CassetteNotFoundError()
        interactions, seen = [], set()
        for exchange in cassette_interactions(path):
            # vcrpy converts each response in place: an exchange the episode repeats gets a
            # copy of its own.
            interactions.append(exchange if id(exchange) not in seen
                                else json.loads(json.dumps(exchange)))
            seen.add(id(exchange))
        try:
            # The exchanges are already decoded: vcrpy gets them through a serializer that
            # hands the document over as it is (vcrpy's JSON one would need it as text, which
            # cost an encode and a decode of every exchange).
            return deserialize({"version": 1, "interactions": interactions}, _Decoded)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise CassetteError(f"{path}: malformed exchange ({exc!r})") from None

    @classmethod
    def save_cassette(cls, cassette_path: str | Path, cassette_dict: dict[str, Any],
                      serializer: Any) -> None:
        from vcr.serialize import serialize

        path = Path(cassette_path)
        run = cls._run_folder(path)
        doc = json.loads(serialize(cassette_dict, serializer))
        refs = []
        for interaction in doc["interactions"]:
            text = canonical_json(interaction).encode("utf-8")
            sha = hashlib.sha256(text).hexdigest()
            blob = run / "interactions" / f"{sha}.json.gz"
            if not blob.exists():
                write_bytes_atomic(blob, _gz(text))
            refs.append(sha)
            for digest in _IMAGE_DIGEST.findall(interaction["request"].get("body") or ""):
                image = run / "images" / f"{digest}.png"
                if not image.exists() and digest in _pending_images:
                    write_bytes_atomic(image, _pending_images[digest])
        cassette = {"format": FORMAT, "version": 1, "interactions": refs}
        write_bytes_atomic(path, _gz((canonical_json(cassette) + "\n").encode("utf-8")))


def load_interaction(store: Path, ref: Any) -> dict[str, Any]:
    """One stored exchange, checked against its content hash."""
    if not isinstance(ref, str) or not re.fullmatch(r"[0-9a-f]{64}", ref):
        raise CassetteError(f"bad interaction reference {ref!r}")
    path = store / f"{ref}.json.gz"
    if not path.is_file():
        raise CassetteError(f"missing exchange {path}")
    data = read_gz_json(path)
    try:
        text = canonical_json(data).encode("utf-8")
    except UnicodeError:
        raise CassetteError(f"{path}: holds text that is not valid Unicode") from None
    if hashlib.sha256(text).hexdigest() != ref:
        raise CassetteError(f"{path}: content does not match its hash (edited?)")
    if not (isinstance(data, dict) and isinstance(data.get("request"), dict)
            and isinstance(data.get("response"), dict)):
        raise CassetteError(f"{path}: not a request/response exchange")
    return data


# vcrpy's patcher groups for libraries an SDK may not be installed beside, with the top-level
# modules each group imports. vcrpy tries those imports on every cassette it opens, and a failed
# import searches the whole path again each time (~0.5 ms an episode); a library that is not
# installed cannot send a request, so its patch is skipped. httplib, requests, urllib3 and
# httpx2 are always patched, so nothing a replay sends can reach the network unrecorded.
_OPTIONAL_PATCHERS = {"boto3": ("botocore",), "httplib2": ("httplib2",), "tornado": ("tornado",),
                      "aiohttp": ("aiohttp",), "httpx": ("httpx", "httpx_curl_cffi", "pyreqwest")}


@functools.lru_cache(maxsize=1)
def absent_patchers() -> tuple[str, ...]:
    """The optional patcher groups none of whose libraries is installed."""
    import importlib.util

    return tuple(name for name, modules in _OPTIONAL_PATCHERS.items()
                 if all(importlib.util.find_spec(m) is None for m in modules))


def make_vcr(*, record: bool) -> Any:
    """The one vcrpy configuration. Recording only when `record` is True (hintbench record)."""
    import vcr

    v = vcr.VCR(
        serializer="json",
        record_mode="all" if record else "none",
        skip_patchers=absent_patchers(),
        match_on=("method", "scheme", "host", "port", "path", "query", "hintbench_json_body"),
        before_record_request=before_record_request,
        before_record_response=before_record_response,
        decode_compressed_response=True,
    )
    v.register_matcher("hintbench_json_body", json_body_matcher)
    v.register_persister(HintbenchPersister)
    return v


def cassette_path(run_folder: Path, problem_id: str, trial: int) -> Path:
    return run_folder / problem_id / f"trial-{trial}.json.gz"


def _copy_request(request: Any) -> Any:
    """A copy of a live vcrpy request for hintbench's filter to change: vcrpy's own wrapper
    deep-copies it (~0.3 ms with its body and headers), but its parts are immutable strings and
    bytes, so new headers are all a copy needs. make_vcr adds no filter of vcrpy's own (no
    filter_headers, ignore_hosts ...), so the filter below is the whole chain.

    The copy carries only the headers that `before_record_request` keeps (KEPT_REQUEST_HEADERS):
    it would delete the others at once, and copying an SDK's ~17 headers into vcrpy's
    case-insensitive dict and deleting them again was a fifth of the filter's time. A kept
    header's name is written in lower case (httpx2 gives every name so already); headers are
    not among the matchers (make_vcr's match_on), so the match is the same, and a test
    compares the result with a full copy's."""
    from vcr.request import Request

    if request._was_file or request._was_iter:  # not what httpx2 gives; vcrpy's copy then
        return copy.deepcopy(request)
    headers = request.headers  # vcrpy's case-insensitive dict: a kept name is looked up
    return Request(request.method, request.uri, request.body,
                   {name: headers[name] for name in KEPT_REQUEST_HEADERS if name in headers})


@functools.lru_cache(maxsize=1)
def ordered_playback_class() -> type:
    """vcrpy's Cassette, replaying in recorded order (defined on first use: vcr loads lazily).

    A replay makes exactly the requests the recording made, in the same order (retried attempts
    were dropped, and a replay makes one attempt), so the k-th request is compared only with
    the k-th recorded exchange, in full, by the same matchers. vcrpy itself compares each
    request with every recorded one, twice, after filtering it four times: quadratic in an
    episode's length. Here a request is filtered and compared once (the stubs ask about the
    same request object twice), so matching is O(1) in the episode's length. A request that is not the next
    recorded one is a mismatch, reported as vcrpy reports one. Each request is compared once.
    """
    from vcr.cassette import Cassette
    from vcr.errors import UnhandledHTTPRequestError
    from vcr.matchers import requests_match
    from vcr.record_mode import RecordMode

    class OrderedPlayback(Cassette):  # type: ignore[misc]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            self._loading = False
            super().__init__(*args, **kwargs)
            self._next = 0
            self._memo: tuple[Any, Any] | None = None
            self._checked: tuple[Any, int, int | None] | None = None

        def _load(self) -> None:
            self._loading = True
            try:
                super()._load()
            finally:
                self._loading = False

        def append(self, request: Any, response: Any) -> None:
            if not self._loading:
                super().append(request, response)
                return
            # A stored exchange, just built by the persister from its JSON and this cassette's
            # alone: hintbench's filters run on it in place. vcrpy's append would deep-copy
            # request and response first (and run its gzip decoder, a no-op on a stored
            # response, which keeps no content-encoding): a third of a cassette's load time.
            self.data.append((before_record_request(request), before_record_response(response)))
            self.dirty = True

        def _filtered(self, request: Any) -> Any:
            memo = self._memo
            if memo is not None and memo[0] is request:
                return memo[1]
            filtered = before_record_request(_copy_request(request))
            self._memo = (request, filtered)  # holding `request` keeps its id from being reused
            return filtered

        def _next_index(self, filtered: Any) -> int | None:
            i = self._next
            if self._checked is not None and self._checked[0] is filtered \
                    and self._checked[1] == i:
                return self._checked[2]  # the stubs ask twice about one request
            found = i if filtered and i < len(self.data) \
                and requests_match(filtered, self.data[i][0], self._match_on) else None
            self._checked = (filtered, i, found)
            return found

        def _responses(self, request: Any) -> Iterator[tuple[int, Any]]:
            i = self._next_index(self._filtered(request))
            if i is not None:
                yield i, self.data[i][1]

        def can_play_response_for(self, request: Any) -> bool:
            return (self._next_index(self._filtered(request)) is not None
                    and self.record_mode != RecordMode.ALL
                    and (self.rewound or self.allow_playback_repeats))

        def play_response(self, request: Any) -> Any:
            i = self._next_index(self._filtered(request))
            if i is None:
                raise UnhandledHTTPRequestError(f"The cassette ({self._path!r}) doesn't contain "
                                                f"the request ({request!r}) asked for")
            stored, response = self.data[i]
            if i < self._loaded_count:
                self._played_interactions.append((stored, response))
            self.play_counts[i] += 1
            self._next = i + 1
            return response

    return OrderedPlayback


@contextlib.contextmanager
def use_cassette(path: Path, *, record: bool) -> Iterator[Any]:
    """Record a fresh cassette at `path`, or replay it (it must exist) in recorded order."""
    if record:
        path.unlink(missing_ok=True)
        with make_vcr(record=True).use_cassette(str(path), record_on_exception=False,
                                                allow_playback_repeats=False) as cass:
            yield cass
        return
    if not path.is_file():
        raise CassetteError(f"missing cassette {path}")
    from vcr.cassette import CassetteContextDecorator

    config = make_vcr(record=False).get_merged_config(
        path=str(path), record_on_exception=False, allow_playback_repeats=False)
    with CassetteContextDecorator.from_args(ordered_playback_class(), **config) as cass:
        yield cass



def cassette_refs(path: Path) -> list[str]:
    """The exchange references one cassette file lists, in order."""
    doc = read_gz_json(path)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT \
            or not isinstance(doc.get("interactions", []), list):
        raise CassetteError(f"{path}: not a hintbench cassette")
    refs = doc.get("interactions", [])
    if len(refs) > MAX_EXCHANGES_PER_CASSETTE:
        raise CassetteError(f"{path}: lists {len(refs)} exchanges; at most "
                            f"{MAX_EXCHANGES_PER_CASSETTE}")
    return refs


def request_image_digests(blob: Path) -> list[str]:
    """The image digests one stored exchange's *request* shows (its response is only text)."""
    raw = read_gz(blob)
    if IMAGE_REF.encode() not in raw:  # most exchanges carry no image: no need to parse
        return []

    try:
        data = loads_json(raw.decode("utf-8"), blob)
    except JsonDepthError as exc:
        raise CassetteError(str(exc)) from None
    except (UnicodeError, ValueError) as exc:
        raise CassetteError(f"{blob}: not valid JSON ({exc})") from None
    request = data.get("request") if isinstance(data, dict) else None
    body = request.get("body") if isinstance(request, dict) else None
    return _IMAGE_DIGEST.findall(body) if isinstance(body, str) else []


def cassette_interactions(path: Path) -> list[dict[str, Any]]:
    """The exchanges of one cassette file, as stored; each distinct one is read once."""
    store = path.parent.parent / "interactions"
    loaded: dict[str, dict[str, Any]] = {}
    out = []
    for ref in cassette_refs(path):
        if not isinstance(ref, str) or ref not in loaded:
            loaded[ref] = load_interaction(store, ref)
        out.append(loaded[ref])
    return out


from benchmark.providers.http_model import AttemptHooks  # noqa: E402

# Failures that leave no HTTP response to keep: a timeout, a connection failure, and a body
# over MAX_BODY_BYTES (which is never kept whole).
SYNTHETIC_KINDS = ("timeout", "connection", "oversize")


class RecordingHooks(AttemptHooks):
    """Attempt hooks for `OpenAIModel` while recording: retried attempts leave no trace.

    When the retries run out on a failure that leaves no HTTP response to keep
    (`SYNTHETIC_KINDS`), a synthetic 599 exchange marks it; the replay turns it back into the
    same error.
    """

    def __init__(self, cassette: Any, model: Any):
        self.cassette = cassette
        self.model = model  # an HTTP model: `endpoint_url()` and `last_body`
        self.mark = 0

    def before_attempt(self) -> None:
        self.mark = len(self.cassette.data)

    def discard_attempt(self) -> None:
        del self.cassette.data[self.mark:]

    def on_final_failure(self, kind: str, body: dict[str, Any], message: str = "") -> None:
        if kind not in SYNTHETIC_KINDS or len(self.cassette.data) > self.mark:
            return
        from vcr.request import Request

        request = Request("POST", self.model.endpoint_url(), json.dumps(body).encode("utf-8"),
                          {"content-type": "application/json"})
        response = {
            "status": {"code": 599, "message": "hintbench synthetic"},
            "headers": {"content-type": ["application/json"], "x-hintbench-synthetic": [kind]},
            "body": {"string": json.dumps({"error": {"message": message or kind}}).encode()},
        }
        self.cassette.append(request, response)
