"""`decimal_text(x)`: `format_decimal(x)`, remembered by the value's numerator and denominator.

A replay writes the same numbers again and again: a path's waypoints appear in the next prompt,
in the transcript and in the verdict, and the hints repeat the obstacles' corners. A key of
two ints hashes in nanoseconds, where a Fraction's own hash costs as much as formatting it.
"""

from __future__ import annotations

from fractions import Fraction

from benchmark.geometry.numbers import format_decimal

_TEXT: dict[tuple[int, int], str] = {}
_MAX_ENTRIES = 1 << 16


def decimal_text(value: Fraction) -> str:
    """The shortest exact decimal of a terminating fraction (as `format_decimal`, which raises
    NumberError for one that does not terminate)."""
    if type(value) is not Fraction:
        value = Fraction(value)
    key = (value.numerator, value.denominator)
    text = _TEXT.get(key)
    if text is None:
        text = format_decimal(value)
        if len(_TEXT) >= _MAX_ENTRIES:
            _TEXT.clear()
        _TEXT[key] = text
    return text
