"""`hintbench check-submission`: a pull request may add runs, and nothing else.

`verify` proves a run reproduces under the hintbench that runs it. That proves nothing when the
submission brings its own hintbench: a pull request that adds a run and also edits
`benchmark/verify.py` would be verified by the code it edited. So a submission is judged by
what its commits change, read from git alone:

1. every path the commits since the base (`git diff BASE...HEAD`, renames as a deletion and an
   addition) change must be an *added* file inside a *new* folder `cassettes/<run-id>/` (one
   the base does not have); anything else, whether code, tests, constraints, workflows, docs or a
   published run changed, renamed or deleted, is refused, one line per path;
2. each new run is then exported from the head commit's objects (never from the working tree,
   and only regular files: a symbolic link or a submodule is refused) into a scratch folder and
   verified by the *installed* hintbench, the base's in CI, as `verify` does.

No code from the head commit is imported or run: its files are only data. In CI this runs
under `pull_request_target` from the base branch's workflow (.github/workflows/submission.yml),
so a pull request cannot edit the check that judges it either.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from benchmark.errors import BadInputError, CheckFailedError
from benchmark.limits import MAX_FILE_BYTES, MAX_RUN_BYTES, RUN_ID
from benchmark.text import clip, safe_text
from benchmark.verify import VerifyError, verify_run

RUNS_FOLDER = "cassettes"
_STATUS_WORDS = {"A": "added", "M": "modified", "D": "deleted", "T": "changed in type",
                 "C": "copied", "R": "renamed", "U": "unmerged", "X": "unknown"}
_REGULAR_MODES = ("100644", "100755")


class SubmissionRefused(CheckFailedError):
    """A pull request that is not a submission of new runs only, or whose run fails (exit 1)."""


@dataclass(frozen=True)
class Change:
    status: str  # git's letter: A, M, D, T ...
    path: str  # relative to the repository root, as git spells it

    @property
    def verb(self) -> str:
        return _STATUS_WORDS.get(self.status[:1], self.status)


@dataclass
class Judgement:
    """What the commits change, sorted into new runs and refused paths."""

    base: str  # the merge base (a commit id)
    head: str  # the head commit id
    changes: list[Change]
    new_runs: dict[str, list[str]] = field(default_factory=dict)  # run id -> its added files
    refused: list[tuple[str, str]] = field(default_factory=list)  # (path, why)

    @property
    def is_code_change(self) -> bool:
        """Nothing under cassettes/ changes: a code change, not a submission at all."""
        return bool(self.changes) and not any(
            c.path.split("/", 1)[0] == RUNS_FOLDER for c in self.changes)


def _git(repo: Path, *args: str, data: bytes | None = None) -> bytes:
    try:
        done = subprocess.run(["git", "-C", str(repo), *args], input=data, capture_output=True,
                              check=False)
    except FileNotFoundError:
        raise BadInputError("check-submission needs git on PATH") from None
    if done.returncode != 0:
        message = done.stderr.decode("utf-8", "replace").strip().splitlines()
        raise BadInputError(f"git {' '.join(args[:2])}: "
                            f"{safe_text(message[-1] if message else 'failed')}")
    return done.stdout


def resolve_commit(repo: Path, ref: str, option: str) -> str:
    """The commit id `ref` names in `repo`, or a BadInputError saying what to give."""
    if not ref or ref.startswith("-"):
        raise BadInputError(f"{option} {clip(ref, quote=True)}: give a branch, tag or commit id")
    try:
        out = _git(repo, "rev-parse", "--verify", "--quiet", f"{ref}^{{commit}}")
    except BadInputError:
        raise BadInputError(f"{option} {clip(ref, quote=True)} is not a commit of {repo} (fetch "
                            "it first, e.g. `git fetch origin main`)") from None
    return out.decode().strip()


def repository_root(where: Path) -> Path:
    try:
        out = _git(where, "rev-parse", "--show-toplevel")
    except BadInputError:
        raise BadInputError(f"{where} is not inside a git checkout: check-submission reads "
                            "what the commits since --base change") from None
    return Path(out.decode("utf-8", "surrogateescape").strip())


def changed_paths(repo: Path, base: str, head: str) -> list[Change]:
    """Every path the commits from the merge base of `base` and `head` to `head` change; a
    rename is a deletion and an addition (`--no-renames`)."""
    raw = _git(repo, "diff", "--name-status", "--no-renames", "-z", f"{base}...{head}")
    parts = raw.decode("utf-8", "surrogateescape").split("\0")
    return [Change(status, path) for status, path in zip(parts[0::2], parts[1::2], strict=False)
            if status]


def _folders_in(repo: Path, commit: str) -> set[str]:
    """The run folders `cassettes/<name>` of a commit."""
    raw = _git(repo, "ls-tree", "-z", "--name-only", commit, f"{RUNS_FOLDER}/")
    return {p.split("/", 1)[1] for p in raw.decode("utf-8", "surrogateescape").split("\0")
            if p.count("/") == 1}


def judge(repo: Path, base_ref: str, head_ref: str = "HEAD") -> Judgement:
    """Sort what the commits since `base_ref` change into new runs and refused paths."""
    base = resolve_commit(repo, base_ref, "--base")
    head = resolve_commit(repo, head_ref, "--head")
    merge_base = _git(repo, "merge-base", base, head).decode().strip()
    changes = changed_paths(repo, merge_base, head)
    published = _folders_in(repo, merge_base) | _folders_in(repo, base)
    result = Judgement(merge_base, head, changes)
    for change in changes:
        parts = change.path.split("/")
        where = safe_text(change.path)
        if parts[0] != RUNS_FOLDER:
            result.refused.append((where, f"{change.verb}: a submission adds new "
                                   f"{RUNS_FOLDER}/<run-id>/ folders only; code, tests, "
                                   "constraints, workflows and docs change through a code "
                                   "pull request, never with a run"))
        elif len(parts) < 3:
            result.refused.append((where, f"{change.verb}: a file directly in {RUNS_FOLDER}/; "
                                   f"a run is a folder {RUNS_FOLDER}/<run-id>/"))
        elif parts[1] in published:
            result.refused.append((where, f"{change.verb} in the published run "
                                   f"{RUNS_FOLDER}/{safe_text(parts[1])}/: a published run "
                                   "never changes; record a new run under a new run id"))
        elif change.status != "A":
            result.refused.append((where, f"{change.verb}: a new run's files can only be "
                                   "added"))
        elif not RUN_ID.match(parts[1]):
            result.refused.append((where, f"{clip(parts[1], quote=True)} is not a run id "
                                   "(lower-case letters, digits, '.', '_', '-')"))
        else:
            result.new_runs.setdefault(parts[1], []).append("/".join(parts[2:]))
    return result


def export_run(repo: Path, commit: str, run_id: str, dest: Path) -> Path:
    """Write `cassettes/<run_id>/` as the commit holds it into `dest/<run_id>/`, from git's
    objects: regular files only, within the per-file and per-run size limits."""
    prefix = f"{RUNS_FOLDER}/{run_id}/"
    listing = _git(repo, "ls-tree", "-r", "-z", "--full-tree", "-l", commit, prefix)
    entries = []
    total = 0
    for item in listing.decode("utf-8", "surrogateescape").split("\0"):
        if not item:
            continue
        meta, _, path = item.partition("\t")
        mode, kind, sha, size = meta.split()
        rel = path[len(prefix):]
        if kind != "blob" or mode not in _REGULAR_MODES:
            what = "a symbolic link" if mode == "120000" else f"a {kind} (mode {mode})"
            raise SubmissionRefused(f"{safe_text(path)} is {what}; a run holds regular files "
                                    "only")
        if int(size) > MAX_FILE_BYTES:
            raise SubmissionRefused(f"{safe_text(path)} is {size} bytes; the limit per file is "
                                    f"{MAX_FILE_BYTES}")
        total += int(size)
        if total > MAX_RUN_BYTES:
            raise SubmissionRefused(f"{prefix} takes more than {MAX_RUN_BYTES} bytes")
        entries.append((rel, sha))
    folder = dest / run_id
    folder.mkdir(parents=True)
    for rel, data in zip((r for r, _ in entries), _blobs(repo, [s for _, s in entries]),
                         strict=True):
        target = folder / rel
        if not target.resolve().is_relative_to(folder.resolve()):
            raise SubmissionRefused(f"{safe_text(prefix + rel)} escapes the run folder")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    return folder


def _blobs(repo: Path, shas: list[str]) -> Iterator[bytes]:
    """The contents of blobs, in order, from one `git cat-file --batch`."""
    if not shas:
        return
    out = _git(repo, "cat-file", "--batch", data="".join(f"{s}\n" for s in shas).encode())
    at = 0
    for _ in shas:
        header_end = out.index(b"\n", at)
        size = int(out[at:header_end].split()[2])
        start = header_end + 1
        yield out[start:start + size]
        at = start + size + 1  # the newline after each object


def check_submission(where: Path, base_ref: str, head_ref: str = "HEAD", *, jobs: int = 1,
                     report: Callable[[str], None] = print) -> dict[str, Any]:
    """Judge the commits since `base_ref` as a submission; verify each new run with the
    installed hintbench. Returns what was found; raises SubmissionRefused (exit 1) on a
    refused path or a run that fails verification."""
    repo = repository_root(where)
    result = judge(repo, base_ref, head_ref)
    if result.is_code_change:
        report(f"code change: the commits {result.base[:12]}..{result.head[:12]} change "
               f"{len(result.changes)} path(s) and no run; a code change is tested by the test "
               "job, never verified as a submission")
        return {"kind": "code change", "runs": []}
    report(f"submission: the commits {result.base[:12]}..{result.head[:12]} change "
           f"{len(result.changes)} path(s)")
    for path, why in result.refused:
        report(f"refused: {path}: {why}")
    if result.refused:
        raise SubmissionRefused(f"the submission is refused: {len(result.refused)} path(s) "
                                "above change more than new cassettes/<run-id>/ folders; "
                                "nothing was verified")
    if not result.new_runs:
        raise SubmissionRefused(f"the commits since {clip(base_ref)} add no new "
                                f"{RUNS_FOLDER}/<run-id>/ folder: nothing to check")
    verified = []
    scratch = Path(tempfile.mkdtemp(prefix="hintbench-submission-"))
    try:
        for run_id in sorted(result.new_runs):
            report(f"new run: {RUNS_FOLDER}/{run_id}/ ({len(result.new_runs[run_id])} files)")
            folder = export_run(repo, result.head, run_id, scratch)
            try:
                outcome = verify_run(folder, jobs=jobs)
            except VerifyError as exc:
                raise SubmissionRefused(f"{RUNS_FOLDER}/{exc}") from None
            for warning in outcome["warnings"]:
                report(f"warning: {warning}")
            report(f"verified {RUNS_FOLDER}/{run_id} ({outcome['episodes']} episodes, run hash "
                   f"{outcome['run_hash'][:12]})")
            verified.append({"run_id": run_id, "episodes": outcome["episodes"],
                             "run_hash": outcome["run_hash"]})
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return {"kind": "submission", "runs": verified}
