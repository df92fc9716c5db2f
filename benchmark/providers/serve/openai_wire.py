"""The baseline server's OpenAI wire protocol: `POST /v1/chat/completions`.

Text and `image_url` parts carrying `data:image/png;base64,...` URLs; errors
`{"error": {"message", "type", "param", "code"}}`. A JSON answer is asked for with
`response_format`: OpenAI's `{"type": "json_schema", "json_schema": {"name", "schema",
"strict"}}`, or llama-cpp-python's `{"type": "json_object", "schema": ...}` (also plain JSON
mode, `{"type": "json_object"}`); the reply's content is then the JSON object alone.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from benchmark.providers.base import ImagePart, Message, ModelReply, ModelRequest
from benchmark.providers.serve.wire import (
    MODEL_IDS,
    SYSTEM_FINGERPRINT,
    ChatCall,
    ChatProtocol,
    HttpError,
    RequestContext,
    decode_png_data_url,
    optional_number,
    resolve_model,
    tokens,
)


def answer_format(raw: Any) -> str:
    """`text` or `json`, from a request's `response_format` (400 for a malformed one)."""
    if raw is None:
        return "text"
    if not isinstance(raw, dict):
        raise HttpError(400, "response_format must be an object", param="response_format")
    kind = raw.get("type")
    if kind == "text":
        return "text"
    if kind == "json_object":
        schema = raw.get("schema")  # llama-cpp-python's dialect
        if schema is not None and not isinstance(schema, dict):
            raise HttpError(400, "response_format.schema must be an object",
                            param="response_format.schema")
        return "json"
    if kind == "json_schema":
        spec = raw.get("json_schema")
        if not isinstance(spec, dict) or not isinstance(spec.get("name"), str) \
                or not isinstance(spec.get("schema"), dict):
            raise HttpError(400, "response_format.json_schema must be an object with a name and "
                            "a schema", param="response_format.json_schema")
        return "json"
    raise HttpError(400, f"response_format.type must be text, json_object or json_schema, not "
                    f"{kind!r}", param="response_format.type")


def check_parameters(body: dict[str, Any]) -> None:
    """400, as OpenAI answers, for a key the SDK's parameters do not declare, and for a strict
    `json_schema` that breaks OpenAI's strict-mode rules (see `openai_params`)."""
    # Deferred for start-up cost: the openai SDK's parameter types, loaded on the first chat
    # request rather than when the server starts.
    from benchmark.providers.serve.openai_params import declared_parameters, strict_schema_errors

    unknown = sorted(k for k in body if k not in declared_parameters())
    if unknown:
        raise HttpError(400, f"Unrecognized request argument supplied: {unknown[0]}",
                        param=str(unknown[0]))
    fmt = body.get("response_format")
    spec = fmt.get("json_schema") if isinstance(fmt, dict) and fmt.get("type") == "json_schema" \
        else None
    if isinstance(spec, dict) and spec.get("strict") is True:
        errors = strict_schema_errors(spec.get("schema"), "response_format.json_schema.schema")
        if errors:
            raise HttpError(400, f"Invalid schema for response_format "
                            f"{spec.get('name')!r}: {errors[0]}",
                            param="response_format", code="invalid_json_schema")


class OpenAIChat(ChatProtocol):
    """`POST /v1/chat/completions`."""

    name = "openai"

    def parse(self, ctx: RequestContext) -> ChatCall:
        try:
            body = json.loads(ctx.body.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise HttpError(400, f"We could not parse the JSON body of your request ({exc}).") from None
        if not isinstance(body, dict):
            raise HttpError(400, "the request body must be a JSON object")
        check_parameters(body)
        model = body.get("model")
        if model is None:
            raise HttpError(400, "you must provide a model parameter", param="model")
        kind = resolve_model(model, ctx.aliases)
        if kind is None:
            raise HttpError(404, f"The model {model!r} does not exist; this server offers "
                            f"{', '.join(MODEL_IDS)} (and ft:...:<one of them>:... names).",
                            param="model", code="model_not_found")
        if body.get("stream"):
            raise HttpError(400, "streaming is not supported by the baseline server", param="stream")
        n = body.get("n")
        if n is not None and n != 1:
            raise HttpError(400, "only n = 1 is supported", param="n")
        temperature = optional_number(body, "temperature", integer=False, lo=0, hi=2)
        max_tokens = optional_number(body, "max_tokens", integer=True, lo=1)
        if max_tokens is None:
            max_tokens = optional_number(body, "max_completion_tokens", integer=True, lo=1)
        seed = optional_number(body, "seed", integer=True)
        fmt = answer_format(body.get("response_format"))
        messages, chars = self._messages(body.get("messages"))
        canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
        return ChatCall(
            model=model,
            kind=kind,
            request=ModelRequest(tuple(messages), temperature=temperature, max_tokens=max_tokens,
                                 seed=seed, answer_format=fmt),
            prompt_chars=chars,
            request_hash=hashlib.sha256(canonical.encode("utf-8")).hexdigest(),
        )

    @staticmethod
    def _messages(raw: Any) -> tuple[list[Message], int]:
        if raw is None:
            raise HttpError(400, "you must provide a messages parameter", param="messages")
        if not isinstance(raw, list) or not raw:
            raise HttpError(400, "messages must be a non-empty array", param="messages")
        out: list[Message] = []
        chars = 0
        for i, m in enumerate(raw):
            where = f"messages[{i}]"
            if not isinstance(m, dict):
                raise HttpError(400, f"{where} must be an object", param=where)
            role = m.get("role")
            if role not in ("system", "developer", "user", "assistant"):
                raise HttpError(400, f"{where}.role must be system, developer, user or assistant, "
                                f"not {role!r}", param=f"{where}.role")
            content = m.get("content")
            texts: list[str] = []
            images: list[ImagePart] = []
            if content is None and role == "assistant":
                pass
            elif isinstance(content, str):
                texts.append(content)
            elif isinstance(content, list):
                for j, part in enumerate(content):
                    pwhere = f"{where}.content[{j}]"
                    if not isinstance(part, dict):
                        raise HttpError(400, f"{pwhere} must be an object", param=pwhere)
                    ptype = part.get("type")
                    if ptype == "text":
                        if not isinstance(part.get("text"), str):
                            raise HttpError(400, f"{pwhere}.text must be a string", param=pwhere)
                        texts.append(part["text"])
                    elif ptype == "image_url":
                        if role != "user":
                            raise HttpError(400, f"{pwhere}: images are only allowed in user "
                                            "messages", param=pwhere)
                        image_url = part.get("image_url")
                        if not isinstance(image_url, dict):
                            raise HttpError(400, f"{pwhere}.image_url must be an object",
                                            param=pwhere)
                        images.append(decode_png_data_url(image_url.get("url"), pwhere))
                    else:
                        raise HttpError(400, f"{pwhere}.type must be text or image_url, "
                                        f"not {ptype!r}", param=pwhere)
            else:
                raise HttpError(400, f"{where}.content must be a string or an array of parts",
                                param=f"{where}.content")
            text = "\n".join(texts)
            chars += len(text)
            if role in ("system", "developer"):
                continue  # the baselines read only the conversation
            out.append(Message(role=role, text=text, images=tuple(images)))
        if not out:
            raise HttpError(400, "messages holds no user message", param="messages")
        return out, chars

    @staticmethod
    def _completion(call: ChatCall, choices: list[dict[str, Any]], completion_chars: int
                    ) -> dict[str, Any]:
        prompt_tokens = tokens(call.prompt_chars)
        completion_tokens = tokens(completion_chars)
        return {
            "id": f"chatcmpl-{call.request_hash[:24]}",
            "object": "chat.completion",
            "created": 0,
            "model": call.model,
            "choices": choices,
            "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens,
                      "total_tokens": prompt_tokens + completion_tokens},
            "system_fingerprint": SYSTEM_FINGERPRINT,
        }

    def reply_body(self, call: ChatCall, reply: ModelReply) -> dict[str, Any]:
        choice = {"index": 0, "message": {"role": "assistant", "content": reply.text},
                  "finish_reason": "stop", "logprobs": None}
        return self._completion(call, [choice], len(reply.text))

    def empty_body(self, call: ChatCall) -> dict[str, Any]:
        return self._completion(call, [], 0)

    def error_body(self, error: HttpError) -> dict[str, Any]:
        return {"error": {"message": error.message, "type": error.type, "param": error.param,
                          "code": error.code}}


OPENAI = OpenAIChat()
