"""The model interface the loop talks to; the only impure step of an episode.

A model is named `PROVIDER:MODEL` everywhere (`baseline:greedy`, later
`openai:gpt-4o-2024-08-06`). It takes messages (text plus optional PNG images) and returns the
reply text plus usage. The loop cannot tell an in-process baseline from an HTTP provider or a
replayed cassette.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from benchmark.errors import HintbenchError


class ProviderError(HintbenchError):
    """A provider error that survived the retries; the episode ends with outcome `error`."""

    exit_code = 1


@dataclass(frozen=True)
class ImagePart:
    """A PNG attached to a message, identified by its pixel digest."""

    png: bytes = field(repr=False)
    digest: str
    width: int
    height: int


@dataclass(frozen=True)
class Message:
    role: str  # "user" or "assistant"
    text: str
    images: tuple[ImagePart, ...] = ()
    # An assistant turn that answered through a tool call (Anthropic's forced tool use under
    # --answer-format json): the call's id, which the next user turn must answer.
    call_id: str | None = None


@dataclass(frozen=True)
class ModelRequest:
    messages: tuple[Message, ...]
    temperature: float | None = None
    max_tokens: int | None = None
    seed: int | None = None
    # Not sent to providers: in-process baselines may use it (baseline:random without a seed).
    trial: int = 0
    # "json": the provider adds its native structured-output parameters (see json_answer.py);
    # `structured_dialect` picks the form an OpenAI-compatible server takes.
    answer_format: str = "text"
    structured_dialect: str | None = None


@dataclass(frozen=True)
class ModelReply:
    text: str
    usage: dict[str, int] | None = None  # {"prompt": n, "completion": m} when reported
    latency_s: float | None = None
    model_reported: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


class Model(Protocol):
    """What the loop needs from a model."""

    name: str
    accepts_images: bool

    def complete(self, request: ModelRequest) -> ModelReply:
        """Answer the conversation; raise ProviderError when it cannot."""
        ...
