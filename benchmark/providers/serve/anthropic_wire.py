"""The baseline server's Anthropic wire protocol: `POST /v1/messages` (base URL: the root).

`max_tokens` is required; content is a string or text and `image` blocks with a base64
`source`; replies `{"id": "msg_...", "type": "message", "content": [...], ...}`; errors
`{"type": "error", "error": {"type", "message"}}`; the key headers are ignored.

Tool use, as the Messages API has it, so a JSON answer can be forced: `tools` (each with a
`name` and an object `input_schema`) and `tool_choice` `{"type": "tool", "name": N}` naming
one of them. The reply is then one `tool_use` block (`id` `toolu_` + the request hash, `input`
the baseline's JSON answer, embedded byte for byte) with `stop_reason` `tool_use`. In a
conversation, an assistant `tool_use` must be answered by a `tool_result` block at the start of
the next user turn, and a `tool_result` must answer one: otherwise 400, as the API answers.
"""

from __future__ import annotations

import json
from typing import Any

from benchmark.providers.base import ImagePart, Message, ModelReply, ModelRequest
from benchmark.providers.serve.wire import (
    MODEL_IDS,
    ChatCall,
    ChatProtocol,
    HttpError,
    RequestContext,
    decode_png_base64,
    dumps,
    json_object,
    optional_number,
    request_hash,
    resolve_model,
    tokens,
)

_RAW_INPUT = "__hintbench_raw_tool_input__"  # replaced by the answer's JSON bytes


def _not_json(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")  # Python's json would accept NaN and Infinity


def forced_tool(body: dict[str, Any]) -> str | None:
    """The tool `tool_choice` forces (None when no tool is forced), checked against `tools`."""
    tools, choice = body.get("tools"), body.get("tool_choice")
    names: list[str] = []
    if tools is not None:
        if not isinstance(tools, list):
            raise HttpError(400, "tools: must be a list", param="tools")
        for i, tool in enumerate(tools):
            if not isinstance(tool, dict) or not isinstance(tool.get("name"), str) \
                    or not isinstance(tool.get("input_schema"), dict):
                raise HttpError(400, f"tools.{i}: a tool needs a name and an object input_schema",
                                param=f"tools.{i}")
            names.append(tool["name"])
    if choice is None:
        return None
    if not isinstance(choice, dict) or choice.get("type") not in ("auto", "any", "tool", "none"):
        raise HttpError(400, "tool_choice: must be an object whose type is auto, any, tool or "
                        "none", param="tool_choice")
    if choice["type"] == "tool":
        if choice.get("name") not in names:
            raise HttpError(400, f"tool_choice.name: {choice.get('name')!r} is not one of the "
                            "tools", param="tool_choice")
        return str(choice["name"])
    if choice["type"] == "any" and names:
        return names[0]
    return None


class AnthropicMessages(ChatProtocol):
    """`POST /v1/messages` (Anthropic's Messages API)."""

    name = "anthropic"
    ERROR_TYPES = {400: "invalid_request_error", 401: "authentication_error",
                   403: "permission_error", 404: "not_found_error", 413: "request_too_large",
                   429: "rate_limit_error", 500: "api_error", 529: "overloaded_error"}
    FIELDS = frozenset({"model", "messages", "max_tokens", "system", "temperature", "top_p",
                        "top_k", "stop_sequences", "stream", "metadata", "service_tier",
                        "thinking", "tools", "tool_choice", "container", "output_config"})

    def parse(self, ctx: RequestContext) -> ChatCall:
        body = json_object(ctx.body)
        extra = sorted(set(body) - self.FIELDS)
        if extra:  # Anthropic refuses unknown fields (a `seed`, say)
            raise HttpError(400, f"{extra[0]}: Extra inputs are not permitted", param=extra[0])
        for key in ("model", "max_tokens", "messages"):
            if key not in body:
                raise HttpError(400, f"{key}: Field required", param=key)
        model = body["model"]
        kind = resolve_model(model, ctx.aliases)
        if kind is None:
            raise HttpError(404, f"model: {model} (this server offers {', '.join(MODEL_IDS)})",
                            type="not_found_error", param="model")
        if body.get("stream"):
            raise HttpError(400, "streaming is not supported by the baseline server", param="stream")
        max_tokens = optional_number(body, "max_tokens", integer=True, lo=1)
        temperature = optional_number(body, "temperature", integer=False, lo=0, hi=1)
        tool = forced_tool(body)
        chars = self._system_chars(body.get("system"))
        messages, message_chars = self._messages(body["messages"])
        return ChatCall(model=model, kind=kind,
                        request=ModelRequest(tuple(messages), temperature=temperature,
                                             max_tokens=max_tokens,
                                             answer_format="json" if tool else "text"),
                        prompt_chars=chars + message_chars, request_hash=request_hash(body),
                        answer_tool=tool)

    @staticmethod
    def _system_chars(system: Any) -> int:
        if system is None:
            return 0
        if isinstance(system, str):
            return len(system)
        if isinstance(system, list) and all(isinstance(b, dict) and b.get("type") == "text"
                                            and isinstance(b.get("text"), str) for b in system):
            return sum(len(b["text"]) for b in system)
        raise HttpError(400, "system: must be a string or a list of text blocks", param="system")

    @staticmethod
    def _tool_result_text(block: dict[str, Any], where: str) -> str:
        content = block.get("content")
        if content is None or isinstance(content, str):
            return content or ""
        if isinstance(content, list) and all(isinstance(b, dict) for b in content):
            return "\n".join(b["text"] for b in content
                             if b.get("type") == "text" and isinstance(b.get("text"), str))
        raise HttpError(400, f"{where}.content: must be a string or a list of blocks",
                        param=where)

    @staticmethod
    def _messages(raw: Any) -> tuple[list[Message], int]:
        if not isinstance(raw, list) or not raw:
            raise HttpError(400, "messages: must be a non-empty list", param="messages")
        out: list[Message] = []
        chars = 0
        open_calls: list[str] = []  # tool_use ids of the previous assistant turn
        for i, m in enumerate(raw):
            where = f"messages.{i}"
            if not isinstance(m, dict):
                raise HttpError(400, f"{where}: must be an object", param=where)
            role = m.get("role")
            if role not in ("user", "assistant"):
                raise HttpError(400, f"{where}.role: must be user or assistant, not {role!r}",
                                param=f"{where}.role")
            content = m.get("content")
            texts: list[str] = []
            images: list[ImagePart] = []
            calls: list[str] = []
            answered: list[str] = []
            if isinstance(content, str):
                texts.append(content)
            elif isinstance(content, list):
                for j, block in enumerate(content):
                    bwhere = f"{where}.content.{j}"
                    btype = block.get("type") if isinstance(block, dict) else None
                    if btype == "text":
                        if not isinstance(block.get("text"), str):
                            raise HttpError(400, f"{bwhere}.text: must be a string", param=bwhere)
                        texts.append(block["text"])
                    elif btype == "image":
                        if role != "user":
                            raise HttpError(400, f"{bwhere}: images are only allowed in user "
                                            "messages", param=bwhere)
                        images.append(AnthropicMessages._image(block.get("source"), bwhere))
                    elif btype == "tool_use" and role == "assistant":
                        if not isinstance(block.get("id"), str) \
                                or not isinstance(block.get("input"), dict):
                            raise HttpError(400, f"{bwhere}: a tool_use block needs an id and "
                                            "an object input", param=bwhere)
                        calls.append(block["id"])
                        texts.append(json.dumps(block["input"]))
                    elif btype == "tool_result" and role == "user":
                        if len(answered) != j:
                            raise HttpError(400, f"{bwhere}: tool_result blocks must come "
                                            "first in the user message", param=bwhere)
                        answered.append(str(block.get("tool_use_id")))
                        texts.append(AnthropicMessages._tool_result_text(block, bwhere))
                    else:
                        raise HttpError(400, f"{bwhere}.type: must be text, image, tool_use (in "
                                        f"assistant turns) or tool_result (in user turns), not "
                                        f"{btype!r}", param=bwhere)
            else:
                raise HttpError(400, f"{where}.content: must be a string or a list of blocks",
                                param=f"{where}.content")
            if role == "user":
                unexpected = [a for a in answered if a not in open_calls]
                if unexpected:
                    raise HttpError(400, f"{where}: unexpected `tool_use_id` found in "
                                    f"`tool_result` blocks: {unexpected[0]}. Each `tool_result` "
                                    "block must have a corresponding `tool_use` block in the "
                                    "previous message.", param=where)
                open_calls = [c for c in open_calls if c not in answered]
            if open_calls:
                raise HttpError(400, f"{where}: `tool_use` ids were found without "
                                f"`tool_result` blocks immediately after: {open_calls[0]}. Each "
                                "`tool_use` block must have a corresponding `tool_result` block "
                                "in the next message.", param=where)
            open_calls = calls if role == "assistant" else []
            text = "\n".join(texts)
            chars += len(text)
            out.append(Message(role=role, text=text, images=tuple(images),
                               call_id=calls[0] if calls else None))
        if not any(m.role == "user" for m in out):
            raise HttpError(400, "messages: holds no user message", param="messages")
        return out, chars

    @staticmethod
    def _image(source: Any, where: str) -> ImagePart:
        if not isinstance(source, dict) or source.get("type") != "base64":
            raise HttpError(400, f"{where}.source: only base64 sources are supported (the server "
                            "has no network)", param=where)
        if source.get("media_type") != "image/png":
            raise HttpError(400, f"{where}.source.media_type: only image/png is supported, not "
                            f"{source.get('media_type')!r}", param=where)
        return decode_png_base64(source.get("data"), f"{where}.source.data")

    @staticmethod
    def _message(call: ChatCall, content: list[dict[str, Any]], completion_chars: int,
                 stop_reason: str = "end_turn") -> dict[str, Any]:
        return {
            "id": f"msg_{call.request_hash[:24]}",
            "type": "message",
            "role": "assistant",
            "model": call.model,
            "content": content,
            "stop_reason": stop_reason,
            "stop_sequence": None,
            "usage": {"input_tokens": tokens(call.prompt_chars),
                      "output_tokens": tokens(completion_chars)},
        }

    def reply_body(self, call: ChatCall, reply: ModelReply) -> dict[str, Any]:
        return self._message(call, [{"type": "text", "text": reply.text}], len(reply.text))

    def reply_bytes(self, call: ChatCall, reply: ModelReply) -> bytes:
        """A forced tool call answers with a `tool_use` block whose input is the answer's JSON
        as the baseline wrote it; a reply that is not JSON goes out as text, as a model that
        ignored the tool would answer."""
        if call.answer_tool is None:
            return super().reply_bytes(call, reply)
        try:
            json.loads(reply.text, parse_constant=_not_json)
            raw = reply.text.encode("utf-8")
        except ValueError:
            return super().reply_bytes(call, reply)
        block = {"type": "tool_use", "id": f"toolu_{call.request_hash[:24]}",
                 "name": call.answer_tool, "input": _RAW_INPUT}
        body = dumps(self._message(call, [block], len(reply.text), "tool_use"))
        return body.replace(json.dumps(_RAW_INPUT).encode("ascii"), raw, 1)

    def empty_body(self, call: ChatCall) -> dict[str, Any]:
        return self._message(call, [], 0)

    def error_body(self, error: HttpError) -> dict[str, Any]:
        etype = error.type if error.type in self.ERROR_TYPES.values() else \
            self.ERROR_TYPES.get(error.status, "api_error" if error.status >= 500
                                 else "invalid_request_error")
        return {"type": "error", "error": {"type": etype, "message": error.message}}

    def rate_limit_error(self, retry_after: int) -> HttpError:
        return HttpError(429, f"Number of requests has exceeded your rate limit (injected fault); "
                         f"retry after {retry_after} s.", type="rate_limit_error",
                         headers=[("Retry-After", str(retry_after))])

    def server_error(self) -> HttpError:
        return HttpError(500, "Internal server error (injected fault).", type="api_error")


ANTHROPIC = AnthropicMessages()
