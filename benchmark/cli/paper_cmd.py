"""`hintbench paper-tables`: the paper's four result tables, as transcribed package data."""

from __future__ import annotations

import json

import click

from benchmark.cli.options import json_option


def _value(x: float | int | None) -> str:
    return "-" if x is None else str(x)


def format_paper_tables() -> str:
    """The tables as plain text, in the paper's layout (S%, N, PL per model), caveats after."""
    from benchmark.paper import load_tables

    data = load_tables()
    lines: list[str] = []
    for table in data.tables:
        lines.append(f"Table {table.number} ({table.label}), preset {table.preset}: "
                     f"{table.caption}")
        width = max(len(r.label_as_printed) for r in table.rows) + 2
        group = 19
        head = "".ljust(width) + "".join(c.model_as_printed[:group - 1].center(group)
                                         for c in table.columns)
        sub = "Problem".ljust(width) + "".join(
            f"{'S%':>5}{'N':>7}{'PL':>7}".center(group) for _ in table.columns)
        lines += [head.rstrip(), sub.rstrip()]
        for row in table.rows:
            cells = "".join(f"{_value(c.s_pct):>5}{_value(c.N):>7}{_value(c.PL):>7}".center(group)
                            for c in row.cells)
            lines.append((row.label_as_printed.ljust(width) + cells).rstrip())
        models = ", ".join(f"{c.model_as_printed} = {c.model}" for c in table.columns)
        lines += [f"models: {models}", ""]
    lines.append(f"PL is in {data.pl_unit}; '-' means no successful episode.")
    lines.append("Caveats:")
    for key in sorted(data.caveats):
        lines.append(f"  [{key}] {data.caveats[key]}")
    return "\n".join(lines) + "\n"


@click.command("paper-tables")
@json_option
def paper_tables(as_json: bool) -> None:
    """Print the paper's result tables (Tables I-IV), with their units and caveats.

    The cells are transcribed from the paper's LaTeX source: S%, N and PL per model, "-" as
    null. PL is in waypoints, the unit the paper's framework counted.

    \b
    Example:
      hintbench paper-tables                # -> Table I
      hintbench paper-tables --json         # -> "model_as_printed"
    """
    from benchmark.paper.tables import raw_tables

    if as_json:
        click.echo(json.dumps(raw_tables(), indent=2, sort_keys=True, ensure_ascii=False))
    else:
        click.echo(format_paper_tables(), nl=False)
