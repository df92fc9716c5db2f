"""Keys and other secrets: keeping them out of everything hintbench writes, and finding them.

Two halves:
* **Redaction** (record time). The values of the provider key variables, and any key a model
  client was given (`register_secret`, e.g. from `--api-key-env NAME`), are replaced by
  `REDACTED` in every request and response a cassette stores and in every reply the loop keeps,
  so a server that echoes the key cannot put it into a cassette, a transcript or the site.
* **Detection** (`verify`'s scan of a submission). `find_secret` looks for what keys look like.
  JSON is scanned as decoded text as well as raw bytes: a key can hide behind a JSON escape
  (`\\nsk-proj-...`, where the raw text has `nsk-`, or `\\u0073k-...`), and a JSON string can
  hold JSON (a request body) whose strings are decoded in turn.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterator
from typing import Any

__all__ = ["DUMMY_KEY", "REDACTED", "SECRET_ENV_VARS", "SECRET_PATTERNS", "disguises", "find_secret",
           "json_strings", "redact_secrets", "register_secret", "secret_in_file_text"]

SECRET_ENV_VARS = ("OPENAI_API_KEY", "ANTHROPIC_API_KEY", "GEMINI_API_KEY", "GOOGLE_API_KEY")
REDACTED = "REDACTED"
DUMMY_KEY = "hintbench-no-key"  # what replays and local servers get; never a secret
_MIN_SECRET_CHARS = 8  # a shorter value would redact ordinary text
_registered: set[str] = set()


def register_secret(value: str) -> None:
    """Redact `value` too (a key read from a variable named on the command line)."""
    if value and len(value) >= _MIN_SECRET_CHARS and value != DUMMY_KEY:
        _registered.add(value)


_sorted_values: tuple[tuple[Any, ...], list[str]] = ((), [])


def _secret_values() -> list[str]:
    global _sorted_values
    # Every reply and every stored body is redacted: the sorted list is kept while the four
    # variables and the registered keys are unchanged (a test may set a variable at any time).
    env = tuple(map(os.environ.get, SECRET_ENV_VARS))  # None: not set
    current = (*env, len(_registered))
    if current != _sorted_values[0]:
        values = {v for v in env if v} | _registered
        # Longest first, so a key that contains another is replaced whole.
        _sorted_values = (current, sorted(
            (v for v in values if len(v) >= _MIN_SECRET_CHARS and v != DUMMY_KEY),
            key=lambda v: (-len(v), v)))
    return _sorted_values[1]


def redact_secrets(text: str) -> str:
    """`text` with every known key value replaced by REDACTED."""
    for value in _secret_values():
        if value in text:
            text = text.replace(value, REDACTED)
    return text


def redact_json_text(text: str) -> str:
    """A JSON document's text with known keys redacted in its raw form and, when a key hides
    behind an escape (`\\u0073k-...`), in its decoded strings too (the document is then
    re-serialised; a body that is not JSON is redacted as text)."""
    values = _secret_values()
    if not values:
        return text
    text = redact_secrets(text)
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):
        return text
    if not any(v in s for s in json_strings(data) for v in values):
        return text
    return json.dumps(_redact_node(data), ensure_ascii=False)


def _redact_node(node: Any) -> Any:
    if isinstance(node, str):
        return redact_secrets(node)
    if isinstance(node, list):
        return [_redact_node(v) for v in node]
    if isinstance(node, dict):
        return {redact_secrets(k): _redact_node(v) for k, v in node.items()}
    return node


# What keys look like. A key must not follow a letter (so `hf_` or `sk-` inside a word does not
# count); a digit before it does not protect it, since URL encoding puts one there (`%22sk-...`,
# `Bearer%20sk-...`). `\b` is not used, since after a JSON escape such as `\n` the raw text
# has a letter right before the key.
_START = r"(?<![A-Za-z])"
_PATTERNS: tuple[tuple[str, str], ...] = (
    ("an Anthropic key", _START + r"sk-ant-[A-Za-z0-9_-]{20,}"),
    ("an OpenAI key", _START + r"sk-(?!ant-)(?:proj-|svcacct-|admin-)?[A-Za-z0-9_-]{20,}"),
    ("a Google API key", _START + r"AIza[0-9A-Za-z_-]{30,}"),
    ("an AWS access key", _START + r"(?:AKIA|ASIA)[0-9A-Z]{16}(?![0-9A-Za-z])"),
    ("a GitHub token", _START + r"(?:gh[pousr]_[A-Za-z0-9]{36,}|github_pat_[A-Za-z0-9_]{22,})"),
    ("a Hugging Face token", r"(?<![A-Za-z_])hf_[A-Za-z0-9]{30,}"),
    # The dummy key that replays and local servers get is not a secret, echoed or not.
    ("a bearer token", _START + r"(?i:bearer)\s+(?!" + re.escape(DUMMY_KEY)
     + r"(?![A-Za-z0-9._~+/=-]))[A-Za-z0-9._~+/=-]{16,}"),
    ("a cookie", _START + r"(?i:(?:set-)?cookie)[\"']?\s*[:=]\s*[\"']?[^\s\"']{4,}"),
    ("an API-key header", r"[\"'](?i:authorization|x-api-key|x-goog-api-key)[\"']\s*:"),
    # A query parameter that carries a key (`?key=`, `&api_key=`, `?access_token=` ...), but
    # not one hintbench itself redacted or the dummy key.
    ("a key in a URL", r"[?&;](?i:key|api[_-]?key|access[_-]?token|token|auth|secret|password)"
     r"=(?!(?:" + REDACTED + "|" + re.escape(DUMMY_KEY) + r")(?![A-Za-z0-9_.~%+/=-]))"
     r"[A-Za-z0-9_.~%+/=-]{8,}"),
)
SECRET_PATTERNS: tuple[tuple[str, re.Pattern[str]], ...] = tuple(
    (what, re.compile(pattern)) for what, pattern in _PATTERNS)
# Every secret above starts with one of these (case aside), and a key hidden behind a JSON
# escape shows one of them raw, or a \u escape: one cheap scan decides whether to look closer.
_CANDIDATE = re.compile(r"(?i)sk-|aiza|akia|asia|gh[pousr]_|github_pat_|hf_|bearer|cookie"
                        r"|authorization|x-api-key|x-goog-api-key|key=|token=|auth=|secret="
                        r"|password=|\\u")


# The same candidates as plain lower-case strings: on text whose characters are all below
# U+0100, `str.lower` plus substring search decides exactly what the case-blind regex decides,
# about 20x faster (the regex tries every alternative at every position; the scan of a run's
# files was a second of `verify`). No character U+0080..U+00FF lowers to ASCII or matches an
# ASCII character under re's IGNORECASE (tests/test_hostile.py checks all 128), so the files
# `verify` reads as Latin-1 (binary PNGs included) take this path too. Text with other
# characters goes to the regex, whose case folding knows more (re's IGNORECASE lets U+0131 'ı'
# match 'i' and U+212A 'K' match 'k').
_CANDIDATE_TOKENS = ("sk-", "aiza", "akia", "asia", "ghp_", "gho_", "ghu_", "ghs_", "ghr_",
                     "github_pat_", "hf_", "bearer", "cookie", "authorization", "x-api-key",
                     "x-goog-api-key", "key=", "token=", "auth=", "secret=", "password=", "\\u")


def _is_latin1(text: str) -> bool:
    """Every character is below U+0100 (a copy in C: such text is stored one byte a char)."""
    try:
        text.encode("latin-1")
    except UnicodeEncodeError:
        return False
    return True


def may_hide_a_secret(raw: str) -> bool:
    """False when neither `raw` nor its JSON-decoded strings can hold a secret."""
    if not raw.isascii() and not _is_latin1(raw):
        return _CANDIDATE.search(raw) is not None
    lowered = raw.lower()
    return any(token in lowered for token in _CANDIDATE_TOKENS)


def find_secret(text: str) -> tuple[str, str] | None:
    """(what it looks like, the match) of the first secret-looking text, or None.

    The text is searched as it is and, where they differ, in the forms a key can be disguised
    in (`disguises`): with invisible characters removed and with URL encoding undone."""
    for view in disguises(text):
        if not may_hide_a_secret(view):
            continue
        for what, pattern in SECRET_PATTERNS:
            m = pattern.search(view)
            if m:
                return what, m.group(0)
    return None


# Characters that show as nothing: zero-width spaces and joiners, the word joiner and the
# invisible operators, the BOM, the soft hyphen, the Mongolian vowel separator, the combining
# grapheme joiner, bidirectional marks and controls, the Hangul fillers, the variation
# selectors and the tag characters. A key split by one of them reads as one key to a human
# (and to many tools that strip them), so the scan reads it so too.
_INVISIBLE = re.compile("[\u00ad\u034f\u061c\u115f\u1160\u17b4\u17b5\u180b-\u180f"
                        "\u200b-\u200f\u202a-\u202e\u2060-\u206f\u3164\ufe00-\ufe0f"
                        "\ufeff\uffa0\U000e0000-\U000e007f]")
_MAX_UNQUOTE_ROUNDS = 3  # %2522 -> %22 -> ": deeper encodings are not what a cassette holds


def disguises(text: str) -> list[str]:
    """`text`, then each different form of it with invisible characters removed and URL
    encoding undone (`%22sk-...`, `Bearer%20sk-...`, `key%3D...`, `+` for a space), repeated
    a few rounds so that an encoded invisible character (`%E2%80%8B`) goes too."""
    from urllib.parse import unquote_plus

    views = [text]
    current = text
    for _ in range(_MAX_UNQUOTE_ROUNDS):
        changed = current
        if not changed.isascii():
            changed = _INVISIBLE.sub("", changed)
        if "%" in changed or "+" in changed:
            changed = unquote_plus(changed)
            if not changed.isascii():
                changed = _INVISIBLE.sub("", changed)
        if changed == current:
            break
        views.append(changed)
        current = changed
    return views


_MAX_DEPTH = 8  # JSON inside a JSON string inside ...: deeper than any exchange


def json_strings(node: Any, depth: int = 0) -> Iterator[str]:
    """Every string of a decoded JSON document, keys included; a string that is itself a JSON
    object or array (a request body) is decoded and walked too."""
    if isinstance(node, str):
        yield node
        head = node.lstrip()[:1]
        if head in ("{", "[") and depth < _MAX_DEPTH:
            try:
                inner = json.loads(node)
            except (ValueError, RecursionError):
                return
            yield from json_strings(inner, depth + 1)
    elif isinstance(node, list):
        for v in node:
            yield from json_strings(v, depth)
    elif isinstance(node, dict):
        for k, v in node.items():
            yield k
            yield from json_strings(v, depth)


def secret_in_file_text(name: str, text: str) -> tuple[str, str] | None:
    """(what it looks like, the match) of the first secret in one stored file's text (its bytes
    read as Latin-1, so any file reads), or None. The text is searched raw, and as UTF-8 where
    it is not ASCII (so that an invisible character splitting a key is seen as one); a JSON
    file (`name` ending .json or .json.gz) also in every decoded string, and in JSON held inside
    a string, so that no escape hides a key. `verify` scans every file of a submission so, and
    `record` every exchange it has just stored."""
    utf8 = None if text.isascii() else text.encode("latin-1").decode("utf-8", "replace")
    found = find_secret(text) or (find_secret(utf8) if utf8 is not None else None)
    if found is None and name.endswith((".json", ".json.gz")) and may_hide_a_secret(text):
        try:
            doc = json.loads(utf8 if utf8 is not None else text)
        except (ValueError, RecursionError):
            doc = None
        for piece in json_strings(doc) if doc is not None else ():
            found = find_secret(piece)
            if found:
                break
    return found
