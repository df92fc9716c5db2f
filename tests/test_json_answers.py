"""`--answer-format json`: the JSON reader, the json template set, the config, and a json
episode recorded and replayed through each real SDK (openai in both dialects, anthropic's
forced tool use in both protocols, google-genai) against serve-baseline, with each request's
structured-output parameters checked on the stored exchanges."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest
from fakes import ScriptedModel
from hypothesis import given
from hypothesis import strategies as st

from benchmark.cassettes import SECRET_ENV_VARS, cassette_interactions
from benchmark.errors import BadInputError
from benchmark.geometry.numbers import to_fraction
from benchmark.limits import MAX_BODY_BYTES, MAX_RESPONSE_WAYPOINTS
from benchmark.loop import CUT_OFF_REASON, run_episode
from benchmark.problems.suites import get_problem
from benchmark.prompts.answer_formats import format_answer, parse_answer
from benchmark.prompts.json_answer import (
    ANSWER_SCHEMA,
    SCHEMA_NAME,
    dumps_raw,
    format_json_path,
    loads_raw,
    parse_json_answer,
    schema_sha256,
)
from benchmark.prompts.parser import ParseError
from benchmark.prompts.render import JSON_REWRITES, render_initial, template_hash, template_source
from benchmark.providers import anthropic_provider as ap
from benchmark.providers import gemini_provider as gp
from benchmark.providers import openai_provider as op
from benchmark.providers.base import Message, ModelReply, ModelRequest
from benchmark.providers.baseline_server import BaselineServer
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
from benchmark.recording.replay import replay_run
from benchmark.runs.config import PRESETS, RunConfig
from benchmark.runs.table import run_label
from benchmark.verify import verify_run

FAST = RetryPolicy(max_retries=2, backoff_base_s=0.01, backoff_max_s=0.05,
                   retry_after_cap_s=0.05, timeout_s=5)
F = Fraction


@pytest.fixture(autouse=True)
def _no_keys(monkeypatch):
    for var in SECRET_ENV_VARS:
        monkeypatch.delenv(var, raising=False)


def reason(text: str) -> str:
    with pytest.raises(ParseError) as info:
        parse_json_answer(text)
    return info.value.reason


# --- the reader: named edge cases ---------------------------------------------------------------


def test_numbers_are_read_exactly_from_the_digits_written():
    path = parse_json_answer('{"path": [{"x": 0.1, "y": 1e2}, {"x": -0, "y": 123456.78901234567890}]}')
    assert path == ((F(1, 10), F(100)), (F(0), F(12345678901234567890, 10**14)))


def test_whitespace_around_the_object_is_fine():
    assert parse_json_answer(' \n{"path": [{"y": 2, "x": 1}]}\n ') == ((F(1), F(2)),)


def test_numbers_as_strings_are_refused_with_a_reason():
    assert "as a string; write numbers without quotes" in reason(
        '{"path": [{"x": "1.5", "y": 2}]}')


@pytest.mark.parametrize("constant", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_constants_are_refused(constant):
    assert f"contains {constant}, which is not a finite number" in reason(
        f'{{"path": [{{"x": {constant}, "y": 2}}]}}')


def test_extra_keys_are_refused_at_both_levels():
    assert 'has the key "why"' in reason('{"why": "so", "path": [{"x": 1, "y": 2}]}')
    assert 'exactly the keys "x" and "y"' in reason('{"path": [{"x": 1, "y": 2, "z": 3}]}')
    assert 'exactly the keys "x" and "y"' in reason('{"path": [{"x": 1}]}')


def test_repeated_keys_are_refused():
    assert 'repeats the key "x"' in reason('{"path": [{"x": 1, "x": 2, "y": 3}]}')


def test_json_cut_off_says_so():
    assert "stops before it is complete" in reason('{"path": [{"x": 1, "y": 2}, {"x": 3')


def test_anything_after_the_object_is_refused():
    assert "something after the JSON object" in reason('{"path": [{"x": 1, "y": 2}]} done')


def test_a_code_fence_is_not_json():
    assert "not valid JSON" in reason('```json\n{"path": [{"x": 1, "y": 2}]}\n```')


def test_deep_nesting_is_a_format_error_not_a_crash():
    assert "nested too deeply" in reason("[" * 50_000)


@pytest.mark.parametrize("text, expected", [
    ("", "the answer is empty"),
    ("[1, 2]", "must be a JSON object"),
    ('{"route": []}', 'has the key "route"'),
    ("{}", 'has no "path"'),
    ('{"path": {"x": 1, "y": 2}}', '"path" must be a list of waypoints, not an object'),
    ('{"path": []}', "the path is empty"),
    ('{"path": [[1, 2]]}', "waypoint 1 must be an object"),
    ('{"path": [{"x": 1, "y": 2}, {"x": true, "y": 2}]}', 'waypoint 2 has "x" as true/false'),
    ('{"path": [{"x": null, "y": 2}]}', 'has "x" as null'),
    ('{"path": [{"x": 1, "y": [2]}]}', 'has "y" as a list'),
    ('{"path": [{"x": 1e7, "y": 2}]}', "outside the allowed range"),
    ('{"path": [{"x": 1.123456789012345678901, "y": 2}]}', "significant digits"),
    ('{"path": [{"x": 1e-31, "y": 2}]}', "digits after the decimal point"),
    ("{'path': []}", "not valid JSON"),
])
def test_schema_breaking_answers_get_format_errors(text, expected):
    assert expected in reason(text)


def test_the_waypoint_limit_applies():
    many = ", ".join('{"x": 1, "y": 2}' for _ in range(MAX_RESPONSE_WAYPOINTS + 1))
    assert f"at most {MAX_RESPONSE_WAYPOINTS}" in reason(f'{{"path": [{many}]}}')
    assert "characters long" in reason(" " * 100_001)


def test_raw_json_round_trips_every_number_as_written():
    text = '{"a": [1.50, -0e3, 1E400, true, null, "\\u00e9"], "b": {}}'
    assert dumps_raw(loads_raw(text)) == '{"a": [1.50, -0e3, 1E400, true, null, "\\u00e9"], "b": {}}'


def test_the_schema_is_strict_and_its_hash_is_recorded():
    assert ANSWER_SCHEMA["additionalProperties"] is False
    assert ANSWER_SCHEMA["properties"]["path"]["items"]["additionalProperties"] is False
    assert ANSWER_SCHEMA["properties"]["path"]["items"]["required"] == ["x", "y"]
    assert len(schema_sha256()) == 64 and schema_sha256() == schema_sha256()


# --- properties ------------------------------------------------------------------------------------

decimal_coordinates = st.builds(lambda n, k: F(n, 10**k), st.integers(-10**6, 10**6),
                                st.integers(0, 6))


@given(st.lists(st.tuples(decimal_coordinates, decimal_coordinates), min_size=1, max_size=20))
def test_writing_then_reading_a_path_is_the_identity_in_both_formats(path):
    for fmt in ("text", "json"):
        assert parse_answer(format_answer(path, fmt), fmt) == tuple(path)


@given(st.lists(st.tuples(decimal_coordinates, decimal_coordinates), min_size=1, max_size=8))
def test_json_answers_read_exactly_what_a_float_reader_would_round(path):
    text = format_json_path(path)
    exact = parse_json_answer(text)
    floats = [(w["x"], w["y"]) for w in json.loads(text)["path"]]
    assert [(to_fraction(str(x)), to_fraction(str(y))) for x, y in floats] == list(exact)


# --- templates -------------------------------------------------------------------------------------


def test_the_json_set_rewrites_each_answer_line_once_and_keeps_the_rest():
    for name, rewrites in JSON_REWRITES.items():
        text = template_source(name, "text")
        for old, new in rewrites:
            assert text.count(old) == 1
            assert new in template_source(name, "json") and old not in template_source(name, "json")
    for name in ("task.j2", "problem.j2", "initial.j2"):
        assert template_source(name, "json") == template_source(name, "text")


def test_a_json_prompt_asks_for_json_and_never_for_new_path():
    problem = get_problem("wall")
    text = render_initial(problem, workspace=True, image=False, answer_format="json")
    assert "new_path" not in text
    assert '{"path": [{"x": x1, "y": y1}, {"x": x2, "y": y2}, ...]}' in text
    assert 'Answer: {"path": [{"x": 0.5, "y": 0.5}, {"x": 0.5, "y": 3}' in text  # the example
    same = render_initial(problem, workspace=True, image=False)
    assert text.split("## Your problem")[1].split("\n\n")[0] == \
        same.split("## Your problem")[1].split("\n\n")[0]  # the problem is stated the same


def test_json_feedback_shows_the_previous_answer_as_json_and_a_json_format_hint():
    problem = get_problem("easy")
    config = RunConfig(model="test:scripted", problems=("easy",), trials=1, max_feedback=2,
                       answer_format="json")
    model = ScriptedModel(['{"path": [{"x": 0.5, "y": 0.5}, {"x": 9, "y": 9}]}', "not json"])
    episode = run_episode(problem, config, model, 0)
    second, third = (t["prompt"]["text"] for t in episode.transcript["turns"][1:3])
    assert '{"path": [{"x": 0.5, "y": 0.5}, {"x": 9, "y": 9}]}' in second
    assert "Your answer could not be read: the answer is not valid JSON" in third
    assert 'Answer with the JSON object alone, exactly as {"path":' in third
    assert "new_path" not in second + third
    assert episode.summary["format_errors"] == 2  # the scripted model repeats its last reply


def test_template_hashes_differ_per_format_and_text_is_unchanged():
    assert template_hash("text") == "5d256d16aedbbcbdac738c9af9420b4ed77da2576748433c008f0956fb88c6c3"
    assert template_hash("json") != template_hash("text")


# --- config ------------------------------------------------------------------------------------


def test_config_defaults_leave_text_runs_json_unchanged():
    text = RunConfig(model="openai:m")
    assert "answer_format" not in text.to_json() and "structured_dialect" not in text.to_json()
    js = RunConfig(model="openai:m", answer_format="json")
    assert js.to_json()["answer_format"] == "json" and js.structured_dialect == "openai"
    assert RunConfig.from_json(js.to_json()) == js
    assert RunConfig(model="anthropic:m", answer_format="json").structured_dialect is None
    assert run_label(js.to_json()) == "openai:m / collision / json"
    llama = RunConfig(model="openai:m", answer_format="json", structured_dialect="llama-cpp")
    assert run_label(llama.to_json()) == "openai:m / collision / json (llama-cpp)"


@pytest.mark.parametrize("kwargs, expected", [
    ({"answer_format": "yaml"}, "--answer-format 'yaml': choose text or json"),
    ({"structured_dialect": "llama-cpp"}, "applies only to --answer-format json"),
    ({"answer_format": "json", "structured_dialect": "vllm"}, "choose openai or llama-cpp"),
    ({"model": "gemini:m", "answer_format": "json", "structured_dialect": "openai"},
     "applies only to --answer-format json with an openai:MODEL"),
])
def test_bad_answer_settings_are_refused(kwargs, expected):
    kwargs.setdefault("model", "openai:m")
    with pytest.raises(BadInputError, match=expected.replace("(", r"\(").replace(")", r"\)")):
        RunConfig(**kwargs)


def test_cli_refuses_a_dialect_without_json(tmp_path):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "benchmark", "run", "--model", "openai:m",
                           "--problem", "easy", "--structured-dialect", "llama-cpp", "--out",
                           str(tmp_path / "r")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "applies only to --answer-format json" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "r").exists()


# --- request bodies ------------------------------------------------------------------------------

ASK = ModelRequest((Message("user", "plan"),), answer_format="json")


def test_openai_bodies_carry_response_format_in_each_dialect():
    strict = op.request_body("m", ASK)["response_format"]
    assert strict == {"type": "json_schema",
                      "json_schema": {"name": SCHEMA_NAME, "strict": True, "schema": ANSWER_SCHEMA}}
    llama = ModelRequest(ASK.messages, answer_format="json", structured_dialect="llama-cpp")
    assert op.request_body("m", llama)["response_format"] == {"type": "json_object",
                                                               "schema": ANSWER_SCHEMA}
    assert "response_format" not in op.request_body("m", ModelRequest(ASK.messages))


def test_anthropic_bodies_force_the_answer_tool_and_answer_its_call():
    body = ap.request_body("claude-x", ASK)
    assert body["tools"] == [{"name": SCHEMA_NAME, "description": ap.SCHEMA_DESCRIPTION,
                              "input_schema": ANSWER_SCHEMA}]
    assert body["tool_choice"] == {"type": "tool", "name": SCHEMA_NAME}
    chat = ModelRequest((Message("user", "plan"),
                         Message("assistant", '{"path": [{"x": 1, "y": 2}]}', call_id="toolu_1"),
                         Message("user", "wrong")), answer_format="json")
    turns = ap.request_body("claude-x", chat)["messages"]
    assert turns[1] == {"role": "assistant", "content": [
        {"type": "tool_use", "id": "toolu_1", "name": SCHEMA_NAME,
         "input": {"path": [{"x": 1, "y": 2}]}}]}
    assert turns[2] == {"role": "user", "content": [
        {"type": "tool_result", "tool_use_id": "toolu_1", "content": "wrong"}]}
    assert "tools" not in ap.request_body("claude-x", ModelRequest(ASK.messages))


def test_gemini_bodies_carry_the_mime_type_and_json_schema():
    config = gp.request_body(ASK)["generationConfig"]
    assert config == {"responseMimeType": "application/json", "responseJsonSchema": ANSWER_SCHEMA}
    assert gp.request_body(ModelRequest(ASK.messages))["generationConfig"] == {}


def test_anthropic_reads_the_tool_input_from_the_raw_body_with_exact_digits():
    body = ('{"id": "msg_1", "model": "claude-x", "stop_reason": "tool_use", "usage": '
            '{"input_tokens": 3, "output_tokens": 4}, "content": [{"type": "text", "text": "ok"}, '
            '{"type": "tool_use", "id": "toolu_9", "name": "path_answer", "input": '
            '{"path": [{"x": 0.30000000000000001, "y": 1}]}}]}')
    reply = ap.parse_reply(body)
    assert reply is not None and reply.extra["call_id"] == "toolu_9"
    assert reply.text == '{"path": [{"x": 0.30000000000000001, "y": 1}]}'
    assert parse_json_answer(reply.text)[0][0] == F(30000000000000001, 10**17)  # not 0.3
    cut = ap.parse_reply(body.replace('"tool_use", "usage"', '"max_tokens", "usage"'))
    assert cut is not None and cut.extra["cut_off"] is True


def test_a_reply_cut_off_at_max_tokens_is_a_format_error_even_if_it_parses():
    class CutOff(ScriptedModel):
        def complete(self, request: ModelRequest) -> ModelReply:
            reply = super().complete(request)
            return ModelReply(reply.text, reply.usage, extra={"cut_off": True})

    config = RunConfig(model="test:scripted", problems=("easy",), trials=1, max_feedback=1,
                       answer_format="json")
    episode = run_episode(get_problem("easy"), config, CutOff(['{"path": [{"x": 1, "y": 1}]}']), 0)
    assert [t["parse_error"] for t in episode.transcript["turns"]] == [CUT_OFF_REASON] * 2


# --- record and replay through each SDK ---------------------------------------------------------

VARIANTS = {
    "openai": ("openai", None, "paper"),
    "openai-llama-cpp": ("openai", "llama-cpp", "paper"),
    "anthropic": ("anthropic", None, "paper"),
    "anthropic-chat": ("anthropic", None, "chat"),
    "gemini": ("gemini", None, "chat"),
}


def _url(server: BaselineServer, provider: str) -> str:
    return {"openai": server.url, "anthropic": server.anthropic_url,
            "gemini": server.gemini_url}[provider]


def _record(tmp_path: Path, config: RunConfig, provider: str, **server_kw: Any) -> dict:
    with BaselineServer(**server_kw) as server:
        return record_run(config, run_id="r", base_url=_url(server, provider),
                          cassettes=tmp_path / "cassettes", out=tmp_path / "runs" / "r",
                          policy=FAST)


def _bodies(folder: Path) -> list[dict[str, Any]]:
    out = []
    for c in sorted(folder.glob("*/trial-*.json.gz")):
        out += [json.loads(ex["request"]["body"]) for ex in cassette_interactions(c)]
    return out


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_a_json_run_records_and_replays_through_the_real_sdk(variant, tmp_path):
    provider, dialect, protocol = VARIANTS[variant]
    config = RunConfig(model=f"{provider}:baseline-greedy", problems=("easy", "wall"), trials=1,
                       max_feedback=3, answer_format="json", structured_dialect=dialect,
                       protocol=protocol, hints=PRESETS["all"], preset="all")
    doc = _record(tmp_path, config, provider)
    assert doc["status"] == "complete"
    assert [e["outcome"] for e in doc["episodes"]] == ["success", "success"]
    assert all(e["format_errors"] == 0 and e["n_proposals"] >= 2 for e in doc["episodes"])
    assert doc["manifest"]["answer_format"] == "json"
    assert doc["manifest"]["answer_schema_sha256"] == schema_sha256()
    assert doc["manifest"]["template_hash"] == template_hash("json")
    bodies = _bodies(tmp_path / "cassettes" / "r")
    assert bodies
    for body in bodies:  # every request carries its provider's structured-output parameters
        if provider == "openai":
            assert body["response_format"] == op.response_format(dialect or "openai")
        elif provider == "anthropic":
            assert body["tool_choice"] == {"type": "tool", "name": SCHEMA_NAME}
            assert body["tools"][0]["input_schema"] == ANSWER_SCHEMA
        else:
            assert body["generationConfig"]["responseMimeType"] == "application/json"
            assert body["generationConfig"]["responseJsonSchema"] == ANSWER_SCHEMA
    if variant == "anthropic-chat":  # each feedback turn answers the previous tool call
        long = max(bodies, key=lambda b: len(b["messages"]))
        calls = [m["content"][0]["id"] for m in long["messages"] if m["role"] == "assistant"]
        results = [m["content"][0]["tool_use_id"] for m in long["messages"][1:]
                   if m["role"] == "user"]
        assert calls and calls == results
    replayed = replay_run(tmp_path / "cassettes" / "r", out=tmp_path / "replay")
    assert replayed["episodes"] == doc["episodes"]
    assert replayed["results"] == doc["results"]
    verify_run(tmp_path / "cassettes" / "r")


def test_the_server_refuses_a_tool_call_left_unanswered():
    with BaselineServer() as server:
        import httpx2

        body = {"model": "baseline-greedy", "max_tokens": 10, "messages": [
            {"role": "user", "content": "plan"},
            {"role": "assistant", "content": [{"type": "tool_use", "id": "toolu_1",
                                               "name": SCHEMA_NAME, "input": {"path": []}}]},
            {"role": "user", "content": "again"}]}
        answer = httpx2.post(server.anthropic_url + "/v1/messages", json=body, timeout=5)
        assert answer.status_code == 400
        assert "`tool_use` ids were found without `tool_result` blocks" in answer.text
        body["messages"][2]["content"] = [{"type": "tool_result", "tool_use_id": "toolu_2",
                                           "content": "x"}]
        answer = httpx2.post(server.anthropic_url + "/v1/messages", json=body, timeout=5)
        assert answer.status_code == 400 and "unexpected `tool_use_id`" in answer.text


BROKEN = {
    "string": '{"path": [{"x": "0.5", "y": 0.5}]}',
    "nan": '{"path": [{"x": NaN, "y": 0.5}]}',
    "extra-key": '{"path": [{"x": 0.5, "y": 0.5}], "note": "hi"}',
    "truncated": '{"path": [{"x": 0.5, "y": 0.',
}


@pytest.mark.parametrize("kind", list(BROKEN))
def test_a_provider_breaking_its_schema_gets_a_format_hint_and_replays(kind, tmp_path):
    def broken(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        return ModelReply(BROKEN[kind], reply.usage, reply.latency_s, reply.model_reported,
                          reply.extra)

    config = RunConfig(model="openai:baseline-greedy", problems=("easy",), trials=1,
                       max_feedback=1, answer_format="json")
    doc = _record(tmp_path, config, "openai", reply_hook=broken)
    [episode] = doc["episodes"]
    assert episode["outcome"] == "failure" and episode["format_errors"] == 2
    transcript = json.loads((tmp_path / "runs" / "r" / "episodes" / "easy" / "trial-0.json")
                            .read_text())
    first = transcript["turns"][0]
    assert first["parsed"] is None and first["feedback"]["parse_error"] == first["parse_error"]
    assert replay_run(tmp_path / "cassettes" / "r", out=None)["episodes"] == doc["episodes"]


def test_an_oversize_json_reply_is_refused_by_the_body_limit_not_parsed(tmp_path):
    def huge(reply: ModelReply, ctx) -> ModelReply:  # type: ignore[no-untyped-def]
        pad = " " * (MAX_BODY_BYTES + 10)
        return ModelReply(reply.text + pad, reply.usage, reply.latency_s, reply.model_reported,
                          reply.extra)

    config = RunConfig(model="openai:baseline-greedy", problems=("easy",), trials=1,
                       max_feedback=1, answer_format="json")
    doc = _record(tmp_path, config, "openai", reply_hook=huge)
    assert doc["status"] == "incomplete" and doc["episodes"][0]["outcome"] == "error"
    transcript = json.loads((tmp_path / "runs" / "r" / "episodes" / "easy" / "trial-0.json")
                            .read_text())
    assert "the limit on one reply is 2,000,000" in transcript["error"]
