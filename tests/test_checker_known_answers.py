"""Known answers on the ten handcrafted problems, derived by hand from their coordinates.

For each problem: one valid path and at least three invalid ones, with the expected colliding
(segment, obstacle) pairs (0-based, as in the verdict), start/goal flags and waypoints outside
the workspace. Each path was worked out against the file in
benchmark/problems/data/handcrafted/; the comment on a row says why it gets its answer.
Reads: edge cases, the table, then the planner's certificates where the files carry them.
"""

from __future__ import annotations

from typing import NamedTuple

import pytest
from engines import check_every_way

from benchmark.checker import check_path, parse_path
from benchmark.problems.suites import get_problem, suite_ids


class Row(NamedTuple):
    path: str  # JSON text, parsed exactly
    starts: bool
    ends: bool
    pairs: list[tuple[int, int]]
    outside: tuple[int, ...] = ()
    workspace_check: bool = True
    # Waypoints in the correct prefix: 0 when w[0] is outside the start set, in an obstacle
    # (canyon's (0, 0) by a sliver, diagonal wall's (1, 1) on the band's edge) or outside the
    # workspace; else 1 plus the leading collision-free segments whose end is inside it.
    prefix: int = -1


# Valid paths, one per problem (the paper's problem names in comments).
VALID = {
    # Box Boundary: walls lie just outside [0,10]^2; the diagonal stays well inside.
    "box-boundary": "[[1.75, 1.75], [9, 9]]",
    # Easy: slip between the two boxes along y = 1.5 (O0 has y <= 1, O1 has y >= 2).
    "easy": "[[0.5, 0.5], [1.5, 1.5], [4.5, 1.5], [4.5, 4.5]]",
    # Wall: over the slanted wall's top (y <= 4) at y = 5, inside the workspace (y <= 6).
    "wall": "[[0.5, 0.5], [0.5, 5], [8.5, 5], [8.5, 0.5]]",
    # Box: around the diamond |x-5| + |y-5| <= 4 by the left and top (distances 4.5, 4.25).
    "box": "[[1.75, 1.75], [0.5, 1.75], [0.5, 9.25], [9, 9.25]]",
    # Canyon: R30(0.5, 0.5) -> R30(4.5, 0.5), the canyon's centre line (walls at y' = 0, 1).
    "canyon": "[[0.183013, 0.683013], [3.647114, 2.683013]]",
    # Diagonal Wall: the band 2 <= x+y <= 6, -4 <= y-x <= 6; pass its upper end at y-x = 7.
    "diagonal-wall": "[[0.5, 0.5], [-3, 4], [-0.5, 6.5], [4.5, 4.5]]",
    # Curve: the corridor 3 < y < 4 is free from x = -5 to 7.
    "curve": "[[-3.5, 6.5], [-3.5, 3.5], [5.5, 3.5], [5.5, 6.5]]",
    # Spiral: out along the bottom (0 < y < 1), up the right (14 < x < 15), in at
    # 10 < y < 11 and down the 4 < x < 5 shaft into the goal.
    "spiral": "[[0.5, 0.5], [14.5, 0.5], [14.5, 10.5], [4.5, 10.5], [4.5, 4.5]]",
    # Maze: through (3, 3.9)^2 and (4, 4.9) x (1, 3.9), along 1 < y < 1.9 to the x = 6.5 column.
    "maze": "[[0.5, 3.5], [2.5, 3.5], [2.5, 2.5], [3.5, 2.5], [3.5, 3.5], [4.5, 3.5],"
            " [4.5, 1.5], [6.5, 1.5], [6.5, 4.75]]",
    # Scots: over, under and through the gaps of each wall, then zig-zag down the last room.
    "scots": "[[0.5, 0.5], [0.5, 9.5], [1.6, 9.5], [1.6, 5.5], [2.8, 5.5], [2.8, 9.5],"
             " [4.2, 9.5], [4.2, 0.5], [5.2, 0.5], [5.2, 6.5], [6.5, 6.5], [6.5, 0.5],"
             " [7.6, 0.5], [7.6, 9], [9.6, 9], [9.6, 7.8], [8.8, 7.8], [8.8, 6.6], [9.6, 6.6],"
             " [9.6, 5.4], [8.8, 5.4], [8.8, 4.2], [9.6, 4.2], [9.6, 3], [8.8, 3], [8.8, 0.6],"
             " [9.5, 0.6]]",
}

INVALID: dict[str, list[Row]] = {
    "box-boundary": [
        # (0, 5) is on wall 0's face x = 0: both segments touching it collide.
        Row("[[1.75, 1.75], [0, 5], [9, 9]]", True, True, [(0, 0), (1, 0)], prefix=1),
        # (10, 10) is a corner of walls 1 and 3, and not in the goal.
        Row("[[1.75, 1.75], [10, 10]]", True, False, [(0, 1), (0, 3)], prefix=1),
        # (0, 0) touches walls 0 and 2 and is not in the start set.
        Row("[[0, 0], [9, 9]]", False, True, [(0, 0), (0, 2)], prefix=0),
        Row("[[1.75, 1.75], [5, 5]]", True, False, [], prefix=2),
    ],
    "easy": [
        Row("[[0.5, 0.5], [4.5, 4.5]]", True, True, [(0, 1)], prefix=1),  # (2.5, 2.5) is in O1
        # y = 0.5 enters O0 at x = 2; the next segment starts inside O0.
        Row("[[0.5, 0.5], [3, 0.5], [4.5, 4.5]]", True, True, [(0, 0), (1, 0)], prefix=1),
        Row("[[1, 1], [2, 1]]", True, False, [(0, 0)], prefix=1),  # ends on O0's vertex (2, 1)
        Row("[[-2, 2], [4, 4]]", False, True, [(0, 1)], prefix=0),  # starts on O1's vertex (-2, 2)
    ],
    "wall": [
        # y = 0.5 crosses the wall between x = 4.25 and 5.25.
        Row("[[0.5, 0.5], [8.5, 0.5]]", True, True, [(0, 0)], prefix=1),
        Row("[[0.5, 0.5], [6, 4], [8.5, 0.5]]", True, True, [(0, 0), (1, 0)], prefix=1),  # vertex (6, 4)
        # Free, but y = 7 is above the workspace (y <= 6).
        Row("[[0.5, 0.5], [0.5, 7], [8.5, 7], [8.5, 0.5]]", True, True, [], (1, 2), prefix=1),
        Row("[[1.5, 0.5], [8.5, 0.5]]", False, True, [(0, 0)], prefix=0),
    ],
    "box": [
        Row("[[1.75, 1.75], [9, 9]]", True, True, [(0, 0)], prefix=1),  # through the centre
        # y = 9 touches the diamond's top vertex (5, 9).
        Row("[[1.75, 1.75], [0.5, 1.75], [0.5, 9], [9, 9]]", True, True, [(2, 0)], prefix=3),
        # (3, 3) is on the edge x + y = 6.
        Row("[[1.75, 1.75], [3, 3], [9, 9]]", True, True, [(0, 0), (1, 0)], prefix=1),
        # From (1, 1) the segment keeps |x - 5| >= 4 (x <= 1), equal only off the diamond.
        Row("[[1, 1], [0.5, 9.25], [9, 9.25]]", False, True, [], prefix=0),
    ],
    "canyon": [
        # R30(0.5, 2) is inside the upper wall O0 (y' in [1, 3]).
        Row("[[0.183013, 0.683013], [-0.566987, 1.982051]]", True, False, [(0, 0)], prefix=1),
        # Dipping to R30(2.5, -0.5) enters the lower wall O1 (y' in [-2, 0]).
        Row("[[0.183013, 0.683013], [2.415064, 0.816987], [3.647114, 2.683013]]",
            True, True, [(0, 1), (1, 1)], prefix=1),
        # The start set's vertex (0, 0) lies in O1 by a sliver: cross = +5e-7 on O1's top edge
        # (the rounded rotation makes the sets overlap), so this path collides at once.
        Row("[[0, 0], [3.647114, 2.683013]]", True, True, [(0, 1)], prefix=0),
        # Likewise the goal's vertices R30(4, 0) and R30(5, 1) lie in O1 and O0.
        Row("[[0.183013, 0.683013], [3.464102, 2]]", True, True, [(0, 1)], prefix=1),
        Row("[[0.183013, 0.683013], [3.830127, 3.366025]]", True, True, [(0, 0)], prefix=1),
    ],
    "diagonal-wall": [
        Row("[[0.5, 0.5], [4.5, 4.5]]", True, True, [(0, 1)], prefix=1),  # straight through the band
        # (1, 1) is on the band's edge x + y = 2 as well.
        Row("[[1, 1], [4.5, 4.5]]", True, True, [(0, 1)], prefix=0),
        # (4, 0) is O0's corner and on O1's edge y - x = -4: the walls meet there.
        Row("[[0.5, 0.5], [4, 0], [6.5, 2], [4.5, 4.5]]", True, True,
            [(0, 0), (0, 1), (1, 0), (1, 1)], prefix=1),
        # Free, but (-0.5, 7.5) is above the workspace (y <= 7).
        Row("[[0.5, 0.5], [-3, 4], [-0.5, 7.5], [4.5, 4.5]]", True, True, [], (2,), prefix=2),
    ],
    "curve": [
        # y = 6.5 crosses O6 [-2,0]x[6,8], the diamond O2 and O8 [2,4]x[6,8].
        Row("[[-3.5, 6.5], [5.5, 6.5]]", True, True, [(0, 2), (0, 6), (0, 8)], prefix=1),
        # y = 3 runs along the tops of O0 and O4.
        Row("[[-3.5, 6.5], [-3.5, 3], [5.5, 3], [5.5, 6.5]]", True, True,
            [(0, 0), (1, 0), (1, 4), (2, 4)], prefix=1),
        # y = 4 touches the diamond O2's bottom vertex (1, 4).
        Row("[[-3.5, 6.5], [-3.5, 4], [5.5, 4], [5.5, 6.5]]", True, True, [(1, 2)], prefix=2),
        # Free, but starts left of the start set and ends above the goal.
        Row("[[-4.5, 6.5], [-4.5, 3.5], [5.5, 3.5], [5.5, 7.5]]", False, False, [], prefix=0),
    ],
    "spiral": [
        # The diagonal enters O2 at (1, 1) and touches O3's corner (4, 4).
        Row("[[0.5, 0.5], [4.5, 4.5]]", True, True, [(0, 2), (0, 3)], prefix=1),
        # Ends on the goal's bottom edge y = 4, which is O3's top: in the goal, and colliding.
        Row("[[0.5, 0.5], [14.5, 0.5], [14.5, 10.5], [4.5, 10.5], [4.5, 4]]", True, True,
            [(3, 3)], prefix=4),
        # Down x = 4.5 from the top corridor crosses O5 [4,14]x[11,14].
        Row("[[0.5, 0.5], [0.5, 14.5], [4.5, 14.5], [4.5, 4.5]]", True, True, [(2, 5)], prefix=3),
        Row("[[1, 0.5], [14.5, 0.5], [14.5, 10.5], [4.5, 10.5], [4.5, 4.5]]", False, True, [], prefix=0),
    ],
    "maze": [
        # The straight line crosses O1 and O11, and passes exactly through O7's corner (2.9, 4).
        Row("[[0.5, 3.5], [6.5, 4.75]]", True, True, [(0, 1), (0, 7), (0, 11)], prefix=1),
        # The bottom corridor is closed by O12 [4.9,5]x[0,1].
        Row("[[0.5, 3.5], [0.5, 0.5], [6.5, 0.5], [6.5, 4.75]]", True, True, [(1, 12)], prefix=2),
        # Around the outside (the walk the README describes): free, but outside the workspace.
        Row("[[0.5, 3.5], [-0.5, 3.5], [-0.5, 5.5], [6.5, 5.5], [6.5, 4.75]]", True, True, [],
            (1, 2, 3), prefix=1),
        Row("[[0.5, 3.5], [-0.5, 3.5], [-0.5, 5.5], [6.5, 5.5], [6.5, 4.75]]", True, True, [],
            (), False, prefix=5),  # ... which is valid when the workspace is not checked
        Row("[[0.05, 3.5], [0.5, 3.5], [2.5, 3.5], [2.5, 2.5], [3.5, 2.5], [3.5, 3.5],"
            " [4.5, 3.5], [4.5, 1.5], [6.5, 1.5], [6.5, 4.75]]", False, True, [], prefix=0),
    ],
    "scots": [
        # Straight along the bottom: every wall standing on y = 0 is hit.
        Row("[[0.5, 0.5], [9.5, 0.6]]", True, True, [(0, 0), (0, 1), (0, 3), (0, 5), (0, 8)], prefix=1),
        # Over the first wall at y = 9, its top: touching.
        Row("[[0.5, 0.5], [0.5, 9], [1.6, 9], [1.6, 5.5]]", True, False, [(1, 0)], prefix=2),
        # Through the gap of walls 1/2 at y = 5, the top of wall 1: touching.
        Row("[[0.5, 0.5], [0.5, 9.5], [1.6, 9.5], [1.6, 5], [2.8, 5], [2.8, 9.5]]", True, False,
            [(3, 1)], prefix=4),
        # Above everything (y = 10.5 is outside), then straight down through walls 10, 12, 14.
        Row("[[0.5, 0.5], [0.5, 10.5], [9.5, 10.5], [9.5, 0.6]]", True, True,
            [(2, 10), (2, 12), (2, 14)], (1, 2), prefix=1),
    ],
}

ROWS = [(pid, row) for pid, rows in INVALID.items() for row in rows]


# --- edge cases -----------------------------------------------------------------------------
def test_the_table_covers_every_handcrafted_problem():
    assert sorted(VALID) == sorted(INVALID) == sorted(suite_ids("handcrafted"))
    assert all(len(rows) >= 3 for rows in INVALID.values())


def test_the_canyon_start_vertex_is_inside_a_wall_so_the_prefix_is_empty():
    verdict = check_path(get_problem("canyon"), parse_path("[[0, 0], [3.647114, 2.683013]]"))
    assert verdict.starts_in_init and verdict.prefix == ()


def test_the_maze_is_walkable_around_its_walls_only_without_the_workspace_check():
    path = parse_path("[[0.5, 3.5], [-0.5, 3.5], [-0.5, 5.5], [6.5, 5.5], [6.5, 4.75]]")
    assert not check_path(get_problem("maze"), path).valid
    assert check_path(get_problem("maze"), path, workspace_check=False).valid


# --- the table ------------------------------------------------------------------------------
@pytest.mark.parametrize("pid", list(VALID))
def test_the_valid_path_is_valid(pid, engine):
    path = parse_path(VALID[pid])
    verdict = check_path(get_problem(pid), path, engine=engine)
    assert verdict.valid, verdict.to_json()
    assert verdict.prefix == path


@pytest.mark.parametrize(("pid", "row"), ROWS, ids=[f"{p}-{i}" for p, rows in INVALID.items()
                                                     for i in range(len(rows))])
def test_the_invalid_paths_get_their_known_answers(pid, row, engine):
    verdict = check_path(get_problem(pid), parse_path(row.path), engine=engine,
                         workspace_check=row.workspace_check)
    path = parse_path(row.path)
    got = (verdict.starts_in_init, verdict.ends_in_goal, verdict.colliding_pairs(),
           verdict.outside_workspace)
    assert got == (row.starts, row.ends, row.pairs, row.outside)
    expected_valid = row.starts and row.ends and not row.pairs and not row.outside
    assert verdict.valid == expected_valid
    assert verdict.first_collision == (row.pairs[0][0] if row.pairs else None)
    assert verdict.n_segments == max(1, len(path) - 1)
    assert row.prefix >= 0 and verdict.prefix == path[: row.prefix]
    assert verdict.workspace_check is row.workspace_check


# --- the oracle planner's certificates (once the files carry them) --------------------------
def _certificate_path(problem):
    cert = (problem.difficulty or {}).get("certificate")
    if isinstance(cert, dict):
        cert = cert.get("path", cert.get("waypoints"))
    return cert


@pytest.mark.parametrize("pid", list(VALID))
def test_the_stored_certificate_is_valid(pid):
    problem = get_problem(pid)
    cert = _certificate_path(problem)
    if cert is None:
        pytest.skip(f"{pid} carries no certificate yet (difficulty is {problem.difficulty!r})")
    assert all(v.valid for v in check_every_way(problem, parse_path(cert)))
