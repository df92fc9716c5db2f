"""The disc robot's check where int64 would overflow or numpy, left to infer a dtype, would round.

The radius engine (benchmark/checker/clearance.py) builds two kinds of numpy array: the
obstacles' boxes grown by r, and the path's scaled coordinates for the box test. Each takes
int64 below its bound and Python integers (object) from there, and the box test lifts an int64
side to object when the other is wide. These cases put each into the range where a wrong
choice shows (see tests/test_checker_bigints.py for what numpy infers):

- "far obstacle": one obstacle's grown box in [2**63, 2**64) beside a small one (inferred, the
  boxes would be float64), touched on every side at exactly r and missed by 1/scale;
- "far waypoint": a small obstacle and one waypoint beyond int64 in each direction in turn
  (each of the path's four extremes decides alone that the box test needs Python integers),
  the obstacle placed so that float64 would round its grown box outward (a float path then
  misses each touch) or inward (a float box then misses it);
- "beyond 2**64": every grown box beyond 2**64 (int64 cannot hold them at all).

The radius and every coordinate carry a 17-place nudge, so r * scale is odd and beyond 2**53
(a float would round it). Every verdict must equal the independent reference checker's.
"""

from __future__ import annotations

from fractions import Fraction

import pytest
from reference_checker import assert_matches_reference
from test_checker_reference import build

from benchmark.checker import check_path

F = Fraction
Pt = tuple[Fraction, Fraction]
K = 17  # decimal places: the scale is 10**17
UNIT = F(1, 10**K)
NUDGE = (F(137, 10**K), F(-291, 10**K))
RADIUS = F(1, 4) + 173 * UNIT


def moved(x: int | str, y: int | str) -> Pt:
    return (F(x) + NUDGE[0], F(y) + NUDGE[1])


def square(x0: int, y0: int, side: int = 1) -> list[Pt]:
    return [moved(x0, y0), moved(x0 + side, y0), moved(x0 + side, y0 + side),
            moved(x0, y0 + side)]


def side_passes(obstacle: list[Pt], gap: Fraction) -> list[list[Pt]]:
    """Per side of an axis-aligned square, a segment parallel to it at distance `gap`, over the
    middle half of the side (so the closest points are on the side, not at a corner)."""
    (x0, y0), (x1, _), (_, y1) = obstacle[0], obstacle[1], obstacle[2]
    qx, qy = (x1 - x0) / 4, (y1 - y0) / 4
    return [[(x0 + qx, y0 - gap), (x1 - qx, y0 - gap)],   # below
            [(x1 + gap, y0 + qy), (x1 + gap, y1 - qy)],   # right
            [(x1 - qx, y1 + gap), (x0 + qx, y1 + gap)],   # above
            [(x0 - gap, y1 - qy), (x0 - gap, y0 + qy)]]   # left


def agrees(spec, problem, path: list[Pt]) -> bool:  # type: ignore[no-untyped-def]
    """The exact engine's verdict equals the reference's; returns whether the path collides."""
    verdict = check_path(problem, path, radius=RADIUS)
    ref = assert_matches_reference(spec, path, verdict, True, RADIUS)
    return bool(ref.pairs)


def rounds(low: Fraction, high: Fraction, outward: bool) -> bool:
    """float64 moves low * scale and high * scale apart (outward) or towards each other."""
    lo, hi = low * 10**K, high * 10**K
    return (float(lo) < lo and float(hi) > hi) if outward else (float(lo) > lo and float(hi) < hi)


def rounding_square(outward: bool) -> list[Pt]:
    """A unit square near (2, 2), moved by whole units of 1/scale until, on both axes, the sides
    of its box grown by r round outward (or inward) in float64. Outward, a path coordinate at a
    touch rounds the same way and falls outside the exact box (a box test on a float path skips
    the touch); inward, the float box itself shrinks past the touch (a test on float boxes
    skips it)."""
    def shift(axis: int) -> Fraction:
        base = 2 + NUDGE[axis]
        return next(s * UNIT for s in range(1000)
                    if rounds(base + s * UNIT - RADIUS, base + s * UNIT + 1 + RADIUS, outward))
    x0, y0 = 2 + NUDGE[0] + shift(0), 2 + NUDGE[1] + shift(1)
    return [(x0, y0), (x0 + 1, y0), (x0 + 1, y0 + 1), (x0, y0 + 1)]


INIT, GOAL = square(0, 0), square(4, 4)
ROUNDING = {"outward": rounding_square(True), "inward": rounding_square(False)}
NEAR = square(2, 2)
FAR = square(94, 94)  # 94 * 10**17 and up: in [2**63, 2**64) scaled, grown box and all
WIDE_WORKSPACE = [moved(-200, -200), moved(200, -200), moved(200, 200), moved(-200, 200)]


def test_the_cases_reach_the_ranges_they_name():
    scale = 10**K
    assert all(1 << 63 <= c * scale < 1 << 64 for p in FAR for c in p)
    assert all(1 << 63 <= (c + s * RADIUS) * scale < 1 << 64 for p in FAR for c in p
               for s in (-1, 1))
    for way, square_ in ROUNDING.items():
        assert all(abs(c) * scale < 1 << 62 for p in (*NEAR, *square_) for c in p)
        (x0, y0), (x1, y1) = square_[0], square_[2]
        outward = way == "outward"
        assert rounds(x0 - RADIUS, x1 + RADIUS, outward)
        assert rounds(y0 - RADIUS, y1 + RADIUS, outward)
    assert (RADIUS * scale).denominator == 1 and RADIUS * scale > 1 << 53


@pytest.mark.parametrize("obstacle", ["near", "far"])
def test_a_far_obstacle_beside_a_small_one_is_touched_and_missed_exactly(obstacle):
    spec, problem = build(INIT, GOAL, [NEAR, FAR], workspace=WIDE_WORKSPACE)
    target = NEAR if obstacle == "near" else FAR
    for path in side_passes(target, RADIUS):
        assert agrees(spec, problem, path), ("a touch at exactly r must collide", path)
    for path in side_passes(target, RADIUS + UNIT):
        assert not agrees(spec, problem, path), ("1/scale beyond r must be clear", path)


@pytest.mark.parametrize("way", ["outward", "inward"])
@pytest.mark.parametrize("far", [(100, 1), (-100, 1), (1, 100), (1, -100)])
def test_a_waypoint_beyond_int64_in_each_direction_keeps_the_box_test_exact(far, way):
    spec, problem = build(INIT, GOAL, [ROUNDING[way]], workspace=WIDE_WORKSPACE)
    far_point = moved(*far)
    for gap, touches in ((RADIUS, True), (RADIUS + UNIT, False)):
        for a, b in side_passes(ROUNDING[way], gap):
            agrees(spec, problem, [a, b, far_point])
            # The first segment is the touch or the miss, whatever the second one does.
            verdict = check_path(problem, [a, b, far_point], radius=RADIUS)
            assert ((0, 0) in verdict.colliding_pairs()) is touches


def test_grown_boxes_beyond_two_to_the_64_are_exact():
    scale = 10**19
    unit = F(1, scale)
    nudge = (F(137, scale), F(-291, scale))

    def at(x: int, y: int) -> Pt:
        return (F(x) + nudge[0], F(y) + nudge[1])

    obstacle = [at(2, 2), at(3, 2), at(3, 3), at(2, 3)]
    assert all(c * scale > 1 << 64 for p in obstacle for c in p)
    spec, problem = build([at(0, 0), at(1, 0), at(1, 1), at(0, 1)],
                          [at(4, 4), at(5, 4), at(5, 5), at(4, 5)], [obstacle])
    radius = F(1, 4) + 173 * unit
    for gap, touches in ((radius, True), (radius + unit, False)):
        for path in side_passes(obstacle, gap):
            verdict = check_path(problem, path, radius=radius)
            ref = assert_matches_reference(spec, path, verdict, True, radius)
            assert bool(ref.pairs) is touches
