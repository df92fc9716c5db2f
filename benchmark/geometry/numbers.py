"""Exact numbers: every coordinate is the exact decimal its text spells, held as a Fraction.

No binary float ever takes part in a decision. JSON is read with `parse_float=Decimal` and
written as the shortest exact decimal, without an exponent, with `-0` written as `0`.
"""

from __future__ import annotations

import json
import math
from decimal import Decimal, InvalidOperation
from fractions import Fraction
from typing import Any

from benchmark.limits import (
    MAX_ABS_COORDINATE,
    MAX_DECIMAL_PLACES,
    MAX_INTEGER_DIGITS,
    MAX_LITERAL_CHARS,
    MAX_SIGNIFICANT_DIGITS,
)
from benchmark.text import clip

Number = Fraction

# Bounds on a coordinate a user (or an LLM) may give, and on any exact literal (so that e.g.
# 1e-999999999 cannot stall the exact conversion): see benchmark/limits.py.
MAX_DECIMAL_EXPONENT = MAX_INTEGER_DIGITS - 1  # Decimal.adjusted() of the largest literal
# No literal within the limits is longer (sign, 31 integer digits, point, 30 places and an
# exponent); a longer one is refused before Decimal reads it.
_MAX_LITERAL_CHARS = MAX_LITERAL_CHARS


# |n/d| > MAX_ABS_COORDINATE exactly when |n| > _MAX_ABS * d (d > 0; the limit is an integer).
_MAX_ABS = MAX_ABS_COORDINATE.numerator
assert MAX_ABS_COORDINATE.denominator == 1


def _fraction_of_lowest_terms(num: int, den: int) -> Fraction:
    """Fraction(num, den) for ints num and den > 0, without Fraction's own constructor, which
    dispatches on its arguments' types first: this takes half its time, and the checker builds
    two for every collision witness. The result is the same normalised Fraction (checked once
    below, and by tests/test_geometry.py against Fraction's constructor)."""
    if den <= 0:
        raise ValueError(f"fraction_of needs a positive denominator, not {den}")
    g = math.gcd(num, den)
    value: Any = _new_object(Fraction)  # its two slots set directly, as Fraction does
    value._numerator = num // g
    value._denominator = den // g
    return value  # type: ignore[no-any-return]


_new_object = object.__new__


def _fraction_of_checked() -> Any:
    """`_fraction_of_lowest_terms` when this Python's Fraction is built that way (its two slots
    are `_numerator` and `_denominator`, as in 3.11-3.14), else Fraction's constructor.

    Run once, at import, so no mutant of it could ever run (mutmut forks each mutant from a
    process that imported the unmutated module): its lines are not mutated. A test requires
    the shortcut on this Python, and tests/test_checker_edges.py compares it with Fraction."""
    try:  # pragma: no mutate
        probe = _fraction_of_lowest_terms(-6, 4)  # pragma: no mutate
    except (AttributeError, TypeError):  # pragma: no mutate
        return Fraction  # pragma: no mutate
    reference = Fraction(-3, 2)  # pragma: no mutate
    if probe == reference and hash(probe) == hash(reference) and str(probe) == "-3/2":  # pragma: no mutate
        return _fraction_of_lowest_terms  # pragma: no mutate
    return Fraction  # pragma: no mutate


# fraction_of(num, den) == Fraction(num, den) for ints num and den > 0.
fraction_of: Any = _fraction_of_checked()


class NumberError(ValueError):
    """A value is not an acceptable exact coordinate; the message says why."""


def _reject_constant(name: str) -> Any:
    raise NumberError(f"{name} is not valid JSON (JSON numbers are finite)")


def _parse_int(text: str) -> int:
    # Checked before int() runs, so a 5,000-digit literal is refused by hintbench's own limit
    # (and message) rather than by Python's integer-string conversion limit.
    digits = len(text.lstrip("-").lstrip("0"))
    if digits > MAX_INTEGER_DIGITS:
        raise NumberError(f"{clip(text)} is too large: {digits} digits (at most "
                          f"{MAX_INTEGER_DIGITS})")
    return int(text)


def _parse_float(text: str) -> Decimal:
    if len(text) > _MAX_LITERAL_CHARS:
        raise NumberError(f"{clip(text)} is too long for a number")
    return Decimal(text)


# One decoder each, made once: json.loads with hooks builds a decoder and its scanner on every
# call (a third of reading a batch line). The json module shares its own default decoder
# between threads the same way.
_EXACT_DECODER = json.JSONDecoder(parse_float=_parse_float, parse_int=_parse_int,
                                  parse_constant=_reject_constant)


def _decode(decoder: json.JSONDecoder, text: str) -> Any:
    """`json.loads(text, ...)` with a decoder made once: the same value, or the same error."""
    if text.startswith("\ufeff"):  # json.loads's own test and message
        raise json.JSONDecodeError("Unexpected UTF-8 BOM (decode using utf-8-sig)", text, 0)
    return decoder.decode(text)


def loads_exact(text: str) -> Any:
    """Parse JSON text with every number read exactly (floats as Decimal, NaN/Infinity refused)."""
    try:
        return _decode(_EXACT_DECODER, text)
    except RecursionError:
        # A deeply nested document must be a one-line error, never a traceback.
        raise NumberError("the JSON is nested too deeply") from None


class _PathNumbers(dict[str, Any]):
    """Literal text -> what `loads_path_numbers` gives for it; a batch of paths repeats its
    numbers. The JSON reader calls its `__getitem__` for every number: a remembered literal is
    then found without a Python call (dict's own lookup), and only a new one reaches
    `__missing__`. A JSON int literal never holds ".", "e" or "E", and a float literal always
    does, so the two kinds share one table."""

    def __missing__(self, text: str) -> Any:
        if "." in text or "e" in text or "E" in text:
            value = _read_path_float(text)
        else:
            value = _read_path_int(text)
        if len(self) >= _MAX_PATH_NUMBERS:
            self.clear()
        self[text] = value
        return value


_PATH_NUMBERS = _PathNumbers()
_MAX_PATH_NUMBERS = 1 << 16
_PATH_DECODER = json.JSONDecoder(parse_float=_PATH_NUMBERS.__getitem__,
                                 parse_int=_PATH_NUMBERS.__getitem__,
                                 parse_constant=_reject_constant)


def _path_number(value: Decimal | int) -> Any:
    """The number's Fraction when it is within the limits on paths, else the number itself."""
    try:
        return to_fraction(value, bounded=True)
    except NumberError:
        return value  # left for the reader that refuses it, which names it as it always did


def _read_path_float(text: str) -> Any:
    plain = _plain_decimal(text)
    return plain if plain is not None else _path_number(_parse_float(text))


def _read_path_int(text: str) -> Any:
    return _path_number(_parse_int(text))


def _plain_decimal(text: str) -> Fraction | None:
    """The Fraction of a JSON number literal with a fraction part and no exponent ("-12.50")
    whose digits, places and size are all well within the limits on paths, read straight from
    its digits; None for any other literal, which takes the Decimal route and its messages.

    JSON's scanner only calls this with a valid literal (`-?(0|[1-9][0-9]*)(.[0-9]+)?...`),
    and the result equals that route's (tests/test_geometry.py compares them on any literal).
    """
    if len(text) > MAX_SIGNIFICANT_DIGITS or "e" in text or "E" in text:
        return None
    whole, _, places = text.partition(".")
    num = int(whole + places)  # at most 20 characters: at most 20 significant digits
    den = 10 ** len(places)  # trailing zeros scale num and den alike: fraction_of reduces
    if -_MAX_ABS * den <= num <= _MAX_ABS * den:
        return fraction_of(num, den)
    return None


def loads_path_numbers(text: str) -> Any:
    """`loads_exact` for JSON whose numbers are path coordinates (`check --paths-file` lines).

    A number within the limits on paths (|x| <= 1e6, at most 20 significant digits) comes back
    as its exact Fraction, remembered by its literal text: parsing a literal through Decimal
    into a Fraction cost more than checking the path. Any other number comes back as
    `loads_exact` gives it (a Decimal or an int), so `parse_path` refuses it with the same
    message; a literal `loads_exact` refuses is refused the same way here.
    """
    try:
        return _decode(_PATH_DECODER, text)
    except RecursionError:
        raise NumberError("the JSON is nested too deeply") from None


def to_fraction(value: Any, *, bounded: bool = False) -> Fraction:
    """Turn an int, a Decimal, a Fraction or a decimal string into an exact Fraction.

    Floats are refused: a binary float is not the decimal the user wrote. With `bounded`, the
    value must satisfy |x| <= 1e6 with at most 20 significant digits (the limits on paths).
    """
    if type(value) is Fraction:  # what loads_path_numbers gives (and what the core passes)
        if bounded and abs(value.numerator) > _MAX_ABS * value.denominator:
            raise NumberError(f"{clip(format_exact(value))} is beyond the limit |x| <= 1e6")
        return value
    if isinstance(value, Decimal):  # what loads_exact gives: by far the most common, first
        result, digits = _decimal_fraction(value)
    elif isinstance(value, bool):
        raise NumberError(f"{value!r} is a boolean, not a number")
    elif isinstance(value, Fraction):
        result = value
        digits = None
    elif isinstance(value, int):
        if abs(value) >= 10**MAX_INTEGER_DIGITS:
            raise NumberError(f"{clip(value)} is too large (more than {MAX_INTEGER_DIGITS} "
                              "integer digits)")
        result = Fraction(value)
        digits = None  # an int within the |x| <= 1e6 bound has at most 7 digits
    elif isinstance(value, str):
        try:
            dec = Decimal(value.strip())
        except InvalidOperation:
            raise NumberError(f"{clip(value, quote=True)} is not a number") from None
        return to_fraction(dec, bounded=bounded)
    elif isinstance(value, float):
        raise NumberError(f"{clip(value)} is a binary float; give exact decimals (parse JSON exactly)")
    elif type(value) in _JSON_KINDS:  # a list, object or null where a number should be
        raise NumberError(f"a coordinate is {_JSON_KINDS[type(value)]}, not a number; write "
                          "each point as [x, y] with two numbers, e.g. [4.5, 0.5]")
    else:
        raise NumberError(f"{clip(value, quote=True)} is not a number")
    if bounded:
        # |n/d| > M exactly when |n| > M*d (d > 0): integers, cheaper than comparing Fractions.
        if abs(result.numerator) > _MAX_ABS * result.denominator:
            raise NumberError(f"{clip(format_exact(result))} is beyond the limit |x| <= 1e6")
        if digits is not None and digits > MAX_SIGNIFICANT_DIGITS:
            raise NumberError(
                f"{clip(value)} has {digits} significant digits; at most {MAX_SIGNIFICANT_DIGITS}"
            )
    return result


# What the JSON reader gives for a value that is not a number, named as JSON names it (its
# Python form, e.g. "[Decimal('1.5'), 2]", means nothing to the user who wrote [1.5, 2]).
_JSON_KINDS = {list: "a list", tuple: "a list", dict: "an object", type(None): "null"}


def _decimal_fraction(value: Decimal) -> tuple[Fraction, int]:
    """(the exact Fraction, its significant digits) of a Decimal within the number limits."""
    if not value.is_finite():
        raise NumberError(f"{clip(value)} is not a finite number")
    if value.is_zero():  # 0, 0.000, -0E+5: no digits, whatever the exponent
        return Fraction(0), 0
    digits, places = _decimal_shape(value)
    if places > MAX_DECIMAL_PLACES:
        raise NumberError(f"{clip(value)} has more than {MAX_DECIMAL_PLACES} decimal places")
    if value.adjusted() > MAX_DECIMAL_EXPONENT:
        raise NumberError(f"{clip(value)} is too large (more than {MAX_INTEGER_DIGITS} "
                          "integer digits)")
    return Fraction(*value.as_integer_ratio()), digits


def _decimal_shape(value: Decimal) -> tuple[int, int]:
    """(significant digits, decimal places) of a finite, non-zero Decimal, counted without
    rounding; the places are negative for a multiple of a power of ten (1E+3 has -3).

    Decimal.normalize() would round to the context precision (28 digits), so count by hand. A
    non-zero Decimal's digit tuple never starts with 0; only trailing zeros are dropped.
    """
    _, digits, exponent = value.as_tuple()
    assert isinstance(exponent, int)
    end = len(digits)
    while digits[end - 1] == 0:
        end -= 1
    return end, -(exponent + len(digits) - end)


def is_terminating(value: Fraction) -> bool:
    """True when the fraction has a finite decimal expansion (denominator 2^a * 5^b)."""
    d = value.denominator
    d >>= (d & -d).bit_length() - 1  # every factor 2 at once: d & -d is its largest power of 2
    while d % 5 == 0:
        d //= 5
    return d == 1


def format_decimal(value: Fraction) -> str:
    """The shortest exact decimal for a terminating fraction, no exponent, `-0` as `0`."""
    if not is_terminating(value):
        raise NumberError(f"{value} has no finite decimal expansion")
    num, den = value.numerator, value.denominator
    k = 0
    while 10**k % den:
        k += 1
    scaled = abs(num) * (10**k // den)
    sign = "-" if num < 0 else ""
    if k == 0:
        return f"{sign}{scaled}"
    # k is the fewest places, so the last digit is not 0 (else k - 1 places would do).
    digits = str(scaled).rjust(k + 1, "0")
    return f"{sign}{digits[:-k]}.{digits[-k:]}"


def format_exact(value: Fraction) -> str:
    """A decimal string when the value terminates, otherwise `"p/q"` (the verdict's number format)."""
    if is_terminating(value):
        return format_decimal(value)
    return f"{value.numerator}/{value.denominator}"


def parse_exact(text: str) -> Fraction:
    """Inverse of `format_exact`: a decimal string or `"p/q"`."""
    if "/" in text:
        num, _, den = text.partition("/")
        return Fraction(int(num), int(den))
    return to_fraction(text)


def round_half_even(value: Fraction, decimals: int) -> Fraction:
    """Round exactly to `decimals` places (ties to even); used for certificates and printing."""
    scale = 10**decimals
    return Fraction(round(value * scale), scale)


def sqrt_rounded(value: Fraction, decimals: int) -> Fraction:
    """sqrt(value) rounded exactly to `decimals` places, ties to even, for value >= 0.

    No float and no root of a non-square is ever formed: m = floor(sqrt(value) * 10^d) is
    isqrt(floor(value * 10^(2d))), and m + 1/2 is compared with sqrt(value) * 10^d by squares.
    """
    if value < 0:
        raise ValueError("sqrt_rounded takes a value >= 0")
    scale = 10**decimals
    scaled_sq = value * scale * scale
    m = math.isqrt(scaled_sq.numerator // scaled_sq.denominator)
    half_sq = Fraction((2 * m + 1) ** 2, 4)  # (m + 1/2)^2
    if scaled_sq > half_sq or (scaled_sq == half_sq and m % 2 == 1):
        m += 1
    return Fraction(m, scale)


def sqrt_floor(value: Fraction, decimals: int) -> Fraction:
    """sqrt(value) rounded down to `decimals` places, exactly, for value >= 0."""
    if value < 0:
        raise ValueError("sqrt_floor takes a value >= 0")
    scale = 10**decimals
    scaled_sq = value * scale * scale
    return Fraction(math.isqrt(scaled_sq.numerator // scaled_sq.denominator), scale)
