"""The verification cache: what `hintbench verify` found, kept outside the checkout.

`verify` always re-checks a run completely, then stores here that it passed, together with the
run directory its replay wrote (transcripts). `site build` and `replay --reuse` look a run up
instead of replaying it again. An entry is keyed by everything that could change the outcome:

* the run's content hash (`sealing.run_hash`: every byte of the run folder, as it is now);
* the sha256 of the installed `benchmark/` sources (code, templates, problem data): a code
  change, not only a version bump, invalidates every entry (`__version__` is a constant);
* the installed versions of the packages that can change the run's requests.

The cache lives in `$HINTBENCH_CACHE_DIR`, else `$XDG_CACHE_HOME/hintbench`, else
`~/.cache/hintbench`: never inside a run folder or the checkout, so a submission cannot supply
an entry (a file in a submission, `verification.json` included, is a receipt at most). Only
passes are stored; a failed run is verified again next time.

A site build also keeps here the passing re-checks of transcribed runs (`recheck_key`: their
content hash and the sources hash), so a warm build does not re-check them again (~0.2 s).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import benchmark
from benchmark.fileio import write_text_atomic
from benchmark.jsonio import JsonDepthError, loads_json
from benchmark.providers.registry import split_name
from benchmark.runs.manifest import package_versions, request_affecting
from benchmark.sealing import run_hash

SCHEMA_VERSION = 1
_SKIPPED_DIRS = frozenset({"__pycache__"})


def cache_dir() -> Path:
    """Where entries live (see the module docstring)."""
    explicit = os.environ.get("HINTBENCH_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "hintbench"


@lru_cache(maxsize=1)
def sources_hash() -> str:
    """sha256 over the relative path and bytes of every file of the installed package."""
    root = Path(benchmark.__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if p.is_dir() or _SKIPPED_DIRS & set(rel.parts) or p.suffix in (".pyc", ".pyo"):
            continue
        h.update(rel.as_posix().encode("utf-8") + b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _request_versions(doc: dict[str, Any]) -> dict[str, str | None]:
    try:
        provider = split_name(str(doc["config"]["model"]))[0]
    except Exception:  # noqa: BLE001 - a malformed run: its key just never matches
        provider = ""
    installed = package_versions()
    return {name: installed.get(name) for name in request_affecting(provider)}


def cache_key(folder: Path, doc: dict[str, Any]) -> str:
    """The entry's key for a run folder as it is now (see the module docstring)."""
    return _digest({"run_hash": run_hash(folder), "sources": sources_hash(),
                    "versions": _request_versions(doc), "schema_version": SCHEMA_VERSION})


def _digest(parts: dict[str, Any]) -> str:
    """A key: the sha256 of the parts as canonical JSON."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Entry:
    key: str
    record: dict[str, Any]  # what verify returned (run hash, episodes, warnings ...)
    replay_dir: Path  # the replayed run directory (run.json + episodes/)


def _entry_dir(key: str) -> Path:
    return cache_dir() / "verified" / key


def lookup(folder: Path, doc: dict[str, Any]) -> Entry | None:
    """The stored pass of this exact run under this exact hintbench, or None."""
    key = cache_key(folder, doc)
    where = _entry_dir(key)
    try:
        record = loads_json((where / "entry.json").read_text(encoding="utf-8"), where)
    except (OSError, ValueError, JsonDepthError):
        return None
    if not isinstance(record, dict) or record.get("key") != key:
        return None
    replay = where / "replay"
    if not (replay / "run.json").is_file():
        return None
    return Entry(key, record, replay)


def _recheck_file(folder: Path) -> Path:
    name = hashlib.sha256(str(folder.resolve()).encode("utf-8", "surrogateescape")).hexdigest()
    return cache_dir() / "rechecked" / f"{name[:32]}.json"


def recheck_key(folder: Path) -> str:
    """The key of a transcribed run's re-check: its content hash and this hintbench's sources
    (the re-check replays nothing, so no package version takes part)."""
    return _digest({"kind": "transcribed re-check", "run_hash": run_hash(folder),
                    "sources": sources_hash(), "schema_version": SCHEMA_VERSION})


def rechecked(folder: Path, key: str) -> bool:
    """True when a site build re-checked exactly these files under exactly this hintbench
    (`key` from `recheck_key`) and they passed."""
    try:
        record = loads_json(_recheck_file(folder).read_text(encoding="utf-8"), folder)
    except (OSError, ValueError, JsonDepthError):
        return False
    return isinstance(record, dict) and record.get("key") == key


def store_recheck(folder: Path, key: str) -> None:
    """Keep a transcribed run's passing re-check: one small file per run folder, replaced by
    the next pass, so the cache holds one entry per folder. A cache that cannot be written
    only means the next build re-checks again: the build itself goes on."""
    where = _recheck_file(folder)
    try:
        where.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(where, json.dumps({"key": key, "schema_version": SCHEMA_VERSION})
                          + "\n")
    except OSError:
        pass


def staging_dir() -> Path:
    """A fresh folder for a replay, on the cache's file system (so storing it is a rename)."""
    root = cache_dir() / "staging"
    root.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix="replay-", dir=root))


def store(folder: Path, doc: dict[str, Any], record: dict[str, Any], replay: Path) -> Entry:
    """Keep a pass: its record and the replayed run directory `replay` (moved into place).
    Older entries of the same run id (an earlier hintbench, an earlier version of the run)
    are removed, so the cache holds one entry per run id."""
    key = cache_key(folder, doc)
    for old in sorted((cache_dir() / "verified").glob("*/entry.json")):
        try:
            same = loads_json(old.read_text(encoding="utf-8"), old).get("run_id") \
                == record.get("run_id")
        except (OSError, ValueError, AttributeError, JsonDepthError):
            same = False
        if same and old.parent.name != key:
            shutil.rmtree(old.parent, ignore_errors=True)
    where = _entry_dir(key)
    if where.exists():
        shutil.rmtree(where, ignore_errors=True)
    where.mkdir(parents=True, exist_ok=True)
    os.replace(replay, where / "replay")
    write_text_atomic(where / "entry.json",
                      json.dumps({**record, "key": key, "schema_version": SCHEMA_VERSION},
                                 indent=1, sort_keys=True) + "\n")
    return Entry(key, {**record, "key": key}, where / "replay")
