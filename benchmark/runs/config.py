"""The run configuration: every knob of a run in one typed, JSON-serialisable object.

It is saved in every run's `run.json` and never `exec`'d. Defaults are per suite, as in the
paper: handcrafted problems get 10 trials and 20 feedback rounds; random and paper-random
problems 1 trial and 5 rounds (handcrafted-r and random-r, the disc robot's, as their point
suites). An episode makes at most `1 + max_feedback` proposals.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass, field
from typing import Any
from urllib.parse import urlsplit

from benchmark.errors import BadInputError
from benchmark.prompts.answer_formats import ANSWER_FORMATS
from benchmark.text import clip

HINT_KINDS = ("collision", "free_space", "prefix", "image")
PRESETS: dict[str, tuple[str, ...]] = {
    "none": (),  # the feedback only says the path is incorrect (plus the format hint)
    "collision": ("collision",),  # the paper's Table I
    "text": ("collision", "free_space", "prefix"),  # Table II
    "all": ("collision", "free_space", "prefix", "image"),  # Table III
}
PROTOCOLS = ("paper", "chat")
# How an OpenAI-compatible server is asked for a JSON answer: OpenAI's `response_format`
# {"type": "json_schema", ...} or llama-cpp-python's {"type": "json_object", "schema": ...}.
# Anthropic and Gemini have one native form each, so a dialect applies to `openai:` only.
STRUCTURED_DIALECTS = ("openai", "llama-cpp")
SUITE_DEFAULTS = {  # suite -> (trials, max_feedback), from the paper
    "handcrafted": (10, 20),
    "random": (1, 5),
    "paper-random": (1, 5),
    # The disc robot's suites (issue 31) take their point suites' budgets.
    "handcrafted-r": (10, 20),
    "random-r": (1, 5),
}
OTHER_DEFAULTS = (1, 5)  # problems given as files


def parse_hints(text: str) -> tuple[str, tuple[str, ...]]:
    """`--hints`: a preset name or a comma list of hint kinds -> (label, kinds in canonical order)."""
    text = text.strip()
    if text in PRESETS:
        return text, PRESETS[text]
    kinds = [k.strip() for k in text.split(",") if k.strip()]
    bad = [k for k in kinds if k not in HINT_KINDS]
    if bad or not kinds:
        raise BadInputError(
            f"--hints {text!r}: use a preset ({', '.join(PRESETS)}) or a comma list of "
            f"{', '.join(HINT_KINDS)}"
        )
    ordered = tuple(k for k in HINT_KINDS if k in kinds)
    for name, preset in PRESETS.items():
        if preset == ordered:
            return name, ordered
    return ",".join(ordered), ordered


MAX_TOKENS_LIMIT = 1_000_000
# The temperature range each provider's own API documents, applied where the request goes to
# that provider's API: Anthropic's Messages API takes 0-1, OpenAI's and Gemini's 0-2. An
# OpenAI-compatible server elsewhere (--base-url) may accept more, so only hintbench's own rule
# (finite and >= 0) applies to it.
PROVIDER_TEMPERATURE_MAX = {"anthropic": 1.0, "gemini": 2.0, "openai": 2.0}


def check_sampling(model: str, temperature: Any, max_tokens: Any, base_url: str | None) -> None:
    """Refuse sampling settings no provider can take, before anything is sent or written."""
    if temperature is not None:
        if isinstance(temperature, bool) or not isinstance(temperature, int | float) \
                or not math.isfinite(temperature) or temperature < 0:
            raise BadInputError(f"--temperature {clip(temperature)}: give a finite number >= 0 "
                                "(e.g. 0 or 0.7), or leave it out for the provider's default")
        provider = model.partition(":")[0]
        top = PROVIDER_TEMPERATURE_MAX.get(provider)
        official = provider != "openai" or base_url is None \
            or urlsplit(base_url).hostname == "api.openai.com"
        if top is not None and temperature > top and official:
            raise BadInputError(f"--temperature {temperature:g}: the {provider} API takes 0 to "
                                f"{top:g}")
    if max_tokens is not None:
        if isinstance(max_tokens, bool) or not isinstance(max_tokens, int) \
                or not 1 <= max_tokens <= MAX_TOKENS_LIMIT:
            raise BadInputError(f"--max-tokens {clip(max_tokens)}: give a whole number from 1 to "
                                f"{MAX_TOKENS_LIMIT:,}, or leave it out for the provider's default")


def check_base_url(url: Any) -> None:
    """A base URL is http(s)://host[:port][/path], with no credentials, query or fragment
    (they would be sent with every request, and could carry a secret into a cassette)."""
    try:
        parts = urlsplit(url) if isinstance(url, str) else None
        if parts is not None:
            parts.port  # noqa: B018 - reading the port is what validates it
    except ValueError:
        parts = None
    shown = clip(url, quote=True)
    if parts is None or parts.scheme not in ("http", "https") or not parts.hostname \
            or any(c.isspace() for c in url):
        raise BadInputError(f"--base-url {shown} is not a URL: give http(s)://HOST[:PORT][/PATH], "
                            "e.g. http://127.0.0.1:8765/v1")
    if parts.username is not None or parts.password is not None:
        raise BadInputError(f"--base-url {shown}: put no credentials in the URL; keys come from "
                            "the environment")
    if parts.query or parts.fragment or url.endswith(("?", "#")):
        raise BadInputError(f"--base-url {shown}: a base URL has no query or fragment")


def _is_dataset_ref(ref: Any) -> bool:
    return (isinstance(ref, dict) and set(ref) == {"dataset", "sha256"}
            and isinstance(ref["dataset"], str) and bool(ref["dataset"])
            and isinstance(ref["sha256"], str) and len(ref["sha256"]) == 64
            and all(c in "0123456789abcdef" for c in ref["sha256"]))


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a run's prompts, hints and scores (model settings included)."""

    model: str = "baseline:greedy"  # PROVIDER:MODEL
    suites: tuple[str, ...] = ()
    problems: tuple[str, ...] = ()  # ids or problem files, in addition to the suites
    trials: int | None = None  # None: the per-suite default
    max_feedback: int | None = None  # None: the per-suite default
    hints: tuple[str, ...] = PRESETS["collision"]
    preset: str = "collision"
    free_space_slices: int = 3
    protocol: str = "paper"
    engine: str = "exact"
    workspace_check: bool = True
    temperature: float | None = None  # sent only when set; the paper left provider defaults
    max_tokens: int | None = None
    seed: int | None = None
    base_url: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    # `record --fine-tuned-on DIR`: {"dataset": name, "sha256": sha256 of DIR/dataset.json}.
    # Optional and left out of to_json() when unset, so older run.json files load unchanged.
    fine_tuned_on: dict[str, str] | None = None
    # `--answer-format json` (and, for openai:, `--structured-dialect`); both left out of
    # to_json() at their defaults, so text runs' run.json files are what they always were.
    answer_format: str = "text"
    structured_dialect: str | None = None

    def __post_init__(self) -> None:
        if self.protocol not in PROTOCOLS:
            raise BadInputError(f"--protocol must be one of {', '.join(PROTOCOLS)}")
        if self.engine not in ("exact", "z3"):
            raise BadInputError("--engine must be exact or z3")
        if not 1 <= self.free_space_slices <= 50:
            raise BadInputError("--free-space-slices must be between 1 and 50")
        if self.trials is not None and not 1 <= self.trials <= 1000:
            raise BadInputError("--trials must be between 1 and 1000")
        if self.max_feedback is not None and not 0 <= self.max_feedback <= 100:
            raise BadInputError("--max-feedback must be between 0 and 100")
        if self.fine_tuned_on is not None and not _is_dataset_ref(self.fine_tuned_on):
            raise BadInputError("fine_tuned_on must be {\"dataset\": NAME, \"sha256\": HEX} "
                                "(from `record --fine-tuned-on DIR`)")
        if ":" not in self.model:
            raise BadInputError(f"--model {clip(self.model, quote=True)}: models are named "
                                "PROVIDER:MODEL, e.g. baseline:greedy or openai:gpt-4o-2024-08-06")
        self._check_answer_format()
        check_sampling(self.model, self.temperature, self.max_tokens, self.base_url)
        if self.base_url is not None:
            check_base_url(self.base_url)

    def _check_answer_format(self) -> None:
        if self.answer_format not in ANSWER_FORMATS:
            raise BadInputError(f"--answer-format {clip(self.answer_format, quote=True)}: choose "
                                f"{' or '.join(ANSWER_FORMATS)}")
        dialect = self.structured_dialect
        if dialect is None:
            if self.answer_format == "json" and self.model.startswith("openai:"):
                # Recorded explicitly, so the track names the request form the run used.
                object.__setattr__(self, "structured_dialect", "openai")
            return
        if dialect not in STRUCTURED_DIALECTS:
            raise BadInputError(f"--structured-dialect {clip(dialect, quote=True)}: choose "
                                f"{' or '.join(STRUCTURED_DIALECTS)}")
        if self.answer_format != "json" or not self.model.startswith("openai:"):
            raise BadInputError("--structured-dialect applies only to --answer-format json with "
                                "an openai:MODEL (an OpenAI-compatible server)")

    def trials_for(self, suite: str) -> int:
        return self.trials if self.trials is not None else SUITE_DEFAULTS.get(suite, OTHER_DEFAULTS)[0]

    def max_feedback_for(self, suite: str) -> int:
        if self.max_feedback is not None:
            return self.max_feedback
        return SUITE_DEFAULTS.get(suite, OTHER_DEFAULTS)[1]

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["suites"] = list(self.suites)
        d["problems"] = list(self.problems)
        d["hints"] = list(self.hints)
        if self.fine_tuned_on is None:
            del d["fine_tuned_on"]
        if self.answer_format == "text":
            del d["answer_format"]
        if self.structured_dialect is None:
            del d["structured_dialect"]
        return d

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunConfig:
        d = dict(data)
        for key in ("suites", "problems", "hints"):
            d[key] = tuple(d.get(key) or ())
        known = set(cls.__dataclass_fields__)
        unknown = set(d) - known
        if unknown:
            raise BadInputError(f"run config has unknown field(s): {', '.join(sorted(unknown))}")
        return cls(**d)

    def episode_seed(self, problem_id: str, trial: int) -> int | None:
        """With --seed S, each episode's seed is a hash of (S, problem id, trial)."""
        if self.seed is None:
            return None
        digest = hashlib.sha256(f"{self.seed}:{problem_id}:{trial}".encode()).digest()
        return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


# Which flag sets each field of RunConfig (`hints` and `preset` are both `--hints`).
CONFIG_FLAGS = {"model": "--model", "suites": "--suite", "problems": "--problem",
                "trials": "--trials", "max_feedback": "--max-feedback", "hints": "--hints",
                "preset": "--hints", "free_space_slices": "--free-space-slices",
                "protocol": "--protocol", "engine": "--engine",
                "workspace_check": "--no-workspace", "temperature": "--temperature",
                "max_tokens": "--max-tokens", "seed": "--seed", "base_url": "--base-url",
                "extra": "extra settings", "fine_tuned_on": "--fine-tuned-on",
                "answer_format": "--answer-format", "structured_dialect": "--structured-dialect"}


def _shown(key: str, config: RunConfig) -> str:
    value = getattr(config, key)
    if key in ("hints", "preset"):
        return config.preset
    if key == "workspace_check":
        return "the workspace checked" if value else "--no-workspace"
    if key in ("trials", "max_feedback") and value is None:
        return "the per-suite default"
    if key == "fine_tuned_on" and value:
        return f"{value['dataset']} (sha256 {value['sha256'][:12]})"
    if value is None:
        return "not set"
    if isinstance(value, tuple):
        return ", ".join(value) if value else "none"
    return clip(value)


def config_differences(recorded: RunConfig, requested: RunConfig) -> list[str]:
    """One line per setting that differs, `--flag: recorded X, requested Y`, in the order of
    RunConfig's fields (for a refused `--resume`)."""
    out: list[str] = []
    seen: set[str] = set()
    for key in RunConfig.__dataclass_fields__:
        if getattr(recorded, key) == getattr(requested, key):
            continue
        flag = CONFIG_FLAGS.get(key, key)
        if flag in seen:
            continue
        seen.add(flag)
        out.append(f"{flag}: recorded {_shown(key, recorded)}, requested {_shown(key, requested)}")
    return out
