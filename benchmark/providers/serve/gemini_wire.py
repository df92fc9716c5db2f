"""The baseline server's Gemini wire protocol: `POST /v1beta/models/{model}:generateContent`
(also under /v1; base URL: the server root).

`contents` of `{"text"}` and `inlineData`/`inline_data` parts (standard or URL-safe base64),
`generationConfig` in camelCase or snake_case; replies with `candidates`, `usageMetadata`,
`modelVersion` and `responseId`; errors `{"error": {"code", "message", "status"}}`; the key
header and a `?key=` parameter are ignored. A JSON answer is asked for with
`generationConfig.responseMimeType` `application/json` (with `responseJsonSchema` or
`responseSchema`, which must be objects); the reply's text part is then the JSON alone.
"""

from __future__ import annotations

from typing import Any

from benchmark.providers.base import ImagePart, Message, ModelReply, ModelRequest
from benchmark.providers.serve.wire import (
    MODEL_IDS,
    ChatCall,
    ChatProtocol,
    HttpError,
    RequestContext,
    decode_png_base64,
    json_object,
    optional_number,
    request_hash,
    resolve_model,
    tokens,
)

MIME_TYPES = ("text/plain", "application/json")


class GeminiGenerateContent(ChatProtocol):
    """`POST /v1beta/models/{model}:generateContent` (also under /v1); key header/param ignored."""

    name = "gemini"
    STATUS = {400: "INVALID_ARGUMENT", 401: "UNAUTHENTICATED", 403: "PERMISSION_DENIED",
              404: "NOT_FOUND", 405: "NOT_FOUND", 409: "ABORTED", 411: "INVALID_ARGUMENT",
              413: "INVALID_ARGUMENT", 429: "RESOURCE_EXHAUSTED", 500: "INTERNAL",
              501: "UNIMPLEMENTED", 503: "UNAVAILABLE", 504: "DEADLINE_EXCEEDED"}
    FIELDS = frozenset({"contents", "systemInstruction", "system_instruction", "generationConfig",
                        "generation_config", "safetySettings", "safety_settings", "tools",
                        "toolConfig", "tool_config", "cachedContent", "cached_content"})

    @staticmethod
    def _get(d: dict[str, Any], camel: str, snake: str) -> Any:
        """A field under either of its JSON names (the API takes both)."""
        return d[camel] if camel in d else d.get(snake)

    def parse(self, ctx: RequestContext) -> ChatCall:
        model = ctx.params["model"]
        kind = resolve_model(model, ctx.aliases)
        if kind is None:
            raise HttpError(404, f"models/{model} is not found for API version "
                            f"{ctx.params.get('version', 'v1beta')}, or is not supported for "
                            f"generateContent; this server offers {', '.join(MODEL_IDS)}.")
        body = json_object(ctx.body)
        extra = sorted(set(body) - self.FIELDS)
        if extra:
            raise HttpError(400, f'Invalid JSON payload received. Unknown name "{extra[0]}": '
                            "Cannot find field.")
        config = self._get(body, "generationConfig", "generation_config") or {}
        if not isinstance(config, dict):
            raise HttpError(400, "generationConfig must be an object")
        named = {"temperature": config.get("temperature"),
                 "max_tokens": self._get(config, "maxOutputTokens", "max_output_tokens"),
                 "seed": config.get("seed"),
                 "candidates": self._get(config, "candidateCount", "candidate_count")}
        temperature = optional_number(named, "temperature", integer=False, lo=0, hi=2)
        max_tokens = optional_number(named, "max_tokens", integer=True, lo=1)
        seed = optional_number(named, "seed", integer=True)
        fmt = self._answer_format(config)
        if named["candidates"] not in (None, 1):
            raise HttpError(400, "only candidateCount = 1 is supported")
        chars = 0
        system = self._get(body, "systemInstruction", "system_instruction")
        if system is not None:
            chars += len(self._content(system, "systemInstruction", system=True).text)
        messages = self._contents(body.get("contents"))
        chars += sum(len(m.text) for m in messages)
        return ChatCall(model=model, kind=kind,
                        request=ModelRequest(tuple(messages), temperature=temperature,
                                             max_tokens=max_tokens, seed=seed,
                                             answer_format=fmt),
                        prompt_chars=chars,
                        request_hash=request_hash({"model": model, "body": body}))

    def _answer_format(self, config: dict[str, Any]) -> str:
        mime = self._get(config, "responseMimeType", "response_mime_type")
        if mime is not None and mime not in MIME_TYPES:
            raise HttpError(400, f"responseMimeType must be one of {', '.join(MIME_TYPES)}, not "
                            f"{mime!r}")
        for camel, snake in (("responseJsonSchema", "response_json_schema"),
                             ("responseSchema", "response_schema")):
            schema = self._get(config, camel, snake)
            if schema is not None and not isinstance(schema, dict):
                raise HttpError(400, f"{camel} must be an object")
            if schema is not None and mime != "application/json":
                raise HttpError(400, f"{camel} needs responseMimeType application/json")
        return "json" if mime == "application/json" else "text"

    def _contents(self, raw: Any) -> list[Message]:
        if not isinstance(raw, list) or not raw:
            raise HttpError(400, "contents is not specified" if raw is None
                            else "contents must be a non-empty list")
        out = [self._content(c, f"contents[{i}]") for i, c in enumerate(raw)]
        if not any(m.role == "user" for m in out):
            raise HttpError(400, "contents holds no user turn")
        return out

    def _content(self, content: Any, where: str, *, system: bool = False) -> Message:
        if not isinstance(content, dict):
            raise HttpError(400, f"{where} must be an object")
        role = content.get("role") or "user"
        if role not in ("user", "model") and not system:
            raise HttpError(400, f"{where}.role must be user or model, not {role!r}")
        parts = content.get("parts")
        if not isinstance(parts, list) or not parts:
            raise HttpError(400, f"{where}.parts must be a non-empty list")
        texts: list[str] = []
        images: list[ImagePart] = []
        for j, part in enumerate(parts):
            pwhere = f"{where}.parts[{j}]"
            if not isinstance(part, dict):
                raise HttpError(400, f"{pwhere} must be an object")
            blob = self._get(part, "inlineData", "inline_data")
            if "text" in part:
                if not isinstance(part["text"], str):
                    raise HttpError(400, f"{pwhere}.text must be a string")
                texts.append(part["text"])
            elif blob is not None:
                if role != "user" or system:
                    raise HttpError(400, f"{pwhere}: images are only allowed in user turns")
                if not isinstance(blob, dict):
                    raise HttpError(400, f"{pwhere}.inlineData must be an object")
                mime = self._get(blob, "mimeType", "mime_type")
                if mime != "image/png":
                    raise HttpError(400, f"{pwhere}.inlineData: only image/png is supported, "
                                    f"not {mime!r}")
                images.append(decode_png_base64(blob.get("data"), f"{pwhere}.inlineData.data",
                                                 urlsafe=True))
            else:
                raise HttpError(400, f"{pwhere}: only text and inlineData parts are supported "
                                "(the server has no network)")
        return Message(role="assistant" if role == "model" else "user", text="\n".join(texts),
                       images=tuple(images))

    @staticmethod
    def _usage(call: ChatCall, completion_chars: int | None) -> dict[str, int]:
        prompt = tokens(call.prompt_chars)
        usage = {"promptTokenCount": prompt, "totalTokenCount": prompt}
        if completion_chars is not None:
            usage["candidatesTokenCount"] = tokens(completion_chars)
            usage["totalTokenCount"] = prompt + usage["candidatesTokenCount"]
        return usage

    def reply_body(self, call: ChatCall, reply: ModelReply) -> dict[str, Any]:
        return {"candidates": [{"content": {"role": "model", "parts": [{"text": reply.text}]},
                                "finishReason": "STOP", "index": 0}],
                "usageMetadata": self._usage(call, len(reply.text)),
                "modelVersion": call.model, "responseId": call.request_hash[:24]}

    def empty_body(self, call: ChatCall) -> dict[str, Any]:
        return {"usageMetadata": self._usage(call, None), "modelVersion": call.model,
                "responseId": call.request_hash[:24]}

    def error_body(self, error: HttpError) -> dict[str, Any]:
        status = self.STATUS.get(error.status, "INTERNAL" if error.status >= 500 else "UNKNOWN")
        body: dict[str, Any] = {"code": error.status, "message": error.message, "status": status}
        retry_after = dict(error.headers).get("Retry-After")
        if error.status == 429 and retry_after is not None:
            body["details"] = [{"@type": "type.googleapis.com/google.rpc.RetryInfo",
                                "retryDelay": f"{retry_after}s"}]
        return {"error": body}

    def rate_limit_error(self, retry_after: int) -> HttpError:
        return HttpError(429, "Resource has been exhausted (injected fault); retry after "
                         f"{retry_after} s.", headers=[("Retry-After", str(retry_after))])

    def server_error(self) -> HttpError:
        return HttpError(500, "An internal error has occurred (injected fault).")


GEMINI = GeminiGenerateContent()


