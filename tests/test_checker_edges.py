"""Edge cases of the verdict logic that mutation testing (tools/mutation.sh) showed no other test
pinned: limits at their exact boundary, the int64 fast path's overflow bound from each side,
predicates that are 1 (not 0) at the integer scale, caches that must stay consistent, and the
exact shape of the verdict JSON. Each test names the mistake it would catch."""

from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_checker_reference import build, check_all

from benchmark.checker import check_parsed_path, check_path, exact
from benchmark.checker.path import MAX_WAYPOINTS, PathError, parse_path, path_of_loaded
from benchmark.checker.verdict import without_witnesses
from benchmark.errors import BadInputError
from benchmark.geometry import numbers
from benchmark.geometry.numbers import (
    MAX_INTEGER_DIGITS,
    NumberError,
    format_decimal,
    is_terminating,
    loads_exact,
    parse_exact,
    to_fraction,
)
from benchmark.geometry.polygon import Polygon
from benchmark.limits import MAX_DECIMAL_PLACES, MAX_LITERAL_CHARS

F = Fraction
SQUARE = [(0, 0), (1, 0), (1, 1), (0, 1)]
GOAL = [(18, 18), (19, 18), (19, 19), (18, 19)]


# --- limits at their boundary ---------------------------------------------------------------------


def test_a_path_of_exactly_max_waypoints_is_accepted_and_one_more_refused():
    path = [[i % 7, i % 5] for i in range(MAX_WAYPOINTS)]
    assert len(parse_path(path)) == MAX_WAYPOINTS
    with pytest.raises(PathError):
        parse_path([*path, [0, 0]])


def test_integer_digits_limit_is_exact():
    assert to_fraction(10**MAX_INTEGER_DIGITS - 1) == 10**MAX_INTEGER_DIGITS - 1
    with pytest.raises(NumberError, match="too large"):
        to_fraction(10**MAX_INTEGER_DIGITS)
    largest = Decimal("9" * MAX_INTEGER_DIGITS + ".5")  # adjusted() is 29: the largest allowed
    assert to_fraction(largest) == F(int("9" * MAX_INTEGER_DIGITS) * 10 + 5, 10)
    with pytest.raises(NumberError, match="too large"):
        to_fraction(Decimal("1E30"))


def test_json_integer_literals_meet_the_digit_limit_before_python_reads_them():
    assert loads_exact("1" + "0" * (MAX_INTEGER_DIGITS - 1)) == 10 ** (MAX_INTEGER_DIGITS - 1)
    with pytest.raises(NumberError, match=f"at most {MAX_INTEGER_DIGITS}"):
        loads_exact("1" + "0" * MAX_INTEGER_DIGITS)
    with pytest.raises(NumberError, match=f"at most {MAX_INTEGER_DIGITS}"):
        loads_exact("[-" + "7" * (MAX_INTEGER_DIGITS + 1) + "]")


def test_decimal_places_limit_is_exact_and_trailing_zeros_are_not_places():
    assert to_fraction(Decimal("0." + "0" * (MAX_DECIMAL_PLACES - 1) + "1")) == \
        F(1, 10**MAX_DECIMAL_PLACES)
    with pytest.raises(NumberError, match="decimal places"):
        to_fraction(Decimal("0." + "0" * MAX_DECIMAL_PLACES + "1"))
    assert to_fraction(Decimal("1." + "0" * 40)) == 1  # zeros after the last digit
    assert to_fraction(Decimal("1.5E+25")) == 15 * 10**24  # a positive exponent has no places
    assert to_fraction(Decimal("-0.000")) == 0


@pytest.mark.parametrize(("text", "shape"), [
    ("5", (1, 0)), ("123", (3, 0)), ("1.05", (3, 2)), ("1.50", (2, 1)), ("-7.250", (3, 2)),
    ("0.0500", (1, 2)), ("10.0", (1, -1)), ("100", (1, -2)), ("1E+3", (1, -3)),
    ("1000.000", (1, -3))])
def test_significant_digits_and_places_are_counted_without_trailing_zeros(text, shape):
    """(significant digits, decimal places) of a non-zero decimal: the count the 20-digit and
    30-place limits compare, so an off-by-one here moves both limits."""
    assert numbers._decimal_shape(Decimal(text)) == shape


@pytest.mark.parametrize("text", ["0", "0.000", "-0", "0E+7", "-0.0E-3"])
def test_every_zero_is_zero_with_no_digits(text):
    assert to_fraction(Decimal(text), bounded=True) == 0
    assert to_fraction(text, bounded=True) == 0


@pytest.mark.parametrize("waypoint", [5, {"x": 1, "y": 2}, "ab", b"ab", [1], [1, 2, 3], None])
def test_a_waypoint_that_is_not_a_pair_is_refused_as_such(waypoint):
    """A string or a mapping of two items is no [x, y] pair, and neither is a number."""
    with pytest.raises(PathError, match="waypoint 2 is not an \\[x, y\\] pair"):
        parse_path([[0, 0], waypoint])


def test_a_literal_of_exactly_the_length_limit_is_read():
    text = "0." + "0" * (MAX_LITERAL_CHARS - 3) + "1"
    assert len(text) == MAX_LITERAL_CHARS
    assert loads_exact(text) == Decimal(text)  # read exactly (to_fraction then checks places)
    with pytest.raises(NumberError, match="too long"):
        loads_exact(text + "1")


@pytest.mark.parametrize("value, terminates", [
    (F(1, 5**30), True), (F(7, 2**70 * 5**3), True), (F(1, 3 * 2**100), False), (F(2, 3), False),
    (F(5), True),
])
def test_terminating_decimals_on_big_denominators(value, terminates):
    assert is_terminating(value) is terminates


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 80), st.integers(0, 40), st.sampled_from([1, 3, 7, 9, 11, 21, 2**61 - 1]),
       st.integers(-10**6, 10**6))
def test_a_fraction_terminates_exactly_when_its_denominator_is_two_and_five_only(twos, fives,
                                                                                   other, num):
    value = F(num, 2**twos * 5**fives * other)
    reduced = value.denominator
    for p in (2, 5):
        while reduced % p == 0:
            reduced //= p
    assert is_terminating(value) is (reduced == 1)


@pytest.mark.parametrize("value, text", [
    (F(0), "0"), (F(5), "5"), (F(-3, 10), "-0.3"), (F(1, 8), "0.125"), (F(-12345, 100), "-123.45"),
    (F(10**6), "1000000"), (F(1, 2**10), "0.0009765625"), (F(7, 5**4), "0.0112"),
])
def test_format_decimal_writes_the_fewest_places(value, text):
    assert format_decimal(value) == text


def test_parse_exact_reads_fractions_and_refuses_two_slashes():
    assert parse_exact("-3/4") == F(-3, 4) and parse_exact("2.5") == F(5, 2)
    with pytest.raises(ValueError):
        parse_exact("1/2/3")


def test_bounds_are_per_axis():
    poly = Polygon.from_vertices([(0, 0), (4, 1), (3, 7)])
    assert poly.bounds() == (0, 4, 0, 7)


# --- the exact engine -------------------------------------------------------------------------------


def test_a_vertex_one_unit_from_the_segment_line_is_clear():
    """The segment axis separates when every vertex is strictly on one side; here the nearest
    vertex is exactly 1 at the integer scale (cross((2, 1), (1, 1)) = 1), not 0."""
    spec, problem = build([(-1, -1), (0, -1), (0, 0), (-1, 0)], GOAL,
                          [[(1, 1), (10, 20), (-8, 20)]])
    ref = check_all(spec, problem, [(F(0), F(0)), (F(2), F(1))])
    assert ref.pairs == ()


def test_the_planners_collision_matrix_also_clears_a_vertex_one_unit_away():
    """`collision_matrix` (the planner's edge test) runs the same segment-axis test on arrays:
    a vertex exactly 1 from the line at the integer scale is clear, one on it (0) is not."""
    import numpy as np

    _, problem = build(SQUARE, GOAL, [[(1, 1), (10, 20), (-8, 20)]])
    cp = exact.compile_problem(problem)
    vx, vy = cp.obstacles.scaled(1, np.int64)
    a = np.array([0, 0]), np.array([0, 0])
    b = np.array([2, 1]), np.array([1, 1])  # to (2, 1): vertex (1, 1) is 1 away; to (1, 1): on it
    matrix = exact.collision_matrix(cp.obstacles, a[0], a[1], b[0], b[1], vx, vy)
    assert matrix.tolist() == [[False], [True]]


def test_a_witness_respects_a_bound_whose_coefficient_is_one():
    """The clip's lower bound comes from an edge with cross(edge, b - a) = 1: the only common
    point is the vertex (0, 0), and a clip that ignored that edge would report (0, 0.5)."""
    spec, problem = build(SQUARE, GOAL, [[(0, 0), (1, 3), (2, 3)]])
    path = [(F(0), F(1)), (F(0), F(0))]
    check_all(spec, problem, path)
    [collision] = check_path(problem, path).collisions
    assert collision.hits[0].witness == (0, 0)


@pytest.mark.parametrize("sign", [1, -1])
def test_int64_overflow_is_avoided_when_the_path_is_large(sign):
    """At scale 10**6, x = 699230.811806 scales to 7e11, past the 2**30 bound of the int64 path,
    and its products with the obstacle's scaled edges (about 2.4e8) pass 2**63. Forced into
    int64, the wrapped signs lose the collision (a search found this case). Mirrored through
    the origin, the large values are all negative, so both ends of the path's range count."""
    ob = [(-69, 113), (88, -124), (-1, 119)]
    init = SQUARE if sign > 0 else [(-1, -1), (0, -1), (0, 0), (-1, 0)]
    spec, problem = build(init, GOAL, [[(sign * x, sign * y) for x, y in ob]],
                          workspace=[(-200, -200), (200, -200), (200, 200), (-200, 200)])
    path = [(F(sign, 2), F(sign, 2)), (sign * F(349615405903, 500000), sign * F(62564387, 10**6))]
    ref = check_all(spec, problem, path)
    assert ref.pairs == ((0, 0),)


def test_int64_overflow_is_avoided_when_the_problem_is_large():
    """A workspace of +-123456.789012 scales to 1.2e11: its own edge products overflow int64,
    however small the path."""
    big = F(123456789012, 10**6)
    spec, problem = build(SQUARE, GOAL, [[(5, 5), (6, 5), (6, 6)]],
                          workspace=[(-big, -big), (big, -big), (big, big), (-big, big)])
    ref = check_all(spec, problem, [(F(1, 2), F(1, 2)), (F(1, 10**6), F(7)), (F(37, 2), F(37, 2))])
    assert ref.outside_workspace == ()


@pytest.mark.parametrize(("end", "pairs"), [((F(2), F(3)), ((0, 0),)),
                                             ((F(2) - F(1, 10**6), F(3)), ())])
def test_a_segment_ending_on_the_obstacles_bounding_box_is_not_rejected_by_it(end, pairs):
    """The short-path route first compares bounding boxes. A segment ending exactly on the
    obstacle's leftmost vertex touches both the box and the obstacle (closed sets: a box test
    with < and > the wrong way round, or <= for <, would drop it); a millionth short, it misses."""
    spec, problem = build(SQUARE, GOAL, [[(2, 3), (4, 2), (4, 4)]])
    ref = check_all(spec, problem, [(F(1, 2), F(3)), end])
    assert ref.pairs == pairs


def test_a_segment_inside_the_obstacles_box_but_clear_of_the_obstacle_is_clear():
    """The box test only rejects; a pair that passes it still needs the separating-axis tests."""
    spec, problem = build(SQUARE, GOAL, [[(2, 2), (6, 2), (2, 6)]])
    ref = check_all(spec, problem, [(F(1, 2), F(1, 2)), (F(1, 2), F(7)), (F(11, 2), F(11, 2))])
    assert ref.pairs == ()


def test_regions_that_are_not_axis_aligned_rectangles_are_tested_by_their_edges():
    """Init, goal and workspace that are rectangles are tested by comparisons; a diamond is not
    a rectangle, and a point inside its bounding box but outside it is outside."""
    diamond_init = [(0, -1), (1, 0), (0, 1), (-1, 0)]
    diamond_ws = [(0, -30), (30, 0), (0, 30), (-30, 0)]
    spec, problem = build(diamond_init, GOAL, [], workspace=diamond_ws)
    inside = check_all(spec, problem, [(F(1, 2), F(1, 2)), (F(18), F(12))])
    assert inside.starts_in_init and inside.outside_workspace == ()
    outside = check_all(spec, problem, [(F(9, 10), F(9, 10)), (F(18), F(13)), (F(37, 2), F(37, 2))])
    assert not outside.starts_in_init and outside.outside_workspace == (1, 2)
    assert exact._as_box(problem.init, 1) is None and exact._as_box(problem.workspace, 1) is None
    assert exact._as_box(problem.goal, 1) == (18, 19, 18, 19)


def test_a_region_with_two_x_and_two_y_values_but_not_four_corners_is_no_box():
    """A right triangle has two x and two y values, a right trapezoid two x and three y: neither
    is its bounding box, and a point in the box but outside the region is outside."""
    triangle = [(0, 0), (1, 0), (0, 1)]
    trapezoid = [(18, 18), (19, 18), (19, 19), (18, 20)]
    spec, problem = build(triangle, trapezoid, [])
    assert exact._as_box(problem.init, 1) is None and exact._as_box(problem.goal, 1) is None
    ref = check_all(spec, problem, [(F(9, 10), F(9, 10)), (F(189, 10), F(195, 10))])
    assert not ref.starts_in_init and not ref.ends_in_goal
    ref = check_all(spec, problem, [(F(1, 10), F(1, 10)), (F(181, 10), F(195, 10))])
    assert ref.starts_in_init and ref.ends_in_goal


@pytest.mark.parametrize("axis", [0, 1])
def test_a_box_bound_is_exact_at_scales_beyond_a_float(axis):
    """At scale 10**25 the box [0, 1] ends at 10**25, which no binary float holds (10**22 is the
    last power of ten one does): a point 10**-25 past it is outside, not rounded in."""
    spec, problem = build(SQUARE, GOAL, [])
    past = F(10**25 + 1, 10**25)
    start = (past, F(1, 2)) if axis == 0 else (F(1, 2), past)
    ref = check_all(spec, problem, [start, (F(37, 2), F(37, 2))])
    assert not ref.starts_in_init
    ref = check_all(spec, problem, [(F(1), F(1)), (F(37, 2), F(37, 2))])
    assert ref.starts_in_init


@pytest.mark.parametrize("route", ["python", "arrays"])
def test_no_obstacles_means_the_first_point_does_not_collide(route, monkeypatch):
    monkeypatch.setattr(exact, "SMALL_PATH_WORK", 10**9 if route == "python" else 0)
    _, problem = build(SQUARE, GOAL, [])
    facts = exact.path_facts(problem, [(F(1, 2), F(1, 2)), (F(18), F(18))], True)
    assert facts.first_point_collides is False and facts.hits == [[]]


def test_the_short_path_route_is_taken_below_its_work_limit(monkeypatch):
    """Both routes give the same facts (every reference test runs both); this pins which one
    a path takes, so the benchmark's figures are for the route they name."""
    _, problem = build(SQUARE, GOAL, [[(5, 5), (6, 5), (6, 6), (5, 6)]])
    cp = exact.compile_problem(problem)
    assert cp.edges_per_point == 4 + 4 + 4 + 4
    assert exact.SMALL_PATH_WORK % cp.edges_per_point == 0  # the limit itself is reached
    taken = []
    monkeypatch.setattr(exact, "_small_path_facts",
                        lambda *a: taken.append(True) or exact.PathFacts(True, True, [], [], False))
    short = [(F(1, 2), F(1, 2))] * (exact.SMALL_PATH_WORK // cp.edges_per_point)
    exact.path_facts(problem, short, True)
    assert taken == [True]
    exact.path_facts(problem, [*short, (F(1), F(1))], True)
    assert taken == [True]  # one waypoint more: the arrays


def test_the_compiled_problem_cache_evicts_first_in_first_out(monkeypatch):
    monkeypatch.setattr(exact, "_CACHE", {})
    monkeypatch.setattr(exact, "_CACHE_SIZE", 2)
    problems = [build(SQUARE, GOAL, [[(5, 5), (6 + i, 5), (6, 6)]])[1] for i in range(3)]
    compiled = [exact.compile_problem(p) for p in problems]
    assert [c.problem for c in compiled] == problems
    assert list(exact._CACHE) == [id(problems[1]), id(problems[2])]
    assert exact.compile_problem(problems[2]) is compiled[2]  # a hit, not a recompile


# --- the verdict's shape --------------------------------------------------------------------------


def test_the_verdict_json_has_exactly_the_documented_keys():
    spec, problem = build(SQUARE, GOAL, [[(5, 5), (6, 5), (6, 6)]])
    verdict = check_path(problem, [(F(1, 2), F(1, 2)), (F(7), F(6)), (F(18.5), F(18.5))])
    data = verdict.to_json()
    assert [c["segment"] for c in data["collisions"]] == [0]
    assert set(data["collisions"][0]) == {"segment", "hits"}
    assert set(data["collisions"][0]["hits"][0]) == {"obstacle", "witness"}


def test_without_witnesses_keeps_every_pair_and_zeroes_only_the_witnesses():
    spec, problem = build(SQUARE, GOAL, [[(5, 5), (6, 5), (6, 6)], [(8, 4), (9, 4), (9, 9)]])
    verdict = check_path(problem, [(F(1, 2), F(1, 2)), (F(10), F(6)), (F(18.5), F(18.5))])
    stripped = without_witnesses(verdict)
    assert stripped.colliding_pairs() == verdict.colliding_pairs() and verdict.colliding_pairs()
    assert all(h.witness == (0, 0) and type(h.witness[0]) is Fraction
               for c in stripped.collisions for h in c.hits)
    assert [c.segment for c in stripped.collisions] == [c.segment for c in verdict.collisions]
    assert stripped.valid == verdict.valid and stripped.prefix == verdict.prefix


def test_the_verdicts_fast_constructors_build_what_the_dataclasses_build():
    """assemble_verdict skips the frozen dataclasses' generated __init__: a field added to Hit,
    SegmentCollision or Verdict (or a __post_init__) that the fast path does not set would make
    a verdict that compares, hashes or prints differently. Catches the fast path drifting."""
    import dataclasses

    from benchmark.checker import verdict as v

    witness = (F(1, 3), F(2, 3))
    for cls, fast, args in ((v.Hit, v._hit, (2, witness)),
                            (v.SegmentCollision, v._segment_collision, (4, ()))):
        built, reference = fast(*args), cls(*args)
        assert type(built) is cls and vars(built) == vars(reference)
        assert [f.name for f in dataclasses.fields(cls)] == list(vars(built))
        assert not hasattr(cls, "__post_init__")
        assert built == reference and hash(built) == hash(reference)
        assert repr(built) == repr(reference)
        with pytest.raises(dataclasses.FrozenInstanceError):
            built.hits = ()  # type: ignore[misc]
    _, problem = build([[0, 0], [1, 0], [1, 1], [0, 1]], [[4, 4], [5, 4], [5, 5], [4, 5]],
                    [[[2, 0], [3, 0], [3, 5], [2, 5]]])
    verdict = check_path(problem, parse_path("[[0.5, 0.5], [4.5, 0.5], [4.5, 4.5]]"))
    assert verdict.collisions and not verdict.valid
    reference = v.Verdict(**{f.name: getattr(verdict, f.name)
                             for f in dataclasses.fields(v.Verdict)})
    assert [f.name for f in dataclasses.fields(v.Verdict)] == list(vars(verdict))
    assert not hasattr(v.Verdict, "__post_init__")
    assert verdict == reference and repr(verdict) == repr(reference)
    assert hash(verdict) == hash(reference)


# --- loads_path_numbers: batch lines read straight to Fractions ------------------------------
@pytest.mark.parametrize("text", [
    "4.5", "-0.25", "0", "-0", "7", "1000000", "-1000000", "1E+2", "2.50", "1e-20",
    "0.12345678901234567890",  # 20 significant digits: the limit
])
def test_a_number_within_the_path_limits_reads_as_its_fraction(text):
    value = numbers.loads_path_numbers(f"[{text}]")[0]
    assert type(value) is Fraction and value == to_fraction(loads_exact(text), bounded=True)


@pytest.mark.parametrize("text", [
    "1000000.5", "1e7", "-2000000", "0.123456789012345678901",  # beyond |x| <= 1e6 or 20 digits
])
def test_a_number_beyond_the_path_limits_reads_as_loads_exact_reads_it(text):
    value = numbers.loads_path_numbers(f"[{text}]")[0]
    assert type(value) is type(loads_exact(text)) and value == loads_exact(text)
    with pytest.raises(PathError) as a:
        parse_path([[value, 0]])
    with pytest.raises(PathError) as b:
        parse_path([[loads_exact(text), 0]])
    assert str(a.value) == str(b.value)


def test_loads_path_numbers_refuses_what_loads_exact_refuses_with_its_message():
    for text in ("[NaN]", "[1" + "0" * MAX_INTEGER_DIGITS + "]",
                 "[0." + "1" * MAX_LITERAL_CHARS + "]", "[" * 100_000 + "]" * 100_000):
        with pytest.raises(NumberError) as a:
            numbers.loads_path_numbers(text)
        with pytest.raises(NumberError) as b:
            loads_exact(text)
        assert str(a.value) == str(b.value)


def test_a_remembered_literal_gives_the_same_value_each_time():
    first = numbers.loads_path_numbers('{"path": [[1.125, 3], [1.125, 3]]}')["path"]
    assert first[0][0] is first[1][0] and first[0][0] == F(9, 8)
    assert numbers.loads_path_numbers("[1.125]")[0] == F(9, 8)


_LITERAL = st.builds(
    lambda sign, whole, frac, exp: f"{sign}{whole}{'.' + frac if frac else ''}{exp}",
    st.sampled_from(["", "-"]), st.sampled_from(["0", "1", "7", "999999", "1000000", "1000001",
                                                 "12345678901234567890"]),
    st.text("0123456789", max_size=22), st.sampled_from(["", "e2", "E-3", "e+6", "e-25"]))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_LITERAL, _LITERAL), min_size=1, max_size=4))
def test_a_batch_path_reads_as_parse_path_of_loads_exact_reads_it(pairs):
    text = "[" + ", ".join(f"[{x}, {y}]" for x, y in pairs) + "]"

    def outcome(load):  # type: ignore[no-untyped-def]
        try:
            return parse_path(load(text))
        except (PathError, NumberError) as exc:
            return (type(exc).__name__, str(exc))

    assert outcome(numbers.loads_path_numbers) == outcome(loads_exact)

    def batch_route():  # type: ignore[no-untyped-def]
        try:
            return path_of_loaded(numbers.loads_path_numbers(text))
        except (PathError, NumberError) as exc:
            return (type(exc).__name__, str(exc))

    assert batch_route() == outcome(loads_exact)


_WAYPOINT_TEXT = st.one_of(
    st.builds(lambda x, y: f"[{x}, {y}]", _LITERAL, _LITERAL),
    st.sampled_from(['[1.5]', '[1, 2, 3]', '"ab"', '{"a": 1, "b": 2}', '[true, 1]', '[1, null]',
                     '["1.5", 2]', '[[1, 2], 3]', '[]', 'null', '7', '[1e999, 0]', '[-0, 0.0]']))


@settings(max_examples=400, deadline=None)
@given(st.one_of(st.lists(_WAYPOINT_TEXT, max_size=5).map(lambda ws: "[" + ", ".join(ws) + "]"),
                 st.sampled_from(['{"x": [1, 2]}', '"[[1, 2]]"', '5', 'null', '[]'])))
def test_the_batch_path_reader_takes_and_refuses_what_parse_path_does(text):
    """path_of_loaded takes a list of [x, y] lists of Fractions as it is and hands anything
    else to parse_path: the same points, or the same error and message, for any shape."""
    def outcome(read):  # type: ignore[no-untyped-def]
        try:
            return read()
        except (PathError, NumberError) as exc:
            return (type(exc).__name__, str(exc))

    assert (outcome(lambda: path_of_loaded(numbers.loads_path_numbers(text)))
            == outcome(lambda: parse_path(loads_exact(text))))


def test_a_batch_path_of_fractions_is_taken_without_parse_path(monkeypatch):
    from benchmark.checker import path as path_module

    def no_parse(*_args, **_kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("a path of Fractions went through parse_path")

    monkeypatch.setattr(path_module, "parse_path", no_parse)
    points = path_of_loaded(numbers.loads_path_numbers("[[0.5, 1], [-2.25, 3.0]]"))
    assert points == ((F(1, 2), F(1)), (F(-9, 4), F(3)))
    assert type(points) is tuple and all(type(p) is tuple for p in points)
    # The two ends of the waypoint limit take the same route.
    assert path_of_loaded([[F(1), F(2)]]) == ((F(1), F(2)),)
    assert len(path_of_loaded([[F(1), F(2)]] * MAX_WAYPOINTS)) == MAX_WAYPOINTS
    with pytest.raises(AssertionError):  # anything else does
        path_of_loaded([[F(1), F(2), F(3)]])


def test_a_parsed_path_gets_the_verdict_check_path_gives():
    _, problem = build(SQUARE, GOAL, [[(5, 5), (6, 5), (6, 6)], [(8, 4), (9, 4), (9, 9)]])
    for text in ("[[0.5, 0.5], [10, 6], [18.5, 18.5]]", "[[0.5, 0.5]]", "[[30, 30], [0.5, 0.5]]"):
        path = parse_path(text)
        for workspace in (True, False):
            ours = check_parsed_path(problem, path, workspace_check=workspace)
            theirs = check_path(problem, path, workspace_check=workspace)
            assert ours == theirs and ours.to_json() == theirs.to_json()
    with pytest.raises(BadInputError, match="unknown engine 'nope'"):
        check_parsed_path(problem, parse_path("[[0.5, 0.5]]"), engine="nope")


@pytest.fixture
def empty_literal_table():  # type: ignore[no-untyped-def]
    """The batch reader's table of remembered literals, empty, and emptied again afterwards
    (a test that plants a value must not leave it for the next)."""
    numbers._PATH_NUMBERS.clear()
    yield numbers._PATH_NUMBERS
    numbers._PATH_NUMBERS.clear()


def test_an_int_and_a_float_literal_of_one_value_are_remembered_apart(empty_literal_table):
    assert numbers.loads_path_numbers("[2, 2.0, 2.50, 2]") == [F(2), F(2), F(5, 2), F(2)]
    assert set(empty_literal_table) == {"2", "2.0", "2.50"}
    empty_literal_table["2.0"] = "remembered"  # a remembered literal is not read again
    assert numbers.loads_path_numbers("[2.0]") == ["remembered"]


def test_the_remembered_literals_are_cleared_when_the_table_is_full(empty_literal_table,
                                                                      monkeypatch):
    monkeypatch.setattr(numbers, "_MAX_PATH_NUMBERS", 3)
    numbers.loads_path_numbers("[1.5, 2.5, 3.5]")
    assert len(empty_literal_table) == 3
    assert numbers.loads_path_numbers("[4.5]") == [F(9, 2)]
    assert set(empty_literal_table) == {"4.5"}


@settings(max_examples=500, deadline=None)
@given(_LITERAL)
def test_a_plain_literal_read_from_its_digits_is_what_decimal_reads(text):
    """The fast route of loads_path_numbers (digits straight to a Fraction) either declines or
    gives exactly the Decimal route's Fraction: catches a lost sign, trailing zeros counted as
    places, a limit that lets a bigger number through, or an exponent read as digits."""
    fast = numbers._plain_decimal(text)
    if fast is None:
        return
    assert type(fast) is Fraction
    assert fast == to_fraction(Decimal(text), bounded=True)
    assert (fast.numerator, fast.denominator) == Fraction(Decimal(text)).as_integer_ratio()


@pytest.mark.parametrize("text, value", [
    ("4.5", F(9, 2)), ("-0.25", F(-1, 4)), ("2.50", F(5, 2)), ("-0.0", F(0)), ("1000000.0", F(10**6)),
    ("-1000000.000", F(-10**6)), ("0.123456789012345678", F(123456789012345678, 10**18)),  # 20 characters
    ("-999999.5", F(-1999999, 2)), ("999999.50", F(1999999, 2)),
])
def test_plain_literals_within_the_limits_take_the_fast_route(text, value, monkeypatch):
    assert numbers._plain_decimal(text) == value

    def no_decimal(_text):  # type: ignore[no-untyped-def]
        raise AssertionError("a plain literal went through Decimal")

    monkeypatch.setattr(numbers, "_parse_float", no_decimal)
    numbers._PATH_NUMBERS.clear()
    assert numbers.loads_path_numbers(f"[{text}]") == [value]


@pytest.mark.parametrize("text", [
    "1000000.1", "-1000000.01", "1.5e2", "1.5E2", "0.1234567890123456789",  # 21 characters
])
def test_literals_near_or_past_a_limit_or_with_an_exponent_take_the_decimal_route(text):
    assert numbers._plain_decimal(text) is None


@settings(max_examples=500, deadline=None)
@given(st.integers(-10**40, 10**40), st.integers(1, 10**40))
def test_fraction_of_is_fractions_own_constructor(num, den):
    built = numbers.fraction_of(num, den)
    reference = Fraction(num, den)
    assert type(built) is Fraction and built == reference
    assert (built.numerator, built.denominator) == (reference.numerator, reference.denominator)
    assert hash(built) == hash(reference) and str(built) == str(reference)


def test_fraction_of_refuses_a_denominator_that_is_not_positive():
    for den in (0, -1, -10):
        with pytest.raises(ValueError, match="positive denominator"):
            numbers.fraction_of(1, den)


def test_this_python_builds_fractions_the_fast_way():
    """CPython 3.11-3.14 keep a Fraction in two slots, so the checker's shortcut is in use here
    (on another Python it falls back to Fraction's constructor, the same values)."""
    assert numbers.fraction_of is numbers._fraction_of_lowest_terms


def test_a_fraction_subclass_takes_the_general_branch_and_its_bounds():
    """to_fraction passes an exact Fraction straight through; a subclass of Fraction is read by
    the general branch, which must give it back as it is and still apply the |x| <= 1e6 bound.
    Catches that branch losing its value or its digit bookkeeping."""

    class Sub(Fraction):
        pass

    half = Sub(1, 2)
    assert to_fraction(half, bounded=True) is half
    with pytest.raises(NumberError, match="beyond the limit"):
        to_fraction(Sub(10**6 + 1), bounded=True)
    assert to_fraction(Sub(10**7)) == 10**7  # unbounded: no limit applies


def test_a_triangle_too_thin_for_floats_is_validated_exactly():
    """30-decimal x against integer y: the common scale is 10**30, beyond a float's exact
    integers, so any float in the scaling would see this triangle's area as zero. Catches
    true division creeping into the integer scaling."""
    thin = Polygon.from_vertices([(0, 0), (10**6, 10**6), (F(10**36 + 1, 10**30), 10**6)])
    assert thin.area() == F(1, 2 * 10**24)  # |cross| / 2 = 1e6 * 1e-30 / 2
    # Clockwise as given, so reversed.
    assert thin.vertices == ((F(10**36 + 1, 10**30), 10**6), (10**6, 10**6), (0, 0))


@pytest.mark.parametrize("text, kind", [
    ("[[[1.5, 2], 3]]", "a list"), ("[[null, 3]]", "null"), ('[[1, {"a": 1.5}]]', "an object"),
])
def test_a_coordinate_that_is_not_a_number_is_named_as_json_names_it(text, kind):
    """Not as its Python form ("[Decimal('1.5'), 2]", "None"), in either reader."""
    for load in (loads_exact, numbers.loads_path_numbers):
        with pytest.raises(PathError) as caught:
            parse_path(load(text))
        assert str(caught.value).startswith(f"waypoint 1: a coordinate is {kind}, not a number")
        assert "Decimal" not in str(caught.value) and "Fraction" not in str(caught.value)


@pytest.mark.parametrize("value", [object(), {1, 2}, b"1.5", 1j])
def test_a_value_of_no_json_kind_is_not_a_number(value):
    with pytest.raises(NumberError, match="is not a number"):
        to_fraction(value)


def test_the_workspace_unchecked_reports_no_waypoint_outside_whatever_an_engine_says():
    """assemble_verdict's policy, not the engines': with the workspace off, an engine's flags
    for waypoints outside it are ignored."""
    from benchmark.checker.verdict import PathFacts, assemble_verdict

    path = [(F(0), F(0)), (F(50), F(50)), (F(60), F(60))]
    facts = PathFacts(True, True, [True, False, False], [[], []], False)
    unchecked = assemble_verdict(path, facts, workspace_check=False)
    assert unchecked.outside_workspace == () and unchecked.valid
    checked = assemble_verdict(path, facts, workspace_check=True)
    assert checked.outside_workspace == (1, 2) and not checked.valid
    assert checked.prefix == tuple(path[:1])


def test_a_path_wholly_outside_the_workspace_lists_every_waypoint():
    _, problem = build(SQUARE, GOAL, [])
    verdict = check_path(problem, parse_path("[[30, 30], [40, 40], [-5, 30]]"))
    assert verdict.outside_workspace == (0, 1, 2) and not verdict.valid and verdict.prefix == ()


_COORD = st.one_of(st.fractions(max_denominator=10**6), st.integers(-10**6, 10**6))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_COORD, _COORD), min_size=1, max_size=6), st.integers(1, 10**4))
def test_a_path_is_scaled_to_integers_by_the_lcm_of_its_denominators(path, lcm):
    """Both routes of exact._scaled_path (Fraction slots; as_integer_ratio when an int is
    among the coordinates) give every coordinate times L, with L the least common multiple."""
    xs, ys, scale = exact._scaled_path(path, lcm)
    expected = math.lcm(lcm, *(Fraction(c).denominator for p in path for c in p))
    assert scale == expected
    assert [Fraction(x, scale) for x in xs] == [Fraction(x) for x, _ in path]
    assert [Fraction(y, scale) for y in ys] == [Fraction(y) for _, y in path]
    assert all(type(v) is int for v in xs + ys)


def test_a_path_with_int_coordinates_scales_as_one_of_fractions_does():
    assert exact._scaled_path([(F(1, 2), 3), (F(1, 3), F(2))], 1) == ([3, 2], [18, 12], 6)
    assert exact._scaled_path([(F(1, 2), F(3)), (F(1, 3), F(2))], 1) == ([3, 2], [18, 12], 6)
    assert exact._scaled_path([(1, 2)], 5) == ([5], [10], 5)


@pytest.mark.parametrize("text", [
    '{"path": [[1.5, 2]]}', "[1, 2.50, -0.0, 1e3]", "\ufeff[1.5]", "[1.5", "", "  ", "[1.5] x",
    '{"a": NaN}', "[1, 2] ", '"\\ud800"', "[" * 3 + "]" * 3, "nul", "[1.5,]",
])
def test_the_exact_readers_answer_as_json_loads_with_their_hooks(text):
    """loads_exact and loads_path_numbers keep one decoder each instead of json.loads's new
    one per call: the same value, or the same error and message (a BOM included)."""
    import json

    for ours, hooks in (
            (loads_exact, dict(parse_float=numbers._parse_float, parse_int=numbers._parse_int,
                               parse_constant=numbers._reject_constant)),
            (numbers.loads_path_numbers, dict(parse_float=numbers._PATH_NUMBERS.__getitem__,
                                              parse_int=numbers._PATH_NUMBERS.__getitem__,
                                              parse_constant=numbers._reject_constant))):
        assert _outcome(ours, text) == _outcome(json.loads, text, **hooks)


def _outcome(read, *args, **kwargs):  # type: ignore[no-untyped-def]
    try:
        return read(*args, **kwargs)
    except ValueError as exc:
        return (type(exc).__name__, str(exc))


def test_a_problem_vertex_that_is_not_a_number_is_named_as_json_names_it():
    from shapes import problem_dict

    from benchmark.errors import ProblemFileError
    from benchmark.problems.io import problem_from_dict

    data = problem_dict([[(2, 2), (3, 2), (3, 3)]])
    data["obstacles"][0][1] = [None, 2]
    with pytest.raises(ProblemFileError, match=r"vertex 2: a coordinate is null, not a number; "
                                               r"write each point as \[x, y\]"):
        problem_from_dict(data, "p.json")
