"""In-process baseline agents: `baseline:straight`, `greedy`, `oracle` and `random`.

They read only the prompt text (see `prompt_reader`), never the problem object, so they prove
the prompts carry the whole problem, and they exercise the loop with no provider at all.
- straight: the start set's centre, then the goal set's centre.
- greedy: repairs its previous path using only what the feedback says (wrong start or goal,
  the first colliding segment and obstacle, waypoints outside the workspace). Deterministic;
  solves some problems but not all.
- oracle: the oracle planner's solution of the parsed problem; solves everything at N = 1.
- random: 2-6 random waypoints in the workspace box, seeded by the episode seed when given,
  otherwise by the prompt's sha256 and the trial number.
Under the json answer format each answers with the JSON object alone (no explanation).
"""

from __future__ import annotations

import hashlib
import random
from fractions import Fraction

from benchmark.errors import BadInputError
from benchmark.geometry.numbers import round_half_even
from benchmark.geometry.polygon import Point, Polygon, contains_point
from benchmark.hints.collision import strictly_inside
from benchmark.problems.model import Problem
from benchmark.prompts.answer_formats import format_answer, parse_answer
from benchmark.prompts.parser import ParseError
from benchmark.providers.base import ModelReply, ModelRequest
from benchmark.providers.prompt_reader import read_feedback, read_problem, states_workspace

KINDS = ("straight", "greedy", "oracle", "random")
MAX_GREEDY_WAYPOINTS = 120


def inner_point(poly: Polygon) -> Point:
    """A short decimal point in the polygon's interior: its centroid, rounded as little as possible."""
    cx, cy = poly.centroid()
    for d in range(7):
        p = (round_half_even(cx, d), round_half_even(cy, d))
        if strictly_inside(poly, p):
            return p
    return poly.vertices[0]


def _problem_prompt(request: ModelRequest) -> str:
    for m in request.messages:
        if m.role == "user" and "## Your problem" in m.text:
            return m.text
    raise BadInputError("the conversation states no problem")


def _box_corners(poly: Polygon, margin: Fraction) -> list[Point]:
    x0, x1, y0, y1 = poly.bounds()
    # Counter-clockwise, so walking the list forwards or backwards goes round the box.
    return [(x0 - margin, y0 - margin), (x1 + margin, y0 - margin),
            (x1 + margin, y1 + margin), (x0 - margin, y1 + margin)]


def _dist2(p: Point, q: Point) -> Fraction:
    return (p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2


def _detour(a: Point, b: Point, obstacle: Polygon, margin: Fraction,
            workspace: Polygon) -> list[Point]:
    """Corners of the obstacle's margin box that lead from a round to b, the shorter way."""
    corners = _box_corners(obstacle, margin)
    i = min(range(4), key=lambda k: (_dist2(a, corners[k]), k))
    j = min(range(4), key=lambda k: (_dist2(b, corners[k]), k))
    forward = [corners[(i + s) % 4] for s in range((j - i) % 4 + 1)]
    backward = [corners[(i - s) % 4] for s in range((i - j) % 4 + 1)]
    routes = sorted([forward, backward], key=lambda r: (
        not all(contains_point(workspace, p) for p in r), len(r)))
    return routes[0]


def greedy_path(problem: Problem, prompt: str, previous: list[Point] | None) -> list[Point]:
    """The greedy agent's next path, from the problem and the feedback text alone."""
    start, goal = inner_point(problem.init), inner_point(problem.goal)
    fb = read_feedback(prompt)
    if fb is None or fb.parse_error or not previous:
        return [start, goal]
    path = list(previous)
    path_before = list(previous)
    if fb.start_ok is False:
        path[0] = start
    if fb.goal_ok is False:
        path[-1] = goal
    xs = [v[0] for v in problem.workspace.vertices]
    # A disc robot's detour keeps its radius clear of the obstacle, on top of the margin.
    margin = (round_half_even((max(xs) - min(xs)) / 50, 3) or Fraction(1, 10)) + problem.radius
    if fb.collisions:
        segment, obstacles = fb.collisions[0]
        if segment <= len(path) - 1 and obstacles:
            a, b = path[segment - 1], path[segment]
            detour = _detour(a, b, problem.obstacles[obstacles[0] - 1], margin,
                             problem.workspace)
            path[segment:segment] = detour
    elif fb.start_ok is not False and fb.goal_ok is not False and problem.obstacles:
        # Told only that the path is wrong (preset `none`): go round the obstacle nearest to
        # the middle of the path's first segment.
        a, b = path[0], path[1] if len(path) > 1 else path[0]
        mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        k = min(range(len(problem.obstacles)),
                key=lambda j: (_dist2(mid, inner_point(problem.obstacles[j])), j))
        path[1:1] = _detour(a, b, problem.obstacles[k], margin, problem.workspace)
    # Drop stray waypoints last: the feedback's segment numbers refer to the path as sent.
    strays = {path_before[n - 1] for n in fb.outside if 1 < n < len(path_before)}
    path = [p for i, p in enumerate(path) if i in (0, len(path) - 1) or p not in strays]
    if len(path) > MAX_GREEDY_WAYPOINTS:
        return [start, goal]
    return path


class BaselineModel:
    """One of the baseline agents, behind the `Model` interface."""

    accepts_images = True  # it ignores them, but the loop's image path gets exercised

    def __init__(self, kind: str):
        if kind not in KINDS:
            raise BadInputError(f"unknown baseline {kind!r}; choose one of "
                                f"{', '.join('baseline:' + k for k in KINDS)}")
        self.kind = kind
        self.name = f"baseline:{kind}"

    def complete(self, request: ModelRequest) -> ModelReply:
        prompt = request.messages[-1].text
        problem = read_problem(_problem_prompt(request))
        if self.kind == "straight":
            path = [inner_point(problem.init), inner_point(problem.goal)]
            why = "A straight line from the centre of the start set to the centre of the goal set."
        elif self.kind == "oracle":
            # Deferred for start-up cost: only the oracle plans (numpy and the checker).
            from benchmark.planner import solve

            statement = _problem_prompt(request)  # the chat protocol states it only once
            path = list(solve(problem, workspace_check=states_workspace(statement)).path)
            why = "The oracle planner's shortest path on its visibility graph."
        elif self.kind == "random":
            path = self._random_path(problem, request)
            why = "Random waypoints."
        else:
            previous = self._previous_path(request)
            path = greedy_path(problem, prompt, previous)
            why = "Repairing the previous path where the feedback says it fails."
        if request.answer_format == "json":  # the JSON object alone, as a schema demands
            return ModelReply(text=format_answer(path, "json"), model_reported=self.name)
        return ModelReply(text=f"{why}\n{format_answer(path)}\n", model_reported=self.name)

    @staticmethod
    def _previous_path(request: ModelRequest) -> list[Point] | None:
        fb = read_feedback(request.messages[-1].text)
        if fb is not None and fb.previous_path:
            return fb.previous_path
        for m in reversed(request.messages[:-1]):  # chat protocol: our own last answer
            if m.role == "assistant":
                try:
                    return list(parse_answer(m.text, request.answer_format))
                except ParseError:
                    return None
        return None

    @staticmethod
    def _random_path(problem: Problem, request: ModelRequest) -> list[Point]:
        if request.seed is not None:
            seed = request.seed
        else:
            digest = hashlib.sha256(request.messages[-1].text.encode()).hexdigest()
            seed = int(digest[:16], 16) ^ request.trial
        rng = random.Random(seed)
        x0, x1, y0, y1 = problem.workspace.bounds()
        n = rng.randint(2, 6)
        return [(x0 + (x1 - x0) * Fraction(rng.randint(0, 1000), 1000),
                 y0 + (y1 - y0) * Fraction(rng.randint(0, 1000), 1000)) for _ in range(n)]
