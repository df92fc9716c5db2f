"""Refusing to replay where an installed package could change a recorded request."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from benchmark import BENCHMARK_VERSION, __version__
from benchmark.errors import ReplayMismatch
from benchmark.prompts.answer_formats import ANSWER_FORMATS
from benchmark.prompts.json_answer import schema_sha256
from benchmark.prompts.render import template_hash
from benchmark.providers.registry import HTTP_PROVIDERS, split_name
from benchmark.runs.manifest import package_versions, request_affecting
from benchmark.text import clip, safe_text

# A version string as packaging writes it; anything else in a submitted manifest is refused
# rather than echoed into a `pip install` line.
_VERSION_TEXT = re.compile(r"^[0-9][0-9A-Za-z.+!_-]{0,63}$")


def check_versions(doc: dict[str, Any], where: Path) -> None:
    """Refuse (exit 1) to replay where the installed versions could change a request.

    Compared: `benchmark_version`, the template hash of the run's answer format (and a json
    run's answer-schema hash), and the packages of
    `manifest.request_affecting` for the run's provider (its SDK plus the shared ones). A
    package that is not installed is reported as missing, with the extra that brings it.
    """
    m = doc["manifest"]
    answer_format = doc["config"].get("answer_format", "text")
    if answer_format not in ANSWER_FORMATS:
        raise ReplayMismatch(f"{safe_text(where.name)}: config.answer_format "
                             f"{clip(answer_format)} is not one of {', '.join(ANSWER_FORMATS)}")
    if answer_format == "json" and m.get("answer_schema_sha256") != schema_sha256():
        raise ReplayMismatch(f"{safe_text(where.name)}: recorded with another JSON answer schema "
                             f"(sha256 {clip(m.get('answer_schema_sha256'))}); install the "
                             "hintbench that recorded it, or re-record the run")
    disc_hash = m.get("disc_template_hash")
    if m.get("benchmark_version") != BENCHMARK_VERSION \
            or m.get("template_hash") != template_hash(answer_format) \
            or (disc_hash is not None and disc_hash != template_hash(answer_format, disc=True)):
        raise ReplayMismatch(
            f"{safe_text(where.name)}: recorded with benchmark_version {clip(m.get('benchmark_version'))} "
            f"(hintbench {clip(m.get('hintbench_version'))}, commit {clip(m.get('git_commit'))}); "
            f"this is benchmark_version {BENCHMARK_VERSION} (hintbench {__version__}) with other "
            "prompt templates: install the hintbench that recorded it, or re-record the run"
        )
    provider = split_name(doc["config"]["model"])[0]
    names = request_affecting(provider)
    recorded = m.get("packages")
    if not isinstance(recorded, dict):
        raise ReplayMismatch(f"{safe_text(where.name)}: manifest.packages must be an object of versions")
    absent = [name for name in names if name not in recorded]
    if absent:
        raise ReplayMismatch(f"{safe_text(where.name)}: the manifest does not record the version of "
                             f"{', '.join(absent)}")
    for name in names:
        value = recorded[name]
        if value is not None and not (isinstance(value, str) and _VERSION_TEXT.match(value)):
            raise ReplayMismatch(f"{safe_text(where.name)}: manifest.packages.{name} is not a version "
                                 f"({clip(value)})")
    installed = package_versions()
    missing = [name for name in names if recorded[name] and installed.get(name) is None]
    if missing:
        extra = HTTP_PROVIDERS.get(provider, ("", "", None))[2]
        how = (f"pip install -c constraints.txt 'hintbench[{extra}]'"
               if extra and missing == [request_affecting(provider)[0]]
               else "pip install " + " ".join(f"{n}=={recorded[n]}" for n in missing))
        verb = "is" if len(missing) == 1 else "are"
        raise ReplayMismatch(
            f"{safe_text(where.name)}: {', '.join(missing)} {verb} not installed, and this "
            f"{provider} run was recorded with "
            f"{', '.join(f'{n} {recorded[n]}' for n in missing)}: {how}")
    wrong = [f"{name}=={recorded[name]}" for name in names
             if recorded[name] and recorded[name] != installed.get(name)]
    if wrong:
        raise ReplayMismatch(
            f"{safe_text(where.name)}: recorded with other versions of packages that can change "
            f"its requests: pip install {' '.join(wrong)}"
        )

