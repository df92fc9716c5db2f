"""`hintbench check`: the checker's verdict on one path, or a batch of paths."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from typing import Any, BinaryIO

import click

from benchmark.checker import check_path, parse_path
from benchmark.checker.verdict import Verdict
from benchmark.cli.options import engine_option, json_option, no_workspace_option
from benchmark.errors import BadInputError, HintbenchError
from benchmark.geometry.numbers import NumberError, format_exact, loads_path_numbers
from benchmark.limits import MAX_PATHS_LINE_BYTES
from benchmark.problems.suites import resolve_problem
from benchmark.text import clip


def _print_verdict(problem_id: str, verdict: Verdict) -> None:
    mark = "VALID" if verdict.valid else "INVALID"
    click.echo(f"{problem_id}: {mark} ({verdict.n_segments} segment(s), "
               f"workspace check {'on' if verdict.workspace_check else 'off'})")
    click.echo(f"  starts in start set: {'yes' if verdict.starts_in_init else 'NO'}")
    click.echo(f"  ends in goal set:    {'yes' if verdict.ends_in_goal else 'NO'}")
    for c in verdict.collisions:
        hits = ", ".join(
            f"obstacle {h.obstacle + 1} (witness point ({format_exact(h.witness[0])}, "
            f"{format_exact(h.witness[1])}))"
            for h in c.hits
        )
        click.echo(f"  segment {c.segment + 1} collides with {hits}")
    if verdict.outside_workspace:
        idx = ", ".join(str(i + 1) for i in verdict.outside_workspace)
        click.echo(f"  waypoint(s) outside the workspace: {idx}")
    click.echo(f"  correct prefix: {len(verdict.prefix)} waypoint(s)")
    click.echo("  (numbers above count from 1; --json gives 0-based indices)")


def _open_batch(paths_file: str) -> BinaryIO:
    if paths_file == "-":
        return sys.stdin.buffer
    try:
        return open(paths_file, "rb")  # noqa: SIM115 - closed by _batch
    except OSError as exc:
        raise BadInputError(f"cannot read --paths-file {clip(paths_file)}: {exc.strerror}") \
            from None


def _lines(fh: BinaryIO) -> Iterator[tuple[int, bytes | None, int]]:
    """(line number, the line or None when it is over MAX_PATHS_LINE_BYTES, its length): a
    long line is skipped in chunks, never held whole (parsing costs ~35x a line's size)."""
    lineno = 0
    while True:
        raw = fh.readline(MAX_PATHS_LINE_BYTES + 1)
        if not raw:
            return
        lineno += 1
        if len(raw) <= MAX_PATHS_LINE_BYTES or raw.endswith(b"\n"):
            yield lineno, raw, len(raw)
            continue
        length = len(raw)
        while not raw.endswith(b"\n"):
            raw = fh.readline(1 << 20)
            if not raw:
                break
            length += len(raw)
        yield lineno, None, length


def _problem_of(line: str) -> Any:
    """The line's "problem", read without its numbers, for the error line of a line whose
    numbers are refused."""
    try:
        item = json.loads(line, parse_float=str, parse_int=str, parse_constant=str)
    except (ValueError, RecursionError):
        return None
    ref = item.get("problem") if isinstance(item, dict) else None
    return ref if isinstance(ref, str) else None


def _batch(fh: BinaryIO, engine: str, workspace_check: bool, *, interactive: bool) -> None:
    """One JSON line out per line in. Reading stdin (`interactive`), each line is flushed as it
    is answered, for a caller that waits for it; reading a file, output is buffered (flushing
    every line cost more than checking it) and flushed every 256 lines and at the end."""
    cache: dict[str, Any] = {}
    out_stream = sys.stdout  # (click.get_text_stream is deprecated in click 8.2)
    written = 0

    def emit(out: dict[str, Any]) -> None:
        nonlocal written
        out_stream.write(json.dumps(out, sort_keys=True) + "\n")
        written += 1
        if interactive or written % 256 == 0:
            out_stream.flush()

    try:
        _batch_lines(fh, engine, workspace_check, cache, emit)
    finally:
        out_stream.flush()


def _batch_lines(fh: BinaryIO, engine: str, workspace_check: bool, cache: dict[str, Any],
                 emit: Any) -> None:
    with fh:
        for lineno, raw, length in _lines(fh):
            out: dict[str, Any]
            if raw is None:
                out = {"problem": None, "line": lineno,
                       "error": f"the line is {length:,} bytes; at most "
                                f"{MAX_PATHS_LINE_BYTES:,} are read"}
                emit(out)
                continue
            if not raw.strip():
                continue  # blank lines are skipped, so files may end with one
            problem_ref: Any = None
            line = ""
            try:
                try:
                    line = raw.decode("utf-8")
                except UnicodeDecodeError:
                    raise BadInputError("the line is not valid UTF-8") from None
                try:
                    item = loads_path_numbers(line)
                except NumberError:
                    problem_ref = _problem_of(line)
                    raise
                if not isinstance(item, dict) or "problem" not in item or "path" not in item:
                    raise BadInputError('each line is {"problem": ID-or-file, "path": [[x, y], ...]}')
                problem_ref = item["problem"]
                if not isinstance(problem_ref, str):
                    raise BadInputError("problem must be an id or a .json file path")
                if problem_ref not in cache:
                    cache[problem_ref] = resolve_problem(problem_ref)
                problem = cache[problem_ref]
                verdict = check_path(problem, parse_path(item["path"]), engine=engine,
                                     workspace_check=workspace_check)
                out = {"problem": problem_ref, "engine": engine, **verdict.to_json()}
            except (HintbenchError, NumberError, ValueError) as exc:
                out = {"problem": problem_ref, "line": lineno, "error": str(exc)}
            emit(out)


@click.command()
@click.argument("problem", required=False)
@click.option("--path", "path_text", help="The path as JSON: '[[x, y], ...]' (exact decimals).")
@click.option("--paths-file", type=str, help="Batch mode: JSONL of {problem, path}; '-' = stdin.")
@engine_option
@no_workspace_option
@json_option
def check(problem: str | None, path_text: str | None, paths_file: str | None, engine: str,
          no_workspace: bool, as_json: bool) -> None:
    """Check a path against a problem and print the verdict.

    PROBLEM is a shipped id or a problem file ending in .json. Exits 0 whenever the check ran,
    whatever the verdict. In batch mode every input line gets one output line, in order; a bad
    line gets {"problem": ..., "error": ...} and the batch goes on.

    \b
    Example:
      hintbench check easy --path '[[0.5, 0.5], [1.5, 1.5], [3.5, 1.5], [4.5, 4.5]]'  # -> VALID
      hintbench check easy --path '[[0.5, 0.5], [4.5, 4.5]]' --engine z3   # -> INVALID
      echo '{"problem": "maze", "path": [[0.5, 3.5]]}' | hintbench check --paths-file - --json
    """
    workspace_check = not no_workspace
    if paths_file is not None:
        if problem is not None or path_text is not None:
            raise BadInputError("--paths-file takes neither PROBLEM nor --path")
        fh = _open_batch(paths_file)  # a missing file is named before anything else
        if not as_json:
            fh.close()
            raise BadInputError("batch mode prints JSON lines; add --json")
        _batch(fh, engine, workspace_check, interactive=paths_file == "-")
        return
    if problem is None or path_text is None:
        raise BadInputError("give PROBLEM and --path '[[x, y], ...]' (or --paths-file F --json)")
    prob = resolve_problem(problem)
    verdict = check_path(prob, parse_path(path_text), engine=engine,
                         workspace_check=workspace_check)
    if as_json:
        click.echo(json.dumps({"problem": problem, "engine": engine, **verdict.to_json()},
                              sort_keys=True, indent=2))
    else:
        _print_verdict(prob.id, verdict)
