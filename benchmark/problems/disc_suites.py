"""The disc robot's suites (issue 31), built from the point robot's, byte-reproducible.

* `handcrafted-r`: each handcrafted problem with the largest radius of `RADII` that the oracle
  still solves (tried from the largest down; the ones tried and refused are in `source`).
* `random-r`: `generate_disc(K, 20, seed=100 + K)` for K = 1..5, each instance's radius drawn
  from `RADII` and certified solvable by the oracle at it.

`tools/generate_disc_suites.py` writes them; its `--check` (and a test) says whether the
shipped files regenerate byte for byte.
"""

from __future__ import annotations

from dataclasses import replace

from benchmark.errors import PlannerError
from benchmark.geometry.numbers import format_decimal
from benchmark.planner import difficulty_record
from benchmark.problems.generator import RADII, certify, generate_disc
from benchmark.problems.model import Problem

OBSTACLE_COUNTS = range(1, 6)
PER_COUNT = 20
SEED_OFFSET = 100  # random-r's stream for K is seed 100 + K: unrelated to random's (seed K)


def handcrafted_disc(problem: Problem) -> Problem:
    """The handcrafted problem as a disc robot's, with the largest radius the oracle solves."""
    refused = []
    for radius in sorted(RADII, reverse=True):
        disc = replace(problem, id=f"{problem.id}-disc", suite="handcrafted-r",
                       name=f"{problem.name} (disc r = {format_decimal(radius)})", radius=radius,
                       difficulty=None)
        try:
            solution = certify(disc)
        except PlannerError:
            refused.append(format_decimal(radius))
            continue
        source = {**problem.source, "from": f"handcrafted/{problem.id}",
                  "radii": [format_decimal(r) for r in RADII],
                  "radius_rule": "the largest of radii that the oracle solves",
                  "refused_radii": refused}
        return replace(disc, source=source, difficulty=difficulty_record(solution))
    raise PlannerError(f"{problem.id}: the oracle solves none of the radii "
                       f"{', '.join(format_decimal(r) for r in RADII)}")


def handcrafted_r(handcrafted: list[Problem]) -> list[Problem]:
    """The `handcrafted-r` suite, in the handcrafted suite's order."""
    return [handcrafted_disc(p) for p in handcrafted]


def random_r() -> list[Problem]:
    """The `random-r` suite: 20 certified disc problems per obstacle count 1..5."""
    return [p for k in OBSTACLE_COUNTS for p in generate_disc(k, PER_COUNT, seed=SEED_OFFSET + k)]


__all__ = ["handcrafted_disc", "handcrafted_r", "random_r"]
