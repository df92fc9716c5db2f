"""`hintbench verify`: check a submitted run completely, offline, before it reaches the board.

A submission (`cassettes/<run-id>/`) is untrusted input. In order:
1. safety: no symlinks, no path escaping the folder, no YAML, size limits per file, per run
   and per response body (every gzip is read with a limit);
2. `files.json`: every listed file exists with its size and sha256, none is listed twice, and
   no file is unlisted;
3. `run.json` against its JSON Schema;
4. a secret scan over the decompressed text of every file;
5. problems that are not in the shipped suites are stored in the run and re-validated;
6. the whole replay, which must reproduce run.json exactly.
A pass writes `verification.json` (the run's hash, the hintbench version, the manifest's date).
Failures raise `VerifyError` (exit 1) naming the run, the episode and the turn where known.
"""

from __future__ import annotations

import json
import re
import shutil
from importlib import resources
from pathlib import Path
from typing import Any

from benchmark import BENCHMARK_VERSION, __version__, verify_cache
from benchmark.cassettes import (
    KEPT_REQUEST_HEADERS,
    KEPT_RESPONSE_HEADERS,
    CassetteError,
    cassette_path,
    cassette_refs,
    load_interaction,
    read_gz,
)
from benchmark.errors import BadInputError, HintbenchError, VerifyError
from benchmark.fileio import write_text_atomic
from benchmark.jsonio import JsonDepthError, loads_json
from benchmark.limits import (
    MAX_BODY_BYTES,
    MAX_DECOMPRESSED_BYTES,
    MAX_DECOMPRESSED_RUN_BYTES,
    MAX_FILE_BYTES,
)
from benchmark.problems.io import load_problem
from benchmark.problems.model import ID_PATTERN
from benchmark.problems.suites import all_ids
from benchmark.recording.replay import replay_run, unfinished_note
from benchmark.runs.episodes import run_jobs
from benchmark.sealing import (
    FILES_JSON,
    UNLISTED,
    VERIFICATION_JSON,
    check_paths,
    referenced_files,
    run_files,
    run_hash,
    sha256_file,
)
from benchmark.secrets import secret_in_file_text
from benchmark.text import clip, safe_text


def _fail(run: str, message: str) -> None:
    raise VerifyError(f"{run}: {message}")


def _safe_rel(run: str, raw: Any) -> str:
    if not isinstance(raw, str) or not raw or raw.startswith(("/", "\\")) or "\\" in raw \
            or re.match(r"^[A-Za-z]:", raw) or any(part in ("", ".", "..")
                                                   for part in raw.split("/")):
        _fail(run, f"files.json lists {raw!r}, which is not a plain path inside the run")
    return raw


def check_files(folder: Path) -> None:
    """files.json: exact sizes and hashes; nothing listed twice, missing or unlisted."""
    run = folder.name
    path = folder / FILES_JSON
    if not path.is_file():
        _fail(run, f"no {FILES_JSON}: the run was not sealed (finish it with `hintbench record "
              "... --resume`)")
    try:
        doc = loads_json(path.read_text(encoding="utf-8"), FILES_JSON)
        entries = doc["files"]
        assert isinstance(entries, list)
    except JsonDepthError as exc:
        _fail(run, str(exc))
    except (ValueError, KeyError, AssertionError, UnicodeDecodeError, TypeError):
        _fail(run, f"{FILES_JSON} is not a valid file list")
    seen: set[str] = set()
    for e in entries:
        if not isinstance(e, dict):
            _fail(run, f"{FILES_JSON} has a malformed entry {e!r}")
        rel = _safe_rel(run, e.get("path"))
        if rel in seen:
            _fail(run, f"{rel} is listed twice in {FILES_JSON}")
        seen.add(rel)
        target = folder / rel
        if not target.resolve().is_relative_to(folder.resolve()):
            _fail(run, f"{rel} escapes the run folder")
        if not target.is_file():
            _fail(run, f"{rel} is listed in {FILES_JSON} but missing")
        if target.stat().st_size != e.get("bytes") or sha256_file(target) != e.get("sha256"):
            _fail(run, f"{rel} does not match its sha256 in {FILES_JSON} (hash mismatch: the "
                  "file was changed after recording)")
    extra = [rel.as_posix() for rel in run_files(folder) if rel.as_posix() not in seen]
    if extra:
        _fail(run, f"{extra[0]} is not listed in {FILES_JSON}")


def _texts(folder: Path):  # type: ignore[no-untyped-def]
    """(name, text) of every file, decompressed, one at a time, within a per-run total."""
    total = 0
    for rel in run_files(folder):
        p = folder / rel
        if rel.name.endswith(".gz"):
            try:
                raw = read_gz(p, MAX_DECOMPRESSED_BYTES)
            except CassetteError as exc:
                _fail(folder.name, f"{rel.as_posix()}: {exc}")
        else:
            raw = p.read_bytes()
        total += len(raw)
        if total > MAX_DECOMPRESSED_RUN_BYTES:
            _fail(folder.name, f"the run decompresses to more than {MAX_DECOMPRESSED_RUN_BYTES} "
                  "bytes")
        yield rel.as_posix(), raw.decode("latin-1")


def check_bodies(folder: Path) -> None:
    """Every stored exchange well formed, each response body within the per-body limit, and
    only the headers hintbench keeps (cassettes.KEPT_*_HEADERS): a stored Set-Cookie or
    Authorization header means the run was not recorded by hintbench, or was edited."""
    for rel in sorted((folder / "interactions").glob("*.json.gz")):
        name = f"interactions/{safe_text(rel.name)}"
        try:
            data = load_interaction(folder / "interactions", rel.name[: -len(".json.gz")])
        except CassetteError as exc:
            _fail(folder.name, str(exc))
        for side, kept in (("request", KEPT_REQUEST_HEADERS), ("response", KEPT_RESPONSE_HEADERS)):
            headers = data[side].get("headers") or {}
            if not isinstance(headers, dict):
                _fail(folder.name, f"{name}: the {side} headers are malformed")
            extra = sorted(str(h) for h in headers if str(h).lower() not in kept)
            if extra:
                _fail(folder.name, f"{name}: a stored {side} header {clip(extra[0], quote=True)} "
                      f"is not one hintbench keeps ({', '.join(sorted(kept))})")
        body = (data["response"].get("body") or {}).get("string") or ""
        if not isinstance(body, str):
            _fail(folder.name, f"{name}: the response body is not text")
        if len(body.encode("utf-8", "replace")) > MAX_BODY_BYTES:
            _fail(folder.name, f"{name}: a response body of "
                  f"{len(body)} characters exceeds the limit of {MAX_BODY_BYTES} bytes")


def scan_secrets(folder: Path) -> None:
    """Look for what keys look like in every file of the run (`secrets.secret_in_file_text`:
    raw, as UTF-8, and every decoded JSON string, with URL encoding undone and invisible
    characters dropped), so that no escape or disguise hides a key."""
    for rel, text in _texts(folder):
        found = secret_in_file_text(rel, text)
        if found:
            what, match = found
            _fail(folder.name, f"{safe_text(rel)} contains what looks like {what} "
                  f"({clip(match[:12], quote=True)}...); remove it and re-record: secrets must "
                  "never be submitted")


def check_references(folder: Path, doc: dict[str, Any]) -> None:
    """Every file is one the run uses (`sealing.referenced_files`): its episodes' cassettes
    (each within its episode's cap), the exchanges they list, the images their requests show,
    and its stored problems. Images must be small PNGs with the pixels their names claim."""
    run = folder.name
    for job, cap in run_jobs(folder, doc):
        path = cassette_path(folder, job.problem_id, job.trial)
        if not path.is_file():
            _fail(run, f"episode {safe_text(job.problem_id)} trial {job.trial} has no cassette")
        try:
            refs = cassette_refs(path)
        except CassetteError as exc:
            _fail(run, str(exc))
        if len(refs) > cap:
            _fail(run, f"episode {safe_text(job.problem_id)} trial {job.trial}: its cassette "
                  f"lists {len(refs)} exchanges, more than the episode's cap of {cap} proposals")
    try:
        used = {name for names in referenced_files(folder, doc).values() for name in names}
    except CassetteError as exc:
        _fail(run, str(exc))
    for rel in run_files(folder):
        name = rel.as_posix()
        if name not in used:
            _fail(run, f"{safe_text(name)} is not used by any episode of the run")
        if name.startswith("images/"):
            check_image(run, folder / rel)


def check_image(run: str, path: Path) -> None:
    """A stored image is a PNG of at most MAX_IMAGE_SIDE a side (`pixel_digest` reads the size
    from the header before decoding anything) whose pixel digest is its name."""
    # Deferred for start-up cost: Pillow, only for a run that stores images.
    from benchmark.hints.image import pixel_digest

    name = f"images/{safe_text(path.name)}"
    try:
        digest = pixel_digest(path.read_bytes())
    except ValueError as exc:  # not a PNG, or too large to decode
        _fail(run, f"{name}: {exc}")
    except Exception:  # noqa: BLE001 - an undecodable image
        digest = None
    if digest != path.name[: -len(".png")]:
        _fail(run, f"{name}: its pixels do not match its name (an image was replaced)")


def check_schema(folder: Path, doc: dict[str, Any]) -> None:
    # Deferred for start-up cost: jsonschema and referencing take ~0.1 s to import.
    import jsonschema
    from referencing import Registry, Resource

    schemas = [json.loads(resources.files("benchmark.schemas").joinpath(n).read_text())
               for n in ("run.schema.json", "episode.schema.json")]
    registry = Registry().with_resources((s["$id"], Resource.from_contents(s)) for s in schemas)
    validator = jsonschema.Draft202012Validator(schemas[0], registry=registry)
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.path))
    if errors:
        e = errors[0]
        where = "/".join(str(x) for x in e.path) or "(top)"
        _fail(folder.name, f"run.json does not match its schema at {where}: {e.message}")


def check_problems(folder: Path, doc: dict[str, Any]) -> None:
    """Non-shipped problems must be stored in the run and load as valid problem files."""
    files = doc.get("recording", {}).get("problem_files", {})
    if not isinstance(files, dict):
        _fail(folder.name, "recording.problem_files must be an object")
    shipped = set(all_ids())
    for pid in files.values():
        if pid in shipped:
            _fail(folder.name, f"a stored problem uses the shipped id {pid!r}: a shipped problem "
                  "cannot be replaced by a submission")
    for ref in doc["config"].get("problems", []):
        if ref in shipped:
            continue
        pid = files.get(ref)
        if not isinstance(pid, str) or not ID_PATTERN.match(pid):
            _fail(folder.name, f"problem {ref!r} is not in the shipped suites and not stored in "
                  "the run (problems/<id>.json)")
        path = folder / "problems" / f"{pid}.json"
        if not path.is_file():
            _fail(folder.name, f"problem {ref!r} should be stored as problems/{pid}.json")
        try:
            problem = load_problem(path)
        except Exception as exc:  # noqa: BLE001 - any failure is a refusal with its reason
            _fail(folder.name, f"problems/{pid}.json: {exc}")
        if problem.id != pid:
            _fail(folder.name, f"problems/{pid}.json holds problem {problem.id!r}")


def is_local_run_dir(folder: Path) -> bool:
    """A `hintbench run`/`replay` run directory: a run.json without a `recording` section."""
    path = folder / "run.json"
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            return False
        doc = loads_json(path.read_text(encoding="utf-8"), path)
    except (OSError, ValueError, JsonDepthError):
        return False
    return isinstance(doc, dict) and doc.get("kind") == "hintbench-run" \
        and "recording" not in doc


def verify_run(folder: Path, *, jobs: int = 1, out: Path | None = None) -> dict[str, Any]:
    """Verify one recorded run; on success write verification.json and return it (+ warnings).

    A submission is untrusted: whatever a crafted file makes go wrong is a refusal with a
    one-line reason (exit 1), never a traceback.
    """
    if is_local_run_dir(folder):  # bad input (exit 2), not a failed verification
        raise BadInputError(f"{folder} is a run directory written by `hintbench run` (or a "
                            "replay), not a recorded run: only runs made with `hintbench "
                            "record` hold the cassettes that verify checks")
    note = unfinished_note(folder)
    if note:
        raise VerifyError(f"{folder.name}: {note}")
    try:
        return _verify_run(folder, jobs=jobs, out=out)
    except HintbenchError as exc:
        text = str(exc)
        raise VerifyError(text if text.startswith(folder.name) else f"{folder.name}: {text}") \
            from None
    except Exception as exc:  # noqa: BLE001 - a malformed submission, whatever the symptom
        raise VerifyError(f"{folder.name}: the submission is malformed "
                          f"({type(exc).__name__}: {exc})") from None


def _verify_run(folder: Path, *, jobs: int, out: Path | None) -> dict[str, Any]:
    run = folder.name
    if not (folder / "run.json").is_file():
        _fail(run, "no run.json: not a recorded run")
    check_paths(folder)
    check_files(folder)
    if (folder / "run.json").stat().st_size > MAX_FILE_BYTES:
        _fail(run, "run.json is too large")
    try:
        doc = loads_json((folder / "run.json").read_text(encoding="utf-8"), "run.json")
    except Exception as exc:  # noqa: BLE001 - unreadable, not UTF-8, not JSON, too deep
        _fail(run, f"run.json: cannot read ({exc})" if not isinstance(exc, JsonDepthError)
              else str(exc))
    if not isinstance(doc, dict):
        _fail(run, "run.json is not an object")
    check_schema(folder, doc)
    scan_secrets(folder)  # before anything else reads the files' contents
    check_problems(folder, doc)
    check_references(folder, doc)
    check_bodies(folder)
    staging = verify_cache.staging_dir()
    try:
        replay_run(folder, out=staging, jobs=jobs)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    warnings = []
    rec = doc.get("recording", {})
    reported = [m for m in rec.get("models_reported", []) if m != rec.get("model_sent")]
    if reported:
        warnings.append(f"{run}: the model id sent was {rec.get('model_sent')!r} but the provider "
                        f"reported {', '.join(map(repr, reported))}")
    verification = {
        "schema_version": 1,
        "run_id": run,
        "run_hash": run_hash(folder),
        "hintbench_version": __version__,
        "benchmark_version": BENCHMARK_VERSION,
        "date": doc["manifest"].get("date"),
        "episodes": len(doc["episodes"]),
    }
    write_text_atomic(folder / VERIFICATION_JSON,
                      json.dumps(verification, indent=1, sort_keys=True) + "\n")
    # The pass is kept where no submission can write (see verify_cache): the site and
    # `replay --reuse` read it, and the replay's transcripts with it.
    entry = verify_cache.store(folder, doc, {**verification, "warnings": warnings}, staging)
    if out is not None:
        if out.exists():
            shutil.rmtree(out)
        shutil.copytree(entry.replay_dir, out)
    return {**verification, "warnings": warnings, "replay_dir": str(entry.replay_dir)}


__all__ = ["UNLISTED", "VerifyError", "verify_run"]
