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
@click.option("--feedback-turns", type=int, default=0, show_default=True,
              help="Also write, after each problem's line, feedback examples: up to N wrong "
              "proposals (straight line, the prompt's template, a perturbed answer), the loop's "
              "own feedback on them, and the oracle's answer (0-3).")
@click.option("--endpoints", type=click.Choice(["fixed", "varied"]), default="fixed",
              show_default=True, help="fixed: start [0, 2]^2 and goal [18, 20]^2, as the random "
              "suite; varied: a start and a goal square drawn per problem.")
@click.option("--robot", type=click.Choice(["point", "disc"]), default="point",
              show_default=True, help="point: the paper's point robot; disc: problems for a disc "
              "robot, each with a radius from 0.1, 0.25, 0.5, 1 (the random-r suite's rule).")
@click.option("--protocol", type=click.Choice(["paper", "chat"]), default="paper",
              show_default=True, help="The run protocol the feedback examples copy: paper sends "
              "each feedback prompt alone, chat the whole history (wrong proposals weight 0).")
@click.option("--force", is_flag=True, help="Replace the dataset files in a non-empty --out.")
@click.option("--quiet", is_flag=True, help="Print only the final line.")
def finetune_data(count, seed, out, style, val_fraction, hints, name, feedback_turns,  # type: ignore[no-untyped-def]
                  endpoints, robot, protocol, force, quiet):
    """Write a fine-tuning dataset: random problems solved by the oracle planner.

    Each JSONL line holds only `messages`: the benchmark's exact initial prompt (protocol
    paper) as the user message and the solution, rounded to 2 decimals and re-checked exactly,
    in the answer format as the assistant message. No problem coincides with a shipped one.
    The same flags always give the same bytes (docs/finetune.md).

    \b
    Example:
      hintbench finetune-data --count 20 --seed 0 --out ft-20-seed0   # -> ft-20-seed0
      hintbench finetune-data --count 20 --feedback-turns 1 --endpoints varied --out v20  # -> varied-fb1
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
                          name=name, progress=progress, feedback_turns=feedback_turns,
                          endpoints=endpoints, protocol=protocol, robot=robot)
    write_dataset(files, target, force=force)
    manifest = read_json(target / MANIFEST)
    split = manifest["split"]
    tokens = manifest["token_estimate"]["files"]
    if not quiet:
        for fname, t in tokens.items():
            click.echo(f"{fname}: {t['examples']} examples, about {t['total']:,} tokens "
                       "(characters/4)")
    lines = "" if "options" not in manifest else (
        f" ({sum(t['examples'] for t in tokens.values())} lines with the feedback examples)")
    click.echo(f"wrote {manifest['name']} to {target}: {split['train']} train + "
               f"{split['validation']} validation examples{lines} in "
               f"{time.perf_counter() - started:.1f} s")


@click.group("finetune")
def finetune() -> None:
    """Fine-tune an open model on a finetune-data dataset, on the CPU, and export it for a
    server (needs the optional extra: pip install -e '.[train]'; docs/finetune.md)."""
