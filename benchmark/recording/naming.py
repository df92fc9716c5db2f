"""The model id a recording sends: the MODEL part of an HTTP provider's `PROVIDER:MODEL`."""

from __future__ import annotations

from benchmark.errors import BadInputError
from benchmark.providers.registry import HTTP_PROVIDERS, require_sdk, split_name
from benchmark.runs.config import RunConfig


def provider_model(config: RunConfig) -> str:
    """The MODEL part of an HTTP provider's name (the id sent exactly as given)."""
    provider, model = split_name(config.model)
    if provider not in HTTP_PROVIDERS:
        raise BadInputError(
            f"cannot record {config.model!r}: recording needs an HTTP provider, e.g. "
            "openai:MODEL (with --base-url for a local server or `hintbench serve-baseline`)"
        )
    require_sdk(provider)
    return model
