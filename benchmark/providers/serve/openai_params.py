"""Is a chat-completions body one OpenAI would take? Checked with the openai SDK's own types.

hintbench posts its request bodies as plain JSON (`client.post`), past the SDK's typed
parameters, so nothing on the way would notice a misspelt key or a malformed part. This module
checks a body against the SDK's `CompletionCreateParamsNonStreaming` (a TypedDict, validated
with pydantic's `TypeAdapter`, which the SDK depends on) and a `json_schema` response format
against OpenAI's documented strict-mode rules. `serve-baseline` answers a body that fails either
with a 400, as OpenAI would, so a malformed request fails in tests instead of in a paid run.

Two things the SDK's types leave open are checked here too: pydantic ignores keys a TypedDict
does not declare (OpenAI refuses them: "Unrecognized request argument"), and it reads
`Iterable` fields lazily, so the validated body is walked to its end.

llama-cpp-python's dialect (`{"type": "json_object", "schema": {...}}`) is not OpenAI's: its
`schema` key is the one extension allowed, and only inside `response_format`.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

__all__ = ["LLAMA_CPP_EXTENSION", "declared_parameters", "sdk_body_errors",
           "strict_schema_errors"]

# The one key outside OpenAI's types that hintbench sends, for llama-cpp-python's server.
LLAMA_CPP_EXTENSION = ("response_format", "schema")


@functools.lru_cache(maxsize=1)
def _adapter() -> Any:
    """Built once per process (a few tenths of a second: the SDK's types are large)."""
    from openai.types.chat.completion_create_params import CompletionCreateParamsNonStreaming
    from pydantic import TypeAdapter

    return TypeAdapter(CompletionCreateParamsNonStreaming)


@functools.lru_cache(maxsize=1)
def declared_parameters() -> frozenset[str]:
    """The top-level keys the SDK's chat-completions parameters declare (cheap: no pydantic)."""
    from openai.types.chat.completion_create_params import CompletionCreateParamsNonStreaming

    params = CompletionCreateParamsNonStreaming
    return frozenset(params.__required_keys__ | params.__optional_keys__)


class _LazyItemsError(Exception):
    """A lazily validated item failed; carries its path and pydantic's errors."""

    def __init__(self, where: tuple[Any, ...], errors: Sequence[Any]):
        super().__init__(where)
        self.where, self.errors = where, errors


def _drain(node: Any, where: tuple[Any, ...] = ()) -> Any:
    """The validated body as plain data, every lazy `Iterable` field read to its end (which is
    when pydantic validates its items); a failure names the item's path in the body."""
    from pydantic import ValidationError

    if isinstance(node, dict):
        return {k: _drain(v, (*where, k)) for k, v in node.items()}
    if isinstance(node, (list, tuple)):
        return [_drain(v, (*where, i)) for i, v in enumerate(node)]
    if type(node).__name__ == "ValidatorIterator":
        out = []
        try:
            for i, v in enumerate(node):
                out.append(_drain(v, (*where, i)))
        except ValidationError as exc:
            raise _LazyItemsError(where, exc.errors()) from None
        return out
    return node


def _unknown_keys(sent: Any, kept: Any, where: str) -> list[str]:
    """Paths of the keys in `sent` that validation dropped (pydantic ignores undeclared keys
    of a TypedDict)."""
    if isinstance(sent, dict) and isinstance(kept, dict):
        out = [f"{where}{k}" for k in sent if k not in kept]
        for k in sent:
            if k in kept:
                out += _unknown_keys(sent[k], kept[k], f"{where}{k}.")
        return out
    if isinstance(sent, list) and isinstance(kept, list):
        out = []
        for i, (a, b) in enumerate(zip(sent, kept, strict=False)):
            out += _unknown_keys(a, b, f"{where[:-1]}[{i}].")
        return out
    return []


def sdk_body_errors(body: dict[str, Any], *, allow_llama_cpp: bool = False) -> list[str]:
    """What is wrong with `body` as a non-streaming chat-completions request, by the openai
    SDK's types ([] when nothing): type errors, then keys the types do not declare. With
    `allow_llama_cpp`, `response_format.schema` beside `"type": "json_object"` is allowed."""
    from pydantic import ValidationError

    try:
        kept = _drain(_adapter().validate_python(body))
    except ValidationError as exc:
        return [f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()[:5]]
    except _LazyItemsError as exc:
        return [f"{'.'.join(str(p) for p in (*exc.where, *e['loc']))}: {e['msg']}"
                for e in exc.errors[:5]]
    unknown = _unknown_keys(body, kept, "")
    fmt = body.get("response_format")
    if allow_llama_cpp and isinstance(fmt, dict) and fmt.get("type") == "json_object":
        unknown = [k for k in unknown if k != ".".join(LLAMA_CPP_EXTENSION)]
    errors = [f"{k}: not a parameter of the chat completions API" for k in unknown]
    if isinstance(fmt, dict) and fmt.get("type") == "json_schema":
        spec = fmt.get("json_schema")
        if isinstance(spec, dict) and spec.get("strict") is True:
            errors += strict_schema_errors(spec.get("schema"), "response_format.json_schema.schema")
    return errors


def strict_schema_errors(schema: Any, where: str = "schema") -> list[str]:
    """OpenAI's strict structured-output rules ([] when they hold): the root is an object,
    and every object schema sets `additionalProperties: false` and lists every one of its
    properties in `required`. Walks `properties`, `items`, `anyOf` and `$defs`."""
    if not isinstance(schema, dict):
        return [f"{where}: must be a JSON Schema object"]
    errors: list[str] = []
    if where.endswith(".schema") or where == "schema":
        if schema.get("type") != "object" or "anyOf" in schema:
            errors.append(f"{where}: the root must be an object schema, not anyOf")
    _strict_walk(schema, where, errors)
    return errors


def _strict_walk(node: Any, where: str, errors: list[str]) -> None:
    if not isinstance(node, dict):
        return
    if node.get("type") == "object" or "properties" in node:
        props = node.get("properties") or {}
        if node.get("additionalProperties") is not False:
            errors.append(f"{where}: additionalProperties must be false")
        required = node.get("required") or []
        missing = [k for k in props if k not in required]
        if missing:
            errors.append(f"{where}: every property must be required (missing "
                          f"{', '.join(missing)})")
        for key, sub in props.items():
            _strict_walk(sub, f"{where}.properties.{key}", errors)
    if "items" in node:
        _strict_walk(node["items"], f"{where}.items", errors)
    for i, sub in enumerate(node.get("anyOf") or []):
        _strict_walk(sub, f"{where}.anyOf[{i}]", errors)
    for key, sub in (node.get("$defs") or {}).items():
        _strict_walk(sub, f"{where}.$defs.{key}", errors)
