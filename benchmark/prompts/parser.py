"""Reading an LLM's answer back into an exact path.

An answer is free text that must contain a line of the form

    new_path = [(x1, y1), (x2, y2), ...]

Only the LAST `new_path = [` block of the answer is parsed. This is deliberate and there is no
fallback: when the last block is malformed the answer is rejected with a `ParseError`, even if an
earlier block was fine (a model that "corrects" itself must get the correction right). A parse
failure is not retried silently: in hintbench it counts as one proposal, and the reason of the
`ParseError` is sent back verbatim in a format hint. (The paper's framework instead re-prompted
silently, up to 30 times, which hides format failures from the proposal count.) "Last" is
textual: a `new_path =` written anywhere later, even in prose or in a `#` comment, is the block.

Grammar of the block (after the answer is found to be at most MAX_RESPONSE_CHARS long):

    block    := "new_path" [ \\t*`]* "=" ws* list           (not "=="; "new_path" not part of a
                                                              longer identifier such as my_new_path)
    list     := "[" ( waypoint ( "," waypoint )* ","? )? "]"
    waypoint := "(" number "," number ","? ")" | "[" number "," number ","? "]"
    number   := [+-]? ( digits ( "." digits? )? | "." digits ) ( [eE] [+-]? digits )?

Whitespace, newlines and `# comments` (to the end of the line) may appear between any two tokens
of the list; anything after the closing `]` is ignored, so markdown code fences and trailing
comments are fine. Digits are ASCII only.

Numbers are converted exactly (their digits and power of ten to a `Fraction`, never through a
binary float) and must be finite, satisfy |x| <= 1e6, have at most 20 significant digits and at
most 30 digits after the decimal point. The last limit is this parser's own: it keeps
`1e-999999999` (whose exact fraction has a billion-digit denominator) from stalling the
conversion. The bounds are checked on the digits before any big number is built, so every input
is handled in time linear in its length.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from fractions import Fraction

from benchmark.errors import HintbenchError
from benchmark.geometry.numbers import (
    MAX_ABS_COORDINATE,
    MAX_SIGNIFICANT_DIGITS,
    format_exact,
    is_terminating,
)
from benchmark.geometry.polygon import Point
from benchmark.limits import MAX_DECIMAL_PLACES, MAX_RESPONSE_CHARS, MAX_RESPONSE_WAYPOINTS

__all__ = [
    "MAX_DECIMAL_PLACES",
    "MAX_RESPONSE_CHARS",
    "MAX_WAYPOINTS",
    "ParseError",
    "coordinate_value",
    "format_path",
    "parse_response",
]

MAX_WAYPOINTS = MAX_RESPONSE_WAYPOINTS

_KEYWORD = "new_path"
_FORM = "new_path = [(x1, y1), (x2, y2), ...]"
_LIMIT_TEXT = format_exact(MAX_ABS_COORDINATE)
# A number whose leading digit is worth more than 10**this is beyond MAX_ABS_COORDINATE.
_MAX_LEADING_POWER = len(str(int(MAX_ABS_COORDINATE))) - 1
_NON_FINITE = frozenset({"nan", "snan", "qnan", "inf", "infinity"})
_CLOSER = {"(": ")", "[": "]"}
_SHOWN_CHARS = 30

# One token per match, every alternative a single run of one character class: linear, with no
# backtracking between alternatives beyond their first character.
_TOKEN = re.compile(
    r"(?P<space>\s+)"
    r"|(?P<comment>\#[^\n]*)"
    r"|(?P<word>[A-Za-z0-9_.+\-]+)"
    r"|(?P<punct>.)",
    re.DOTALL,
)


class ParseError(HintbenchError):
    """An answer holds no well-formed path; `reason` is one sentence meant for the model."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _show(text: str) -> str:
    """A token as it may appear in a reason: quoted and cut short."""
    if len(text) > _SHOWN_CHARS:
        text = text[:_SHOWN_CHARS] + "..."
    return repr(text)


def _show_bare(text: str) -> str:
    """A word token (ASCII letters, digits, '_', '.', signs only) as it may appear in a reason."""
    if len(text) > _SHOWN_CHARS:
        return text[:_SHOWN_CHARS] + "..."
    return text


def _is_ident_char(ch: str) -> bool:
    return ch == "_" or ch.isalnum()


def _find_last_block(text: str) -> int:
    """Index just after the `=` of the last `new_path =` assignment, or -1 when there is none."""
    end = len(text)
    while True:
        start = text.rfind(_KEYWORD, 0, end)
        if start < 0:
            return -1
        end = start  # the next candidate must begin before this one
        if start > 0 and _is_ident_char(text[start - 1]):
            continue
        i = start + len(_KEYWORD)
        # Runs skipped here after distinct candidates are disjoint, so the search stays linear.
        while i < len(text) and text[i] in " \t*`":
            i += 1
        if i < len(text) and text[i] == "=" and not text.startswith("==", i):
            return i + 1


def _digits_all(text: str) -> bool:
    return text != "" and all("0" <= ch <= "9" for ch in text)


def _split_number(token: str) -> tuple[str, str, str, str] | None:
    """(sign, integer digits, fraction digits, exponent) when the token is a plain number."""
    rest = token
    sign = ""
    if rest[:1] in ("+", "-"):
        sign, rest = rest[0], rest[1:]
    exponent = ""
    cut = max(rest.find("e"), rest.find("E"))
    if cut >= 0:
        rest, exponent = rest[:cut], rest[cut + 1 :]
        body = exponent[1:] if exponent[:1] in ("+", "-") else exponent
        if not _digits_all(body):
            return None
    whole, _dot, frac = rest.partition(".")
    if whole and not _digits_all(whole):
        return None
    if frac and not _digits_all(frac):
        return None
    if not whole and not frac:
        return None
    return sign, whole, frac, exponent


# Accepted tokens and their values: a model repeats its numbers from turn to turn (and a
# Fraction is immutable, so one may be shared). Refused tokens are not kept: their message
# names the waypoint.
_TOKEN_VALUES: dict[str, Fraction] = {}


def coordinate_value(token: str, waypoint: int) -> Fraction:
    """The exact value of one coordinate token, or a ParseError saying why it is refused."""
    value = _TOKEN_VALUES.get(token)
    if value is None:
        value = _coordinate_value(token, waypoint)
        if len(_TOKEN_VALUES) >= 1 << 16:
            _TOKEN_VALUES.clear()
        _TOKEN_VALUES[token] = value
    return value


def _coordinate_value(token: str, waypoint: int) -> Fraction:
    parts = _split_number(token)
    if parts is None:
        bare = token.lstrip("+-").rsplit(".", 1)[-1].lower()
        if bare in _NON_FINITE:
            raise ParseError(
                f"waypoint {waypoint} has a coordinate that is not a finite number "
                f"({_show_bare(token)})"
            )
        raise ParseError(f"waypoint {waypoint} contains {_show(token)}, which is not a number")
    sign, whole, frac, exponent = parts
    mantissa = whole + frac
    significant = mantissa.lstrip("0")
    if not significant:
        return Fraction(0)
    stripped = significant.rstrip("0")
    shown = _show_bare(token)
    if len(stripped) > MAX_SIGNIFICANT_DIGITS:
        raise ParseError(
            f"coordinate {shown} in waypoint {waypoint} has {len(stripped)} significant digits; "
            f"at most {MAX_SIGNIFICANT_DIGITS} are allowed"
        )
    # value = +-int(stripped) * 10**scale; the bounds are checked before the number is built.
    negative_exponent = exponent.startswith("-")
    exp_body = exponent.lstrip("+-").lstrip("0")
    if len(exp_body) > 7:  # |exponent| >= 10**7, beyond anything 100000 characters can offset
        out_of_range, too_fine = not negative_exponent, negative_exponent
    else:
        exp_value = -int(exp_body or "0") if negative_exponent else int(exp_body or "0")
        scale = exp_value - len(frac) + (len(significant) - len(stripped))
        leading_power = scale + len(stripped) - 1  # the power of ten of the leading digit
        out_of_range = leading_power > _MAX_LEADING_POWER
        too_fine = -scale > MAX_DECIMAL_PLACES
    if out_of_range:
        raise ParseError(
            f"coordinate {shown} in waypoint {waypoint} is outside the allowed range "
            f"|x| <= {_LIMIT_TEXT}"
        )
    if too_fine:
        raise ParseError(
            f"coordinate {shown} in waypoint {waypoint} has more than {MAX_DECIMAL_PLACES} "
            "digits after the decimal point"
        )
    # The same value as the token, spelled with at most 20 digits and a small exponent.
    digits = -int(stripped) if sign == "-" else int(stripped)
    value = Fraction(digits * 10**scale) if scale >= 0 else Fraction(digits, 10**-scale)
    if abs(value) > MAX_ABS_COORDINATE:
        raise ParseError(
            f"coordinate {shown} in waypoint {waypoint} is outside the allowed range "
            f"|x| <= {_LIMIT_TEXT}"
        )
    return value


class _Tokens:
    """The significant tokens of the text from a start index on (spaces and comments skipped)."""

    def __init__(self, text: str, pos: int) -> None:
        self._text = text
        self._pos = pos
        self._peeked: tuple[str, str] | None = None

    def peek(self) -> tuple[str, str]:
        """(kind, text) of the next token; kind is 'word', 'punct' or 'end'."""
        if self._peeked is None:
            self._peeked = self._scan()
        return self._peeked

    def take(self) -> tuple[str, str]:
        token = self.peek()
        self._peeked = None
        return token

    def _scan(self) -> tuple[str, str]:
        text = self._text
        while self._pos < len(text):
            match = _TOKEN.match(text, self._pos)
            assert match is not None  # the last alternative matches any character
            self._pos = match.end()
            kind = match.lastgroup
            if kind == "space" or kind == "comment":
                continue
            assert kind is not None
            return kind, match.group()
        return "end", ""


def _parse_waypoint(tokens: _Tokens, opener: str, index: int) -> Point:
    closer = _CLOSER[opener]
    numbers: list[Fraction] = []
    expect_number = True
    while True:
        kind, value = tokens.take()
        if kind == "end":
            raise ParseError(f"waypoint {index} is not closed: a {closer!r} is missing")
        if kind == "punct" and value in (")", "]"):
            if value != closer:
                raise ParseError(
                    f"waypoint {index} opens with {opener!r} but closes with {value!r}"
                )
            break
        if kind == "punct" and value == ",":
            if expect_number:
                raise ParseError(f"waypoint {index} has a comma where a number was expected")
            expect_number = True
            continue
        if kind == "punct":
            if value in ("(", "["):
                raise ParseError(
                    f"waypoint {index} is not a pair of two numbers: it contains a nested {value!r}"
                )
            if value == "`":
                raise ParseError(
                    f"waypoint {index} is not closed with {closer!r} "
                    "before the end of the code block"
                )
            raise ParseError(
                f"waypoint {index} contains the character {value!r}, which is not part of a number"
            )
        if not expect_number:
            raise ParseError(f"waypoint {index} is missing a comma between its numbers")
        numbers.append(coordinate_value(value, index))
        expect_number = False
    if len(numbers) != 2:
        raise ParseError(f"waypoint {index} is not a pair of two numbers: it has {len(numbers)}")
    return numbers[0], numbers[1]


def _parse_list(tokens: _Tokens) -> list[Point]:
    points: list[Point] = []
    kind, value = tokens.take()
    if kind != "punct" or value != "[":
        raise ParseError("new_path = must be followed by a list such as [(x1, y1), (x2, y2)]")
    while True:
        kind, value = tokens.take()
        if kind == "punct" and value == "]":
            return points
        index = len(points) + 1
        if kind == "end":
            raise ParseError("the list after new_path = is not closed: a ']' is missing")
        if kind == "punct" and value in ("(", "["):
            points.append(_parse_waypoint(tokens, value, index))
        elif kind == "word":
            raise ParseError(
                f"waypoint {index} is not a pair of two numbers: write each waypoint as (x, y)"
            )
        elif value == "`":
            raise ParseError(
                "the list after new_path = is not closed with ']' before the end of the code block"
            )
        else:
            raise ParseError(
                f"the list after new_path = contains {value!r} where waypoint {index} was expected"
            )
        kind, value = tokens.take()
        if kind == "punct" and value == "]":
            return points
        if kind == "punct" and value == ",":
            continue
        if kind == "end":
            raise ParseError("the list after new_path = is not closed: a ']' is missing")
        if value == "`":
            raise ParseError(
                "the list after new_path = is not closed with ']' before the end of the code block"
            )
        raise ParseError(f"after waypoint {index} a comma or ']' was expected, not {_show(value)}")


def parse_response(text: str) -> tuple[Point, ...]:
    """The exact path of the last `new_path = [...]` block of an answer; ParseError otherwise."""
    if len(text) > MAX_RESPONSE_CHARS:
        raise ParseError(
            f"the answer is {len(text)} characters long; at most {MAX_RESPONSE_CHARS} are read"
        )
    start = _find_last_block(text)
    if start < 0:
        raise ParseError(f"the answer has no line of the form {_FORM}")
    points = _parse_list(_Tokens(text, start))
    if not points:
        raise ParseError("the path is empty")
    if len(points) > MAX_WAYPOINTS:
        raise ParseError(
            f"the path has {len(points)} waypoints; at most {MAX_WAYPOINTS} are allowed"
        )
    return tuple(points)


def _format_number(value: Fraction) -> str:
    if not is_terminating(value):
        raise ValueError(f"{value} has no finite decimal expansion; it cannot be written exactly")
    return format_exact(value)


def format_path(path: Iterable[tuple[Fraction, Fraction]]) -> str:
    """`new_path = [(x1, y1), (x2, y2)]` with shortest exact decimals; inverse of parse_response.

    A coordinate with no finite decimal expansion (such as 1/3) raises ValueError.
    """
    pairs = ", ".join(
        f"({_format_number(Fraction(x))}, {_format_number(Fraction(y))})" for x, y in path
    )
    return f"new_path = [{pairs}]"
