"""The `json` answer format: a path as one JSON object, read back exactly.

Under `--answer-format json` the model answers with

    {"path": [{"x": 0.5, "y": 0.5}, {"x": 5.5, "y": 0.5}]}

and each provider is asked for it through its native structured-output mode (see
docs/loop.md). `ANSWER_SCHEMA` is the JSON Schema sent; it uses only what OpenAI's and Gemini's
strict subsets express (objects with required keys and no others, arrays, numbers), so the
limits that schema cannot state (at least one waypoint, at most MAX_RESPONSE_WAYPOINTS, the
number limits) are this parser's, exactly as for the text format.

A reply is read from its raw JSON text: every number keeps the digits the model wrote and is
converted by the text parser's `coordinate_value` (never through a binary float), under the same
limits. A provider may break its schema anyway (a local grammar, a truncated reply), so every
departure from the schema is a `ParseError` whose reason goes back to the model in the format
hint: numbers as strings, NaN, extra or repeated keys, JSON cut off, anything after the object.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from fractions import Fraction
from typing import Any

from benchmark.geometry.numbers import format_decimal
from benchmark.geometry.polygon import Point
from benchmark.limits import MAX_RESPONSE_CHARS, MAX_RESPONSE_WAYPOINTS
from benchmark.prompts.parser import ParseError, coordinate_value

_WAYPOINT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {"x": {"type": "number"}, "y": {"type": "number"}},
    "required": ["x", "y"],
    "additionalProperties": False,
}
ANSWER_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {"path": {"type": "array", "items": _WAYPOINT_SCHEMA}},
    "required": ["path"],
    "additionalProperties": False,
}
SCHEMA_NAME = "path_answer"  # OpenAI's json_schema.name and Anthropic's tool name
SCHEMA_DESCRIPTION = "The path: waypoints (x, y) joined by straight segments, start to goal."
_FORM = '{"path": [{"x": x1, "y": y1}, {"x": x2, "y": y2}, ...]}'


def schema_sha256() -> str:
    """sha256 of the schema's canonical JSON (sorted keys, no spaces), recorded in each run."""
    canonical = json.dumps(ANSWER_SCHEMA, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


class RawNumber:
    """A JSON number as the digits written, so nothing is rounded on the way in."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return f"RawNumber({self.text!r})"


class _Refused(Exception):
    """Raised inside the decoder's hooks; becomes a ParseError with this reason."""


def _constant(name: str) -> Any:
    raise _Refused(f"the answer contains {name}, which is not a finite number")


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _Refused(f"a JSON object in the answer repeats the key {json.dumps(key)}")
        out[key] = value
    return out


_DECODER = json.JSONDecoder(parse_float=RawNumber, parse_int=RawNumber, parse_constant=_constant,
                            object_pairs_hook=_object)


def loads_raw(text: str) -> Any:
    """JSON text -> Python values with RawNumber numbers; raises ValueError (JSONDecodeError),
    RecursionError or _Refused."""
    return _DECODER.decode(text)


def dumps_raw(value: Any) -> str:
    """Inverse of `loads_raw`: compact JSON with every RawNumber written as its digits."""
    if isinstance(value, RawNumber):
        return value.text
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)}: {dumps_raw(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(dumps_raw(v) for v in value) + "]"
    return json.dumps(value)


def _decode(text: str) -> Any:
    try:
        return loads_raw(text)
    except _Refused as exc:
        raise ParseError(str(exc)) from None
    except RecursionError:
        raise ParseError("the JSON answer is nested too deeply to read") from None
    except json.JSONDecodeError as exc:
        if exc.msg == "Extra data":
            raise ParseError("the answer holds something after the JSON object; answer with the "
                             "object alone") from None
        if exc.pos >= len(text.rstrip()):
            raise ParseError("the JSON answer stops before it is complete (it may have been cut "
                             "off by the token limit)") from None
        raise ParseError(f"the answer is not valid JSON ({exc.msg} at character "
                         f"{exc.pos + 1})") from None


def _kind(value: Any) -> str:
    if isinstance(value, str):
        return "a string"
    if isinstance(value, bool):
        return "true/false"
    if value is None:
        return "null"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "an object"
    return "a number"


def _coordinate(value: Any, key: str, index: int) -> Fraction:
    if isinstance(value, RawNumber):
        return coordinate_value(value.text, index)
    if isinstance(value, str):
        raise ParseError(f"waypoint {index} has \"{key}\" as a string; write numbers without "
                         "quotes")
    raise ParseError(f"waypoint {index} has \"{key}\" as {_kind(value)}, not a number")


def parse_json_answer(text: str) -> tuple[Point, ...]:
    """The exact path of a JSON answer; ParseError (with a reason for the model) otherwise."""
    if len(text) > MAX_RESPONSE_CHARS:
        raise ParseError(
            f"the answer is {len(text)} characters long; at most {MAX_RESPONSE_CHARS} are read"
        )
    if not text.strip():
        raise ParseError(f"the answer is empty; answer with a JSON object {_FORM}")
    data = _decode(text)
    if not isinstance(data, dict):
        raise ParseError(f"the answer must be a JSON object {_FORM}, not {_kind(data)}")
    extra = [k for k in data if k != "path"]
    if extra:
        raise ParseError(f"the JSON object has the key {json.dumps(extra[0])[:40]}; only "
                         "\"path\" is allowed")
    if "path" not in data:
        raise ParseError(f"the JSON object has no \"path\"; answer with {_FORM}")
    waypoints = data["path"]
    if not isinstance(waypoints, list):
        raise ParseError(f"\"path\" must be a list of waypoints, not {_kind(waypoints)}")
    if not waypoints:
        raise ParseError("the path is empty")
    if len(waypoints) > MAX_RESPONSE_WAYPOINTS:
        raise ParseError(f"the path has {len(waypoints)} waypoints; at most "
                         f"{MAX_RESPONSE_WAYPOINTS} are allowed")
    points: list[Point] = []
    for index, w in enumerate(waypoints, 1):
        if not isinstance(w, dict):
            raise ParseError(f"waypoint {index} must be an object {{\"x\": ..., \"y\": ...}}, not "
                             f"{_kind(w)}")
        if set(w) != {"x", "y"}:
            raise ParseError(f"waypoint {index} must have exactly the keys \"x\" and \"y\"")
        points.append((_coordinate(w["x"], "x", index), _coordinate(w["y"], "y", index)))
    return tuple(points)


def format_json_path(path: Iterable[tuple[Fraction, Fraction]]) -> str:
    """`{"path": [{"x": 0.5, "y": 0.5}, ...]}` with shortest exact decimals; inverse of
    parse_json_answer (a coordinate with no finite decimal expansion raises NumberError)."""
    items = ", ".join(f'{{"x": {format_decimal(Fraction(x))}, "y": {format_decimal(Fraction(y))}}}'
                      for x, y in path)
    return f'{{"path": [{items}]}}'
