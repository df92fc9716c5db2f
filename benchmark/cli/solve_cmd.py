"""`hintbench solve`: the oracle planner's path for a problem."""

from __future__ import annotations

from fractions import Fraction

import click

from benchmark.cli.options import json_option, radius_option
from benchmark.errors import BadInputError
from benchmark.geometry.numbers import format_exact
from benchmark.problems.io import dumps_compact
from benchmark.problems.suites import resolve_problem


@click.command()
@click.argument("problem")
@json_option
@click.option("--path-only", is_flag=True,
              help="Print only the path, as the JSON that `check --path` takes.")
@radius_option
def solve(problem: str, as_json: bool, path_only: bool, radius: Fraction | None) -> None:
    """Solve a problem with the oracle planner (visibility graph, small clearance).

    The path is valid under hintbench's closed semantics with the workspace checked, and is
    re-verified by the exact checker before it is printed. Exits 1 when no path is found
    (which is never a claim that none exists).

    \b
    Example:
      hintbench solve maze                  # -> maze: 5 segments
      hintbench solve maze --path-only      # -> [[
      hintbench solve maze --json
      hintbench solve maze --radius 0.25    # -> maze: 13 segments
    """
    from dataclasses import replace

    from benchmark.planner import solve as plan

    p = resolve_problem(problem)
    if radius is not None:
        p = replace(p, radius=radius)
    sol = plan(p)
    data = {
        "problem": p.id,
        "path": [list(w) for w in sol.path],
        "length": f"{sol.length:.6f}",
        "n_segments": sol.n_segments,
        "fewest_segments": sol.fewest_segments,
        "fewest_path": [list(w) for w in sol.fewest_path],
        "clearance": format_exact(Fraction(sol.clearance)),
    }
    if p.radius:  # a disc robot's only: a point robot's output is unchanged
        data["radius"] = format_exact(p.radius)
    if as_json and path_only:
        raise BadInputError("--json and --path-only exclude each other")
    if as_json:
        click.echo(dumps_compact(data))
        return
    path_json = dumps_compact(data["path"]).strip()
    if path_only:
        click.echo(path_json)
        return
    robot = f"a disc robot of radius {data['radius']}, " if p.radius else ""
    click.echo(f"{p.id}: {sol.n_segments} segments, length {data['length']} "
               f"({robot}clearance {data['clearance']}; fewest segments found: "
               f"{sol.fewest_segments})")
    click.echo(f"  path: {path_json}")
    extra = f" --radius {data['radius']}" if radius is not None and p.radius else ""
    click.echo(f"  check it: hintbench check {p.id} --path \"$(hintbench solve {p.id}{extra} "
               f"--path-only)\"{extra}")
