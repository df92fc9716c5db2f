"""`hintbench run` and `hintbench results`."""

from __future__ import annotations

import json
import re
from pathlib import Path

import click

from benchmark.cli.options import config_from_options, json_option, run_options
from benchmark.errors import BadInputError, CheckFailedError


def default_run_dir(config) -> Path:  # type: ignore[no-untyped-def]
    scope = "+".join(config.suites) or "problems"
    slug = re.sub(r"[^a-z0-9.+-]+", "-", f"{config.model}-{config.preset}-{scope}".lower())
    return Path("runs") / slug.strip("-")


@click.command()
@run_options
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Run directory [default: runs/<model>-<hints>-<suites>].")
@click.option("--resume", is_flag=True, help="Continue DIR: keep finished episodes.")
@click.option("--force", is_flag=True, help="Replace an existing run directory.")
@click.option("--quiet", is_flag=True, help="No progress bar and no table.")
def run(out: str | None, resume: bool, force: bool, quiet: bool, **options) -> None:  # type: ignore[no-untyped-def]
    """Run the closed hint loop for a model over problems and write a run directory.

    \b
    Example:
      hintbench run --model baseline:greedy --suite random --hints collision
      hintbench run --model baseline:oracle --suite random --hints all --out runs/oracle-all
      hintbench run --model baseline:oracle --problem maze --temperature nan   # exit 2
    """
    from benchmark.loop import run_episode
    from benchmark.providers.registry import make_model
    from benchmark.runs.rundir import execute_run, first_error
    from benchmark.runs.table import format_results_text, run_label

    if resume and force:
        raise BadInputError("--resume and --force exclude each other")
    config = config_from_options(**options)
    model = make_model(config.model, config.base_url, key_env=options.get("api_key_env"))
    run_dir = Path(out) if out else default_run_dir(config)

    def one(problem, trial):  # type: ignore[no-untyped-def]
        return run_episode(problem, config, model, trial).transcript

    progress = None
    if not quiet:
        from rich.progress import track

        def progress(items, total):  # type: ignore[no-untyped-def]
            return track(items, total=total, description="episodes", transient=True,
                         console=_stderr_console())

    doc = execute_run(config, run_dir, one, resume=resume, force=force, progress=progress)
    if doc["status"] != "complete":
        raise CheckFailedError(f"every episode ended in a provider error, e.g. "
                               f"{first_error(run_dir, doc)}; {run_dir} is left incomplete: fix "
                               "the model id, the key or --base-url, then run the same command "
                               "with --resume")
    if not quiet:
        click.echo(format_results_text([(run_label(config.to_json()), doc["results"])]))
    click.echo(f"wrote {run_dir / 'run.json'}")


def _stderr_console():  # type: ignore[no-untyped-def]
    from rich.console import Console

    return Console(stderr=True)


@click.command()
@click.argument("run_dirs", nargs=-1, required=True, type=click.Path(file_okay=False))
@json_option
def results(run_dirs: tuple[str, ...], as_json: bool) -> None:
    """Print the paper-style table (S%, N, PL per problem and obstacle count) for runs.

    \b
    Example:
      hintbench results runs/baseline-greedy-collision-random runs/oracle-all   # -> Overall
    """
    from benchmark.runs.rundir import read_json
    from benchmark.runs.table import format_results_text, results_json, run_label

    runs = []
    for d in run_dirs:
        path = Path(d) / "run.json"
        if not path.exists():
            raise BadInputError(f"{d} is not a run directory (no run.json)")
        doc = read_json(path)
        if doc.get("kind") != "hintbench-run" or not doc.get("results"):
            raise BadInputError(f"{path} holds no finished hintbench run")
        cfg = doc["config"]
        runs.append((run_label(cfg), doc["results"]))
    if as_json:
        click.echo(json.dumps(results_json(runs), indent=2, sort_keys=True))
    else:
        click.echo(format_results_text(runs))
