"""Reading a problem and the hints back out of rendered prompt text.

The baseline agents see only what a language model sees: the prompt text. Parsing the problem
out of it proves that the prompt carries the whole problem. The patterns here follow the wording
of `benchmark/prompts/templates/`; a wording change must update them in the same commit (the
baseline tests fail otherwise).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction

from benchmark.errors import BadInputError
from benchmark.geometry.numbers import to_fraction
from benchmark.geometry.polygon import Point, Polygon
from benchmark.problems.model import Problem
from benchmark.prompts.json_answer import parse_json_answer

_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_POINT = re.compile(rf"\(\s*({_NUM})\s*,\s*({_NUM})\s*\)")
_SECTION = "## Your problem"


def _points(text: str) -> list[Point]:
    return [(to_fraction(x), to_fraction(y)) for x, y in _POINT.findall(text)]


def _line(block: str, label: str) -> str | None:
    m = re.search(rf"^{re.escape(label)}: (.*)$", block, re.M)
    return m.group(1) if m else None


def read_problem(prompt: str) -> Problem:
    """The problem stated in the `## Your problem` section of a prompt."""
    start = prompt.find(_SECTION)
    if start < 0:
        raise BadInputError("the prompt has no '## Your problem' section")
    block = prompt[start:]
    end = block.find("\n## ", len(_SECTION))
    if end >= 0:
        block = block[:end]
    init, goal = _line(block, "Start set"), _line(block, "Goal set")
    if init is None or goal is None:
        raise BadInputError("the prompt states no start or goal set")
    obstacles = [
        Polygon.from_vertices(_points(m.group(1)))
        for m in re.finditer(r"^Obstacle \d+: (.*)$", block, re.M)
    ]
    ws_text = _line(block, "Workspace")
    robot = _line(block, "Robot")  # a disc robot's prompt only: "a disc of radius R"
    radius = Fraction(0)
    if robot is not None:
        m = re.fullmatch(rf"a disc of radius ({_NUM})", robot)
        if m is None:
            raise BadInputError(f"the prompt's robot line {robot!r} is not 'a disc of radius R'")
        radius = to_fraction(m.group(1))
    init_p, goal_p = Polygon.from_vertices(_points(init)), Polygon.from_vertices(_points(goal))
    if ws_text is not None:
        workspace = Polygon.from_vertices(_points(ws_text))
    else:
        # No workspace stated (--no-workspace): a generous box around everything.
        xs = [v[0] for p in (init_p, goal_p, *obstacles) for v in p.vertices]
        ys = [v[1] for p in (init_p, goal_p, *obstacles) for v in p.vertices]
        pad = max(max(xs) - min(xs), max(ys) - min(ys), Fraction(1))
        workspace = Polygon.from_vertices([
            (min(xs) - pad, min(ys) - pad), (max(xs) + pad, min(ys) - pad),
            (max(xs) + pad, max(ys) + pad), (min(xs) - pad, max(ys) + pad)])
    return Problem("from-prompt", "prompt", "from prompt", init_p, goal_p, tuple(obstacles),
                   workspace, radius=radius)


def states_workspace(prompt: str) -> bool:
    """Whether the prompt asks for workspace containment."""
    return "\nWorkspace: " in prompt[prompt.find(_SECTION):] if _SECTION in prompt else False


@dataclass
class FeedbackReading:
    """What a feedback prompt says about the previous proposal."""

    previous_path: list[Point] | None = None
    parse_error: bool = False
    start_ok: bool | None = None
    goal_ok: bool | None = None
    collisions: list[tuple[int, list[int]]] = field(default_factory=list)  # 1-based
    outside: list[int] = field(default_factory=list)  # 1-based waypoint numbers
    prefix: list[Point] | None = None


def read_feedback(prompt: str) -> FeedbackReading | None:
    """The feedback in a prompt, or None for an initial prompt."""
    if "## Feedback on your previous answer" not in prompt:
        return None
    r = FeedbackReading()
    previous = prompt[prompt.find("## Your previous answer"):prompt.find(
        "## Feedback on your previous answer")] if "## Your previous answer" in prompt else ""
    m = re.search(r"^new_path = (\[.*\])$", previous, re.M)
    if m:
        r.previous_path = _points(m.group(1))
    m = re.search(r'^(\{"path": .*\})$', previous, re.M)  # the json answer format
    if m:
        r.previous_path = list(parse_json_answer(m.group(1)))
    r.parse_error = "Your answer could not be read" in prompt
    if "Start: the first waypoint" in prompt:
        r.start_ok = "is NOT in the start set" not in prompt
    if "Goal: the last waypoint" in prompt:
        r.goal_ok = "is NOT in the goal set" not in prompt
    for m in re.finditer(r"^Collision: segment (\d+) from .*? hits (.*)\.$", prompt, re.M):
        obstacles = [int(o) for o in re.findall(r"obstacle (\d+) at", m.group(2))]
        r.collisions.append((int(m.group(1)), obstacles))
    # A disc robot's hints: one line per (segment, obstacle), "runs into obstacle K at (x, y)."
    # or "passes C from obstacle K, closest at (x, y); ...", merged per segment in order.
    disc: dict[int, list[int]] = {}
    for m in re.finditer(r"^Collision: segment (\d+) from .*? (?:runs into|passes \S+ from) "
                         r"obstacle (\d+)", prompt, re.M):
        disc.setdefault(int(m.group(1)), []).append(int(m.group(2)))
    r.collisions.extend(disc.items())
    r.outside = [int(n) for n in re.findall(r"^Workspace: (?:at )?waypoint (\d+) ", prompt,
                                            re.M)]
    m = re.search(r"^Correct prefix: your path is correct up to waypoint \d+: (\[.*?\])\.", prompt,
                  re.M)
    if m:
        r.prefix = _points(m.group(1))
    elif "Correct prefix: no part of your path is correct" in prompt:
        r.prefix = []
    return r
