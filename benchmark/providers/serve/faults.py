"""Fault injection for the baseline server, for testing retry logic.

Each chat request that would otherwise succeed (status 200) draws from one seeded
`random.Random` per server, under a lock; with probability `rate` it gets one fault, chosen
uniformly among the enabled kinds (`FAULT_KINDS`): ``429`` (with ``Retry-After``; Gemini's body
also carries a ``RetryInfo``), ``500``, ``slow`` (sleep, then answer normally), ``truncated``
(status 200, the body cut in half) and ``empty`` (status 200 with nothing to read: OpenAI
``choices: []``, Anthropic ``content: []``, Gemini no ``candidates``), and, only when named,
``400`` (a bad request: not retried). With `max_faults` the server stops injecting after that
many faults (so a test can make the first episode fail and the rest succeed). Requests that
fail anyway (4xx, or a baseline error) never draw, so the fault sequence depends only on the
order of well-formed requests.
"""

from __future__ import annotations

import random
import threading
from dataclasses import dataclass
from typing import Any

from benchmark.errors import BadInputError

# Retryable faults; "all" means these. A 400 (not retried: the episode ends `error`) is only
# injected when named.
RETRYABLE_FAULT_KINDS: tuple[str, ...] = ("429", "500", "slow", "truncated", "empty")
FAULT_KINDS: tuple[str, ...] = (*RETRYABLE_FAULT_KINDS, "400")


@dataclass(frozen=True)
class FaultConfig:
    """How often and which faults to inject (see the module docstring)."""

    rate: float = 0.0
    seed: int = 0
    kinds: tuple[str, ...] = RETRYABLE_FAULT_KINDS
    retry_after_cap: int = 1  # seconds; the Retry-After value of a 429
    slow_s: float = 3.0
    max_faults: int | None = None  # stop injecting after this many faults (None: never stop)

    def __post_init__(self) -> None:
        if not (isinstance(self.rate, int | float) and 0.0 <= self.rate <= 1.0):
            raise BadInputError(f"the fault rate must be between 0 and 1, not {self.rate!r}")
        if not self.kinds:
            raise BadInputError(f"no fault kinds enabled; choose from {', '.join(FAULT_KINDS)}")
        bad = [k for k in self.kinds if k not in FAULT_KINDS]
        if bad:
            raise BadInputError(f"unknown fault kind {bad[0]!r}; choose from {', '.join(FAULT_KINDS)}")
        if len(set(self.kinds)) != len(self.kinds):
            raise BadInputError("a fault kind is listed twice")
        if self.retry_after_cap < 0:
            raise BadInputError("--retry-after-cap must be >= 0")
        if self.slow_s < 0:
            raise BadInputError("--slow-s must be >= 0")
        if self.max_faults is not None and self.max_faults < 0:
            raise BadInputError("--max-faults must be >= 0")

    @staticmethod
    def parse_kinds(text: str) -> tuple[str, ...]:
        """`"429,slow"` -> ("429", "slow"); "all" or "" -> every retryable kind."""
        items = tuple(k.strip() for k in text.split(",") if k.strip())
        if not items or items == ("all",):
            return RETRYABLE_FAULT_KINDS
        return items


class FaultInjector:
    """The per-server fault source: one seeded PRNG and the counters, behind a lock."""

    def __init__(self, config: FaultConfig | None) -> None:
        self.config = config or FaultConfig()
        self._rng = random.Random(self.config.seed)
        self._lock = threading.Lock()
        self.requests = 0  # every HTTP request
        self.chat_requests = 0  # every request to a chat route
        self.draws = 0  # chat requests that would have succeeded, so drew for a fault
        self.counts = {k: 0 for k in FAULT_KINDS}
        self.sequence: list[str | None] = []

    def count_request(self) -> None:
        with self._lock:
            self.requests += 1

    def count_chat_request(self) -> None:
        with self._lock:
            self.chat_requests += 1

    def draw(self) -> str | None:
        """The fault for the next eligible chat request (None: answer normally)."""
        with self._lock:
            self.draws += 1
            kind: str | None = None
            spent = self.config.max_faults is not None \
                and sum(self.counts.values()) >= self.config.max_faults
            if self.config.rate > 0 and not spent and self._rng.random() < self.config.rate:
                kind = self._rng.choice(self.config.kinds)
                self.counts[kind] += 1
            self.sequence.append(kind)
            return kind

    def stats(self) -> dict[str, Any]:
        with self._lock:
            return {"requests": self.requests, "chat_requests": self.chat_requests,
                    "draws": self.draws, "faults": dict(self.counts),
                    "sequence": list(self.sequence)}
