"""Reading and writing problem files: exact numbers in, canonical bytes out.

A problem file is JSON with `schema_version`, `id`, `suite`, `name`, `init`, `goal`,
`obstacles`, `workspace`, `source` and `difficulty`, and `radius` (the robot's, a terminating
decimal >= 0) when it is not 0. Files are written with sorted keys, the
shortest exact decimals (no exponent, `-0` as `0`) and a trailing newline, so the same problem
always has the same bytes.
"""

from __future__ import annotations

from decimal import Decimal
from fractions import Fraction
from pathlib import Path
from typing import Any

from benchmark.errors import ProblemFileError
from benchmark.fileio import write_text_atomic
from benchmark.geometry.numbers import NumberError, is_terminating, loads_exact, to_fraction
from benchmark.geometry.polygon import Polygon, PolygonError, polygons_intersect
from benchmark.identity_cache import IdentityCache, by_identity
from benchmark.limits import MAX_PROBLEM_BYTES
from benchmark.problems.canonical import dumps_canonical, dumps_compact, polygon_json
from benchmark.problems.model import (
    ID_PATTERN,
    SCHEMA_VERSION,
    SUITES,
    ZERO,
    Problem,
    geometry_text,
)

REQUIRED_KEYS = ("schema_version", "id", "suite", "name", "init", "goal", "obstacles", "workspace")


def _polygon(raw: Any, what: str, where: str) -> Polygon:
    if not isinstance(raw, list):
        raise ProblemFileError(f"{where}: {what} must be a list of [x, y] vertices")
    vertices = []
    for i, v in enumerate(raw):
        if not (isinstance(v, list) and len(v) == 2):
            raise ProblemFileError(f"{where}: {what} vertex {i + 1} is not an [x, y] pair")
        try:
            vertices.append((to_fraction(v[0]), to_fraction(v[1])))
        except NumberError as exc:
            raise ProblemFileError(f"{where}: {what} vertex {i + 1}: {exc}") from None
    try:
        return Polygon.from_vertices(vertices)
    except PolygonError as exc:
        raise ProblemFileError(f"{where}: {what} {exc}") from None


def radius_of(raw: Any, where: str) -> Fraction:
    """A robot radius as given in a problem file or on the command line: an exact,
    terminating decimal >= 0 (absent or null is 0, the point robot)."""
    if raw is None:
        return ZERO
    if isinstance(raw, bool) or not isinstance(raw, (int, Fraction, Decimal, str)):
        raise ProblemFileError(f"{where}: radius must be a number >= 0, e.g. 0.25")
    try:
        value = to_fraction(raw, bounded=True)
    except NumberError as exc:
        raise ProblemFileError(f"{where}: radius: {exc}") from None
    if value < 0:
        raise ProblemFileError(f"{where}: radius {raw} is negative; use 0 for a point robot")
    if not is_terminating(value):  # a Fraction given by a caller may not terminate (1/3)
        raise ProblemFileError(f"{where}: radius must be a terminating decimal")
    return value


def problem_from_dict(data: Any, where: str = "<problem>") -> Problem:
    """Validate a parsed problem document (numbers already exact) and build the Problem."""
    if not isinstance(data, dict):
        raise ProblemFileError(f"{where}: a problem file holds one JSON object")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ProblemFileError(f"{where}: missing key(s) {', '.join(missing)}")
    if data["schema_version"] != SCHEMA_VERSION:
        raise ProblemFileError(
            f"{where}: schema_version {data['schema_version']} is not supported "
            f"(this hintbench reads {SCHEMA_VERSION})"
        )
    pid = data["id"]
    if not isinstance(pid, str) or not ID_PATTERN.match(pid):
        raise ProblemFileError(f"{where}: id {pid!r} must match [a-z0-9-]+")
    suite = data["suite"]
    if not isinstance(suite, str) or not ID_PATTERN.match(suite):
        raise ProblemFileError(f"{where}: suite {suite!r} must match [a-z0-9-]+")
    if not isinstance(data["name"], str):
        raise ProblemFileError(f"{where}: name must be a string")
    if not isinstance(data["obstacles"], list):
        raise ProblemFileError(f"{where}: obstacles must be a list of polygons")
    init = _polygon(data["init"], "init", where)
    goal = _polygon(data["goal"], "goal", where)
    workspace = _polygon(data["workspace"], "workspace", where)
    obstacles = tuple(
        _polygon(o, f"obstacle {i + 1}", where) for i, o in enumerate(data["obstacles"])
    )
    warnings = []
    for label, region in (("init", init), ("goal", goal)):
        touching = [str(i + 1) for i, o in enumerate(obstacles) if polygons_intersect(region, o)]
        if touching:
            warnings.append(f"{label} set touches or overlaps obstacle(s) {', '.join(touching)}")
    source = data.get("source")
    if source is None:
        source = {}
    if not isinstance(source, dict):
        raise ProblemFileError(f"{where}: source must be an object")
    difficulty = data.get("difficulty")
    if difficulty is not None and not isinstance(difficulty, dict):
        raise ProblemFileError(f"{where}: difficulty must be an object or null")
    radius = radius_of(data.get("radius"), where)
    return Problem(
        id=pid,
        suite=suite,
        name=data["name"],
        init=init,
        goal=goal,
        obstacles=obstacles,
        workspace=workspace,
        radius=radius,
        source=source,
        difficulty=difficulty,
        warnings=tuple(warnings),
    )


def load_problem(path: str | Path) -> Problem:
    """Read and validate a problem file; errors name the file, the polygon and the reason."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ProblemFileError(f"{p}: cannot read ({exc.strerror})") from None
    if len(raw) > MAX_PROBLEM_BYTES:
        raise ProblemFileError(f"{p}: larger than {MAX_PROBLEM_BYTES} bytes")
    try:
        data = loads_exact(raw.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise ProblemFileError(f"{p}: not valid JSON ({exc})") from None
    return problem_from_dict(data, str(p))


def problem_to_dict(problem: Problem) -> dict[str, Any]:
    """The problem as a JSON-ready dict (numbers stay exact Fractions). `radius` is written
    only when it is not 0, so a point robot's file has the bytes it had before radii."""
    doc = {
        "schema_version": SCHEMA_VERSION,
        "id": problem.id,
        "suite": problem.suite,
        "name": problem.name,
        "init": polygon_json(problem.init),
        "goal": polygon_json(problem.goal),
        "obstacles": [polygon_json(o) for o in problem.obstacles],
        "workspace": polygon_json(problem.workspace),
        "source": problem.source,
        "difficulty": problem.difficulty,
    }
    if problem.radius:
        doc["radius"] = problem.radius
    return doc


_DUMPED: IdentityCache = {}


def dump_problem(problem: Problem) -> str:
    """The canonical file text of a problem, with its trailing newline."""
    # Remembered per problem object (a problem is frozen, and nothing edits its metadata
    # dicts): every replayed run hashes its problems' files (`problems_hash`), which took
    # ~50 ms per run for the same shipped problems.
    return by_identity(_DUMPED, problem, _dump, limit=4096)


def _dump(problem: Problem) -> str:
    return dumps_canonical(problem_to_dict(problem)) + "\n"


def write_problem(problem: Problem, path: str | Path) -> None:
    """Write the canonical file atomically (a temp file, then a rename)."""
    write_text_atomic(Path(path), dump_problem(problem))


__all__ = [
    "SUITES",
    "dump_problem",
    "dumps_canonical",
    "dumps_compact",
    "geometry_text",
    "load_problem",
    "problem_from_dict",
    "problem_to_dict",
    "radius_of",
    "write_problem",
]
