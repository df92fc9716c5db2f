"""Every OpenAI-protocol body hintbench builds is one the openai SDK's own types accept.

hintbench posts its bodies as plain JSON (`client.post`), so nothing on the way checks them.
These tests run real episodes (text and json answers in both dialects, image hints, the chat
protocol with its growing history), build the body of every request with the provider's own
`request_body`, and validate each with pydantic's `TypeAdapter` over the SDK's
`CompletionCreateParamsNonStreaming`, plus OpenAI's strict-mode rules for the json_schema. The
last tests check that serve-baseline refuses what OpenAI would refuse.
"""

from __future__ import annotations

import json

import pytest

from benchmark.loop import run_episode
from benchmark.problems.suites import get_problem
from benchmark.providers.baseline_server import BaselineServer
from benchmark.providers.openai_provider import request_body, response_format
from benchmark.providers.serve.openai_params import sdk_body_errors, strict_schema_errors
from benchmark.runs.config import PRESETS, RunConfig
from tests.fakes import ScriptedModel

WRONG_TEXT = "new_path = [(0.5, 0.5), (4.5, 4.5)]"  # through Easy's obstacle
WRONG_JSON = '{"path": [{"x": 0.5, "y": 0.5}, {"x": 4.5, "y": 4.5}]}'

# (answer format, dialect, preset, protocol): every kind of body the OpenAI provider sends.
KINDS = [
    ("text", None, "collision", "paper"),
    ("text", None, "all", "paper"),  # image parts
    ("text", None, "all", "chat"),  # assistant turns in the history, images in user turns
    ("json", "openai", "text", "paper"),
    ("json", "openai", "all", "chat"),
    ("json", "llama-cpp", "collision", "paper"),
    ("json", "llama-cpp", "all", "chat"),
]


def _bodies(answer_format: str, dialect: str | None, preset: str, protocol: str) -> list[dict]:
    config = RunConfig(model="openai:m", problems=("easy",), trials=1, max_feedback=2,
                       hints=PRESETS[preset], preset=preset, protocol=protocol,
                       answer_format=answer_format, structured_dialect=dialect,
                       temperature=0.5, max_tokens=300, seed=3)
    model = ScriptedModel([WRONG_JSON if answer_format == "json" else WRONG_TEXT,
                           "not an answer at all"])
    run_episode(get_problem("easy"), config, model, 0)
    assert len(model.requests) == 3
    return [json.loads(json.dumps(request_body("m", r))) for r in model.requests]


@pytest.mark.parametrize("kind", KINDS, ids=["-".join(str(k) for k in kind) for kind in KINDS])
def test_every_body_is_valid_for_the_sdk_types(kind):
    answer_format, dialect, preset, protocol = kind
    bodies = _bodies(*kind)
    if preset == "all":
        assert any(isinstance(m["content"], list) for b in bodies for m in b["messages"])
    if protocol == "chat":
        assert any(m["role"] == "assistant" for m in bodies[-1]["messages"])
    for body in bodies:
        assert sdk_body_errors(body, allow_llama_cpp=dialect == "llama-cpp") == []
        if dialect == "llama-cpp":  # llama-cpp-python's one extension, and nothing else
            assert sdk_body_errors(body) == [
                "response_format.schema: not a parameter of the chat completions API"]


def test_the_strict_json_schema_meets_openais_strict_rules():
    fmt = response_format("openai")
    assert fmt["json_schema"]["strict"] is True
    assert strict_schema_errors(fmt["json_schema"]["schema"]) == []


# --- the validator itself catches what it should ----------------------------------------------

def _base() -> dict:
    return {"model": "m", "messages": [{"role": "user", "content": "hi"}]}


@pytest.mark.parametrize(("change", "expected"), [
    ({"max_token": 5}, "max_token: not a parameter"),
    ({"messages": [{"role": "user", "content": [{"type": "image_url",
                                                 "image_url": {"uri": "data:"}}]}]},
     "messages.0.content.0"),
    ({"messages": [{"role": "robot", "content": "hi"}]}, "messages.0"),
    ({"temperature": "warm"}, "temperature"),
    ({"response_format": {"type": "json_schema", "json_schema": {
        "name": "p", "strict": True, "schema": {"type": "object", "properties": {
            "x": {"type": "number"}}, "required": ["x"]}}}},
     "additionalProperties must be false"),
    ({"response_format": {"type": "json_schema", "json_schema": {
        "name": "p", "strict": True, "schema": {"type": "object", "properties": {
            "x": {"type": "number"}, "y": {"type": "number"}}, "required": ["x"],
            "additionalProperties": False}}}},
     "every property must be required (missing y)"),
    ({"response_format": {"type": "json_object", "schema": {"type": "object"}}},
     "response_format.schema: not a parameter"),
])
def test_a_malformed_body_is_named(change, expected):
    errors = sdk_body_errors({**_base(), **change})
    assert any(expected in e for e in errors), errors


def test_a_nested_object_must_follow_the_strict_rules_too():
    schema = {"type": "object", "properties": {"path": {"type": "array", "items": {
        "type": "object", "properties": {"x": {"type": "number"}}, "required": ["x"]}}},
        "required": ["path"], "additionalProperties": False}
    assert strict_schema_errors(schema) == [
        "schema.properties.path.items: additionalProperties must be false"]
    assert strict_schema_errors({"anyOf": [{"type": "object"}]})[0].startswith("schema: the root")


# --- serve-baseline refuses what OpenAI would ---------------------------------------------------

def _post(url: str, body: dict) -> tuple[int, dict]:
    import httpx2

    response = httpx2.post(url + "/chat/completions", json=body, timeout=30)
    return response.status_code, response.json()


def test_serve_baseline_refuses_an_unknown_parameter_and_a_loose_strict_schema():
    loose = {"type": "json_schema", "json_schema": {"name": "p", "strict": True, "schema": {
        "type": "object", "properties": {"path": {"type": "array"}}}}}
    with BaselineServer() as server:
        url = server.start()
        base = {"model": "baseline-greedy", "messages": [{"role": "user", "content": "hi"}]}
        code, data = _post(url, {**base, "max_token": 5})
        assert code == 400 and "Unrecognized request argument supplied: max_token" in \
            data["error"]["message"]
        code, data = _post(url, {**base, "response_format": loose})
        assert code == 400 and "additionalProperties must be false" in data["error"]["message"]
        assert data["error"]["code"] == "invalid_json_schema"
        # What hintbench sends passes, in both dialects.
        from benchmark.prompts.render import render_initial

        prompt = render_initial(get_problem("easy"), workspace=True, image=False,
                                answer_format="json")
        for dialect in ("openai", "llama-cpp"):
            code, data = _post(url, {"model": "baseline-greedy", "response_format":
                                     response_format(dialect),
                                     "messages": [{"role": "user", "content": prompt}]})
            assert code == 200, data
