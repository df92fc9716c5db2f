"""Canonical JSON with exact numbers: the bytes of every problem file and suite index.

Sorted keys, the shortest exact decimal for every number (never a binary float: one is
refused), lists of scalars on one line. The problem model hashes its geometry with it and the
problem files are written with it, so it sits below both.
"""

from __future__ import annotations

from decimal import Decimal
from fractions import Fraction
from typing import Any

from benchmark.geometry.numbers import format_decimal
from benchmark.geometry.polygon import Polygon


def polygon_json(poly: Polygon) -> list[list[Fraction]]:
    """A polygon's vertices as [x, y] lists (numbers stay exact Fractions)."""
    return [[x, y] for x, y in poly.vertices]


def _scalar(value: Any) -> str:
    import json

    if value is None:
        return "null"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, Fraction):
        return format_decimal(value)
    if isinstance(value, Decimal):
        return format_decimal(Fraction(value))
    if isinstance(value, float):
        raise TypeError("binary floats are never written; convert to Fraction first")
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    raise TypeError(f"cannot write {type(value).__name__}")


def dumps_canonical(value: Any, indent: int = 0) -> str:
    """Canonical JSON: sorted keys, exact shortest decimals, lists of scalars on one line."""
    pad = "  " * (indent + 1)
    end = "  " * indent
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{pad}{_scalar(str(k))}: {dumps_canonical(value[k], indent + 1)}"
                 for k in sorted(value)]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, (list, tuple)):
        if not value:
            return "[]"
        if all(not isinstance(v, (dict, list, tuple)) for v in value):
            return "[" + ", ".join(_scalar(v) for v in value) + "]"
        if all(isinstance(v, (list, tuple)) and all(not isinstance(w, (dict, list, tuple))
                                                     for w in v) for v in value) and len(value) <= 12:
            return "[" + ", ".join(dumps_canonical(v, indent + 1) for v in value) + "]"
        items = [pad + dumps_canonical(v, indent + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    return _scalar(value)


def dumps_compact(value: Any) -> str:
    """One-line JSON with exact numbers (Fractions/Decimals as shortest decimals), sorted keys."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_scalar(str(k))}: {dumps_compact(value[k])}"
                               for k in sorted(value)) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(dumps_compact(v) for v in value) + "]"
    return _scalar(value)
