"""`hintbench problems ...`: list, show, render and generate problems."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from benchmark.checker import check_path, parse_path
from benchmark.cli.options import json_option
from benchmark.errors import BadInputError
from benchmark.problems.io import dump_problem
from benchmark.problems.model import SUITES
from benchmark.problems.suites import load_suite, resolve_problem


@click.group()
def problems() -> None:
    """List, show, render and generate problems."""


@problems.command("list")
@click.option("--suite", type=click.Choice(SUITES), multiple=True,
              help="Only this suite (repeatable). Default: all suites.")
@json_option
def list_problems(suite: tuple[str, ...], as_json: bool) -> None:
    """List the shipped problems, suite by suite, in each suite's order.

    \b
    Example:
      hintbench problems list --suite handcrafted       # -> box-boundary
      hintbench problems list --suite random --json     # -> "id": "rand-k1-00"
    """
    rows: list[dict[str, Any]] = []
    for s in suite or SUITES:
        for p in load_suite(s):
            d = p.difficulty or {}
            rows.append({
                "id": p.id,
                "suite": p.suite,
                "name": p.name,
                "n_obstacles": p.n_obstacles,
                "oracle_segments": d.get("oracle_segments"),
                "oracle_length": d.get("oracle_length"),
            })
    if as_json:
        click.echo(json.dumps(rows, indent=2))
        return
    header = ("id", "suite", "name", "obstacles", "oracle segments", "oracle length")
    cells = [(str(r["id"]), str(r["suite"]), str(r["name"]), str(r["n_obstacles"]),
              str(r["oracle_segments"] or "-"), str(r["oracle_length"] or "-")) for r in rows]
    if not sys.stdout.isatty():
        # Piped: plain tab-separated lines (a header, then one line per problem) for cut/awk.
        for line in (header, *cells):
            click.echo("\t".join(c.replace("\t", " ") for c in line))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{len(rows)} problems")
    for i, col in enumerate(header):
        # Ids and suite names are never cut or wrapped: they are what a user types next.
        widest = max([len(col), *(len(c[i]) for c in cells)])
        table.add_column(col, justify="right" if i >= 3 else "left",
                         no_wrap=i < 2, min_width=widest if i < 2 else None)
    for c in cells:
        table.add_row(*c)
    Console().print(table)


@problems.command("show")
@click.argument("problem")
@json_option
def show(problem: str, as_json: bool) -> None:
    """Print a problem file (canonical JSON) or, without --json, a short summary.

    \b
    Example:
      hintbench problems show spiral                    # -> spiral (handcrafted): Spiral
      hintbench problems show spiral --json             # -> "id": "spiral"
    """
    p = resolve_problem(problem)
    if as_json:
        click.echo(dump_problem(p), nl=False)
        return
    from benchmark.geometry.numbers import format_decimal

    def poly(vs):  # type: ignore[no-untyped-def]
        return "[" + ", ".join(f"({format_decimal(x)}, {format_decimal(y)})" for x, y in vs) + "]"

    click.echo(f"{p.id} ({p.suite}): {p.name}")
    click.echo(f"  start set: {poly(p.init.vertices)}")
    click.echo(f"  goal set:  {poly(p.goal.vertices)}")
    click.echo(f"  workspace: {poly(p.workspace.vertices)}")
    for i, o in enumerate(p.obstacles, 1):
        click.echo(f"  obstacle {i}: {poly(o.vertices)}")
    if p.difficulty:
        d = p.difficulty
        click.echo(f"  oracle: {d.get('oracle_segments')} segments, length "
                   f"{d.get('oracle_length')}; fewest segments {d.get('fewest_segments')}")
    for w in p.warnings:
        click.echo(f"  note: {w}")


@problems.command("render")
@click.argument("problem")
@click.option("--path", "path_text", help="Optional path to draw, as JSON '[[x, y], ...]'.")
@click.option("--out", required=True, type=click.Path(dir_okay=False),
              help="Output file, .png or .svg.")
def render(problem: str, path_text: str | None, out: str) -> None:
    """Draw the map as in the paper's figures: start blue, goal green, obstacles red.

    \b
    Example:
      hintbench problems render maze --out maze.png     # -> maze.png
      hintbench problems render easy --out easy.svg --path '[[0.5, 0.5], [4.5, 4.5]]'
    """
    from benchmark.render import render_problem

    p = resolve_problem(problem)
    path = parse_path(path_text) if path_text else None
    verdict = check_path(p, path) if path else None
    if Path(out).suffix.lower() not in (".png", ".svg"):
        raise BadInputError(f"--out must end in .png or .svg (got {out})")
    render_problem(p, out, path=path, verdict=verdict)
    click.echo(out)


@problems.command("generate")
@click.option("--obstacles", "k", type=click.IntRange(1, 10), required=True,
              help="Obstacles per problem (1..10).")
@click.option("--count", type=click.IntRange(1, 10_000), required=True, help="How many problems.")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), required=True, help="Generator seed.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Output folder.")
def generate(k: int, count: int, seed: int, out: str) -> None:
    """Generate random problems with hintbench's seeded generator (byte-reproducible).

    The shipped `random` suite is `--count 20 --seed K` for each K = 1..5.

    \b
    Example:
      hintbench problems generate --obstacles 3 --count 20 --seed 3 --out k3   # -> wrote 20
    """
    from benchmark.problems.generator import generate_to_dir

    written = generate_to_dir(k, count, seed, Path(out))
    click.echo(f"wrote {len(written)} problem file(s) to {out}")
