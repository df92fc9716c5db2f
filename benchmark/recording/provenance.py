"""What a locally fine-tuned model was made from, carried in its recorded run (issue 29).

`hintbench record --training-manifest DIR` reads the trainer's `training.json` (and the
exporter's `export.json`, when the folder has one) and embeds both, with the sha256 of each
file's bytes, in run.json's `recording.training`: base digest, dataset identity, recipe, seed,
package versions and the adapter's sha256 travel with the run, and the site's run page shows
them and links a copy. Descriptive, like `recording.weights`: replay and verify never read it.

One check ties the three digests together: where the export manifest names the file it wrote
and `--weights` names the file the server loaded, the two sha256 must be equal, or the run would
claim a training it was not served from.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from benchmark.errors import BadInputError
from benchmark.jsonio import loads_json

TRAINING_FILE = "training.json"
EXPORT_FILE = "export.json"
_MAX_BYTES = 1 << 20  # a training manifest is a few kB; more is not one


def _read(path: Path, what: str) -> tuple[dict[str, Any], str]:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BadInputError(f"--training-manifest: cannot read {path} ({exc.strerror})") from None
    if len(data) > _MAX_BYTES:
        raise BadInputError(f"--training-manifest: {path} is over 1 MiB; it is not a {what}")
    try:
        doc = loads_json(data.decode("utf-8"), path)
    except (UnicodeDecodeError, ValueError):
        raise BadInputError(f"--training-manifest: {path} is not JSON; give the folder "
                            "`hintbench finetune train --out` wrote") from None
    if not isinstance(doc, dict):
        raise BadInputError(f"--training-manifest: {path} is not a {what}")
    return doc, hashlib.sha256(data).hexdigest()


def describe_training(where: Path, weights: dict[str, Any] | None) -> dict[str, Any]:
    """`recording.training` for the trainer's output folder (or its training.json)."""
    folder = where if where.is_dir() else where.parent
    manifest = where if where.is_file() else where / TRAINING_FILE
    if not manifest.is_file():
        raise BadInputError(f"--training-manifest {where}: no {TRAINING_FILE}; give the folder "
                            "`hintbench finetune train --out` wrote")
    training, training_sha = _read(manifest, "training manifest")
    if training.get("kind") != "hintbench-finetune" or not isinstance(training.get("adapter"), dict):
        raise BadInputError(f"--training-manifest: {manifest} is not a manifest of "
                            "`hintbench finetune train` (its kind is not hintbench-finetune)")
    out: dict[str, Any] = {"manifest": training, "manifest_sha256": training_sha}
    export_path = folder / EXPORT_FILE
    if export_path.is_file():
        export, export_sha = _read(export_path, "export manifest")
        raw_output = export.get("output")
        output: dict[str, Any] = raw_output if isinstance(raw_output, dict) else {}
        served = output.get("sha256")
        exported = _sha(export, "adapter")
        if exported is not None and exported != _sha(training, "adapter"):
            # A resumed training rewrites training.json and the adapter, not the export.
            raise BadInputError(
                f"{export_path} describes another adapter than {manifest} (sha256 "
                f"{exported[:12]}... against {str(_sha(training, 'adapter'))[:12]}...): run "
                "`hintbench finetune export` again, then serve and record the new file")
        if _sha(export, "base") not in (None, _sha(training, "base")):
            raise BadInputError(f"{export_path} merged into another base than {manifest} "
                                "names: export again from the base the adapter was trained on")
        # Only the file name is kept: the exporting machine's paths are never published.
        export = {**export, "output": {**output, "file": Path(str(output.get("file", ""))).name}}
        if weights is not None and served is not None and served != weights.get("sha256"):
            raise BadInputError(
                f"--weights {weights.get('file')} is not the file {export_path} describes "
                f"(sha256 {str(weights.get('sha256'))[:12]}... against {str(served)[:12]}...): "
                "serve the exported GGUF, or export this adapter again")
        out["export"] = export
        out["export_sha256"] = export_sha
    return out


def _sha(doc: dict[str, Any], part: str) -> str | None:
    value = doc.get(part)
    sha = value.get("sha256") if isinstance(value, dict) else None
    return sha if isinstance(sha, str) else None


def check_dataset(training: dict[str, Any] | None, fine_tuned_on: dict[str, str] | None) -> None:
    """`--fine-tuned-on` and the training manifest must name the same dataset, or the site's
    "fine-tuned on" badge and its training box would contradict each other."""
    if training is None or fine_tuned_on is None:
        return
    raw = (training["manifest"].get("dataset") or {}).get("reference")
    reference: dict[str, Any] = raw if isinstance(raw, dict) else {}
    trained = reference.get("sha256")
    if trained is not None and trained != fine_tuned_on.get("sha256"):
        raise BadInputError(f"--fine-tuned-on {fine_tuned_on.get('dataset')} is not the dataset "
                            f"the training manifest names ({reference.get('dataset')}): give "
                            "the folder the adapter was trained on")


def check_same_training(old: Any, new: dict[str, Any] | None, folder: Path) -> None:
    """A resume continues only with the training the run started with."""
    old_sha = old.get("manifest_sha256") if isinstance(old, dict) else None
    new_sha = new.get("manifest_sha256") if new else None
    if old_sha != new_sha:
        raise BadInputError(f"{folder} was recorded with another --training-manifest (or none): "
                            "resume with the one it started with, or record under a new --run-id")


__all__ = ["check_dataset", "check_same_training", "describe_training"]
