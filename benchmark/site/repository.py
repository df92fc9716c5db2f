"""Where runs are submitted: the repository's address, from one place.

In order: `site build --repository URL`; the `Repository` (or `Source`) entry of
pyproject.toml's `[project.urls]`, as the installed package's metadata has it; the `origin`
remote of the git checkout this hintbench runs from. None when none of them is known: the
submit page then says how to find it instead of linking nowhere.
"""

from __future__ import annotations

import re
import subprocess
from importlib import metadata
from pathlib import Path
from urllib.parse import urlsplit

from benchmark.errors import BadInputError
from benchmark.text import clip

_URL_LABELS = ("repository", "source", "source code", "code")
_SCP_LIKE = re.compile(r"^[\w.-]+@(?P<host>[\w.-]+):(?P<path>[\w./~-]+?)(?:\.git)?/?$")


def checked_url(url: str, option: str = "--repository") -> str:
    """`url` if it is an http(s) address with no credentials; a BadInputError otherwise."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname or any(
            c.isspace() for c in url) or parts.username or parts.password:
        raise BadInputError(f"{option} {clip(url, quote=True)}: give the repository's web "
                            "address, e.g. https://github.com/OWNER/hintbench")
    return url.rstrip("/")


def web_url(remote: str) -> str | None:
    """A git remote as a web address: `git@host:owner/repo.git` and `https://host/owner/repo.git`
    become `https://host/owner/repo`; anything else (a local path) is None."""
    remote = remote.strip()
    m = _SCP_LIKE.match(remote)
    if m:
        return f"https://{m['host']}/{m['path']}"
    parts = urlsplit(remote)
    if parts.scheme in ("http", "https", "ssh", "git") and parts.hostname:
        path = parts.path.removesuffix("/").removesuffix(".git")
        return f"https://{parts.hostname}{path}"
    return None


def from_metadata() -> str | None:
    try:
        entries = metadata.metadata("hintbench").get_all("Project-URL") or []
    except metadata.PackageNotFoundError:
        return None
    for entry in entries:
        label, _, url = entry.partition(",")
        if label.strip().lower() in _URL_LABELS and url.strip():
            return url.strip().rstrip("/")
    return None


def from_git(checkout: Path | None = None) -> str | None:
    where = checkout or Path(__file__).resolve().parents[2]
    try:
        done = subprocess.run(["git", "-C", str(where), "remote", "get-url", "origin"],
                              capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return web_url(done.stdout) if done.returncode == 0 else None


def repository_url(option: str | None = None) -> str | None:
    """The submission repository's web address (see the module docstring), or None."""
    if option:
        return checked_url(option)
    return from_metadata() or from_git()
