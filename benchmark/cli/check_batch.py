"""`hintbench check --paths-file F --json`: one JSON verdict line out per path line in.

Lines are answered in chunks of `CHUNK_LINES`. With `jobs` > 1 and a file of at least
`PARALLEL_MIN_BYTES`, `jobs - 1` worker processes (`recording.pools.forking_pool`: forks of this
process where that is safe) answer chunks while this process answers others; each chunk's
answers are written in input order, once every chunk before it is written, so the output is
the same bytes whichever process answered (tested). Reading stdin, every line is answered and
flushed as it arrives, for a caller that waits for it.
"""

from __future__ import annotations

import json
import os
import sys
import zlib
from collections.abc import Callable, Iterator
from fractions import Fraction
from typing import Any, BinaryIO, TextIO

from benchmark.checker import check_parsed_path, path_of_loaded
from benchmark.checker.verdict import Verdict
from benchmark.errors import BadInputError, HintbenchError
from benchmark.geometry.numbers import NumberError, format_exact, loads_path_numbers
from benchmark.limits import MAX_PATHS_LINE_BYTES
from benchmark.problems.suites import resolve_problem

Line = tuple[int, bytes | None, int]  # (line number, the line or None when too long, length)
Chunk = tuple[int, list[Line]]  # (its place in the input, from 0; its lines)

CHUNK_LINES = 256
# Chunks queued per worker: enough that it never waits while this process answers one of its
# own (a chunk is ~50 ms here), few enough that the output waits little for the oldest.
IN_FLIGHT = 3
# Answered chunks held here, at most, while the oldest is still with a worker.
READY_AHEAD = 16
# Below this size (about 1,000 lines of 10 waypoints, 0.2 s of checking) a file is answered
# here alone: where the workers come from a fork server (it imports the checker: ~0.3 s of the
# other core), or each worker spends much of its share resolving problems, they would save
# little or nothing.
PARALLEL_MIN_BYTES = 256 * 1024
_MODULES = ("benchmark.cli.check_batch",)


def read_lines(fh: BinaryIO) -> Iterator[Line]:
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


def answer(line: Line, engine: str, workspace_check: bool, problems: dict[str, Any],
           radius: Fraction | None = None) -> str | None:
    """The JSON output line (no newline) for one input line, None for a blank one. `problems`
    remembers each problem reference's problem once resolved (a reference that fails to
    resolve is tried again, and fails again, on each of its lines)."""
    lineno, raw, length = line
    out: dict[str, Any]
    if raw is None:
        out = {"problem": None, "line": lineno,
               "error": f"the line is {length:,} bytes; at most {MAX_PATHS_LINE_BYTES:,} are read"}
        return json.dumps(out, sort_keys=True)
    if not raw.strip():
        return None  # blank lines are skipped, so files may end with one
    problem_ref: Any = None
    try:
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise BadInputError("the line is not valid UTF-8") from None
        try:
            item = loads_path_numbers(text)
        except NumberError:
            problem_ref = _problem_of(text)
            raise
        if not isinstance(item, dict) or "problem" not in item or "path" not in item:
            raise BadInputError('each line is {"problem": ID-or-file, "path": [[x, y], ...]}')
        problem_ref = item["problem"]
        if not isinstance(problem_ref, str):
            raise BadInputError("problem must be an id or a .json file path")
        if problem_ref not in problems:
            problems[problem_ref] = resolve_problem(problem_ref)
        verdict = check_parsed_path(problems[problem_ref], path_of_loaded(item["path"]),
                                    engine=engine, workspace_check=workspace_check,
                                    radius=radius)
        return verdict_line(problem_ref, engine, verdict)
    except (HintbenchError, NumberError, ValueError) as exc:
        out = {"problem": problem_ref, "line": lineno, "error": str(exc)}
    return json.dumps(out, sort_keys=True)


def verdict_line(problem_ref: str, engine: str, verdict: Verdict) -> str:
    """`json.dumps({"problem": problem_ref, "engine": engine, **verdict.to_json()},
    sort_keys=True)`, written directly: building the dictionaries and encoding them cost more
    than the check of a short path. The same text for every verdict (tests/test_check_batch.py
    compares them); the exact numbers' text (digits, "-", "." and "/") needs no escaping.
    A disc robot's verdict (radius > 0, rare in a batch) takes the plain route."""
    if verdict.radius:
        return json.dumps({"problem": problem_ref, "engine": engine, **verdict.to_json()},
                          sort_keys=True)
    fmt = format_exact
    collisions = ", ".join(
        '{"hits": [' + ", ".join(
            f'{{"obstacle": {h.obstacle}, "witness": ["{fmt(h.witness[0])}", '
            f'"{fmt(h.witness[1])}"]}}' for h in c.hits) + f'], "segment": {c.segment}}}'
        for c in verdict.collisions)
    prefix = ", ".join(f'["{fmt(x)}", "{fmt(y)}"]' for x, y in verdict.prefix)
    first = "null" if verdict.first_collision is None else str(verdict.first_collision)
    outside = ", ".join(map(str, verdict.outside_workspace))
    return (f'{{"collisions": [{collisions}], "ends_in_goal": {_BOOL[verdict.ends_in_goal]}, '
            f'"engine": {json.dumps(engine)}, "first_collision": {first}, '
            f'"n_segments": {verdict.n_segments}, "outside_workspace": [{outside}], '
            f'"prefix": [{prefix}], "problem": {json.dumps(problem_ref)}, '
            f'"starts_in_init": {_BOOL[verdict.starts_in_init]}, '
            f'"valid": {_BOOL[verdict.valid]}, '
            f'"workspace_check": {_BOOL[verdict.workspace_check]}}}')


_BOOL = {True: "true", False: "false"}


def answer_chunk(lines: list[Line], engine: str, workspace_check: bool,
                 problems: dict[str, Any], radius: Fraction | None = None) -> str:
    """The output of a chunk's lines: one line each, blank ones left out."""
    answers = [answer(line, engine, workspace_check, problems, radius) for line in lines]
    return "".join(a + "\n" for a in answers if a is not None)


def _chunked(lines: Iterator[Line]) -> Callable[[], Chunk | None]:
    """A source of the input's chunks, in order, then None."""
    place = 0

    def next_chunk() -> Chunk | None:
        nonlocal place
        chunk = [line for _, line in zip(range(CHUNK_LINES), lines, strict=False)]
        if not chunk:
            return None
        place += 1
        return place - 1, chunk

    return next_chunk


def run_batch(fh: BinaryIO, engine: str, workspace_check: bool, *, interactive: bool,
              jobs: int = 1, out: TextIO | None = None,
              log: Callable[[str], None] = lambda _m: None,
              radius: Fraction | None = None) -> None:
    """Answer every line of `fh` on `out` (default stdout), in order. Interactive (stdin):
    each line is flushed as it is answered. Otherwise output is written a chunk at a time
    (flushing every line cost more than checking it), by this process and `jobs - 1` workers
    when the file is large enough."""
    out = out if out is not None else sys.stdout  # (click.get_text_stream is deprecated)
    problems: dict[str, Any] = {}
    with fh:
        try:
            if interactive:
                for line in read_lines(fh):
                    text = answer(line, engine, workspace_check, problems, radius)
                    if text is not None:
                        out.write(text + "\n")
                        out.flush()
                return
            source = _chunked(read_lines(fh))
            if jobs > 1 and _size(fh) >= PARALLEL_MIN_BYTES:
                _shared(source, jobs - 1, engine, workspace_check, problems, out, log, radius)
                return
            while (chunk := source()) is not None:
                out.write(answer_chunk(chunk[1], engine, workspace_check, problems, radius))
                out.flush()
        finally:
            out.flush()


def _size(fh: BinaryIO) -> int:
    try:
        return os.fstat(fh.fileno()).st_size
    except (OSError, ValueError, AttributeError):
        return 0


def _shared(source: Callable[[], Chunk | None], workers: int, engine: str,
            workspace_check: bool, problems: dict[str, Any], out: TextIO,
            log: Callable[[str], None], radius: Fraction | None = None) -> None:
    """Answer the chunks here and in `workers` workers (IN_FLIGHT chunks each at a time), writing
    each chunk's answers once every chunk before it is written."""
    from concurrent.futures import FIRST_COMPLETED, Future, wait

    from benchmark.recording.pools import forking_pool

    def here(chunk: Chunk) -> str:
        return answer_chunk(chunk[1], engine, workspace_check, problems, radius)

    in_flight: dict[int, tuple[Chunk, Future[bytes]]] = {}
    ready: dict[int, str] = {}
    exhausted = pool_broken = False

    def collect(place: int) -> None:
        chunk, future = in_flight.pop(place)
        try:
            ready[place] = zlib.decompress(future.result()).decode("utf-8")
        except Exception as exc:  # noqa: BLE001 - the chunk is answered here instead
            log(f"a check worker failed ({type(exc).__name__}: {exc}); its lines are checked "
                "here")
            ready[place] = here(chunk)

    # The checker (numpy with it) is imported before the fork, so no worker imports it again.
    # The workers start at once, each resolving the problems it meets, rather than after this
    # process answered a first chunk to fill caches a fork would share: the ~0.1 s of resolving
    # the shipped problems then runs on both cores at once, not on one while the other waits
    # (measured 2026-12-15: 0-15% less wall time in 5 of 6 alternating rounds, 5% more in one).
    import benchmark.checker.exact  # noqa: F401
    written = 0
    with forking_pool(workers, _MODULES, _init_worker, (engine, workspace_check, radius)) as pool:
        while True:
            for place in [p for p, (_c, f) in in_flight.items() if f.done()]:
                collect(place)  # first, so that the top-up below refills what they freed
            while not (exhausted or pool_broken) and len(in_flight) < IN_FLIGHT * workers:
                chunk = source()
                if chunk is None:
                    exhausted = True
                    break
                try:
                    in_flight[chunk[0]] = (chunk, pool.submit(_worker_chunk, chunk))
                except Exception as exc:  # noqa: BLE001 - a broken pool: the rest is done here
                    log(f"the check workers stopped ({type(exc).__name__}: {exc}); the rest "
                        "is checked here")
                    pool_broken = True
                    ready[chunk[0]] = here(chunk)
            while written in ready:
                out.write(ready.pop(written))
                out.flush()
                written += 1
            if exhausted and not in_flight and not ready:
                return
            if len(ready) >= READY_AHEAD and written in in_flight:
                # The oldest chunk is still with a worker: wait for it rather than keep more
                # answers here (the memory a slow worker could make this process hold).
                wait([in_flight[written][1]])
                continue
            chunk = None if exhausted else source()
            if chunk is not None:  # the workers are busy: answer the next chunk here
                ready[chunk[0]] = here(chunk)
                continue
            exhausted = True
            if in_flight:  # nothing left to take: wait for a worker
                wait([f for _c, f in in_flight.values()], return_when=FIRST_COMPLETED)


_state: dict[str, Any] = {}


def _init_worker(engine: str, workspace_check: bool, radius: Fraction | None = None) -> None:
    """A worker's settings, and its own table of resolved problems."""
    _state.update(engine=engine, workspace_check=workspace_check, problems={}, radius=radius)


def _worker_chunk(chunk: Chunk) -> bytes:
    """In a worker: the chunk's output, compressed. Uncompressed (~150 KB) it would not fit the
    result pipe's buffer (64 KB on Linux), so the worker would wait for this process to read it,
    and this process reads between its own steps: ~15 ms lost a chunk. zlib at level 1 makes it
    ~5x smaller in ~1 ms."""
    text = answer_chunk(chunk[1], _state["engine"], _state["workspace_check"], _state["problems"],
                        _state["radius"])
    return zlib.compress(text.encode("utf-8"), 1)
