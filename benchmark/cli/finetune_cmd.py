"""`hintbench finetune-data`: OpenAI chat fine-tuning data solved by the oracle planner."""

from __future__ import annotations

import time
from pathlib import Path

import click


@click.command("finetune-data")
@click.option("--count", type=int, default=200, show_default=True,
              help="Examples; example i has 1 + i % 10 obstacles.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Dataset seed; each obstacle count gets its own generator seed from it.")
@click.option("--out", required=True, type=click.Path(file_okay=False),
              help="Folder for dataset.json, train.jsonl, validation.jsonl and problems/.")
@click.option("--style", type=click.Choice(["path-only", "explained"]), default="path-only",
              show_default=True, help="path-only: the answer line alone (as in the paper); "
              "explained: a short explanation from the planner's geometry, then the answer line.")
@click.option("--val-fraction", default="0.1", show_default=True,
              help="Validation share: round(count x fraction) examples, stratified by obstacle "
              "count.")
@click.option("--hints", default="text", show_default=True,
              help="The run's hint preset (or comma list); the initial prompt depends on it only "
              "through images (presets with `image` attach the map).")
@click.option("--name", default=None,
              help="Dataset name recorded in dataset.json [default: ft-<count>-seed<seed>...].")
@click.option("--force", is_flag=True, help="Replace the dataset files in a non-empty --out.")
@click.option("--quiet", is_flag=True, help="Print only the final line.")
def finetune_data(count, seed, out, style, val_fraction, hints, name, force, quiet):  # type: ignore[no-untyped-def]
    """Write a fine-tuning dataset: random problems solved by the oracle planner.

    Each JSONL line holds only `messages`: the benchmark's exact initial prompt (protocol
    paper) as the user message and the solution, rounded to 2 decimals and re-checked exactly,
    in the answer format as the assistant message. No problem coincides with a shipped one.
    The same flags always give the same bytes (docs/finetune.md).

    \b
    Example:
      hintbench finetune-data --count 20 --seed 0 --out ft-20-seed0   # -> ft-20-seed0
    """
    from benchmark.finetune.dataset import MANIFEST, build_dataset, write_dataset
    from benchmark.runs.rundir import read_json

    target = Path(out)
    if target.exists() and target.is_dir() and any(target.iterdir()) and not force:
        from benchmark.errors import BadInputError

        raise BadInputError(f"{target} is not empty; use --force to replace the dataset in it")
    started = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if not quiet and (done % 50 == 0 or done == total):
            click.echo(f"solved {done}/{total} problems", err=True)

    files = build_dataset(count, seed, style=style, val_fraction=val_fraction, hints=hints,
                          name=name, progress=progress)
    write_dataset(files, target, force=force)
    manifest = read_json(target / MANIFEST)
    split = manifest["split"]
    tokens = manifest["token_estimate"]["files"]
    if not quiet:
        for fname, t in tokens.items():
            click.echo(f"{fname}: {t['examples']} examples, about {t['total']:,} tokens "
                       "(characters/4)")
    click.echo(f"wrote {manifest['name']} to {target}: {split['train']} train + "
               f"{split['validation']} validation examples in {time.perf_counter() - started:.1f} s")
