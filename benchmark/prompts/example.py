"""The worked example shown in every initial prompt: a small problem of hintbench's own.

A test checks that `EXAMPLE_PATH` is valid for `EXAMPLE_PROBLEM` under the exact checker, and
for a disc robot of `DISC_EXAMPLE_RADIUS`, the radius the disc prompts' example states.
"""

from __future__ import annotations

from fractions import Fraction

from benchmark.checker.path import parse_path
from benchmark.geometry.numbers import loads_exact
from benchmark.problems.io import problem_from_dict

EXAMPLE_PROBLEM = problem_from_dict(
    loads_exact(
        """{"schema_version": 1, "id": "prompt-example", "suite": "example",
        "name": "Prompt example",
        "init": [[0, 0], [1, 0], [1, 1], [0, 1]],
        "goal": [[5, 0], [6, 0], [6, 1], [5, 1]],
        "obstacles": [[[2, -1], [4, -1], [4, 2], [2, 2]]],
        "workspace": [[-1, -2], [7, -2], [7, 4], [-1, 4]],
        "source": {"origin": "hintbench"}, "difficulty": null}"""
    ),
    "prompt example",
)
EXAMPLE_PATH = parse_path("[[0.5, 0.5], [0.5, 3], [5.5, 3], [5.5, 0.5]]")
# The disc prompts show the same example for a robot of this radius: the path passes 1 above
# the obstacle and stays 1 inside the workspace's top, so it is valid for any radius below 1.
DISC_EXAMPLE_RADIUS = Fraction(1, 2)
