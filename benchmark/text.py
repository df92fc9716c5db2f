"""Showing untrusted text safely: in error messages, on terminals and in CI logs.

Model replies, submitted file names and user input can hold anything. Two helpers cover every
place hintbench prints such text:

* `safe_text` escapes every control character (C0 and C1, DEL, the Unicode line and paragraph
  separators) and every lone surrogate, so that the text stays on one line, cannot start a
  terminal escape sequence, and cannot begin a line that a CI runner reads as a command
  (GitHub Actions treats a line starting `::error` as one).
* `clip` does the same and cuts long input, saying how long it was, so a 5,000-digit number in
  a path gives a one-line error, not a screenful.
"""

from __future__ import annotations

import re
from typing import Any

__all__ = ["CLIP_CHARS", "clip", "safe_message", "safe_text", "valid_unicode"]

CLIP_CHARS = 80  # what an error message quotes of one input at most

# C0 controls (tab and newline included), DEL, C1 controls, LINE/PARAGRAPH SEPARATOR, BOM and
# bidirectional overrides (which can make a terminal show text in another order), surrogates.
_UNSAFE = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ufeff"
                     "\ud800-\udfff]")


# The same characters but tab and newline, for text shown over several lines.
_UNSAFE_MULTILINE = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e"
                               "\u2066-\u2069\ufeff\ud800-\udfff]")

_NAMED = {"\n": "\\n", "\t": "\\t", "\r": "\\r"}


def _escape(m: re.Match[str]) -> str:
    char = m.group(0)
    if char in _NAMED:
        return _NAMED[char]
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def safe_text(text: str, *, multiline: bool = False) -> str:
    """`text` with every control character and lone surrogate written as an escape (\\x1b,
    \\n, \\ud800 ...); printable text, non-ASCII letters included, is unchanged. With
    `multiline`, newlines and tabs stay (for a reply shown in full, as `show-cassette` does)."""
    # Every unsafe character is "Other" or "Separator" in Unicode, which str.isprintable (one
    # pass in C) rejects: most text is printable and is returned as it is.
    if text.isprintable():
        return text
    return (_UNSAFE_MULTILINE if multiline else _UNSAFE).sub(_escape, text)


def safe_message(message: str) -> str:
    """An error message for a terminal or a CI log: the first line escaped like `safe_text`,
    and the lines hintbench itself added (a diff) each escaped and indented, so no untrusted
    text can start a line."""
    first, *rest = message.split("\n")
    return "\n".join([safe_text(first), *("  " + safe_text(line) for line in rest)])


def clip(value: Any, limit: int = CLIP_CHARS, *, quote: bool = False) -> str:
    """`value` for an error message: as `str` (or `repr` with `quote`), escaped like
    `safe_text`, and cut to `limit` characters with its full length said when longer.

    >>> clip("x" * 100, 10)
    'xxxxxxxxxx... (100 characters)'
    """
    if isinstance(value, str):
        text = value
    else:
        try:
            text = str(value)
        except ValueError:  # an int too long for str(): say so without converting it
            return f"an integer of about {value.bit_length() * 3 // 10} digits"
    length = len(text)
    shown = safe_text(text[:limit])
    if quote:
        shown = "'" + shown.replace("'", "\\'") + "'"
    return shown if length <= limit else f"{shown}... ({length} characters)"


_SURROGATE = re.compile("[\ud800-\udfff]")


def valid_unicode(text: str) -> str:
    """`text` with every lone surrogate (from a JSON escape such as "\\ud800"; json.loads has
    already joined every valid pair) replaced by U+FFFD, so it can be written as UTF-8."""
    return _SURROGATE.sub("\ufffd", text)
