"""Exact numbers and the reference polygon predicates (benchmark.geometry).

Every set is closed: the boundary is inside, and touching counts as meeting. Reads: edge cases,
known-answer tables, then properties.
"""

from __future__ import annotations

from decimal import Decimal
from fractions import Fraction

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapes import (
    BIG_POLYGON,
    COLLINEAR,
    MANY_DECIMALS,
    NON_CONVEX,
    THIN_SLIVER,
    TRIANGLE,
    TWO_VERTICES,
    UNIT_SQUARE,
    UNIT_SQUARE_CW,
    box,
    point,
    polygon,
)
from strategies import convex_polygons, decimals, inner_point

from benchmark.geometry.numbers import (
    NumberError,
    format_decimal,
    format_exact,
    is_terminating,
    parse_exact,
    round_half_even,
    to_fraction,
)
from benchmark.geometry.polygon import (
    PolygonError,
    contains_point,
    convex_hull,
    cross,
    point_on,
    polygons_intersect,
    segment_intersects_polygon,
    segment_polygon_interval,
    signed_area2,
)

F = Fraction
SQUARE = polygon(UNIT_SQUARE)


# --- edge cases: closed sets ----------------------------------------------------------------
def test_a_polygon_contains_its_boundary():
    assert contains_point(SQUARE, point(1, "0.5"))  # on an edge
    assert contains_point(SQUARE, point(0, 0))  # on a vertex
    assert not contains_point(SQUARE, point("1.0000000000000000001", "0.5"))


def test_touching_at_one_point_gives_a_degenerate_interval():
    assert segment_polygon_interval(point(2, 0), point(1, 1), SQUARE) == (F(1), F(1))
    assert segment_intersects_polygon(point(2, 0), point(1, 1), SQUARE)


def test_sliding_along_an_edge_meets_the_polygon():
    assert segment_polygon_interval(point(-1, 1), point(3, 1), SQUARE) == (F(1, 4), F(1, 2))


def test_a_zero_length_segment_is_its_point():
    assert segment_polygon_interval(point("0.5", "0.5"), point("0.5", "0.5"), SQUARE) == (0, 1)
    assert segment_polygon_interval(point(2, 2), point(2, 2), SQUARE) is None


def test_a_segment_collinear_with_an_edge_but_beyond_it_misses():
    assert not segment_intersects_polygon(point(2, 0), point(3, 0), SQUARE)


def test_polygons_touching_at_a_corner_intersect():
    assert polygons_intersect(SQUARE, polygon(box(1, 1, 2, 2)))
    assert not polygons_intersect(SQUARE, polygon(box("1.000000000000000001", 0, 2, 1)))


def test_the_thin_sliver_is_seen_below_float_resolution():
    sliver = polygon(THIN_SLIVER)
    assert contains_point(sliver, point(10, "0.000001"))
    assert not contains_point(sliver, point(10, "0.00000100000000000001"))
    assert sliver.area() == F(1, 200000)


def test_big_and_many_decimal_polygons_stay_exact():
    big = polygon(BIG_POLYGON)
    assert contains_point(big, point("999999.987654321098", "-999980.25"))
    assert not contains_point(big, point("999999.987654321099", "-999980.25"))
    fine = polygon(MANY_DECIMALS)
    assert contains_point(fine, point("0.5", "0.99999999999999999"))
    assert not contains_point(fine, point("0.5", "0.999999999999999991"))


# --- edge cases: validation -----------------------------------------------------------------
@pytest.mark.parametrize(("vertices", "message"), [
    (TWO_VERTICES, "has 2 vertices"),
    (COLLINEAR, "has zero area"),
    (NON_CONVEX, "is not convex"),
    ([(0, 0), (1, 0), (0, 0), (0, 1)], "vertex 3 repeats vertex 1"),
    ([(0, 0), (2, 2), (2, 0), (0, 2)], "has zero area"),  # a bow tie: its lobes cancel
    ([(0, 0), (3, 2), (3, 0), (0, 1)], "is not convex"),  # a lopsided bow tie
    ([(0, 0), (2, 0), (2, 2), (1, 1), (0, 2)], "is not convex"),
])
def test_bad_vertex_lists_are_refused(vertices, message):
    with pytest.raises(PolygonError, match=message):
        polygon(vertices)


def test_clockwise_vertices_are_reversed():
    cw = polygon(UNIT_SQUARE_CW)
    assert signed_area2(cw.vertices) == 2 and set(cw.vertices) == set(SQUARE.vertices)


def test_collinear_vertices_on_an_edge_are_allowed():
    square = polygon([(0, 0), (1, 0), (2, 0), (2, 2), (0, 2)])
    assert square.area() == 4 and contains_point(square, point(1, 0))


# --- edge cases: numbers --------------------------------------------------------------------
def test_floats_are_refused():
    with pytest.raises(NumberError, match="binary float"):
        to_fraction(0.1)


def test_decimal_text_is_exact():
    assert to_fraction("0.1") == F(1, 10)
    assert to_fraction(Decimal("1E-7")) == F(1, 10**7)
    assert to_fraction(" 2.50 ") == F(5, 2)


@pytest.mark.parametrize("value", [True, None, [1], "abc", "nan", Decimal("Infinity")])
def test_non_numbers_are_refused(value):
    with pytest.raises(NumberError):
        to_fraction(value)


# --- tables ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("value", "text"), [
    (F(0), "0"),
    (F(-0), "0"),
    (F(1, 2), "0.5"),
    (F(-5, 4), "-1.25"),
    (F(1, 3), "1/3"),
    (F(-2, 3), "-2/3"),
    (F(10**6), "1000000"),
    (F(1, 10**20), "0.00000000000000000001"),
])
def test_format_exact(value, text):
    assert format_exact(value) == text
    assert parse_exact(text) == value
    assert is_terminating(value) == ("/" not in text)


@pytest.mark.parametrize(("value", "decimals_", "rounded"), [
    (F(1, 8), 2, F(12, 100)),  # 0.125 -> 0.12 (ties to even)
    (F(3, 8), 2, F(38, 100)),  # 0.375 -> 0.38
    (F(2, 3), 3, F(667, 1000)),
    (F(-1, 8), 2, F(-12, 100)),
])
def test_round_half_even(value, decimals_, rounded):
    assert round_half_even(value, decimals_) == rounded


@pytest.mark.parametrize(("a", "b", "poly", "interval"), [
    ((-1, "0.5"), (2, "0.5"), UNIT_SQUARE, (F(1, 3), F(2, 3))),
    (("0.5", "0.5"), (3, 3), UNIT_SQUARE, (F(0), F(1, 5))),
    ((-1, 2), (2, -1), UNIT_SQUARE, (F(1, 3), F(2, 3))),  # along the diagonal x + y = 1
    ((-1, 0), (0, -1), UNIT_SQUARE, None),
    ((0, 3), (4, 0), TRIANGLE, (F(0), F(1))),  # exactly the hypotenuse
    ((5, 0), (6, 0), TRIANGLE, None),
])
def test_segment_polygon_interval(a, b, poly, interval):
    assert segment_polygon_interval(point(*a), point(*b), polygon(poly)) == interval


@pytest.mark.parametrize("points, hull", [
    # counter-clockwise from the lowest-leftmost point; inner, repeated and collinear points go
    ([(0, 0), (2, 0), (2, 2), (0, 2), (1, 1), (1, 0), (2, 2)], [(0, 0), (2, 0), (2, 2), (0, 2)]),
    ([(3, 1), (0, 0), (4, 4), (1, 3), (2, 2)], [(0, 0), (3, 1), (4, 4), (1, 3)]),
    # a hexagon: each chain holds three points before a fourth decides a turn
    ([(3, 1), (0, 0), (4, 0), (1, -1), (1, 1), (3, -1), (2, 0)],
     [(0, 0), (1, -1), (3, -1), (4, 0), (3, 1), (1, 1)]),
    # cross products below 1: a test against 0, not 1, keeps every corner
    ([(F(0), F(0)), (F(1, 2), F(0)), (F(1, 2), F(1, 2)), (F(0), F(1, 2)), (F(1, 4), F(1, 4))],
     [(0, 0), (F(1, 2), 0), (F(1, 2), F(1, 2)), (0, F(1, 2))]),
    ([(5, 5), (1, 1)], [(1, 1), (5, 5)]),  # fewer than 3 distinct points: sorted, as they are
    ([(0, 0), (1, 1), (2, 2)], [(0, 0), (2, 2)]),  # collinear: the two ends
    # the generator's tenth-unit integer points
    ([(0, 0), (2, 0), (1, 0), (1, 1)], [(0, 0), (2, 0), (1, 1)]),
    ([(0, 0), (0, 0), (1, 1), (2, 2)], [(0, 0), (2, 2)]),
    ([(1, 1), (0, 0), (1, 0), (0, 1)], [(0, 0), (1, 0), (1, 1), (0, 1)]),
])
def test_convex_hull_known_answers(points, hull):
    assert convex_hull(points) == hull


# --- properties -----------------------------------------------------------------------------
@given(convex_polygons(), st.sampled_from([(1, 1, 8), (5, 3, 2), (10, 0, 0), (0, 5, 5)]))
def test_convex_combinations_of_vertices_are_inside(vertices, weights):
    poly = polygon(vertices)
    assert contains_point(poly, inner_point(poly, weights))
    assert contains_point(poly, poly.centroid())


@given(convex_polygons(), st.data())
def test_boundary_points_are_inside_and_points_just_outside_are_not(vertices, data):
    poly = polygon(vertices)
    v, w = data.draw(st.sampled_from(poly.edges))
    t = data.draw(st.sampled_from([F(0), F(1, 2), F(1, 10), F(1)]))
    p = point_on(v, w, t)
    assert contains_point(poly, p)
    # Step outward along the edge's right normal by a tiny amount.
    n = (w[1] - v[1], v[0] - w[0])
    eps = F(1, 10**15)
    assert not contains_point(poly, (p[0] + eps * n[0], p[1] + eps * n[1]))


@given(convex_polygons(), st.tuples(decimals(-5, 25), decimals(-5, 25)),
       st.tuples(decimals(-5, 25), decimals(-5, 25)))
def test_the_interval_is_exactly_where_the_segment_is_inside(vertices, a, b):
    poly = polygon(vertices)
    interval = segment_polygon_interval(a, b, poly)
    assert (interval is not None) == segment_intersects_polygon(b, a, poly)  # symmetric
    if interval is None:
        assert not contains_point(poly, a) and not contains_point(poly, b)
        return
    t0, t1 = interval
    assert 0 <= t0 <= t1 <= 1
    assert contains_point(poly, point_on(a, b, t0)) and contains_point(poly, point_on(a, b, t1))
    if a != b:
        # Just beyond either end of the interval (within [0, 1]) is outside.
        for t in (t0 - F(1, 10**12), t1 + F(1, 10**12)):
            if 0 <= t <= 1:
                assert not contains_point(poly, point_on(a, b, t))


@given(convex_polygons(), convex_polygons())
def test_polygon_intersection_is_symmetric_and_matches_shared_points(p_vs, q_vs):
    p, q = polygon(p_vs), polygon(q_vs)
    meet = polygons_intersect(p, q)
    assert meet == polygons_intersect(q, p)
    if any(contains_point(q, v) for v in p.vertices):
        assert meet
    if not meet:
        assert not any(segment_intersects_polygon(v, w, q) for v, w in p.edges)


@given(st.integers(-10**12, 10**12), st.integers(0, 12))
def test_decimals_round_trip_through_text(n, places):
    value = F(n, 10**places)
    text = format_decimal(value)
    assert "e" not in text.lower() and text != "-0"
    assert to_fraction(text) == value == parse_exact(text)


@given(st.integers(-10**6, 10**6), st.integers(1, 10**6))
def test_fractions_round_trip_through_exact_text(n, d):
    value = F(n, d)
    assert parse_exact(format_exact(value)) == value


@given(convex_polygons(), st.tuples(decimals(-5, 25), decimals(-5, 25)))
def test_a_point_is_inside_exactly_when_its_zero_length_segment_meets(vertices, p):
    poly = polygon(vertices)
    inside = contains_point(poly, p)
    assert inside == (segment_polygon_interval(p, p, poly) is not None)
    assume(not inside)
    # Outside a convex polygon, some edge has the point strictly on its right.
    assert any(cross(v, w, p) < 0 for v, w in poly.edges)


@settings(max_examples=300, deadline=None)
@given(st.integers(-10**9, 10**9), st.integers(0, 12), st.integers(0, 12))
def test_decimal_text_is_format_decimal_remembered(n, twos, fives):
    from benchmark.geometry.decimal_text import decimal_text

    value = Fraction(n, 2**twos * 5**fives)
    assert decimal_text(value) == format_decimal(value)
    assert decimal_text(value) == format_decimal(value)  # the remembered answer is the same
    assert decimal_text(value.numerator) == format_decimal(Fraction(value.numerator))


def test_decimal_text_refuses_what_does_not_terminate_every_time():
    from benchmark.geometry.decimal_text import decimal_text

    for _ in range(2):
        with pytest.raises(NumberError):
            decimal_text(Fraction(1, 3))
    assert decimal_text(Fraction(-1, 8)) == "-0.125" and decimal_text(Fraction(0)) == "0"


def _fraction_validation(vertices):
    """from_vertices' checks written on Fractions with the module's reference predicates, in
    their order: the outcome the integer version must reproduce (a message or the vertices)."""
    pts = [(F(x), F(y)) for x, y in vertices]
    if len(pts) < 3:
        return f"has {len(pts)} vertices"
    for i, p in enumerate(pts):
        if p in pts[:i]:
            return f"vertex {i + 1} repeats vertex {pts.index(p) + 1}"
    area2 = signed_area2(pts)
    if area2 == 0:
        return "has zero area"
    if area2 < 0:
        pts.reverse()
    n = len(pts)
    if any(cross(pts[i], pts[(i + 1) % n], q) < 0 for i in range(n) for q in pts):
        return "is not convex"
    return tuple(pts)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(decimals(0, 3, 1), decimals(0, 3, 1)), min_size=2, max_size=6))
def test_validation_on_integers_decides_as_the_fraction_predicates_do(vertices):
    # A coarse grid makes repeats, collinear points, zero areas and reflex corners common.
    from benchmark.geometry.polygon import Polygon

    expected = _fraction_validation(vertices)
    try:
        got = Polygon.from_vertices(vertices).vertices
    except PolygonError as exc:
        got = str(exc)
    if isinstance(expected, str):
        assert isinstance(got, str) and got.startswith(expected), (got, expected)
    else:
        assert got == expected


@settings(max_examples=300, deadline=None)
@given(convex_polygons(0, 4, 2, 1), convex_polygons(0, 4, 2, 1), st.integers(1, 7))
def test_polygons_intersect_on_integers_decides_as_the_fraction_predicate(p_vs, q_vs, denom):
    # Mixed denominators (tenths against sevenths) exercise the common scale.
    p = polygon(p_vs)
    q = polygon([(x * F(10, denom * 10), y) for x, y in q_vs] if denom > 1 else q_vs)
    separated = any(all(cross(a, b, v) < 0 for v in second.vertices)
                    for first, second in ((p, q), (q, p)) for a, b in first.edges)
    assert polygons_intersect(p, q) == (not separated)
