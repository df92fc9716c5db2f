"""The checker's semantics, one test per clause, for both engines.

Clauses (docs/checker.md): start and goal sets are closed; touching an obstacle's edge or
vertex collides; one waypoint is one zero-length segment; workspace containment is on by
default and `workspace_check=False` turns it off; the prefix; first_collision; collisions list
every colliding segment with all its obstacles; each witness lies in its segment and obstacle;
the JSON form is exact; path input is bounded. Reads: edge cases, tables, then properties.
"""

from __future__ import annotations

import json
from decimal import Decimal
from fractions import Fraction

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from shapes import SQUARE_OBSTACLE, box, make_path, make_problem, simple_problem
from strategies import degenerate_cases, inner_point, problems

from benchmark.checker import check_path, parse_path
from benchmark.checker.verdict import segments_of
from benchmark.errors import BadInputError, PathError
from benchmark.geometry.numbers import parse_exact
from benchmark.geometry.polygon import contains_point, cross, point_on


def check(problem, *points, engine="exact", workspace_check=True):
    return check_path(problem, make_path(*points), engine=engine, workspace_check=workspace_check)


# --- closed start and goal sets -----------------------------------------------------------
def test_start_set_is_closed(engine):
    p = simple_problem()  # start [0,1]^2
    assert check(p, (1, "0.5"), engine=engine).starts_in_init  # on an edge
    assert check(p, (1, 1), engine=engine).starts_in_init  # on a vertex
    assert not check(p, ("1.0000000000000000001", "0.5"), engine=engine).starts_in_init


def test_goal_set_is_closed(engine):
    p = simple_problem()  # goal [4,5]^2
    assert check(p, ("0.5", "0.5"), (4, "4.5"), engine=engine).ends_in_goal
    assert check(p, ("0.5", "0.5"), (5, 5), engine=engine).ends_in_goal
    assert not check(p, ("0.5", "0.5"), ("3.9999999999999999999", "4.5"),
                     engine=engine).ends_in_goal


# --- touching collides --------------------------------------------------------------------
def test_ending_on_an_obstacle_edge_collides(engine):
    v = check(simple_problem(), ("0.5", "0.5"), (2, "2.5"), engine=engine)  # obstacle [2,3]^2
    assert v.colliding_pairs() == [(0, 0)]
    assert v.collisions[0].hits[0].witness == (2, Fraction(5, 2))


def test_sliding_along_an_obstacle_edge_collides(engine):
    v = check(simple_problem(), (1, 2), (4, 2), engine=engine)
    assert v.colliding_pairs() == [(0, 0)]


def test_touching_an_obstacle_vertex_collides(engine):
    # The line x + y = 4 meets the square [2,3]^2 only at its vertex (2, 2).
    v = check(simple_problem(), ("1.5", "2.5"), ("2.5", "1.5"), engine=engine)
    assert v.colliding_pairs() == [(0, 0)]
    assert v.collisions[0].hits[0].witness == (2, 2)


def test_passing_a_vertex_by_a_hair_does_not_collide(engine):
    v = check(simple_problem(), ("1.5", "2.5"), ("2.4999999999999999999", "1.5"), engine=engine)
    assert v.collisions == ()


# --- a single waypoint ------------------------------------------------------------------
def test_a_single_waypoint_is_one_zero_length_segment(engine):
    p = simple_problem()
    v = check(p, ("0.5", "0.5"), engine=engine)
    assert (v.n_segments, v.collisions, v.starts_in_init, v.ends_in_goal) == (1, (), True, False)
    inside = check(p, ("2.5", "2.5"), engine=engine)
    assert inside.colliding_pairs() == [(0, 0)]
    assert inside.first_collision == 0
    assert inside.collisions[0].hits[0].witness == (Fraction(5, 2), Fraction(5, 2))


def test_a_single_waypoint_in_both_sets_is_valid(engine):
    p = make_problem([SQUARE_OBSTACLE], init=box(0, 0, 2, 1), goal=box(1, 0, 4, 1))
    v = check(p, ("1.5", "0.5"), engine=engine)
    assert v.valid and v.prefix == ((Fraction(3, 2), Fraction(1, 2)),)


def test_a_repeated_waypoint_is_a_zero_length_segment(engine):
    v = check(simple_problem(), ("0.5", "0.5"), (2, 2), (2, 2), ("4.5", "4.5"), engine=engine)
    assert v.n_segments == 3
    assert [c.segment for c in v.collisions] == [0, 1, 2]


# --- workspace ----------------------------------------------------------------------------
def test_workspace_containment_is_on_by_default(engine):
    v = check(simple_problem(), ("0.5", "0.5"), ("0.5", "11"), ("4.5", "4.5"), engine=engine)
    assert v.workspace_check is True
    assert v.outside_workspace == (1,)
    assert v.collisions == () and not v.valid


def test_workspace_check_false_turns_containment_off(engine):
    v = check(simple_problem(), ("0.5", "0.5"), ("0.5", "11"), ("4.5", "4.5"),
              engine=engine, workspace_check=False)
    assert v.workspace_check is False
    assert v.outside_workspace == ()
    assert v.valid


def test_workspace_is_closed(engine):
    v = check(simple_problem(), ("0.5", "0.5"), ("0.5", "10"), (10, 10), ("4.5", "4.5"),
              engine=engine)
    assert v.outside_workspace == () and v.valid


# --- prefix ---------------------------------------------------------------------------------
def test_prefix_is_empty_when_the_first_waypoint_is_outside_the_start_set(engine):
    v = check(simple_problem(), ("1.5", "0.5"), ("4.5", "0.5"), engine=engine)
    assert not v.starts_in_init and v.prefix == ()


def test_prefix_runs_up_to_the_first_colliding_segment(engine):
    path = [("0.5", "0.5"), ("1.5", "0.5"), ("1.5", "2.5"), ("3.5", "2.5"), ("4.5", "4.5")]
    v = check(simple_problem(), *path, engine=engine)
    assert v.first_collision == 2
    assert v.prefix == make_path(*path[:3])


def test_prefix_is_the_whole_path_when_nothing_fails(engine):
    path = [("0.5", "0.5"), ("1.5", "0.5"), ("1.5", "3.5")]  # ends outside the goal
    v = check(simple_problem(), *path, engine=engine)
    assert not v.valid and v.prefix == make_path(*path)


def test_prefix_stops_before_a_waypoint_outside_the_workspace(engine):
    path = [("0.5", "0.5"), ("0.5", "5"), ("0.5", "11"), ("4.5", "4.5")]
    checked = check(simple_problem(), *path, engine=engine)
    assert checked.prefix == make_path(*path[:2])
    unchecked = check(simple_problem(), *path, engine=engine, workspace_check=False)
    assert unchecked.prefix == make_path(*path)


def test_prefix_needs_the_first_waypoint_itself_collision_free(engine):
    # The start set overlaps the obstacle; a waypoint in both is in the start set, yet
    # w[0] alone is no correct partial path, so the prefix is empty.
    p = make_problem([SQUARE_OBSTACLE], init=box(0, 0, "2.5", "2.5"))
    v = check(p, ("2.25", "2.25"), ("4.5", "4.5"), engine=engine)
    assert v.starts_in_init and v.prefix == ()
    free_start = check(p, ("1.5", "1.5"), ("1.5", "4.5"), engine=engine)
    assert free_start.prefix == make_path(("1.5", "1.5"), ("1.5", "4.5"))


def test_prefix_needs_the_first_waypoint_inside_a_checked_workspace(engine):
    p = make_problem([SQUARE_OBSTACLE], init=box(-11, 0, 1, 1))
    path = [("-10.5", "0.5"), ("0.5", "0.5")]
    assert check(p, *path, engine=engine).prefix == ()
    assert check(p, *path, engine=engine, workspace_check=False).prefix == make_path(*path)


# --- collisions -----------------------------------------------------------------------------
def test_first_collision_is_the_lowest_colliding_segment(engine):
    v = check(simple_problem(), ("0.5", "0.5"), ("0.5", "3.5"), ("4.5", "2.5"), ("4.5", "4.5"),
              engine=engine)
    assert v.first_collision == 1
    assert check(simple_problem(), ("0.5", "0.5"), ("4.5", "4.5"),
                 engine=engine).first_collision == 0
    assert check(simple_problem(), ("0.5", "0.5"), engine=engine).first_collision is None


def test_collisions_list_every_colliding_segment_with_all_its_obstacles(engine):
    obstacles = [box(2, 2, 3, 3), box(5, 0, 6, 1), box(2, 5, 3, 6), box(-3, -3, -2, -2)]
    p = make_problem(obstacles, workspace=box(-10, -10, 10, 10))
    v = check(p, ("0.5", "0.5"), ("2.5", "1.5"), ("2.5", "6.5"), ("2.5", "0.5"), ("5.5", "0.5"),
              ("4.5", "4.5"), engine=engine)
    assert [(c.segment, [h.obstacle for h in c.hits]) for c in v.collisions] == [
        (1, [0, 2]), (2, [0, 2]), (3, [1]), (4, [1])]
    assert v.colliding_pairs() == [(1, 0), (1, 2), (2, 0), (2, 2), (3, 1), (4, 1)]


def test_witnesses_lie_in_their_segment_and_obstacle(engine):
    obstacles = [box(2, 2, 3, 3), [(5, 0), (7, 1), (6, 2)]]
    p = make_problem(obstacles)
    path = make_path(("0.5", "0.5"), ("3.3", "3.1"), ("6", "1"), ("6.1", "1.9"))
    v = check_path(p, path, engine=engine)
    segs = segments_of(path)
    assert v.collisions
    for c in v.collisions:
        a, b = segs[c.segment]
        for h in c.hits:
            assert cross(a, b, h.witness) == 0
            assert min(a[0], b[0]) <= h.witness[0] <= max(a[0], b[0])
            assert contains_point(p.obstacles[h.obstacle], h.witness)


# --- JSON form --------------------------------------------------------------------------
def test_verdict_json_writes_exact_decimals_or_fractions(engine):
    p = make_problem([[(2, 2), (3, 2), (2, 5)]])
    v = check(p, ("0.5", "0.5"), ("2.5", 2), ("4.5", "4.5"), engine=engine)
    data = v.to_json()
    text = json.dumps(data)
    assert "e-" not in text.lower() and "e+" not in text.lower()
    for c in data["collisions"]:
        for h in c["hits"]:
            assert all(isinstance(s, str) for s in h["witness"])
            w = tuple(parse_exact(s) for s in h["witness"])
            assert contains_point(p.obstacles[h["obstacle"]], w)
    assert data["prefix"] == [["0.5", "0.5"]]
    assert set(data) == {"valid", "starts_in_init", "ends_in_goal", "n_segments", "collisions",
                         "first_collision", "outside_workspace", "prefix", "workspace_check"}


def test_verdict_json_writes_p_over_q_for_non_terminating_witnesses():
    # The line y = x/3 is inside the triangle for x in [1, 3/2]; the exact engine's witness is
    # the midpoint of segment ∩ obstacle, (5/4, 5/12); 5/12 has no finite decimal.
    p = make_problem([[(1, 0), (2, 0), (1, 1)]], init=box(-1, -1, 0, 0))
    v = check(p, (0, 0), (3, 1))
    witness = v.to_json()["collisions"][0]["hits"][0]["witness"]
    assert witness == ["1.25", "5/12"]  # a decimal where it terminates, else "p/q"
    assert all(parse_exact(s) == c for s, c in zip(witness, v.collisions[0].hits[0].witness,
                                                   strict=True))


# --- path input bounds ------------------------------------------------------------------
@pytest.mark.parametrize("raw", [
    [["1000000", "-1000000"]],
    [["0.12345678901234567891", "-999999.99999999999999"]],  # 20 significant digits each
    "[[1e6, -1E-6]]",
    [[Decimal("2.50"), 3]],
    [[Fraction(1, 3), 0]],  # an exact Fraction from code is taken as it is
])
def test_path_input_within_the_bounds_is_accepted(raw):
    assert len(parse_path(raw, allow_strings=True)) == 1


@pytest.mark.parametrize("raw", ['[["4.5", 1]]', '[[4.5, "1"]]', [["4.5", "1"]]])
def test_quoted_numbers_in_a_users_path_are_refused(raw):
    with pytest.raises(PathError, match="is a string; write numbers without quotes"):
        parse_path(raw)


@pytest.mark.parametrize(("raw", "message"), [
    ([], "at least one waypoint"),
    ("[]", "at least one waypoint"),
    ([["1000000.1", "0"]], "beyond the limit"),
    ([["0", "-1000001"]], "beyond the limit"),
    ([["0.123456789012345678912", "0"]], "significant digits"),
    ("[[NaN, 0]]", "not valid JSON"),
    ("[[0, Infinity]]", "not valid JSON"),
    ([["nan", "0"]], "not a finite number"),
    ([["0", "-inf"]], "not a finite number"),
    ([[0.5, 0]], "binary float"),
    ([[True, 0]], "boolean"),
    ([["0", "1"], ["2"]], "waypoint 2 is not an"),
    ({"x": 0}, "a JSON list"),
    ("[[0, 1]", "not valid JSON"),
])
def test_path_input_outside_the_bounds_raises_path_error(raw, message):
    with pytest.raises(PathError, match=message):
        parse_path(raw, allow_strings=True)


def test_path_text_is_parsed_exactly():
    assert parse_path("[[0.1, 0.3000000000000000001]]") == (
        (Fraction(1, 10), Fraction(3000000000000000001, 10**19)),)


def test_an_empty_path_is_refused_by_check_path(engine):
    with pytest.raises(BadInputError, match="at least one waypoint"):
        check_path(simple_problem(), [], engine=engine)


# --- a table: points against the closed sets ------------------------------------------------
@pytest.mark.parametrize(("point", "in_start", "collides"), [
    (("0", "0"), True, False),
    (("0.5", "1"), True, False),
    (("1.0000001", "1"), False, False),
    (("2", "2"), False, True),
    (("3", "2.5"), False, True),
    (("3.0000001", "2.5"), False, False),
    (("2.5", "2.5"), False, True),
])
def test_single_points_against_closed_sets(engine, point, in_start, collides):
    v = check(simple_problem(), point, engine=engine)
    assert (v.starts_in_init, bool(v.collisions)) == (in_start, collides)


# --- properties -----------------------------------------------------------------------------
@given(problems(), st.data())
def test_every_boundary_point_of_the_start_set_is_in_it(problem, data):
    v, w = data.draw(st.sampled_from(problem.init.edges))
    t = data.draw(st.sampled_from([Fraction(0), Fraction(1, 2), Fraction(1, 10), Fraction(1)]))
    verdict = check_path(problem, [point_on(v, w, t)])
    assert verdict.starts_in_init


@given(problems(max_obstacles=3), st.data())
def test_every_boundary_point_of_an_obstacle_collides(problem, data):
    assume(problem.obstacles)
    poly = data.draw(st.sampled_from(problem.obstacles))
    v, w = data.draw(st.sampled_from(poly.edges))
    t = data.draw(st.sampled_from([Fraction(0), Fraction(1, 2), Fraction(3, 10)]))
    start = inner_point(problem.init, (4, 4, 2))
    verdict = check_path(problem, [start, point_on(v, w, t)])
    assert verdict.colliding_pairs() and verdict.first_collision == 0


@given(degenerate_cases(), st.booleans())
def test_verdict_fields_are_consistent(case, workspace_check):
    problem, path = case
    v = check_path(problem, path, workspace_check=workspace_check)
    assert v.n_segments == max(1, len(path) - 1)
    assert v.valid == (v.starts_in_init and v.ends_in_goal and not v.collisions
                       and not v.outside_workspace)
    assert v.prefix == path[:len(v.prefix)]
    if v.prefix:
        assert v.starts_in_init
        assert v.first_collision is None or v.first_collision >= len(v.prefix) - 1
        assert all(i >= len(v.prefix) for i in v.outside_workspace)
    if v.valid:
        assert v.prefix == path
    if not workspace_check:
        assert v.outside_workspace == ()
    segments = [c.segment for c in v.collisions]
    assert segments == sorted(set(segments))
    for c in v.collisions:
        obstacles = [h.obstacle for h in c.hits]
        assert obstacles == sorted(set(obstacles)) and obstacles
