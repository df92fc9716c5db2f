"""Stable number formatting for the site: the same value always prints the same characters.

Every number is rounded once from its exact value (half up, as printed tables are), never
through `%g` or locale-dependent formatting, so two builds of the same runs match byte for byte.
"""

from __future__ import annotations

import functools
import re
from decimal import ROUND_HALF_UP, Decimal
from fractions import Fraction

__all__ = ["fixed", "percent", "interval", "coord", "count", "slug", "p_value", "p_relation"]

_SLUG_BAD = re.compile(r"[^a-z0-9._-]+")


def _decimal(x: Fraction | int | float | str) -> Decimal:
    if isinstance(x, Fraction):
        return Decimal(x.numerator) / Decimal(x.denominator)
    if isinstance(x, float):
        return Decimal(repr(x))
    return Decimal(x)


def fixed(x: Fraction | int | float | str | None, digits: int = 1, dash: str = "-") -> str:
    """`x` with exactly `digits` decimals, half up; `dash` for None."""
    if x is None:
        return dash
    q = Decimal(1).scaleb(-digits)
    return str(_decimal(x).quantize(q, rounding=ROUND_HALF_UP))


def percent(successes: int, n: int, digits: int = 1) -> str:
    """successes / n as a percentage with `digits` decimals ("-" when n == 0)."""
    if not n:
        return "-"
    return fixed(Fraction(100 * successes, n), digits)


def interval(bounds: list[float] | tuple[float, float] | None, digits: int = 1) -> str:
    """A [lo, hi] proportion interval as percentages: "58.2-71.3"."""
    if not bounds:
        return "-"
    lo, hi = bounds
    return f"{fixed(Fraction(lo) * 100, digits)}\u2013{fixed(Fraction(hi) * 100, digits)}"


def coord(x: Fraction | int | str, digits: int = 4) -> str:
    """A map coordinate for SVG: at most `digits` decimals (half even), no trailing zeros,
    no exponent, and never "-0"."""
    value = x if isinstance(x, Fraction) else Fraction(str(x))
    return _coord(value.numerator, value.denominator, digits)


def coord_neg(x: Fraction | int | str, digits: int = 4) -> str:
    """`coord(-x)` without building -x (SVG's y axis points down: every y is drawn negated)."""
    value = x if isinstance(x, Fraction) else Fraction(str(x))
    return _coord(-value.numerator, value.denominator, digits)


@functools.lru_cache(maxsize=1 << 16)
def _coord(numerator: int, denominator: int, digits: int) -> str:
    # Exact integer rounding, half even (as round() of a Fraction), cached by the integer pair:
    # a site writes the same few thousand coordinates hundreds of thousands of times, and a
    # Fraction's own hash costs a modular inverse.
    scale = 10**digits
    q, r = divmod(numerator * scale, denominator)  # denominator > 0; floor division
    if 2 * r > denominator or (2 * r == denominator and q % 2):
        q += 1
    if q == 0:
        return "0"
    whole, frac = divmod(abs(q), scale)
    sign = "-" if q < 0 else ""
    if not frac:
        return f"{sign}{whole}"
    return f"{sign}{whole}." + f"{frac:0{digits}d}".rstrip("0")


def count(n: int | None) -> str:
    """An integer with thin-space thousands separators ("745 489"); "-" for None."""
    if n is None:
        return "-"
    return f"{n:,}".replace(",", "\u202f")


def p_value(p: float | None) -> str:
    """A p-value to 4 decimals, or "< 0.0001"."""
    if p is None:
        return "-"
    if p < 0.0001:
        return "< 0.0001"
    return fixed(p, 4)


def p_relation(p: float | None) -> str:
    """A p-value after "p": "= 0.0312" or "< 0.0001"."""
    text = p_value(p)
    return text if text.startswith("<") or text == "-" else f"= {text}"


def slug(text: str) -> str:
    """A file-name-safe id: lower case, runs of other characters become '-'."""
    s = _SLUG_BAD.sub("-", text.lower()).strip("-.")
    return s or "run"
