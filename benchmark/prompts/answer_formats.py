"""The answer formats a run can ask for, and reading an answer in each.

`text` (the default, the paper's): a `new_path = [(x, y), ...]` line at the end of free text
(`parser.py`). `json`: one JSON object `{"path": [{"x": .., "y": ..}, ...]}`, requested through
each provider's structured-output mode (`json_answer.py`). The checker, hints and metrics are
the same for both; only the prompt's answer-format wording and the reader differ.
"""

from __future__ import annotations

from collections.abc import Iterable
from fractions import Fraction

from benchmark.geometry.polygon import Point
from benchmark.prompts.json_answer import format_json_path, parse_json_answer
from benchmark.prompts.parser import format_path, parse_response

ANSWER_FORMATS = ("text", "json")


def parse_answer(text: str, answer_format: str = "text") -> tuple[Point, ...]:
    """The exact path in a reply of the given format; ParseError otherwise."""
    return parse_json_answer(text) if answer_format == "json" else parse_response(text)


def format_answer(path: Iterable[tuple[Fraction, Fraction]], answer_format: str = "text") -> str:
    """A path written as an answer of the given format (what a perfect model would write)."""
    return format_json_path(path) if answer_format == "json" else format_path(path)
