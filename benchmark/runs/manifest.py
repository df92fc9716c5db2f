"""The run manifest: what produced a run (versions, commit, hashes), recorded in run.json."""

from __future__ import annotations

import datetime as dt
import functools
import hashlib
import os
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

from benchmark import BENCHMARK_VERSION, __version__
from benchmark.problems.io import dump_problem
from benchmark.problems.model import Problem
from benchmark.problems.suites import suite_hash
from benchmark.prompts.json_answer import schema_sha256
from benchmark.prompts.render import template_hash

# Packages whose version can change a verdict, a prompt, an image or a recorded request.
TRACKED_PACKAGES = ("z3-solver", "numpy", "jinja2", "pillow", "click", "rich", "matplotlib",
                    "openai", "httpx2", "httpx", "vcrpy", "anthropic", "google-genai")
# Packages whose version can change any run's requests, verdicts or images: the HTTP transport
# every SDK uses, the recorder, the prompt templates' engine, the image rasteriser and the two
# checker engines. Replay insists on them for every recorded run.
SHARED_REQUEST_PACKAGES = ("httpx2", "vcrpy", "jinja2", "pillow", "z3-solver", "numpy")
# The provider SDK a run went through: only its own SDK can change its requests, so an
# OpenAI-protocol run never asks for anthropic or google-genai.
PROVIDER_SDK_PACKAGES = {"openai": "openai", "anthropic": "anthropic", "gemini": "google-genai"}


def request_affecting(provider: str) -> tuple[str, ...]:
    """The packages whose installed version must equal the recorded one to replay a run of
    `provider` (`openai`, `anthropic` or `gemini`): its SDK first, then the shared ones."""
    sdk = PROVIDER_SDK_PACKAGES.get(provider)
    return ((sdk,) if sdk else ()) + SHARED_REQUEST_PACKAGES


def package_versions() -> dict[str, str | None]:
    """The installed version of each tracked package (None when it is not installed)."""
    return dict(_installed_versions())


@functools.cache
def _installed_versions() -> tuple[tuple[str, str | None], ...]:
    # Read once a process: each lookup scans the installed distributions' metadata, and a
    # site build asks once per run (what is installed does not change under a command).
    out: list[tuple[str, str | None]] = []
    for name in TRACKED_PACKAGES:
        try:
            out.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            out.append((name, None))
    return tuple(out)


def git_commit() -> tuple[str | None, bool | None]:
    """The hintbench checkout's commit and whether it has uncommitted changes (None if no git)."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True, timeout=10).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--",
                                 "benchmark"], check=True, capture_output=True, text=True,
                                timeout=10).stdout
        return commit, bool(status.strip())
    except (OSError, subprocess.SubprocessError):
        return None, None


def run_date() -> str:
    """Today's UTC date, or the date of SOURCE_DATE_EPOCH when set (for reproducible builds)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    when = (dt.datetime.fromtimestamp(int(epoch), dt.UTC) if epoch and epoch.isdigit()
            else dt.datetime.now(dt.UTC))
    return when.date().isoformat()


def problems_hash(problems: list[Problem]) -> str:
    """sha256 over the canonical files of exactly the problems a run uses, in run order."""
    h = hashlib.sha256()
    for p in problems:
        h.update(dump_problem(p).encode())
    return h.hexdigest()


def build_manifest(problems: list[Problem], suites: tuple[str, ...],
                   answer_format: str = "text") -> dict[str, Any]:
    """What produced a run. `template_hash` is the hash of the run's answer format's template
    set; a json run also records the sha256 of the answer schema its requests carry, and a run
    with a disc robot's problems the hash of the format's disc variant (`disc_template_hash`)."""
    commit, dirty = git_commit()
    manifest = {
        "hintbench_version": __version__,
        "benchmark_version": BENCHMARK_VERSION,
        "git_commit": commit,
        "git_dirty": dirty,
        "python": platform.python_version(),
        "platform": f"{sys.platform}-{platform.machine()}",
        "packages": package_versions(),
        "suites": {s: suite_hash(s) for s in suites},
        "problems_hash": problems_hash(problems),
        "template_hash": template_hash(answer_format),
        "date": run_date(),
    }
    if answer_format != "text":
        manifest["answer_format"] = answer_format
        manifest["answer_schema_sha256"] = schema_sha256()
    if any(p.radius for p in problems):  # only then: a point robot's manifest is unchanged
        manifest["disc_template_hash"] = template_hash(answer_format, disc=True)
    return manifest
