"""Fine-tuning data from the oracle planner: `build_dataset` (pure) and `write_dataset`.

The dataset is a set of files, built in memory as `{relative path: bytes}` and then written:

* `train.jsonl`, `validation.jsonl`: OpenAI chat fine-tuning JSONL. Each line is
  `{"messages": [user, assistant]}` and nothing else: the benchmark's exact initial prompt
  (protocol `paper`, workspace stated) as the user message, the solution as the assistant
  message (`path-only`: the answer line `new_path = [...]`; `explained`: a short explanation
  from `benchmark.finetune.explain`, then the answer line).
* `problems/<id>.json`: every problem, as a canonical problem file.
* `dataset.json`: the manifest (seed, count, generator parameters, template hash, sha256 of
  every other file, each JSONL line's problem file, token estimates).

Problems. Example i (0-based) has K = 1 + i % 10 obstacles, so the counts cycle 1..10 and a
count of 200 gives 20 problems per K. The problems with K obstacles are the stream
`generate(K, n, seed_K)` of the random generator, with `seed_K` the first 8 bytes (big-endian)
of sha256("hintbench-finetune:<seed>:<K>"). The evaluation suites use small seeds (the `random`
suite is `generate(K, 20, seed=K)`), so these streams are unrelated to theirs; on top of that a
draw whose geometry hash equals that of any shipped problem (or of an earlier draw) is skipped,
as is a draw whose solution does not survive rounding; the next draw of the same stream takes
its place. Skips are listed in the manifest.

Solutions. The oracle planner's shortest path (workspace containment on), every coordinate
rounded half-even to 2 decimals, consecutive repeats dropped, then re-verified exactly by the
checker; when the rounded path fails, the planner runs again with twice the clearance it used,
up to `MAX_SOLVES` times.

Recipe options (`docs/finetune.md`; each changes nothing at its default, so the shipped dataset
keeps its bytes): `feedback_turns` N > 0 adds, after each problem's line, its feedback examples
(`benchmark.finetune.feedback`: up to N wrong proposals and the loop's own feedback on them,
shaped by `protocol`); `endpoints="varied"` draws the problems from
`generator.generate_varied` (a start and a goal square per problem) on streams of their own
(`varied_seed`). The manifest's `options` holds the non-default ones, and then each line's row
says its `kind` (`initial` or `feedback`), its wrong paths and its `turns`.

Bytes are deterministic: JSON with sorted keys and `ensure_ascii=False` (UTF-8; the text is
ASCII today), JSONL lines compact, the manifest indented by 2, every file ending in a newline, no
timestamps and no absolute paths.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from decimal import ROUND_HALF_EVEN, Decimal
from fractions import Fraction
from pathlib import Path
from typing import Any

from benchmark import BENCHMARK_VERSION
from benchmark.checker import check_path
from benchmark.errors import BadInputError, PlannerError
from benchmark.fileio import write_bytes_atomic
from benchmark.finetune.explain import explain
from benchmark.finetune.feedback import (
    FREE_SPACE_SLICES,
    MAX_FEEDBACK_TURNS,
    PROTOCOLS,
    WRONG_KINDS,
    WrongPath,
    feedback_conversations,
    initial_content,
    wrong_paths,
)
from benchmark.geometry.numbers import format_decimal, round_half_even
from benchmark.geometry.polygon import Point
from benchmark.jsonio import JsonDepthError, loads_json
from benchmark.planner import path_length, solve
from benchmark.problems import generator
from benchmark.problems.io import dump_problem
from benchmark.problems.model import SUITES, Problem
from benchmark.problems.suites import load_suite
from benchmark.prompts.parser import format_path
from benchmark.prompts.render import template_hash
from benchmark.runs.config import parse_hints

DATASET_KIND = "hintbench-finetune-dataset"
DATASET_SCHEMA_VERSION = 1
STYLES = ("path-only", "explained")
OBSTACLE_COUNTS = tuple(range(1, 11))  # K = 1 + i % 10
ANSWER_DECIMALS = 2
MAX_SOLVES = 4  # the planner's clearance: as it chose, then doubled up to 3 times
MAX_SKIPS_PER_K = 1000  # safety valve: skips are rare, so hitting it means a bug
MANIFEST = "dataset.json"
TRAIN = "train.jsonl"
VALIDATION = "validation.jsonl"
PROBLEMS_DIR = "problems"
SEED_PREFIX = "hintbench-finetune"
VARIED_SEED_PREFIX = "hintbench-finetune-varied"  # its own tag: never a fixed stream's seed
ENDPOINTS = ("fixed", "varied")
# `--robot disc` (issue 31): problems of `generator.generate_disc` (each with a radius drawn
# from 0.1, 0.25, 0.5, 1, the random-r suite's rule) on streams of their own tag.
ROBOTS = ("point", "disc")
DISC_SEED_PREFIX = "hintbench-finetune-disc"


def obstacles_for(index: int) -> int:
    """The obstacle count of example `index` (0-based): 1 + index % 10."""
    return OBSTACLE_COUNTS[index % len(OBSTACLE_COUNTS)]


def derived_seed(seed: int, obstacles: int) -> int:
    """The generator seed for the K-obstacle problems of dataset seed `seed` (64 bits)."""
    digest = hashlib.sha256(f"{SEED_PREFIX}:{seed}:{obstacles}".encode()).digest()
    return int.from_bytes(digest[:8], "big")


def varied_seed(seed: int, obstacles: int) -> int:
    """As `derived_seed`, for the `--endpoints varied` streams (tag `VARIED_SEED_PREFIX`)."""
    digest = hashlib.sha256(f"{VARIED_SEED_PREFIX}:{seed}:{obstacles}".encode()).digest()
    return int.from_bytes(digest[:8], "big")


def disc_seed(seed: int, obstacles: int) -> int:
    """As `derived_seed`, for the `--robot disc` streams (tag `DISC_SEED_PREFIX`)."""
    digest = hashlib.sha256(f"{DISC_SEED_PREFIX}:{seed}:{obstacles}".encode()).digest()
    return int.from_bytes(digest[:8], "big")


def validation_size(count: int, fraction: Decimal) -> int:
    """round(count x fraction), the exact product rounded half to even."""
    return int((Decimal(count) * fraction).to_integral_value(rounding=ROUND_HALF_EVEN))


def stratified_allocation(sizes: dict[int, int], n_val: int) -> dict[int, int]:
    """Validation examples per stratum, proportional to its size (largest remainders).

    Quotas n_val * size / total are exact; each stratum gets the floor of its quota, and the
    examples left over go to the largest remainders, ties to the smaller obstacle count.
    """
    total = sum(sizes.values())
    if total == 0:
        return {k: 0 for k in sizes}
    quotas = {k: Fraction(n_val * n, total) for k, n in sizes.items()}
    out = {k: math.floor(q) for k, q in quotas.items()}
    left = n_val - sum(out.values())
    for k in sorted(sizes, key=lambda k: (-(quotas[k] - out[k]), k))[:left]:
        out[k] += 1
    return out


def evaluation_hashes() -> dict[str, str]:
    """Geometry hash -> id of every problem of every shipped suite."""

    return {p.geometry_hash(): p.id for suite in SUITES for p in load_suite(suite)}


@dataclass(frozen=True)
class Answer:
    """A rounded, re-verified solution and how it was found."""

    path: tuple[Point, ...]
    clearance: Fraction  # the planner's clearance for the path that survived rounding
    solves: int  # planner runs it took


def _round_path(path: tuple[Point, ...]) -> tuple[Point, ...]:
    out: list[Point] = []
    for x, y in path:
        p = (round_half_even(x, ANSWER_DECIMALS), round_half_even(y, ANSWER_DECIMALS))
        if not out or out[-1] != p:
            out.append(p)
    return tuple(out)


def answer_path(problem: Problem) -> Answer:
    """The oracle's shortest path rounded to 2 decimals and checked exactly (workspace on).

    Raises PlannerError when no clearance tried gives a rounded path that passes.
    """
    clearance: Fraction | None = None
    for attempt in range(1, MAX_SOLVES + 1):
        solution = solve(problem, workspace_check=True, clearance=clearance)
        rounded = _round_path(solution.path)
        if len(rounded) >= 2 and check_path(problem, rounded, workspace_check=True).valid:
            return Answer(rounded, solution.clearance, attempt)
        clearance = 2 * solution.clearance
    raise PlannerError(f"{problem.id}: no planner path survives rounding to {ANSWER_DECIMALS} "
                       f"decimals (clearance up to {format_decimal(clearance or Fraction(0))})")


@dataclass(frozen=True)
class Example:
    index: int  # i: the example's place in generation order
    obstacles: int  # K = 1 + i % 10
    problem: Problem
    answer: Answer
    user: str | list[dict[str, Any]]
    assistant: str
    wrong: tuple[WrongPath, ...] = ()  # the feedback examples' wrong proposals
    feedback: tuple[list[dict[str, Any]], ...] = ()  # their messages, one list per line


def _problem_id(seed: int, k: int, stream_index: int, width: int, endpoints: str,
                disc: bool = False) -> str:
    middle = ("varied-" if endpoints == "varied" else "") + ("disc-" if disc else "")
    return f"ft-s{seed}-{middle}k{k}-{str(stream_index).rjust(width, '0')}"


def _draws(k: int, needed: int, seed_k: int, forbidden: dict[str, str],
           skipped: list[dict[str, Any]], varied: bool = False,
           disc: bool = False) -> list[tuple[Problem, Answer]]:
    """The first `needed` acceptable draws of stream seed_k (skips appended to `skipped`)."""
    accepted: list[tuple[Problem, Answer]] = []
    seen = dict(forbidden)
    length = needed
    position = 0
    problems: list[Problem] = []
    while len(accepted) < needed:
        if position >= len(problems):
            if length - needed > MAX_SKIPS_PER_K:
                raise RuntimeError(f"K={k}: more than {MAX_SKIPS_PER_K} skipped draws")
            make = (generator.generate_disc if disc else generator.generate_varied if varied
                    else generator.generate)
            problems = make(k, length, seed_k)  # a prefix of any longer run
        p = problems[position]
        position += 1
        h = p.geometry_hash()
        reason = None
        if h in seen:
            reason = f"same geometry as {seen[h]}"
        else:
            try:
                accepted.append((p, answer_path(p)))
                seen[h] = f"draw {position - 1} of the same stream"
            except PlannerError as exc:
                reason = str(exc)
        if reason is not None:
            skipped.append({"obstacles": k, "stream_index": position - 1, "reason": reason})
            length += 1
    return accepted


def _assistant_content(problem: Problem, path: tuple[Point, ...], style: str) -> str:
    answer = format_path(path)
    if style == "path-only":
        return answer

    return explain(problem, path, workspace=True) + "\n" + answer


def estimate_tokens(text: str) -> int:
    """A token estimate from characters: ceil(chars / 4). No tokenizer is involved."""
    return (len(text) + 3) // 4


def _text_of(content: str | list[dict[str, Any]]) -> str:
    if isinstance(content, str):
        return content
    return "".join(part.get("text", "") for part in content if part.get("type") == "text")


def jsonl_line(example: Example) -> str:
    """One fine-tuning line: only `messages`, sorted keys, compact, UTF-8."""
    return messages_line([{"role": "user", "content": example.user},
                          {"role": "assistant", "content": example.assistant}])


def messages_line(messages: list[dict[str, Any]]) -> str:
    """A JSONL line holding only `messages`, sorted keys, compact, UTF-8."""
    return json.dumps({"messages": messages}, sort_keys=True, ensure_ascii=False,
                      separators=(",", ":"))


def _lines(e: Example) -> list[tuple[str, list[dict[str, Any]]]]:
    """The example's lines in file order: (kind, messages)."""
    first: list[dict[str, Any]] = [{"role": "user", "content": e.user},
                                   {"role": "assistant", "content": e.assistant}]
    return [("initial", first)] + [("feedback", m) for m in e.feedback]


def _message_tokens(messages: list[dict[str, Any]]) -> dict[str, int]:
    """Estimated tokens: user text, trained assistant text, untrained (weight 0) text."""
    out = {"user": 0, "assistant": 0, "untrained": 0}
    for m in messages:
        n = estimate_tokens(_text_of(m["content"]))
        key = "user" if m["role"] == "user" else "untrained" if m.get("weight") == 0 else "assistant"
        out[key] += n
    return out


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def default_name(count: int, seed: int, style: str, preset: str,
                 options: dict[str, Any] | None = None) -> str:
    name = f"ft-{count}-seed{seed}"
    if style != "path-only":
        name += f"-{style}"
    options = options or {}
    if options.get("endpoints") == "varied":
        name += "-varied"
    if options.get("robot") == "disc":
        name += "-disc"
    if options.get("feedback_turns"):
        name += f"-fb{options['feedback_turns']}"
    if options.get("protocol"):
        name += f"-{options['protocol']}"
    if preset != "text":
        name += "-hints-" + preset.replace(",", "-").replace("_", "-")
    return name


def _check_options(feedback_turns: int, endpoints: str, protocol: str,
                   robot: str = "point") -> dict[str, Any]:
    """The recipe options that differ from their defaults (what the manifest records)."""
    if isinstance(feedback_turns, bool) or not isinstance(feedback_turns, int) or not (
            0 <= feedback_turns <= MAX_FEEDBACK_TURNS):
        raise BadInputError(f"--feedback-turns must be between 0 and {MAX_FEEDBACK_TURNS} (one "
                            f"per kind of wrong path), got {feedback_turns!r}")
    if endpoints not in ENDPOINTS:
        raise BadInputError(f"--endpoints must be one of {', '.join(ENDPOINTS)}, got {endpoints!r}")
    if protocol not in PROTOCOLS:
        raise BadInputError(f"--protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
    if robot not in ROBOTS:
        raise BadInputError(f"--robot must be one of {', '.join(ROBOTS)}, got {robot!r}")
    if robot == "disc" and endpoints != "fixed":
        raise BadInputError("--robot disc draws the random-r suite's problems, whose start and "
                            "goal are fixed: leave --endpoints out")
    if protocol != "paper" and not feedback_turns:
        raise BadInputError("--protocol shapes only the feedback examples: give --feedback-turns "
                            "N as well, or leave --protocol out")
    options: dict[str, Any] = {}
    if feedback_turns:
        options["feedback_turns"] = feedback_turns
    if endpoints != "fixed":
        options["endpoints"] = endpoints
    if protocol != "paper":
        options["protocol"] = protocol
    if robot != "point":
        options["robot"] = robot
    return options


def build_dataset(count: int, seed: int, *, style: str = "path-only",
                  val_fraction: Decimal | str = "0.1", hints: str = "text", name: str | None = None,
                  progress: Callable[[int, int], None] | None = None, feedback_turns: int = 0,
                  endpoints: str = "fixed", protocol: str = "paper",
                  robot: str = "point") -> dict[str, bytes]:
    """Every file of the dataset, `{relative posix path: bytes}` (dataset.json included)."""

    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 10_000:
        raise BadInputError(f"--count must be between 1 and 10000, got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 1 << 64:
        raise BadInputError(f"--seed must be an integer in [0, 2**64), got {seed!r}")
    if style not in STYLES:
        raise BadInputError(f"--style must be one of {', '.join(STYLES)}, got {style!r}")
    options = _check_options(feedback_turns, endpoints, protocol, robot)
    try:
        fraction = Decimal(str(val_fraction))
    except ArithmeticError:
        raise BadInputError(f"--val-fraction {val_fraction!r} is not a number") from None
    if not fraction.is_finite() or not 0 <= fraction < 1:
        raise BadInputError(f"--val-fraction must be at least 0 and below 1, got {val_fraction}")
    preset, kinds = parse_hints(hints)
    n_val = validation_size(count, fraction)
    if n_val >= count:
        raise BadInputError(f"--val-fraction {val_fraction} leaves no training example")
    name = name or default_name(count, seed, style, preset, options)
    varied = endpoints == "varied"
    disc = robot == "disc"
    stream_seed = disc_seed if disc else varied_seed if varied else derived_seed

    # Problems and answers, per obstacle count, then in example order.
    sizes = {k: sum(1 for i in range(count) if obstacles_for(i) == k) for k in OBSTACLE_COUNTS}
    forbidden = evaluation_hashes()
    skipped: list[dict[str, Any]] = []
    per_k: dict[int, list[tuple[Problem, Answer]]] = {}
    for k in OBSTACLE_COUNTS:
        # Problems with different obstacle counts never share a geometry hash.
        per_k[k] = (_draws(k, sizes[k], stream_seed(seed, k), forbidden, skipped, varied, disc)
                    if sizes[k] else [])
    width = max([2] + [len(str(p.source["index"])) for k in per_k for p, _ in per_k[k]])
    examples: list[Example] = []
    taken = dict.fromkeys(OBSTACLE_COUNTS, 0)
    for i in range(count):
        k = obstacles_for(i)
        raw, answer = per_k[k][taken[k]]
        taken[k] += 1
        stream_index = raw.source["index"]
        pid = _problem_id(seed, k, stream_index, width, endpoints, disc)
        label = ", varied endpoints" if varied else ""
        if disc:
            label += f", disc robot r = {format_decimal(raw.radius)}"
        problem = replace(
            raw, id=pid, suite="finetune",
            name=f"Fine-tuning {k} obstacle{'s' if k > 1 else ''} #{stream_index} "
                 f"(seed {seed}{label})",
            source={**raw.source, "dataset_seed": seed, "example": i})
        assistant = _assistant_content(problem, answer.path, style)
        wrong = tuple(wrong_paths(problem, answer.path, feedback_turns))
        examples.append(Example(
            i, k, problem, answer, initial_content(problem, kinds), assistant, wrong,
            tuple(feedback_conversations(problem, list(wrong), kinds, protocol, assistant))))
        if progress:
            progress(i + 1, count)

    # The split: the last v_K examples of each obstacle count go to validation (a problem's
    # feedback examples go with it, so no validation problem is ever trained on).
    allocation = stratified_allocation(sizes, n_val)
    validation: set[int] = set()
    for k in OBSTACLE_COUNTS:
        stratum = [e.index for e in examples if e.obstacles == k]
        validation.update(stratum[len(stratum) - allocation[k]:] if allocation[k] else [])
    splits = {TRAIN: [e for e in examples if e.index not in validation],
              VALIDATION: [e for e in examples if e.index in validation]}

    files: dict[str, bytes] = {}
    for e in examples:
        files[f"{PROBLEMS_DIR}/{e.problem.id}.json"] = dump_problem(e.problem).encode("utf-8")
    rows = []
    totals: dict[str, dict[str, int]] = {}
    for fname, chosen in splits.items():
        text: list[str] = []
        total = {"user": 0, "assistant": 0, "total": 0, "examples": 0}
        if options:
            total["untrained"] = 0
        for e in chosen:
            for kind, messages in _lines(e):
                text.append(messages_line(messages) + "\n")
                total["examples"] += 1
                t = _message_tokens(messages)
                tokens = {"user": t["user"], "assistant": t["assistant"],
                          "total": t["user"] + t["assistant"] + t["untrained"]}
                if t["untrained"]:
                    tokens["untrained"] = t["untrained"]
                for key, n in tokens.items():
                    total[key] += n
                row = _row(fname, len(text), e, tokens)
                if options:
                    row["kind"] = kind
                    row["turns"] = sum(1 for m in messages if m["role"] == "assistant")
                    if kind == "feedback":
                        row["wrong"] = _wrong_of(e, messages, protocol)
                rows.append(row)
        files[fname] = "".join(text).encode("utf-8")
        totals[fname] = total
    manifest = {
        "schema_version": DATASET_SCHEMA_VERSION,
        "kind": DATASET_KIND,
        "name": name,
        "seed": seed,
        "count": count,
        "style": style,
        "format": "openai-chat-fine-tuning-jsonl",
        "prompt": {"protocol": protocol, "hints_preset": preset, "hints": list(kinds),
                   "workspace_check": True, "images": "image" in kinds,
                   "template_hash": template_hash(), "benchmark_version": BENCHMARK_VERSION},
        "generator": _generator_doc(seed, sizes, varied, skipped),
        "solution": {"planner": "oracle (visibility graph, shortest path)",
                     "decimals": ANSWER_DECIMALS, "rounding": "half-even",
                     "verified": "exact checker, workspace containment on",
                     "retry": f"clearance doubled, at most {MAX_SOLVES} solves"},
        "split": {"val_fraction": str(fraction), "validation": n_val, "train": count - n_val,
                  "rule": "round(count x fraction) validation examples, allocated to obstacle "
                          "counts by largest remainders; the last ones of each count",
                  "validation_per_obstacle_count": {str(k): allocation[k] for k in OBSTACLE_COUNTS
                                                    if sizes[k]}},
        "token_estimate": {"method": "ceil(characters / 4) of each message's text; images not "
                                     "counted; no tokenizer", "files": totals},
        "examples": rows,
        "files": {path: sha256_hex(data) for path, data in sorted(files.items())},
    }
    if options:
        manifest["options"] = options
        token_doc: dict[str, Any] = manifest["token_estimate"]  # type: ignore[assignment]
        token_doc["untrained"] = "weight-0 assistant messages (chat protocol)"
    if feedback_turns:
        manifest["feedback"] = _feedback_doc(examples, feedback_turns, protocol)
    files[MANIFEST] = (json.dumps(manifest, indent=2, sort_keys=True, ensure_ascii=False)
                       + "\n").encode("utf-8")
    return files


def _row(fname: str, line: int, e: Example, tokens: dict[str, int]) -> dict[str, Any]:
    return {
        "file": fname, "line": line, "example": e.index, "obstacles": e.obstacles,
        "problem": f"{PROBLEMS_DIR}/{e.problem.id}.json",
        "geometry_hash": e.problem.geometry_hash(),
        "tokens": tokens,
        "answer": {"segments": len(e.answer.path) - 1,
                   "length": f"{path_length(e.answer.path):.6f}",
                   "clearance": format_decimal(e.answer.clearance),
                   "solves": e.answer.solves},
    }


def _wrong_of(e: Example, messages: list[dict[str, Any]], protocol: str) -> list[str]:
    """The kinds of the wrong paths a feedback line answers (chat: all; paper: its own)."""
    if protocol == "chat":
        return [w.kind for w in e.wrong]
    return [e.wrong[e.feedback.index(messages)].kind]


def _generator_doc(seed: int, sizes: dict[int, int], varied: bool,
                   skipped: list[dict[str, Any]]) -> dict[str, Any]:
    prefix = VARIED_SEED_PREFIX if varied else SEED_PREFIX
    seed_of = varied_seed if varied else derived_seed
    doc: dict[str, Any] = {
        "name": "hintbench", "prng": generator.PRNG_NAME,
        "obstacle_rule": "example i (0-based) has K = 1 + i % 10 obstacles",
        "seed_rule": f"seed_K = first 8 bytes (big-endian) of sha256('{prefix}:<seed>:<K>')",
        "seeds": {str(k): seed_of(seed, k) for k in OBSTACLE_COUNTS if sizes[k]},
        "per_obstacle_count": {str(k): sizes[k] for k in OBSTACLE_COUNTS if sizes[k]},
        "field": "[0, 20]^2", "workspace": "[-2, 22]^2", "start": "[0, 2]^2",
        "goal": "[18, 20]^2", "coordinate_grid": "0.1",
        "tile_overlap": format_decimal(Fraction(generator.TILE_OVERLAP_TENTHS, 10)),
        "excluded": "draws with the geometry of a shipped problem or an earlier draw, and "
                    "draws whose rounded answer fails",
        "skipped": skipped,
    }
    if varied:
        lo, hi = (format_decimal(Fraction(t, 10)) for t in generator.VARIED_CORNER_TENTHS)
        side = format_decimal(Fraction(generator.VARIED_SIDE_TENTHS, 10))
        apart = format_decimal(Fraction(generator.VARIED_MIN_DISTANCE_TENTHS, 10))
        doc.update(function="generate_varied", endpoints="varied",
                   start=f"per problem: a {side} x {side} square, lower-left corner on the 0.1 "
                         f"grid in [{lo}, {hi}]^2 (generate_varied)",
                   goal=f"as the start, drawn after it, redrawn until the centres are at least "
                        f"{apart} apart; obstacles keep clear of both")
    return doc


def _feedback_doc(examples: list[Example], turns: int, protocol: str) -> dict[str, Any]:
    counts = {kind: sum(1 for e in examples for w in e.wrong if w.kind == kind)
              for kind in WRONG_KINDS}
    shape = ("[feedback on wrong path j (self-contained), answer], one line per wrong path"
             if protocol == "paper" else
             "[initial, wrong 1 (weight 0), feedback 1, ..., feedback m, answer], one line")
    return {"max_wrong_paths": turns, "protocol": protocol, "line_shape": shape,
            "wrong_path_order": list(WRONG_KINDS),
            "wrong_paths": counts,
            "problems_without_wrong_path": [e.problem.id for e in examples if not e.wrong],
            "rule": "benchmark/finetune/feedback.py (docs/finetune.md, 'Feedback examples')",
            "free_space_slices": FREE_SPACE_SLICES}


def write_dataset(files: dict[str, bytes], out: Path, *, force: bool = False) -> None:
    """Write the files under `out`; an existing non-empty folder needs `force`.

    With `force`, the old dataset's files (dataset.json, the two JSONL files, problems/*.json)
    are removed first; nothing else in the folder is touched.
    """
    if out.exists() and not out.is_dir():
        raise BadInputError(f"--out {out} is a file, not a folder")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise BadInputError(f"{out} is not empty; use --force to replace the dataset in it")
        for old in [out / MANIFEST, out / TRAIN, out / VALIDATION,
                    *sorted((out / PROBLEMS_DIR).glob("*.json"))]:
            old.unlink(missing_ok=True)
    for rel, data in sorted(files.items()):
        write_bytes_atomic(out / rel, data)


def dataset_reference(folder: str | Path) -> dict[str, str]:
    """`{"dataset": name, "sha256": sha256 of dataset.json}` for `record --fine-tuned-on`."""
    path = Path(folder) / MANIFEST
    try:
        raw = path.read_bytes()
        doc = loads_json(raw.decode("utf-8"), path)
    except (OSError, ValueError, JsonDepthError) as exc:
        raise BadInputError(f"--fine-tuned-on {folder}: cannot read {MANIFEST} ({exc})") from None
    if not isinstance(doc, dict) or doc.get("kind") != DATASET_KIND or not isinstance(
            doc.get("name"), str):
        raise BadInputError(f"--fine-tuned-on {folder}: {MANIFEST} is not a hintbench "
                            "fine-tuning dataset manifest")
    return {"dataset": doc["name"], "sha256": sha256_hex(raw)}


__all__ = [
    "DATASET_KIND", "STYLES", "Answer", "answer_path", "build_dataset", "dataset_reference",
    "derived_seed", "estimate_tokens", "evaluation_hashes", "obstacles_for",
    "stratified_allocation", "validation_size", "write_dataset",
]
