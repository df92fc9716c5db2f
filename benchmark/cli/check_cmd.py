"""`hintbench check`: the checker's verdict on one path, or a batch of paths."""

from __future__ import annotations

import json
import sys
from fractions import Fraction
from typing import BinaryIO

import click

from benchmark.checker import check_path, parse_path
from benchmark.checker.verdict import Hit, Verdict, clearance_shown
from benchmark.cli.options import engine_option, json_option, no_workspace_option, radius_option
from benchmark.errors import BadInputError
from benchmark.geometry.numbers import format_exact
from benchmark.problems.suites import resolve_problem
from benchmark.text import clip


def _print_verdict(problem_id: str, verdict: Verdict) -> None:
    mark = "VALID" if verdict.valid else "INVALID"
    robot = f", a disc robot of radius {format_exact(verdict.radius)}" if verdict.radius else ""
    click.echo(f"{problem_id}: {mark} ({verdict.n_segments} segment(s), "
               f"workspace check {'on' if verdict.workspace_check else 'off'}{robot})")
    click.echo(f"  starts in start set: {'yes' if verdict.starts_in_init else 'NO'}")
    click.echo(f"  ends in goal set:    {'yes' if verdict.ends_in_goal else 'NO'}")
    for c in verdict.collisions:
        if verdict.radius:
            for h in c.hits:
                click.echo(f"  segment {c.segment + 1} passes {_clearance(h, verdict.radius)} "
                           f"from obstacle "
                           f"{h.obstacle + 1}; the robot needs more than "
                           f"{format_exact(verdict.radius)}")
            continue
        hits = ", ".join(
            f"obstacle {h.obstacle + 1} (witness point ({format_exact(h.witness[0])}, "
            f"{format_exact(h.witness[1])}))"
            for h in c.hits
        )
        click.echo(f"  segment {c.segment + 1} collides with {hits}")
    if verdict.outside_workspace:
        idx = ", ".join(str(i + 1) for i in verdict.outside_workspace)
        where = "whose disc leaves the workspace" if verdict.radius else "outside the workspace"
        click.echo(f"  waypoint(s) {where}: {idx}")
    click.echo(f"  correct prefix: {len(verdict.prefix)} waypoint(s)")
    click.echo("  (numbers above count from 1; --json gives 0-based indices)")


def _clearance(hit: Hit, radius: Fraction) -> str:
    """A hit's clearance in words: the distance (`clearance_shown`) and the closest pair."""
    if hit.clearance_sq is None:  # the z3 engine decides without measuring
        return "within the radius"
    near = ""
    if hit.nearest is not None:
        near = (f" (at ({format_exact(hit.witness[0])}, {format_exact(hit.witness[1])}), "
                f"nearest ({format_exact(hit.nearest[0])}, {format_exact(hit.nearest[1])}))")
    return f"{format_exact(clearance_shown(hit.clearance_sq, radius))}{near}"


def _open_batch(paths_file: str) -> BinaryIO:
    if paths_file == "-":
        return sys.stdin.buffer
    try:
        return open(paths_file, "rb")  # noqa: SIM115 - closed by run_batch
    except OSError as exc:
        raise BadInputError(f"cannot read --paths-file {clip(paths_file)}: {exc.strerror}") \
            from None


@click.command()
@click.argument("problem", required=False)
@click.option("--path", "path_text", help="The path as JSON: '[[x, y], ...]' (exact decimals).")
@click.option("--paths-file", type=str, help="Batch mode: JSONL of {problem, path}; '-' = stdin.")
@engine_option
@no_workspace_option
@radius_option
@json_option
@click.option("--jobs", type=click.IntRange(1, 64), default=1, show_default=True,
              help="Batch mode on a file: this process and N-1 workers check its lines.")
def check(problem: str | None, path_text: str | None, paths_file: str | None, engine: str,
          no_workspace: bool, radius: Fraction | None, as_json: bool, jobs: int) -> None:
    """Check a path against a problem and print the verdict.

    PROBLEM is a shipped id or a problem file ending in .json. Exits 0 whenever the check ran,
    whatever the verdict. In batch mode every input line gets one output line, in order; a bad
    line gets {"problem": ..., "error": ...} and the batch goes on.

    \b
    Example:
      hintbench check easy --path '[[0.5, 0.5], [1.5, 1.5], [3.5, 1.5], [4.5, 4.5]]'  # -> VALID
      hintbench check easy --path '[[0.5, 0.5], [4.5, 4.5]]' --engine z3   # -> INVALID
      echo '{"problem": "maze", "path": [[0.5, 3.5]]}' | hintbench check --paths-file - --json
      hintbench check easy --path '[[0.5, 0.5], [1.5, 1.5], [3.5, 1.5], [4.5, 4.5]]' --radius 0.25
    """
    workspace_check = not no_workspace
    if paths_file is not None:
        if problem is not None or path_text is not None:
            raise BadInputError("--paths-file takes neither PROBLEM nor --path")
        fh = _open_batch(paths_file)  # a missing file is named before anything else
        if not as_json:
            fh.close()
            raise BadInputError("batch mode prints JSON lines; add --json")
        if jobs > 1 and paths_file == "-":
            fh.close()
            raise BadInputError("--jobs needs a file: lines from stdin are answered one at a "
                                "time, as they arrive")
        from benchmark.cli.check_batch import run_batch

        run_batch(fh, engine, workspace_check, interactive=paths_file == "-", jobs=jobs,
                  log=lambda m: click.echo(m, err=True), radius=radius)
        return
    if problem is None or path_text is None:
        raise BadInputError("give PROBLEM and --path '[[x, y], ...]' (or --paths-file F --json)")
    prob = resolve_problem(problem)
    verdict = check_path(prob, parse_path(path_text), engine=engine,
                         workspace_check=workspace_check, radius=radius)
    if as_json:
        click.echo(json.dumps({"problem": problem, "engine": engine, **verdict.to_json()},
                              sort_keys=True, indent=2))
    else:
        _print_verdict(prob.id, verdict)
