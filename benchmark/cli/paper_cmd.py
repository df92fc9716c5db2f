"""`hintbench paper-tables`: the paper's four result tables, as transcribed package data."""

from __future__ import annotations

import json
from pathlib import Path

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


@click.command("import-paper-runs")
@click.option("--runs", "runs_file", required=True,
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="paper_runs_full.jsonl: every stored episode of the framework's two runs.")
@click.option("--out", default=Path("transcribed"), show_default=True,
              type=click.Path(file_okay=False, path_type=Path),
              help="Folder of transcribed runs: one run directory per framework run.")
@click.option("--force", is_flag=True, help="Replace run directories that exist.")
def import_paper_runs(runs_file: Path, out: Path, force: bool) -> None:
    """Import the paper's own stored LLM runs as transcribed runs, re-checked exactly.

    Every stored proposal is re-checked twice (the framework's semantics, and with the
    workspace checked); outcomes, N and PL are recomputed, the framework's kept beside them,
    and every disagreement listed. The problems are the shipped paper-random suite. The same
    input gives byte-identical output. See docs/paper-runs.md.

    \b
    Example:
      hintbench import-paper-runs --runs ../shared/reference/paper_runs_full.jsonl --out transcribed
    """
    from benchmark.errors import BadInputError
    from benchmark.paper.transcripts import RUNS, TranscriptError, import_run, load_jsonl
    from benchmark.problems.suites import load_suite, suite_hash
    from benchmark.runs.manifest import problems_hash
    from benchmark.runs.rundir import RunDir

    try:
        lines = load_jsonl(runs_file)
    except (OSError, TranscriptError) as exc:
        raise BadInputError(f"--runs {runs_file.name}: {exc}") from None
    problems = load_suite("paper-random")
    by_id = {p.id: p for p in problems}
    for meta in RUNS.values():
        target = out / meta["run_id"]
        if target.exists() and not force:
            raise BadInputError(f"{target} exists; pass --force to replace it")
    for name, meta in RUNS.items():
        try:
            doc, transcripts = import_run(name, lines, by_id, problems_hash(problems),
                                          suite_hash("paper-random"),
                                          f"{runs_file.name} (the paper's public framework, "
                                          "transcribed in hintbench's reference data)")
        except (TranscriptError, KeyError, TypeError, ValueError) as exc:
            raise BadInputError(f"--runs {runs_file.name}: {name}: {exc}") from None
        target = out / meta["run_id"]
        if target.exists():
            import shutil

            shutil.rmtree(target)
        rd = RunDir(target)
        for t in transcripts:
            rd.write_episode(t)
        rd.write_run(doc)
        info = doc["transcribed"]
        click.echo(f"wrote {target}: {len(transcripts)} episodes, "
                   f"{info['episodes_recheckable']} re-checkable, "
                   f"{info['proposals_rechecked']} proposals re-checked, "
                   f"{len(info['disagreements'])} verdict(s) changed by exact arithmetic")
