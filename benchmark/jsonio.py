"""Reading JSON that anyone may have written: a submitted run, a user's file, a cache entry.

`json.loads` answers a document nested a few thousand levels deep with a `RecursionError`,
and one that parses but is nested hundreds of levels deep can still exhaust the recursion
limit of whatever walks it next (a schema validator, an encoder). So every document hintbench
reads from a file it did not just write goes through `loads_json`: nesting deeper than
`MAX_JSON_DEPTH`, or too deep to parse at all, is one `BadInputError` naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from benchmark.errors import BadInputError
from benchmark.limits import MAX_JSON_DEPTH

__all__ = ["JsonDepthError", "json_depth_exceeds", "loads_json", "read_json_file"]


class JsonDepthError(BadInputError):
    """A JSON document nested deeper than MAX_JSON_DEPTH (exit code 2)."""


def json_depth_exceeds(node: Any, limit: int = MAX_JSON_DEPTH) -> bool:
    """True when `node` (a decoded document) has containers nested deeper than `limit`.
    Iterative, so a deep document cannot exhaust the recursion limit here."""
    stack: list[tuple[Any, int]] = [(node, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > limit:
            return True
        stack.extend((child, depth + 1) for child in children
                     if isinstance(child, (dict, list)))
    return False


def depth_message(where: object) -> str:
    return (f"{where}: JSON nested deeper than {MAX_JSON_DEPTH} levels; hintbench writes no "
            "such file, so it was made by hand or damaged")


def loads_json(text: str | bytes, where: object) -> Any:
    """`json.loads(text)`, refusing a document nested deeper than MAX_JSON_DEPTH with one
    `JsonDepthError` naming `where`. Other malformed JSON raises `ValueError` as usual."""
    try:
        doc = json.loads(text)
    except RecursionError:
        raise JsonDepthError(depth_message(where)) from None
    if isinstance(doc, (dict, list)) and json_depth_exceeds(doc):
        raise JsonDepthError(depth_message(where))
    return doc


def read_json_file(path: Path) -> Any:
    """A JSON file's document; any failure (unreadable, not UTF-8, not JSON, too deep) is a
    `BadInputError` naming the file."""
    try:
        return loads_json(path.read_text(encoding="utf-8"), path)
    except JsonDepthError:
        raise
    except (OSError, ValueError) as exc:
        raise BadInputError(f"{path}: cannot read ({exc})") from None
