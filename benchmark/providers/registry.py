"""Which class serves a `PROVIDER:MODEL` name, and which extra a provider needs installed."""

from __future__ import annotations

from typing import Any

from benchmark.errors import BadInputError

# provider -> (module, class, pip extra that installs its SDK or None for core deps)
HTTP_PROVIDERS: dict[str, tuple[str, str, str | None]] = {
    "openai": ("benchmark.providers.openai_provider", "OpenAIModel", None),
    "anthropic": ("benchmark.providers.anthropic_provider", "AnthropicModel", "anthropic"),
    "gemini": ("benchmark.providers.gemini_provider", "GeminiModel", "gemini"),
}
SDK_MODULES = {"anthropic": "anthropic", "gemini": "google.genai"}
SDK_IMPORTS = {"openai": "openai", **SDK_MODULES}  # the module each provider's SDK is


def split_name(name: str) -> tuple[str, str]:
    provider, sep, model = name.partition(":")
    if not sep or not model:
        raise BadInputError(f"model {name!r}: models are named PROVIDER:MODEL")
    return provider, model


def require_sdk(provider: str) -> None:
    """Raise a BadInputError naming the extra to install when a provider's SDK is missing."""
    import importlib

    module = SDK_MODULES.get(provider)
    if module is None:
        return
    try:
        importlib.import_module(module)
    except ImportError:
        extra = HTTP_PROVIDERS[provider][2]
        raise BadInputError(
            f"the {provider} provider needs its SDK: pip install -c constraints.txt "
            f"'hintbench[{extra}]' (or 'hintbench[all]')"
        ) from None


def make_http_model(name: str, **kwargs: Any) -> Any:
    """An HTTP model (`openai:`, `anthropic:`, `gemini:`) with hintbench's retry machinery."""
    import importlib

    provider, model = split_name(name)
    if provider not in HTTP_PROVIDERS:
        raise BadInputError(
            f"cannot use {name!r} over HTTP: choose openai:MODEL, anthropic:MODEL or "
            "gemini:MODEL (with --base-url for a local server or `hintbench serve-baseline`)"
        )
    require_sdk(provider)
    module, cls, _ = HTTP_PROVIDERS[provider]
    return getattr(importlib.import_module(module), cls)(model, **kwargs)


def make_model(name: str, base_url: str | None = None, *, key_env: str | None = None) -> Any:
    """Any model: `baseline:*` in-process, or an HTTP provider (its key from `key_env` when
    given, see `http_model.resolve_api_key`)."""
    provider, model = split_name(name)
    if provider == "baseline":
        # Deferred for start-up cost: a recording or a replay never loads the baselines.
        from benchmark.providers.baselines import BaselineModel

        return BaselineModel(model)
    if provider in HTTP_PROVIDERS:
        return make_http_model(name, base_url=base_url, key_env=key_env)
    raise BadInputError(
        f"unknown provider {provider!r}; use baseline:straight|greedy|oracle|random, "
        "openai:MODEL, anthropic:MODEL or gemini:MODEL"
    )
