"""Rendering prompts from the jinja2 templates shipped in `benchmark/prompts/templates/`.

Everything the model reads is in those templates; this module only supplies the data and the
number formatting (coordinates exactly as in the problem file, never rounded).

Each answer format has its own template set and its own hash, recorded in every run:
* `text`: the `*.j2` files of `templates/`, exactly as they were released (their hash is
  RELEASED_TEMPLATE_HASHES["1"]["text"], so no text run changes when a format is added);
* `json`: the same files, with `templates/json/answer_format.j2` in place of the text one and
  the three lines that show an answer's form rewritten by JSON_REWRITES. Reusing the text set
  keeps the two formats' prompts identical in everything but the answer's form.
A problem whose robot is a disc (radius > 0, issue 31) is rendered by the *disc* variant of
its format's set: the same files with `templates/disc/*.j2` in place of the point robot's (the
task, the worked example, the problem and the hints state the radius and what it means). The
point robot's sets, their bytes and their hashes do not change; each disc set has its own hash
(`template_hash(fmt, disc=True)`, released in RELEASED_TEMPLATE_HASHES under "<fmt>+disc").
See the README's version rule for what a template change obliges.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import jinja2

from benchmark.geometry.decimal_text import decimal_text
from benchmark.geometry.polygon import Point, Polygon
from benchmark.hints.bundle import Hints
from benchmark.identity_cache import IdentityCache, by_identity
from benchmark.problems.model import Problem
from benchmark.prompts.example import DISC_EXAMPLE_RADIUS, EXAMPLE_PATH, EXAMPLE_PROBLEM
from benchmark.prompts.json_answer import format_json_path

TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"
JSON_TEMPLATE_DIR = TEMPLATE_DIR / "json"
DISC_TEMPLATE_DIR = TEMPLATE_DIR / "disc"
# The lines of the text set that show an answer's form, and what the json set says instead.
# Each must occur exactly once in its file (checked when the source is loaded), so moving one
# in a text template fails loudly instead of leaving a text-format line in a json prompt.
JSON_REWRITES: dict[str, tuple[tuple[str, str], ...]] = {
    "example.j2": (("new_path = {{ path(example_path) }}", "Answer: {{ json_path(example_path) }}"),),
    "feedback.j2": (("new_path = {{ path(hints.previous_path) }}",
                     "{{ json_path(hints.previous_path) }}"),),
    "hints.j2": (("Write the path exactly as new_path = [(x1, y1), (x2, y2), ...] using plain "
                  "numbers, on a line of its own at the end of your reply.",
                  'Answer with the JSON object alone, exactly as {"path": [{"x": x1, "y": y1}, '
                  '{"x": x2, "y": y2}, ...]}, with plain numbers.'),),
}


def format_number(x: Fraction) -> str:
    return decimal_text(x)


def format_point(p: Sequence[Fraction]) -> str:
    return f"({format_number(p[0])}, {format_number(p[1])})"


def format_points(points: Sequence[Point]) -> str:
    return "[" + ", ".join(format_point(p) for p in points) + "]"


_POLYGON_TEXT: IdentityCache = {}


def format_polygon(poly: Polygon) -> str:
    # Cached by identity: every prompt repeats every polygon of its problem (polygons are
    # frozen), and a key of the vertices would hash every Fraction again on each lookup.
    return by_identity(_POLYGON_TEXT, poly, lambda p: format_points(p.vertices), limit=8192)


def template_names(answer_format: str = "text", disc: bool = False) -> list[str]:
    """The template files of a format's set, in name order."""
    names = {f.name for f in TEMPLATE_DIR.glob("*.j2")}
    if answer_format == "json":
        names |= {f.name for f in JSON_TEMPLATE_DIR.glob("*.j2")}
    if disc:
        names |= {f.name for f in DISC_TEMPLATE_DIR.glob("*.j2")}
    return sorted(names)


def template_source(name: str, answer_format: str = "text", disc: bool = False) -> str:
    """The source of one template as a format's set has it (see the module docstring): the
    json set's own file, else the disc variant's (for a disc set), else the text set's, with
    the json rewrites applied for the json set."""
    if answer_format == "json":
        own = JSON_TEMPLATE_DIR / name
        if own.is_file():
            return own.read_text(encoding="utf-8")
    variant = DISC_TEMPLATE_DIR / name
    folder = DISC_TEMPLATE_DIR if disc and variant.is_file() else TEMPLATE_DIR
    source = (folder / name).read_text(encoding="utf-8")
    if answer_format == "json":
        for old, new in JSON_REWRITES.get(name, ()):
            if source.count(old) != 1:
                raise RuntimeError(f"templates/{name}: the json set rewrites {old!r}, which must "
                                   "occur exactly once; update JSON_REWRITES with the template")
            source = source.replace(old, new)
    return source


class _FormatLoader(jinja2.BaseLoader):
    """Loads a format's templates through `template_source`."""

    def __init__(self, answer_format: str, disc: bool = False) -> None:
        self.answer_format = answer_format
        self.disc = disc

    def get_source(self, environment: jinja2.Environment, template: str
                   ) -> tuple[str, str | None, Callable[[], bool]]:
        try:
            return template_source(template, self.answer_format, self.disc), None, lambda: True
        except FileNotFoundError:
            raise jinja2.TemplateNotFound(template) from None


def _format_json_path(points: Sequence[Point]) -> str:
    return format_json_path(points)


@lru_cache(maxsize=4)
def _env(answer_format: str = "text", disc: bool = False) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=_FormatLoader(answer_format, disc),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=False,
        autoescape=False,  # plain text for a model, not HTML
    )
    env.globals.update(
        polygon=format_polygon, point=format_point, path=format_points, number=format_number,
        example=EXAMPLE_PROBLEM, example_path=EXAMPLE_PATH, json_path=_format_json_path,
        disc_example_radius=DISC_EXAMPLE_RADIUS,
    )
    return env


@lru_cache(maxsize=4)
def template_hash(answer_format: str = "text", disc: bool = False) -> str:
    """sha256 over a format's template set (each name and source, in name order). For `text`
    this is the hash of the files' bytes, as it always was; `disc` hashes the disc variant."""
    h = hashlib.sha256()
    for name in template_names(answer_format, disc):
        h.update(name.encode() + b"\0"
                 + template_source(name, answer_format, disc).encode("utf-8") + b"\0")
    return h.hexdigest()


def _finish(text: str) -> str:
    # Collapse the blank-line runs that conditional blocks leave, so the text reads cleanly.
    lines = text.strip("\n").split("\n")
    out: list[str] = []
    for line in lines:
        line = line.rstrip()
        if line == "" and out and out[-1] == "":
            continue
        out.append(line)
    return "\n".join(out) + "\n"


def render_initial(problem: Problem, *, workspace: bool, image: bool,
                   answer_format: str = "text") -> str:
    """The initial prompt: task, worked example, the problem and the answer format."""
    t = _env(answer_format, bool(problem.radius)).get_template("initial.j2")
    return _finish(t.render(problem=problem, workspace=workspace, image=image))


def render_feedback(problem: Problem, hints: Hints, *, workspace: bool, image: bool,
                    self_contained: bool, answer_format: str = "text") -> str:
    """A feedback prompt. `self_contained` (protocol `paper`) repeats the task and problem."""
    t = _env(answer_format, bool(problem.radius)).get_template("feedback.j2")
    return _finish(t.render(problem=problem, hints=hints, workspace=workspace, image=image,
                            self_contained=self_contained))


# The template hash of each answer format's set, per benchmark_version it was released with. An
# edit to a released set must bump BENCHMARK_VERSION (and re-record every shipped run) and add
# the new hashes here; a new format adds its own entry without touching the others. A test
# enforces it.
RELEASED_TEMPLATE_HASHES = {
    "1": {"text": "5d256d16aedbbcbdac738c9af9420b4ed77da2576748433c008f0956fb88c6c3",
          "json": "327eca746b9c521cc7f42e0177bbb9a87fa15eb8bdad5a95776f23afbf2a9743",
          # The disc robot's variants (issue 31), added without touching the point sets.
          "text+disc": "f7eb60a106a00cd96ed289b3b393a237d4ee0fadd29b8c3dd18c748721752ccc",
          "json+disc": "991d80494162b5f4b9bc38b12f33411cabf66460c2327336a1e205350051733b"},
}
