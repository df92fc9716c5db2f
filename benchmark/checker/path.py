"""Turning user input into a path: a list of one or more bounded, exact [x, y] waypoints."""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from benchmark.errors import PathError
from benchmark.geometry.numbers import NumberError, loads_exact, to_fraction
from benchmark.geometry.polygon import Point
from benchmark.limits import MAX_PATH_WAYPOINTS
from benchmark.text import clip

MAX_WAYPOINTS = MAX_PATH_WAYPOINTS


def parse_path(raw: Any, *, allow_strings: bool = False) -> tuple[Point, ...]:
    """Validate a path given as JSON text or a sequence of [x, y] pairs (ints, Decimals,
    Fractions; decimal strings only with `allow_strings`, for data such as transcripts that
    store numbers as text).

    A user's JSON path holds numbers: `"4.5"` in quotes is refused, not silently read. Each
    coordinate must satisfy |x| <= 1e6 with at most 20 significant digits.
    """
    if isinstance(raw, str):
        try:
            raw = loads_exact(raw)
        except NumberError as exc:  # valid JSON, but a number beyond the limits
            raise PathError(f"the path holds a number hintbench does not take: {exc}") from None
        except ValueError as exc:
            raise PathError(f"the path is not valid JSON ({clip(exc)})") from None
    if not isinstance(raw, Sequence) or isinstance(raw, (str, bytes)):
        raise PathError("a path is a JSON list of [x, y] waypoints")
    if len(raw) == 0:
        raise PathError("a path needs at least one waypoint")
    if len(raw) > MAX_WAYPOINTS:
        raise PathError(f"a path has at most {MAX_WAYPOINTS:,} waypoints (got {len(raw):,})")
    points = []
    for i, w in enumerate(raw):
        # A list or tuple is tested by identity first: isinstance(w, Sequence) is an ABC check,
        # slow enough to show in a batch check.
        if not ((type(w) is list or type(w) is tuple or (
                isinstance(w, Sequence) and not isinstance(w, (str, bytes)))) and len(w) == 2):
            raise PathError(f"waypoint {i + 1} is not an [x, y] pair")
        x, y = w
        if not allow_strings and (isinstance(x, str) or isinstance(y, str)):
            raise PathError(f"waypoint {i + 1}: {clip(x if isinstance(x, str) else y, quote=True)} "
                            "is a string; write numbers without quotes, e.g. [4.5, 0.5]")
        try:
            points.append((to_fraction(x, bounded=True), to_fraction(y, bounded=True)))
        except NumberError as exc:
            raise PathError(f"waypoint {i + 1}: {exc}") from None
    return tuple(points)


def path_of_loaded(raw: Any) -> tuple[Point, ...]:
    """`parse_path(raw)` for the path of a line that `loads_path_numbers` read (`check
    --paths-file`): that reader gives a Fraction only for a number within the limits on paths,
    so a list of [x, y] lists of Fractions is already a valid path and is taken as it is (the
    to_fraction of every coordinate cost a sixth of a batch line). Anything else goes through
    `parse_path`, which takes or refuses it with its usual message (tests compare the two)."""
    if type(raw) is list and 0 < len(raw) <= MAX_WAYPOINTS:
        points = []
        for w in raw:
            if type(w) is not list or len(w) != 2:
                break
            x, y = w
            if type(x) is not Fraction or type(y) is not Fraction:
                break
            points.append((x, y))
        else:
            return tuple(points)
    return parse_path(raw)
